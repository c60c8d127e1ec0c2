"""The EAGLE mission of reference 000 (section X): ``eagle-mission``.

A scripted pilot (:class:`~rotorlab.sim.PilotScript`: RC mode switch, arm switch,
sticks, 50 Hz frames with an outage) flies :class:`~rotorlab.laws.FlightStack`, the
flight-mode machine (:class:`~rotorlab.laws.FlightModeMachine`) driving eagle-hover's
auto-pilot (:class:`~rotorlab.laws.Autopilot`: median, tilt correction, fusion filter
with the χ² gate, navigation LQI, attitude loop), on the nonlinear
:class:`~rotorlab.models.EagleWithIMU` standing on a floor
(:class:`~rotorlab.sim.GroundContact`). The script (``data/eagle_mission.toml``):

    arm (the switch cycled: off, then on) in TAKEOFF → climb to 1 m → LOITER →
    ALTITUDE_HOLD → LOITER → TRACKING a 1 m square (x, y, z, ψ) → LOITER →
    camera dropout 3 s (→ ALTITUDE_HOLD, drift reported; back to LOITER) →
    ALTITUDE_HOLD → RC loss (→ failsafe LOITER, → LAND after the delay) →
    touchdown → disarmed.

Setup is eagle-hover's (:func:`rotorlab.scenarios.eagle_hover.setup`: trim, hover log,
noise covariances, design) with this file's tables overriding the hover data's (a
shorter hover log). The camera's dropout is a :class:`~rotorlab.sim.SensorOutage`.

The report: the mode timeline and every event with its time; a checklist of the
scripted events (expected → observed at t, from the script's times and the machine's
documented timeouts); the bumpless-transfer check (largest motor-command jump at a mode
switch against the largest step-to-step change otherwise, arming and disarm excluded:
they start and stop the motors); tracking RMS on the square, loiter RMS, altitude RMS;
the touchdown time.

The floor: :class:`~rotorlab.models.EagleOnFloor` (its accelerometer reads the floor's
reaction; the plain model's would read free fall on the floor) with the contact force
applied as a disturbance; the flight stack withholds the thrust model ``a1`` from the
filter while on the ground (:mod:`rotorlab.laws.flight_stack`). Without both, the
filter's bias states learn the floor's support during the spin-up and the altitude
estimate leaves the truth after take-off (measured while building this scenario: the
vehicle climbed to 2.3 m in altitude hold at 1.2 m). The run starts disarmed on the
landing gear (the arm switch off in the first frames, on at 0.1 s, when the camera has
delivered: take-off needs it) and ends a few seconds after the touchdown. No Monte Carlo (the
loop is NumPy only) and no C emitter for the stack yet
(:meth:`EagleMissionScenario.campaign`, :meth:`EagleMissionScenario.flight_law`).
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

from rotorlab.errors import CapabilityError, ParameterError
from rotorlab.laws import (
    FLIGHT_RECORD,
    FlightEventCode,
    FlightMode,
    FlightModeConfig,
    FlightModeMachine,
    FlightStack,
)
from rotorlab.laws.flight_modes import FS_CAMERA, HOLD_X
from rotorlab.laws.flight_stack import RECORD_EVENTS
from rotorlab.models import EagleOnFloor
from rotorlab.report import format_report, jsonable, write_report
from rotorlab.rotation import to_euler
from rotorlab.scenarios import eagle_hover
from rotorlab.scenarios.eagle_hover import HoverSetup
from rotorlab.scenarios.registry import check_options, check_run, check_seed, register
from rotorlab.sim import (
    RK4,
    GroundContact,
    KeyframeProfile,
    PilotScript,
    SensorOutage,
    SimResult,
    TiltLimit,
    simulate,
)

__all__ = [
    "DATA_FILE",
    "EagleMissionScenario",
    "MissionSetup",
    "checklist",
    "load_config",
    "mission_metrics",
    "mission_text",
    "setup",
]

DATA_FILE = Path(__file__).parent / "data" / "eagle_mission.toml"
_TABLES = ("log", "mission", "ground", "flight_modes", "pilot", "path", "goals")
#: How late (s) after its scripted cause an event may be observed: one RC frame (20 ms)
#: plus a law step of rounding.
_LATENCY_S = 0.03


def load_config(path: str | Path | None = None) -> dict[str, Any]:
    """eagle-hover's data with the mission's tables (default :data:`DATA_FILE`) on top."""
    p = Path(path or DATA_FILE)
    try:
        mission = tomllib.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ParameterError(f"cannot read {str(p)!r}: {exc.strerror}.") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{p}: not valid TOML: {exc}.") from None
    missing = [t for t in _TABLES if t not in mission]
    if missing:
        raise ParameterError(f"{p}: missing table(s) {missing}; the mission needs {_TABLES}.")
    return {**eagle_hover.load_config(), **mission}


def square_path(cfg: Mapping[str, Any]) -> KeyframeProfile:
    """The ``[path]`` square as ramps between its corners (x, y, z [m], ψ [deg → rad])."""
    p = cfg["path"]
    corners = np.asarray(p["corners"], dtype=float)
    if corners.ndim != 2 or corners.shape[1] != 4 or corners.shape[0] < 2:
        raise ParameterError(
            f"[path].corners must be at least two rows of (x, y, z, psi_deg), got {p['corners']!r}."
        )
    t0, leg = float(p["start"]), float(p["leg_s"])
    if not (t0 > 0 and leg > 0):
        raise ParameterError(f"[path].start and leg_s must be positive, got {t0!r}, {leg!r}.")
    frames = []
    for c in range(4):
        rows = [(0.0, float(corners[0, c]), "step"), (t0, float(corners[0, c]), "ramp")]
        rows += [(t0 + i * leg, float(corners[i, c]), "ramp") for i in range(1, len(corners))]
        frames.append(tuple(rows))
    scale = (1.0, 1.0, 1.0, math.pi / 180.0)
    return KeyframeProfile(("x_ref", "y_ref", "z_ref", "psi_ref"), tuple(frames), scale)


def path_end(cfg: Mapping[str, Any]) -> float:
    """s; when the square's last leg ends."""
    p = cfg["path"]
    return float(p["start"]) + float(p["leg_s"]) * (len(p["corners"]) - 1)


