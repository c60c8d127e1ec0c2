"""The EAGLE navigation loop of reference 000 (section X): ``eagle-hover``.

Altitude hold and loiter on the nonlinear :class:`~rotorlab.models.EagleWithIMU` (the
17-state EAGLE with the accelerometer, ESC telemetry and the sonar's slant range as
outputs), the sensors at their own rates (camera 20 Hz with one frame of latency, sonar
40 Hz with 000's outliers of 0 m and 5 m at 5 % of its samples, IMU, gyro,
accelerometer and ESCs at the law's 200 Hz; camera and sonar readings NaN when not new,
``Sensor(hold=False)``). Every runtime part is a library part wired here
(``data/eagle_hover.toml``):

1. **Trim** (:func:`rotorlab.modeling.trim`): the hover's rotor speeds and voltages
   (000 prints ``n_h = 65.51`` rev/s), the throttle ``c⁰`` of the controller.
2. **Hover log and covariances** (000: "use the logs to determine the covariance
   matrices"): the attitude loop of ``eagle-attitude`` alone at the trimmed throttle
   flies a 30 s log with every navigation sensor; :func:`rotorlab.ident.navigation_noise`
   estimates the measurement covariance ``Rv`` and the acceleration's random walk from it.
3. **Navigation controller**: LQI per axis on 000's navigation model with the inner
   loops' lags (:func:`rotorlab.design.navigation_lqi`), the law
   :class:`~rotorlab.laws.NavigationController`.
4. **Three sonar pipelines** flown side by side with the same seed (the same noise and
   outliers): ``raw`` (the tilt-corrected range fused as it comes, no gate), ``median``
   (000's median filter of 5, no gate) and ``median_gate`` (median + the χ² gate of
   :class:`~rotorlab.laws.NavigationFilter`), each in :class:`~rotorlab.laws.Autopilot`.

No wind: :class:`~rotorlab.models.EagleWithIMU`'s accelerometer does not see an external
force (the simulator's ``h(x, u)`` is not given the disturbance), so neither ``a1`` nor
``a2`` would carry a gust and the filter's bias states (``a1_z``, ``a2_xyz``, 000's
``G_d`` choice) could not explain it. The biases it does reject are flown: the
accelerometer's residual bias and a 3 % error of the thrust model's ``κ`` (``a1_z``).

The report gives per pipeline the altitude RMS error (goal under 3 cm with median +
gate), the horizontal (loiter) RMS error (goal under 5 cm), the outliers in the raw
sonar stream, those the median filter removed, those that reached the filter and what
the gate did (rejected outliers, rejected normal samples), and the estimate errors with
the share inside ±3σ of the filter's own covariance.

``rotorlab montecarlo eagle-hover`` is not offered: the loop runs in NumPy (the
navigation filter has no compiled kernel), ~2 s per simulated second; the capability
says so (:meth:`EagleHoverScenario.campaign`).
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.stats import binom

from rotorlab.design import AxisWeights, NavigationDesign, navigation_lqi
from rotorlab.errors import CapabilityError, ParameterError
from rotorlab.ident import navigation_noise, navigation_truth
from rotorlab.ident.navigation_noise import NavigationNoise
from rotorlab.laws import (
    Autopilot,
    MedianFilter,
    NavigationController,
    NavigationFilter,
    OutputFeedback,
)
from rotorlab.laws.autopilot import AUTOPILOT_MEASUREMENTS, AutopilotTrace
from rotorlab.laws.navigation import GROUPS, navigation_measurement
from rotorlab.linear import observability
from rotorlab.modeling import OperatingPoint, trim
from rotorlab.models import EagleWithIMU
from rotorlab.report import jsonable, write_report
from rotorlab.scenarios import eagle as attitude_scenario
from rotorlab.scenarios.registry import (
    ScenarioOption,
    check_options,
    check_run,
    check_seed,
    register,
)
from rotorlab.sim import RK4, ConstantReference, SimResult, TiltLimit, simulate
from rotorlab.sim.sensors import (
    SONAR_OUTLIERS_000,
    eagle_accelerometer,
    eagle_camera,
    eagle_motor_speeds,
    eagle_sonar,
)

__all__ = [
    "DATA_FILE",
    "VARIANTS",
    "EagleHoverScenario",
    "HoverSetup",
    "hover_metrics",
    "load_config",
    "setup",
]

DATA_FILE = Path(__file__).parent / "data" / "eagle_hover.toml"
#: The sonar pipelines flown side by side.
VARIANTS = ("raw", "median", "median_gate")
#: An outlier: a sonar reading this far (m) from the true slant range (000's 0 m / 5 m
#: at 1 m; the sensor noise is 1 cm).
_OUTLIER_M = 0.5


def load_config(path: str | Path | None = None) -> dict[str, Any]:
    """The scenario data (default :data:`DATA_FILE`)."""
    return tomllib.loads(Path(path or DATA_FILE).read_text(encoding="utf-8"))


@dataclass(frozen=True, eq=False)
class HoverSetup:
    """The trimmed, designed and identified navigation loop.

    Attributes
    ----------
    config : dict
        The scenario data.
    attitude : EagleSetup
        eagle-attitude's designed inner loop (same period).
    model : EagleWithIMU
        The plant with the navigation outputs.
    trim : OperatingPoint
        The hover equilibrium.
    design : NavigationDesign
        The navigation controller's gains.
    noise : NavigationNoise
        The covariances identified from the hover log.
    log : SimResult
        The hover log's flight.
    """

    config: dict[str, Any]
    attitude: Any
    model: EagleWithIMU
    trim: OperatingPoint
    design: NavigationDesign
    noise: NavigationNoise
    log: SimResult

    @property
    def dt(self) -> float:
        """Law period [s]."""
        return float(self.attitude.dt)

    @property
    def throttle0(self) -> float:
        """The trimmed common signal ``c⁰`` (mean of the trimmed voltages)."""
        return float(np.mean(self.trim.u))

    @property
    def thrust_gain(self) -> float:
        """The auto-pilot's ``κ``: the model's ``C_T ρ D⁴ / m``
        (:func:`rotorlab.ident.navigation_truth`) times ``1 + thrust_gain_error_pct / 100``
        (the a1 model's error that the ``a1_z`` bias state absorbs)."""
        k = float(navigation_truth(self.model.params)["thrust_gain"])
        return k * (1.0 + float(self.config["sensors"]["thrust_gain_error_pct"]) / 100.0)

    def x0(self) -> np.ndarray:
        """Hover at the start position, trimmed rotor speeds."""
        x = np.array(self.trim.x, dtype=float)
        x[0:3] = np.asarray(self.config["run"]["start"], dtype=float)
        return x

    def sensors(self) -> list[Any]:
        """The sensors in :data:`~rotorlab.laws.autopilot.AUTOPILOT_MEASUREMENTS` order."""
        r, s = self.config["rates"], self.config["sensors"]
        p = float(s["sonar_outlier_probability"])
        camera = dataclasses.replace(eagle_camera(float(r["camera_dt"])), hold=False)
        sonar = dataclasses.replace(
            eagle_sonar(float(r["sonar_dt"]), outlier_probability=p),
            outputs=("sonar_range",),
            hold=False,
        )
        imu, gyro = self.attitude.sensors()
        accel = eagle_accelerometer(bias=[float(b) for b in s["accelerometer_bias"]])
        sensors = [camera, sonar, imu, gyro, accel, eagle_motor_speeds()]
        names = tuple(o for x in sensors for o in x.outputs)
        assert names == AUTOPILOT_MEASUREMENTS, names
        return sensors

    def attitude_law(self) -> OutputFeedback:
        """eagle-attitude's LQI loop reading the IMU channels of the full measurement."""
        S = self.attitude
        lo, hi = self.model.input_bounds
        return OutputFeedback(
            S.controller("lqi"),
            S.estimator(),
            u_min=lo,
            u_max=hi,
            measured=range(3, 10),
            ny=len(AUTOPILOT_MEASUREMENTS),
        )

    def controller(self) -> NavigationController:
        """The navigation controller about the trim."""
        c = self.config["navigation"]
        return NavigationController(
            self.design,
            self.throttle0,
            g=self.model.params.g,
            max_tilt=math.radians(float(c["max_tilt_deg"])),
            max_yaw_rate=math.radians(float(c["max_yaw_rate_deg_s"])),
            yaw_gain=float(c["yaw_gain"]),
        )

    def navigation_filter(self, *, gate: bool) -> NavigationFilter:
        """The fusion filter with the identified covariances (gated or not)."""
        f = self.config["filter"]
        qa = np.maximum(self.noise.accel_variance, float(f["accel_variance_floor"]))
        p = f["prior_std"]
        nb = 4  # the default biases a1_z, a2_x, a2_y, a2_z
        sd = [float(p["position"])] * 3 + [float(p["velocity"])] * 3
        sd += [float(p["acceleration"])] * 3 + [float(p["bias"])] * nb
        return NavigationFilter(
            self.dt,
            self.noise.Rv,
            qa,
            bias_variance=float(f["bias_variance"]),
            P0=np.diag(np.square(sd)),
            gate_probability=float(f["gate_probability"]) if gate else None,
        )

    def law(self, variant: str = "median_gate") -> Autopilot:
        """The auto-pilot with the sonar pipeline ``variant`` (:data:`VARIANTS`)."""
        if variant not in VARIANTS:
            raise ValueError(f"variant must be one of {VARIANTS}, got {variant!r}.")
        window = int(self.config["filter"]["median_window"])
        nav = self.navigation_filter(gate=variant == "median_gate")
        x0 = np.zeros(nav.nstates)
        x0[0:3] = np.asarray(self.config["run"]["start"], dtype=float)
        return Autopilot(
            self.attitude_law(),
            nav,
            self.controller(),
            self.thrust_gain,
            median=None if variant == "raw" else MedianFilter(window),
            nav_x0=x0,
            g=self.model.params.g,
        )

    def run(self, law: Any, *, duration: float | None = None, seed: int | None = None) -> SimResult:
        """Fly ``law`` at the setpoint (NumPy loop: the filter has no compiled kernel)."""
        c = self.config["run"]
        return simulate(
            self.model,
            law,
            x0=self.x0(),
            t_final=float(c["duration"]) if duration is None else float(duration),
            dt_law=self.dt,
            integrator=RK4(dt=self.dt),
            u0=self.trim.u,
            sensors=self.sensors(),
            reference=ConstantReference(np.asarray(c["setpoint"], dtype=float)),
            stop=TiltLimit(60.0, angles=("q0", "q1", "q2", "q3")),
            rng=np.random.default_rng(int(c["seed"]) if seed is None else int(seed)),
            fast=False,
        )


def hover_trim(model: EagleWithIMU, position: Any) -> OperatingPoint:
    """The hover equilibrium: at rest, level, at ``position``; rotor speeds and voltages free."""
    x = model.hover_state(position)
    fixed = [s for s in model.states if s not in ("n1", "n2", "n3", "n4")]
    return trim(model, x, 0.9 * model.hover_input(), fixed_states=fixed)


def _log(
    attitude: Any, model: EagleWithIMU, op: OperatingPoint, cfg: Mapping[str, Any]
) -> tuple[SimResult, np.ndarray]:
    """Fly the hover log (the attitude loop at the trimmed throttle) and build ``y_nav``."""
    probe = HoverSetup(cfg, attitude, model, op, None, None, None)  # type: ignore[arg-type]
    law = probe.attitude_law()
    c0 = float(np.mean(op.u))
    res = simulate(
        model,
        law,
        x0=probe.x0(),
        t_final=float(cfg["log"]["duration"]),
        dt_law=attitude.dt,
        integrator=RK4(dt=attitude.dt),
        u0=op.u,
        sensors=probe.sensors(),
        reference=ConstantReference([0.0, 0.0, 0.0, c0]),
        rng=np.random.default_rng(int(cfg["log"]["seed"])),
        fast=False,
    )
    y = np.asarray(res.y)
    q = np.asarray(res.estimates)[:, 0:4]  # the attitude filter's quaternion x̂[k|k-1]
    y_nav = navigation_measurement(
        q,
        y[:, 13:17],
        y[:, 10:13],
        y[:, 0:2],
        y[:, 2],
        thrust_gain=probe.thrust_gain,
        g=model.params.g,
    )
    return res, y_nav


def setup(config: Mapping[str, Any] | None = None) -> HoverSetup:
    """Trim, design the navigation controller, fly the hover log, identify the noise."""
    cfg = dict(load_config() if config is None else config)
    dt = float(cfg["run"]["dt_law"])
    att = attitude_scenario.setup(dt=dt)
    model = EagleWithIMU()
    op = hover_trim(model, cfg["run"]["start"])
    b, tau = model.throttle_response()
    c = cfg["navigation"]

    def weights(p: str) -> AxisWeights:
        return AxisWeights(
            float(c[f"{p}_position"]),
            float(c[f"{p}_velocity"]),
            float(c[f"{p}_acceleration"]),
            float(c[f"{p}_integral"]),
            float(c[f"{p}_input"]),
        )

    design = navigation_lqi(
        dt,
        horizontal=weights("h"),
        vertical=weights("v"),
        attitude_lag=float(c["attitude_lag"]),
        throttle_gain=b,
        throttle_lag=tau,
    )
    log, y_nav = _log(att, model, op, cfg)
    noise = navigation_noise(np.asarray(log.t), y_nav, lags=int(cfg["log"]["lags"]))
    return HoverSetup(cfg, att, model, op, design, noise, log)


# ============================================================================ metrics
def hover_metrics(S: HoverSetup, res: SimResult, tr: AutopilotTrace) -> dict[str, Any]:
    """The numbers of one hover run (module docstring), SI units."""
    cfg = S.config
    t = np.asarray(res.t)
    x = np.asarray(res.x)
    n = min(len(t), len(tr.x_pred))
    t, x = t[:n], x[:n]
    sp = np.asarray(cfg["run"]["setpoint"], dtype=float)
    after = t >= float(cfg["run"]["settle"])
    ez = x[after, 2] - sp[2]
    exy = x[after, 0:2] - sp[0:2]
    y = np.asarray(res.y)[:n]
    yt = np.asarray(res.y_true)[:n]
    k_range = S.model.outputs.index("sonar_range")
    fresh = np.isfinite(y[:, 2])
    outlier = fresh & (np.abs(y[:, 2] - yt[:, k_range]) > _OUTLIER_M)
    med = tr.sonar_median[:n]
    passed = fresh & np.isfinite(med) & (np.abs(med - yt[:, k_range]) > _OUTLIER_M)
    reached = passed if np.any(np.isfinite(med)) else outlier
    rejected = tr.sonar_rejected[:n]
    counts = tr.state.navigation
    groups = tuple(GROUPS)
    xs = x[:, [0, 1, 2, 3, 4, 5]]
    err = xs - tr.x_pred[:n, 0:6]
    sig = tr.sigma_pred[:n, 0:6]
    inside = np.abs(err[after]) <= 3.0 * sig[after]
    return {
        "outcome": res.outcome.status,
        "altitude_rms_m": float(np.sqrt(np.mean(ez**2))),
        "altitude_max_abs_m": float(np.max(np.abs(ez))),
        "loiter_rms_m": float(np.sqrt(np.mean(np.sum(exy**2, axis=1)))),
        "loiter_max_m": float(np.max(np.linalg.norm(exy, axis=1))),
        "sonar": {
            "samples": int(fresh.sum()),
            "outliers": int(outlier.sum()),
            "outlier_pct": 100.0 * float(outlier.sum()) / max(int(fresh.sum()), 1),
            "removed_by_median": int(outlier.sum() - reached.sum())
            if np.any(np.isfinite(med))
            else 0,
            "reached_filter": int(reached.sum()),
            "gate_rejected": int(rejected.sum()),
            "gate_rejected_outliers": int((rejected & reached).sum()),
            "gate_rejected_normal": int((rejected & ~reached).sum()),
            "fused_outliers": int((reached & ~rejected).sum()),
        },
        "filter_counts": {
            g: {
                "arrived": int(counts.arrived[i]),
                "accepted": int(counts.accepted[i]),
                "rejected": int(counts.rejected[i]),
            }
            for i, g in enumerate(groups)
        },
        "estimate_rms": {
            name: float(v)
            for name, v in zip(
                ("x", "y", "z", "vx", "vy", "vz"),
                np.sqrt(np.mean(err[after] ** 2, axis=0)),
                strict=True,
            )
        },
        "inside_3sigma_pct": {
            name: 100.0 * float(v)
            for name, v in zip(("x", "y", "z", "vx", "vy", "vz"), inside.mean(axis=0), strict=True)
        },
        "tilt_max_deg": float(
            np.degrees(np.max(np.arccos(np.clip(1 - 2 * (x[:, 7] ** 2 + x[:, 8] ** 2), -1.0, 1.0))))
        ),
    }


def analysis(S: HoverSetup) -> dict[str, Any]:
    """Trim, the design's gains and poles, the identified covariances."""
    d = S.design
    nz = S.noise
    nh = float(np.mean(S.trim.x[13:17]))
    sys = S.navigation_filter(gate=True).sys
    cam_out = sys.select(outputs=[o for o in sys.outputs if o not in ("x", "y")])
    obs, obs_nocam = observability(sys), observability(cam_out)
    return {
        "observability": {
            "biases": list(S.navigation_filter(gate=True).biases),
            "states": obs.n,
            "rank": obs.rank,
            "full": obs.full,
            "rank_without_camera": obs_nocam.rank,
            "note": "without the camera x, y (and their velocities) are not observable: "
            "the accelerations alone fix no horizontal position",
        },
        "trim": {
            "n_h_rev_s": nh,
            "n_h_000_rev_s": 65.51,
            "voltages": [float(v) for v in S.trim.u],
            "throttle0": S.throttle0,
            "residual": float(S.trim.residual),
        },
        "throttle_response": {
            "gain_m_s2": S.model.throttle_response()[0],
            "lag_s": S.model.throttle_response()[1],
        },
        "controller": {
            "method": "LQI per axis on 000's navigation model (p, v, a) with the inner "
            "loops' lags (design.navigation_lqi)",
            "horizontal_Kx": d.horizontal.Kx[0].tolist(),
            "horizontal_Kz": float(d.horizontal.Kz[0, 0]),
            "vertical_Kx": d.vertical.Kx[0].tolist(),
            "vertical_Kz": float(d.vertical.Kz[0, 0]),
            "horizontal_poles_1_s": sorted(
                float(v) for v in np.log(np.abs(d.horizontal.poles)) / d.dt
            ),
            "vertical_poles_1_s": sorted(float(v) for v in np.log(np.abs(d.vertical.poles)) / d.dt),
        },
        "noise_from_log": {
            "log_duration_s": float(S.config["log"]["duration"]),
            "samples": nz.samples,
            "camera_std_m": [float(v) for v in np.sqrt(np.diag(nz.Rv)[0:2])],
            "sonar_std_m": float(np.sqrt(nz.Rv[2, 2])),
            "a1_std_m_s2": [float(v) for v in np.sqrt(np.diag(nz.Rv)[3:6])],
            "a2_std_m_s2": [float(v) for v in np.sqrt(np.diag(nz.Rv)[6:9])],
            "accel_variance_per_step": [float(v) for v in nz.accel_variance],
            "accel_variance_used": [
                float(v) for v in S.navigation_filter(gate=True).accel_variance
            ],
            "accel_variance_note": "the hover log hardly moves the vehicle, so its "
            "acceleration walk is tiny; floored at [filter].accel_variance_floor for the "
            "closed loop (with the log's value the filter trusts a still vehicle, its gate "
            "rejects the IMU and the loop is lost)",
            "sensor_truth": {
                "camera_std_m": math.sqrt(float(eagle_camera().variance[0])),
                "sonar_std_m": math.sqrt(float(eagle_sonar().variance[0])),
            },
        },
    }


# ============================================================================ scenario
def eagle_hover(
    S: HoverSetup,
    *,
    outdir: str | Path | None = None,
    plots: bool = True,
    duration: float | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """The whole scenario (module docstring); ``duration`` shortens the runs."""
    settle = float(S.config["run"]["settle"])
    run_s = float(S.config["run"]["duration"]) if duration is None else float(duration)
    if run_s <= settle:
        raise ParameterError(
            f"the runs ({run_s:g} s) must last longer than [run].settle = {settle:g} s, "
            "after which the metrics are taken."
        )
    report: dict[str, Any] = {"scenario": "eagle-hover", "analysis": analysis(S)}
    runs: dict[str, SimResult] = {}
    traces: dict[str, AutopilotTrace] = {}
    for v in VARIANTS:
        if progress is not None:
            progress(f"eagle-hover: flying the hover with the {v} sonar pipeline")
        law = S.law(v)
        res = S.run(law, duration=duration)
        n = min(len(res.y), len(res.r))
        tr = law.trace(np.asarray(res.y)[:n], np.asarray(res.r)[:n])
        runs[v], traces[v] = res, tr
        report[v] = hover_metrics(S, res, tr)
    g = S.config["goals"]
    best = report["median_gate"]
    report["goals"] = {
        "altitude_rms_under_3cm_median_gate": best["altitude_rms_m"] < float(g["altitude_rms_m"]),
        "loiter_rms_under_5cm_median_gate": best["loiter_rms_m"] < float(g["loiter_rms_m"]),
        "altitude_rms_m": {v: report[v]["altitude_rms_m"] for v in VARIANTS},
        "loiter_rms_m": {v: report[v]["loiter_rms_m"] for v in VARIANTS},
    }
    son = best["sonar"]
    inside = best["inside_3sigma_pct"]
    window = int(S.config["filter"]["median_window"])
    p_out = float(S.config["sensors"]["sonar_outlier_probability"])
    # each of 000's two readings with half the probability; the median is an outlier
    # when at least (window + 1) / 2 samples read that same outlier
    nv = len(SONAR_OUTLIERS_000)
    pass_median = nv * float(binom.sf(window // 2, window, p_out / nv))
    report["notes"] = [
        f"median + gate: {son['outliers']} outliers in {son['samples']} sonar samples, "
        f"{son['removed_by_median']} removed by the median filter, "
        f"{son['gate_rejected_outliers']} rejected by the chi-square gate, "
        f"{son['fused_outliers']} fused; the gate also rejected "
        f"{son['gate_rejected_normal']} normal samples. An outlier passes the median of "
        f"{window} only when more than half the window reads the same outlier (0 m or 5 m): "
        f"probability {pass_median:.1e} per sample at {100 * p_out:g} % (binomial), i.e. "
        f"{pass_median * son['samples']:.2f} expected in this run.",
        f"raw: all {report['raw']['sonar']['outliers']} outliers fused; altitude RMS "
        f"{report['raw']['altitude_rms_m']:.3f} m against "
        f"{best['altitude_rms_m']:.4f} m with median + gate.",
        f"3-sigma consistency (median + gate, after the settle time): z "
        f"{inside['z']:.0f} %, vz {inside['vz']:.0f} %, x {inside['x']:.0f} %, "
        f"vx {inside['vx']:.0f} %, y {inside['y']:.0f} %, vy {inside['vy']:.0f} %. The "
        "horizontal a1 error is the attitude estimate's slow error (colored), which the "
        "white-noise covariance identified from the hover log understates: the filter is "
        "overconfident horizontally (its errors stay at a few mm).",
    ]
    report["figures"] = []
    if outdir is None:
        return jsonable(report)  # type: ignore[no-any-return]
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    if plots:
        from rotorlab.report import eagle_figures

        report["figures"] = eagle_figures.write_hover(
            out, runs, traces, S.config["run"]["setpoint"]
        )
    files = {f"figure_{Path(f).stem}": str(f) for f in report["figures"]}
    for v, res in runs.items():
        path = out / f"trajectory_{v}.csv"
        res.to_csv(path)
        files[f"trajectory_{v}"] = str(path)
    return write_report(report, out, files)


@dataclass(eq=False)
class EagleHoverScenario:
    """``eagle-hover`` for :mod:`rotorlab.scenarios.registry` (``rotorlab run``)."""

    name: str = "eagle-hover"
    description: str = (
        "000 section X: EAGLE altitude hold and loiter with the navigation filter, sonar "
        "outliers (raw / median / median + chi-square gate), navigation LQI"
    )
    options: tuple[ScenarioOption, ...] = ()

    def run(
        self,
        *,
        seed: int = 0,
        out: Path | None = None,
        plots: bool = True,
        progress: Callable[[str], None] | None = None,
        **options: Any,
    ) -> dict[str, Any]:
        """Trim, identify, design, fly the three pipelines; the report dict.

        ``seed`` 0 keeps the data's sensor seeds (the documented run); another seed
        redraws the hover runs' sensor noise and outliers.
        """
        seed, out, plots, progress = check_run(seed=seed, out=out, plots=plots, progress=progress)
        check_options(self, options)
        cfg = load_config()
        if seed:
            cfg["run"] = {**cfg["run"], "seed": seed}
        if progress is not None:
            progress("eagle-hover: trim, hover log, noise covariances, design")
        S = setup(cfg)
        return eagle_hover(S, outdir=out, plots=plots, progress=progress)

    def campaign(self, **options: Any) -> Any:
        """Not offered: CapabilityError with the reason."""
        check_options(self, options)
        raise CapabilityError(
            "eagle-hover has no Monte Carlo campaign: its navigation filter has no compiled "
            "kernel, so each 20 s run takes about a minute in the NumPy loop; rerun it with "
            "other seeds (rotorlab run eagle-hover --seed N) instead."
        )

    def flight_law(self, *, seed: int = 0, **options: Any) -> Any:
        """Not offered: CapabilityError with the reason."""
        check_seed(seed)
        check_options(self, options)
        raise CapabilityError(
            "eagle-hover's auto-pilot (navigation filter, controller) has no C emitter yet; "
            "generate the attitude loop with rotorlab codegen eagle-attitude."
        )


register(EagleHoverScenario())
