"""The wheel-pendulum experiments of reference 002 as scenarios (LQR and MPC, 4 equilibria).

``pendulum-lqr`` and ``pendulum-mpc`` run, on the nonlinear pendulum
(:class:`~rotorlab.models.WheelPendulum`, RK4), a discrete law sampled at h = 0.01 s with
zero-order hold (002 sect. 2.7) and ``|u| <= 1`` (002 eq. 4.10), at one of the four
equilibria (``--equilibrium down-down|up-down|down-up|up-up``, 002's cases 1-4) for
regulation or sine tracking of alpha (``--task regulate|track``, 002 sect. 4.1, 5.4).
The state is estimated from the measured alpha and beta by 002's Luenberger observer
(poles 0.001-0.004, sect. 3.1) or a steady-state Kalman filter (sect. 3.2); the plant is
pushed on the second arm by torque pulses (002's "human disturbance", sect. 5).
``pendulum-compare`` runs the saturated LQR and the MPC on the same pushes.

Signs (docs/conventions.md): ``u = u_eq - K (x - x_eq - Nx r)`` with ``A - B K`` the closed
loop; the LQR tracks as 002 does, pulling ``x̂ - r`` to zero with ``r = (alpha_ref - alpha_eq, 0, 0,
0)`` (``Nx = e_1``); the MPC gets the absolute alpha reference and selects its target
``(x_r, u_r)`` by 002 eq. 4.9. The observer ``x̂⁺ = A x̂ + B u + L (y - C x̂)`` runs on the
deviation model of the equilibrium and is fed the command that reaches the plant
(``sat(u)``), so an LQR command beyond the bound does not corrupt the estimate.

"Saturated LQR": the LQR command is not limited by the law; the plant's input bound clips
it (``SimResult.u_cmd`` keeps the command, ``SimResult.u`` what was applied), so the
report shows how far beyond the bound the LQR asks to go. The MPC respects the bound in
its QP.

Metrics per run (true states, trapezoidal rule on the 0.01 s grid): IAE, ISE and ITAE of
``e_alpha = alpha - alpha_ref`` and ``e_beta = beta - beta_eq``; peak ``|u|`` commanded and
applied; the time the applied input sits at the bound; for each pulse the recovery time
from its start until the errors (both for regulation; beta only for tracking, whose alpha
error is a tracking lag) stay below ``recovery_band`` up to the next pulse (002's
settling time) and the largest of those errors until then (002's peak overshoot,
``peak_error_after_push_rad``, :func:`peak_errors`); the per-step latency of the law
(replayed on the recorded measurements, which also checks that the replay reproduces the
recorded commands).
"""

from __future__ import annotations

import dataclasses
import math
import time
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.design import kalman, lqr, mpc, observer_gain
from rotorlab.errors import InvalidOptionError, ParameterError
from rotorlab.laws import MPC, Observer, OutputFeedback, StateFeedback, SteadyStateKalman
from rotorlab.linear.statespace import StateSpace
from rotorlab.metrics import iae, ise, itae
from rotorlab.modeling import linearize
from rotorlab.models import WheelPendulum, WheelPendulumParams
from rotorlab.scenarios.registry import (
    CampaignPlan,
    FlightLaw,
    ScenarioOption,
    check_options,
    check_run,
    check_seed,
    register,
)
from rotorlab.sim import (
    RK4,
    ConstantReference,
    FullStateOutput,
    FunctionReference,
    PulseDisturbance,
    Saturation,
    Sensor,
    SimResult,
    simulate,
)

__all__ = [
    "CONTROLLERS",
    "DATA_FILE",
    "EQUILIBRIA",
    "ESTIMATORS",
    "TASKS",
    "PendulumRun",
    "PendulumScenario",
    "PendulumSetup",
    "build_law",
    "campaign_plan_for",
    "campaign_scenario",
    "closed_loop",
    "compare",
    "disturbances",
    "format_compare_table",
    "load_config",
    "output_feedback",
    "peak_errors",
    "pendulum_setup",
    "recovery_times",
    "reference_for",
    "run_metrics",
    "run_pendulum",
    "step_latency_us",
    "weights",
]

DATA_FILE = Path(__file__).parent / "data" / "pendulum.toml"
EQUILIBRIA = ("down-down", "up-down", "down-up", "up-up")
TASKS = ("regulate", "track")
CONTROLLERS = ("lqr", "mpc")
ESTIMATORS = ("luenberger", "kalman", "none")
_SECTIONS = ("run", "observer", "kalman", "sensor", "disturbance", "reference", "lqr", "mpc")


