"""Software in the loop on the quad course: the generated, compiled LQG flight controller
(LQI about the planned reference + nonlinear-prediction Kalman filter) flown through
rotorlab.sim.simulate in place of the Python law gives the same flight and report.

Tolerance 1e-9 (issue 7): the C follows the Python expression order, so a step differs
from NumPy only by the rounding of dot products and of libm's sin/cos (~1e-16 relative,
measured 9e-16 on random inputs below); the closed loop is stable, so these differences
stay far below 1e-9 over the whole flight.
"""

import dataclasses
import re
import shutil
import subprocess

import numpy as np
import pytest

from rotorlab.codegen import CompiledLaw, build, generate_c, record, run
from rotorlab.scenarios import quad_course as qc

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")


@dataclasses.dataclass(frozen=True, eq=False)
class CompiledDesign(qc.CourseDesign):
    """The course design whose law is a compiled one (what run_course flies)."""

    compiled: object = None

    def law(self, controller, estimator, x0):
        return self.compiled


@pytest.fixture(scope="module")
def course(tmp_path_factory):
    cfg = qc.load_config()
    d = qc.design_course_controllers(cfg, "planned")
    law = qc.build_controller(cfg, design=d)
    return cfg, d, law, tmp_path_factory.mktemp("lqg")


def test_lqg_course_law_matches_step_by_step(course):
    cfg, d, law, work = course
    gen = generate_c(law, "lqg", out_dir=work / "t", steps=10)
    assert "#include <math.h>" in gen.source.read_text()
    cl = CompiledLaw(law, "lqg", build_dir=work / "s")
    rng = np.random.default_rng(1)
    x0 = d.model.hover_state(cfg.course.start)
    s_py, s_c = law.init(), cl.init()
    for _ in range(300):  # random measurements and references, rotor limits active
        y = x0[[0, 1, 2, 6, 7, 8]] + 0.2 * rng.standard_normal(6)
        r = np.concatenate([x0 + 0.3 * rng.standard_normal(12), d.u_eq + rng.standard_normal(4)])
        u_py, s_py = law.step(s_py, y, r)
        u_c, s_c = cl.step(s_c, y, r)
        # one step: rounding only, a few ulp of |u| (module docstring)
        np.testing.assert_allclose(u_c, u_py, rtol=1e-13, atol=1e-13)


def test_lqg_course_recorded_c_test_program(course):
    """The generated test program on recorded inputs near hover (with NaN/inf) passes."""
    cfg, d, law, work = course
    rng = np.random.default_rng(2)
    x0 = d.model.hover_state(cfg.course.start)
    T = 600
    Y = x0[[0, 1, 2, 6, 7, 8]] + 0.2 * rng.standard_normal((T, 6))
    R = np.hstack([x0 + 0.3 * rng.standard_normal((T, 12)), d.u_eq + rng.standard_normal((T, 4))])
    Y[[50, 250, 450], [0, 3, 5]] = (np.nan, np.inf, -np.inf)
    rec = record(law, Y, R)
    assert rec.fault.sum() == 3
    gen = generate_c(law, "lqg", out_dir=work / "rec", recording=rec)
    res = run(build(gen))
    assert (res.passed, res.failed, res.returncode) == (T, 0, 0), res.output


@pytest.mark.slow
def test_course_flown_with_compiled_lqg_matches_python(course):
    cfg, d, law, work = course
    cl = CompiledLaw(law, "lqg", build_dir=work / "sil")
    struct = cl.generated.header.read_text().split("} lqg_params;")[1]
    assert struct.split("typedef struct {")[1].split(";")[0].strip() == "lqg_scalar e_x[13]"
    fields = {f.name: getattr(d, f.name) for f in dataclasses.fields(qc.CourseDesign)}
    cd = CompiledDesign(**fields, compiled=cl)
    runs = {}
    for name, design in (("python", d), ("c", cd)):
        runs[name] = qc.run_course(cfg, controller="lqg", seed=0, design=design)
    a, b = runs["python"].result, runs["c"].result
    assert a.x.shape == b.x.shape
    assert a.outcome.status == b.outcome.status
    np.testing.assert_allclose(b.x, a.x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.u_cmd, a.u_cmd, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.estimates, a.estimates, rtol=0, atol=1e-9)
    reports = {
        k: qc.course_report(
            v,
            controller="lqg",
            estimator="kalman",
            reference="planned",
            payload_kg=cfg.payload_kg,
            seed=0,
        )
        for k, v in runs.items()
    }
    assert reports["python"]["checkpoints_reached"] == reports["python"]["checkpoints_total"]
    for key, val in reports["python"].items():
        other = reports["c"][key]
        if isinstance(val, float):
            assert other == pytest.approx(val, rel=1e-9, abs=1e-9), key
        else:
            assert other == val, key