def pilot_script(cfg: Mapping[str, Any], dt: float, hover_throttle: float) -> PilotScript:
    """The ``[pilot]`` script as a :class:`~rotorlab.sim.PilotScript` (neutral sticks:
    level, no yaw rate, the trimmed throttle)."""
    p = cfg["pilot"]
    return PilotScript(
        square_path(cfg),
        switch=[tuple(r) for r in p["switch"]],
        arm=[tuple(r) for r in p["arm"]],
        dt_law=dt,
        rc_period_s=float(p["rc_period_s"]),
        rc_loss=[tuple(w) for w in p["rc_loss"]],
        sticks=(0.0, 0.0, 0.0, hover_throttle),
        battery_v=float(p["battery_v"]),
        positions=len(cfg["flight_modes"]["switch_modes"]),
    )


@dataclass(frozen=True, eq=False)
class MissionSetup:
    """eagle-hover's designed loop (``hover``) and the mission's parts.

    Attributes
    ----------
    hover : HoverSetup
    modes : FlightModeConfig
    pilot : PilotScript
    """

    hover: HoverSetup
    modes: FlightModeConfig
    pilot: PilotScript

    @property
    def config(self) -> dict[str, Any]:
        """The merged scenario data."""
        return self.hover.config

    @property
    def dt(self) -> float:
        """Law period [s]."""
        return self.hover.dt

    def start(self) -> np.ndarray:
        """m; the start position (on the floor)."""
        return np.asarray(self.config["mission"]["start"], dtype=float)

    def x0(self) -> np.ndarray:
        """At rest, level, on the floor at ``[mission].start``; the rotors at the hover
        trim's speed, spinning down while disarmed (the motors are off until arming)."""
        x = np.array(self.hover.trim.x, dtype=float)
        x[0:3] = self.start()
        x[3:6] = 0.0
        return x

    def law(self) -> FlightStack:
        """The flight stack: the mode machine on eagle-hover's median + gate auto-pilot,
        its filter's prior at the start position."""
        ap = self.hover.law("median_gate")
        x0 = np.zeros(ap.navigation.nstates)
        x0[0:3] = self.start()
        return FlightStack(
            dataclasses.replace(ap, nav_x0=x0),
            FlightModeMachine(self.modes),
            u_off=np.zeros(4),
        )

    def sensors(self) -> list[Any]:
        """eagle-hover's sensors, the camera silent in ``[mission].camera_dropout``."""
        sensors = self.hover.sensors()
        windows = [tuple(w) for w in self.config["mission"]["camera_dropout"]]
        sensors[0] = SensorOutage(sensors[0], windows)
        return sensors

    def ground(self) -> GroundContact:
        """The floor at z = 0, the reference point resting ``gear_height_m`` above it."""
        g = self.config["ground"]
        return GroundContact(
            self.hover.model.params.m,
            natural_frequency=float(g["natural_frequency"]),
            damping_ratio=float(g["damping_ratio"]),
            friction_rate=float(g["friction_rate"]),
            floor_z=float(g["gear_height_m"]),
            dt_max=self.dt,
        )

    def model(self) -> EagleOnFloor:
        """eagle-hover's plant on the floor (its accelerometer reads the floor's reaction)."""
        return EagleOnFloor(self.ground(), self.hover.model.params)

    def run(self, law: Any | None = None, *, duration: float | None = None) -> SimResult:
        """Fly the script (NumPy loop)."""
        m = self.config["mission"]
        return simulate(
            self.model(),
            self.law() if law is None else law,
            x0=self.x0(),
            t_final=float(m["duration"]) if duration is None else float(duration),
            dt_law=self.dt,
            integrator=RK4(dt=self.dt),
            u0=np.zeros(4),
            sensors=self.sensors(),
            disturbances=[self.ground()],
            reference=self.pilot,
            stop=TiltLimit(60.0, angles=("q0", "q1", "q2", "q3")),
            rng=np.random.default_rng(int(m["seed"])),
            fast=False,
        )


