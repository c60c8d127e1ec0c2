"""Reference 003's robust quadrotor controller: ``robust-track``, ``robust-disturbance``,
``robust-seastates`` (003 sect. 4.2-4.5).

Wiring only; the parts are library ones:

- plant: :class:`~rotorlab.models.Quadrotor6DOF` with 003's table 1
  (``Quadrotor6DOF.preset("003")``); 003 has no actuator model, so only the model's box
  of inputs (thrust 0..4 F_max, ``|tau_x|, |tau_y| <= l F_max``, ``|tau_z| <= 2 kappa F_max`` with
  thrust-to-weight 2, assumed) clips the commands, as the loop always does. Per-rotor
  limits (:class:`~rotorlab.sim.RotorSaturation`) are left out on purpose: 003's law has
  no anti-windup, and from 003's initial yaw error (0.5 rad, a yaw torque demand of
  7.7 N m against 0.27 N m) the rotor-saturated loop diverges;
- controller: :class:`~rotorlab.laws.ESSPC` (outer, 003 sect. 3.2) and
  :class:`~rotorlab.laws.NonlinearHinfAttitude` (inner, sect. 3.3) in a
  :class:`~rotorlab.laws.PositionAttitudeCascade`, with the settings of 003 sect. 4.2
  (``data/robust.toml``);
- estimator (``estimator="kalman"``, 003 sect. 3.4 / 4.3): the six measured states
  ``(x, y, z, phi, theta, psi)`` with noise, filtered by a steady-state Kalman gain of the
  hover linearization (:func:`rotorlab.design.kalman`) with the nonlinear model's
  prediction (:class:`~rotorlab.laws.NonlinearPredictionKalman`); 003 prints no
  covariances, 004's are used;
- disturbances: 003's force steps (:func:`rotorlab.sim.steps_003`) and Dryden wind at 003's
  sea states (:meth:`rotorlab.sim.DrydenWind.sea_state`) through quadratic drag
  (:class:`~rotorlab.sim.WindForce`);
- the comparison LQR of ``robust-seastates``: :func:`rotorlab.design.lqr` on the hover
  linearization (zero-order hold at the law period), Bryson weights (``[lqr]``), with the
  position feedforward of :func:`rotorlab.design.tracking_gains`; it has no integral
  action, so the sea states' mean wind leaves it off the reference. The LQI
  (:func:`rotorlab.design.lqi` on the same plant with the same Q and R plus integrator
  weights ``[lqi]``, flown as :class:`~rotorlab.laws.TrackingIntegral` with clamping
  anti-windup, as in quad-course) is the fair comparison: integral action on both sides.

Every part has a compiled kernel (the cascade's, the filter's, the quintic reference's,
the wind's), so the scenarios' own runs fly the compiled loop (:func:`scenario_fast`:
compiled on first use, then loaded from the disk cache; equal to the NumPy loop to
round-off); the constrained E-SSPC (``esspc.constrained = true``) flies in NumPy.

003's undefined parts and what is assumed (also in the TOML): no sample time (0.002 s
inner, 0.02 s outer), no terminal weight P (the Riccati cost-to-go at hover), no γ (2; the
gains do not depend on it), no actuator limits (thrust-to-weight 2), no yaw reference
(0), no noise covariances (004's), no drag data (C_d A = 0.05 m²); its torques are the
generalized ones (mapped to body torques exactly here).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import partial
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from rotorlab.design import hinf_attitude_design, kalman, lqi, lqr, tracking_gains
from rotorlab.errors import CapabilityError, DomainError, InvalidOptionError
from rotorlab.laws import (
    ESSPC,
    ESSPC_REFERENCES,
    NonlinearHinfAttitude,
    NonlinearPredictionKalman,
    OutputFeedback,
    PositionAttitudeCascade,
    StateFeedback,
    TrackingIntegral,
)
from rotorlab.linear import discretize
from rotorlab.metrics import ise, itae, recovery_time, saturation_fraction, step_info
from rotorlab.modeling import linearize, operating_point
from rotorlab.models import Quadrotor6DOF
from rotorlab.planning import QuinticReference, QuinticTransfer
from rotorlab.scenarios.registry import (
    CampaignPlan,
    FlightLaw,
    ScenarioOption,
    check_options,
    check_run,
    check_seed,
    law_period_dividing,
    register,
)
from rotorlab.sim import (
    RK4,
    ConstantReference,
    DrydenWind,
    FullStateOutput,
    FunctionReference,
    QuadraticDrag,
    Saturation,
    Sensor,
    SimResult,
    WindForce,
    simulate,
    steps_003,
)

__all__ = [
    "CONTROLLERS",
    "MEASURED",
    "REFERENCES",
    "RobustScenario",
    "attitude_references",
    "cascade_law",
    "esspc_reference",
    "kalman_estimator",
    "load_config",
    "lqi_law",
    "lqr_law",
    "quintic_transfer",
    "robust_law",
    "run_robust",
    "scenario_fast",
    "seastate_study",
]

MEASURED = ("x", "y", "z", "phi", "theta", "psi")
CONTROLLERS = ("esspc-hinf", "lqr", "lqi")
AXES = ("x", "y", "z")
ANGLES = ("phi", "theta", "psi")


def load_config() -> dict[str, Any]:
    """``data/robust.toml``."""
    text = resources.files("rotorlab.scenarios").joinpath("data", "robust.toml").read_text()
    return tomllib.loads(text)


def _model() -> Quadrotor6DOF:
    return Quadrotor6DOF.preset("003")


def _dt(cfg: Mapping[str, Any], dt_law: float | None) -> float:
    return float(cfg["run"]["dt_law"]) if dt_law is None else float(dt_law)


# ============================================================================ laws
def cascade_law(
    model: Quadrotor6DOF, cfg: Mapping[str, Any], dt_law: float
) -> PositionAttitudeCascade:
    """003's E-SSPC outer loop and nonlinear H∞ inner loop with the TOML's settings."""
    e, h = cfg["esspc"], cfg["hinf"]
    every = int(cfg["run"]["outer_every"])
    p = model.params
    lo, hi = model.input_bounds
    outer = ESSPC(
        mass=p.m,
        dt=every * dt_law,
        g=p.g,
        N2z=int(e["N2z"]),
        Nuz=int(e["Nuz"]),
        N2xy=int(e["N2xy"]),
        Nuxy=int(e["Nuxy"]),
        Qz=e["Qz"],
        Rz=float(e["Rz"]),
        Qxy=e["Qxy"],
        Rxy=e["Rxy"],
        terminal=str(e["terminal"]),
        thrust_min=float(lo[0]),
        thrust_max=float(hi[0]),
        max_tilt=float(e["max_tilt"]),
        constrained=bool(e["constrained"]),
    )
    design = hinf_attitude_design(
        float(h["omega1"]),
        float(h["omega2"]),
        float(h["omega3"]),
        float(h["omega_u"]),
        gamma=float(h["gamma"]),
    )
    inner = NonlinearHinfAttitude(model, design, dt_law)
    return PositionAttitudeCascade(outer, inner, every)


def _hover_plant(model: Quadrotor6DOF, dt_law: float) -> Any:
    op = operating_point(model, model.hover_state(), model.hover_input(), label="hover")
    return discretize(linearize(model, op), dt_law, "zoh")  # type: ignore[arg-type]


def kalman_estimator(
    model: Quadrotor6DOF, cfg: Mapping[str, Any], dt_law: float, x0: np.ndarray
) -> NonlinearPredictionKalman:
    """003 sect. 3.4's filter on the six measured states (gain of the hover linearization)."""
    k = cfg["kalman"]
    plant = _hover_plant(model, dt_law)
    Rv = np.diag([float(k["sigma2_pos"])] * 3 + [float(k["sigma2_ang"])] * 3)
    Qw = float(k["sigma2_state"]) * np.eye(12)
    M = kalman(plant, Qw, Rv).M
    if M is None:  # only a continuous design has none; the plant is discretized above
        raise DomainError("the Kalman design is continuous; discretize the plant first.")
    return NonlinearPredictionKalman(model, M, dt_law, measured=MEASURED, x0=x0)


