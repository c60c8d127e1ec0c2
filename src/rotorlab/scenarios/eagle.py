"""The EAGLE attitude loop of reference 000 (sections VIII-IX) as a runnable scenario.

``eagle-attitude`` flies the nonlinear :class:`~rotorlab.models.EagleQuadcopter` (17
states, first-order motors) from scripted RC sticks (``data/eagle.toml``): roll and pitch
steps, a roll ramp, a yaw-rate turn through 180°, a throttle step, then a constant
disturbance torque. The laws are library parts wired here:

- the reduced model of 000 (``q1..q3``, body rates, differential motor speeds) linearized
  at hover (:meth:`EagleQuadcopter.attitude_model`), its controllability by SVD, and its
  discretization at the law period (200 Hz, justified in the data file);
- LQR to the reference attitude and LQI with ``Q = blkdiag(Q_x, Q_z)``
  (:func:`rotorlab.design.lqr`, :func:`rotorlab.design.lqi` on the torque signals);
- a steady-state Kalman filter from the IMU (attitude quaternion, gyro) with the gyro
  bias as extra states (:func:`rotorlab.linear.with_output_disturbance`,
  :func:`rotorlab.design.kalman`), run multiplicatively by
  :class:`~rotorlab.laws.QuaternionKalman`;
- :class:`~rotorlab.laws.QuaternionAttitudeFeedback`: the sticks to a canonical reference
  quaternion (yaw integrated from the yaw-rate stick), the body-frame error quaternion,
  the gains, 000's mixer; the motor signals limited to [0, 1] (``V_min`` to ``V_max``)
  by the enclosing :class:`~rotorlab.laws.OutputFeedback`.

The report gives the hover point and 000's constants, the controllability singular
values, the poles of controller, observer and the whole loop, per law the step responses
(overshoot, 2 % settling), the yaw tracking, the steady attitude error under the
disturbance torque, the estimation errors against their ±3σ, the motor saturation; and
000's parameter-mismatch study: the law designed on the nominal model flown on plants
with the sourced parameters spread and the sensor noise scaled, with the success rate and
the attitude-error quantiles.

Sign conventions (docs/conventions.md): ``u = -Kx x - Kz z``, ``z+ = z - q_e,v``; the
estimator's error dynamics ``A - L C``; Euler angles ZYX (roll φ, pitch θ, yaw ψ);
body x forward, y left, z up, so a positive pitch lowers the nose (see
:mod:`rotorlab.models.eagle`).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import block_diag
from scipy.optimize import linear_sum_assignment

from rotorlab.design import kalman, lqi, lqr
from rotorlab.errors import InvalidOptionError
from rotorlab.laws import OutputFeedback, QuaternionAttitudeFeedback, QuaternionKalman
from rotorlab.linear import StateSpace, controllability, observability, with_output_disturbance
from rotorlab.metrics import rms, step_info
from rotorlab.models import EagleQuadcopter
from rotorlab.report import jsonable, write_report
from rotorlab.rotation import qconj, qmul, to_euler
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
from rotorlab.sim import RK4, KeyframeProfile, SimResult, StateBounds, StepDisturbance, simulate
from rotorlab.sim.sensors import Sensor

__all__ = [
    "DATA_FILE",
    "EagleAttitudeScenario",
    "EagleSetup",
    "attitude_error_deg",
    "estimate_errors",
    "load_config",
    "run_metrics",
    "setup",
]

#: The scenario data (weights, noise, RC profile, disturbance, campaign).
DATA_FILE = Path(__file__).parent / "data" / "eagle.toml"
_D2R = math.pi / 180.0
_LAWS = ("lqr", "lqi", "lqi_000")
_QUAT = ("q0", "q1", "q2", "q3")
_GYRO = ("wx", "wy", "wz")


def load_config(path: str | Path | None = None) -> dict[str, Any]:
    """The scenario data (default :data:`DATA_FILE`)."""
    return tomllib.loads(Path(path or DATA_FILE).read_text(encoding="utf-8"))


# ============================================================================ setup
@dataclass(frozen=True, eq=False)
class EagleSetup:
    """The designed attitude loop: models, designs and the parts to simulate it.

    Attributes
    ----------
    model : EagleQuadcopter
        The nominal plant (000's tables).
    config : dict
        The scenario data.
    dt : float
        Law period (s).
    reduced : StateSpace
        000's continuous reduced attitude model on the torque signals (u_x, u_y, u_z).
    design_model : StateSpace
        ``reduced`` discretized (zero-order hold) at ``dt``: what LQR and LQI use.
    filter_model : StateSpace
        The discrete reduced model on the motor signals (v1..v4) with the three gyro
        biases as states: what the Kalman filter uses.
    lqr, lqi, kalman
        The designs (:class:`~rotorlab.design.lqr.LQRDesign`,
        :class:`~rotorlab.design.lqr.LQIDesign`, :class:`~rotorlab.design.kalman.KalmanDesign`).
    """

    model: EagleQuadcopter
    config: dict[str, Any]
    dt: float
    reduced: StateSpace
    design_model: StateSpace
    filter_model: StateSpace
    lqr: Any
    lqi: Any
    kalman: Any

    @property
    def hover_signal(self) -> float:
        """000's hover relative voltage ``c_h = n_h / k1``."""
        return self.model.hover_voltage()

    def estimator(self) -> QuaternionKalman:
        """The multiplicative steady-state Kalman filter of :attr:`filter_model`."""
        return QuaternionKalman(self.filter_model, self.kalman.M)

    def controller(self, kind: str) -> QuaternionAttitudeFeedback:
        """The attitude law ``kind``, its bias columns zero.

        "lqr": LQR to the reference attitude; "lqi": LQI with the data's conditional
        integration and rate feedforward (``[lqi]``, ``[lqr].rate_feedforward``);
        "lqi_000": the same gains as 000 writes the law (integrators always on, rates
        regulated to zero), for comparison.
        """
        pad = np.zeros((3, 3))  # no feedback of the gyro bias estimates
        ff = bool(self.config["lqr"]["rate_feedforward"])
        if kind == "lqr":
            return QuaternionAttitudeFeedback(
                np.hstack([self.lqr.K, pad]), self.dt, rate_feedforward=ff
            )
        Kx = np.hstack([self.lqi.Kx, pad])
        if kind == "lqi":
            lim = float(self.config["lqi"]["integrate_within_deg"]) * _D2R
            return QuaternionAttitudeFeedback(
                Kx, self.dt, Kz=self.lqi.Kz, integrate_within=lim, rate_feedforward=ff
            )
        if kind == "lqi_000":
            return QuaternionAttitudeFeedback(Kx, self.dt, Kz=self.lqi.Kz)
        raise InvalidOptionError(f"law must be one of {', '.join(_LAWS)}, got {kind!r}.")

    def law(self, kind: str = "lqi") -> OutputFeedback:
        """Controller ``kind`` on the filter's estimate, motor signals limited to [0, 1]."""
        lo, hi = self.model.input_bounds
        return OutputFeedback(self.controller(kind), self.estimator(), u_min=lo, u_max=hi)

    def sensors(self, scale: float = 1.0) -> list[Sensor]:
        """The IMU quaternion and the biased gyro, noise standard deviations times ``scale``."""
        c = self.config["sensors"]
        qs = float(c["quaternion_std"]) * scale
        gs = float(c["gyro_std_deg_s"]) * _D2R * scale
        bias = [float(b) * _D2R for b in c["gyro_bias_deg_s"]]
        return [
            Sensor(_QUAT, noise_variance=qs**2, name="imu"),
            Sensor(_GYRO, noise_variance=gs**2, bias=bias, name="gyro"),
        ]

    def profile(self) -> KeyframeProfile:
        """The RC sticks ``(roll [rad], pitch [rad], yaw_rate [rad/s], throttle [1])``."""
        return KeyframeProfile.from_config(
            self.config["profile"],
            ("roll", "pitch", "yaw_rate", "throttle"),
            (_D2R, _D2R, _D2R, self.hover_signal),
        )

    def disturbance(self) -> StepDisturbance:
        """The constant body torque from ``[disturbance].start`` on."""
        c = self.config["disturbance"]
        return StepDisturbance(
            ["tau_x", "tau_y", "tau_z"], [float(c["start"])], [[float(v) for v in c["tau_Nm"]]]
        )

    def x0(self) -> np.ndarray:
        """Hover at the start altitude."""
        return self.model.hover_state((0.0, 0.0, float(self.config["run"]["start_altitude"])))

    def stop(self) -> StateBounds:
        """End a run whose tilt passes the campaign's ``max_tilt_deg`` (the loop is lost).

        The tilt from level is ``2 asin(sqrt(q1² + q2²))``; bounding |q1| and |q2| by
        ``sin(max_tilt / 2)`` bounds roll and pitch alone.
        """
        s = math.sin(0.5 * float(self.config["campaign"]["max_tilt_deg"]) * _D2R)
        return StateBounds(lower={"q1": -s, "q2": -s}, upper={"q1": s, "q2": s})

    def run(
        self,
        law: Any,
        *,
        model: EagleQuadcopter | None = None,
        noise_scale: float = 1.0,
        seed: int | None = None,
        fast: bool | None = True,
    ) -> SimResult:
        """Fly the profile with the disturbance; the sensors draw from ``seed``.

        ``fast=True`` (default) compiles the loop on first use (cached on disk, about
        10-30 s once): the scenario and its study fly the same loop dozens of times.
        """
        s = int(self.config["sensors"]["seed"]) if seed is None else int(seed)
        return simulate(
            self.model if model is None else model,
            law,
            x0=self.x0(),
            t_final=float(self.config["run"]["duration"]),
            dt_law=self.dt,
            integrator=RK4(dt=self.dt),
            u0=self.model.hover_input(),
            sensors=self.sensors(noise_scale),
            reference=self.profile().reference(),
            disturbances=[self.disturbance()],
            stop=self.stop(),
            rng=np.random.default_rng(s),
            fast=fast,
        )


def setup(config: Mapping[str, Any] | None = None, *, dt: float | None = None) -> EagleSetup:
    """Linearize, discretize and design the attitude loop of 000 from the scenario data."""
    cfg = dict(load_config() if config is None else config)
    model = EagleQuadcopter()
    step = float(cfg["run"]["dt_law"]) if dt is None else float(dt)
    reduced = model.attitude_model()
    design_model = reduced.discretize(step)
    c = cfg["lqr"]
    Qx = np.diag([float(c["q"])] * 3 + [float(c["w"])] * 3 + [float(c["n"])] * 3)
    R = float(c["r"]) * np.eye(3)
    d_lqr = lqr(design_model, Qx, R)
    # the discrete integrator sums the error every step (z = ∫e dt / dt), so a weight on
    # the integral in (rad s)² is z dt² on the integrator state: the design then stays the
    # same at any law period
    Qz = float(cfg["lqi"]["z"]) * step**2 * np.eye(3)
    d_lqi = lqi(design_model, block_diag(Qx, Qz), R, outputs=["q1", "q2", "q3"])
    filt = with_output_disturbance(
        model.attitude_model(inputs="voltage").discretize(step), list(_GYRO)
    )
    k = cfg["kalman"]
    Qw = np.diag(
        [float(k["q_var"])] * 3
        + [float(k["w_var"])] * 3
        + [float(k["n_var"])] * 3
        + [float(k["bias_var"])] * 3
    )
    s = cfg["sensors"]
    Rv = np.diag(
        [float(s["quaternion_std"]) ** 2] * 3 + [(float(s["gyro_std_deg_s"]) * _D2R) ** 2] * 3
    )
    d_kf = kalman(filt, Qw, Rv)
    return EagleSetup(model, cfg, step, reduced, design_model, filt, d_lqr, d_lqi, d_kf)


# ============================================================================ analysis
def _poles(p: ArrayLike) -> list[list[float]]:
    return [[float(z.real), float(z.imag)] for z in np.sort_complex(np.asarray(p, dtype=complex))]


def loop_matrix(S: EagleSetup, kind: str) -> np.ndarray:
    """The linear closed loop of plant, controller and filter (the "whole system").

    State ``(x, z, e)`` with ``x`` the filter model's state (reduced state and gyro bias),
    ``z`` the integrators (LQI only) and ``e = x - x̂[k|k-1]`` the prediction error of the
    filter; the plant is the filter's own model (the nominal linearization). By the
    separation principle its eigenvalues are the controller's and the observer's (the
    bias states add three at z = 1 that neither controls nor needs).
    """
    F = S.filter_model
    A, B, C = F.A, F.B, F.C
    n = A.shape[0]
    ctl = S.controller(kind)
    Kfull = np.asarray(ctl.Kx)  # (3, n): zero columns on the bias states
    # torque signals to the motor signals: v = mixer[:, 1:] u_t (c does not enter)
    Mt = np.asarray(ctl.mixer)[:, 1:]
    BK = B @ Mt
    L = S.kalman.L
    nz = ctl.integrators
    Cq = np.zeros((3, n))
    Cq[:, :3] = np.eye(3)
    # u_t = -K x̂ - Kz z with x̂ = x - e (the law feeds back the prediction, corrected by
    # the filter gain: x̂[k|k] = x̂[k|k-1] + M (y - C x̂[k|k-1]) = x - (I - M C) e)
    IMC = np.eye(n) - S.kalman.M @ C
    Kz = ctl.integrator_gain
    top = np.hstack([A - BK @ Kfull, -BK @ Kz, BK @ Kfull @ IMC])
    rows = [top]
    if nz:
        # z+ = z - q_e,v with q_e,v ≈ q̂_v = q_v - ((I - M C) e)_q
        rows.append(np.hstack([-Cq, np.eye(nz), Cq @ IMC]))
    rows.append(np.hstack([np.zeros((n, n)), np.zeros((n, nz)), A - L @ C]))
    return np.vstack(rows)


def attitude_error_deg(q: ArrayLike, q_ref: ArrayLike) -> np.ndarray:
    """Rotation angle (deg) of the error ``q_ref* ⊗ q``: ``2 atan2(|vec|, |scalar|)``."""
    e = qmul(qconj(np.asarray(q_ref, dtype=float)), np.asarray(q, dtype=float))
    return np.degrees(2.0 * np.arctan2(np.linalg.norm(e[..., 1:], axis=-1), np.abs(e[..., 0])))


def _step(S: EagleSetup, res: SimResult, channel: int, window: Sequence[float]) -> dict[str, Any]:
    """Overshoot and 2 % settling of one Euler angle on one stick step of the profile."""
    t0, t1 = (float(v) for v in window)
    t = np.asarray(res.t)
    eul = np.degrees(to_euler(np.asarray(res.x)[:, 6:10]))[:, channel]
    ref = np.degrees(np.asarray(res.r)[:, channel])
    sel = (t >= t0 - S.dt) & (t < t1)
    k0 = int(np.nonzero(t >= t0)[0][0])
    target = float(ref[k0])
    info = step_info(t[sel], eul[sel], target=target, initial=float(eul[max(k0 - 1, 0)]))
    return {
        "step_deg": target,
        "overshoot_pct": 100.0 * float(info.overshoot),
        "settling_time_2pct_s": float(info.settling_time),
        "rise_time_s": float(info.rise_time),
        "peak_deg": float(info.peak),
    }


def run_metrics(S: EagleSetup, kind: str, res: SimResult) -> dict[str, float]:
    """The numbers of one run: tracking, disturbance, estimation, motors (SI or deg)."""
    law = S.controller(kind)
    t = np.asarray(res.t)
    x = np.asarray(res.x)
    n = min(len(t), np.asarray(res.r).shape[0])
    qref = law.reference_trajectory(np.asarray(res.r)[:n])
    err = attitude_error_deg(x[:n, 6:10], qref)
    e_q = qmul(qconj(qref), x[:n, 6:10])
    e_vec = np.degrees(2.0 * e_q[:, 1:] * np.where(e_q[:, :1] < 0.0, -1.0, 1.0))
    c = S.config["disturbance"]
    t_end = float(t[n - 1])
    steady = t[:n] >= t_end - float(c["steady_window"])
    u = np.asarray(res.u)
    out = {
        "completed": 1.0 if res.outcome.ok else 0.0,
        "duration_s": t_end,
        "attitude_error_rms_deg": float(rms(t[:n], err)),
        "attitude_error_max_deg": float(np.max(err)),
        # the norm of the mean small-angle error vector: the offset the disturbance left,
        # without the zero-mean jitter of the noise
        "steady_error_deg": (
            float(np.linalg.norm(np.mean(e_vec[steady], axis=0))) if np.any(steady) else math.nan
        ),
        "saturated_pct": 100.0 * float(np.mean(np.any((u <= 0.0) | (u >= 1.0), axis=-1))),
        "v_max": float(np.max(u)),
        "v_min": float(np.min(u)),
        "altitude_change_m": float(x[n - 1, 2] - x[0, 2]),
    }
    cc = S.config["campaign"]
    out["success"] = float(
        out["completed"] == 1.0 and out["steady_error_deg"] < float(cc["max_steady_error_deg"])
    )
    return out


def estimate_errors(S: EagleSetup, res: SimResult) -> dict[str, Any]:
    """Errors of the recorded prediction x̂[k|k-1] and their steady 1σ from the design's P.

    ``{"t": (n,), group: (error (n, 3), sigma (3,), unit, scale to that unit)}`` for the
    groups attitude (small-angle vector ``2 vec(q̂* ⊗ q)``, σ of ``2 q_v``), body rates,
    differential motor speeds and gyro bias; errors and σ in SI units.
    """
    x = np.asarray(res.x)
    xh = np.asarray(res.estimates)
    n = min(len(x), len(xh))
    x, xh = x[:n], xh[:n]
    sig = np.sqrt(np.diag(S.kalman.P))
    e_q = qmul(qconj(xh[:, 0:4]), x[:, 6:10])
    e_att = 2.0 * e_q[:, 1:] * np.where(e_q[:, :1] < 0.0, -1.0, 1.0)
    signs = np.stack(([1, 1, -1, -1], [1, -1, 1, -1], [-1, 1, 1, -1.0]))
    n_diff = 0.25 * x[:, 13:17] @ signs.T
    bias = np.asarray(S.config["sensors"]["gyro_bias_deg_s"], dtype=float) * _D2R
    deg = 180.0 / math.pi
    return {
        "t": np.asarray(res.t)[:n],
        "attitude": (e_att, 2.0 * sig[0:3], "deg", deg),
        "body_rates": (x[:, 10:13] - xh[:, 4:7], sig[3:6], "deg/s", deg),
        "motor_speeds": (n_diff - xh[:, 7:10], sig[6:9], "rev/s", 1.0),
        "gyro_bias": (bias - xh[:, 10:13], sig[9:12], "deg/s", deg),
    }


def _estimation(S: EagleSetup, res: SimResult) -> dict[str, Any]:
    """RMS estimate errors after the first second and the share inside ±3σ, per axis."""
    errors = estimate_errors(S, res)
    after = errors.pop("t") >= 1.0  # skip the filter's first second (bias converging)
    out: dict[str, Any] = {}
    for name, (e, s, unit, scale) in errors.items():
        inside = np.abs(e[after]) <= 3.0 * s
        out[name] = {
            "unit": unit,
            "rms": [float(v) * scale for v in np.sqrt(np.mean(e[after] ** 2, axis=0))],
            "sigma": [float(v) * scale for v in s],
            "inside_3sigma_pct": [100.0 * float(v) for v in np.mean(inside, axis=0)],
        }
    return out


def analysis(S: EagleSetup) -> dict[str, Any]:
    """Hover point, 000's constants, controllability (SVD), observability, poles."""
    k = S.model.attitude_constants()
    ctrb_c = controllability(S.reduced)
    ctrb_d = controllability(S.design_model)
    obs = observability(S.filter_model)
    loops = {}
    for kind in ("lqr", "lqi"):
        M = loop_matrix(S, kind)
        ev = np.linalg.eigvals(M)
        design = S.lqi.poles if kind == "lqi" else S.lqr.poles
        union = np.concatenate([design, S.kalman.poles, np.ones(3)])
        # separation principle: the loop's eigenvalues are the designs' (best one-to-one
        # matching, so that near-equal pairs are not compared out of order)
        dist = np.abs(ev[:, None] - union[None, :])
        rows, cols = linear_sum_assignment(dist)
        sep = float(np.max(dist[rows, cols]))
        loops[kind] = {
            "max_abs_pole": float(np.max(np.abs(ev))),
            "separation_error": sep,
            "poles": _poles(ev),
        }
    return {
        "hover": {
            "n_h_rev_s": k.n_h,
            "c_h": S.hover_signal,
            "thrust_to_weight": S.model.thrust_to_weight(),
            "k1": k.k1,
            "k2": k.k2,
            "k3": list(k.k3),
            "k4": list(k.k4),
        },
        "inertia_source": "assumed: estimated from 000's masses (estimate_eagle_inertia), "
        "not measured; measure them with rotorlab.modeling.bifilar_inertia (000's "
        "pendulum method)",
        "dt_law_s": S.dt,
        "controllability": {
            "continuous_rank": ctrb_c.rank,
            "continuous_singular_values": [float(v) for v in ctrb_c.singular_values],
            "discrete_rank": ctrb_d.rank,
            "discrete_singular_values": [float(v) for v in ctrb_d.singular_values],
            "discrete_condition": float(ctrb_d.singular_values[0] / ctrb_d.smallest_singular_value),
        },
        "observability_with_bias": {"rank": obs.rank, "n": obs.n, "full": obs.full},
        "gains": {
            "lqr_K": np.asarray(S.lqr.K).tolist(),
            "lqi_Kx": np.asarray(S.lqi.Kx).tolist(),
            "lqi_Kz": np.asarray(S.lqi.Kz).tolist(),
        },
        "poles": {
            "lqr": _poles(S.lqr.poles),
            "lqi": _poles(S.lqi.poles),
            "observer": _poles(S.kalman.poles),
        },
        "loops": loops,
    }


def _law_report(S: EagleSetup, kind: str, res: SimResult) -> dict[str, Any]:
    steps = S.config["steps"]
    out: dict[str, Any] = {
        "outcome": res.outcome.status,
        "backend": res.backend,
        "metrics": run_metrics(S, kind, res),
        "roll_step": _step(S, res, 0, steps["roll"]),
        "pitch_step": _step(S, res, 1, steps["pitch"]),
        "estimation": _estimation(S, res),
    }
    return out


# ============================================================================ campaign
def _level_specs(S: EagleSetup) -> Any:
    from rotorlab.campaign import ParameterSpread

    cc = S.config["campaign"]
    return ParameterSpread.of_model(
        S.model,
        list(cc["parameters"]),
        float(cc["spread_pct"]),
        x0=S.x0().tolist(),
        u0=S.model.hover_input().tolist(),
        disturbances=(S.disturbance(),),
    )


def mismatch_study(
    S: EagleSetup,
    *,
    runs_per_level: int | None = None,
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """000's "inexact estimates of the model parameters and measurement noise" (LQI law).

    For every noise scale of ``[campaign]``, ``runs_per_level`` runs of
    :func:`rotorlab.campaign.simulate_batch` whose plants draw the listed parameters
    within ±spread_pct % (the law stays the nominal design); per level the success rate
    (Wilson 95 % interval) and quantiles of the attitude errors.
    """
    from rotorlab.campaign import simulate_batch, wilson_interval

    cc = S.config["campaign"]
    n = int(cc["runs_per_level"]) if runs_per_level is None else int(runs_per_level)
    law = S.law("lqi")
    spread = _level_specs(S)
    levels = []
    for scale in cc["noise_scale"]:
        if progress is not None:
            progress(f"eagle-attitude: mismatch study, noise x{float(scale):g}, {n} runs")
        b = simulate_batch(
            S.model,
            law,
            n_runs=n,
            sample=spread,
            root_seed=seed,
            t_final=float(S.config["run"]["duration"]),
            dt_law=S.dt,
            integrator=RK4(dt=S.dt),
            sensors=S.sensors(float(scale)),
            reference=S.profile().reference(),
            stop=S.stop(),
            fast=True,
        )
        rows = [run_metrics(S, "lqi", b.run(i)) for i in range(len(b.runs))]
        ok = int(sum(r["success"] for r in rows))
        ci = wilson_interval(ok, n)
        rms_err = np.array([r["attitude_error_rms_deg"] for r in rows])
        steady = np.array([r["steady_error_deg"] for r in rows])
        q = (5.0, 50.0, 95.0)
        levels.append(
            {
                "noise_scale": float(scale),
                "runs": n,
                "success_rate": ci.p,
                "success_interval_95": [ci.low, ci.high],
                "attitude_error_rms_deg_q05_q50_q95": [
                    float(v) for v in np.nanpercentile(rms_err, q)
                ],
                "steady_error_deg_q05_q50_q95": [float(v) for v in np.nanpercentile(steady, q)],
                "backend": b.result.backend,
            }
        )
    return {
        "varies": f"{', '.join(cc['parameters'])} within ±{float(cc['spread_pct']):g} %, "
        f"sensor noise x {list(cc['noise_scale'])}",
        "success": f"completed (tilt below {cc['max_tilt_deg']} deg) and steady attitude "
        f"error under the disturbance below {cc['max_steady_error_deg']} deg",
        "levels": levels,
    }


def campaign_scenario(seed: int = 0, dt: float | None = None) -> Any:
    """The LQI loop as a :class:`rotorlab.campaign.Scenario` (picklable, for Dask)."""
    from rotorlab.campaign import Scenario as CampaignScenario

    S = setup(dt=dt)
    return CampaignScenario(
        model=S.model,
        law=S.law("lqi"),
        t_final=float(S.config["run"]["duration"]),
        dt_law=S.dt,
        metrics=partial(run_metrics, S, "lqi"),
        integrator=RK4(dt=S.dt),
        sensors=S.sensors(),
        reference=S.profile().reference(),
        stop=S.stop(),
    )


# ============================================================================ scenario
def eagle_attitude(
    S: EagleSetup,
    *,
    outdir: str | Path | None = None,
    plots: bool = True,
    campaign_runs: int | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """The whole scenario (module docstring).

    ``campaign_runs``: runs per noise level of the mismatch study (default the data's
    ``[campaign].runs_per_level``; 0 skips the study).
    """
    report: dict[str, Any] = {"scenario": "eagle-attitude", "analysis": analysis(S)}
    runs: dict[str, SimResult] = {}
    for kind in _LAWS:
        if progress is not None:
            progress(f"eagle-attitude: flying the RC profile with {kind.upper()}")
        runs[kind] = S.run(S.law(kind))
        report[kind] = _law_report(S, kind, runs[kind])
    lqi_m, lqr_m = report["lqi"], report["lqr"]
    plain = report["lqi_000"]
    report["goals"] = {
        "roll_step_settles_under_0.5s": lqi_m["roll_step"]["settling_time_2pct_s"] < 0.5,
        "roll_step_overshoot_under_10pct": lqi_m["roll_step"]["overshoot_pct"] < 10.0,
        "pitch_step_settles_under_0.5s": lqi_m["pitch_step"]["settling_time_2pct_s"] < 0.5,
        "pitch_step_overshoot_under_10pct": lqi_m["pitch_step"]["overshoot_pct"] < 10.0,
        "lqi_steady_error_deg": lqi_m["metrics"]["steady_error_deg"],
        "lqr_steady_error_deg": lqr_m["metrics"]["steady_error_deg"],
        "lqi_000_roll_step_overshoot_pct": plain["roll_step"]["overshoot_pct"],
        "lqi_000_roll_step_settling_s": plain["roll_step"]["settling_time_2pct_s"],
        "lqi_000_steady_error_deg": plain["metrics"]["steady_error_deg"],
    }
    if campaign_runs != 0:
        report["mismatch_study"] = mismatch_study(
            S, runs_per_level=campaign_runs, progress=progress
        )
    report["figures"] = []
    if outdir is None:
        return jsonable(report)  # type: ignore[no-any-return]
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    if plots:
        from rotorlab.report import eagle_figures

        report["figures"] = eagle_figures.write(
            out,
            runs,
            {k: S.controller(k).reference_trajectory(np.asarray(r.r)) for k, r in runs.items()},
            estimate_errors(S, runs["lqi"]),
            report["analysis"]["poles"],
        )
    files = {f"figure_{Path(f).stem}": str(f) for f in report["figures"]}
    for kind, res in runs.items():
        path = out / f"trajectory_{kind}.csv"
        res.to_csv(path)
        files[f"trajectory_{kind}"] = str(path)
    return write_report(report, out, files)


def _fly(S: EagleSetup, law: Any) -> dict[str, float]:
    # another implementation of the law (the generated C through ctypes) has no compiled
    # kernel: the loop chooses (the NumPy loop), with the same sensors, seed and profile
    return run_metrics(S, "lqi", S.run(law, fast=None))


def _run_length() -> dict[str, float]:
    """The run length of eagle.toml (a ``dt_law`` must divide it)."""
    return {"run.duration": float(load_config()["run"]["duration"])}


@dataclass(eq=False)
class EagleAttitudeScenario:
    """``eagle-attitude`` for :mod:`rotorlab.scenarios.registry` (``rotorlab run``)."""

    name: str = "eagle-attitude"
    description: str = (
        "000 sections VIII-IX: EAGLE quaternion LQR/LQI + Kalman filter from RC sticks, "
        "mixer, disturbance torque, parameter-mismatch study"
    )
    options: tuple[ScenarioOption, ...] = (
        ScenarioOption(
            "dt_law",
            None,
            "law period in s (default the data's 0.005 s, 200 Hz)",
            check=law_period_dividing(_run_length),
        ),
    )

    def _setup(self, seed: int, options: Mapping[str, Any]) -> tuple[EagleSetup, dict[str, Any]]:
        opts = check_options(self, options)
        cfg = load_config()
        cfg["sensors"] = {**cfg["sensors"], "seed": seed}
        dt = None if opts["dt_law"] is None else float(opts["dt_law"])
        return setup(cfg, dt=dt), opts

    def run(
        self,
        *,
        seed: int = 0,
        out: Path | None = None,
        plots: bool = True,
        progress: Callable[[str], None] | None = None,
        **options: Any,
    ) -> dict[str, Any]:
        """Design, fly the laws, run the mismatch study; the report dict."""
        seed, out, plots, progress = check_run(seed=seed, out=out, plots=plots, progress=progress)
        S, _ = self._setup(seed, options)
        return eagle_attitude(S, outdir=out, plots=plots, progress=progress)

    def campaign(self, **options: Any) -> CampaignPlan:
        """Monte Carlo of the LQI loop with the sourced parameters spread (nominal noise)."""
        opts = check_options(self, options)
        dt = None if opts["dt_law"] is None else float(opts["dt_law"])
        S = setup(dt=dt)
        spread = _level_specs(S)
        return CampaignPlan(
            scenario_fn=partial(campaign_scenario, 0, dt),
            distribution=spread,
            campaign_id=f"eagle-attitude-dt{S.dt:g}-spread{spread.spread_pct:g}",
            varies=f"{', '.join(spread.nominal)} within ±{spread.spread_pct:g} %, "
            "IMU and gyro noise per run",
            success="success",
        )

    def flight_law(self, *, seed: int = 0, **options: Any) -> FlightLaw:
        """The LQI law with its filter, RC conversion and mixer; one recorded run."""
        S, _ = self._setup(check_seed(seed), options)
        law = S.law("lqi")
        res = S.run(law)
        n = min(len(res.y), len(res.r))
        return FlightLaw(
            law=law,
            name="eagle_attitude",
            y=np.asarray(res.y)[:n],
            r=np.asarray(res.r)[:n],
            report=run_metrics(S, "lqi", res),
            fly=partial(_fly, S),
        )


register(EagleAttitudeScenario())
