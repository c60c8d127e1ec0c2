"""quad-course with reference 003's cascade (``--controller esspc-hinf``, issue 16).

The E-SSPC (003 sect. 3.2) every 0.02 s and the nonlinear H-infinity attitude law (003
sect. 3.3) every 0.002 s, with 003's weights of its sect. 4.2, on 004's quadrotor and
course; the payload unknown to the law. One flight of the default course (planned
reference, 0.1 kg payload) is flown once per module (through the codegen entry point,
whose recorded run it is): about 14 s of CPU (5110 samples in the NumPy loop: the cascade
has no compiled kernel, and the planned reference and two re-plans).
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
from rotorlab.scenarios import campaign_plan, flight_law, get_scenario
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


# ---------------------------------------------------------------------------- one flight
@pytest.fixture(scope="module")
def flight():
    """The default course (planned reference, 0.1 kg payload) as codegen records it."""
    return flight_law(SC, controller="esspc-hinf")


def test_esspc_hinf_flies_the_default_course(flight):
    """Measured (this code, seed 0, true state, no noise): 7/7 in 9.218 s, ratio 2.185
    (the LQG of the same code: 6.28 s, 1.489), max tilt 44.3 deg, peak motor command 10.9
    (the H-inf torques of 003's weights ask far beyond 004's 0.613 N m), saturated 23.8 %
    of the samples, one re-plan. Margins: the loop is deterministic, but the torques
    saturate a quarter of the time, so rounding differences of another BLAS move the
    flight; +-0.5 s (5 %) on the course time and its ratio, +-0.06 on the saturation share.
    """
    rep = flight.report
    assert rep["controller"] == "esspc-hinf" and rep["estimator"] == "none"
    assert rep["checkpoints_reached"] == 7 and rep["loss"] is None
    assert rep["outcome"].startswith("stopped: course finished")
    assert rep["total_time_s"] == pytest.approx(9.218, abs=0.5)
    assert rep["time_ratio"] == pytest.approx(2.185, abs=0.12)
    assert rep["time_ratio"] > 1.489  # slower than the LQG on the same course
    assert 30.0 < rep["max_tilt_deg"] < 55.0
    assert rep["saturation_fraction"] == pytest.approx(0.238, abs=0.06)
    assert rep["peak_motor_command"] > 2.0
    # the law ran at the inner period and saw the E-SSPC's 10 reference channels
    assert flight.r.shape[1] == 10 and flight.y.shape[1] == 12
    assert flight.y.shape[0] == pytest.approx(10.218 / 0.002 + 1, abs=300)


# ---------------------------------------------------------------------------- campaign
def _cut(scenario, t_final: float):
    """``scenario`` cut to ``t_final`` s (module level: run_chunk pickles its argument)."""
    return dataclasses.replace(scenario, t_final=t_final)


def test_the_campaign_builds_and_a_short_run_completes():
    plan = campaign_plan(SC, controller="esspc-hinf")
    assert plan.campaign_id == "quad-course-esspc-hinf-auto-planned-0.1"
    sc = plan.scenario_fn()
    assert isinstance(sc.law, PositionAttitudeCascade)
    assert sc.dt_law == 0.002 and sc.t_final == pytest.approx(40.0)
    assert math.isclose(sc.integrator.dt, 0.002) and sc.sensors is None
    assert isinstance(sc.reference, MappedReference) and sc.reference.size == 10
    # 0.1 s of the course (50 inner samples, 5 of the E-SSPC) as a campaign task
    rows = run_chunk(functools.partial(_cut, sc, 0.1), plan.distribution, 1, 7, [0])
    assert rows[0].status == "completed", rows[0].reason
    assert rows[0].metrics["checkpoints_reached"] == 0.0
    assert 0.0 <= rows[0].params["d_const"]["m_payload"] <= 0.1