def load_config(path: str | Path | None = None) -> dict[str, Any]:
    """Read the scenario TOML (default :data:`DATA_FILE`) into a dict."""
    p = DATA_FILE if path is None else Path(path)
    with open(p, "rb") as fh:
        data = tomllib.load(fh)
    for section in _SECTIONS:
        if section not in data:
            raise ParameterError(f"{p}: the pendulum scenario data needs a [{section}] table.")
    return data


def _choice(name: str, value: str, choices: Sequence[str]) -> str:
    if value not in choices:
        raise InvalidOptionError(f"{name} must be one of {', '.join(choices)}, got {value!r}.")
    return value


# ============================================================================ set-up
@dataclass(frozen=True, eq=False)
class PendulumSetup:
    """The plant, its equilibrium and the ZOH deviation model there.

    Attributes
    ----------
    model : WheelPendulum
    equilibrium : str
    x_eq : (4,) ndarray
        ``(alpha, beta, 0, 0)`` of the equilibrium (u_eq = 0).
    sys : StateSpace
        ZOH discretization at ``h`` of the linearization at ``x_eq`` (deviation variables).
    h : float
        Sample time (s).
    u_max : float
        Input bound (N m).
    """

    model: WheelPendulum
    equilibrium: str
    x_eq: np.ndarray
    sys: StateSpace
    h: float
    u_max: float


def pendulum_setup(
    equilibrium: str,
    cfg: Mapping[str, Any] | None = None,
    design_params: WheelPendulumParams | None = None,
) -> PendulumSetup:
    """The nonlinear pendulum and its ZOH linearization at ``equilibrium`` (002 sect. 2.7).

    ``design_params`` (e.g. identified ones, ``--params``): the linearization the laws are
    designed on uses them; the simulated plant keeps the default parameters.
    """
    _choice("equilibrium", equilibrium, EQUILIBRIA)
    c = load_config() if cfg is None else cfg
    h = float(c["run"]["h"])
    u_max = float(c["run"]["u_max"])
    model = WheelPendulum()
    if not math.isclose(model.params.u_max, u_max):
        model = WheelPendulum(dataclasses.replace(model.params, u_max=u_max))
    op = model.equilibrium(equilibrium)
    x_eq = np.asarray(op.x, dtype=float).copy()
    x_eq.setflags(write=False)
    design = model
    if design_params is not None:
        design = WheelPendulum(dataclasses.replace(design_params, u_max=u_max))
    sys = linearize(design, design.equilibrium(equilibrium)).discretize(h)
    return PendulumSetup(model, equilibrium, x_eq, sys, h, u_max)


def weights(
    cfg: Mapping[str, Any], controller: str, equilibrium: str, task: str
) -> tuple[np.ndarray, np.ndarray, str]:
    """``(Q, R, source)`` of the data file for one case (002 sect. 5.1-5.4)."""
    _choice("controller", controller, CONTROLLERS)
    _choice("equilibrium", equilibrium, EQUILIBRIA)
    _choice("task", task, TASKS)
    try:
        entry = cfg[controller][task][equilibrium]
    except KeyError:
        raise ParameterError(
            f"the pendulum data has no [{controller}.{task}] weights for {equilibrium!r}; "
            "add a line like  down-up = { Q = [...4 values...], R = 1.0, source = '...' }."
        ) from None
    q = np.asarray(entry["Q"], dtype=float)
    if q.shape != (4,):
        raise ParameterError(f"{controller}.{task}.{equilibrium}: Q needs 4 diagonal entries.")
    return np.diag(q), np.atleast_2d(float(entry["R"])), str(entry.get("source", ""))


# ============================================================================ the law
def _estimator(setup: PendulumSetup, cfg: Mapping[str, Any], estimator: str) -> Any:
    sys = setup.sys
    if estimator == "none":
        return None
    if estimator == "luenberger":
        return Observer(sys, observer_gain(sys, cfg["observer"]["poles"]))
    kc = cfg["kalman"]
    Qw = np.diag(np.asarray(kc["process_std"], dtype=float) ** 2)
    Rv = np.diag(np.asarray(kc["measurement_std"], dtype=float) ** 2)
    return SteadyStateKalman.from_design(sys, kalman(sys, Qw, Rv), form="current")