def _check_mission(cfg: Mapping[str, Any], modes: FlightModeConfig) -> None:
    m = cfg["mission"]
    duration = float(m["duration"])
    if not (math.isfinite(duration) and duration > 0):
        raise ParameterError(f"[mission].duration must be positive, got {m['duration']!r}.")
    end = path_end(cfg)
    if end > duration:
        raise ParameterError(
            f"the square ends at {end:g} s, after [mission].duration = {duration:g} s."
        )
    start = np.asarray(m["start"], dtype=float)
    if start.shape != (3,) or not start[2] < modes.touchdown_altitude_m:
        raise ParameterError(
            f"[mission].start must be (x, y, z) on the floor (z below "
            f"touchdown_altitude_m = {modes.touchdown_altitude_m:g} m), got {m['start']!r}."
        )
    for w in m["camera_dropout"]:
        if len(w) != 2 or not 0.0 <= float(w[0]) < float(w[1]) <= duration:
            raise ParameterError(
                f"[mission].camera_dropout window {w!r} must lie inside [0, {duration:g}] s."
            )


def setup(config: Mapping[str, Any] | None = None) -> MissionSetup:
    """eagle-hover's setup (trim, hover log, covariances, design) and the mission parts."""
    cfg = dict(load_config() if config is None else config)
    modes = FlightModeConfig.from_table(cfg["flight_modes"], source="[flight_modes]")
    dt = float(cfg["run"]["dt_law"])
    # the script is checked before the slow part (hover log), then built with the trim
    pilot_script(cfg, dt, 0.0)
    _check_mission(cfg, modes)
    S = eagle_hover.setup(cfg)
    return MissionSetup(S, modes, pilot_script(cfg, dt, S.throttle0))


