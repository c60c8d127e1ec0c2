"""The named linear state-space system, continuous or discrete.

Continuous:  x' = A x + B u,      y = C x + D u     (dt is None)
Discrete:    x[k+1] = A x[k] + B u[k],  y[k] = C x[k] + D u[k]   (dt > 0, seconds)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from rotorlab._arrays import (
    as_matrix,
    check_dt,
    frozen,
    make_names,
    real_array,
)
from rotorlab.errors import ArgumentTypeError, DimensionError, InvalidNamesError

if TYPE_CHECKING:
    from rotorlab.linear.discretize import Method

__all__ = ["StateSpace", "require_statespace"]


@dataclass(frozen=True, eq=False, init=False)
class StateSpace:
    """A linear time-invariant system with named states, inputs and outputs.

    Parameters
    ----------
    A : (n, n) array_like
        State matrix.
    B : (n, m) array_like
        Input matrix (``m`` may be 0 for an autonomous system).
    C : (p, n) array_like, optional
        Output matrix; the identity (every state measured) when omitted.
    D : (p, m) array_like, optional
        Feedthrough matrix; zeros when omitted.
    dt : float or None
        ``None`` for continuous time, else the sample time in seconds (> 0).
    states, inputs, outputs : sequence of str, optional
        Unique names; default ``x0..``, ``u0..``, ``y0..`` (outputs default to the state
        names when C is the default identity).

    The arrays are stored read-only; every transformation returns a new system.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float | None
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]

    def __init__(
        self,
        A: ArrayLike,
        B: ArrayLike,
        C: ArrayLike | None = None,
        D: ArrayLike | None = None,
        dt: float | None = None,
        *,
        states: Sequence[str] | None = None,
        inputs: Sequence[str] | None = None,
        outputs: Sequence[str] | None = None,
    ) -> None:
        a = as_matrix("A", A, (None, None))
        n = a.shape[0]
        if a.shape != (n, n):
            raise DimensionError(f"A must be square, got shape {a.shape}.")
        b_in = real_array("B", B)  # refuses complex entries before any float cast
        if b_in.size == 0:
            b = np.zeros((n, 0))
        else:
            b = as_matrix("B", b_in, (n, None))
        m = b.shape[1]
        if C is None:
            c = np.eye(n)
        else:
            c = as_matrix("C", C, (None, n))
        p = c.shape[0]
        if D is None:
            d = np.zeros((p, m))
        else:
            d_in = real_array("D", D)  # a complex scalar D is refused, never zeroed
            if d_in.ndim == 0 and (p, m) != (1, 1):
                if d_in == 0.0:
                    d = np.zeros((p, m))
                else:
                    raise DimensionError(
                        f"a scalar D = {float(d_in)} is only meaningful for one input and one "
                        f"output; this system has {m} inputs and {p} outputs: give D with "
                        f"shape ({p}, {m})."
                    )
            else:
                d = as_matrix("D", d_in, (p, m))
        object.__setattr__(self, "A", frozen(a))
        object.__setattr__(self, "B", frozen(b))
        object.__setattr__(self, "C", frozen(c))
        object.__setattr__(self, "D", frozen(d))
        object.__setattr__(self, "dt", check_dt(dt))
        st = make_names("state", states, n, "x")
        object.__setattr__(self, "states", st)
        object.__setattr__(self, "inputs", make_names("input", inputs, m, "u"))
        if outputs is None and C is None:
            outputs = st  # every state measured: outputs carry the state names
        object.__setattr__(self, "outputs", make_names("output", outputs, p, "y"))

    # ------------------------------------------------------------------ sizes
    @property
    def nstates(self) -> int:
        """Number of states n."""
        return self.A.shape[0]

    @property
    def ninputs(self) -> int:
        """Number of inputs m."""
        return self.B.shape[1]

    @property
    def noutputs(self) -> int:
        """Number of outputs p."""
        return self.C.shape[0]

    @property
    def is_discrete(self) -> bool:
        """True for a discrete-time system (``dt`` is a positive number)."""
        return self.dt is not None

    # ------------------------------------------------------------------ names
    def state_index(self, names: str | Sequence[str]) -> list[int]:
        """Indices of the named states (a single name gives a one-element list)."""
        return _indices("state", self.states, names)

    def input_index(self, names: str | Sequence[str]) -> list[int]:
        """Indices of the named inputs."""
        return _indices("input", self.inputs, names)

    def output_index(self, names: str | Sequence[str]) -> list[int]:
        """Indices of the named outputs."""
        return _indices("output", self.outputs, names)

    # ------------------------------------------------------------------ transforms
    def replace(self, **changes: Any) -> StateSpace:
        """A copy with some of A, B, C, D, dt, states, inputs, outputs replaced."""
        kw: dict[str, Any] = {
            "A": self.A,
            "B": self.B,
            "C": self.C,
            "D": self.D,
            "dt": self.dt,
            "states": self.states,
            "inputs": self.inputs,
            "outputs": self.outputs,
        }
        unknown = set(changes) - set(kw)
        if unknown:
            raise TypeError(f"replace() got unknown fields {sorted(unknown)}; allowed: {list(kw)}")
        kw.update(changes)
        return StateSpace(
            kw["A"],
            kw["B"],
            kw["C"],
            kw["D"],
            kw["dt"],
            states=kw["states"],
            inputs=kw["inputs"],
            outputs=kw["outputs"],
        )

    def select(
        self, *, inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None
    ) -> StateSpace:
        """The subsystem from the named inputs to the named outputs (states unchanged)."""
        iu = self.input_index(inputs) if inputs is not None else list(range(self.ninputs))
        iy = self.output_index(outputs) if outputs is not None else list(range(self.noutputs))
        return StateSpace(
            self.A,
            self.B[:, iu],
            self.C[iy, :],
            self.D[np.ix_(iy, iu)],
            self.dt,
            states=self.states,
            inputs=[self.inputs[i] for i in iu],
            outputs=[self.outputs[i] for i in iy],
        )

    def discretize(self, dt: float, method: Method = "zoh") -> StateSpace:
        """Discretize with sample time ``dt``; see :func:`rotorlab.linear.discretize`."""
        from rotorlab.linear.discretize import discretize

        return discretize(self, dt, method)

    def __repr__(self) -> str:
        kind = "continuous" if self.dt is None else f"discrete, dt={self.dt:g} s"
        return (
            f"StateSpace({kind}; states={list(self.states)}, inputs={list(self.inputs)}, "
            f"outputs={list(self.outputs)})"
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, StateSpace):
            return NotImplemented
        return (
            self.dt == other.dt
            and self.states == other.states
            and self.inputs == other.inputs
            and self.outputs == other.outputs
            and all(
                np.array_equal(getattr(self, k), getattr(other, k)) for k in ("A", "B", "C", "D")
            )
        )

    __hash__ = None  # type: ignore[assignment]


def require_statespace(func: str, sys: object) -> StateSpace:
    """Return ``sys`` if it is a StateSpace, else raise ArgumentTypeError saying the fix."""
    if not isinstance(sys, StateSpace):
        raise ArgumentTypeError(
            f"{func} expects a rotorlab.linear.StateSpace, got {type(sys).__name__}; build one "
            "with StateSpace(A, B, C, D, dt) or convert with rotorlab.linear.from_control(...)."
        )
    return sys


def _indices(kind: str, names: tuple[str, ...], wanted: str | Sequence[str]) -> list[int]:
    if isinstance(wanted, str):
        wanted = [wanted]
    try:
        wanted = list(wanted)
    except TypeError:
        raise InvalidNamesError(
            f"{kind} names must be a sequence of strings, got {type(wanted).__name__}; the "
            f"{kind}s are {list(names)}."
        ) from None
    out = []
    for w in wanted:
        if not isinstance(w, str) or w not in names:
            raise InvalidNamesError(f"unknown {kind} {w!r}; the {kind}s are {list(names)}.")
        out.append(names.index(w))
    return out