def robust_law(
    model: Quadrotor6DOF,
    cfg: Mapping[str, Any],
    dt_law: float,
    estimator: str,
    x0: np.ndarray,
) -> Any:
    """The cascade fed the true state (``"none"``) or the Kalman estimate (``"kalman"``)."""
    law = cascade_law(model, cfg, dt_law)
    if estimator == "none":
        return law
    est = kalman_estimator(model, cfg, dt_law, x0)
    lo, hi = model.input_bounds
    return OutputFeedback(law, est, applied=Saturation(lo, hi))


def lqr_law(model: Quadrotor6DOF, cfg: Mapping[str, Any], dt_law: float) -> StateFeedback:
    """The comparison LQR: hover linearization, ZOH at ``dt_law``, Bryson weights."""
    plant = _hover_plant(model, dt_law)
    d = lqr(plant, np.diag(cfg["lqr"]["Q"]), np.diag(cfg["lqr"]["R"]))
    tg = tracking_gains(plant, list(AXES))
    return StateFeedback(
        d.K, x_eq=model.hover_state(), u_eq=model.hover_input(), Nx=tg.Nx, Nu=tg.Nu
    )


def lqi_law(model: Quadrotor6DOF, cfg: Mapping[str, Any], dt_law: float) -> TrackingIntegral:
    """The comparison LQI: :func:`rotorlab.design.lqi` on the LQR's plant (hover
    linearization, ZOH at ``dt_law``) with the LQR's Q and R and integrators of x, y, z
    weighted by ``[lqi] Q_int`` (per (m s)^2, converted to the per-sample integrators
    ``z[k+1] = z[k] + r - y`` of :func:`rotorlab.linear.with_integral_action`:
    ``z = ∫e dt / dt``, so the weight on z is ``Q_int dt^2``), flown as quad-course's
    :class:`~rotorlab.laws.TrackingIntegral` about the hover at the reference with
    ``[lqi] anti_windup`` at the model's input box."""
    plant = _hover_plant(model, dt_law)
    w = cfg["lqi"]
    q_int = dt_law**2 * np.asarray(w["Q_int"], dtype=float)
    Q = np.diag(np.concatenate([np.asarray(cfg["lqr"]["Q"], dtype=float), q_int]))
    d = lqi(plant, Q, np.diag(cfg["lqr"]["R"]), list(AXES))
    lo, hi = model.input_bounds
    return TrackingIntegral.from_gains(
        d.Kx,
        d.Kz,
        plant.C[plant.output_index(list(AXES)), :],
        u_eq=model.hover_input(),
        u_min=lo,
        u_max=hi,
        anti_windup=str(w["anti_windup"]),
        measured_index=(0, 1, 2),
    )