# ============================================================================ records
@dataclass(frozen=True, eq=False)
class MissionRecord:
    """The flight stack's record of a run, per law step j (rows 0 .. K-2).

    ``t`` (s), ``mode`` (int, :class:`~rotorlab.laws.FlightMode`), ``held`` and
    ``failsafes`` (bits), ``mode_changed`` (bool), ``setpoint`` (K-1, 4), ``drift``
    (m), ``events`` (list of (t, code, value)), ``truncated`` (steps with more events
    than the record keeps), ``x`` (K-1, n) the true state and ``u`` (K-1, 4) the command
    at the same steps, ``r`` the pilot signals.
    """

    t: np.ndarray
    mode: np.ndarray
    held: np.ndarray
    failsafes: np.ndarray
    mode_changed: np.ndarray
    setpoint: np.ndarray
    drift: np.ndarray
    events: list[tuple[float, int, float]]
    truncated: int
    x: np.ndarray
    u: np.ndarray
    r: np.ndarray


def mission_record(res: SimResult) -> MissionRecord:
    """Read the stack's record (:data:`~rotorlab.laws.FLIGHT_RECORD`) out of a run: the
    estimate at step j+1 carries the output of step j."""
    names = tuple(res.estimate_names)
    i0 = names.index(FLIGHT_RECORD[0])
    est = np.asarray(res.estimates)[1:, i0 : i0 + len(FLIGHT_RECORD)]
    col = {n: est[:, i] for i, n in enumerate(FLIGHT_RECORD)}
    n = est.shape[0]
    events: list[tuple[float, int, float]] = []
    truncated = 0
    for j in np.flatnonzero(col["events"] > 0):
        ne = int(col["events"][j])
        truncated += ne > RECORD_EVENTS
        for e in range(1, min(ne, RECORD_EVENTS) + 1):
            code = int(col[f"ev{e}_code"][j])
            events.append((float(col["t_step"][j]), code, float(col[f"ev{e}_value"][j])))
    return MissionRecord(
        t=col["t_step"],
        mode=col["mode"].astype(int),
        held=col["held"].astype(int),
        failsafes=col["failsafes"].astype(int),
        mode_changed=col["mode_changed"] > 0.5,
        setpoint=np.stack([col["sp_x"], col["sp_y"], col["sp_z"], col["sp_psi"]], axis=1),
        drift=col["drift_m"],
        events=events,
        truncated=truncated,
        x=np.asarray(res.x)[:n],
        u=np.asarray(res.u)[:n],
        r=np.asarray(res.r)[:n],
    )


def _event_name(code: int, value: float) -> str:
    """``"MODE_CHANGED LOITER"`` for the events whose value is a mode, else the name."""
    name = FlightEventCode(code).name
    if code in (FlightEventCode.MODE_CHANGED, FlightEventCode.ARMED, FlightEventCode.MODE_REFUSED):
        name += f" {FlightMode(round(value)).name}"
    return name


def expected_events(S: MissionSetup) -> list[dict[str, Any]]:
    """The events the script must cause, each with its window [t_min, t_max] (s): from
    the script's times and the machine's documented rules and timeouts."""
    cfg, c = S.config, S.modes
    pilot = S.pilot
    modes = c.switch_modes
    lat = _LATENCY_S
    duration = float(cfg["mission"]["duration"])
    MC, M = FlightEventCode.MODE_CHANGED, FlightMode
    out: list[dict[str, Any]] = []

    def add(what: str, code: FlightEventCode, lo: float, hi: float, value: Any = None) -> None:
        out.append({"expected": what, "code": int(code), "value": value, "t_min": lo, "t_max": hi})

    arm_on = next(t for t, on in pilot.arm if on)
    first_move = pilot.switch[1][0] if len(pilot.switch) > 1 else duration
    add("armed into take-off", FlightEventCode.ARMED, arm_on, arm_on + lat, int(M.TAKEOFF))
    add("take-off complete", FlightEventCode.TAKEOFF_COMPLETE, arm_on, first_move)
    add("loiter after take-off", MC, arm_on, first_move, int(M.LOITER))
    cam = [tuple(map(float, w)) for w in cfg["mission"]["camera_dropout"]]
    rcl = list(pilot.rc_loss)

    def pilot_mode(t: float) -> M:
        pos = [p for tk, p in pilot.switch if tk <= t][-1]
        return modes[pos]

    for t, pos in pilot.switch[1:]:
        if not pilot.link_up(t):  # a move during the RC loss is not seen
            continue
        add(f"switch to {modes[pos].name.lower()}", MC, t, t + lat, int(modes[pos]))
    cam_dt = float(cfg["rates"]["camera_dt"])
    for a, b in cam:
        # the timeout runs from the last sample before the outage (up to a period earlier)
        lo = a + c.camera_timeout_s
        add("camera loss", FlightEventCode.CAMERA_LOSS, lo - cam_dt, lo + lat)
        if pilot_mode(lo) in (M.LOITER, M.TRACKING):
            add("camera loss: altitude hold", MC, lo - cam_dt, lo + lat, int(M.ALTITUDE_HOLD))
            add("camera back: the pilot's mode", MC, b, b + lat, int(pilot_mode(b)))
        add("camera regained", FlightEventCode.CAMERA_REGAINED, b, b + lat)
    rc_dt = pilot.rc_period_s
    for a, _b in rcl:
        lo = a + c.rc_timeout_s
        add("RC loss", FlightEventCode.RC_LOSS, lo - rc_dt, lo + lat)
        if pilot_mode(lo) != M.LOITER:
            add("RC loss: failsafe loiter", MC, lo - rc_dt, lo + lat, int(M.LOITER))
        land = lo + c.rc_land_delay_s
        lo_land = land - rc_dt
        add("RC loss: land after the delay", FlightEventCode.RC_LOSS_LAND, lo_land, land + lat)
        add("landing", MC, lo_land, land + lat, int(M.LAND))
        add("touchdown", FlightEventCode.TOUCHDOWN, land, duration)
        add("disarmed at touchdown", FlightEventCode.DISARMED, land, duration, 1)
    return sorted(out, key=lambda e: e["t_min"])


