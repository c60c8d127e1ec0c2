"""The generated C of Allocated (a controller, then RotorPriorityAllocation) equals the
Python law step by step, in the "+" layout of 004's vehicle and an "x" layout, with
commands that exercise every branch of the allocation: feasible (returned unchanged),
roll/pitch spread too wide (scaled), collective shifted, yaw cut; and in float.

Tolerance: the C sums every product in the Python order, so a step differs only by
rounding: 1e-12 of the rotor thrust scale in double; 1e-4 in float, where the
allocation's feasibility tolerance is 1e-5 f_max (rotorlab.codegen.emitters.allocation).
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from rotorlab.codegen import CompiledLaw
from rotorlab.laws import Allocated, RotorPriorityAllocation, StateFeedback
from rotorlab.models import Quadrotor6DOF

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")

M004 = Quadrotor6DOF.preset("004")
PLUS = RotorPriorityAllocation.for_model(M004)
FM = PLUS.f_max
_D, _KAPPA = 0.25 / np.sqrt(2.0), 1.0 / 30.0
CROSS = RotorPriorityAllocation(
    np.array(
        [
            [1.0, 1.0, 1.0, 1.0],
            [_D, _D, -_D, -_D],
            [-_D, _D, _D, -_D],
            [_KAPPA, -_KAPPA, _KAPPA, -_KAPPA],
        ]
    ),
    FM,
)


def _commands(alloc: RotorPriorityAllocation, n: int, rng: np.random.Generator) -> np.ndarray:
    """Commands u = (thrust, tau_x, tau_y, tau_z): rotor thrusts drawn inside and well
    outside [0, f_max] (mapped by the mixer), so every branch is taken."""
    F = rng.uniform(-0.6 * FM, 1.6 * FM, size=(n, 4))
    F[: n // 4] = rng.uniform(0.05 * FM, 0.95 * FM, size=(n // 4, 4))  # feasible
    return F @ alloc.mixer.T


@pytest.mark.parametrize(
    ("alloc", "scalar"),
    [(PLUS, "double"), (CROSS, "double"), (PLUS, "float")],
    ids=["plus", "cross", "plus-float"],
)
def test_allocated_c_equals_python(alloc, scalar, tmp_path):
    # u = -K x with K = -I on 4 "states": the command is the measurement itself
    law = Allocated(StateFeedback(-np.eye(4)), alloc)
    cl = CompiledLaw(law, "alloc", build_dir=tmp_path, scalar=scalar)
    rng = np.random.default_rng(7)
    U = _commands(alloc, 400, rng)
    r = np.zeros(law.nref)
    s_py, s_c = law.init(), cl.init()
    changed = unchanged = 0
    tol = 1e-12 * FM if scalar == "double" else 1e-4 * FM
    for u in U:
        a_py, s_py = law.step(s_py, u, r)
        a_c, s_c = cl.step(s_c, u, r)
        np.testing.assert_allclose(a_c, a_py, rtol=0.0, atol=tol)
        F = alloc.rotor_thrusts(a_py)
        assert F.min() >= -1e-9 and F.max() <= FM * (1 + 1e-9)  # feasible
        if np.allclose(a_py, u, rtol=0, atol=1e-12):
            unchanged += 1
        else:
            changed += 1
    assert changed > 100 and unchanged >= 100  # both kinds of command were exercised


def test_allocated_refuses_an_unknown_inner_controller(tmp_path):
    from rotorlab.errors import InvalidOptionError

    class Opaque:  # a Controller with no C emitter
        nin, nref, nout = 4, 0, 4

        def init(self):
            return None

        def step(self, state, x, r):
            return x, state

    law = Allocated(Opaque(), PLUS)
    with pytest.raises(InvalidOptionError, match="cannot generate C for Opaque"):
        CompiledLaw(law, "alloc", build_dir=tmp_path)