def build_law(
    setup: PendulumSetup,
    controller: str,
    task: str,
    *,
    estimator: str = "luenberger",
    cfg: Mapping[str, Any] | None = None,
    Q: ArrayLike | None = None,
    R: ArrayLike | None = None,
) -> tuple[Any, dict[str, Any]]:
    """The output-feedback law of one case and a description of its design.

    Parameters
    ----------
    setup : PendulumSetup
    controller : {"lqr", "mpc"}
    task : {"regulate", "track"}
    estimator : {"luenberger", "kalman", "none"}
    cfg : mapping, optional
        Scenario data (default :func:`load_config`).
    Q, R : array_like, optional
        Override the data file's weights (e.g. the same weights for both controllers).

    Returns
    -------
    law : OutputFeedback, or the controller alone when ``estimator`` is "none"
        Output feedback about the equilibrium (:func:`output_feedback`); the controller
        acts on the absolute state and takes the absolute alpha reference.
    design : dict
        ``Q`` (diagonal), ``R``, ``source``, ``horizon`` (MPC), ``K`` (LQR, or the MPC's
        terminal LQR gain), closed-loop poles of ``A - B K``, observer poles.
    """
    c = load_config() if cfg is None else cfg
    _choice("estimator", estimator, ESTIMATORS)
    Qd, Rd, source = weights(c, controller, setup.equilibrium, task)
    if Q is not None:
        Qd, source = np.asarray(Q, dtype=float), "given"
    if R is not None:
        Rd = np.atleast_2d(np.asarray(R, dtype=float))
    sys = setup.sys
    info: dict[str, Any] = {
        "Q": np.diag(Qd).tolist(),
        "R": float(Rd[0, 0]),
        "source": source,
    }
    ctl: Any
    if controller == "lqr":
        K = lqr(sys, Qd, Rd).K
        # u = -K (x - x_eq - e1 (alpha_ref - alpha_eq)): the state reference is x_eq with
        # its alpha replaced by the absolute reference
        Nx = np.array([[1.0], [0.0], [0.0], [0.0]])
        ctl = StateFeedback(K, x_eq=setup.x_eq - Nx[:, 0] * setup.x_eq[0], Nx=Nx)
    else:
        N = int(c["mpc"]["horizon"])
        design = mpc(sys, Qd, Rd, N, u_min=-setup.u_max, u_max=setup.u_max, tracked=["alpha"])
        ctl = MPC(design, x_eq=setup.x_eq)
        K = design.K
        info["horizon"] = N
    info["K"] = np.asarray(K).ravel().tolist()
    poles = np.linalg.eigvals(sys.A - sys.B @ np.asarray(K))
    info["closed_loop_poles_abs"] = sorted(float(abs(p)) for p in poles)
    est = _estimator(setup, c, estimator)
    if est is not None:
        err = np.linalg.eigvals(sys.A - est.L @ sys.C)
        info["estimator_poles_abs"] = sorted(float(abs(p)) for p in err)
    return (ctl if est is None else output_feedback(setup, ctl, est)), info


def output_feedback(setup: PendulumSetup, controller: Any, estimator: Any) -> OutputFeedback:
    """The controller fed by ``estimator`` on the deviation model of the equilibrium.

    ``x̂ = x_eq + estimator(y - y_eq)`` with the measured angles ``y_eq = (alpha_eq,
    beta_eq)``, and the estimator fed the command that reaches the plant, ``clip(u, ±u_max)``
    (the law's command itself is not limited: the plant's bound clips it).
    """
    return OutputFeedback(
        controller,
        estimator,
        x_eq=setup.x_eq,
        y_eq=setup.x_eq[:2],
        applied=Saturation(-setup.u_max, setup.u_max),
    )


# ============================================================================ signals
def disturbances(cfg: Mapping[str, Any]) -> tuple[PulseDisturbance, ...]:
    """The pushes on the second arm: one rectangular pulse per ``starts`` entry."""
    dc = cfg["disturbance"]
    starts = [float(s) for s in dc["starts"]]
    amps = [float(a) for a in dc["amplitudes"]]
    if len(starts) != len(amps):
        raise ParameterError("disturbance.starts and disturbance.amplitudes need equal lengths.")
    dur = float(dc["duration"])
    return tuple(
        PulseDisturbance((str(dc["channel"]),), s, dur, a)
        for s, a in zip(starts, amps, strict=True)
    )


def reference_for(setup: PendulumSetup, task: str, cfg: Mapping[str, Any]) -> Any:
    """The absolute alpha reference: alpha_eq, or ``alpha_eq + a sin(w t)`` (002 sect. 5.4)."""
    _choice("task", task, TASKS)
    a0 = float(setup.x_eq[0])
    if task == "regulate":
        return ConstantReference([a0])
    amp = float(cfg["reference"]["amplitude"])
    w = float(cfg["reference"]["omega"])
    return FunctionReference(lambda t: [a0 + amp * math.sin(w * t)], 1)


