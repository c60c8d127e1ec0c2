"""The 3-DOF lab helicopter experiments of reference 001 as runnable scenarios.

Five scenarios and a summary, each a function returning a JSON-ready report dict (and,
with ``outdir``, figures):

- :func:`heli_pd`: PD pitch (001 eq. 21, table 1) and P travel rate (eq. 27);
- :func:`heli_lqr`: LQR on x = (p, p_dot, e_dot) with u = P r - K x (eq. 36-47);
- :func:`heli_lqi`: the 5-state integral augmentation (eq. 48-52);
- :func:`heli_observer`: the 6-state observer from (p, e, lam) (section 5.2);
- :func:`heli_observer_2`: the observer from (e, lam) only (section 5.3);
- :func:`heli_all`: the five in sequence and one summary table.

Every run is the nonlinear :class:`~rotorlab.models.Helicopter3DOF` (001 eq. 9) with its
motor voltage limits, quantized and noisy encoders (:class:`rotorlab.sim.sensors.Sensor`)
and the joystick-like reference profile of ``data/heli.toml``. The controllers are
designed at run time by :mod:`rotorlab.design` in continuous time on the linearization at
the trim point (001 eq. 10-18), as 001 does, and run as discrete laws every ``dt_law``
(default 2 ms, 500 Hz): static gains are used as they are, the LQI integrator
``z' = y - r`` becomes the sum ``z+ = z + r - y`` with ``Kz_d = -dt Kz`` (forward Euler),
and the observer ``x̂' = (A - L C) x̂ + B u + L y`` is discretized by zero-order hold
(:func:`rotorlab.linear.discretize`). :func:`heli_observer` quantifies once how far the
sampled-data closed loop is from the continuous one.

Run time: a 10 s run at 500 Hz is 5000 law steps (RK4, one step per law period), about
0.7 s on one unloaded core; measured per scenario: heli-pd 3.2 s (8 runs), heli-lqr
0.8 s, heli-lqi 2.3 s, heli-observer 3.8 s (with the sigma sweep), heli-observer-2 1.3 s.

The rates 001 obtains "using numerical differentiation" (parts II-III) come from
:class:`~rotorlab.laws.EncoderDifferentiator`, a filtered backward difference of the
encoder angles. Every law is a :class:`~rotorlab.laws.OutputFeedback` of library parts: the
estimator (observer or differentiator) on the deviation from trim, the controller, 001's
feedforward ``P r``, the motor-voltage limits, and the estimator fed the clipped command.

Sign conventions (docs/conventions.md): ``u = u_eq - K (x - x_eq)`` with A - B K the closed loop;
observer error dynamics A - L C. The designs are in 001's (V_s, V_d) and the plant takes
(V_f, V_b): gains are mapped by ``u_fb = M v_sd`` with ``M = [[1/2, 1/2], [1/2, -1/2]]``.
"""

from __future__ import annotations

import math
import time
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.design import (
    feedforward_gain,
    lqi,
    lqr,
    observer_gain,
    pd_from_frequency,
    poles_on_arc,
)
from rotorlab.errors import (
    DimensionError,
    InvalidOptionError,
    NotDetectableError,
    ParameterError,
)
from rotorlab.laws import (
    EncoderDifferentiator,
    IntegralStateFeedback,
    Observer,
    OutputFeedback,
    StateFeedback,
)
from rotorlab.linear import StateSpace, discretize, observability, obsv
from rotorlab.metrics import rms, step_info
from rotorlab.modeling import linearize, trim
from rotorlab.models import Helicopter3DOF
from rotorlab.models.helicopter import SUM_DIFF_TO_FRONT_BACK
from rotorlab.report import jsonable, number_or_reason, write_json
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
    KeyframeProfile,
    SimResult,
    StateBounds,
    StepReference,
    simulate,
)
from rotorlab.sim.sensors import Sensor

__all__ = [
    "DATA_FILE",
    "HeliScenario",
    "HeliSetup",
    "build_two_measurement_observer",
    "format_report",
    "heli_all",
    "heli_lqi",
    "heli_lqr",
    "heli_observer",
    "heli_observer_2",
    "heli_pd",
    "load_config",
    "lqi_design",
    "lqi_law",
    "lqr_design",
    "lqr_law",
    "observer_from_continuous",
    "pd_table",
    "sampled_data_error",
    "setup",
    "unobservable_directions",
]

#: The scenario data (reference profiles, weights, observer poles, encoder model).
DATA_FILE = Path(__file__).parent / "data" / "heli.toml"

_STATES = Helicopter3DOF.states  # (p, p_dot, e, e_dot, lam, lam_dot)
_ENCODERS = ("p", "e", "lam")  # the measured angles, the order of y
_PE_STATES = ("p", "p_dot", "e_dot")  # 001 eq. 32
_PITCH_LIMIT = math.radians(80.0)  # a run that tips the head past 80 deg has failed


# ============================================================================ data
def load_config(path: str | Path | None = None) -> dict[str, Any]:
    """Read the scenario TOML (default :data:`DATA_FILE`) into a dict."""
    p = DATA_FILE if path is None else Path(path)
    with open(p, "rb") as fh:
        data = tomllib.load(fh)
    for section in ("run", "encoders", "pd", "lqr", "lqi", "observer", "observer2", "profile"):
        if section not in data:
            raise ParameterError(f"{p}: the scenario data needs a [{section}] table.")
    return data


