"""Quaternion attitude control and estimation (reference 000, sections VIII-IX).

000 controls the attitude of the EAGLE on its *reduced* linear model: the vector part
``(q1, q2, q3)`` of the attitude quaternion (``q0 = sqrt(1 - |q_v|²) > 0`` is dropped),
the body rates and the differential motor speeds, linearized at hover
(:meth:`rotorlab.models.EagleQuadcopter.attitude_model`). Two runtime parts carry that
design to any attitude, yaw included:

- :class:`QuaternionKalman`, an estimator: the steady-state Kalman filter of the reduced
  model (gyro bias as extra states, 000's bias rejection), written *multiplicatively*:
  the attitude estimate is a unit quaternion, the measured attitude enters as the
  error quaternion ``q̂⁻* ⊗ q_m`` and the correction and the prediction rotate ``q̂`` in
  the body frame. About ``q̂ = (1, 0, 0, 0)`` this is exactly the linear filter to first
  order; away from it, it is the same filter in the body frame, so a yaw of 180° (where
  ``q`` and ``-q`` swap) is no different from hover.
- :class:`QuaternionAttitudeFeedback`, a controller: 000's RC references (roll and pitch
  angles, yaw rate, throttle) to a reference quaternion (yaw integrated from the stick,
  000's Euler-to-quaternion formulas, canonicalized ``q_r0 >= 0``: "going around the long
  way"), the error quaternion ``q_e = q_r* ⊗ q̂`` canonicalized (000: "use the scalar part
  of q_e to regularise its vector part"), LQR or LQI feedback on ``(q_e,v, rest of x̂)``
  and 000's mixer to the motor signals.

Sign conventions (docs/conventions.md): scalar-first Hamilton quaternions, active body ->
world; ``u = -Kx x - Kz z`` with ``z+ = z + r - y_s`` (here ``r = 0`` and ``y_s = q_e,v``,
so ``z+ = z - q_e,v``), the closed loop ``A - B K`` of :func:`rotorlab.design.lqi`;
estimator error dynamics ``A - L C``. The error is taken in the *body* frame
(``q_r* ⊗ q``, not 000's ``q ⊗ q_r*``): its vector part obeys ``q̇_e,v ≈ ½ ω`` with the
body rates ``ω`` of the design model whatever the heading, where the world-frame error
would be rotated by the yaw.

The arithmetic of both steps is written once, in :func:`attitude_feedback_core`,
:func:`quaternion_kalman_correct`, :func:`quaternion_kalman_predict` and
:func:`quaternion_increment`, as loops over
fixed-size rows: the NumPy laws call them on columns of the batch, the compiled loop
compiles them for one row (:mod:`rotorlab.laws.attitude_kernels`), so both evaluate the
same expressions in the same order.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.errors import DimensionError, InvalidOptionError, ParameterError
from rotorlab.laws.base import matrix, positive_seconds, require_discrete, ro
from rotorlab.laws.observer import EstimatorState
from rotorlab.linear.statespace import StateSpace, require_statespace

__all__ = [
    "EAGLE_MIXER",
    "RC_REFERENCES",
    "QuaternionAttitudeFeedback",
    "QuaternionKalman",
    "attitude_feedback_core",
    "quaternion_increment",
    "quaternion_kalman_correct",
    "quaternion_kalman_predict",
]

#: 000's mixer "Signals to motors": ``v = EAGLE_MIXER @ (c, u_x, u_y, u_z)``, i.e.
#: ``v1 = c + ux + uy - uz``, ``v2 = c + ux - uy + uz``, ``v3 = c - ux + uy + uz``,
#: ``v4 = c - ux - uy - uz`` (:meth:`rotorlab.models.EagleQuadcopter.mix`).
EAGLE_MIXER = ro(
    np.array(
        [
            [1.0, 1.0, 1.0, -1.0],
            [1.0, 1.0, -1.0, 1.0],
            [1.0, -1.0, 1.0, 1.0],
            [1.0, -1.0, -1.0, -1.0],
        ]
    )
)
#: The RC references of 000 in the order the controller takes them (SI units).
RC_REFERENCES = ("roll", "pitch", "yaw_rate", "throttle")

_TWO_PI = 2.0 * np.pi


# ============================================================================ one source
def attitude_feedback_core(Kx, Kz, mixer, dt, gate2, ff, s, x, r, s_new, u, w):  # type: ignore[no-untyped-def]
    """One step of :class:`QuaternionAttitudeFeedback` for one row (or columns of a batch).

    ``s = (ψ_r, z1..z_nz)`` the state, ``x = (q̂0..q̂3, x_rest)`` the estimate, ``r = (φ_r,
    θ_r, ψ̇_r, c)``; ``gate2`` the squared norm of ``q_e,v`` below which the integrators
    run (2 or more: always), ``ff`` 1.0 to subtract the reference body rates from the
    first three entries of ``x_rest`` (0.0: not); writes ``s_new`` (may be ``s``: every
    read comes first), the command ``u`` (``mixer @ (c, u_x, u_y, u_z)``) and uses ``w``
    (``3 + len(x_rest)`` entries) as work space. Plain arithmetic on indexable rows:
    scalars in the compiled kernel, arrays of the batch in NumPy.
    """
    nz = Kz.shape[1]
    ne = Kx.shape[1]
    psi = s[0]
    # reference quaternion from the Euler angles (000 "Euler angles to quaternions")
    cf, sf = np.cos(0.5 * r[0]), np.sin(0.5 * r[0])
    ct, st = np.cos(0.5 * r[1]), np.sin(0.5 * r[1])
    cp, sp = np.cos(0.5 * psi), np.sin(0.5 * psi)
    a0 = cf * ct * cp + sf * st * sp
    a1 = sf * ct * cp - cf * st * sp
    a2 = cf * st * cp + sf * ct * sp
    a3 = cf * ct * sp - sf * st * cp
    g = 1.0 - 2.0 * (a0 < 0.0)  # canonical q_r (000: q_r0 > 0)
    a0, a1, a2, a3 = g * a0, g * a1, g * a2, g * a3
    # error quaternion q_e = q_r* ⊗ q̂ (body frame), canonical (q_e0 >= 0)
    b0, b1, b2, b3 = x[0], x[1], x[2], x[3]
    e0 = a0 * b0 + a1 * b1 + a2 * b2 + a3 * b3
    g = 1.0 - 2.0 * (e0 < 0.0)
    w[0] = g * (a0 * b1 - a1 * b0 - a2 * b3 + a3 * b2)
    w[1] = g * (a0 * b2 + a1 * b3 - a2 * b0 - a3 * b1)
    w[2] = g * (a0 * b3 - a1 * b2 + a2 * b1 - a3 * b0)
    for j in range(3, ne):
        w[j] = x[j + 1]
    # reference body rates of a turn at ψ̇_r with φ_r, θ_r held (ZYX kinematics)
    yr = ff * r[2]
    w[3] = w[3] + yr * (2.0 * st * ct)
    w[4] = w[4] - yr * (2.0 * sf * cf) * (ct * ct - st * st)
    w[5] = w[5] - yr * (cf * cf - sf * sf) * (ct * ct - st * st)
    # torque signals u_t = -Kx (q_e,v, x_rest) - Kz z
    t0 = 0.0 * psi
    t1 = 0.0 * psi
    t2 = 0.0 * psi
    for j in range(ne):
        t0 = t0 - Kx[0, j] * w[j]
        t1 = t1 - Kx[1, j] * w[j]
        t2 = t2 - Kx[2, j] * w[j]
    for j in range(nz):
        t0 = t0 - Kz[0, j] * s[1 + j]
        t1 = t1 - Kz[1, j] * s[1 + j]
        t2 = t2 - Kz[2, j] * s[1 + j]
    # 000's mixer
    c = r[3]
    for i in range(mixer.shape[0]):
        u[i] = mixer[i, 0] * c + mixer[i, 1] * t0 + mixer[i, 2] * t1 + mixer[i, 3] * t2
    # integrators z+ = z + (0 - q_e,v) while |q_e,v|² <= gate2, and the yaw reference,
    # wrapped to [-π, π)
    on = 1.0 * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2] <= gate2)
    for j in range(nz):
        s_new[1 + j] = s[1 + j] - on * w[j]
    p = psi + dt * r[2]
    p = p - _TWO_PI * np.floor((p + np.pi) / _TWO_PI)
    s_new[0] = p + _TWO_PI * (p < -np.pi)  # the quotient rounds up one ulp below π


def quaternion_kalman_correct(M, C, s, y, out, w, dq):  # type: ignore[no-untyped-def]
    """The correction of :class:`QuaternionKalman` for one row (then :func:`quaternion_increment`).

    ``s = (q̂0..q̂3, x_rest)`` the prediction, ``y = (q_m0..q_m3, y_rest)`` the
    measurement; ``M`` the filter gain ``(3 + n_rest, 3 + p_rest)``, ``C`` the rest's
    output map ``(p_rest, n_rest)``. Writes the corrected ``x_rest`` into ``out[4:]`` (not
    ``s``) and the attitude correction ``δ_q`` into ``dq`` (3); ``w`` (``3 + p_rest``) is
    work space holding the innovation. ``quaternion_increment(s, dq, out)`` completes
    ``x̂[k|k]``.
    """
    a0, a1, a2, a3 = s[0], s[1], s[2], s[3]
    b0, b1, b2, b3 = y[0], y[1], y[2], y[3]
    nb = np.sqrt(b0 * b0 + b1 * b1 + b2 * b2 + b3 * b3)
    # attitude innovation: vector part of q̂⁻* ⊗ q_m / |q_m|, canonical
    e0 = a0 * b0 + a1 * b1 + a2 * b2 + a3 * b3
    g = (1.0 - 2.0 * (e0 < 0.0)) / nb
    w[0] = g * (a0 * b1 - a1 * b0 - a2 * b3 + a3 * b2)
    w[1] = g * (a0 * b2 + a1 * b3 - a2 * b0 - a3 * b1)
    w[2] = g * (a0 * b3 - a1 * b2 + a2 * b1 - a3 * b0)
    p, n = C.shape
    for i in range(p):
        acc = y[4 + i]
        for j in range(n):
            acc = acc - C[i, j] * s[4 + j]
        w[3 + i] = acc
    # correction: δ = M w; x_rest += δ_rest (q̂ = q̂⁻ ⊗ (1, δ_q): quaternion_increment)
    d1 = 0.0 * a0
    d2 = 0.0 * a0
    d3 = 0.0 * a0
    for j in range(3 + p):
        d1 = d1 + M[0, j] * w[j]
        d2 = d2 + M[1, j] * w[j]
        d3 = d3 + M[2, j] * w[j]
    for i in range(n):
        acc = s[4 + i]
        for j in range(3 + p):
            acc = acc + M[3 + i, j] * w[j]
        out[4 + i] = acc
    dq[0] = d1
    dq[1] = d2
    dq[2] = d3


def quaternion_kalman_predict(Aq, Ar, Bq, Br, x, u, out, dq):  # type: ignore[no-untyped-def]
    """The prediction of :class:`QuaternionKalman` from ``x = x̂[k|k]`` (then the increment).

    The rotation increment in the body frame ``Δ = Aq x_rest + Bq u`` (the quaternion rows
    of the discrete model) goes to ``dq``; ``x_rest+ = Ar x_rest + Br u`` to ``out[4:]``
    (not ``x``). ``quaternion_increment(x, dq, out)`` turns ``q̂`` into ``q̂ ⊗ (1, Δ)``
    normalized, completing ``x̂[k+1|k]``.
    """
    n = Ar.shape[0]
    m = Br.shape[1]
    a0 = x[0]  # (its type: a scalar, or a column of the batch)
    d1 = 0.0 * a0
    d2 = 0.0 * a0
    d3 = 0.0 * a0
    for j in range(n):
        d1 = d1 + Aq[0, j] * x[4 + j]
        d2 = d2 + Aq[1, j] * x[4 + j]
        d3 = d3 + Aq[2, j] * x[4 + j]
    for j in range(m):
        d1 = d1 + Bq[0, j] * u[j]
        d2 = d2 + Bq[1, j] * u[j]
        d3 = d3 + Bq[2, j] * u[j]
    for i in range(n):
        acc = 0.0 * a0
        for j in range(n):
            acc = acc + Ar[i, j] * x[4 + j]
        for j in range(m):
            acc = acc + Br[i, j] * u[j]
        out[4 + i] = acc
    dq[0] = d1
    dq[1] = d2
    dq[2] = d3


def quaternion_increment(q, dq, out):  # type: ignore[no-untyped-def]
    """``out[0:4] = q ⊗ (1, dq) / |q ⊗ (1, dq)|``: ``q`` (its first 4 entries) turned by the
    small body-frame rotation whose quaternion vector part is ``dq`` (3). ``out`` may not
    alias ``q``."""
    a0, a1, a2, a3 = q[0], q[1], q[2], q[3]
    d1, d2, d3 = dq[0], dq[1], dq[2]
    c0 = a0 - a1 * d1 - a2 * d2 - a3 * d3
    c1 = a0 * d1 + a1 + a2 * d3 - a3 * d2
    c2 = a0 * d2 - a1 * d3 + a2 + a3 * d1
    c3 = a0 * d3 + a1 * d2 - a2 * d1 + a3
    nc = np.sqrt(c0 * c0 + c1 * c1 + c2 * c2 + c3 * c3)
    out[0] = c0 / nc
    out[1] = c1 / nc
    out[2] = c2 / nc
    out[3] = c3 / nc


def _columns(a: np.ndarray) -> np.ndarray:
    """The last axis first, so that ``a[j]`` is entry j of every row of the batch."""
    return np.moveaxis(np.asarray(a, dtype=float), -1, 0)


def _batch(*arrays: np.ndarray) -> tuple[int, ...]:
    return np.broadcast_shapes(*(np.shape(a)[:-1] for a in arrays))


# ============================================================================ estimator
def _check_reduced(sys: StateSpace) -> None:
    """The structure QuaternionKalman needs of its linear model (raises with the fix)."""
    n, p = sys.nstates, sys.noutputs
    if n < 4 or p < 3:
        raise DimensionError(
            "QuaternionKalman needs a model whose first 3 states and outputs are the "
            f"quaternion vector part (q1, q2, q3) and at least one more state; got {n} "
            f"states and {p} outputs."
        )
    A, C, D = sys.A, sys.C, sys.D
    problems = []
    if not np.array_equal(A[:3, :3], np.eye(3)):
        problems.append("A[:3, :3] must be the identity (q_v integrates body rates only)")
    if np.any(A[3:, :3] != 0.0):
        problems.append("A[3:, :3] must be zero (nothing else depends on the attitude)")
    if not np.array_equal(C[:3, :3], np.eye(3)) or np.any(C[:3, 3:] != 0.0):
        problems.append("the first 3 outputs must be the states q1, q2, q3 (C[:3] = [I 0])")
    if np.any(C[3:, :3] != 0.0):
        problems.append("the other outputs must not depend on q1..q3 (C[3:, :3] = 0)")
    if np.any(D != 0.0):
        problems.append("D must be zero")
    if problems:
        raise DimensionError(
            "QuaternionKalman's model is not a reduced attitude model: "
            + "; ".join(problems)
            + ". Build it with EagleQuadcopter.attitude_model (and "
            "rotorlab.linear.with_output_disturbance for sensor biases), then discretize."
        )


@dataclass(frozen=True, eq=False)
class QuaternionKalman:
    """Steady-state Kalman filter of a reduced attitude model, multiplicative in q (000).

    Parameters
    ----------
    sys : StateSpace
        The discrete reduced model the gain was designed on: states ``(q1, q2, q3,
        x_rest)``, outputs ``(q1, q2, q3, y_rest)``, with the structure of 000's attitude
        model (``A[:3, :3] = I``, ``A[3:, :3] = 0``, the first outputs the quaternion
        vector part, ``D = 0``; checked). Gyro biases are extra states
        (:func:`rotorlab.linear.with_output_disturbance` on the rate outputs).
    M : (n, p) array_like
        Filter gain of :func:`rotorlab.design.kalman` (``design.M``) for ``sys``.

    Notes
    -----
    The estimator measures ``y = (q_m0, q_m1, q_m2, q_m3, y_rest)``: the full attitude
    quaternion (normalized here; ``q`` and ``-q`` give the same estimate) and the other
    outputs of ``sys``; its estimate is ``x̂ = (q̂0, q̂1, q̂2, q̂3, x_rest)``, one entry more
    than ``sys`` has states. One step (current form, 000's ``x̂[k|k]``)::

        e_q  = vec(q̂⁻* ⊗ q_m) / |q_m|   (sign of its scalar part made >= 0)
        e_r  = y_rest - C_rest x̂_rest⁻
        δ    = M (e_q, e_r)
        q̂    = q̂⁻ ⊗ (1, δ_q) / |.|,     x̂_rest = x̂_rest⁻ + δ_rest      (estimate)
        Δ    = A_q,rest x̂_rest + B_q u                                    (body increment)
        q̂⁺   = q̂ ⊗ (1, Δ) / |.|,        x̂_rest⁺ = A_rest x̂_rest + B_rest u (predict)

    About ``q̂ = (1, 0, 0, 0)`` this is the linear SteadyStateKalman of ``sys`` to first
    order in the attitude (tested); the state is the prediction ``(q̂⁻, x̂_rest⁻)``
    (:class:`~rotorlab.laws.observer.EstimatorState`). A zero or non-finite measured
    quaternion gives a non-finite estimate (the simulation ends the run as diverged).
    Only the current form exists: the predictor form would feed back an estimate one
    step older for no gain here (D = 0, so there is no algebraic loop to avoid).
    """

    sys: StateSpace
    M: ArrayLike
    form: str = "current"
    _parts: tuple[np.ndarray, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        s = require_discrete(require_statespace("QuaternionKalman", self.sys), "QuaternionKalman")
        if self.form != "current":
            raise InvalidOptionError(
                f"QuaternionKalman has the current form only (x̂[k|k]), got form={self.form!r}."
            )
        _check_reduced(s)
        M = matrix("M", self.M, (s.nstates, s.noutputs))
        object.__setattr__(self, "M", M)
        A, B, C = s.A, s.B, s.C
        object.__setattr__(
            self,
            "_parts",
            (ro(A[:3, 3:]), ro(A[3:, 3:]), ro(B[:3]), ro(B[3:]), ro(C[3:, 3:])),
        )

    # ------------------------------------------------------------------ sizes, names
    @property
    def nstates(self) -> int:
        """Size of the estimate ``(q̂0..q̂3, x_rest)``: the model's states plus one."""
        return self.sys.nstates + 1

    @property
    def ninputs(self) -> int:
        """Number of commands u (the model's inputs)."""
        return self.sys.ninputs

    @property
    def noutputs(self) -> int:
        """Size of the measurement ``(q_m0..q_m3, y_rest)``: the model's outputs plus one."""
        return self.sys.noutputs + 1

    @property
    def estimate_needs_u(self) -> bool:
        """False: the model has D = 0."""
        return False

    @property
    def states(self) -> tuple[str, ...]:
        """Names of the estimate: ``q0..q3`` then the model's other states."""
        return ("q0", "q1", "q2", "q3", *self.sys.states[3:])

    @property
    def measurements(self) -> tuple[str, ...]:
        """Names of the measurement: ``q0..q3`` then the model's other outputs."""
        return ("q0", "q1", "q2", "q3", *self.sys.outputs[3:])

    def parts(self) -> tuple[np.ndarray, ...]:
        """``(Aq, Ar, Bq, Br, C_rest, M)``: the arrays of the step (read-only)."""
        return (*self._parts, self.M)

    # ------------------------------------------------------------------ protocol
    def init(self, x0: ArrayLike | None = None) -> EstimatorState:
        """Initial prediction: ``x0 = (q0..q3, x_rest)`` (default identity, zeros)."""
        n = self.nstates
        if x0 is None:
            x = np.zeros(n)
            x[0] = 1.0
            return EstimatorState(x)
        x = np.array(x0, dtype=float)
        if x.shape[-1:] != (n,):
            raise DimensionError(f"x0 must have {n} entries (q0..q3, {self.sys.states[3:]}).")
        return EstimatorState(x)

    def estimate(self, state: EstimatorState, y: np.ndarray) -> np.ndarray:
        """The filtered estimate ``x̂[k|k]`` (class docstring)."""
        x = np.asarray(state.x, dtype=float)
        shape = _batch(x, y)
        out = np.empty((self.nstates, *shape))
        w = np.empty((self.sys.noutputs, *shape))
        C, M = self._parts[4], self.M
        xs = np.broadcast_to(x, (*shape, self.nstates))
        ys = np.broadcast_to(np.asarray(y, dtype=float), (*shape, self.noutputs))
        dq = np.empty((3, *shape))
        with np.errstate(divide="ignore", invalid="ignore"):  # a zero q_m: NaN, documented
            quaternion_kalman_correct(M, C, _columns(xs), _columns(ys), out, w, dq)
            quaternion_increment(_columns(xs), dq, out)
        return np.moveaxis(out, 0, -1)

    def predict(self, state: EstimatorState, y: np.ndarray, u: np.ndarray) -> EstimatorState:
        """``x̂[k+1|k]`` from the filtered estimate and the applied ``u``."""
        xk = self.estimate(state, y)
        return EstimatorState(self._propagate(xk, u))

    def step(
        self, state: EstimatorState, y: np.ndarray, u: np.ndarray
    ) -> tuple[np.ndarray, EstimatorState]:
        """``(x̂[k|k], state at k+1)``."""
        xk = self.estimate(state, y)
        return xk, EstimatorState(self._propagate(xk, u))

    def estimate_of(self, state: EstimatorState) -> np.ndarray:
        """The prediction ``x̂[k|k-1]`` held in ``state``."""
        return state.x

    def _propagate(self, xk: np.ndarray, u: np.ndarray) -> np.ndarray:
        shape = _batch(xk, u)
        Aq, Ar, Bq, Br = self._parts[:4]
        out = np.empty((self.nstates, *shape))
        xs = np.broadcast_to(xk, (*shape, self.nstates))
        us = np.broadcast_to(np.asarray(u, dtype=float), (*shape, self.ninputs))
        dq = np.empty((3, *shape))
        quaternion_kalman_predict(Aq, Ar, Bq, Br, _columns(xs), _columns(us), out, dq)
        quaternion_increment(_columns(xs), dq, out)
        return np.moveaxis(out, 0, -1)

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled filter (:mod:`rotorlab.laws.attitude_kernels`), same expressions."""
        from rotorlab.sim.kernels import Kernel, state_rows

        return Kernel(
            functions={
                "estimate": "rotorlab.laws.attitude_kernels:quaternion_kalman_estimate",
                "predict": "rotorlab.laws.attitude_kernels:quaternion_kalman_advance",
                "estimate_of": "rotorlab.laws.kernels:gain_estimate_of",
            },
            data=self.parts(),
            state=state_rows(ctx.n_runs, self.init().x),
            label="QuaternionKalman",
        )


# ============================================================================ controller
@dataclass(frozen=True, eq=False)
class QuaternionAttitudeFeedback:
    """000's attitude law: RC sticks to a reference quaternion, LQR/LQI, the mixer.

    Parameters
    ----------
    Kx : (3, ne) array_like
        Gain on ``(q_e1, q_e2, q_e3, x_rest)``: the error quaternion's vector part and the
        estimate's entries after its quaternion (body rates, motor speeds; zero columns
        for bias states). ``nin = ne + 1`` (the estimate carries the full quaternion).
    dt : float
        Law period in s (the yaw reference integrates the yaw-rate stick with it).
    Kz : (3, 3) array_like, optional
        Gain on the integrators of ``q_e,v`` (LQI, :func:`rotorlab.design.lqi` on the
        outputs q1, q2, q3); None: LQR to the reference attitude, no integrators.
    mixer : (nout, 4) array_like, optional
        ``u = mixer @ (c, u_x, u_y, u_z)``; default :data:`EAGLE_MIXER` (000's mixer).
    psi0 : float
        Initial yaw reference in rad (the heading at take-off).
    inputs : sequence of str, optional
        Names of the commands (default ``v1..v<nout>``).
    integrate_within : float, optional
        Conditional integration: the integrators run only while the error angle is below
        this (rad), so a reference step does not wind them up (the error of a step is
        handled by the proportional part; a disturbance leaves a small error that is
        integrated away). None (default): every step, 000's plain LQI.
    rate_feedforward : bool
        Feed back ``ω̂ - ω_r`` instead of ``ω̂``, with ``ω_r = ψ̇_r (-sin θ_r, sin φ_r cos
        θ_r, cos φ_r cos θ_r)`` the body rates of the commanded turn (ZYX kinematics with
        φ_r, θ_r held), so a yaw-rate stick is tracked without a lag (default False:
        000's law, which regulates the rates to zero). The first three entries of
        ``x_rest`` must be the body rates (as in :meth:`EagleQuadcopter.attitude_model`).

    The reference is ``r = (φ_r, θ_r, ψ̇_r, c)``: roll and pitch angles (rad), yaw rate
    (rad/s) and the common throttle signal (relative, as the mixer's ``c``), 000's RC
    signals in SI units. The state is ``(ψ_r, z1, z2, z3)`` (``(ψ_r,)`` without Kz). One
    step at time k::

        q_r = euler(φ_r, θ_r, ψ_r[k]) canonical (q_r0 >= 0)   (000's formulas, ZYX)
        q_e = q_r* ⊗ q̂ canonical (q_e0 >= 0)                  (body-frame error)
        (u_x, u_y, u_z) = -Kx (q_e,v, x_rest [- ω_r]) - Kz z
        u = mixer @ (c, u_x, u_y, u_z)
        z+ = z - q_e,v [while the error angle < integrate_within]
        ψ_r+ = ψ_r + dt ψ̇_r wrapped to [-π, π)

    The command is not limited here: put the motor limits on the enclosing
    :class:`~rotorlab.laws.OutputFeedback` (``u_min``, ``u_max``). The integrators have
    no anti-windup: a long saturation winds them up (000 has none either).
    """

    Kx: ArrayLike
    dt: float
    Kz: ArrayLike | None = None
    mixer: ArrayLike | None = None
    psi0: float = 0.0
    inputs: Sequence[str] | None = None
    integrate_within: float | None = None
    rate_feedforward: bool = False
    _Kz: np.ndarray = field(init=False, repr=False)
    _gate2: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        Kx = matrix("Kx", self.Kx, (3, None))
        if Kx.shape[1] < 6:
            raise DimensionError(
                "Kx needs at least the columns of q_e1..q_e3 and of the body rates (the first "
                f"3 entries of the estimate after its quaternion), got shape {Kx.shape}."
            )
        set_(self, "Kx", Kx)
        set_(self, "dt", positive_seconds("dt", self.dt))
        Kz = np.zeros((3, 0)) if self.Kz is None else matrix("Kz", self.Kz, (3, 3))
        set_(self, "_Kz", ro(Kz))
        if self.Kz is not None:
            set_(self, "Kz", Kz)
        mixer = EAGLE_MIXER if self.mixer is None else matrix("mixer", self.mixer, (None, 4))
        set_(self, "mixer", mixer)
        psi0 = float(self.psi0)
        if not np.isfinite(psi0):
            raise ParameterError(f"psi0 must be a finite angle in rad, got {self.psi0!r}.")
        set_(self, "psi0", psi0)
        if self.integrate_within is None:
            gate2 = 2.0  # |q_e,v|² <= 1 always: integrate every step
        else:
            lim = float(self.integrate_within)
            if not (np.isfinite(lim) and 0.0 < lim <= np.pi):
                raise ParameterError(
                    f"integrate_within must be an error angle in (0, π] rad, got {lim!r}."
                )
            gate2 = float(np.sin(0.5 * lim) ** 2)
        set_(self, "_gate2", gate2)
        if not isinstance(self.rate_feedforward, (bool, np.bool_)):
            raise ParameterError(
                f"rate_feedforward must be True or False, got {self.rate_feedforward!r}."
            )
        set_(self, "rate_feedforward", bool(self.rate_feedforward))
        if self.inputs is not None:
            names = tuple(self.inputs)
            if len(names) != mixer.shape[0]:
                raise DimensionError(
                    f"inputs names {len(names)} commands, the mixer has {mixer.shape[0]} rows."
                )
            set_(self, "inputs", names)

    @property
    def nin(self) -> int:
        """Size of the estimate ``(q̂0..q̂3, x_rest)``."""
        return int(self.Kx.shape[1]) + 1  # type: ignore[union-attr]

    @property
    def nref(self) -> int:
        """4: ``(φ_r, θ_r, ψ̇_r, c)``."""
        return 4

    @property
    def nout(self) -> int:
        """Number of motor commands (rows of the mixer)."""
        return int(self.mixer.shape[0])  # type: ignore[union-attr]

    @property
    def references(self) -> tuple[str, ...]:
        """Names of r: :data:`RC_REFERENCES`."""
        return RC_REFERENCES

    @property
    def command_names(self) -> tuple[str, ...]:
        """Names of u (``inputs`` or ``v1..v<nout>``)."""
        if self.inputs is not None:
            return tuple(self.inputs)
        return tuple(f"v{i + 1}" for i in range(self.nout))

    @property
    def _ff(self) -> float:
        return 1.0 if self.rate_feedforward else 0.0

    @property
    def integration_gate(self) -> float:
        """The squared norm of ``q_e,v`` up to which the integrators run (2.0: always)."""
        return self._gate2

    @property
    def integrator_gain(self) -> np.ndarray:
        """``Kz`` as used by the step: (3, 3), or (3, 0) without integrators (read-only)."""
        return self._Kz

    @property
    def integrators(self) -> int:
        """Number of integrators (3 with Kz, else 0)."""
        return int(self._Kz.shape[1])

    def init(self) -> np.ndarray:
        """``(ψ_r, z)``: the initial heading and zero integrators."""
        s = np.zeros(1 + self.integrators)
        s[0] = self.psi0
        return s

    def reference_quaternion(self, state: np.ndarray, r: ArrayLike) -> np.ndarray:
        """The canonical reference quaternion the step uses for ``state`` and sticks ``r``."""
        from rotorlab.rotation import from_euler

        ra = np.asarray(r, dtype=float)
        q = from_euler(ra[..., 0], ra[..., 1], np.asarray(state)[..., 0])
        return np.where(q[..., :1] < 0.0, -q, q)  # the step's rule: flip when q_r0 < 0

    def reference_trajectory(self, R: ArrayLike) -> np.ndarray:
        """The reference quaternions ``(T, 4)`` the law uses at each step of sticks ``R``.

        ``R`` (T, 4) is a recorded reference sequence, one row per law step from
        :meth:`init` (e.g. ``SimResult.r``); the yaw reference integrates as in the step.
        For plots and metrics of the attitude error.
        """
        Ra = np.asarray(R, dtype=float)
        if Ra.ndim != 2 or Ra.shape[1] != 4:
            raise DimensionError(
                f"R must be (T, 4) sticks (roll, pitch, yaw_rate, c), got {Ra.shape}."
            )
        psi = np.empty(Ra.shape[0])
        p = self.psi0
        for k in range(Ra.shape[0]):
            psi[k] = p
            p = p + self.dt * Ra[k, 2]
            p = p - _TWO_PI * np.floor((p + np.pi) / _TWO_PI)
            p = p + _TWO_PI * (p < -np.pi)
        return self.reference_quaternion(psi[:, None], Ra)

    def step(self, state: np.ndarray, y: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, Any]:
        """``(u, state')`` for the estimate ``y = (q̂, x_rest)`` and the sticks ``r``."""
        s = np.asarray(state, dtype=float)
        shape = _batch(s, y, r)
        ne = int(self.Kx.shape[1])  # type: ignore[union-attr]
        ss = np.broadcast_to(s, (*shape, s.shape[-1]))
        u = np.empty((self.nout, *shape))
        s_new = np.empty((s.shape[-1], *shape))
        w = np.empty((ne, *shape))
        ys = np.broadcast_to(np.asarray(y, dtype=float), (*shape, self.nin))
        rs = np.broadcast_to(np.asarray(r, dtype=float), (*shape, 4))
        attitude_feedback_core(
            self.Kx, self._Kz, self.mixer, self.dt, self._gate2, self._ff,
            _columns(ss), _columns(ys), _columns(rs), s_new, u, w,
        )  # fmt: skip
        return np.moveaxis(u, 0, -1), np.moveaxis(s_new, 0, -1)

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled step (:mod:`rotorlab.laws.attitude_kernels`), same expressions."""
        from rotorlab.sim.kernels import Kernel, state_rows

        return Kernel(
            functions={
                "step": "rotorlab.laws.attitude_kernels:attitude_feedback_step",
                "estimate": "rotorlab.laws.kernels:no_state_estimate",
            },
            data=(self.Kx, self._Kz, self.mixer, float(self.dt), self._gate2, self._ff),
            state=state_rows(ctx.n_runs, self.init()),
            label="QuaternionAttitudeFeedback",
        )