def _comparison_law(
    controller: str, model: Quadrotor6DOF, cfg: Mapping[str, Any], dt_law: float
) -> Any:
    """One of :data:`CONTROLLERS` built for the sea-state study."""
    if controller == "esspc-hinf":
        return cascade_law(model, cfg, dt_law)
    if controller == "lqr":
        return lqr_law(model, cfg, dt_law)
    if controller == "lqi":
        return lqi_law(model, cfg, dt_law)
    raise InvalidOptionError(
        f"unknown controller {controller!r}; choose one of {', '.join(CONTROLLERS)}."
    )


#: The position references of robust-track and robust-disturbance (option ``reference``).
REFERENCES = ("step", "quintic")


def quintic_transfer(cfg: Mapping[str, Any]) -> QuinticTransfer:
    """The minimum-jerk move ``track.x0 -> track.xr`` over ``track.quintic_duration`` s
    from t = 0 (:class:`rotorlab.planning.QuinticTransfer`)."""
    tr = cfg["track"]
    return QuinticTransfer(tr["x0"], tr["xr"], float(tr["quintic_duration"]))


def esspc_reference(transfer: QuinticTransfer, psi_r: float, t: float) -> np.ndarray:
    """:data:`~rotorlab.laws.ESSPC_REFERENCES` at ``t``: the transfer's position, velocity
    and acceleration (the virtual reference vehicle's inputs, 003 eq. 17, come from the
    acceleration) and the yaw reference ``psi_r`` (rad)."""
    return QuinticReference(transfer, (psi_r,))(t)


def _reference(
    controller: str, cfg: Mapping[str, Any], reference: str = "step"
) -> ConstantReference | FunctionReference:
    tr = cfg["track"]
    xr = [float(v) for v in tr["xr"]]
    if reference == "quintic":
        if controller != "esspc-hinf":
            raise CapabilityError(
                f"the quintic reference is wired for the E-SSPC + H-inf cascade, not {controller}."
            )
        fn = QuinticReference(quintic_transfer(cfg), (float(tr["psi_r"]),))
        return FunctionReference(fn, len(ESSPC_REFERENCES))
    if controller == "lqr":
        return ConstantReference(xr)
    if controller == "lqi":
        # TrackingIntegral's r = (x_ref, u_ref): the hover at the reference
        model = _model()
        hover = model.hover_state(xr, yaw=float(tr["psi_r"]))
        return ConstantReference([*hover, *model.hover_input()])
    return ConstantReference([*xr, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, float(tr["psi_r"])])


def _x0(model: Quadrotor6DOF, cfg: Mapping[str, Any]) -> np.ndarray:
    tr = cfg["track"]
    x0 = model.hover_state(tr["x0"])
    x0[6:9] = [float(v) for v in tr["eta0"]]
    return x0


# ============================================================================ runs
@dataclass(frozen=True, eq=False)
class RobustRun:
    """One run: the law, its result, the metrics, and the held attitude references
    ``(phi_r, theta_r, psi_r)`` at every sample (:func:`attitude_references`)."""

    kind: str
    controller: str
    estimator: str
    law: Any
    result: SimResult
    metrics: dict[str, Any]
    baseline: SimResult | None = None
    attitude_reference: np.ndarray | None = None


def _loop(
    model: Quadrotor6DOF,
    cfg: Mapping[str, Any],
    dt_law: float,
    estimator: str,
    t_final: float,
    controller: str = "esspc-hinf",
    reference: str = "step",
) -> dict[str, Any]:
    """simulate's keyword arguments but the model, the law and the rng."""
    k = cfg["kalman"]
    sensors = None
    if estimator == "kalman":
        var = [float(k["sigma2_pos"])] * 3 + [float(k["sigma2_ang"])] * 3
        sensors = [Sensor(MEASURED, noise_variance=var)]
    return {
        "x0": _x0(model, cfg),
        "t_final": t_final,
        "dt_law": dt_law,
        "integrator": RK4(dt=dt_law / int(cfg["run"]["substeps"])),
        "u0": model.hover_input(),
        "sensors": sensors,
        "actuators": None,
        "reference": _reference(controller, cfg, reference),
    }


def _plant(model: Quadrotor6DOF, estimator: str) -> Any:
    return FullStateOutput(model) if estimator == "none" else model