# ============================================================================ setup
@dataclass(frozen=True, eq=False)
class HeliSetup:
    """The plant, its trim and linearizations, and the run settings.

    Attributes
    ----------
    model : Helicopter3DOF
    u_trim : (2,) ndarray
        (V_f*, V_b*) from :func:`rotorlab.modeling.trim` (V_s* = -L2/L3, V_d* = 0).
    lin : StateSpace
        6-state linearization, inputs (V_f, V_b) (deviations), outputs (p, e, lam).
    lin_sd : StateSpace
        The same with 001's inputs (V_s, V_d) (001 eq. 17, 55).
    pe : StateSpace
        001 eq. 33: x = (p, p_dot, e_dot), u = (V_s, V_d), y = (p, e_dot) (eq. 40).
    dt : float
        Law period in s.
    config : dict
        The scenario data.
    """

    model: Helicopter3DOF
    u_trim: np.ndarray
    lin: StateSpace
    lin_sd: StateSpace
    pe: StateSpace
    dt: float
    config: dict[str, Any]

    @property
    def K1(self) -> float:
        """p'' = K1 V_d (001 eq. 18a), rad/s^2/V."""
        return float(self.lin_sd.B[1, 1])

    @property
    def K2(self) -> float:
        """e'' = K2 V_s (001 eq. 18b)."""
        return float(self.lin_sd.B[3, 0])

    @property
    def K3(self) -> float:
        """lam'' = K3 p (001 eq. 18c; negative, 001 prints it without its sign)."""
        return float(self.lin_sd.A[5, 0])

    def sensor(self) -> Sensor:
        """The three encoders: quantized to one count, plus white noise."""
        enc = self.config["encoders"]
        q = 2.0 * math.pi / float(enc["counts_per_rev"])
        sd = math.radians(float(enc["noise_std_deg"]))
        return Sensor(
            outputs=("p", "e", "lam"), noise_variance=sd * sd, quantization=q, name="encoders"
        )

    def rng(self) -> np.random.Generator:
        """A fresh generator from the data's seed (every scenario sees the same noise)."""
        return np.random.default_rng(int(self.config["encoders"]["seed"]))

    def differentiator(self) -> EncoderDifferentiator:
        """001's numerical differentiation of the three encoders (two motor commands)."""
        return EncoderDifferentiator(
            self.dt, float(self.config["run"]["rate_filter_tau"]), nangles=3, ncommands=2
        )

    def embed(self, K_sd: np.ndarray, states: Sequence[str]) -> np.ndarray:
        """A (V_s, V_d) gain on ``states`` as a (V_f, V_b) gain on the 6 plant states."""
        K6 = np.zeros((2, 6))
        K6[:, [_STATES.index(s) for s in states]] = K_sd
        return SUM_DIFF_TO_FRONT_BACK @ K6

    def to_fb(self, N_sd: np.ndarray) -> np.ndarray:
        """A (V_s, V_d) feedforward as (V_f, V_b)."""
        return SUM_DIFF_TO_FRONT_BACK @ np.asarray(N_sd, dtype=float)

    @property
    def limits(self) -> tuple[float, float]:
        """Motor voltage limits (V_min, V_max)."""
        return float(self.model.params.V_min), float(self.model.params.V_max)

    def law(
        self,
        estimator: Any,
        controller: Any,
        Nu: np.ndarray | None = None,
        measured: Sequence[str] | None = None,
    ) -> OutputFeedback:
        """The output feedback at this trim and these limits.

        One step: ``x̂ = estimator(y)``, ``u = clip(controller(x̂, r) + Nu r, V_min, V_max)``
        and the estimator is fed ``u - u*`` (its linear model is on the deviation from
        trim). ``measured`` names the encoders the estimator uses (default all three).
        """
        lo, hi = self.limits
        idx = None if measured is None else [_ENCODERS.index(o) for o in measured]
        return OutputFeedback(
            controller,
            estimator,
            u_eq=self.u_trim,
            feedforward=Nu,
            u_min=lo,
            u_max=hi,
            measured=idx,
            ny=None if idx is None else len(_ENCODERS),
        )

    def state_feedback(self, K_fb: np.ndarray, Nu_fb: np.ndarray) -> StateFeedback:
        """``u = u* + Nu r - K x`` clipped to the motor limits (001 eq. 36)."""
        lo, hi = self.limits
        return StateFeedback(
            K_fb,
            u_eq=self.u_trim,
            Nu=Nu_fb,
            u_min=lo,
            u_max=hi,
            states=_STATES,
            inputs=Helicopter3DOF.inputs,
        )

    def profile(self) -> KeyframeProfile:
        """(pitch [rad], elevation rate [rad/s]) from the TOML's ``[profile]`` (degrees)."""
        d = math.pi / 180.0
        return KeyframeProfile.from_config(
            self.config["profile"], ("pitch", "elevation_rate"), (d, d)
        )

    def run(
        self,
        law: OutputFeedback,
        reference: Any,
        t_final: float,
        *,
        x0: ArrayLike | None = None,
    ) -> SimResult:
        """Simulate the nonlinear plant under ``law`` with the encoders, from trim."""
        x = np.zeros(6) if x0 is None else np.asarray(x0, dtype=float)
        return simulate(
            self.model,
            law,
            x0=x,
            t_final=t_final,
            dt_law=self.dt,
            integrator=RK4(dt=self.dt),
            u0=self.u_trim,
            sensors=self.sensor(),
            reference=reference,
            stop=StateBounds(lower={"p": -_PITCH_LIMIT}, upper={"p": _PITCH_LIMIT}),
            rng=self.rng(),
        )


def setup(config: Mapping[str, Any] | None = None, *, dt: float | None = None) -> HeliSetup:
    """Trim and linearize the helicopter of 001 and read the scenario data.

    Parameters
    ----------
    config : mapping, optional
        Scenario data (default :func:`load_config`).
    dt : float, optional
        Law period in s (default the data's ``run.dt_law``).
    """
    cfg = dict(load_config() if config is None else config)
    model = Helicopter3DOF()
    v_trim = model.params.V_s_trim / 2.0
    op = trim(model, np.zeros(6), [v_trim, v_trim], fixed_states=model.states)
    lin = linearize(model, op)
    lin_sd = model.sum_difference_inputs(lin)
    idx = [_STATES.index(s) for s in _PE_STATES]
    rest = [i for i in range(6) if i not in idx]
    A = lin_sd.A[np.ix_(idx, idx)]
    if np.any(lin_sd.A[np.ix_(idx, rest)] != 0.0):
        raise ParameterError(
            "the (p, p_dot, e_dot) subsystem of 001 eq. 33 is coupled to (e, lam, lam_dot) "
            "at this operating point; linearize at p = e = 0."
        )
    pe = StateSpace(
        A,
        lin_sd.B[idx, :],
        np.eye(3)[[0, 2], :],
        states=_PE_STATES,
        inputs=lin_sd.inputs,
        outputs=("p", "e_dot"),
    )
    step = float(cfg["run"]["dt_law"]) if dt is None else float(dt)
    return HeliSetup(model, np.asarray(op.u, dtype=float), lin, lin_sd, pe, step, cfg)


# ============================================================================ analysis
def unobservable_directions(sys: StateSpace) -> list[dict[str, Any]]:
    """The modes the PBH test finds unobservable and the states each one moves.

    For each failing eigenvalue ``lam`` (from :func:`rotorlab.linear.observability`) the
    eigenvectors are the null space of ``[lam I - A; C]``; the whole unobservable subspace
    is the null space of the observability matrix. Returns one dict per mode with the
    eigenvalue, the states of its PBH eigenvectors and those of the unobservable subspace
    (entries above 1e-9 of the unit vectors).
    """
    rep = observability(sys)
    n = sys.nstates
    vt = np.linalg.svd(obsv(sys.A, sys.C))[2]
    null_sub = vt[rep.rank :].T
    sub_states = [sys.states[i] for i in range(n) if np.any(np.abs(null_sub[i]) > 1e-9)]
    out = []
    for lam in np.unique(np.round(rep.modes, 9)):
        M = np.vstack([lam * np.eye(n) - sys.A, sys.C.astype(complex)])
        _, s, wh = np.linalg.svd(M)
        tol = 1e-9 * max(1.0, float(np.linalg.norm(M, 2)))
        k = int(np.sum(s > tol))
        vecs = wh[k:].conj().T
        states = [sys.states[i] for i in range(n) if np.any(np.abs(vecs[i]) > 1e-9)]
        out.append(
            {
                "eigenvalue": complex(lam),
                "eigenvector_states": states,
                "unobservable_subspace": sub_states,
            }
        )
    return out


def observer_from_continuous(sys_c: StateSpace, L: np.ndarray, dt: float) -> Observer:
    """The continuous observer ``x̂' = (A - L C) x̂ + B u + L y`` as a discrete Observer.

    The observer system with inputs (u, y) is discretized by zero-order hold
    (:func:`rotorlab.linear.discretize`) into ``x̂+ = F x̂ + G_u u + G_y y``; that is the
    predictor-form :class:`~rotorlab.laws.Observer` of the model ``(F + G_y C, G_u, C)``
    with gain ``G_y``, whose error dynamics ``F = expm((A - L C) dt)`` are exactly the
    continuous poles mapped by ``z = exp(s dt)``.
    """
    n, m = sys_c.nstates, sys_c.ninputs
    obs_c = StateSpace(
        sys_c.A - L @ sys_c.C,
        np.hstack([sys_c.B, L]),
        np.eye(n),
        np.zeros((n, m + sys_c.noutputs)),
        states=sys_c.states,
        inputs=[*sys_c.inputs, *(f"{y}_meas" for y in sys_c.outputs)],
        outputs=sys_c.states,
    )
    obs_d = discretize(obs_c, dt, "zoh")
    F, Gu, Gy = obs_d.A, obs_d.B[:, :m], obs_d.B[:, m:]
    model = StateSpace(
        F + Gy @ sys_c.C,
        Gu,
        sys_c.C,
        dt=dt,
        states=sys_c.states,
        inputs=sys_c.inputs,
        outputs=sys_c.outputs,
    )
    return Observer(model, Gy)