#: Events that the script must not cause.
_UNEXPECTED = {
    FlightEventCode.ARM_REFUSED,
    FlightEventCode.MODE_REFUSED,
    FlightEventCode.GEOFENCE_BREACH,
    FlightEventCode.GEOFENCE_LAND,
    FlightEventCode.BATTERY_LOW,
    FlightEventCode.BATTERY_LAND,
    FlightEventCode.POSITION_LOSS_LAND,
}


def checklist(S: MissionSetup, rec: MissionRecord) -> dict[str, Any]:
    """Expected event → observed at t (the first matching event in its window)."""
    items = []
    for e in expected_events(S):
        hit = next(
            (
                (t, v)
                for t, code, v in rec.events
                if code == e["code"]
                and e["t_min"] - 1e-9 <= t <= e["t_max"] + 1e-9
                and (e["value"] is None or round(v) == e["value"])
            ),
            None,
        )
        items.append(
            {
                "expected": e["expected"],
                "event": FlightEventCode(e["code"]).name
                if e["value"] is None
                else _event_name(e["code"], e["value"]),
                "window_s": [e["t_min"], e["t_max"]],
                "observed_t_s": None if hit is None else hit[0],
                "handled": hit is not None,
            }
        )
    unexpected = [
        {"t_s": t, "event": _event_name(code, v), "value": v}
        for t, code, v in rec.events
        if code in _UNEXPECTED
    ]
    return {
        "items": items,
        "handled": sum(i["handled"] for i in items),
        "expected": len(items),
        "unexpected": unexpected,
        "all_handled": all(i["handled"] for i in items) and not unexpected and not rec.truncated,
    }


def _rms(a: np.ndarray) -> float | None:
    return float(np.sqrt(np.mean(a**2))) if a.size else None


def _settled(rec: MissionRecord, settle: float) -> np.ndarray:
    """Steps at least ``settle`` s after the last mode or held-axes change."""
    last = -np.inf
    out = np.zeros(rec.t.size, dtype=bool)
    for j in range(rec.t.size):
        if rec.mode_changed[j]:
            last = rec.t[j]
        out[j] = rec.t[j] - last >= settle
    return out