def run_robust(
    kind: str,
    *,
    estimator: str = "none",
    dt_law: float | None = None,
    seed: int = 0,
    cfg: Mapping[str, Any] | None = None,
    t_final: float | None = None,
    law: Any = None,
    reference: str = "step",
    fast: bool | None = None,
) -> RobustRun:
    """``kind`` "track" (no disturbance) or "disturbance" (003's force steps).

    ``reference`` "step" (003's: the position reference jumps to ``track.xr`` at t = 0) or
    "quintic" (:func:`quintic_transfer`: a minimum-jerk move over
    ``track.quintic_duration`` s, its velocity and acceleration fed to the E-SSPC).

    ``law`` flies instead of the Python law (e.g. the generated C through
    :class:`rotorlab.codegen.CompiledLaw`); the metrics replay the Python law for the
    attitude references it held.

    ``fast`` is :func:`rotorlab.sim.simulate`'s (None: the automatic backend; the
    scenario's run passes True when the loop has a compiled form, :func:`scenario_fast`).
    """
    c = load_config() if cfg is None else cfg
    model = _model()
    h = _dt(c, dt_law)
    section = c["track"] if kind == "track" else c["disturbance"]
    T = float(section["t_final"]) if t_final is None else float(t_final)
    if reference not in REFERENCES:
        raise InvalidOptionError(
            f"unknown reference {reference!r}; choose one of {', '.join(REFERENCES)}."
        )
    loop = _loop(model, c, h, estimator, T, reference=reference)
    python_law = robust_law(model, c, h, estimator, loop["x0"])
    flown = python_law if law is None else law
    plant = _plant(model, estimator)
    result = simulate(plant, flown, rng=np.random.default_rng(seed), fast=fast, **loop)
    baseline = None
    if kind == "disturbance":
        # the same flight without the steps (same seed: the same noise) is the baseline;
        # the disturbance's effect is the difference, free of the tracking transient
        baseline = result
        result = simulate(
            plant,
            flown,
            rng=np.random.default_rng(seed),
            disturbances=[steps_003(float(c["disturbance"]["magnitude"]))],
            fast=fast,
            **loop,
        )
    eta_r = attitude_references(python_law, result)
    metrics = {
        "reference": reference,
        **_metrics(kind, python_law, result, c, baseline, eta_r=eta_r),
    }
    return RobustRun(kind, "esspc-hinf", estimator, python_law, result, metrics, baseline, eta_r)


def scenario_fast(
    kind: str,
    *,
    estimator: str = "none",
    dt_law: float | None = None,
    reference: str = "step",
    cfg: Mapping[str, Any] | None = None,
) -> bool | None:
    """``fast`` for the scenario's own runs: True when its loop has a compiled form (every
    part has a kernel: it is compiled on first use, 10-60 s once, and numba's disk cache
    keeps it for later runs and processes), else None (the NumPy loop, the reason in
    ``SimResult.backend_note``: the constrained E-SSPC, whose QP has no compiled solver).
    ``kind`` "track", "disturbance" or "seastates" (its E-SSPC + H∞ loop under the wind
    decides for the study's three controllers). Costs a bind and the kernels' build (no
    compiling)."""
    from rotorlab.sim import bind
    from rotorlab.sim.compiled import compiled_plan

    c = load_config() if cfg is None else cfg
    model = _model()
    h = _dt(c, dt_law)
    if kind == "seastates":
        loop = _loop(model, c, h, "none", 2 * h)
        law = _comparison_law("esspc-hinf", model, c, h)
        sc = c["seastates"]
        wind = DrydenWind.sea_state(str(sc["names"][0]), altitude=float(sc["altitude"]))
        dists: list[Any] = [WindForce(wind, QuadraticDrag(float(sc["cd_area"])))]
    else:
        loop = _loop(model, c, h, estimator, 2 * h, reference=reference)
        law = robust_law(model, c, h, estimator, loop["x0"])
        dists = [steps_003(float(c["disturbance"]["magnitude"]))] if kind == "disturbance" else []
    bound = bind(
        _plant(model, "none" if kind == "seastates" else estimator),
        law,
        rng=np.random.default_rng(0),
        disturbances=dists,
        fast=False,
        **loop,
    )
    return None if isinstance(compiled_plan(bound), str) else True


def attitude_references(law: Any, result: SimResult) -> np.ndarray:
    """The held (phi_r, theta_r, psi_r) at every sample, replayed (the law is pure)."""
    y = np.asarray(result.y, dtype=float)
    r = np.asarray(result.r, dtype=float)
    if isinstance(law, PositionAttitudeCascade):  # the outer law alone, at its samples
        return law.held_commands(y, r)[:, 1:4]
    s = law.init()
    out = np.empty((y.shape[0], 3))
    for k in range(y.shape[0]):
        _, s = law.step(s, y[k], r[k])
        cs = s.controller if hasattr(s, "controller") else s
        out[k] = cs.held[1:4]
    return out


def _num(v: float) -> float | None:
    return None if not math.isfinite(v) else float(v)


