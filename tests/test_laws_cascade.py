"""Position / attitude cascade (003 fig. 4): multi-rate holding and size checks."""

from __future__ import annotations

import numpy as np
import pytest

from rotorlab.design import hinf_attitude_design
from rotorlab.errors import DimensionError, ParameterError
from rotorlab.laws import ESSPC, NonlinearHinfAttitude, PositionAttitudeCascade
from rotorlab.models import Quadrotor6DOF

MODEL = Quadrotor6DOF.preset("003")
DT = 0.002


def _cascade(every: int = 5) -> PositionAttitudeCascade:
    outer = ESSPC(mass=MODEL.params.m, dt=every * DT)
    inner = NonlinearHinfAttitude(MODEL, hinf_attitude_design(), DT)
    return PositionAttitudeCascade(outer, inner, every)


def test_outer_law_runs_every_k_samples_and_is_held_in_between():
    law = _cascade(5)
    rng = np.random.default_rng(0)
    r = np.r_[0.5, 0.5, 0.2, np.zeros(7)]
    s = law.init()
    so, si = law.outer.init(), law.inner.init()
    held = None
    for k in range(12):
        y = rng.normal(scale=0.05, size=12)
        u, s = law.step(s, y, r)
        if k % 5 == 0:
            held, so = law.outer.step(so, y, r)
        tau, si = law.inner.step(si, y, held[1:4])
        np.testing.assert_allclose(u, np.r_[held[0], tau], rtol=1e-12)
    np.testing.assert_allclose(s.outer.integral, so.integral)


def test_sizes_and_periods_are_checked():
    outer = ESSPC(mass=1.74, dt=0.01)
    inner = NonlinearHinfAttitude(MODEL, hinf_attitude_design(), DT)
    with pytest.raises(ParameterError, match="whole multiple"):
        PositionAttitudeCascade(outer, inner, 3)
    with pytest.raises(ParameterError, match="outer_every must be an integer >= 1, got 0"):
        PositionAttitudeCascade(outer, inner, 0)
    with pytest.raises(DimensionError, match=r"outer must output \(thrust, phi_r"):
        PositionAttitudeCascade(inner, inner, 1)
    law = PositionAttitudeCascade(outer, inner, 5)
    assert (law.nin, law.nref, law.nout, law.dt) == (12, 10, 4, DT)
    s = law.init()
    with pytest.raises(DimensionError, match=r"PositionAttitudeCascade\.step: y must have 12"):
        law.step(s, np.zeros(6), np.zeros(10))
    with pytest.raises(DimensionError, match=r"PositionAttitudeCascade\.step: r must have 10"):
        law.step(s, np.zeros(12), np.zeros(3))