def test_cli_codegen_quad_course(tmp_path):
    """`rotorlab codegen quad-course --out DIR --float` writes a law whose recorded flight
    test passes (float: 1e-5, the harness's float tolerance)."""
    from typer.testing import CliRunner

    from rotorlab.cli import app

    res = CliRunner().invoke(app, ["codegen", "quad-course", "--out", str(tmp_path), "--float"])
    assert res.exit_code == 0, res.output
    assert {"lqg.h", "lqg.c", "Makefile", "test_lqg.c"} <= {p.name for p in tmp_path.iterdir()}
    assert "typedef float lqg_scalar;" in (tmp_path / "lqg.h").read_text()
    out = subprocess.run(
        ["make", "-s", "-C", str(tmp_path), "test"], capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    assert re.search(r"^\d+ passed, 0 failed$", out.stdout, re.M)
    bad = CliRunner().invoke(app, ["codegen", "pendulum-swingup", "--out", str(tmp_path)])
    assert bad.exit_code == 2 and "no C emitter" in bad.output


def test_the_scheduled_planned_lqr_has_no_c_generator(course, tmp_path):
    """The planned lqr (rotor allocation around an LQR re-designed along the reference):
    the allocation has an emitter, the scheduled LQR none; the error names it and lists
    the controller kinds that have one."""
    from rotorlab.codegen import registered_kinds
    from rotorlab.codegen.registry import ControllerEmitter
    from rotorlab.errors import InvalidOptionError

    cfg, d, _, _ = course
    law = qc.build_controller(cfg, controller="lqr", reference="planned", design=d)
    msg = "cannot generate C for ScheduledStateFeedback as the controller of an Allocated"
    with pytest.raises(InvalidOptionError, match=msg) as err:
        generate_c(law, "lqr", out_dir=tmp_path, steps=5)
    assert all(k in str(err.value) for k in registered_kinds(ControllerEmitter))


def _random_course_inputs(d, cfg, T, seed, full_state=False):
    """Measurements (positions and angles, or the full state) and references near hover."""
    rng = np.random.default_rng(seed)
    x0 = d.model.hover_state(cfg.course.start)
    idx = list(range(12)) if full_state else [0, 1, 2, 6, 7, 8]
    Y = x0[idx] + 0.2 * rng.standard_normal((T, len(idx)))
    R = np.hstack([x0 + 0.3 * rng.standard_normal((T, 12)), d.u_eq + rng.standard_normal((T, 4))])
    Y[[T // 5, T // 2, 4 * T // 5], [0, 3, 5]] = (np.nan, np.inf, -np.inf)
    return Y, R


@pytest.mark.parametrize(
    ("controller", "estimator", "reference"),
    [("lqi", "none", "planned"), ("lqr", "kalman", "steps"), ("lqr", "none", "steps")],
)
def test_other_course_laws_match(course, controller, estimator, reference, tmp_path):
    """The TrackingIntegral alone, the fixed-gain LQR with the nonlinear-prediction filter
    (integrators on the estimate path, rotor limits fed to the filter) and the LQR alone:
    generated, compiled and equal to the Python law on random inputs near hover (rotor
    limits active; rounding only, see the module docstring)."""
    cfg, d, _, _ = course
    design = d if reference == "planned" else qc.design_course_controllers(cfg, reference)
    law = qc.build_controller(
        cfg, controller=controller, estimator=estimator, reference=reference, design=design
    )
    rec = record(law, *_random_course_inputs(design, cfg, 400, 3, estimator == "none"))
    gen = generate_c(law, controller, out_dir=tmp_path, recording=rec)
    res = run(build(gen))
    assert (res.passed, res.failed, res.returncode) == (400, 0, 0), res.output