def _metrics(
    kind: str,
    law: Any,
    result: SimResult,
    cfg: Mapping[str, Any],
    baseline: SimResult | None = None,
    *,
    eta_r: np.ndarray | None = None,
) -> dict[str, Any]:
    """The report's numbers (``eta_r``: the held attitude references when already
    replayed, else replayed here). track: per-axis settling (2 %, 5 %), rise time, overshoot
    (of the position against the final target ``xr``), angle transients (of the angle
    itself and of the attitude tracking error, the angle minus the outer loop's held
    reference, into ``angle_band``), the position tracking error (the position minus the
    recorded reference, a step or a quintic) over the whole run and after
    ``bound_after``, the same of the attitude tracking error; disturbance: after each step, the
    peak deviation and the recovery time into ``recovery_tol``, of the difference from
    ``baseline`` (the undisturbed flight) when given, else of the error itself."""
    tr = cfg["track"]
    t = np.asarray(result.t, dtype=float)
    x = np.asarray(result.x, dtype=float)
    xr = np.asarray(tr["xr"], dtype=float)
    x0 = np.asarray(tr["x0"], dtype=float)
    if eta_r is None:
        eta_r = attitude_references(law, result)
    eta = x[:, 6:9]
    att_err = eta - eta_r
    att_err[:, 2] = np.remainder(att_err[:, 2] + np.pi, 2 * np.pi) - np.pi
    out: dict[str, Any] = {"outcome": result.outcome.status}
    if kind == "track":
        band = float(tr["settle_band"])
        for i, a in enumerate(AXES):
            info = step_info(t, x[:, i], target=float(xr[i]), initial=float(x0[i]), band=band)
            info5 = step_info(t, x[:, i], target=float(xr[i]), initial=float(x0[i]), band=0.05)
            out[f"settling_time_{a}_s"] = _num(info.settling_time)
            out[f"settling_time_5pct_{a}_s"] = _num(info5.settling_time)
            out[f"rise_time_{a}_s"] = _num(info.rise_time)
            out[f"overshoot_{a}_pct"] = 100.0 * info.overshoot
            out[f"transient_003_{a}_s"] = float(tr["transient_003"][i])
        ab = float(tr["angle_band"])
        psi_r = float(tr["psi_r"])
        for i, a in enumerate(ANGLES):
            target = psi_r if a == "psi" else 0.0
            out[f"transient_{a}_s"] = _num(recovery_time(t, eta[:, i] - target, ab))
        for i, a in enumerate(ANGLES):
            out[f"attitude_tracking_transient_{a}_s"] = _num(recovery_time(t, att_err[:, i], ab))
        # the yaw starts 0.5 rad off (eta0): how far its error swings past zero (rad)
        e_psi = att_err[:, 2]
        out["overshoot_psi_rad"] = float(max(0.0, np.max(-np.sign(e_psi[0]) * e_psi)))
        out["angle_transient_003_s"] = float(tr["angle_transient_003"])
        pos_err = x[:, 0:3] - np.asarray(result.r, dtype=float)[:, 0:3]
        out["peak_position_tracking_error_m"] = float(np.max(np.abs(pos_err)))
        keep = t >= float(tr["bound_after"])
        out["bound_after_s"] = float(tr["bound_after"])
        late = bool(np.any(keep))  # a run shorter than bound_after has no bound
        out["max_position_error_m"] = float(np.max(np.abs(pos_err[keep]))) if late else None
        out["max_attitude_tracking_error_rad"] = (
            float(np.max(np.abs(att_err[keep]))) if late else None
        )
        out["position_error_bound_003_m"] = float(tr["error_bound_003"][0])
        out["attitude_error_bound_003_rad"] = float(tr["error_bound_003"][1])
        out["peak_attitude_tracking_error_rad"] = float(np.max(np.abs(att_err)))
    else:
        dc = cfg["disturbance"]
        times = [float(v) for v in dc["times"]]
        tol_p, tol_a = (float(v) for v in dc["recovery_tol"])
        if baseline is not None:
            xb = np.asarray(baseline.x, dtype=float)
            dev_p, dev_a = x[:, 0:3] - xb[:, 0:3], eta - xb[:, 6:9]
            out["measured_against"] = "the undisturbed flight (same seed)"
        else:
            dev_p, dev_a = x[:, 0:3] - xr, att_err
            out["measured_against"] = "the references"
        ends = [*times[1:], float(t[-1])]
        for j, (t0, t1) in enumerate(zip(times, ends, strict=True)):
            a = AXES[j]
            w = (t >= t0) & (t <= t1)
            out[f"peak_deviation_{a}_m"] = float(np.max(np.abs(dev_p[w, j])))
            out[f"recovery_{a}_s"] = _num(
                recovery_time(t, dev_p[:, j], tol_p, t_start=t0, t_end=t1)
            )
            out[f"peak_angle_deviation_after_A{a}_rad"] = float(np.max(np.abs(dev_a[w])))
            rec = [recovery_time(t, dev_a[:, i], tol_a, t_start=t0, t_end=t1) for i in range(3)]
            out[f"recovery_angles_after_A{a}_s"] = _num(max(rec))
        out["recovery_tol_m_rad"] = [tol_p, tol_a]
        out["recovery_position_003_s"] = float(dc["recovery_003"][0])
        out["recovery_angles_003_s"] = float(dc["recovery_003"][1])
    for k in [k for k, v in out.items() if v is None]:
        out[f"{k}_reason"] = (
            "the run ends before bound_after"
            if k.startswith("max_")
            else "still outside the band at the end of its window (the next step or t_final)"
        )
    for name in ("thrust", "tau_x", "tau_y", "tau_z"):
        out[f"saturated_{name}_fraction"] = float(saturation_fraction(result, input=name))
    return out


# ============================================================================ sea states
def _seastate_metrics(cfg: Mapping[str, Any], result: SimResult) -> dict[str, float]:
    """ITAE and ISE of the position error (sums over x, y, z; the whole flight), the max
    position error (m, Euclidean) and attitude deviation from (0, 0, psi_r) (rad) from
    ``seastates.bound_after`` on (after the move has settled, so they measure the wind,
    not the step)."""
    tr = cfg["track"]
    xr = np.asarray(tr["xr"], dtype=float)
    t = np.asarray(result.t, dtype=float)
    x = np.asarray(result.x, dtype=float)
    e = x[:, 0:3] - xr
    att = x[:, 6:9] - np.array([0.0, 0.0, float(tr["psi_r"])])
    keep = t >= float(cfg["seastates"]["bound_after"])
    e_late, att_late = e[keep], att[keep]
    return {
        "itae": float(sum(itae(t, e[:, i]) for i in range(3))),
        "ise": float(sum(ise(t, e[:, i]) for i in range(3))),
        "max_position_error_m": float(np.max(np.linalg.norm(e_late, axis=1))),
        "max_attitude_deviation_rad": float(np.max(np.abs(att_late))),
    }


