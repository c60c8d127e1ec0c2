"""State feedback with feedforward (``StateFeedback``) and with integral action (LQI).

Sign convention (docs/conventions.md): ``u = u_eq - K (x - x_eq)``, so A - B K is the closed loop.
Reference 000 writes u = K x with A + B K; pass ``K = -K_000``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rotorlab._arrays import frozen, make_names, real_array
from rotorlab.errors import DimensionError, DomainError, InvalidOptionError, NonFiniteError
from rotorlab.laws.base import limits, matrix, require_discrete, ro, vec_or_default
from rotorlab.linear.statespace import StateSpace

__all__ = [
    "ANTI_WINDUP",
    "AffineFeedback",
    "IntegralState",
    "IntegralStateFeedback",
    "StateFeedback",
]

#: The anti-windup modes of the laws with integral action (their ``anti_windup``).
ANTI_WINDUP = ("none", "clamping", "back-calculation")


class AffineFeedback(NamedTuple):
    """:class:`StateFeedback` as arrays: ``u = sat(c0 + x @ KT + r @ RT)``.

    ``KT = -Kᵀ`` (n, m), ``c0 = u_eq + K x_eq`` (m,), ``RT = (Nu + K Nx)ᵀ`` (q, m);
    ``sat`` clips to ``[lo, hi]`` when ``saturating`` (±inf for missing limits). For
    code that evaluates the law outside Python (the compiled simulator, code generators).
    """

    KT: np.ndarray
    c0: np.ndarray
    RT: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    saturating: bool


@dataclass(frozen=True, eq=False)
class StateFeedback:
    """Static state feedback with equilibrium offset, feedforward and saturation.

    ``u = sat(u_eq + Nu r - K (x - x_eq - Nx r))``, clipped to ``[u_min, u_max]``.

    Parameters
    ----------
    K : (m, n) array_like
        Feedback gain, sign convention u = -K x (A - B K is the closed loop).
    x_eq : (n,) array_like, optional
        Equilibrium state (default zeros).
    u_eq : (m,) array_like, optional
        Equilibrium command (default zeros).
    Nx : (n, q) array_like, optional
        Reference-to-state feedforward (``rotorlab.design.tracking_gains``).
    Nu : (m, q) array_like, optional
        Reference-to-command feedforward. With ``Nx=None`` this is 000's reference gain F
        (``u = F r - K x``). Without either, the law has no reference (``nref = 0``) and
        ``r`` is ignored.
    u_min, u_max : scalar or (m,) array_like, optional
        Actuator limits (default none).
    states, inputs, references : sequence of str, optional
        Signal names (defaults ``x0..``, ``u0..``, ``r0..``).

    The law is stateless: ``init()`` returns ``()``.
    """

    K: ArrayLike
    x_eq: ArrayLike | None = None
    u_eq: ArrayLike | None = None
    Nx: ArrayLike | None = None
    Nu: ArrayLike | None = None
    u_min: ArrayLike | None = None
    u_max: ArrayLike | None = None
    states: Sequence[str] | None = None
    inputs: Sequence[str] | None = None
    references: Sequence[str] | None = None
    _c0: np.ndarray = field(init=False, repr=False)
    _KT: np.ndarray = field(init=False, repr=False)
    _RT: np.ndarray = field(init=False, repr=False)
    _lo: np.ndarray = field(init=False, repr=False)
    _hi: np.ndarray = field(init=False, repr=False)
    _has_c0: bool = field(init=False, repr=False)
    _has_ref: bool = field(init=False, repr=False)
    _sat: bool = field(init=False, repr=False)

    def __post_init__(self) -> None:
        K = matrix("K", self.K, (None, None))
        m, n = K.shape
        x_eq = vec_or_default("x_eq", _numeric("x_eq", self.x_eq), n)
        u_eq = vec_or_default("u_eq", _numeric("u_eq", self.u_eq), m)
        q = None
        Nx = Nu = None
        if self.Nx is not None:
            Nx = matrix("Nx", self.Nx, (n, None))
            q = Nx.shape[1]
        if self.Nu is not None:
            Nu = matrix("Nu", self.Nu, (m, q))
            q = Nu.shape[1]
        q = 0 if q is None else q
        Nx = ro(np.zeros((n, q))) if Nx is None else Nx
        Nu = ro(np.zeros((m, q))) if Nu is None else Nu
        lo, hi, sat = _limits(self.u_min, self.u_max, m)
        set_ = object.__setattr__
        set_(self, "K", K)
        set_(self, "x_eq", x_eq)
        set_(self, "u_eq", u_eq)
        set_(self, "Nx", Nx)
        set_(self, "Nu", Nu)
        set_(self, "u_min", lo)
        set_(self, "u_max", hi)
        set_(self, "states", make_names("state", self.states, n, "x"))
        set_(self, "inputs", make_names("input", self.inputs, m, "u"))
        set_(self, "references", make_names("reference", self.references, q, "r"))
        set_(self, "_c0", _finite("u_eq + K x_eq", lambda: u_eq + K @ x_eq))
        set_(self, "_KT", ro(-K.T))  # negated: u = c0 + x @ (-K^T) saves a subtraction
        set_(self, "_RT", _finite("Nu + K Nx", lambda: (Nu + K @ Nx).T))
        set_(self, "_has_c0", bool(np.any(self._c0 != 0.0)))
        set_(self, "_has_ref", q > 0)
        set_(self, "_lo", lo)
        set_(self, "_hi", hi)
        set_(self, "_sat", sat)

    @property
    def nin(self) -> int:
        """Size of the state fed back."""
        return self._KT.shape[0]

    @property
    def nref(self) -> int:
        """Number of references (0 for a pure regulator)."""
        return self._RT.shape[0]

    @property
    def nout(self) -> int:
        """Number of commands."""
        return self._KT.shape[1]

    def init(self) -> tuple[()]:
        """The (empty) state."""
        return ()

    def affine_form(self) -> AffineFeedback:
        """The law's arrays (:class:`AffineFeedback`, read-only)."""
        return AffineFeedback(self._KT, self._c0, self._RT, self._lo, self._hi, self._sat)

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled step (:func:`rotorlab.laws.kernels.affine_feedback_step`)."""
        from rotorlab.sim.kernels import Kernel

        return Kernel(
            functions={
                "step": "rotorlab.laws.kernels:affine_feedback_step",
                "estimate": "rotorlab.laws.kernels:no_state_estimate",
            },
            data=(
                self._KT,
                self._c0,
                self._RT,
                self._lo,
                self._hi,
                bool(self._sat),
                bool(self._has_c0),
                bool(self._has_ref),
            ),
            state=np.zeros((ctx.n_runs, 0)),
            label="StateFeedback",
        )

    def step(self, state: tuple[()], x: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, tuple[()]]:
        """Command for state (or estimate) ``x`` (..., n) and reference ``r`` (..., q)."""
        u = x @ self._KT
        if self._has_c0:
            u = u + self._c0
        if self._has_ref:
            u = u + r @ self._RT
        if self._sat:
            u = np.minimum(np.maximum(u, self._lo), self._hi)
        return u, state


class IntegralState(NamedTuple):
    """State of :class:`IntegralStateFeedback`: the integrators z, shape (..., q)."""

    z: np.ndarray


@dataclass(frozen=True, eq=False)
class IntegralStateFeedback:
    """LQI: state feedback plus discrete integrators of the tracking error.

    ``u_unsat = u_eq - Kx (x - x_eq) - Kz z``, ``u = sat(u_unsat)``, and the integrators
    (reference 000, same sign as :func:`rotorlab.linear.with_integral_action`)::

        z[k+1] = z[k] + r[k] - y_s[k],   y_s = y_eq + C_s (x - x_eq) + D_s (u - u_eq)

    where ``u`` is the applied (saturated) command. ``y_eq`` defaults to
    ``C_s x_eq + D_s u_eq``, so by default ``y_s = C_s x + D_s u``. In an
    :class:`~rotorlab.laws.OutputFeedback`, ``x`` is the estimate, so ``y_s`` is the
    estimated tracked output; an unmodeled disturbance is then rejected only if the
    estimator models it (000, measurement bias).

    Parameters
    ----------
    Kx : (m, n) array_like
        State gain (``rotorlab.design.lqi(...).Kx``).
    Kz : (m, q) array_like
        Integrator gain (``.Kz``).
    C_s : (q, n) array_like
        Tracked-output rows of C.
    D_s : (q, m) array_like, optional
        Tracked-output rows of D (default zeros).
    x_eq, u_eq, y_eq : array_like, optional
        Operating point (defaults zeros, zeros, C_s x_eq + D_s u_eq).
    u_min, u_max : scalar or (m,) array_like, optional
        Actuator limits.
    anti_windup : {"none", "clamping", "back-calculation"}
        ``"clamping"`` (conditional integration): integrator j is frozen for the step when
        some saturated command i would be pushed further into saturation by it, i.e.
        ``s_i * (-Kz[i, j]) * e_j > 0`` with ``s_i = +1`` above ``u_max``, ``-1`` below
        ``u_min``. ``"back-calculation"``: ``z[k+1] = z[k] + e[k] + Kb (u - u_unsat)``.
    Kb : (q, m) array_like, optional
        Back-calculation gain; default ``-pinv(Kz)``, which removes the whole excess
        ``u_unsat - u`` from the next unsaturated command (a one-sample tracking time).
    measured_index : sequence of int, optional
        Positions of the tracked outputs in the measurement vector, for
        :meth:`step_measured` (``from_system`` sets it).
    states, inputs, references : sequence of str, optional
        Signal names.

    ``init(z0=None)`` gives ``IntegralState(z)``.
    """

    Kx: ArrayLike
    Kz: ArrayLike
    C_s: ArrayLike
    D_s: ArrayLike | None = None
    x_eq: ArrayLike | None = None
    u_eq: ArrayLike | None = None
    y_eq: ArrayLike | None = None
    u_min: ArrayLike | None = None
    u_max: ArrayLike | None = None
    anti_windup: str = "none"
    Kb: ArrayLike | None = None
    measured_index: Sequence[int] | None = None
    states: Sequence[str] | None = None
    inputs: Sequence[str] | None = None
    references: Sequence[str] | None = None
    _XT: np.ndarray = field(init=False, repr=False)
    _KxT: np.ndarray = field(init=False, repr=False)
    _midx: np.ndarray | None = field(init=False, repr=False)
    _KzT: np.ndarray = field(init=False, repr=False)
    _DsT: np.ndarray = field(init=False, repr=False)
    _KbT: np.ndarray = field(init=False, repr=False)
    _negKz: np.ndarray = field(init=False, repr=False)
    _c0: np.ndarray = field(init=False, repr=False)
    _cy: np.ndarray = field(init=False, repr=False)
    _lo: np.ndarray = field(init=False, repr=False)
    _hi: np.ndarray = field(init=False, repr=False)
    _m: int = field(init=False, repr=False)
    _has_c0: bool = field(init=False, repr=False)
    _has_cy: bool = field(init=False, repr=False)
    _has_D: bool = field(init=False, repr=False)
    _sat: bool = field(init=False, repr=False)
    _mode: int = field(init=False, repr=False)

    def __post_init__(self) -> None:
        Kx = matrix("Kx", self.Kx, (None, None))
        m, n = Kx.shape
        Kz = matrix("Kz", self.Kz, (m, None))
        q = Kz.shape[1]
        Cs = matrix("C_s", self.C_s, (q, n))
        Ds = ro(np.zeros((q, m))) if self.D_s is None else matrix("D_s", self.D_s, (q, m))
        x_eq = vec_or_default("x_eq", _numeric("x_eq", self.x_eq), n)
        u_eq = vec_or_default("u_eq", _numeric("u_eq", self.u_eq), m)
        y_eq = (
            _finite("C_s x_eq + D_s u_eq", lambda: Cs @ x_eq + Ds @ u_eq)
            if self.y_eq is None
            else vec_or_default("y_eq", _numeric("y_eq", self.y_eq), q)
        )
        if not isinstance(self.anti_windup, str) or self.anti_windup not in ANTI_WINDUP:
            raise InvalidOptionError(
                f"anti_windup must be one of {ANTI_WINDUP}, got {self.anti_windup!r}."
            )
        lo, hi, sat = _limits(self.u_min, self.u_max, m)
        if self.anti_windup != "none" and not sat:
            raise InvalidOptionError(
                f"anti_windup={self.anti_windup!r} needs actuator limits: give u_min and/or "
                "u_max, or use anti_windup='none'."
            )
        if self.Kb is None:
            Kb = _finite("-pinv(Kz)", lambda: -np.linalg.pinv(Kz))
        else:
            if self.anti_windup != "back-calculation":
                raise InvalidOptionError(
                    "Kb is the back-calculation gain; pass it only with "
                    "anti_windup='back-calculation'."
                )
            Kb = matrix("Kb", self.Kb, (q, m))
        set_ = object.__setattr__
        for name, val in (
            ("Kx", Kx),
            ("Kz", Kz),
            ("C_s", Cs),
            ("D_s", Ds),
            ("x_eq", x_eq),
            ("u_eq", u_eq),
            ("y_eq", y_eq),
            ("u_min", lo),
            ("u_max", hi),
            ("Kb", Kb),
        ):
            set_(self, name, val)
        set_(self, "states", make_names("state", self.states, n, "x"))
        set_(self, "inputs", make_names("input", self.inputs, m, "u"))
        set_(self, "references", make_names("reference", self.references, q, "r"))
        # negated so that x @ _XT = [-Kx x, -C_s x] and z @ _KzT = -Kz z (fewer operations)
        set_(self, "_XT", ro(-np.hstack([Kx.T, Cs.T])))
        set_(self, "_KzT", ro(-Kz.T))
        set_(self, "_KxT", ro(-Kx.T))
        if self.measured_index is None:
            set_(self, "_midx", None)
        else:
            midx = _index_tuple(self.measured_index, q)
            if len(midx) != q or any(i < 0 for i in midx):
                raise DimensionError(
                    f"measured_index must give {q} non-negative positions of the tracked "
                    f"outputs in y, got {self.measured_index!r}."
                )
            set_(self, "measured_index", midx)
            set_(self, "_midx", frozen(np.array(midx, dtype=np.intp)))
        set_(self, "_DsT", ro(Ds.T))
        set_(self, "_KbT", ro(Kb.T))
        set_(self, "_negKz", ro(-Kz))
        set_(self, "_c0", _finite("u_eq + Kx x_eq", lambda: u_eq + Kx @ x_eq))
        set_(
            self, "_cy", _finite("y_eq - C_s x_eq - D_s u_eq", lambda: y_eq - Cs @ x_eq - Ds @ u_eq)
        )
        set_(self, "_m", m)
        set_(self, "_lo", lo)
        set_(self, "_hi", hi)
        set_(self, "_has_c0", bool(np.any(self._c0 != 0.0)))
        set_(self, "_has_cy", bool(np.any(self._cy != 0.0)))
        set_(self, "_has_D", bool(np.any(Ds != 0.0)))
        set_(self, "_sat", sat)
        set_(self, "_mode", ANTI_WINDUP.index(self.anti_windup))

    def kernel_data(self) -> tuple[Any, ...]:
        """The arrays of :func:`rotorlab.laws.kernels.integral_feedback_step` (``p``)."""
        from rotorlab.sim.kernels import readonly

        midx = readonly(() if self._midx is None else self._midx, np.int64)
        return (
            self._XT,
            self._KzT,
            self._c0,
            self._cy,
            self._DsT,
            self._KbT,
            self._negKz,
            self._lo,
            self._hi,
            midx,
            int(self._m),
            int(self.nin),
            bool(self._sat),
            bool(self._has_c0),
            bool(self._has_cy),
            int(self._mode),
            bool(self._has_D),
        )

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled ``step`` and, with ``measured_index``, ``step_measured``
        (:mod:`rotorlab.laws.kernels`: ``integral_feedback_*``); state the integrators z."""
        from rotorlab.sim.kernels import Kernel, state_rows

        functions = {
            "step": "rotorlab.laws.kernels:integral_feedback_step",
            "estimate": "rotorlab.laws.kernels:no_state_estimate",
        }
        if self._midx is not None:
            functions["step_measured"] = "rotorlab.laws.kernels:integral_feedback_step_measured"
        return Kernel(
            functions=functions,
            data=self.kernel_data(),
            state=state_rows(ctx.n_runs, self.init().z),
            label="IntegralStateFeedback",
        )

    @classmethod
    def from_system(
        cls,
        sys: StateSpace,
        Kx: ArrayLike,
        Kz: ArrayLike,
        outputs: Sequence[str] | None = None,
        *,
        x_eq: ArrayLike | None = None,
        u_eq: ArrayLike | None = None,
        u_min: ArrayLike | None = None,
        u_max: ArrayLike | None = None,
        anti_windup: str = "none",
        Kb: ArrayLike | None = None,
    ) -> IntegralStateFeedback:
        """Build from a discrete plant and the tracked output names (default all).

        Raises DomainError for a continuous plant (its integrator is z' = y - r, a
        different law): discretize first.
        """
        require_discrete(sys, "IntegralStateFeedback")
        names = list(sys.outputs) if outputs is None else list(outputs)
        idx = sys.output_index(names)
        return cls(
            Kx,
            Kz,
            sys.C[idx, :],
            sys.D[idx, :],
            x_eq=x_eq,
            u_eq=u_eq,
            u_min=u_min,
            u_max=u_max,
            anti_windup=anti_windup,
            Kb=Kb,
            measured_index=idx,
            states=sys.states,
            inputs=sys.inputs,
            references=[f"{y}_ref" for y in names],
        )

    @property
    def nin(self) -> int:
        """Size of the state fed back."""
        return self._XT.shape[0]

    @property
    def nref(self) -> int:
        """Number of tracked outputs (integrators)."""
        return self._KzT.shape[0]

    @property
    def nout(self) -> int:
        """Number of commands."""
        return self._m

    def init(self, z0: ArrayLike | None = None) -> IntegralState:
        """Integrators at ``z0`` (default zeros; may carry batch dimensions)."""
        if z0 is None:
            return IntegralState(np.zeros(self.nref))
        z = np.array(z0, dtype=float)
        if z.ndim == 0 or z.shape[-1] != self.nref:
            raise DimensionError(f"z0 must have shape (..., {self.nref}), got {z.shape}.")
        return IntegralState(z)

    def step(
        self, state: IntegralState, x: np.ndarray, r: np.ndarray
    ) -> tuple[np.ndarray, IntegralState]:
        """Command for state (or estimate) ``x`` (..., n) and reference ``r`` (..., q)."""
        z = state.z
        m = self._m
        xs = x @ self._XT
        v = xs[..., :m] + z @ self._KzT
        if self._has_c0:
            v = v + self._c0
        e = r + xs[..., m:]
        if self._has_cy:
            e = e - self._cy
        return self._close(z, v, e, self._has_D)

    def step_measured(
        self, state: IntegralState, x: np.ndarray, r: np.ndarray, y: np.ndarray
    ) -> tuple[np.ndarray, IntegralState]:
        """Like :meth:`step`, but integrate the *measured* tracked outputs.

        ``y`` (..., p) is the whole measurement vector; the integrators use
        ``y[..., measured_index]`` instead of ``C_s x + D_s u``, so that with an
        estimate ``x`` an unmodeled constant disturbance is still rejected.
        """
        if self._midx is None:
            raise DomainError(
                "step_measured needs measured_index (the positions of the tracked outputs "
                "in y); build the law with IntegralStateFeedback.from_system(...) or pass "
                "measured_index=..."
            )
        z = state.z
        v = x @ self._KxT + z @ self._KzT
        if self._has_c0:
            v = v + self._c0
        return self._close(z, v, r - y[..., self._midx], False)

    def _close(
        self, z: np.ndarray, v: np.ndarray, e: np.ndarray, add_D: bool
    ) -> tuple[np.ndarray, IntegralState]:
        """Saturate, finish the tracking error e with -D_s u if asked, update z."""
        if not self._sat:
            if add_D:
                e = e - v @ self._DsT
            return v, IntegralState(z + e)
        u = np.minimum(np.maximum(v, self._lo), self._hi)
        if add_D:
            e = e - u @ self._DsT
        if self._mode == 0:
            return u, IntegralState(z + e)
        if self._mode == 1:
            s = (v > self._hi).astype(float) - (v < self._lo)
            push = ((s[..., :, None] * self._negKz) * e[..., None, :] > 0.0).any(axis=-2)
            return u, IntegralState(np.where(push, z, z + e))
        return u, IntegralState(z + e + (u - v) @ self._KbT)


