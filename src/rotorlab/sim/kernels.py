"""Compiled kernels: how a part of the closed loop offers itself to the compiled loop.

The compiled loop (:mod:`rotorlab.sim.compiled`) is composed from *kernels*: each model,
law, estimator, sensor, actuator, disturbance, reference and stop condition that has a
compiled form says so with a method ``compiled_kernel(ctx)`` that returns a
:class:`Kernel` (or a sentence saying why this instance has none, e.g. a sensor with a
feature its kernel lacks). A part without the method sends the run to the NumPy loop,
and the reason is kept in ``BoundLoop.compiled_note`` and ``SimResult.backend_note``.
No list of part types lives in the loop: a new rig or law adds a kernel next to its
NumPy code.

A kernel is numba functions plus the arrays they read:

- ``functions``: role function name -> either ``"module:attribute"`` of a module-level
  ``numba.njit`` function, or the source text of a function ``def {name}(...)`` that
  calls its children's functions as ``{c0.step}``, ``{c1.rhs}``, ... (a composition,
  e.g. :class:`~rotorlab.laws.OutputFeedback` of an estimator and a controller, or a
  filter that predicts with a model's right-hand side).
- ``data``: a tuple of read-only arrays, floats, ints and typed lists of generators (the
  parameters; never part of the generated source, so other values reuse the compiled
  code). A composition's functions receive ``(data, c0_data, c1_data, ...)``.
- ``state``: the initial state of every run, a float array ``(N, ns)`` (``ns`` may be 0);
  kernels update it in place (the compiled loop's copy; the Python part stays pure).

The role signatures (arrays float64; ``N`` runs in the batch, rows in run order; every
batch function loops over its rows itself so that random draws come in the NumPy
loop's order: for each draw of the NumPy part, all rows)::

    model        rhs(p, x, u, d, out)      one state: out = f(x, u, d)   (1-D arrays)
                 h(p, x, u, out)           one state: out = h(x, u)
    law          step(p, S, Y, R, U)       U (N, m) = the command; S updated
                 estimate(p, S, E)         optional: E (N, ne) = estimate_of(S)
    sensor       measure(p, S, t, Y, OUT)  Y (N, k) true outputs -> OUT the measurement
    actuator     apply(p, S, U, OUT, dt)   OUT (N, m) the actuator output
    disturbance  sample(p, S, t, X, V)     V (N, c) the channel values
    reference    step(p, S, t, X, R, EV)   R (N, q); EV (N,) int64 event code or -1
    stop         check(p, t, X, U, HIT)    HIT (N,) bool

Random parts hold their generators in ``data`` as a ``numba.typed.List`` (one
generator shared by all rows, or one per run); numba's ``Generator`` methods draw the
same numbers as NumPy's from the same generator, so a compiled run equals its NumPy
run draw for draw (tests check every kernel this way).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from rotorlab.errors import DimensionError

__all__ = [
    "Kernel",
    "KernelContext",
    "kernel_of",
    "readonly",
    "rng_list",
    "state_rows",
]


def readonly(a: Any, dtype: Any = float) -> np.ndarray:
    """A read-only C-contiguous copy (kernel data: one numba signature for every value)."""
    out = np.array(a, dtype=dtype, order="C")
    out.setflags(write=False)
    return out


def state_rows(n_runs: int, initial: Any) -> np.ndarray:
    """The initial state of every run, ``(n_runs, ns)`` float64, from ``(ns,)`` or ``(N, ns)``."""
    a = np.asarray(initial, dtype=float)
    if a.ndim == 1:
        return np.array(np.broadcast_to(a, (n_runs, a.shape[0])), order="C")
    if a.ndim == 2 and a.shape[0] == n_runs:
        return np.array(a, order="C")
    raise DimensionError(f"a kernel state must be (ns,) or ({n_runs}, ns), got {a.shape}.")


def rng_list(generators: Sequence[np.random.Generator]) -> Any:
    """A ``numba.typed.List`` of the generators (the same objects: draws advance them)."""
    from numba import typed

    out = typed.List()
    for g in generators:
        out.append(g)
    return out


@dataclass(frozen=True, eq=False)
class KernelContext:
    """What a part needs to know to build its kernel for one bound loop.

    Attributes
    ----------
    n_runs : int
        Rows of the batch (1 for a single run).
    dt : float
        The law period in s.
    u0 : (N, m) ndarray
        The applied input before the first sample (actuators start from it).
    x0 : (N, n) ndarray
        The initial true state.
    rng : numpy.random.Generator or None
        The run's generator (None while binding: kernels are built once to check that
        they exist and again at run time with the real generator; a placeholder is used
        so the types agree).
    model : Any
        The plant model of the loop (for parts that need its names).
    """

    n_runs: int
    dt: float
    u0: np.ndarray
    x0: np.ndarray
    rng: np.random.Generator | None
    model: Any = None

    def rngs(self) -> Any:
        """The loop's generator as a one-element typed list (a placeholder while binding)."""
        return rng_list([self.rng if self.rng is not None else np.random.default_rng(0)])


@dataclass(frozen=True, eq=False)
class Kernel:
    """One part of the loop as compiled code (see the module docstring).

    Parameters
    ----------
    functions : mapping of str to str
        Role function -> ``"module:attribute"`` or a ``def {name}(...)`` source template.
    data : tuple
        The arrays and numbers the functions read.
    state : (N, ns) ndarray
        Initial state of every run (float64).
    children : tuple of Kernel
        The kernels a template calls (``{c0.<fn>}``...).
    label : str
        A short name for the generated code and messages.
    """

    functions: Mapping[str, str]
    data: tuple[Any, ...]
    state: np.ndarray
    children: tuple[Kernel, ...] = ()
    label: str = ""
    info: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "functions", MappingProxyType(dict(self.functions)))
        st = np.asarray(self.state, dtype=float)
        if st.ndim != 2:
            raise DimensionError(f"Kernel state must be (N, ns), got shape {st.shape}.")
        object.__setattr__(self, "state", np.ascontiguousarray(st))
        object.__setattr__(self, "data", tuple(self.data))
        object.__setattr__(self, "children", tuple(self.children))

    @property
    def n_state(self) -> int:
        return int(self.state.shape[1])

    def full_data(self) -> tuple[Any, ...]:
        """``data`` with the children's data appended (what a template receives)."""
        if not self.children:
            return self.data
        return (self.data, *(c.full_data() for c in self.children))


def kernel_of(part: Any, ctx: KernelContext, what: str) -> Kernel | str:
    """The part's kernel, or a sentence saying why it has none (``what`` names it)."""
    make = getattr(part, "compiled_kernel", None)
    if make is None:
        return f"{what} {type(part).__name__} has no compiled kernel"
    k = make(ctx)
    if isinstance(k, str):
        return f"{what} {type(part).__name__}: {k}"
    if not isinstance(k, Kernel):
        raise TypeError(f"{type(part).__name__}.compiled_kernel returned {type(k).__name__}")
    return k