def seastate_campaign_scenario(
    controller: str,
    dt_law: float | None = None,
    cfg: Mapping[str, Any] | None = None,
    fast: bool | None = None,
) -> Any:
    """The sea-state flight of ``controller`` (one of :data:`CONTROLLERS`) as a
    :class:`rotorlab.campaign.Scenario` (picklable); ``cfg`` defaults to robust.toml;
    ``fast`` as :func:`rotorlab.sim.simulate`'s."""
    from rotorlab.campaign import Scenario as CampaignScenario

    c = load_config() if cfg is None else cfg
    model = _model()
    h = _dt(c, dt_law)
    law = _comparison_law(controller, model, c, h)
    loop = _loop(model, c, h, "none", float(c["seastates"]["t_final"]), controller)
    return CampaignScenario(
        model=FullStateOutput(model),
        law=law,
        t_final=loop["t_final"],
        dt_law=h,
        metrics=partial(_seastate_metrics, c),
        integrator=loop["integrator"],
        actuators=loop["actuators"],
        reference=loop["reference"],
        fast=fast,
    )


@dataclass(frozen=True)
class SeaStateDraw:
    """Run k of a sea-state campaign: sea state ``names[k % len(names)]`` (or the fixed
    one), the wind from the run's generator."""

    names: tuple[str, ...]
    x0: tuple[float, ...]
    u0: tuple[float, ...]
    cd_area: float
    altitude: float

    def __call__(self, rng: np.random.Generator, k: int) -> Any:
        from rotorlab.campaign import RunSpec

        i = k % len(self.names)
        wind = DrydenWind.sea_state(self.names[i], altitude=self.altitude)
        force = WindForce(wind, QuadraticDrag(self.cd_area))
        return RunSpec(
            x0=self.x0, u0=self.u0, disturbances=(force,), info={"sea_state_index": float(i)}
        )


def _draw(cfg: Mapping[str, Any], names: tuple[str, ...]) -> SeaStateDraw:
    model = _model()
    sc = cfg["seastates"]
    return SeaStateDraw(
        names,
        tuple(_x0(model, cfg)),
        tuple(model.hover_input()),
        float(sc["cd_area"]),
        float(sc["altitude"]),
    )


def seastate_study(
    *,
    seeds: int | None = None,
    root_seed: int = 0,
    dt_law: float | None = None,
    cfg: Mapping[str, Any] | None = None,
    progress: Callable[[str], None] | None = None,
    controllers: tuple[str, ...] = CONTROLLERS,
    fast: bool | None = None,
) -> dict[str, Any]:
    """The ``controllers`` (default all of :data:`CONTROLLERS`: the E-SSPC + H∞ cascade,
    the LQR, the LQI) at every sea state of 003 table 2 over ``seeds`` wind draws: the
    mean of each metric with its Student-t confidence interval (the same runs for every
    controller: run k of a sea state draws the same wind for all). ``fast`` as
    :func:`rotorlab.sim.simulate`'s for every run (the scenario's run passes True when the
    loops have a compiled form: :func:`scenario_fast`)."""
    from rotorlab.campaign import mean_interval, run_chunk

    unknown = [c for c in controllers if c not in CONTROLLERS]
    if unknown or not controllers:
        raise InvalidOptionError(
            f"controllers must be some of {', '.join(CONTROLLERS)}, got {list(controllers)}."
        )
    c = load_config() if cfg is None else cfg
    sc = c["seastates"]
    n = int(sc["seeds"]) if seeds is None else int(seeds)
    conf = float(sc["confidence"])
    table: dict[str, Any] = {}
    for controller in controllers:
        for name in sc["names"]:
            if progress is not None:
                progress(f"robust-seastates: {controller}, {name}, {n} wind draws")
            rows = run_chunk(
                partial(seastate_campaign_scenario, controller, dt_law, c, fast),
                _draw(c, (name,)),
                n,
                root_seed,
                list(range(n)),
            )
            entry: dict[str, Any] = {
                "completed": sum(r.status == "completed" for r in rows),
                "runs": n,
            }
            for metric in ("itae", "ise", "max_position_error_m", "max_attitude_deviation_rad"):
                mi = mean_interval([r.metrics.get(metric) for r in rows], confidence=conf)
                entry[metric] = {"mean": mi.mean, "ci_low": mi.low, "ci_high": mi.high}
            table[f"{controller}/{name}"] = entry
    return {"confidence": conf, "seeds": n, "controllers": list(controllers), "table": table}


# ============================================================================ registry
def _run_length(section: str) -> dict[str, float]:
    """The run length of robust.toml's ``section`` (a ``dt_law`` must divide it)."""
    return {f"{section}.t_final": float(load_config()[section]["t_final"])}