def _numeric(name: str, value: ArrayLike | None) -> np.ndarray | None:
    """``value`` as a float array (None kept), refusing non-numbers with a RotorlabError
    that names the argument (before :func:`~rotorlab.laws.base.vec_or_default` /
    :func:`~rotorlab.laws.base.limits` cast it)."""
    return None if value is None else real_array(name, value)


def _limits(
    u_min: ArrayLike | None, u_max: ArrayLike | None, m: int
) -> tuple[np.ndarray, np.ndarray, bool]:
    return limits(_numeric("u_min", u_min), _numeric("u_max", u_max), m)


def _index_tuple(value: object, q: int) -> tuple[int, ...]:
    """``measured_index`` as a tuple of ints, or DimensionError saying what to pass."""
    bad = DimensionError(
        f"measured_index must be a sequence of {q} non-negative integer positions of the "
        f"tracked outputs in y, got {value!r}."
    )
    if isinstance(value, (str, bytes)):
        raise bad
    try:
        items = list(value)  # type: ignore[call-overload]
    except TypeError:
        raise bad from None
    out = []
    for i in items:
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)):
            raise bad
        out.append(int(i))
    return tuple(out)


def _finite(what: str, compute: Callable[[], np.ndarray]) -> np.ndarray:
    """``ro(compute())``, or NonFiniteError when the law's offsets overflow the float range
    (gains and equilibria that are finite but huge, e.g. 1e300)."""
    with np.errstate(all="ignore"):
        try:
            a = np.asarray(compute(), dtype=float)
        except np.linalg.LinAlgError:
            a = np.full(1, np.nan)
    if not np.all(np.isfinite(a)):
        raise NonFiniteError(
            f"{what} is not finite (the gains or equilibria are too large for floats); "
            "scale the states and inputs so that the gains are moderate."
        )
    return ro(a)