# ============================================================================ metrics
def recovery_times(
    t: ArrayLike,
    err: ArrayLike,
    starts: Sequence[float],
    duration: float,
    band: float,
) -> list[float | None]:
    """Per pulse: time from its start until ``err`` stays below ``band`` (None: never).

    ``err`` (K,) is a non-negative error magnitude on the grid ``t``. A pulse's window
    runs from its start to the next pulse's start (or the end); the error must stay
    below ``band`` from the recovery sample to the window's end. A pulse that never
    lifts the error above the band recovers at its end (``duration``).
    """
    tt = np.asarray(t, dtype=float)
    e = np.asarray(err, dtype=float)
    out: list[float | None] = []
    ends = [*list(starts[1:]), np.inf]
    for s, nxt in zip(starts, ends, strict=True):
        win = (tt >= s - 1e-9) & (tt < nxt - 1e-9)
        idx = np.flatnonzero(win)
        if idx.size == 0:
            out.append(None)
            continue
        above = np.flatnonzero(e[idx] >= band)
        if above.size == 0:
            out.append(float(duration))
            continue
        last = idx[above[-1]]
        if last == idx[-1]:
            out.append(None)  # still outside the band at the window's end
        else:
            out.append(round(max(float(tt[last + 1] - s), float(duration)), 9))
    return out


def peak_errors(t: ArrayLike, err: ArrayLike, starts: Sequence[float]) -> list[float | None]:
    """Per pulse: the largest ``err`` from its start to the next pulse's start (or the
    end), the "peak overshoot" 002 (sect. 5) rates its laws by; None for a window
    without samples. (002's other metric, the settling time, is :func:`recovery_times`.)"""
    tt = np.asarray(t, dtype=float)
    e = np.asarray(err, dtype=float)
    out: list[float | None] = []
    for s, nxt in zip(starts, [*list(starts[1:]), np.inf], strict=True):
        win = (tt >= s - 1e-9) & (tt < nxt - 1e-9)
        out.append(float(np.max(e[win])) if np.any(win) else None)
    return out


def step_latency_us(law: Any, result: SimResult, *, repeats: int = 1) -> dict[str, float]:
    """Median and 99th percentile of the law's step time (µs), replayed on ``result``.

    The law is stepped on the recorded measurements and references; the replayed
    commands must equal the recorded ones (the law is pure), else RuntimeError.
    """
    y = np.asarray(result.y, dtype=float)
    r = np.asarray(result.r, dtype=float)
    u_rec = np.asarray(result.u_cmd, dtype=float)
    times = []
    for _ in range(max(1, repeats)):
        s = law.init()
        for k in range(y.shape[0]):
            yk, rk = y[k].copy(), r[k].copy()
            t0 = time.perf_counter_ns()
            u, s = law.step(s, yk, rk)
            times.append(time.perf_counter_ns() - t0)
            if not np.allclose(u, u_rec[k], rtol=0.0, atol=1e-9):
                raise RuntimeError(
                    f"replaying the law at sample {k} gave u = {u} instead of the recorded "
                    f"{u_rec[k]}: the law is not a pure function of its state and inputs."
                )
    us = np.asarray(times, dtype=float) / 1e3
    return {"median": float(np.median(us)), "p99": float(np.percentile(us, 99))}


def run_metrics(
    result: SimResult,
    setup: PendulumSetup,
    task: str,
    cfg: Mapping[str, Any],
) -> dict[str, Any]:
    """IAE/ISE/ITAE of alpha and beta, peak |u|, saturation, recovery (module docstring)."""
    t = np.asarray(result.t, dtype=float)
    x = np.asarray(result.x, dtype=float)
    r = np.asarray(result.r, dtype=float)[:, 0]
    e_a = x[:, 0] - r
    e_b = x[:, 1] - setup.x_eq[1]
    u_cmd = np.asarray(result.u_cmd, dtype=float)[:, 0]
    u_app = np.asarray(result.u, dtype=float)[:, 0]
    at_bound = np.abs(u_app) >= setup.u_max - 1e-9
    # held input: sample k acts over [t_k, t_{k+1}); the last sample has no interval
    held = np.diff(t)
    t_sat = float(np.sum(held * at_bound[:-1]))
    span = float(t[-1] - t[0])
    dc = cfg["disturbance"]
    band = float(cfg["run"]["recovery_band"])
    err = np.abs(e_b) if task == "track" else np.maximum(np.abs(e_a), np.abs(e_b))
    starts = [float(s) for s in dc["starts"]]
    rec = recovery_times(t, err, starts, float(dc["duration"]), band)
    return {
        "iae_alpha": iae(t, e_a),
        "ise_alpha": ise(t, e_a),
        "itae_alpha": itae(t, e_a),
        "iae_beta": iae(t, e_b),
        "ise_beta": ise(t, e_b),
        "itae_beta": itae(t, e_b),
        "max_abs_e_alpha": float(np.max(np.abs(e_a))),
        "max_abs_e_beta": float(np.max(np.abs(e_b))),
        "max_abs_u": float(np.max(np.abs(u_cmd))),
        "max_abs_u_applied": float(np.max(np.abs(u_app))),
        "time_in_saturation_s": t_sat,
        "saturation_fraction": t_sat / span,
        "clipped_fraction": float(np.sum(held * (np.abs(u_cmd - u_app) > 1e-9)[:-1]) / span),
        "recovery_band_rad": band,
        "recovery_s": rec,
        "peak_error_after_push_rad": peak_errors(t, err, starts),
    }