def sampled_data_error(sys_c: StateSpace, K: np.ndarray, L: np.ndarray, dt: float) -> dict:
    """How far the sampled loop (ZOH plant, discrete observer) is from the continuous one.

    Continuous: plant ``(A, B, C)`` with ``u = -K x̂`` and the observer gain L; sampled:
    the plant discretized by ZOH and :func:`observer_from_continuous`. The sampled
    eigenvalues are mapped back by ``s = ln(z) / dt`` and matched to the nearest
    continuous ones; returns the largest distance relative to ``max(1, |s|)``.
    """
    A, B, C = sys_c.A, sys_c.B, sys_c.C
    n = A.shape[0]
    Acl = np.block([[A, -B @ K], [L @ C, A - L @ C - B @ K]])
    s_c = np.linalg.eigvals(Acl)
    pd = discretize(sys_c, dt, "zoh")
    obs = observer_from_continuous(sys_c, L, dt)
    F = obs.sys.A - obs.L @ C
    Ad = np.block([[pd.A, -pd.B @ K], [obs.L @ C, F - obs.sys.B @ K]])
    z = np.linalg.eigvals(Ad)
    s_d = np.log(z.astype(complex)) / dt
    worst = 0.0
    for s in s_d:
        worst = max(worst, float(np.min(np.abs(s_c - s)) / max(1.0, abs(s))))
    fastest = float(np.max(np.abs(s_c)))
    return {
        "dt": dt,
        "max_relative_eigenvalue_shift": worst,
        "fastest_continuous_eigenvalue_abs": fastest,
        "fastest_times_dt": fastest * dt,
        "n_eigenvalues": 2 * n,
    }


def _clean(M: np.ndarray) -> list[list[float]]:
    """A gain matrix as lists, with Riccati round-off (below 1e-12 of its norm) set to 0."""
    M = np.asarray(M, dtype=float)
    tiny = np.abs(M) <= 1e-12 * max(1.0, float(np.max(np.abs(M))))
    return np.where(tiny, 0.0, M).tolist()  # type: ignore[no-any-return]


def _c(z: complex) -> list[float]:
    return [float(np.real(z)), float(np.imag(z))]


def _poles(p: ArrayLike) -> list[list[float]]:
    return [_c(z) for z in np.sort_complex(np.asarray(p, dtype=complex))]


def _window(res: SimResult, t0: float, t1: float) -> np.ndarray:
    return (res.t >= t0 - 1e-12) & (res.t <= t1 + 1e-12)


def _deg(x: float) -> float:
    return float(np.degrees(x))


def _mean(a: np.ndarray) -> float:
    """Mean of the finite samples (NaN when there are none, e.g. a run that stopped)."""
    a = a[np.isfinite(a)]
    return float(np.mean(a)) if a.size else float("nan")


def _no_window_reason(res: SimResult, window: tuple[float, float]) -> str:
    """Why a steady-window mean is missing (the run stopped before or inside it)."""
    t0, t1 = float(window[0]), float(window[1])
    o = res.outcome
    if not o.ok:
        return (
            f"run ended ({o.status}: {o.reason}) at t = {o.t:g} s, before the steady "
            f"window [{t0:g}, {t1:g}] s"
        )
    return f"no finite samples in the steady window [{t0:g}, {t1:g}] s"


def _settling_reason(res: SimResult) -> str:
    o = res.outcome
    if not o.ok:
        return f"run ended ({o.status}: {o.reason}) at t = {o.t:g} s before settling"
    return f"did not settle within 2 % before the end of the run (t = {float(res.t[-1]):g} s)"


def _summary_row(
    name: str, controller: str, observer: str, res: SimResult, window: tuple[float, float]
) -> dict[str, Any]:
    """The heli-all row: RMS pitch / elevation-rate errors, steady-state error, peak volts.

    A steady-state error the run does not reach (it diverged or stopped before the window)
    is null, with the reason in ``<key>_reason``.
    """
    x, r = res.x, res.r
    e_p = r[:, 0] - x[:, 0]
    e_e = r[:, 1] - x[:, 3]
    w = _window(res, *window)
    why = _no_window_reason(res, window)
    row: dict[str, Any] = {
        "scenario": name,
        "controller": controller,
        "observer": observer,
        "rms_pitch_error_deg": _deg(rms(res.t, e_p)),
        "rms_elevation_rate_error_deg_s": _deg(rms(res.t, e_e)),
    }
    number_or_reason(row, "steady_state_elevation_rate_error_deg_s", _deg(_mean(e_e[w])), why)
    number_or_reason(row, "steady_state_pitch_error_deg", _deg(_mean(e_p[w])), why)
    row["peak_voltage"] = float(np.nanmax(np.abs(res.u)))
    row["outcome"] = res.outcome.status
    return row


def _finish(
    report: dict[str, Any], kind: str, outdir: str | Path | None, plots: bool, **data: Any
) -> dict[str, Any]:
    """With ``outdir``: write ``report.json``, ``report.txt``, one trajectory CSV per run
    (``trajectory_<label>.csv``) and (``plots``) the figures; the report is made strict
    JSON (:func:`rotorlab.report.jsonable`) either way."""
    report["figures"] = []
    if outdir is None:
        return jsonable(report)  # type: ignore[no-any-return]
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    if plots:
        from rotorlab.report import heli_figures

        report["figures"] = heli_figures.write(kind, out, **data)
    trajectories: dict[str, str] = {}
    for group, runs in data.items():
        if not isinstance(runs, Mapping):
            continue
        units = _reference_units(kind, group)
        for label, res in runs.items():
            if not isinstance(res, SimResult):
                continue
            path = out / f"trajectory_{_slug(label)}.csv"
            res.to_csv(path, units=units)
            trajectories[f"trajectory_{_slug(label)}"] = str(path)
    report = jsonable(report)
    _write_reports(report, out, trajectories)
    return report


#: What the helicopter references are (001): r = (pitch p_c, elevation e_c) in the PD pitch
#: steps, (travel rate, elevation e_c) in the P travel loop, else the profile's (pitch,
#: elevation rate) of :meth:`HeliSetup.profile`.
_REFERENCE_UNITS = {
    ("pd", "steps"): {"r.r0": "rad", "r.r1": "rad"},
    ("pd", "travel"): {"r.r0": "rad/s", "r.r1": "rad"},
}


def _reference_units(kind: str, group: str) -> dict[str, str]:
    return _REFERENCE_UNITS.get((kind, group), {"r.r0": "rad", "r.r1": "rad/s"})


def _slug(label: str) -> str:
    """A file-name part from a run label (``"K_rp = 2"`` -> ``K_rp_2``)."""
    keep = "".join(c if c.isalnum() or c in "._-" else "_" for c in label.replace("=", ""))
    return "_".join(p for p in keep.split("_") if p)


