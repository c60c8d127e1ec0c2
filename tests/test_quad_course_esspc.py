"""quad-course with reference 003's cascade (``--controller esspc-hinf``, issue 16).

The E-SSPC (003 sect. 3.2) every 0.02 s and the nonlinear H-infinity attitude law (003
sect. 3.3) every 0.002 s, with 003's weights of its sect. 4.2, on 004's quadrotor and
course; the payload unknown to the law. One flight of the default course, as a campaign
run (the costly part, about 12 s of CPU).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from pathlib import Path

import numpy as np
import pytest

from rotorlab.campaign import run_chunk
from rotorlab.errors import DimensionError, InvalidOptionError, ParameterError
from rotorlab.laws import ESSPC, NonlinearHinfAttitude, PositionAttitudeCascade, esspc_reference_of
from rotorlab.models import Quadrotor6DOF
from rotorlab.scenarios import campaign_plan, get_scenario
from rotorlab.scenarios.quad_course import (
    design_course_controllers,
    load_config,
    resolve_estimator,
)
from rotorlab.scenarios.robust import load_config as robust_config
from rotorlab.sim import ConstantReference, Event, MappedReference

TOML = Path(__file__).parents[1] / "src/rotorlab/scenarios/data/quad_course.toml"
SC = get_scenario("quad-course")


# ---------------------------------------------------------------------------- options
def test_the_option_is_accepted_and_the_kalman_refused_with_the_reason():
    assert resolve_estimator("esspc-hinf", "auto") == "none"
    assert resolve_estimator("esspc-hinf", "none") == "none"
    with pytest.raises(InvalidOptionError, match=r"true state.*0\.002 s.*multi-rate"):
        resolve_estimator("esspc-hinf", "kalman")
    # refused before any design or flight, by every verb
    with pytest.raises(InvalidOptionError, match="true state"):
        SC.run(controller="esspc-hinf", estimator="kalman", plots=False)
    with pytest.raises(InvalidOptionError, match="true state"):
        SC.campaign(controller="esspc-hinf", estimator="kalman")
    with pytest.raises(InvalidOptionError, match="esspc-hinf"):
        resolve_estimator("esspc", "auto")  # the message lists the choices


def test_config_tables_are_validated_by_name(tmp_path):
    src = TOML.read_text()
    f = tmp_path / "c.toml"
    f.write_text(src.replace("[esspc-hinf.hinf]", "[esspc-hinf.hinfx]"))
    with pytest.raises(ParameterError, match=r"unknown field\(s\) \['hinfx'\] in \[esspc-hinf\]"):
        load_config(f)
    f.write_text(src.replace("omega_u = 1.5\n", ""))
    with pytest.raises(ParameterError, match=r"\[esspc-hinf.hinf\] is missing \['omega_u'\]"):
        load_config(f)
    f.write_text(src.replace("outer_every = 10", "outer_every = 0.5"))
    with pytest.raises(ParameterError, match="outer_every must be an integer"):
        load_config(f)
    f.write_text(src.replace("dt_s = 0.002", "dt_s = -0.002"))
    with pytest.raises(ParameterError, match=r"esspc-hinf.dt_s must be positive"):
        load_config(f)


def test_the_cascade_has_003s_weights_and_the_two_periods():
    d = design_course_controllers(load_config(), "planned")
    law = d.law("esspc-hinf", "none", d.model.hover_state())
    assert isinstance(law, PositionAttitudeCascade)
    assert isinstance(law.outer, ESSPC) and isinstance(law.inner, NonlinearHinfAttitude)
    assert law.inner.dt == pytest.approx(0.002) and law.outer.dt == pytest.approx(0.02)
    assert d.law_period("esspc-hinf") == 0.002 and d.law_period("lqg") == 0.02
    # the payload stays unknown: the E-SSPC assumes 004's nominal mass
    assert law.outer.mass == Quadrotor6DOF.preset("004").params.m == 0.5
    r = robust_config()  # 003 sect. 4.2, as robust-track flies them
    np.testing.assert_array_equal(np.diag(law.outer.Qxy), r["esspc"]["Qxy"])
    np.testing.assert_array_equal(np.diag(law.outer.Qz), r["esspc"]["Qz"])
    assert float(law.outer.Rz) == r["esspc"]["Rz"]
    h = law.inner.design
    assert (h.omega1, h.omega2, h.omega3, h.omega_u) == tuple(
        r["hinf"][k] for k in ("omega1", "omega2", "omega3", "omega_u")
    )
    with pytest.raises(InvalidOptionError, match="true state"):
        d.law("esspc-hinf", "kalman", d.model.hover_state())


# ---------------------------------------------------------------------------- reference map
def test_esspc_reference_of_the_flatness_map_is_the_thrust_acceleration():
    """Independent reference: the model's own translational dynamics. At a flatness-map
    reference ``(x_ref, u_ref)`` the model accelerates by ``a`` (drag included); the
    E-SSPC's drag-free reference vehicle needs ``a + drag v / m`` to ask for the same
    thrust."""
    model = Quadrotor6DOF.preset("004")
    pp = model.params
    rng = np.random.default_rng(4)
    p, v = rng.normal(size=(20, 3)), rng.normal(size=(20, 3))
    a = rng.normal(size=(20, 3)) * 3.0
    x_ref, u_ref = model.flat_state_input(p, v, a)
    out = esspc_reference_of(np.concatenate([x_ref, u_ref], axis=-1), mass=pp.m, g=pp.g)
    assert out.shape == (20, 10)
    np.testing.assert_allclose(out[:, 0:6], np.concatenate([p, v], axis=-1), atol=1e-12)
    acc = model.f(x_ref, u_ref)[:, 3:6]
    np.testing.assert_allclose(acc, a, atol=1e-12)  # the flatness map is exact
    # 1e-12: sums of O(10) m/s^2 terms in double precision
    np.testing.assert_allclose(out[:, 6:9], acc + pp.drag * v / pp.m, atol=1e-12)
    np.testing.assert_allclose(out[:, 9], x_ref[:, 8])
    hover = np.concatenate([model.hover_state((1.0, 2.0, 3.0)), model.hover_input()])
    np.testing.assert_allclose(
        esspc_reference_of(hover, mass=pp.m, g=pp.g), [1, 2, 3, 0, 0, 0, 0, 0, 0, 0], atol=1e-15
    )
    with pytest.raises(DimensionError, match="16 entries"):
        esspc_reference_of(np.zeros(12), mass=pp.m, g=pp.g)
    with pytest.raises(ParameterError, match="mass and g"):
        esspc_reference_of(hover, mass=0.0, g=pp.g)


@dataclasses.dataclass(frozen=True)
class _Counter:
    """A stateful reference emitting an event at every step (MappedReference's inner)."""

    size: int = 2

    def init(self) -> int:
        return 0

    def step(self, state, t, x):
        return np.array([t, float(state)]), state + 1, [Event(t, "tick", str(state))]


def test_mapped_reference_keeps_the_state_and_events_and_checks_its_size():
    ref = MappedReference(_Counter(), lambda r: np.stack([r[..., 0] + r[..., 1]] * 3, -1), 3)
    s = ref.init()
    r, s, ev = ref.step(s, 0.5, np.zeros(2))
    r, s, ev = ref.step(s, 1.0, np.zeros(2))
    np.testing.assert_allclose(r, [2.0, 2.0, 2.0])
    assert s == 2 and [e.kind for e in ev] == ["tick"]
    assert isinstance(ref.compiled_kernel(None), str)  # a reason: Python code
    bad = MappedReference(ConstantReference([1.0, 2.0]), lambda r: r, 3)
    with pytest.raises(DimensionError, match="declared by size"):
        bad.step(bad.init(), 0.0, np.zeros(2))
    with pytest.raises(TypeError, match="Reference protocol"):
        MappedReference(object(), lambda r: r, 3)


# ---------------------------------------------------------------------------- campaign
def _built(scenario):
    """The scenario already built (module level: run_chunk pickles its argument)."""
    return scenario


def test_the_campaign_builds_and_one_run_flies_the_default_course():
    """One campaign run is one flight of the default course (planned reference, payload
    drawn in [0, 0.1] kg: run 0 of root seed 7), as ``rotorlab montecarlo quad-course
    --controller esspc-hinf`` flies it; about 12 s of CPU (5110 samples of 0.002 s in the
    NumPy loop, the cascade has no compiled kernel; a re-plan after a miss and the braking
    re-plan).

    Measured (this code): 7/7 in 9.23 s, time ratio 2.45 (over the unloaded vehicle's
    time-optimal 3.768 s; 2.47 over the 3.745 s of the cube-and-4-intervals reference
    before issue 18), max tilt 43.9 deg; ``rotorlab run quad-course --controller
    esspc-hinf`` (0.1 kg): 7/7 in 9.218 s, ratio 2.172, beside the LQG's 6.28 s, 1.480.
    Margins: the loop is deterministic but its torques saturate a quarter of the time
    (rounding of another BLAS moves the flight): +-0.5 s (5 %) on the course time, +-0.15
    on the ratio; the tilt between the law's 28.6 deg clip and 55 deg.
    """
    plan = campaign_plan(SC, controller="esspc-hinf")
    assert plan.campaign_id == "quad-course-esspc-hinf-auto-planned-0.1"
    sc = plan.scenario_fn()
    assert isinstance(sc.law, PositionAttitudeCascade)
    assert sc.dt_law == 0.002 and sc.t_final == pytest.approx(40.0)
    assert math.isclose(sc.integrator.dt, 0.002) and sc.sensors is None
    assert isinstance(sc.reference, MappedReference) and sc.reference.size == 10
    (row,) = run_chunk(functools.partial(_built, sc), plan.distribution, 1, 7, [0])
    assert row.status == "completed", row.reason
    assert 0.0 <= row.params["d_const"]["m_payload"] <= 0.1
    m = row.metrics
    assert m["checkpoints_reached"] == 7.0 and m["finished"] == 1.0
    assert m["total_time_s"] == pytest.approx(9.23, abs=0.5)
    assert m["time_ratio"] == pytest.approx(2.45, abs=0.15)
    assert m["time_ratio"] > 6.3 / 3.768  # slower than the LQG's 6.28-6.30 s
    assert 28.6 < m["max_tilt_deg"] < 55.0