def mission_metrics(S: MissionSetup, res: SimResult) -> dict[str, Any]:
    """The mission's numbers (module docstring), SI units."""
    rec = mission_record(res)
    M = FlightMode
    mode, t, x = rec.mode, rec.t, rec.x
    settled = _settled(rec, 1.0)
    cam_ok = (rec.failsafes & FS_CAMERA) == 0
    # tracking: 3-D error to the square's reference, and the heading error
    trk = mode == M.TRACKING
    e3 = x[trk, 0:3] - rec.r[trk, 0:3]
    psi = np.array([to_euler(q)[2] for q in x[trk, 6:10]]) if trk.any() else np.zeros(0)
    epsi = (psi - rec.r[trk, 3] + np.pi) % (2 * np.pi) - np.pi
    loiter = (mode == M.LOITER) & ((rec.held & HOLD_X) > 0) & cam_ok & settled
    exy = x[loiter, 0:2] - rec.setpoint[loiter, 0:2]
    held_z = np.isin(mode, [M.ALTITUDE_HOLD, M.LOITER, M.TRACKING]) & settled
    ez = x[held_z, 2] - rec.setpoint[held_z, 2]
    ez_loiter = x[loiter, 2] - rec.setpoint[loiter, 2]
    # loiter segments (settled, camera fresh): start, end, horizontal RMS
    segments = []
    edges = np.flatnonzero(np.diff(np.concatenate([[0], loiter.astype(int), [0]])))
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        e = np.linalg.norm(x[a:b, 0:2] - rec.setpoint[a:b, 0:2], axis=1)
        segments.append({"t_s": [float(t[a]), float(t[b - 1])], "rms_m": _rms(e)})
    # bumpless transfer: motor-command jumps
    du = np.max(np.abs(np.diff(rec.u, axis=0)), axis=1)  # du[j-1] = |u[j] - u[j-1]|
    armed = mode != M.DISARMED
    prev_armed = np.concatenate([[False], armed[:-1]])
    switch = rec.mode_changed & armed & prev_armed
    switch[0] = False
    sw_idx = np.flatnonzero(switch)
    other = armed & prev_armed & ~switch
    other[0] = False
    jumps = [
        {
            "t_s": float(t[j]),
            "mode": M(mode[j]).name,
            "jump_v": float(du[j - 1]),
            "releases_axes": bool(rec.held[j - 1] & ~rec.held[j]),
        }
        for j in sw_idx
    ]
    held_only = [j["jump_v"] for j in jumps if not j["releases_axes"]]
    # camera dropout: reported drift and the true displacement
    drift = []
    for a, b in (tuple(map(float, w)) for w in S.config["mission"]["camera_dropout"]):
        ia, ib = np.searchsorted(t, a), min(np.searchsorted(t, b), t.size - 1)
        reg = [v for tt, code, v in rec.events if code == FlightEventCode.CAMERA_REGAINED]
        drift.append(
            {
                "window_s": [a, b],
                "reported_drift_sigma_m": reg[0] if reg else None,
                "max_reported_drift_m": float(np.max(rec.drift[ia : ib + 1])),
                "true_displacement_m": float(np.linalg.norm(x[ib, 0:2] - x[ia, 0:2])),
            }
        )
    touch = [tt for tt, code, _ in rec.events if code == FlightEventCode.TOUCHDOWN]
    timeline = []
    for tt, code, v in rec.events:
        timeline.append({"t_s": tt, "event": _event_name(code, v), "value": v})
    return {
        "outcome": res.outcome.status,
        "timeline": timeline,
        "checklist": checklist(S, rec),
        "tracking": {
            "rms_m": _rms(np.linalg.norm(e3, axis=1)) if e3.size else None,
            "max_m": float(np.max(np.linalg.norm(e3, axis=1))) if e3.size else None,
            "rms_xyz_m": [_rms(e3[:, i]) for i in range(3)] if e3.size else None,
            "yaw_rms_deg": math.degrees(_rms(epsi) or 0.0) if epsi.size else None,
            "seconds": float(trk.sum() * S.dt),
        },
        "loiter": {
            "rms_m": _rms(np.linalg.norm(exy, axis=1)) if exy.size else None,
            "altitude_rms_m": _rms(ez_loiter),
            "seconds": float(loiter.sum() * S.dt),
            "segments": segments,
        },
        "altitude": {
            "rms_m": _rms(ez),
            "seconds": float(held_z.sum() * S.dt),
            "note": "z against its setpoint in altitude hold, loiter and tracking",
        },
        "bumpless": {
            "switches": jumps,
            "largest_jump_at_switch_v": max((j["jump_v"] for j in jumps), default=0.0),
            "largest_jump_at_a_holding_switch_v": max(held_only, default=0.0),
            "median_step_change_otherwise_v": float(np.median(du[np.flatnonzero(other) - 1]))
            if other.any()
            else 0.0,
            "largest_step_change_otherwise_v": float(np.max(du[np.flatnonzero(other) - 1]))
            if other.any()
            else 0.0,
            "note": "motor-command jumps |u[k] - u[k-1]| (largest rotor, relative voltage) "
            "at the mode and held-axes switches, against the step-to-step changes at every "
            "other armed step (arming and disarm excluded). A switch that releases axes "
            "(to altitude hold) hands them to the sticks (neutral: level), so the tilt "
            "command steps from the held one to zero by design; the heading has no "
            "integrator (laws.navigation_control), so a switch that captures a new heading "
            "while the yaw lags its reference (the end of the square) steps the yaw-rate "
            "command",
        },
        "camera_dropout": drift,
        "touchdown_t_s": touch[0] if touch else None,
        "events_truncated_steps": rec.truncated,
    }