def _write_reports(
    report: dict[str, Any], out: Path, trajectories: Mapping[str, str] | None = None
) -> None:
    """``report.json`` and ``report.txt`` in ``out``; ``report["files"]`` lists every file
    (keys ``report_json``, ``report_text``, ``trajectory_<run>``, ``figure_<name>``, as
    the other scenarios)."""
    files = {f"figure_{Path(f).stem}": str(f) for f in report.get("figures", [])}
    files.update(trajectories or {})
    files["report_json"] = str(out / "report.json")
    files["report_text"] = str(out / "report.txt")
    report["files"] = files
    write_json(report, out / "report.json")
    (out / "report.txt").write_text(format_report(report) + "\n", encoding="utf-8")


# ============================================================================ scenarios
def _pd_gains(S: HeliSetup, omega0: float) -> tuple[Any, Any]:
    zeta = float(S.config["pd"]["zeta"])
    pitch = pd_from_frequency(S.K1, omega0, zeta)
    elev = pd_from_frequency(S.K2, float(S.config["pd"]["elevation_omega0"]), 1.0)
    return pitch, elev


def _pd_law(S: HeliSetup, omega0: float) -> OutputFeedback:
    """heli-pd's PD pitch law (001 eq. 21, zeta from the data) at ``omega0`` (rad/s), with
    the elevation PD, on the differentiated encoders."""
    pitch, elev = _pd_gains(S, omega0)
    K_sd = np.array([[0.0, 0.0, elev.Kp, elev.Kd, 0.0, 0.0], [pitch.Kp, pitch.Kd, 0, 0, 0, 0]])
    N_sd = np.array([[0.0, elev.Kp], [pitch.Kp, 0.0]])
    return S.law(S.differentiator(), S.state_feedback(S.embed(K_sd, _STATES), S.to_fb(N_sd)))


def pd_table(S: HeliSetup) -> list[dict[str, Any]]:
    """001 table 1: K_pp, K_pd and the closed-loop eigenvalues for each omega0 (zeta = 1).

    Each row has the gains from 001's printed K1 = 0.611 (eq. 20a; ``K_pp_001``,
    ``K_pd_001``) and from the plant's linearization (``K_pp``, ``K_pd``, used in the runs).
    """
    cfg = S.config["pd"]
    table = []
    # 001 table 1 is printed with its K1 = 0.611 (eq. 20a); the run uses the plant's K1.
    for frac in cfg["omega0_over_pi"]:
        w0 = float(frac) * math.pi
        printed = pd_from_frequency(0.611, w0, float(cfg["zeta"]))
        ours, _ = _pd_gains(S, w0)
        table.append(
            {
                "omega0": w0,
                "K_pp_001": printed.Kp,
                "K_pd_001": printed.Kd,
                "K_pp": ours.Kp,
                "K_pd": ours.Kd,
                "eigenvalues": _poles(ours.poles),
            }
        )
    return table


def heli_pd(
    S: HeliSetup | None = None, *, outdir: str | Path | None = None, plots: bool = True
) -> dict[str, Any]:
    """001 part II: PD pitch for each omega0 of table 1, then the P travel-rate loop.

    Pitch mode: ``V_d = K_pp (p_c - p) - K_pd p_dot`` (001 eq. 21) with ``zeta = 1`` and
    ``K_pp = omega0^2 / K1``, ``K_pd = 2 omega0 / K1`` (eq. 25-26); the elevation is held
    by a PD on e (the lab's elevation loop, ``omega0`` from the data). Travel mode: the
    pitch reference is ``p_c = K_rp (lam_dot_c - lam_dot)`` (eq. 27) for each K_rp; the
    report flags the gains whose pitch reference or pitch pass the safe angle.
    """
    S = setup() if S is None else S
    cfg = S.config["pd"]
    table = pd_table(S)
    t_step, T = float(cfg["step_time"]), float(cfg["step_duration"])
    steps = []
    runs: dict[str, SimResult] = {}
    for amp_deg, frac in cfg["pitch_steps"]:
        amp = math.radians(float(amp_deg))
        w0 = float(frac) * math.pi
        law = _pd_law(S, w0)
        ref = StepReference([t_step], [[amp, 0.0]], initial=[0.0, 0.0])
        res = S.run(law, ref, T)
        info = step_info(res.t, res.x[:, 0], target=amp, initial=0.0, t_start=t_step)
        w = res.t >= T - 1.0
        steps.append(
            {
                "step_deg": float(amp_deg),
                "omega0": w0,
                "overshoot_percent": 100.0 * info.overshoot,
                "rise_time": info.rise_time,
                "settling_time_2pct": info.settling_time,
                "steady_state_error_deg": _deg(amp - float(np.mean(res.x[w, 0]))),
                "elevation_droop_deg": _deg(float(np.min(res.x[:, 2]))),
                "peak_voltage": float(np.max(np.abs(res.u))),
                "outcome": res.outcome.status,
            }
        )
        number_or_reason(steps[-1], "settling_time_2pct", info.settling_time, _settling_reason(res))
        runs[f"pitch {amp_deg:g} deg, omega0 {w0:.3f}"] = res
    # travel-rate P loop
    w0 = float(cfg["travel_omega0_over_pi"]) * math.pi
    pitch, elev = _pd_gains(S, w0)
    safe = math.radians(float(cfg["safe_pitch_deg"]))
    rate = math.radians(float(cfg["travel_rate_step_deg_s"]))
    travel = []
    travel_runs: dict[str, SimResult] = {}
    for krp in cfg["K_rp"]:
        krp = float(krp)
        K_sd = np.array(
            [
                [0.0, 0.0, elev.Kp, elev.Kd, 0.0, 0.0],
                [pitch.Kp, pitch.Kd, 0.0, 0.0, 0.0, pitch.Kp * krp],
            ]
        )
        N_sd = np.array([[0.0, elev.Kp], [pitch.Kp * krp, 0.0]])
        law = S.law(S.differentiator(), S.state_feedback(S.embed(K_sd, _STATES), S.to_fb(N_sd)))
        ref = StepReference([t_step], [[rate, 0.0]], initial=[0.0, 0.0])
        res = S.run(law, ref, float(cfg["travel_duration"]))
        est = res.estimates if res.estimates is not None else res.x
        p_c = krp * (res.r[:, 0] - est[:, 5])
        rho = S.K3 * krp
        info = step_info(res.t, res.x[:, 5], target=rate, initial=0.0, t_start=t_step)
        peak_ref, peak_p = float(np.max(np.abs(p_c))), float(np.max(np.abs(res.x[:, 0])))
        travel.append(
            {
                "K_rp": krp,
                "rho": rho,
                "pole": -rho,
                "peak_pitch_reference_deg": _deg(peak_ref),
                "peak_pitch_deg": _deg(peak_p),
                "hits_table": bool(max(peak_ref, peak_p) > safe),
                "travel_rate_overshoot_percent": 100.0 * info.overshoot,
                "travel_rate_settling_time_2pct": info.settling_time,
                "outcome": res.outcome.status,
            }
        )
        number_or_reason(
            travel[-1],
            "travel_rate_settling_time_2pct",
            info.settling_time,
            _settling_reason(res),
        )
        travel_runs[f"K_rp = {krp:g}"] = res
    report = {
        "scenario": "heli-pd",
        "dt_law": S.dt,
        "K1": S.K1,
        "K2": S.K2,
        "K3": S.K3,
        "V_s_trim": float(np.sum(S.u_trim)),
        "table_1": table,
        "elevation_pd": {"K_ep": elev.Kp, "K_ed": elev.Kd},
        "pitch_steps": steps,
        "travel_rate": travel,
        "safe_pitch_deg": float(cfg["safe_pitch_deg"]),
        "note": (
            "001 measured a stationary pitch deviation, larger at low omega0, on the real "
            "rig (friction, imbalance); eq. 9 has no pitch moment besides L1 V_d, so on the "
            "model the pitch settles to the encoder resolution, and the end-of-run errors "
            "at low omega0 are the slow (1 + omega0 t) exp(-omega0 t) tail not yet settled."
        ),
    }
    return _finish(report, "pd", outdir, plots, steps=runs, travel=travel_runs)