_DESCRIPTIONS = {
    "track": "003 sect. 4.4: E-SSPC + nonlinear H-inf from (0.3, 0.2, 0) to (0.5, 0.5, 0.2) m",
    "disturbance": "003 sect. 4.4: the same with force steps A_x, A_y, A_z = 0.1 N at 2, 4, 6 s",
    "seastates": "003 sect. 4.5: E-SSPC + H-inf vs LQR and LQI under Dryden wind at 003's "
    "sea states",
}


@dataclass(eq=False)
class RobustScenario:
    """``robust-track``, ``robust-disturbance``, ``robust-seastates`` for the registry."""

    kind: str
    name: str = ""
    description: str = ""

    def __post_init__(self) -> None:
        self.name = f"robust-{self.kind}"
        self.description = _DESCRIPTIONS[self.kind]

    @property
    def options(self) -> tuple[ScenarioOption, ...]:
        dt = ScenarioOption(
            "dt_law",
            None,
            "inner-loop period in s (default run.dt_law)",
            check=law_period_dividing(partial(_run_length, self.kind)),
        )
        if self.kind == "seastates":
            return (
                ScenarioOption(
                    "controller",
                    "all",
                    "all: run compares esspc-hinf, lqr and lqi (montecarlo: esspc-hinf); or "
                    "one of them alone",
                    ("all", *CONTROLLERS),
                ),
                dt,
            )
        return (
            ScenarioOption(
                "estimator",
                "none",
                "none: the true state; kalman: 003's filter on the six measured states",
                ("none", "kalman"),
            ),
            ScenarioOption(
                "reference",
                "step",
                "step: 003's jump to xr at t = 0; quintic: a minimum-jerk move to xr over "
                "track.quintic_duration s, its derivatives fed to the E-SSPC",
                REFERENCES,
            ),
            dt,
        )

    def campaign(self, **options: Any) -> CampaignPlan:
        """track / disturbance: mass and inertias within ±10 % (the law keeps the nominal
        ones); seastates: the ``controller`` option's law (``"all"``: the E-SSPC + H∞
        cascade), run k at sea state k mod 3, its own wind."""
        from rotorlab.campaign import ParameterSpread

        opts = check_options(self, options)
        c = load_config()
        if self.kind == "seastates":
            names = tuple(c["seastates"]["names"])
            ctl = "esspc-hinf" if opts["controller"] == "all" else opts["controller"]
            return CampaignPlan(
                scenario_fn=partial(seastate_campaign_scenario, ctl, opts["dt_law"]),
                distribution=_draw(c, names),
                campaign_id=f"{self.name}-{ctl}",
                varies=(
                    f"controller {ctl}: sea state {', '.join(names)} (run k mod "
                    f"{len(names)}), Dryden wind per run"
                ),
            )
        model = _model()
        spread = ParameterSpread.of_model(model, ["m", "Ixx", "Iyy", "Izz"], 10.0, x0=_x0(model, c))
        ref = opts["reference"]
        return CampaignPlan(
            scenario_fn=partial(
                _track_campaign_scenario, self.kind, opts["estimator"], opts["dt_law"], ref
            ),
            distribution=spread,
            campaign_id=f"{self.name}-{opts['estimator']}-10"
            + ("" if ref == "step" else f"-{ref}"),
            varies="m, Ixx, Iyy, Izz within ±10 % (the controller keeps 003's values)",
        )

    def flight_law(self, *, seed: int = 0, **options: Any) -> FlightLaw:
        """track / disturbance: the cascade (with the Kalman filter for
        ``estimator="kalman"``) and its recorded run; seastates refuses (a comparison)."""
        opts = check_options(self, options)
        seed = check_seed(seed)
        if self.kind == "seastates":
            raise CapabilityError(
                "robust-seastates compares controllers over many wind draws; generate "
                "the E-SSPC + H-infinity cascade with `rotorlab codegen robust-track`."
            )
        run = run_robust(
            self.kind,
            estimator=opts["estimator"],
            dt_law=opts["dt_law"],
            seed=seed,
            reference=opts["reference"],
        )
        return FlightLaw(
            law=run.law,
            name=self.name.replace("-", "_"),
            y=np.asarray(run.result.y),
            r=np.asarray(run.result.r),
            report=dict(run.metrics),
            fly=partial(
                _fly, self.kind, opts["estimator"], opts["dt_law"], seed, opts["reference"]
            ),
        )

    def run(
        self,
        *,
        seed: int = 0,
        out: Path | None = None,
        plots: bool = True,
        progress: Callable[[str], None] | None = None,
        **options: Any,
    ) -> dict[str, Any]:
        """Run the experiment; files only under ``out``: report.json, report.txt,
        (track, disturbance) the trajectory CSV and, with ``plots``, the figures: the
        flight (003 fig. 9-12), or (seastates) the control signals of every compared
        controller in run 0 of the rough sea state (003 fig. 14)."""
        from rotorlab.report import format_report, jsonable, write_json

        opts = check_options(self, options)
        seed, outp, plots, progress = check_run(seed=seed, out=out, plots=plots, progress=progress)
        c = load_config()
        report: dict[str, Any] = {"scenario": self.name, "seed": seed}
        run = None
        if self.kind == "seastates":
            report.update(
                seastate_study(
                    root_seed=seed,
                    dt_law=opts["dt_law"],
                    progress=progress,
                    controllers=_study_controllers(opts["controller"]),
                    fast=scenario_fast("seastates", dt_law=opts["dt_law"]),
                )
            )
        else:
            if progress is not None:
                progress(f"{self.name}: simulating")
            run = run_robust(
                self.kind,
                estimator=opts["estimator"],
                dt_law=opts["dt_law"],
                seed=seed,
                reference=opts["reference"],
                fast=scenario_fast(
                    self.kind,
                    estimator=opts["estimator"],
                    dt_law=opts["dt_law"],
                    reference=opts["reference"],
                ),
            )
            report.update(
                {
                    "estimator": run.estimator,
                    "dt_law": _dt(c, opts["dt_law"]),
                    "backend": run.result.backend,
                    "backend_note": run.result.backend_note,
                    **run.metrics,
                }
            )
        report = jsonable(report)
        if outp is not None:
            outp.mkdir(parents=True, exist_ok=True)
            files: dict[str, str] = {}
            if run is not None:
                csv = outp / f"{self.kind}_trajectory.csv"
                run.result.to_csv(csv)
                files["trajectory"] = str(csv)
            if plots:
                files["figures"] = ", ".join(self._figures(run, outp, seed, opts, c))
            files["report_json"] = str(outp / "report.json")
            files["report_text"] = str(outp / "report.txt")
            report["files"] = files
            write_json(report, outp / "report.json")
            (outp / "report.txt").write_text(format_report(report), encoding="utf-8")
        return report

    def _figures(
        self,
        run: RobustRun | None,
        outp: Path,
        seed: int,
        opts: Mapping[str, Any],
        cfg: Mapping[str, Any],
    ) -> list[str]:
        from rotorlab.report.robust_figures import controls_figure, flight_figure

        if run is not None:
            events = tuple(cfg["disturbance"]["times"]) if self.kind == "disturbance" else ()
            return flight_figure(
                outp / f"{self.kind}.png",
                run.result,
                position_reference=np.asarray(run.result.r, dtype=float)[:, 0:3],
                attitude_reference=(
                    attitude_references(run.law, run.result)
                    if run.attitude_reference is None
                    else run.attitude_reference
                ),
                title=f"{self.name}: E-SSPC + nonlinear H-inf (003 fig. 9-12)",
                events=events,
            )
        ctls = _study_controllers(opts["controller"])
        runs = {c: rough_flight(c, seed, opts["dt_law"], cfg) for c in ctls}
        return controls_figure(
            outp / "seastates_controls.png",
            runs,
            title="rough sea state, wind draw 0: control signals (003 fig. 14)",
        )