def mission_text(report: Mapping[str, Any]) -> str:
    """The report as text: the timeline, the checklist, the numbers, then the rest."""

    def f(v: Any, unit: str = "m") -> str:
        return "n/a" if v is None else f"{v:.3f} {unit}"

    ck = report["checklist"]
    lines = ["eagle-mission (000 section X): scripted mission", "", "mode timeline and events:"]
    lines += [f"  {e['t_s']:7.3f} s  {e['event']}  ({e['value']:.4g})" for e in report["timeline"]]
    lines += ["", f"checklist: {ck['handled']} of {ck['expected']} scripted events handled"]
    for i in ck["items"]:
        seen = "MISSING" if i["observed_t_s"] is None else f"at {i['observed_t_s']:.3f} s"
        lo, hi = i["window_s"]
        lines.append(
            f"  [{'x' if i['handled'] else ' '}] {i['expected']}: {i['event']} {seen}"
            f" (window {lo:.3f} .. {hi:.3f} s)"
        )
    lines += [f"  unexpected: {u['event']} at {u['t_s']:.3f} s" for u in ck["unexpected"]]
    b, trk, lo = report["bumpless"], report["tracking"], report["loiter"]
    lines += [
        "",
        f"tracking RMS on the square: {f(trk['rms_m'])} (max {f(trk['max_m'])}, yaw "
        f"{f(trk['yaw_rms_deg'], 'deg')})",
        f"loiter RMS: {f(lo['rms_m'])} (altitude {f(lo['altitude_rms_m'])}); segments: "
        + ", ".join(
            f"{g['t_s'][0]:.1f}-{g['t_s'][1]:.1f} s {f(g['rms_m'])}" for g in lo["segments"]
        ),
        f"altitude RMS (altitude hold, loiter, tracking): {f(report['altitude']['rms_m'])}",
        f"bumpless: largest motor jump at a switch {b['largest_jump_at_switch_v']:.4f} "
        f"(holding switches {b['largest_jump_at_a_holding_switch_v']:.4f}), otherwise largest "
        f"{b['largest_step_change_otherwise_v']:.4f}, median "
        f"{b['median_step_change_otherwise_v']:.4f} (relative voltage)",
        f"touchdown at {f(report['touchdown_t_s'], 's')}",
        "",
    ]
    rest = {k: v for k, v in report.items() if k not in ("timeline", "checklist")}
    return "\n".join(lines) + "\n" + format_report(rest)