def lqr_design(S: HeliSetup) -> tuple[Any, np.ndarray]:
    """001 eq. 45-47: the LQR on (p, p_dot, e_dot) and the feedforward P (eq. 44).

    Returns the :class:`~rotorlab.design.LQRDesign` (K in (V_s, V_d) rows) and P.
    """
    c = S.config["lqr"]
    d = lqr(S.pe, np.diag(c["Q"]), np.diag(c["R"]))
    P = feedforward_gain(S.pe, d.K)
    return d, P


def lqr_law(S: HeliSetup, estimator: Any, measured: Sequence[str] | None = None) -> Any:
    """The LQR + P of :func:`lqr_design` fed by ``estimator`` (:meth:`HeliSetup.law`)."""
    d, P = lqr_design(S)
    ctl = S.state_feedback(S.embed(d.K, _PE_STATES), S.to_fb(P))
    return S.law(estimator, ctl, measured=measured)


def lqi_design(S: HeliSetup) -> Any:
    """001 eq. 48-52: the LQR of the plant augmented with z' = (p, e_dot) - r.

    Weights: the LQR's Q and R with the data's integrator weights appended.
    """
    c, ci = S.config["lqr"], S.config["lqi"]
    Q = np.diag([*c["Q"], *ci["Q_integral"]])
    return lqi(S.pe, Q, np.diag(c["R"]), outputs=("p", "e_dot"))


def lqi_law(S: HeliSetup, estimator: Any) -> OutputFeedback:
    """The LQI + P of :func:`lqi_design` fed by ``estimator`` (:meth:`HeliSetup.law`)."""
    d = lqi_design(S)
    _, P = lqr_design(S)
    Cs = np.eye(6)[[0, 3], :]  # tracked (p, e_dot) from the 6-state estimate
    # continuous z' = y - r (001 eq. 49) run as z+ = z + r - y: z_c = -dt z_d, Kz_d = -dt Kz
    ctl = IntegralStateFeedback(
        S.embed(d.Kx, _PE_STATES),
        S.to_fb(-S.dt * d.Kz),
        Cs,
        u_eq=S.u_trim,
        states=_STATES,
        inputs=Helicopter3DOF.inputs,
    )
    return S.law(estimator, ctl, S.to_fb(P))


def _steady(S: HeliSetup, res: SimResult) -> dict[str, float]:
    t0, t1 = S.config["lqr"]["steady_window"]
    w = _window(res, float(t0), float(t1))
    e_e = res.r[w, 1] - res.x[w, 3]
    e_p = res.r[w, 0] - res.x[w, 0]
    p, e = res.x[w, 0], res.x[w, 2]
    why = _no_window_reason(res, (float(t0), float(t1)))
    out: dict[str, Any] = {}
    number_or_reason(out, "pitch_error_deg", _deg(_mean(e_p)), why)
    number_or_reason(out, "elevation_rate_error_deg_s", _deg(_mean(e_e)), why)
    number_or_reason(out, "mean_pitch_deg", _deg(_mean(p)), why)
    number_or_reason(out, "mean_elevation_deg", _deg(_mean(e)), why)
    return out


def heli_lqr(
    S: HeliSetup | None = None, *, outdir: str | Path | None = None, plots: bool = True
) -> dict[str, Any]:
    """001 part III problem 2: LQR with feedforward, u = P r - K x, on the nonlinear plant.

    The steady-state deviation: with pitch held at p and e_dot_c = 0 the elevation rate
    settles where the lift lost to cos p is made up by the rate error, ``e_dot_c - e_dot
    = V_s* (cos e / cos p - 1) / K[V_s, e_dot]`` (eq. 9b with V_s = V_s* + K (e_dot_c -
    e_dot)), which the report compares with the simulation.
    """
    S = setup() if S is None else S
    d, P = lqr_design(S)
    res = S.run(
        lqr_law(S, S.differentiator()), S.profile().reference(), float(S.config["lqr"]["duration"])
    )
    st = _steady(S, res)
    p_m, e_m = math.radians(st["mean_pitch_deg"]), math.radians(st["mean_elevation_deg"])
    v_s = float(np.sum(S.u_trim))
    predicted = v_s * (math.cos(e_m) / math.cos(p_m) - 1.0) / float(d.K[0, 2])
    row = _summary_row(
        "heli-lqr", "LQR + P", "differentiator", res, tuple(S.config["lqr"]["steady_window"])
    )
    report = {
        "scenario": "heli-lqr",
        "dt_law": S.dt,
        "Q": list(S.config["lqr"]["Q"]),
        "R": list(S.config["lqr"]["R"]),
        "K": _clean(d.K),
        "P": _clean(P),
        "poles": _poles(d.poles),
        "steady_state": st,
        "predicted_elevation_rate_error_deg_s": _deg(predicted),
        "summary": row,
    }
    return _finish(report, "lqr", outdir, plots, runs={"LQR": res}, poles={"LQR": d.poles})


def heli_lqi(
    S: HeliSetup | None = None, *, outdir: str | Path | None = None, plots: bool = True
) -> dict[str, Any]:
    """001 part III problem 3: the LQR augmented with z_p' = p - p_c, z_e' = e_dot - e_dot_c.

    001 prints eq. 48a twice; the second integrator is on the elevation rate (eq. 48b,
    49). Compared with :func:`heli_lqr` on the same profile and noise: the steady-state
    deviation and how much of it is removed.
    """
    S = setup() if S is None else S
    d = lqi_design(S)
    T = float(S.config["lqi"]["duration"])
    window = tuple(S.config["lqr"]["steady_window"])
    ref = S.profile().reference()
    res_lqr = S.run(lqr_law(S, S.differentiator()), ref, T)
    res = S.run(lqi_law(S, S.differentiator()), ref, T)
    st_lqr, st = _steady(S, res_lqr), _steady(S, res)
    dev_lqr = abs(st_lqr["elevation_rate_error_deg_s"] or 0.0)  # None: no steady window
    dev = abs(st["elevation_rate_error_deg_s"] or math.nan)
    report = {
        "scenario": "heli-lqi",
        "dt_law": S.dt,
        "Q": [*S.config["lqr"]["Q"], *S.config["lqi"]["Q_integral"]],
        "R": list(S.config["lqr"]["R"]),
        "Kx": _clean(d.Kx),
        "Kz": _clean(d.Kz),
        "Kz_discrete_sd": _clean(-S.dt * d.Kz),
        "poles": _poles(d.poles),
        "fastest_pole": float(np.min(d.poles.real)),
        "steady_state_lqr": st_lqr,
        "steady_state_lqi": st,
        "deviation_removed_percent": None,
        "summary": _summary_row("heli-lqi", "LQI + P", "differentiator", res, window),
    }
    number_or_reason(
        report,
        "deviation_removed_percent",
        100.0 * (1.0 - dev / dev_lqr) if dev_lqr > 0 else None,
        "the LQR run has no steady-state deviation to remove (or it is not finite)",
    )
    return _finish(
        report, "lqi", outdir, plots, runs={"LQR": res_lqr, "LQI": res}, poles={"LQI": d.poles}
    )


