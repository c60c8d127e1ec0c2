"""Generated C of reference 003's cascade (E-SSPC + nonlinear H-infinity) against Python.

Tolerances are the harness's (relative to |u| + max |u| per channel): double 1e-12, float
1e-5 (see tests/test_codegen_laws.py). The C solves the E-SSPC's gain systems for the move
directly where Python forms the gain first: the same arithmetic up to rounding.
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from rotorlab.codegen import build, excitation, generate_c, record, run
from rotorlab.errors import InvalidOptionError
from rotorlab.laws import PositionAttitudeCascade
from rotorlab.models import Quadrotor6DOF
from rotorlab.scenarios.robust import cascade_law, load_config, run_robust

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")

LAW = cascade_law(Quadrotor6DOF.preset("003"), load_config(), 0.002)


def _held_tilts(law, rec) -> np.ndarray:
    """Tilt of the held attitude references at every valid step (replayed)."""
    s, out = law.init(), []
    for k in range(rec.y.shape[0]):
        if rec.fault[k]:
            continue
        _, s = law.step(s, rec.y[k], rec.r[k])
        out.append(np.arccos(np.cos(s.held[1]) * np.cos(s.held[2])))
    return np.array(out)


@pytest.mark.parametrize("scalar", ["double", "float"])
def test_generated_cascade_matches_python_on_random_levels(scalar, tmp_path):
    rec = record(LAW, *excitation(LAW, 2000, np.random.default_rng(7)))
    assert rec.fault.sum() >= 3  # injected NaN / inf steps
    tilts = _held_tilts(LAW, rec)
    # both branches of the tilt clip (max_tilt = 0.5 rad) are exercised
    assert 0.05 < np.mean(np.isclose(tilts, LAW.outer.max_tilt, atol=1e-9)) < 0.95
    gen = generate_c(LAW, "robust", scalar=scalar, out_dir=tmp_path, recording=rec)
    res = run(build(gen))
    assert (res.passed, res.failed, res.returncode) == (2000, 0, 0), res.output


def test_generated_cascade_matches_python_on_its_own_flight(tmp_path):
    """The first 1.5 s of robust-track (yaw torque clipped, the outer loop's transient)."""
    flight = run_robust("track", t_final=1.5)
    y, r = np.asarray(flight.result.y), np.asarray(flight.result.r)
    rec = record(flight.law, y, r)
    np.testing.assert_array_equal(rec.u, np.asarray(flight.result.u_cmd))  # same law
    gen = generate_c(flight.law, "robust_track", out_dir=tmp_path, recording=rec)
    res = run(build(gen))
    assert (res.passed, res.failed) == (y.shape[0], 0), res.output


class _OtherInner:
    """A 3-torque attitude law without an emitter (the cascade accepts it in Python)."""

    nin, nref, nout, dt = 12, 3, 3, 0.002

    def init(self):
        return ()

    def step(self, s, y, r):
        return np.zeros(3), s


def test_only_the_003_cascade_has_an_emitter(tmp_path):
    bad = PositionAttitudeCascade(LAW.outer, _OtherInner(), 10)
    with pytest.raises(InvalidOptionError, match="ESSPC and a NonlinearHinfAttitude"):
        generate_c(bad, "bad", out_dir=tmp_path, steps=10)


def test_constrained_variant_is_refused(tmp_path):
    import dataclasses

    outer = dataclasses.replace(LAW.outer, constrained=True)
    law = PositionAttitudeCascade(outer, LAW.inner, 10)
    with pytest.raises(InvalidOptionError, match="no C emitter"):
        generate_c(law, "qp", out_dir=tmp_path, steps=10)