# ============================================================================ one run
@dataclass(frozen=True, eq=False)
class PendulumRun:
    """One simulated case: its result, law, design description and metrics."""

    controller: str
    equilibrium: str
    task: str
    estimator: str
    setup: PendulumSetup
    law: Any
    design: dict[str, Any]
    result: SimResult
    metrics: dict[str, Any]
    pulses: tuple[tuple[float, float], ...] = ()

    def report(self) -> dict[str, Any]:
        """JSON-serializable report of the run."""
        return {
            "controller": self.controller,
            "equilibrium": self.equilibrium,
            "x_eq": [float(v) for v in self.setup.x_eq],
            "task": self.task,
            "estimator": self.estimator,
            "design": self.design,
            **self.metrics,
            "outcome": f"{self.result.outcome.status}"
            + (f" ({self.result.outcome.reason})" if self.result.outcome.reason else ""),
        }


def run_pendulum(
    controller: str,
    equilibrium: str,
    task: str,
    *,
    estimator: str = "luenberger",
    seed: int = 0,
    cfg: Mapping[str, Any] | None = None,
    Q: ArrayLike | None = None,
    R: ArrayLike | None = None,
    t_final: float | None = None,
    latency: bool = True,
    design_params: WheelPendulumParams | None = None,
) -> PendulumRun:
    """Simulate one case on the nonlinear pendulum (module docstring).

    Parameters
    ----------
    controller, equilibrium, task, estimator : str
        See :data:`CONTROLLERS`, :data:`EQUILIBRIA`, :data:`TASKS`, :data:`ESTIMATORS`.
    seed : int
        Seed of the encoder noise (the same seed gives both controllers the same noise).
    cfg : mapping, optional
        Scenario data (default :func:`load_config`).
    Q, R : array_like, optional
        Weights overriding the data file's.
    t_final : float, optional
        Simulated time (default the data's ``run.t_final``).
    latency : bool
        Measure the per-step latency by replay (adds ``step_latency_us``).
    design_params : WheelPendulumParams, optional
        Parameters the law is designed with (identified ones); the plant keeps the defaults.
    """
    c = load_config() if cfg is None else cfg
    setup = pendulum_setup(equilibrium, c, design_params)
    law, design = build_law(setup, controller, task, estimator=estimator, cfg=c, Q=Q, R=R)
    loop = closed_loop(setup, task, estimator, c, t_final=t_final)
    result = simulate(law=law, rng=np.random.default_rng(seed), **loop)
    metrics = run_metrics(result, setup, task, c) if result.outcome.status == "completed" else {}
    if latency and metrics:
        metrics["step_latency_us"] = step_latency_us(law, result)
    return PendulumRun(
        controller, equilibrium, task, estimator, setup, law, design, result, metrics
    )


def closed_loop(
    setup: PendulumSetup,
    task: str,
    estimator: str,
    cfg: Mapping[str, Any],
    *,
    t_final: float | None = None,
) -> dict[str, Any]:
    """The keyword arguments of :func:`rotorlab.sim.simulate` for one case, but the law
    and the generator: plant (full state without an estimator), x0, t_final, dt_law,
    integrator, encoders, 002's pushes and the reference."""
    h = setup.h
    tf = float(cfg["run"]["t_final"]) if t_final is None else float(t_final)
    noise = float(cfg["sensor"]["noise_std"])
    plant: Any = setup.model
    sensors = None
    if estimator == "none":
        plant = FullStateOutput(setup.model)
    elif noise > 0.0:
        sensors = [Sensor(("alpha", "beta"), noise_variance=[noise**2, noise**2])]
    return {
        "model": plant,
        "x0": setup.x_eq,
        "t_final": tf,
        "dt_law": h,
        "integrator": RK4(dt=h / int(cfg["run"]["substeps"])),
        "sensors": sensors,
        "disturbances": disturbances(cfg),
        "reference": reference_for(setup, task, cfg),
    }