def _observer_poles(c: Mapping[str, Any], which: str) -> np.ndarray:
    if which == "circle":
        return poles_on_arc(
            6, float(c["circle_radius"]), math.radians(float(c["circle_half_angle_deg"]))
        )
    return poles_on_arc(
        6, float(c["sector_radius"]), math.radians(float(c["sector_half_angle_deg"]))
    )


def _estimation_metrics(
    res: SimResult, t_from: float = 0.0, estimates: np.ndarray | None = None
) -> dict[str, float]:
    """RMS of the estimate errors per state (degrees, deg/s), from ``t_from`` on."""
    xhat = res.estimates if estimates is None else estimates
    if xhat is None:
        raise DimensionError("the run recorded no estimates (the law has no estimate_of).")
    w = (res.t >= t_from) & np.all(np.isfinite(res.x), axis=1)
    err = res.x[w] - xhat[w]
    return {
        f"rms_{s}_error_deg": _deg(float(np.sqrt(np.mean(err[:, i] ** 2))))
        for i, s in enumerate(_STATES)
    }


def _replay(obs: Observer, res: SimResult, index: Sequence[int], u_trim: np.ndarray) -> np.ndarray:
    """Run ``obs`` over a recorded run's measurements and applied voltages (open loop).

    Gives the estimates x̂[k|k-1] the observer would have produced on the same data, so
    two observers are compared on identical measurements and inputs.
    """
    s = obs.init()
    out = np.empty((res.t.size, obs.nstates))
    ys = res.y[:, list(index)]
    us = res.u - u_trim
    for k in range(res.t.size):
        out[k] = s.x
        s = obs.predict(s, ys[k], us[k])
    return out


def _convergence(res: SimResult, sigma: float) -> dict[str, Any]:
    """Estimate error norm at t = 0 and after 5 / sigma, sigma the slowest observer decay.

    For the linear error dynamics the norm after 5 / sigma is about e^-5 = 0.7 % of the
    start (times the eigenvector conditioning); noise and the nonlinearity leave a floor.
    """
    assert res.estimates is not None
    err = np.linalg.norm(res.x - res.estimates, axis=1)
    t5 = 5.0 / sigma
    k = int(np.searchsorted(res.t, t5))
    return {
        "initial_error_norm": float(err[0]),
        "time": float(res.t[k]),
        "error_norm_at_time": float(err[k]),
        "ratio": float(err[k] / err[0]),
        "final_error_norm": float(np.mean(err[-100:])),
    }


def heli_observer(
    S: HeliSetup | None = None, *, outdir: str | Path | None = None, plots: bool = True
) -> dict[str, Any]:
    """001 part IV problem 2: the 6-state observer from (p, e, lam) feeding LQR and LQI.

    Poles evenly on a circle of radius 20 (with the LQR) and in a 45 deg sector at radius
    28 (with the LQI), as 001 describes; the observer starts with an estimate error. The
    report compares estimated and true rates, the error convergence, the sampled-data
    approximation of the continuous design, and sweeps the radius sigma with the RMS of
    the control signal (noise amplification).
    """
    S = setup() if S is None else S
    c = S.config["observer"]
    sys = S.lin
    x0 = np.radians(np.asarray(c["initial_offset_deg"], dtype=float))
    ref = S.profile().reference()
    T = float(c["duration"])
    window = tuple(S.config["lqr"]["steady_window"])
    out: dict[str, Any] = {"scenario": "heli-observer", "dt_law": S.dt}
    runs: dict[str, SimResult] = {}
    poles_fig: dict[str, np.ndarray] = {}
    rows = []
    rep = observability(sys)
    out["observability"] = {
        "rank": rep.rank,
        "smallest_singular_value": rep.smallest_singular_value,
        "unobservable_modes": [_c(z) for z in rep.modes],
    }
    for which, make in (("circle", lqr_law), ("sector", lqi_law)):
        pol = _observer_poles(c, which)
        L = observer_gain(sys, pol)
        obs = observer_from_continuous(sys, L, S.dt)
        res = S.run(make(S, obs), ref, T, x0=x0)
        conv = _convergence(res, float(np.min(-pol.real)))
        ctl = "LQR + P" if which == "circle" else "LQI + P"
        out[which] = {
            "controller": ctl,
            "poles": _poles(pol),
            "L": L.tolist(),
            "convergence": conv,
            "estimation": _estimation_metrics(res, t_from=1.0),
        }
        rows.append(_summary_row(f"heli-observer ({which})", ctl, f"3-meas {which}", res, window))
        runs[which] = res
        poles_fig[f"observer {which}"] = pol
    d, _ = lqr_design(S)
    poles_fig["LQR"] = d.poles
    # the continuous design against its sampled implementation (once)
    K6 = np.zeros((2, 6))
    K6[:, [_STATES.index(s) for s in _PE_STATES]] = d.K
    sd = S.lin_sd
    L_sd = observer_gain(sd, _observer_poles(c, "sector"))
    out["sampled_vs_continuous"] = [
        sampled_data_error(sd, K6, L_sd, h) for h in sorted({S.dt / 4, S.dt / 2, S.dt, 2 * S.dt})
    ]
    # noise amplification sweep (LQR, sector pattern of radius sigma, first seconds of the
    # profile): RMS of the voltage deviations from trim and of their sample-to-sample
    # jitter, std(diff(v)) / sqrt(2), which is the RMS of the white part (noise) of v
    sweep = []
    Ts = float(c["sweep_duration"])
    for sigma in c["sigma_sweep"]:
        pol = poles_on_arc(6, float(sigma), math.radians(float(c["sector_half_angle_deg"])))
        obs = observer_from_continuous(sys, observer_gain(sys, pol), S.dt)
        res = S.run(lqr_law(S, obs), ref, Ts)
        dv = S.model.to_sum_difference(res.u) - np.array([np.sum(S.u_trim), 0.0])
        jit = np.std(np.diff(dv, axis=0), axis=0) / math.sqrt(2.0)
        est = _estimation_metrics(res)
        sweep.append(
            {
                "sigma": float(sigma),
                "rms_V_s": float(np.sqrt(np.mean(dv[:, 0] ** 2))),
                "rms_V_d": float(np.sqrt(np.mean(dv[:, 1] ** 2))),
                "jitter_V_s": float(jit[0]),
                "jitter_V_d": float(jit[1]),
                "rms_p_dot_error_deg_s": est["rms_p_dot_error_deg"],
                "rms_e_dot_error_deg_s": est["rms_e_dot_error_deg"],
            }
        )
    out["sigma_sweep"] = sweep
    out["summary"] = rows
    return _finish(out, "observer", outdir, plots, runs=runs, poles=poles_fig, sweep=sweep)


