"""Grey-box models: a rig's equations with some named parameters free, or ``theta -> StateSpace``.

Two kinds, one interface (``names``, ``initial``, ``bounds``, ``outputs``,
``simulate(theta, log, x0)``), which :func:`rotorlab.ident.estimate` fits:

- :class:`RigGreyBox`: a rig :class:`~rotorlab.models.Model` (nonlinear) with a subset of
  its :class:`~rotorlab.models.Params` free and the rest fixed at given values. Unknown
  names are refused. ``ties`` compute some parameters from the others after every update
  (002 identifies the pendulum with ``J1 = m1 L1^2``, sect. 2.5: :data:`TIES_002`; a tied
  parameter cannot be free). Bounds come from each parameter's sourced range
  (:class:`~rotorlab.models.ParamInfo`: ``positive`` gives a lower bound just above 0,
  ``minimum``/``maximum`` as given) unless given explicitly. Its ``predictor``:

  * ``"simulation"`` (default): :func:`rotorlab.ident.simulation.simulate_outputs`
    (compiled RK4, input held): the output error, right when the only noise is the
    sensors';
  * ``"kalman"``: the one-step-ahead predictions ``y_hat_k = h(x̂[k|k-1], u_k)`` of the
    :class:`~rotorlab.laws.ExtendedKalmanFilter` of the rig at ``theta`` with the given
    process and measurement covariances (``noise``), run over the log's measurements
    (:func:`rotorlab.laws.replay.replay_estimator`, its compiled kernel): the
    prediction-error method proper (002 eq. 2.2 with the EKF for the fixed gain). When
    the rig is pushed by unmeasured disturbances (a random torque), the simulated
    response drifts away from the measured one and the simulation error blames the
    parameters; the predictor corrects the state with every measurement, so its
    residuals are the innovations.
- :class:`LinearGreyBox`: MATLAB's ``idgrey``: a function of the parameters returning a
  continuous :class:`~rotorlab.linear.StateSpace`, ZOH-discretized at the log's period and
  simulated from ``x0``; 002's reduced models of the drop test (sect. 2.2,
  :func:`drop_test_model_002`) and of the first arm (sect. 2.5, :func:`first_arm_model_002`)
  are of this kind.

Parameter vectors ``theta`` are in SI units, in the order of ``names``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from types import MappingProxyType
from typing import Any

import numpy as np
import scipy.linalg

from rotorlab.errors import DimensionError, InvalidNamesError, ParameterError
from rotorlab.ident.logs import ExperimentLog
from rotorlab.ident.simulation import simulate_lti, simulate_outputs
from rotorlab.linear import StateSpace

__all__ = [
    "TIES_002",
    "LinearGreyBox",
    "RigGreyBox",
    "drop_test_model_002",
    "first_arm_model_002",
    "process_noise_from_disturbance",
]

Tie = Callable[[Mapping[str, float]], float]


def _j1_002(p: Mapping[str, float]) -> float:
    """002 sect. 2.5: J1 = m1 L1^2 (the first arm as a point mass at L1)."""
    return p["m1"] * p["L1"] ** 2


#: The parameter ties of 002's pendulum identification (sect. 2.5 and 2.6): J1 = m1 L1^2.
TIES_002: Mapping[str, Tie] = MappingProxyType({"J1": _j1_002})

#: Lower bound of a strictly positive parameter, relative to its initial value.
_POSITIVE_FLOOR = 1e-6


def _check_names(free: Sequence[str], known: Sequence[str], owner: str) -> tuple[str, ...]:
    names = tuple(free)
    if not names:
        raise InvalidNamesError(f"{owner}: give at least one free parameter; known: {list(known)}.")
    unknown = [n for n in names if n not in known]
    if unknown:
        raise InvalidNamesError(
            f"{owner} has no parameter(s) {unknown}; the known ones are {sorted(known)}."
        )
    if len(set(names)) != len(names):
        raise InvalidNamesError(f"{owner}: free parameters repeat: {list(names)}.")
    return names


def _bounds_from(
    names: tuple[str, ...],
    initial: np.ndarray,
    infos: Mapping[str, Any],
    given: Mapping[str, tuple[float, float]] | None,
    owner: str,
) -> tuple[np.ndarray, np.ndarray]:
    lo = np.full(len(names), -np.inf)
    hi = np.full(len(names), np.inf)
    for i, n in enumerate(names):
        info = infos.get(n)
        if info is not None:
            if info.minimum is not None:
                floor = _POSITIVE_FLOOR * abs(initial[i]) if info.strict else 0.0
                lo[i] = info.minimum + floor
            if info.maximum is not None:
                hi[i] = info.maximum
        if given and n in given:
            lo[i], hi[i] = (float(v) for v in given[n])
    unknown = sorted(set(given or {}) - set(names))
    if unknown:
        raise InvalidNamesError(f"{owner}: bounds for parameters that are not free: {unknown}.")
    bad = [n for i, n in enumerate(names) if not lo[i] < initial[i] < hi[i] and lo[i] != initial[i]]
    if bad or np.any(lo >= hi):
        raise ParameterError(
            f"{owner}: initial values must lie inside the bounds; check {bad or list(names)} "
            f"(initial {initial}, lower {lo}, upper {hi})."
        )
    return lo, hi


def measured_state(states: Sequence[str], outputs: Sequence[str], log: ExperimentLog) -> np.ndarray:
    """Initial state from the first sample: outputs that are states take their measured
    value, the other states zero (an experiment that starts at rest)."""
    x0 = np.zeros(len(states))
    for j, o in enumerate(log.outputs):
        if o in states:
            x0[list(states).index(o)] = log.y[0, j]
    del outputs
    return x0


class RigGreyBox:
    """A rig with some named parameters free (module docstring).

    Parameters
    ----------
    model : rotorlab.models.Model
        The rig; its ``params`` hold the fixed values and the default initial guesses.
    free : sequence of str
        The parameters to estimate (names of the rig's ``Params``).
    initial : mapping, optional
        Initial guesses by name (default: the model's values).
    ties : mapping, optional
        ``name -> fn(values) -> value`` computed after every update (e.g. :data:`TIES_002`).
    bounds : mapping, optional
        ``name -> (lower, upper)`` overriding the sourced ranges.
    outputs : sequence of str, optional
        The model outputs fitted (default all); must be in the logs.
    substeps : int
        RK4 steps per sample period of the simulation (and of the EKF's prediction).
    predictor : {"simulation", "kalman"}
        Simulation error or EKF one-step-ahead prediction error (module docstring).
    noise : (Qw, Rv) or (Qw, Rv, P0), optional
        For ``"kalman"``: the EKF's process-noise covariance per sample on the states
        (n x n, state units squared: a variance per step, not a standard deviation nor
        a continuous intensity; :func:`process_noise_from_disturbance` converts a
        disturbance's), the measurement covariance of ``outputs`` (p x p, output units
        squared, positive definite), and the prior covariance of the initial state
        (default zero: the initial state is the one given or estimated).
    fast : bool or None
        The EKF replay's path (:func:`rotorlab.laws.replay.replay_estimator`): None
        (default) compiled (one numba compile per rig, 20-45 s, then cached on disk),
        False the NumPy filter (about 4 ms per sample: for short checks only).
    """

    def __init__(
        self,
        model: Any,
        free: Sequence[str],
        *,
        initial: Mapping[str, float] | None = None,
        ties: Mapping[str, Tie] | None = None,
        bounds: Mapping[str, tuple[float, float]] | None = None,
        outputs: Sequence[str] | None = None,
        substeps: int = 4,
        predictor: str = "simulation",
        noise: Sequence[Any] | None = None,
        fast: bool | None = None,
    ) -> None:
        self.model = model
        ptype = type(model.params)
        fields = [f.name for f in dataclasses.fields(ptype) if "param" in f.metadata]
        owner = f"{type(model).__name__} ({ptype.__name__})"
        self.names = _check_names(free, fields, owner)
        self.ties: Mapping[str, Tie] = MappingProxyType(dict(ties or {}))
        tied_free = sorted(set(self.ties) & set(self.names))
        if tied_free:
            raise InvalidNamesError(
                f"{owner}: {tied_free} are tied to other parameters and cannot be free; "
                "free what they are computed from, or pass ties={}."
            )
        unknown_ties = sorted(set(self.ties) - set(fields))
        if unknown_ties:
            raise InvalidNamesError(f"{owner} has no parameter(s) {unknown_ties} to tie.")
        init = dict(initial or {})
        bad = sorted(set(init) - set(self.names))
        if bad:
            raise InvalidNamesError(
                f"{owner}: initial values for parameters that are not free: {bad}."
            )
        base = model.params.to_dict()
        self.initial = np.array([float(init.get(n, base[n])) for n in self.names])
        self.lower, self.upper = _bounds_from(
            self.names, self.initial, {n: ptype.info(n) for n in self.names}, bounds, owner
        )
        self.outputs = tuple(model.outputs) if outputs is None else tuple(outputs)
        bad_out = [o for o in self.outputs if o not in model.outputs]
        if bad_out:
            raise InvalidNamesError(
                f"{type(model).__name__} has no output(s) {bad_out}; it has {list(model.outputs)}."
            )
        self.inputs = tuple(model.inputs)
        self.states = tuple(model.states)
        self.units = {n: ptype.info(n).unit for n in self.names}
        known_units = dict(getattr(model, "units", {}) or {})
        self.state_units = {s: known_units.get(s, "?") for s in self.states}
        if isinstance(substeps, bool) or int(substeps) != substeps or substeps < 1:
            raise ParameterError(f"substeps must be an integer >= 1, got {substeps!r}.")
        self.substeps = int(substeps)
        self.predictor, self.noise = _check_predictor(
            predictor, noise, len(self.states), len(self.outputs)
        )
        self.fast = fast

    def params(self, theta: Sequence[float]) -> Any:
        """The rig's Params with ``theta`` set and the ties applied (validated)."""
        th = np.asarray(theta, dtype=float).reshape(-1)
        if th.size != len(self.names):
            raise DimensionError(f"theta must have {len(self.names)} entries {list(self.names)}.")
        values = {
            **self.model.params.to_dict(),
            **dict(zip(self.names, map(float, th), strict=True)),
        }
        for n, fn in self.ties.items():
            values[n] = float(fn(values))
        return type(self.model.params).from_dict(values)

    def initial_state(self, log: ExperimentLog) -> np.ndarray:
        """x0 of a log: measured outputs that are states, the rest zero."""
        return measured_state(self.states, self.outputs, log)

    def simulate(self, theta: Sequence[float], log: ExperimentLog, x0: np.ndarray) -> np.ndarray:
        """Simulated ``outputs`` at the log's samples (shape ``(K, len(outputs))``), or the
        EKF's one-step-ahead predictions of them (``predictor="kalman"``)."""
        if self.predictor == "kalman":
            return self._kalman_predictions(theta, log, x0)
        return simulate_outputs(
            self.model,
            self.params(theta),
            log.u,
            x0,
            log.dt,
            substeps=self.substeps,
            outputs=self.outputs,
        )

    def _kalman_predictions(
        self, theta: Sequence[float], log: ExperimentLog, x0: np.ndarray
    ) -> np.ndarray:
        from rotorlab.laws import ExtendedKalmanFilter
        from rotorlab.laws.replay import replay_estimator
        from rotorlab.sim import RK4

        assert self.noise is not None
        params = self.params(theta)
        model = type(self.model)(params)
        Qw, Rv, P0 = self.noise
        ekf = ExtendedKalmanFilter(
            model,
            log.dt,
            Qw,
            Rv,
            np.asarray(x0, dtype=float),
            P0,
            outputs=self.outputs,
            integrator=RK4(log.dt / self.substeps),
            form="predictor",
        )
        u = np.column_stack([log.input(i) for i in self.inputs])
        y = np.column_stack([log.output(o) for o in self.outputs])
        xhat = replay_estimator(ekf, y, u, fast=self.fast)
        sel = [list(model.outputs).index(o) for o in self.outputs]
        with np.errstate(all="ignore"):
            return np.asarray(model.h(xhat, u, params))[:, sel]


def _check_predictor(
    predictor: str, noise: Sequence[Any] | None, n: int, p: int
) -> tuple[str, tuple[np.ndarray, np.ndarray, np.ndarray] | None]:
    if predictor not in ("simulation", "kalman"):
        raise ParameterError(f"predictor must be 'simulation' or 'kalman', got {predictor!r}.")
    if predictor == "simulation":
        if noise is not None:
            raise ParameterError(
                "noise covariances are for predictor='kalman'; the simulation error has none."
            )
        return predictor, None
    if noise is None or len(noise) not in (2, 3):
        raise ParameterError(
            "predictor='kalman' needs noise=(Qw, Rv) or (Qw, Rv, P0): the EKF's process-noise "
            f"covariance per sample ({n} x {n}, on the states) and the measurement "
            f"covariance ({p} x {p})."
        )
    Qw = np.atleast_2d(np.asarray(noise[0], dtype=float))
    Rv = np.atleast_2d(np.asarray(noise[1], dtype=float))
    P0 = np.zeros((n, n)) if len(noise) == 2 else np.atleast_2d(np.asarray(noise[2], float))
    for name, M, k in (("Qw", Qw, n), ("Rv", Rv, p), ("P0", P0, n)):
        if M.shape != (k, k):
            raise DimensionError(f"{name} must be {k} x {k}, got shape {M.shape}.")
    return predictor, (Qw, Rv, P0)


def process_noise_from_disturbance(
    model: Any, Qd: Any, dt: float, *, channels: Sequence[str] | None = None
) -> np.ndarray:
    """The per-sample process-noise covariance ``Qw = Gamma_d Qd Gamma_d^T`` on the states of
    a disturbance held over each sample (zero-order hold) with covariance ``Qd``.

    ``Gamma_d`` is the ZOH input matrix of the disturbance channels ``channels`` (default
    all of ``model.disturbances``) of the model linearized at rest (``x = 0, u = 0``; for
    the pendulum hanging down), discretized at ``dt``. ``Qd`` in the channels' units
    squared (a random torque of standard deviation 0.02 N m: ``Qd = [[4e-4]]``).
    """
    from rotorlab.modeling import linearize, operating_point

    names = tuple(getattr(model, "disturbances", ()))
    chosen = names if channels is None else tuple(channels)
    bad = [c for c in chosen if c not in names]
    if bad or not chosen:
        raise InvalidNamesError(
            f"{type(model).__name__} has no disturbance channel(s) {bad}; it has {list(names)}."
        )
    n, m = len(model.states), len(model.inputs)
    op = operating_point(model, np.zeros(n), np.zeros(m), np.zeros(len(names)))
    lin = linearize(model, op, disturbances=True)
    Bd = np.asarray(lin.B)[:, [m + names.index(c) for c in chosen]]
    q = np.atleast_2d(np.asarray(Qd, dtype=float))
    if q.shape != (len(chosen), len(chosen)):
        raise DimensionError(f"Qd must be {len(chosen)} x {len(chosen)}, got {q.shape}.")
    M = np.zeros((n + len(chosen), n + len(chosen)))
    M[:n, :n] = lin.A * dt
    M[:n, n:] = Bd * dt
    E = scipy.linalg.expm(M)
    G = E[:n, n:]
    return G @ q @ G.T


class LinearGreyBox:
    """MATLAB's ``idgrey``: ``build(values) -> StateSpace`` (continuous), ZOH-simulated.

    Parameters
    ----------
    build : callable
        ``build({name: value}) -> StateSpace`` with ``dt=None``; its outputs are fitted.
    initial : mapping
        Initial values by name (the order of ``names``).
    units : mapping, optional
        Unit of each parameter (for reports).
    bounds : mapping, optional
        ``name -> (lower, upper)``; default all parameters > 0 (physical lengths, masses,
        damping), lower bound just above zero.
    noise : (Qw, Rv) or (Qw, Rv, G), optional
        Noise covariances of the discrete model (:func:`rotorlab.design.kalman`'s, at the
        log's period). Given, :meth:`simulate` returns the **one-step-ahead predictions**
        of the steady-state Kalman predictor of the model at ``theta`` (002 eq. 2.2,
        ``x̂[k+1] = Phi x̂ + Gamma u + L (y - C x̂ - D u)``, ``y_hat = C x̂ + D u``, gain
        ``L(theta)`` recomputed for every ``theta``): the prediction-error method proper;
        without it, the simulation (output error, ``L = 0``).
    state_units : mapping, optional
        Unit of each state (reports of estimated initial states).
    """

    def __init__(
        self,
        build: Callable[[Mapping[str, float]], StateSpace],
        initial: Mapping[str, float],
        *,
        units: Mapping[str, str] | None = None,
        bounds: Mapping[str, tuple[float, float]] | None = None,
        noise: Sequence[Any] | None = None,
        state_units: Mapping[str, str] | None = None,
    ) -> None:
        self.build = build
        if noise is not None and len(noise) not in (2, 3):
            raise ParameterError("noise must be (Qw, Rv) or (Qw, Rv, G).")
        self.noise = None if noise is None else tuple(noise)
        self.names = tuple(initial)
        if not self.names:
            raise InvalidNamesError("LinearGreyBox needs at least one parameter.")
        self.initial = np.array([float(v) for v in initial.values()])
        positive = {
            n: (_POSITIVE_FLOOR * abs(v), math.inf)
            for n, v in zip(self.names, self.initial, strict=True)
        }
        given = {**positive, **dict(bounds or {})}
        self.lower = np.array([given[n][0] for n in self.names], dtype=float)
        self.upper = np.array([given[n][1] for n in self.names], dtype=float)
        if np.any(self.initial <= self.lower) or np.any(self.initial >= self.upper):
            raise ParameterError(
                f"LinearGreyBox: initial values {self.initial} must lie inside the bounds "
                f"{self.lower}..{self.upper}."
            )
        sys = self.system(self.initial)
        if sys.dt is not None:
            raise ParameterError(
                "LinearGreyBox build must return a continuous StateSpace (dt=None)."
            )
        self.outputs = tuple(sys.outputs)
        self.inputs = tuple(sys.inputs)
        self.states = tuple(sys.states)
        self.units = {n: (units or {}).get(n, "?") for n in self.names}
        self.state_units = {s: (state_units or {}).get(s, "?") for s in self.states}

    def values(self, theta: Sequence[float]) -> dict[str, float]:
        return dict(zip(self.names, (float(v) for v in np.asarray(theta).reshape(-1)), strict=True))

    def system(self, theta: Sequence[float]) -> StateSpace:
        """The continuous model at ``theta``."""
        return self.build(self.values(theta))

    def params(self, theta: Sequence[float]) -> dict[str, float]:
        return self.values(theta)

    def initial_state(self, log: ExperimentLog) -> np.ndarray:
        """x0 of a log: measured outputs that are states, the rest zero."""
        return measured_state(self.states, self.outputs, log)

    def simulate(self, theta: Sequence[float], log: ExperimentLog, x0: np.ndarray) -> np.ndarray:
        """ZOH simulation ``x_{k+1} = Phi x_k + Gamma u_k``, ``y_k = C x_k + D u_k`` (or the
        Kalman one-step predictions when the grey box has ``noise``)."""
        sys = self.system(theta)
        n, m = sys.A.shape[0], sys.B.shape[1]
        M = np.zeros((n + m, n + m))
        M[:n, :n] = sys.A * log.dt
        M[:n, n:] = sys.B * log.dt
        E = scipy.linalg.expm(M)
        phi, gam = E[:n, :n], E[:n, n:]
        u = np.array([log.input(i) for i in self.inputs]).T if m else np.zeros((log.t.size, 0))
        if self.noise is None:
            return simulate_lti(phi, gam, sys.C, sys.D, u, np.asarray(x0, dtype=float))
        from rotorlab.design import kalman

        dsys = StateSpace(phi, gam, sys.C, sys.D, dt=log.dt)
        G = self.noise[2] if len(self.noise) == 3 else None
        L = kalman(dsys, self.noise[0], self.noise[1], G=G).L
        y = np.column_stack([log.output(o) for o in self.outputs])
        # the predictor is itself linear in (u, y): x̂+ = (Phi - L C) x̂ + (Gamma - L D) u
        # + L y, y_hat = C x̂ + D u
        p = sys.C.shape[0]
        return simulate_lti(
            phi - L @ sys.C,
            np.hstack([gam - L @ sys.D, L]),
            sys.C,
            np.hstack([sys.D, np.zeros((p, p))]),
            np.hstack([u, y]),
            np.asarray(x0, dtype=float),
        )


def drop_test_model_002(
    *, g: float = 9.81, L2: float = 0.089, c2_over_m2: float = 0.0038
) -> LinearGreyBox:
    """002 sect. 2.2: the second arm alone, x = (beta, beta_dot), no input.

    ``A = [[0, 1], [-g/L2, -(c2/m2)/L2^2]]``, ``C = [1, 0]``. 002 prints the damping entry
    as ``+(c2/m2)/L2^2``; with that sign the drop test would grow, so it is taken as
    ``-`` (a damped pendulum, as 002's fig. 2.2 shows). The free parameters are ``L2`` [m]
    and ``c2_over_m2`` [m^2/s], initial values 002's (0.089 m from T = 0.595 s, 0.0038).
    """

    def build(p: Mapping[str, float]) -> StateSpace:
        A = np.array([[0.0, 1.0], [-g / p["L2"], -p["c2_over_m2"] / p["L2"] ** 2]])
        return StateSpace(
            A,
            np.zeros((2, 1)),
            [[1.0, 0.0]],
            [[0.0]],
            states=("beta", "beta_dot"),
            inputs=("u",),
            outputs=("beta",),
        )

    return LinearGreyBox(
        build,
        {"L2": L2, "c2_over_m2": c2_over_m2},
        units={"L2": "m", "c2_over_m2": "m^2/s"},
        state_units={"beta": "rad", "beta_dot": "rad/s"},
    )


def first_arm_model_002(
    *, g: float = 9.81, L1: float = 0.1, m1: float = 0.3, c1: float = 0.15
) -> LinearGreyBox:
    """002 sect. 2.5: the first arm alone, x = (alpha, alpha_dot), input the torque u.

    ``A = [[0, 1], [-g/L1, -c1/J1]]``, ``B = [0, 1/J1]``, ``C = [1, 0]``, ``J1 = m1 L1^2``.
    002 prints ``+c1/J1``; a positive damping entry would make the arm unstable, so it
    is taken as ``-`` (its eq. 1.8 has ``-c1/J1``). Initial values 002's rough guesses
    (0.1 m, 0.3 kg, 0.15 N m s).
    """

    def build(p: Mapping[str, float]) -> StateSpace:
        j1 = p["m1"] * p["L1"] ** 2
        A = np.array([[0.0, 1.0], [-g / p["L1"], -p["c1"] / j1]])
        return StateSpace(
            A,
            [[0.0], [1.0 / j1]],
            [[1.0, 0.0]],
            [[0.0]],
            states=("alpha", "alpha_dot"),
            inputs=("u",),
            outputs=("alpha",),
        )

    return LinearGreyBox(
        build,
        {"L1": L1, "m1": m1, "c1": c1},
        units={"L1": "m", "m1": "kg", "c1": "N m s"},
        state_units={"alpha": "rad", "alpha_dot": "rad/s"},
    )