def _case_metrics(
    setup: PendulumSetup, task: str, cfg: Mapping[str, Any], result: SimResult
) -> dict[str, float]:
    """The numeric metrics of one run (:func:`run_metrics`), flattened."""
    out: dict[str, float] = {}
    for k, v in run_metrics(result, setup, task, cfg).items():
        if isinstance(v, (int, float)) and not isinstance(v, bool) and v is not None:
            out[k] = float(v)
    return out


def campaign_scenario(controller: str, equilibrium: str, task: str, estimator: str) -> Any:
    """One case as a :class:`rotorlab.campaign.Scenario` (module-level, picklable)."""
    from functools import partial

    from rotorlab.campaign import Scenario as CampaignScenario

    c = load_config()
    setup = pendulum_setup(equilibrium, c)
    law, _ = build_law(setup, controller, task, estimator=estimator, cfg=c)
    loop = closed_loop(setup, task, estimator, c)
    return CampaignScenario(
        model=loop["model"],
        law=law,
        t_final=loop["t_final"],
        dt_law=loop["dt_law"],
        metrics=partial(_case_metrics, setup, task, c),
        integrator=loop["integrator"],
        sensors=loop["sensors"],
        reference=loop["reference"],
    )


def campaign_plan_for(
    name: str, controller: str, equilibrium: str, task: str, estimator: str
) -> CampaignPlan:
    """The Monte Carlo of one case: the ``[campaign]`` table of pendulum.toml spreads the
    sourced parameters; 002's pushes in every run; encoder noise per run."""
    from functools import partial

    from rotorlab.campaign import ParameterSpread

    c = load_config()
    setup = pendulum_setup(equilibrium, c)
    cc = c["campaign"]
    spread = ParameterSpread.of_model(
        setup.model,
        list(cc["parameters"]),
        float(cc["spread_pct"]),
        x0=setup.x_eq.tolist(),
        disturbances=disturbances(c),
    )
    return CampaignPlan(
        scenario_fn=partial(campaign_scenario, controller, equilibrium, task, estimator),
        distribution=spread,
        campaign_id=f"{name}-{controller}-{equilibrium}-{task}-{estimator}-{spread.spread_pct:g}",
        varies=(
            f"{', '.join(cc['parameters'])} within ±{spread.spread_pct:g} %, 002's pushes, "
            "encoder noise per run"
        ),
    )


def _fly(
    controller: str, equilibrium: str, task: str, estimator: str, seed: int, law: Any
) -> dict[str, float]:
    c = load_config()
    setup = pendulum_setup(equilibrium, c)
    loop = closed_loop(setup, task, estimator, c)
    result = simulate(law=law, rng=np.random.default_rng(seed), **loop)
    return _case_metrics(setup, task, c, result)


# ============================================================================ compare
COMPARE_FIELDS = ("itae_alpha", "itae_beta", "max_abs_u", "saturation_fraction")


def compare(
    *,
    equilibrium: str = "down-up",
    task: str = "regulate",
    estimator: str = "luenberger",
    seed: int = 0,
    cfg: Mapping[str, Any] | None = None,
    design_params: WheelPendulumParams | None = None,
) -> dict[str, PendulumRun]:
    """Saturated LQR and MPC on the same pushes, noise and reference.

    Three runs: ``lqr`` and ``mpc`` with their 002 weights, and ``lqr-same-q``, the
    saturated LQR with the MPC's weights (the MPC's terminal law). The last one shows
    what the constraint handling alone changes: for one input, while only the first
    planned move meets the bound, the clipped LQR command *is* the MPC optimum (the
    cost over the free later moves is the LQ value function, quadratic in u_0 with its
    minimum at the LQR command), so the two coincide unless later moves are bound too.
    """
    c = load_config() if cfg is None else cfg
    kw: dict[str, Any] = {"estimator": estimator, "seed": seed, "cfg": c}
    kw["design_params"] = design_params
    runs = {
        "lqr": run_pendulum("lqr", equilibrium, task, **kw),
        "mpc": run_pendulum("mpc", equilibrium, task, **kw),
    }
    Qm, Rm, _ = weights(c, "mpc", equilibrium, task)
    runs["lqr-same-q"] = run_pendulum("lqr", equilibrium, task, **kw, Q=Qm, R=Rm)
    return runs