# ============================================================================ scenario
def eagle_mission(
    S: MissionSetup,
    *,
    outdir: str | Path | None = None,
    plots: bool = True,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Fly the script and report (module docstring)."""
    if progress is not None:
        progress("eagle-mission: flying the scripted mission")
    res = S.run()
    m = mission_metrics(S, res)
    g = S.config["goals"]

    def under(v: float | None, goal: float) -> bool:
        return v is not None and v < goal

    report: dict[str, Any] = {
        "scenario": "eagle-mission",
        **m,
        "goals": {
            "every_event_handled": m["checklist"]["all_handled"],
            "loiter_rms_under_goal": under(m["loiter"]["rms_m"], float(g["loiter_rms_m"])),
            "loiter_altitude_rms_under_goal": under(
                m["loiter"]["altitude_rms_m"], float(g["altitude_rms_m"])
            ),
            "tracking_rms_under_goal": under(m["tracking"]["rms_m"], float(g["tracking_rms_m"])),
            "bumpless": m["bumpless"]["largest_jump_at_switch_v"]
            <= m["bumpless"]["largest_step_change_otherwise_v"],
            "goal_values_m": {k: float(v) for k, v in g.items()},
        },
        "notes": [
            "the floor is a spring-damper (sim.GroundContact) that the accelerometer reads "
            "(models.EagleOnFloor); the thrust model a1 is withheld from the filter while "
            "on the ground (laws.FlightStack)",
            "loiter and altitude RMS are taken 1 s after each mode or held-axes change; "
            "tracking RMS over every TRACKING step against the square's reference",
            "the loiter entered at the end of the square captures the position where the "
            "vehicle is while it still moves (it lags the path: no velocity feed-forward), "
            "so that segment overshoots its capture for more than the 1 s settle time; the "
            "loiter segments entered from hover meet the 5 cm goal (see loiter.segments)",
            "camera dropout: the reported drift is the filter's own 1-sigma growth of the "
            "horizontal covariance; the true displacement over the dropout is larger (the "
            "filter is overconfident horizontally, as eagle-hover's 3-sigma check shows)",
        ],
    }
    report["figures"] = []
    if outdir is None:
        return jsonable(report)  # type: ignore[no-any-return]
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    if plots:
        from rotorlab.report import eagle_figures

        report["figures"] = eagle_figures.write_mission(out, res, mission_record(res))
    files = {f"figure_{Path(f).stem}": str(f) for f in report["figures"]}
    path = out / "trajectory.csv"
    res.to_csv(path)
    files["trajectory"] = str(path)
    return write_report(report, out, files, text=mission_text)


@dataclass(eq=False)
class EagleMissionScenario:
    """``eagle-mission`` for :mod:`rotorlab.scenarios.registry` (``rotorlab run``)."""

    name: str = "eagle-mission"
    description: str = (
        "000 section X: a scripted EAGLE mission through the flight modes (take-off, "
        "altitude hold, loiter, square tracking, camera dropout, RC-loss failsafe, landing)"
    )
    options: tuple[Any, ...] = ()

    def run(
        self,
        *,
        seed: int = 0,
        out: Path | None = None,
        plots: bool = True,
        progress: Callable[[str], None] | None = None,
        **options: Any,
    ) -> dict[str, Any]:
        """Set up (eagle-hover's), fly the script; the report dict. ``seed`` 0 keeps the
        data's sensor seed; another redraws the mission's sensor noise."""
        seed, out, plots, progress = check_run(seed=seed, out=out, plots=plots, progress=progress)
        check_options(self, options)
        cfg = load_config()
        if seed:
            cfg["mission"] = {**cfg["mission"], "seed": seed}
        if progress is not None:
            progress("eagle-mission: trim, hover log, noise covariances, design")
        return eagle_mission(setup(cfg), outdir=out, plots=plots, progress=progress)

    def text(self, report: Mapping[str, Any]) -> str:
        """:func:`mission_text`."""
        return mission_text(report)

    def campaign(self, **options: Any) -> Any:
        """Not offered: CapabilityError with the reason."""
        check_options(self, options)
        raise CapabilityError(
            "eagle-mission has no Monte Carlo campaign: its navigation filter and flight-mode "
            "machine have no compiled kernels, so each 33 s mission takes about a minute in "
            "the NumPy loop; rerun it with other seeds (rotorlab run eagle-mission --seed N)."
        )

    def flight_law(self, *, seed: int = 0, **options: Any) -> Any:
        """Not offered: CapabilityError with the reason."""
        check_seed(seed)
        check_options(self, options)
        raise CapabilityError(
            "eagle-mission's flight stack (mode machine, navigation filter, controller) has no "
            "C emitter yet; generate the attitude loop with rotorlab codegen eagle-attitude."
        )


register(EagleMissionScenario())
