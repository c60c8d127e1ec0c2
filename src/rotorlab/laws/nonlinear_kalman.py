"""A constant-gain Kalman filter that predicts with a nonlinear model's own ``f``.

The filter state is ``z = (x̂, d̂)``: the model's ``n`` states and, optionally, constant
biases ``d̂`` on some inputs (the input-disturbance augmentation of 000,
:func:`rotorlab.linear.with_input_disturbance`). One step at time k, for the measurement
``y[k]`` and the applied command ``u[k]``::

    z[k|k]   = z[k|k-1] + M (y[k] - C z[k|k-1])                       (correct)
    x̂[k+1|k] = Φ_dt(x̂[k|k], u[k] + E d̂[k|k]),  d̂[k+1|k] = d̂[k|k]       (predict)

where ``C`` selects the measured states (``y = x[measured]``, zero on the biases),
``E`` puts each bias on its input channel and ``Φ_dt`` is one law period of the model's
continuous dynamics ``ẋ = f(x, u)`` through a :mod:`rotorlab.sim.integrators` object
(default one RK4 step over ``dt``). Observer sign (docs/conventions.md): ``A - L C`` is
the error dynamics of the linearization, with the filter gain ``M`` of
:func:`rotorlab.design.kalman` designed on the augmented linearization at the
operating point.

Why not the linear prediction: a linear model predicts a tilted quadrotor's vertical
acceleration from the thrust alone (``ΔT / m`` instead of ``T cos(tilt) / m - g``, 1.6
m/s² off at 30° and 1.2 g); a filter that trusts its model turns that into velocity
errors near 1 m/s within half a second on an aggressive course.

``u`` is the command that reaches the plant: when an actuator limits the command,
feed the filter the applied one (``OutputFeedback(..., applied=RotorSaturation(m))``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.errors import DimensionError, InvalidOptionError, ParameterError
from rotorlab.laws.base import check_form, matrix, ro
from rotorlab.laws.observer import EstimatorState

__all__ = ["NonlinearPredictionKalman"]


def _indices(kind: str, names: Sequence[str], known: Sequence[str]) -> tuple[int, ...]:
    out = []
    for nm in names:
        if nm not in known:
            raise InvalidOptionError(
                f"unknown {kind} {nm!r}; the model's {kind}s are {tuple(known)}."
            )
        out.append(list(known).index(nm))
    return tuple(out)


@dataclass(frozen=True, eq=False)
class NonlinearPredictionKalman:
    """Steady-state Kalman gains with the nonlinear model's prediction (Estimator protocol).

    Parameters
    ----------
    model : rotorlab.models.Model
        The plant model; its ``f(x, u)`` predicts (no disturbance input).
    M : (n + b, p) array_like
        Filter gain on the augmented state ``(x, d)``, e.g. ``kalman(...).M`` of the
        augmented discrete linearization.
    dt : float
        Law period in s.
    measured : sequence of str
        The model states measured, in the order of ``y`` (``y = x[measured]``).
    bias_inputs : sequence of str
        Inputs with an estimated constant bias ``d̂`` (N, N m, V, ...), in the order of the
        augmented states; empty for none.
    x0 : (n,) array_like, optional
        Initial prediction x̂[0|-1] (default zeros); the biases start at zero.
    integrator : rotorlab.sim.integrators.Integrator, optional
        How ``f`` is integrated over ``dt`` (default ``RK4(dt=dt)``: one RK4 step).
    form : {"current"}
        The estimate used at time k is x̂[k|k].

    ``estimate`` returns the ``n`` plant states (``nstates = n``); the recorded estimate
    (:meth:`estimate_of`) has the ``n + b`` filter states.
    """

    model: Any
    M: ArrayLike
    dt: float
    measured: Sequence[str]
    bias_inputs: Sequence[str] = ()
    x0: ArrayLike | None = None
    integrator: Any = None
    form: str = "current"
    _out: np.ndarray = field(init=False, repr=False)
    _bias: tuple[int, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        from rotorlab.sim.integrators import RK4

        set_ = object.__setattr__
        model = self.model
        if check_form(self.form) != "current":
            raise InvalidOptionError(
                "NonlinearPredictionKalman has the current form only (x̂[k|k] corrects the "
                "prediction with y[k]); it never needs u[k] for the estimate."
            )
        dt = float(self.dt)
        if not (np.isfinite(dt) and dt > 0.0):
            raise ParameterError(f"dt must be a positive number of seconds, got {self.dt!r}.")
        set_(self, "dt", dt)
        out = _indices("state", tuple(self.measured), model.states)
        if not out:
            raise DimensionError("measured must name at least one model state.")
        set_(self, "measured", tuple(self.measured))
        idx = np.asarray(out, dtype=np.intp)
        idx.setflags(write=False)
        set_(self, "_out", idx)
        set_(self, "bias_inputs", tuple(self.bias_inputs))
        set_(self, "_bias", _indices("input", self.bias_inputs, model.inputs))
        n, b, p = model.nstates, len(self._bias), len(out)
        set_(self, "M", matrix("M", self.M, (n + b, p)))
        x0 = np.zeros(n) if self.x0 is None else np.asarray(self.x0, dtype=float)
        if x0.shape != (n,):
            raise DimensionError(f"x0 must have the model's {n} states, got shape {x0.shape}.")
        set_(self, "x0", ro(x0))
        set_(self, "integrator", RK4(dt=dt) if self.integrator is None else self.integrator)

    @property
    def nstates(self) -> int:
        """Number of plant states estimated (the biases are extra, see estimate_of)."""
        return int(self.model.nstates)

    @property
    def ninputs(self) -> int:
        """Number of applied commands u."""
        return int(self.model.ninputs)

    @property
    def noutputs(self) -> int:
        """Number of measurements y."""
        return int(self._out.shape[0])

    @property
    def estimate_names(self) -> tuple[str, ...]:
        """Names of the recorded estimate (:meth:`estimate_of`): the model's states, then
        ``<input>_bias`` per bias (in that input's unit)."""
        return (*self.model.states, *(f"{u}_bias" for u in self.bias_inputs))

    @property
    def nbias(self) -> int:
        """Number of estimated input biases."""
        return len(self._bias)

    @property
    def measured_index(self) -> np.ndarray:
        """Indices of the measured states (``y = x[measured_index]``)."""
        return self._out

    @property
    def bias_index(self) -> tuple[int, ...]:
        """Input channel of each bias."""
        return self._bias

    @property
    def estimate_needs_u(self) -> bool:
        """False: the correction uses y[k] only."""
        return False

    def init(self, x0: ArrayLike | None = None) -> EstimatorState:
        """The prediction ``(x0, 0)`` (default the constructor's x0)."""
        x = self.x0 if x0 is None else np.asarray(x0, dtype=float)
        return EstimatorState(np.concatenate([x, np.zeros(self.nbias)]))

    def estimate_of(self, state: EstimatorState) -> np.ndarray:
        """The prediction ``(x̂, d̂)[k|k-1]`` held in ``state`` (n + b entries)."""
        return state.x

    def _filtered(self, state: EstimatorState, y: np.ndarray) -> np.ndarray:
        z = state.x
        return z + (y - z[..., self._out]) @ self.M.T  # type: ignore[attr-defined]

    def estimate(self, state: EstimatorState, y: np.ndarray) -> np.ndarray:
        """x̂[k|k] (the n plant states) for the measurement y[k]."""
        return self._filtered(state, y)[..., : self.nstates]

    def predict(self, state: EstimatorState, y: np.ndarray, u: np.ndarray) -> EstimatorState:
        """Correct with y[k], then integrate the model over dt with the applied u[k] + E d̂."""
        n = self.nstates
        z = self._filtered(state, y)
        x, d = z[..., :n], z[..., n:]
        ua = np.asarray(u, dtype=float)
        if self._bias:
            ua = ua.copy()
            for j, ch in enumerate(self._bias):
                ua[..., ch] = ua[..., ch] + d[..., j]
        f = self.model.f
        xn = self.integrator.advance(lambda xx: f(xx, ua), x, self.dt).x
        return EstimatorState(np.concatenate([xn, d], axis=-1))

    def step(self, state: EstimatorState, y: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, Any]:
        """(x̂[k|k], state at k+1)."""
        return self.estimate(state, y), self.predict(state, y, u)

    def compiled_kernel(self, ctx: Any) -> Any:
        """The compiled estimator (:mod:`rotorlab.laws.nonlinear_kernels`), state ``z[k|k-1]``.

        ``estimate`` and ``estimate_of`` are module functions; ``predict`` is the template
        :data:`_PREDICT`: the correction (child 1, :func:`nkf_correct`), the biases added
        to their inputs, then one period ``dt`` of this filter's own model (its kernel,
        with its own parameters) through its integrator's kernel (child 0: the
        integrator's compiled ``advance``, the arithmetic of its NumPy ``advance``).
        """
        from dataclasses import replace

        from rotorlab.sim.kernels import Kernel, kernel_of, readonly, state_rows

        mk = kernel_of(self.model, ctx, "model")
        if isinstance(mk, str):
            return mk
        make = getattr(self.integrator, "compiled_kernel", None)
        if make is None:
            return f"its integrator {type(self.integrator).__name__} has no compiled kernel"
        ik = make(replace(ctx, dt=self.dt), mk)
        if isinstance(ik, str):
            return f"its integrator {type(self.integrator).__name__}: {ik}"
        helpers = Kernel(
            functions={"correct": "rotorlab.laws.nonlinear_kernels:nkf_correct"},
            data=(),
            state=np.zeros((ctx.n_runs, 0)),
            label="NonlinearPredictionKalman_correct",
        )
        n = self.nstates
        data = (
            readonly(np.asarray(self.M).T),
            readonly(self._out, np.int64),
            readonly(self._bias, np.int64),
            n,
            len(tuple(getattr(self.model, "disturbances", ()))),
        )
        return Kernel(
            functions={
                "estimate": "rotorlab.laws.nonlinear_kernels:nkf_estimate",
                "predict": _PREDICT,
                "estimate_of": "rotorlab.laws.nonlinear_kernels:nkf_estimate_of",
            },
            data=data,
            state=state_rows(ctx.n_runs, self.init().x),
            children=(ik, helpers),
            label="NonlinearPredictionKalman",
        )


# The compiled predict (rotorlab.sim.kernels templates): p = (own data, integrator data,
# helpers' data); own data (MT, measured, bias, n, nd); S the prediction z (N, n + b).
# As predict: z = correct(z, y); u_a = u with u_a[bias[j]] += d[j]; x+ = the integrator's
# advance of the model with u_a and zero disturbances over dt; z+ = (x+, d).
_PREDICT = """
def {name}(p, S, Y, U):
    own = p[0]
    bias = own[2]
    n = own[3]
    nd = own[4]
    N, nz = S.shape
    m = U.shape[1]
    Z = np.empty((N, nz))
    {c1.correct}(own, S, Y, Z)
    ua = np.empty(m)
    dz = np.zeros(nd)
    xi = np.empty(n)
    W = np.empty((5, n))
    for i in range(N):
        for j in range(m):
            ua[j] = U[i, j]
        for c in range(bias.shape[0]):
            ua[bias[c]] = ua[bias[c]] + Z[i, n + c]
        for j in range(n):
            xi[j] = Z[i, j]
        {c0.advance}(p[1], xi, ua, dz, W)
        for j in range(n):
            S[i, j] = xi[j]
        for j in range(n, nz):
            S[i, j] = Z[i, j]
"""