def format_compare_table(rows: Mapping[str, Mapping[str, Any]]) -> str:
    """The comparison as a fixed-width text table (one line per controller)."""
    head = (
        f"{'controller':<12}{'ITAE alpha':>12}{'ITAE beta':>12}{'max|u| cmd':>12}"
        f"{'sat. frac.':>12}{'median us':>11}{'p99 us':>9}  outcome"
    )
    lines = [head, "-" * len(head)]
    for name, r in rows.items():
        if "itae_alpha" not in r:
            lines.append(
                f"{name:<12}{'-':>12}{'-':>12}{'-':>12}{'-':>12}{'-':>11}{'-':>9}  "
                f"{r.get('outcome', '')}"
            )
            continue
        lat = r["step_latency_us"]
        lines.append(
            f"{name:<12}{r['itae_alpha']:>12.4f}{r['itae_beta']:>12.4f}{r['max_abs_u']:>12.3f}"
            f"{r['saturation_fraction']:>12.4f}{lat['median']:>11.1f}{lat['p99']:>9.1f}  "
            f"{r.get('outcome', '')}"
        )
    return "\n".join(lines)


# ============================================================================ registry
def _write(
    report: dict[str, Any],
    out: Path | None,
    plots: bool,
    runs: Mapping[str, Any],
    details: Mapping[str, Any] | None,
) -> None:
    """report.txt, report.json (strict JSON), ``<run>_trajectory.csv`` per run, runs.json
    (compare) and (``plots``) the figures of the runs under ``out``: every run, whatever its
    outcome (a diverged or stopped run is drawn up to its end, its outcome in the title)."""
    if out is None:
        return
    from rotorlab.report import format_report, write_json

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files: dict[str, str] = {}
    if plots:
        from rotorlab.report.pendulum_figures import compare_figure, run_figure

        for name, run in runs.items():  # every outcome; run_figure titles it
            path = out / f"{name}.png"
            run_figure(path, run, title=f"{name}: {run.equilibrium}, {run.task}")
            files[f"figure_{name}"] = str(path)
        if len(runs) > 1:
            path = out / "compare.png"
            compare_figure(path, dict(runs), title="same pushes, same noise")
            files["figure_compare"] = str(path)
    for name, run in runs.items():
        path = out / f"{name}_trajectory.csv"
        run.result.to_csv(path, units=TRAJECTORY_UNITS)
        files[f"trajectory_{name}"] = str(path)
    if details is not None:
        files["runs_json"] = str(out / "runs.json")
        write_json(details, out / "runs.json")
    files["report_json"] = str(out / "report.json")
    files["report_text"] = str(out / "report.txt")
    report["files"] = files
    write_json(report, out / "report.json")
    (out / "report.txt").write_text(format_report(report), encoding="utf-8")


#: Units of the trajectory CSV columns the model does not name: the law's reference r0 is
#: the first arm's angle alpha (rad); the rest come from the rig table of SimResult.
TRAJECTORY_UNITS = {"r.r0": "rad"}


def design_params_file(value: object) -> str:
    """``--params``: a TOML file of WheelPendulumParams (``rotorlab identify``'s output or
    a plain parameter file), checked by loading it; returns its path as a string."""
    from rotorlab.ident.rigs import load_params

    if not isinstance(value, (str, Path)) or not str(value) or "\x00" in str(value):
        raise InvalidOptionError(
            f"params must be the path of a parameter TOML file, got {value!r}."
        )
    if not Path(value).is_file():
        raise InvalidOptionError(f"params: there is no parameter file {str(value)!r}.")
    text = Path(value).read_text(errors="replace")
    if not any("=" in ln and not ln.lstrip().startswith("#") for ln in text.splitlines()):
        raise InvalidOptionError(
            f"params: {str(value)!r} sets no parameter (give lines like 'L1 = 0.127')."
        )
    load_params(value, WheelPendulumParams)
    return str(value)


_COMMON_OPTIONS = (
    ScenarioOption("equilibrium", "down-up", "002 case: first arm, then second arm", EQUILIBRIA),
    ScenarioOption("task", "regulate", "regulation, or sine tracking of alpha", TASKS),
    ScenarioOption("estimator", "luenberger", "state estimate from alpha, beta", ESTIMATORS),
    ScenarioOption(
        "params",
        None,
        "parameter TOML (e.g. rotorlab identify's) the laws are designed with; plant: defaults",
        check=design_params_file,
    ),
)