def _study_controllers(option: str) -> tuple[str, ...]:
    """The controllers of the seastates ``controller`` option ("all" or one name)."""
    return CONTROLLERS if option == "all" else (option,)


def rough_flight(
    controller: str, root_seed: int, dt_law: float | None, cfg: Mapping[str, Any]
) -> SimResult:
    """Run 0 of the rough sea state for ``controller`` (the wind of the study's run 0)."""
    from rotorlab.campaign import simulate_run

    sc = seastate_campaign_scenario(controller, dt_law, cfg)
    return simulate_run(
        sc.model,
        sc.law,
        k=0,
        sample=_draw(cfg, ("rough",)),
        root_seed=root_seed,
        t_final=sc.t_final,
        dt_law=sc.dt_law,
        integrator=sc.integrator,
        reference=sc.reference,
    )


def _fly(
    kind: str, estimator: str, dt_law: float | None, seed: int, reference: str, law: Any
) -> dict[str, Any]:
    """The scenario's run flown with ``law`` (e.g. the compiled C): its metrics."""
    run = run_robust(
        kind, estimator=estimator, dt_law=dt_law, seed=seed, law=law, reference=reference
    )
    return dict(run.metrics)


def _track_campaign_scenario(
    kind: str, estimator: str, dt_law: float | None, reference: str = "step"
) -> Any:
    """robust-track / -disturbance as a :class:`rotorlab.campaign.Scenario` (picklable)."""
    from rotorlab.campaign import Scenario as CampaignScenario

    c = load_config()
    model = _model()
    h = _dt(c, dt_law)
    section = c["track"] if kind == "track" else c["disturbance"]
    loop = _loop(model, c, h, estimator, float(section["t_final"]), reference=reference)
    law = robust_law(model, c, h, estimator, loop["x0"])
    metrics = partial(_campaign_metrics, kind, law, c)
    return CampaignScenario(
        model=_plant(model, estimator),
        law=law,
        t_final=loop["t_final"],
        dt_law=h,
        metrics=metrics,
        integrator=loop["integrator"],
        sensors=loop["sensors"],
        actuators=loop["actuators"],
        reference=loop["reference"],
    )


def _campaign_metrics(
    kind: str, law: Any, cfg: Mapping[str, Any], result: SimResult
) -> dict[str, float]:
    """The numeric metrics of one run (NaN-free: a time that does not exist, e.g. a
    recovery still under way at the end of its window, counts as the run's length)."""
    m = _metrics(kind, law, result, cfg)
    T = float(np.asarray(result.t)[-1])
    out = {}
    for k, v in m.items():
        if not isinstance(v, (int, float, type(None))) or isinstance(v, bool) or "003" in k:
            continue
        if k.endswith("_reason") or k == "bound_after_s":
            continue
        if v is None and not k.endswith("_s"):
            continue  # no bound in a run shorter than bound_after
        out[k] = T if v is None else float(v)
    return out


for _kind in ("track", "disturbance", "seastates"):
    register(RobustScenario(_kind))