def heli_observer_2(
    S: HeliSetup | None = None, *, outdir: str | Path | None = None, plots: bool = True
) -> dict[str, Any]:
    """001 part IV problem 3: observers with two measurements.

    (e, p): not observable; building the observer raises :class:`NotDetectableError`,
    whose message names the unobservable direction (the report keeps the message).
    (e, lam): observable (the report gives how weakly: the smallest singular value of
    the observability matrix); the observer feeds the LQR and its estimates are compared
    with the 3-measurement observer's on the same profile, poles and noise.
    """
    S = setup() if S is None else S
    c2, c = S.config["observer2"], S.config["observer"]
    out: dict[str, Any] = {"scenario": "heli-observer-2", "dt_law": S.dt}
    try:
        build_two_measurement_observer(S, ("e", "p"), np.full(6, -1.0))
        out["e_p"] = {"refused": False}
    except NotDetectableError as exc:
        out["e_p"] = {"refused": True, "message": str(exc)}
    sys2 = S.lin.select(outputs=("e", "lam"))
    rep2 = observability(sys2)
    rep3 = observability(S.lin)
    out["e_lam"] = {
        "rank": rep2.rank,
        "smallest_singular_value": rep2.smallest_singular_value,
        "smallest_singular_value_3_measurements": rep3.smallest_singular_value,
    }
    pol = poles_on_arc(6, float(c2["radius"]), math.radians(float(c2["half_angle_deg"])))
    x0 = np.radians(np.asarray(c["initial_offset_deg"], dtype=float))
    ref = S.profile().reference()
    T = float(c2["duration"])
    window = tuple(S.config["lqr"]["steady_window"])
    results = {}
    for label, outputs in (("3 measurements", ("p", "e", "lam")), ("2 measurements", ("e", "lam"))):
        obs = build_two_measurement_observer(S, outputs, pol)
        res = S.run(lqr_law(S, obs, outputs), ref, T, x0=x0)
        results[label] = res
        out[label] = {
            "outputs": list(outputs),
            "poles": _poles(pol),
            "estimation": _estimation_metrics(res, t_from=1.0),
            "outcome": res.outcome.status,
            "outcome_reason": res.outcome.reason,
            "summary": _summary_row(f"heli-observer-2 ({label})", "LQR + P", label, res, window),
        }
    # both observers on the same data (the 3-measurement closed loop), open loop
    base = results["3 measurements"]
    obs2 = build_two_measurement_observer(S, ("e", "lam"), pol)
    e3 = out["3 measurements"]["estimation"]
    e2 = _estimation_metrics(base, 1.0, _replay(obs2, base, [1, 2], S.u_trim))
    out["same_data"] = {"3 measurements": e3, "2 measurements": e2}
    out["margin"] = {k.replace("rms_", "").replace("_error_deg", ""): e2[k] / e3[k] for k in e2}
    return _finish(
        out,
        "observer2",
        outdir,
        plots,
        runs=results,
        poles={"observer (e, lam)": pol},
        measured={label: tuple(out[label]["outputs"]) for label in results},
    )


def build_two_measurement_observer(
    S: HeliSetup, outputs: Sequence[str], poles: ArrayLike
) -> Observer:
    """The observer from the named encoder outputs, refusing unobservable choices.

    Raises
    ------
    NotDetectableError
        When (C, A) with these outputs has unobservable modes; the message names the
        eigenvalue, the states of its PBH eigenvector and the unobservable subspace.
    """
    sys = S.lin.select(outputs=tuple(outputs))
    dirs = unobservable_directions(sys)
    if dirs:
        parts = [
            f"the mode s = {d['eigenvalue'].real:g} moves {d['eigenvector_states']} "
            f"(unobservable subspace span{tuple(d['unobservable_subspace'])})"
            for d in dirs
        ]
        rank = observability(sys).rank
        raise NotDetectableError(
            f"cannot build an observer from {tuple(outputs)}: (C, A) is not observable "
            f"(observability rank {rank} of 6): " + "; ".join(parts) + ". No gain L moves "
            "these eigenvalues of A - L C. Measure a state in that direction, e.g. the "
            "travel angle lam (001 section 5.3 uses (e, lam))."
        )
    return observer_from_continuous(sys, observer_gain(sys, poles), S.dt)


# ============================================================================ all
def heli_all(
    S: HeliSetup | None = None, *, outdir: str | Path | None = None, plots: bool = True
) -> dict[str, Any]:
    """The five scenarios in sequence and one summary table (see :func:`format_report`)."""
    S = setup() if S is None else S
    reports = {}
    times = {}
    for name, fn in (
        ("heli-pd", heli_pd),
        ("heli-lqr", heli_lqr),
        ("heli-lqi", heli_lqi),
        ("heli-observer", heli_observer),
        ("heli-observer-2", heli_observer_2),
    ):
        t0 = time.perf_counter()
        reports[name] = fn(S, outdir=None if outdir is None else Path(outdir) / name, plots=plots)
        times[name] = time.perf_counter() - t0
    rows = [reports["heli-lqr"]["summary"], reports["heli-lqi"]["summary"]]
    rows.extend(reports["heli-observer"]["summary"])
    rows.extend(
        reports["heli-observer-2"][k]["summary"] for k in ("3 measurements", "2 measurements")
    )
    report = {
        "scenario": "heli-all",
        "dt_law": S.dt,
        "summary": rows,
        "reports": reports,
        "run_seconds": times,
    }
    report = jsonable(report)
    if outdir is not None:
        out = Path(outdir)
        out.mkdir(parents=True, exist_ok=True)
        _write_reports(report, out)
    return report


# ============================================================================ campaigns, C
def flagship(S: HeliSetup, name: str) -> tuple[OutputFeedback, Any, float, np.ndarray]:
    """(law, reference, duration in s, x0) of the main closed loop of scenario ``name``.

    heli-pd: the PD pitch law of the first ``pd.pitch_steps`` entry on its step;
    heli-lqr / heli-lqi: LQR / LQI + P with the differentiated encoders on the profile;
    heli-all: heli-lqi's; heli-observer: LQR + P with the 6-state observer (circle poles)
    from an initial offset; heli-observer-2: LQR + P with the observer from (e, lam).
    """
    prof = S.profile().reference()
    zero = np.zeros(6)
    if name == "heli-pd":
        cfg = S.config["pd"]
        amp_deg, frac = cfg["pitch_steps"][0]
        amp = math.radians(float(amp_deg))
        ref = StepReference([float(cfg["step_time"])], [[amp, 0.0]], initial=[0.0, 0.0])
        return _pd_law(S, float(frac) * math.pi), ref, float(cfg["step_duration"]), zero
    if name == "heli-lqr":
        return lqr_law(S, S.differentiator()), prof, float(S.config["lqr"]["duration"]), zero
    if name in ("heli-lqi", "heli-all"):
        return lqi_law(S, S.differentiator()), prof, float(S.config["lqi"]["duration"]), zero
    c = S.config["observer"]
    x0 = np.radians(np.asarray(c["initial_offset_deg"], dtype=float))
    if name == "heli-observer":
        obs = observer_from_continuous(
            S.lin, observer_gain(S.lin, _observer_poles(c, "circle")), S.dt
        )
        return lqr_law(S, obs), prof, float(c["duration"]), x0
    if name == "heli-observer-2":
        c2 = S.config["observer2"]
        pol = poles_on_arc(6, float(c2["radius"]), math.radians(float(c2["half_angle_deg"])))
        obs = build_two_measurement_observer(S, ("e", "lam"), pol)
        return lqr_law(S, obs, ("e", "lam")), prof, float(c2["duration"]), x0
    raise InvalidOptionError(f"no helicopter scenario named {name!r}.")


def _metrics(S: HeliSetup, name: str, res: SimResult) -> dict[str, float]:
    """The numeric entries of the heli-all summary row of a run."""
    row = _summary_row(name, "", "", res, tuple(S.config["lqr"]["steady_window"]))
    return {k: float(v) for k, v in row.items() if isinstance(v, float)}


def campaign_scenario(name: str, seed: int = 0, dt: float | None = None) -> Any:
    """The flagship closed loop of ``name`` as a :class:`rotorlab.campaign.Scenario`
    (module-level, picklable through functools.partial, for Dask workers)."""
    from rotorlab.campaign import Scenario as CampaignScenario

    S = setup(dt=dt)
    law, ref, T, _ = flagship(S, name)
    return CampaignScenario(
        model=S.model,
        law=law,
        t_final=T,
        dt_law=S.dt,
        metrics=partial(_metrics, S, name),
        integrator=RK4(dt=S.dt),
        sensors=S.sensor(),
        reference=ref,
        stop=StateBounds(lower={"p": -_PITCH_LIMIT}, upper={"p": _PITCH_LIMIT}),
    )