def _run_only_params(opts: Mapping[str, Any]) -> None:
    if opts.get("params") is not None:
        from rotorlab.errors import CapabilityError

        raise CapabilityError(
            "params (identified parameters for the design) applies to `rotorlab run` and "
            "`rotorlab codegen`; campaigns spread the default parameters."
        )


@dataclass(eq=False)
class PendulumScenario:
    """``pendulum-lqr``, ``pendulum-mpc`` or ``pendulum-compare`` (registry protocol).

    (Not frozen: the registry's Scenario protocol declares plain attributes.)
    """

    name: str
    description: str
    controller: str  # "lqr", "mpc" or "compare"
    options: tuple[ScenarioOption, ...] = _COMMON_OPTIONS

    def run(
        self,
        *,
        seed: int = 0,
        out: Path | None = None,
        plots: bool = True,
        progress: Callable[[str], None] | None = None,
        **options: Any,
    ) -> dict[str, Any]:
        """Run the scenario; the report is JSON-serializable, files only under ``out``."""
        opts = check_options(self, options)
        seed, out, plots, progress = check_run(seed=seed, out=out, plots=plots, progress=progress)
        eq, task, est = opts["equilibrium"], opts["task"], opts["estimator"]
        dp = None
        if opts.get("params") is not None:
            from rotorlab.ident.rigs import load_params

            dp = load_params(opts["params"], WheelPendulumParams)
        if progress is not None:
            progress(f"{self.name}: {eq}, {task}, {est} on the nonlinear pendulum")
        cfg = load_config()
        runs: dict[str, PendulumRun]
        if self.controller == "compare":
            runs = compare(
                equilibrium=eq, task=task, estimator=est, seed=seed, cfg=cfg, design_params=dp
            )
            rows = {k: v.report() for k, v in runs.items()}
            summary = {
                k: {f: rows[k].get(f) for f in (*COMPARE_FIELDS, "step_latency_us")} for k in rows
            }
            report: dict[str, Any] = {
                "table": format_compare_table(rows),
                "scenario": self.name,
                "equilibrium": eq,
                "task": task,
                "estimator": est,
                "seed": seed,
                **summary,
            }
            details = rows
        else:
            run = run_pendulum(
                self.controller, eq, task, estimator=est, seed=seed, cfg=cfg, design_params=dp
            )
            runs = {self.controller: run}
            report = {"scenario": self.name, "seed": seed, **run.report()}
            details = None
        if dp is not None:
            report["design_params"] = str(opts["params"])
        from rotorlab.report import jsonable

        report = jsonable(report)
        _write(report, out, plots, runs, details)
        if progress is not None:
            progress(f"{self.name}: done")
        return report

    def campaign(self, **options: Any) -> CampaignPlan:
        """Monte Carlo of the case (:func:`campaign_plan_for`); pendulum-compare's is the
        MPC's (the saturated LQR's is ``montecarlo pendulum-lqr``)."""
        opts = check_options(self, options)
        _run_only_params(opts)
        ctl = "mpc" if self.controller == "compare" else self.controller
        eq, task, est = opts["equilibrium"], opts["task"], opts["estimator"]
        return campaign_plan_for(self.name, ctl, eq, task, est)

    def flight_law(self, *, seed: int = 0, **options: Any) -> FlightLaw:
        """The case's output-feedback law and one recorded run (pendulum-compare: the MPC)."""
        from functools import partial

        opts = check_options(self, options)
        seed = check_seed(seed)
        ctl = "mpc" if self.controller == "compare" else self.controller
        eq, task, est = opts["equilibrium"], opts["task"], opts["estimator"]
        dp = None
        if opts.get("params") is not None:
            from rotorlab.ident.rigs import load_params

            dp = load_params(opts["params"], WheelPendulumParams)
        run = run_pendulum(ctl, eq, task, estimator=est, seed=seed, latency=False, design_params=dp)
        res = run.result
        return FlightLaw(
            law=run.law,
            name=f"pendulum_{ctl}",
            y=np.asarray(res.y),
            r=np.asarray(res.r),
            report=_case_metrics(run.setup, task, load_config(), res),
            fly=partial(_fly, ctl, eq, task, est, seed),
        )


for _sc in (
    PendulumScenario(
        "pendulum-lqr", "002 sect. 5.1-5.2: LQR + observer on the wheel pendulum, pushes", "lqr"
    ),
    PendulumScenario(
        "pendulum-mpc", "002 sect. 5.3-5.4: MPC (N = 10, |u| <= 1) + observer, pushes", "mpc"
    ),
    PendulumScenario(
        "pendulum-compare",
        "saturated LQR vs MPC on the same pushes (ITAE, |u|, latency)",
        "compare",
    ),
):
    register(_sc)
