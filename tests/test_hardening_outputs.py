"""Issue 19: outputs that say what they are.

Strict JSON reports (no NaN/Infinity; a missing number is null with a ``*_reason``), CSV
headers with a unit on every column and decimal metadata, the same files under ``--out``
for every scenario, and figures whose lines can be told apart.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rotorlab.report import jsonable, number_or_reason, to_json, write_json
from rotorlab.scenarios import get_scenario
from rotorlab.sim import SimResult

# (scenario, plots): the cheap ones with figures; heli-pd (NaN settling times before
# issue 19) and quad-course without, to keep this file near 30 s on 2 cores.
_RUNS = {
    "heli-observer-2": True,
    "heli-pd": False,
    "pendulum-lqr": True,
    "pendulum-swingup": True,
    "quad-course": False,
}


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[dict, Path]]:
    out = {}
    for name, plots in _RUNS.items():
        d = tmp_path_factory.mktemp(name)
        out[name] = (get_scenario(name).run(seed=0, out=d, plots=plots), d)
    return out


def _nulls_have_reasons(v: Any, path: str = "") -> list[str]:
    """Paths of nulls without a ``<key>_reason`` sibling."""
    bad: list[str] = []
    if isinstance(v, dict):
        for k, w in v.items():
            if w is None and f"{k}_reason" not in v and k not in _NULL_ALLOWED:
                bad.append(f"{path}.{k}")
            bad += _nulls_have_reasons(w, f"{path}.{k}")
    elif isinstance(v, list):
        for i, w in enumerate(v):
            bad += _nulls_have_reasons(w, f"{path}[{i}]")
    return bad


# Documented nulls of the course schema (report/text.py: "null if not ...", "Kalman only")
# and of the SimResult-style event tuples.
_NULL_ALLOWED = {
    "planned_time_s",
    "rms_estimate_error_m",
    "average_time_s",
    "total_time_s",
    "time_ratio",
    "time_per_metre_s",
    "loss",
    "settings",
}


@pytest.mark.parametrize("name", list(_RUNS))
def test_every_report_is_strict_json(written, name: str) -> None:
    rep, d = written[name]
    json.dumps(rep, allow_nan=False)  # what `rotorlab run --json` prints, strictly
    on_disk = json.loads((d / "report.json").read_text(), parse_constant=_refuse)
    assert on_disk["scenario"] == name
    assert not _nulls_have_reasons(rep), _nulls_have_reasons(rep)


def _refuse(c: str) -> None:
    raise AssertionError(f"report.json contains {c}")


def test_diverged_two_measurement_loop_says_why_numbers_are_missing(written) -> None:
    rep, _ = written["heli-observer-2"]
    row = rep["2 measurements"]["summary"]
    assert rep["2 measurements"]["outcome"] == "diverged"
    for key in ("steady_state_pitch_error_deg", "steady_state_elevation_rate_error_deg_s"):
        assert row[key] is None
        assert "diverged" in row[f"{key}_reason"] and "steady window" in row[f"{key}_reason"]


def test_pd_settling_time_missing_is_null_with_reason(written) -> None:
    rep, _ = written["heli-pd"]
    missing = [r for r in rep["pitch_steps"] if r["settling_time_2pct"] is None]
    assert missing and all("did not settle" in r["settling_time_2pct_reason"] for r in missing)


@pytest.mark.parametrize("name", list(_RUNS))
def test_out_writes_text_json_csv_and_figures(written, name: str) -> None:
    rep, d = written[name]
    names = {p.name for p in d.iterdir()}
    assert {"report.txt", "report.json"} <= names
    assert any(n.endswith(".csv") for n in names), names
    assert (d / "report.txt").stat().st_size > 0
    if _RUNS[name]:
        assert any(n.endswith(".png") for n in names), names
    for path in rep["files"].values():  # the report lists what is on disk
        assert Path(path).exists(), path
    assert {"report_json", "report_text"} <= set(rep["files"])


# no column may have an unknown unit ("?"); quad-course's filter names its estimates after
# the model's states and its thrust_bias (N, by the <signal>_bias rule)
_UNKNOWN_OK: set[tuple[str, str]] = set()


@pytest.mark.parametrize("name", list(_RUNS))
def test_csv_headers_carry_units_and_readable_metadata(written, name: str) -> None:
    _, d = written[name]
    for csv in d.glob("*.csv"):
        meta_line, head = csv.read_text().splitlines()[:2]
        assert "0x1." not in meta_line  # decimal times, no hex floats
        meta = json.loads(meta_line[2:])
        for col in head.split(","):
            if col == "run":
                continue
            unit = col[col.index("[") + 1 : -1]
            if (name, col) in _UNKNOWN_OK:
                assert unit == "?"
                continue
            assert unit and unit != "?", f"{csv.name}: {col}"
        assert set(meta["column_units"]) >= {c.split(" [")[0] for c in head.split(",")}


def test_csv_units_per_rig(written) -> None:
    heli_csv = next(written["heli-observer-2"][1].glob("trajectory_2_measurements.csv"))
    head = heli_csv.read_text().splitlines()[1].split(",")
    for col in ("x.p [rad]", "x.p_dot [rad/s]", "u.V_f [V]", "r.r0 [rad]", "r.r1 [rad/s]"):
        assert col in head
    quad = (written["quad-course"][1] / "trajectory.csv").read_text().splitlines()[1].split(",")
    # same names, other rig: the quadrotor's p is a body rate; r = (x_ref, u_ref)
    for col in ("x.p [rad/s]", "u.thrust [N]", "d.m_payload [kg]", "r.r0 [m]", "r.r12 [N]"):
        assert col in quad
    pend = next(written["pendulum-lqr"][1].glob("*.csv")).read_text().splitlines()[1]
    assert "x.alpha_dot [rad/s]" in pend and "u.u [N m]" in pend and "r.r0 [rad]" in pend


def test_csv_round_trip_still_exact_and_reads_old_hex_metadata(written, tmp_path) -> None:
    csv = next(written["pendulum-swingup"][1].glob("*.csv"))
    res = SimResult.load(csv)
    res.to_csv(tmp_path / "again.csv")
    back = SimResult.load(tmp_path / "again.csv")
    np.testing.assert_array_equal(back.x, res.x)
    assert back.outcome == res.outcome and back.events == res.events
    # a file written before issue 19 (hex times) still loads
    lines = csv.read_text().splitlines()
    meta = json.loads(lines[0][2:])
    meta["outcome"][2] = float(meta["outcome"][2]).hex()
    old = tmp_path / "old.csv"
    old.write_text("\n".join(["# " + json.dumps(meta), *lines[1:]]) + "\n")
    assert SimResult.load(old).outcome == res.outcome


def test_strict_serializer_helpers(tmp_path) -> None:
    rep: dict[str, Any] = {"a": np.float64(1.5), "n": np.int64(2), "z": 1 + 2j}
    number_or_reason(rep, "b", float("nan"), "run ended (diverged) before the window")
    rep["c"] = [float("inf"), np.arange(2)]
    rep["d"] = float("nan")
    clean = jsonable(rep)
    assert clean["a"] == 1.5 and clean["n"] == 2 and clean["z"] == [1.0, 2.0]
    assert clean["b"] is None and clean["b_reason"].startswith("run ended")
    assert clean["c"] == [None, [0, 1]]
    assert clean["d"] is None and "nan" in clean["d_reason"]
    json.loads(to_json(rep), parse_constant=_refuse)
    write_json(rep, tmp_path / "r.json")
    assert "NaN" not in (tmp_path / "r.json").read_text()
    assert math.isfinite(number_or_reason({}, "k", 3, "x")["k"])


def test_heli_figures_distinguish_voltages_and_measured_traces(monkeypatch, written) -> None:
    from rotorlab.report import heli_figures

    figs: list[Any] = []
    monkeypatch.setattr(heli_figures, "save_figure", lambda fig, path, w: figs.append(fig))
    runs = {"LQR": SimResult.load(next(written["heli-observer-2"][1].glob("trajectory_3*")))}
    heli_figures._tracking(runs, Path("t.png"), [], "t")
    volts = figs[-1].axes[2]
    styles = {ln.get_label(): ln.get_linestyle() for ln in volts.get_lines()}
    assert styles["V_f (front)"] != styles["V_b (back)"]
    res2 = SimResult.load(next(written["heli-observer-2"][1].glob("trajectory_2*")))
    heli_figures._estimates(res2, Path("e.png"), [], "e", used=("e", "lam"))
    labels = {
        ax.get_ylabel().split(" ")[0]: [ln.get_label() for ln in ax.get_lines()]
        for ax in figs[-1].axes
    }
    assert "measured" not in labels["p"]  # the (e, lam) observer never reads p
    assert "measured" in labels["e"] and "measured" in labels["lam"]
    assert all("measured" not in v for k, v in labels.items() if k.endswith("_dot"))


def test_course_figure_marks_checkpoint_heights_and_rotor_limits(tmp_path, monkeypatch) -> None:
    from matplotlib.figure import Figure

    from rotorlab.report import course_figure

    saved: list[Any] = []
    monkeypatch.setattr(Figure, "savefig", lambda self, *a, **k: saved.append(self))
    t = np.linspace(0.0, 1.0, 11)
    course_figure(
        tmp_path / "c.png",
        t=t,
        position=np.c_[t, t, t],
        angles=np.zeros((11, 3)),
        rotor_thrusts=np.ones((11, 4)),
        checkpoints=[[1.0, 0.0, 0.5], [1.0, 1.0, 1.5], [0.0, 1.0, 1.5]],
        radii=0.1,
        start=[0.0, 0.0, 0.0],
        max_rotor_thrust=4.0,
    )
    pos, rotors = saved[0].axes[1], saved[0].axes[2]
    flat = [ln for ln in pos.get_lines() if np.ptp(ln.get_ydata()) == 0]
    assert sorted({float(ln.get_ydata()[0]) for ln in flat}) == [0.5, 1.5]
    limits = {float(ln.get_ydata()[0]) for ln in rotors.get_lines() if "limit" in ln.get_label()}
    assert limits == {0.0, 4.0}
    styles = [ln.get_linestyle() for ln in rotors.get_lines() if "rotor" in ln.get_label()]
    assert len(set(styles)) == 4