def _fly(S: HeliSetup, name: str, law: Any) -> dict[str, float]:
    _, ref, T, x0 = flagship(S, name)
    return _metrics(S, name, S.run(law, ref, T, x0=x0))


# ============================================================================ text
def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


def format_report(report: Mapping[str, Any]) -> str:
    """Plain-text rendering of a scenario report (tables for the lists of rows)."""
    lines = [f"== {report.get('scenario', 'report')} =="]

    def table(rows: Sequence[Mapping[str, Any]], indent: str) -> None:
        keys = list(rows[0].keys())
        cells = [[_fmt(r.get(k)) for k in keys] for r in rows]
        widths = [max(len(k), *(len(c[i]) for c in cells)) for i, k in enumerate(keys)]
        lines.append(indent + "  ".join(k.ljust(w) for k, w in zip(keys, widths, strict=True)))
        for c in cells:
            lines.append(indent + "  ".join(x.ljust(w) for x, w in zip(c, widths, strict=True)))

    def walk(obj: Mapping[str, Any], indent: str) -> None:
        for k, v in obj.items():
            if k in ("reports", "figures", "files"):
                continue
            if isinstance(v, Mapping):
                lines.append(f"{indent}{k}:")
                walk(v, indent + "  ")
            elif isinstance(v, list) and v and all(isinstance(r, Mapping) for r in v):
                lines.append(f"{indent}{k}:")
                table(v, indent + "  ")
            else:
                lines.append(f"{indent}{k}: {_fmt(v)}")

    if report.get("scenario") == "heli-all":
        table(report["summary"], "")
        for r in report["reports"].values():
            lines.append("")
            lines.append(format_report(r))
        return "\n".join(lines)
    walk(report, "")
    return "\n".join(lines)


# ============================================================================ registry
@dataclass(eq=False)
class HeliScenario:
    """One helicopter scenario for :mod:`rotorlab.scenarios.registry` (``rotorlab run``).

    (Not frozen: the registry's Scenario protocol declares plain, settable attributes.)

    ``run(seed=..., out=..., plots=..., progress=..., dt_law=...)`` reads the data,
    sets the encoder-noise seed to ``seed``, builds :func:`setup` and calls the scenario
    function; the report is JSON-serializable and files are written only under ``out``.
    """

    name: str
    description: str
    fn: Callable[..., dict[str, Any]]
    #: The data's run lengths this scenario flies ("section.key" in heli.toml): a
    #: ``dt_law`` must divide each (:func:`~rotorlab.scenarios.registry.law_period_dividing`).
    durations: tuple[str, ...] = ()

    @property
    def options(self) -> tuple[ScenarioOption, ...]:
        """``dt_law``, checked against :attr:`durations` before any design."""
        return (
            ScenarioOption(
                "dt_law",
                None,
                "law period in s (the continuous designs run as discrete laws at this rate); "
                "default: the data's run.dt_law, 0.002 s",
                check=law_period_dividing(partial(_durations, self.durations)),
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
        """Run the scenario (see the class docstring)."""
        opts = check_options(self, options)
        seed, out, plots, progress = check_run(seed=seed, out=out, plots=plots, progress=progress)
        cfg = load_config()
        cfg["encoders"] = {**cfg["encoders"], "seed": int(seed)}
        dt = None if opts["dt_law"] is None else float(opts["dt_law"])
        S = setup(cfg, dt=dt)
        if progress is not None:
            progress(f"{self.name}: running on the nonlinear helicopter at dt = {S.dt:g} s")
        report = self.fn(S, outdir=out, plots=plots)
        if progress is not None:
            progress(f"{self.name}: done")
        return report

    def text(self, report: Mapping[str, Any]) -> str:
        """The helicopter text report (:func:`format_report`)."""
        return format_report(report)

    def campaign(self, **options: Any) -> CampaignPlan:
        """Monte Carlo of the flagship loop (:func:`flagship`): the ``[campaign]`` table of
        heli.toml spreads the model's sourced parameters, and each run has its own
        encoder noise."""
        from rotorlab.campaign import ParameterSpread

        opts = check_options(self, options)
        dt = None if opts["dt_law"] is None else float(opts["dt_law"])
        S = setup(dt=dt)
        cc = S.config["campaign"]
        x0 = flagship(S, self.name)[3]
        spread = ParameterSpread.of_model(
            S.model,
            list(cc["parameters"]),
            float(cc["spread_pct"]),
            x0=x0.tolist(),
            u0=S.u_trim.tolist(),
        )
        return CampaignPlan(
            scenario_fn=partial(campaign_scenario, self.name, 0, dt),
            distribution=spread,
            campaign_id=f"{self.name}-dt{S.dt:g}-spread{spread.spread_pct:g}",
            varies=(
                f"{', '.join(cc['parameters'])} within ±{spread.spread_pct:g} %, "
                "encoder noise per run"
            ),
        )

    def flight_law(self, *, seed: int = 0, **options: Any) -> FlightLaw:
        """The flagship law (:func:`flagship`) and its recorded run with encoder seed ``seed``."""
        opts = check_options(self, options)
        seed = check_seed(seed)
        cfg = load_config()
        cfg["encoders"] = {**cfg["encoders"], "seed": int(seed)}
        S = setup(cfg, dt=None if opts["dt_law"] is None else float(opts["dt_law"]))
        law, ref, T, x0 = flagship(S, self.name)
        res = S.run(law, ref, T, x0=x0)
        return FlightLaw(
            law=law,
            name=self.name.replace("-", "_"),
            y=np.asarray(res.y),
            r=np.asarray(res.r),
            report=_metrics(S, self.name, res),
            fly=partial(_fly, S, self.name),
        )


def _durations(keys: tuple[str, ...]) -> dict[str, float]:
    """The run lengths ``keys`` ("section.key") of heli.toml, in s."""
    cfg = load_config()
    return {k: float(cfg[k.split(".")[0]][k.split(".")[1]]) for k in keys}


_PD_RUNS = ("pd.step_duration", "pd.travel_duration")
_OBSERVER_RUNS = ("observer.duration", "observer.sweep_duration")
for _name, _fn, _desc, _runs in (
    (
        "heli-pd",
        heli_pd,
        "001 part II: PD pitch (table 1) and P travel rate on the helicopter",
        _PD_RUNS,
    ),
    (
        "heli-lqr",
        heli_lqr,
        "001 part III: LQR with feedforward u = P r - K x (eq. 36-47)",
        ("lqr.duration",),
    ),
    (
        "heli-lqi",
        heli_lqi,
        "001 part III: LQR with integral action (eq. 48-52)",
        ("lqi.duration",),
    ),
    (
        "heli-observer",
        heli_observer,
        "001 part IV: 6-state observer from (p, e, lam)",
        _OBSERVER_RUNS,
    ),
    (
        "heli-observer-2",
        heli_observer_2,
        "001 part IV: observers from (e, lam); (e, p) refused",
        ("observer2.duration",),
    ),
    (
        "heli-all",
        heli_all,
        "the five helicopter scenarios of 001 and one summary table",
        (*_PD_RUNS, "lqr.duration", "lqi.duration", *_OBSERVER_RUNS, "observer2.duration"),
    ),
):
    register(HeliScenario(_name, _desc, _fn, _runs))
