"""Compiled kernels of ExtendedKalmanFilter, UnscentedKalmanFilter and SwingUpLaw: a
compiled closed loop equals its NumPy loop.

``simulate(..., fast=True)`` (the loop composed from the kernels) against ``fast=False``
(the NumPy laws themselves), the same generator seed for both: states, commands,
measurements and estimates to round-off, the same events and outcomes, single runs and
batches. The filters run in OutputFeedback(StateFeedback, filter) on 003's quadrotor with
004's white-noise sensors and on the wheel pendulum swinging through large angles; the
swing-up loop is the pendulum-swingup scenario's.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from rotorlab.design import lqr
from rotorlab.laws import OutputFeedback, StateFeedback
from rotorlab.laws.ekf import ExtendedKalmanFilter
from rotorlab.laws.ukf import UnscentedKalmanFilter
from rotorlab.linear import discretize
from rotorlab.modeling import linearize, operating_point
from rotorlab.models import Quadrotor6DOF, WheelPendulum
from rotorlab.sim import RK4, DormandPrince, Euler, Sensor, bind, sensors_004, simulate
from rotorlab.sim.kernels import KernelContext

# Each case compiles a new closed loop (10-60 s on a cold cache): make test-compiled.
pytestmark = pytest.mark.compiled

# Both sides take their Jacobians by the complex step (exact to round-off); the kernels
# evaluate the filters' products, solves and sums in NumPy's order, but numba's complex
# division rounds like CPython's (NumPy multiplies by the reciprocal) and BLAS may sum a
# product in another order: ~1e-16 relative per step, which these loops keep below
# 2e-15 of each signal's size (measured; at most 1 % of the tolerance).
TOL = 1e-12
SIGNALS = ("x", "y", "y_true", "u_cmd", "u", "r", "d", "estimates")
FILTERS = {"ekf": ExtendedKalmanFilter, "ukf": UnscentedKalmanFilter}


def assert_same(a: Any, b: Any, *, rtol: float = TOL, atol: float = TOL) -> None:
    """Equal to the tolerance, with the same outcomes, lengths and events."""
    assert a.backend == "compiled" and b.backend == "numpy"
    assert a.outcome == b.outcome and a.outcomes == b.outcomes and a.lengths == b.lengths
    assert a.events == b.events
    for name in SIGNALS:
        va, vb = getattr(a, name), getattr(b, name)
        assert (va is None) == (vb is None), name
        if va is not None:
            assert va.shape == vb.shape, name
            np.testing.assert_allclose(va, vb, rtol=rtol, atol=atol, err_msg=name)


def compare(model: Any, law: Any, *, seed: int = 0, **kw: Any) -> Any:
    """Run the loop compiled and in NumPy (fresh generators of one seed); they agree."""
    tol = kw.pop("tol", {})
    bound = bind(model, law, rng=np.random.default_rng(seed), **kw)
    assert bound.compiled is not None, bound.compiled_note
    fast = simulate(model, law, fast=True, rng=np.random.default_rng(seed), **kw)
    slow = simulate(model, law, fast=False, rng=np.random.default_rng(seed), **kw)
    assert_same(fast, slow, **tol)
    return slow


def context(n_runs: int, n: int, m: int, dt: float) -> KernelContext:
    return KernelContext(
        n_runs=n_runs, dt=dt, u0=np.zeros((n_runs, m)), x0=np.zeros((n_runs, n)), rng=None
    )


# ---------------------------------------------------------------- 003's quadrotor

QDT = 0.02
QUAD = Quadrotor6DOF.preset("003")
Q_EQ, QU_EQ = QUAD.hover_state((0.0, 0.0, 1.0)), QUAD.hover_input()
Q_SYS = discretize(linearize(QUAD, operating_point(QUAD, Q_EQ, QU_EQ)), QDT)
Q_K = lqr(
    Q_SYS,
    np.diag([1.0] * 3 + [0.1] * 3 + [1.0] * 3 + [0.1] * 3),
    np.diag([1.0, 1000.0, 1000.0, 1000.0]),
).K
Q_RV = np.diag([2.5e-5] * 3 + [7.57e-5] * 3)  # sensors_004's variances
Q_QW = 1e-6 * np.eye(12)
Q_P0 = np.diag(np.array([0.05] * 6 + [0.02] * 3 + [0.05] * 3) ** 2)
Q_OPTS: dict[str, Any] = {"t_final": 1.0, "dt_law": QDT, "integrator": RK4(QDT / 4), "u0": QU_EQ}


def quad_x0(batch: bool) -> np.ndarray:
    """0.17 m from hover, or three different starts (a tilt, a roll-rate kick)."""
    x0 = Q_EQ.copy()
    x0[:3] += [0.1, -0.1, 0.1]
    if not batch:
        return x0
    X0 = np.tile(x0, (3, 1))
    X0[1, 6:9] += [0.05, -0.03, 0.1]
    X0[2, 9] = 0.3
    return X0


def quad_law(name: str, **opts: Any) -> OutputFeedback:
    f = FILTERS[name](QUAD, QDT, Q_QW, Q_RV, Q_EQ, Q_P0, **opts)
    return OutputFeedback(StateFeedback(Q_K, x_eq=Q_EQ, u_eq=QU_EQ), f)


@pytest.mark.parametrize("batch", [False, True], ids=["single", "batch"])
@pytest.mark.parametrize("name", ["ekf", "ukf"])
def test_filter_on_the_quadrotor_with_004_sensors(name: str, batch: bool) -> None:
    res = compare(QUAD, quad_law(name), x0=quad_x0(batch), sensors=sensors_004(), **Q_OPTS)
    assert res.estimates is not None and res.estimates.shape == res.x.shape
    assert res.outcome.status == "completed"
    # the filter follows the truth through the measurement noise (sigma 5e-3 m, 9e-3 rad)
    err = np.abs(res.estimates[-1] - res.x[-1])[..., [0, 1, 2, 6, 7, 8]]
    assert np.max(err) < 0.02


@pytest.mark.parametrize("name", ["ekf", "ukf"])
def test_filter_options_predictor_form_euler_and_held_disturbance(name: str) -> None:
    """The predictor form, a finer Euler prediction, a held disturbance and a subset of
    the outputs (the filter's model differs from the plant: a 20 g payload held)."""
    d = np.array([0.0, 0.0, 0.0, 0.02, 0.0, 0.0, 0.0])
    f = FILTERS[name](
        QUAD,
        QDT,
        Q_QW,
        Q_RV[1:, 1:],
        Q_EQ,
        Q_P0,
        outputs=("y", "z", "phi", "theta", "psi"),
        form="predictor",
        integrator=Euler(QDT / 2),
        d=d,
    )
    law = OutputFeedback(StateFeedback(Q_K, x_eq=Q_EQ, u_eq=QU_EQ), f, measured=(1, 2, 3, 4, 5))
    res = compare(QUAD, law, x0=quad_x0(True), sensors=sensors_004(), **Q_OPTS)
    assert res.outcome.status == "completed"


# ---------------------------------------------------------------- the wheel pendulum

PEND = WheelPendulum()
PDT = 0.01
P_OP = PEND.equilibrium("down-down")
P_K = lqr(discretize(linearize(PEND, P_OP), PDT), np.diag([1.0, 1.0, 0.1, 0.1]), [[0.1]]).K
P_SIGMA = 0.02  # rad, the encoders
P_QW = np.diag([1e-8, 1e-8, 1e-4, 1e-4])
P_P0 = np.diag([0.1, 0.1, 1.0, 1.0]) ** 2
P_OPTS: dict[str, Any] = {"t_final": 2.0, "dt_law": PDT, "integrator": RK4(PDT / 4)}


def pend_x0(batch: bool) -> np.ndarray:
    """The first arm released at 2.5 rad (large swings: the filters' nonlinear regime)."""
    x0 = np.array([2.5, 0.0, 0.0, 0.0])
    if not batch:
        return x0
    return np.array([x0, [1.5, 0.3, 0.0, 0.0], [-1.0, 0.5, 2.0, -1.0]])


@pytest.mark.parametrize("batch", [False, True], ids=["single", "batch"])
@pytest.mark.parametrize("name", ["ekf", "ukf"])
def test_filter_on_the_wheel_pendulum(name: str, batch: bool) -> None:
    f = FILTERS[name](PEND, PDT, P_QW, P_SIGMA**2 * np.eye(2), np.zeros(4), P_P0)
    law = OutputFeedback(StateFeedback(P_K), f)
    sensor = Sensor(("alpha", "beta"), noise_variance=[P_SIGMA**2] * 2)
    res = compare(PEND, law, seed=5, x0=pend_x0(batch), sensors=sensor, **P_OPTS)
    assert any(e.kind.startswith("saturation") for e in res.events)  # the torque bound was hit
    assert np.max(np.abs(res.x[..., 0])) > 1.0


# ---------------------------------------------------------------- no kernel: why


def test_the_filters_say_why_they_have_no_kernel() -> None:
    ctx = context(1, 12, 4, QDT)
    for name in FILTERS:
        dp = FILTERS[name](QUAD, QDT, Q_QW, Q_RV, Q_EQ, Q_P0, integrator=DormandPrince())
        assert "DormandPrince has no compiled kernel" in dp.compiled_kernel(ctx)
        bound = bind(QUAD, OutputFeedback(StateFeedback(Q_K), dp), x0=Q_EQ, **_short())
        assert bound.compiled is None and "DormandPrince" in bound.compiled_note

    class NoKernel(WheelPendulum):
        compiled_kernel = None

    for name in FILTERS:
        f = FILTERS[name](NoKernel(), PDT, P_QW, np.eye(2), np.zeros(4), P_P0)
        assert "no compiled kernel" in f.compiled_kernel(context(1, 4, 1, PDT))
    central = ExtendedKalmanFilter(QUAD, QDT, Q_QW, Q_RV, Q_EQ, Q_P0, linearization="central")
    assert "complex-step" in central.compiled_kernel(ctx)
    ekf = ExtendedKalmanFilter(QUAD, QDT, Q_QW, Q_RV, Q_EQ, Q_P0)
    k = ekf.compiled_kernel(context(3, 12, 4, QDT))
    assert k.state.shape == (3, 12 + 144)
    np.testing.assert_array_equal(k.state[2], np.concatenate([Q_EQ, Q_P0.ravel()]))


def _short() -> dict[str, Any]:
    return {"t_final": 2 * QDT, "dt_law": QDT, "u0": QU_EQ, "rng": np.random.default_rng(0)}


# ---------------------------------------------------------------- pendulum-swingup

# The swing phase is bit for bit the NumPy loop's (measured). After the hand-over the
# balancing law's kernels (StateFeedback, Observer, MPC) sum their products in loop order
# where NumPy calls BLAS (~1e-16 per step), and the capture transient near the unstable
# top (gains ~100) grows that to ~1e-12 on states of size 20 (measured 7e-13 with the
# LQR, 1.0e-12 with the MPC): an absolute tolerance of 1e-11.
SWING_TOL = {"rtol": TOL, "atol": 1e-11}


def swingup(controller: str) -> tuple[Any, Any, dict[str, Any]]:
    """The pendulum-swingup scenario's law and loop (as run_swingup builds them)."""
    from rotorlab.scenarios.pendulum import load_config
    from rotorlab.scenarios.swingup import _loop, swingup_law

    cfg = load_config()
    setup, law = swingup_law(controller, cfg)
    return setup, law, _loop(setup, cfg)


def check_swingup(controller: str) -> None:
    from rotorlab.laws.swingup import BALANCE
    from rotorlab.scenarios.swingup import _replay_modes

    setup, law, loop = swingup(controller)
    res = compare(setup.model, law, tol=SWING_TOL, **loop)
    modes, switches = _replay_modes(law, res)
    assert switches == 1 and modes[-1] == BALANCE  # captured, never handed back
    on = int(np.flatnonzero(modes == BALANCE)[0])
    assert np.all(np.isnan(res.estimates[: on + 1])) and not np.any(np.isnan(res.estimates[-1]))


def test_swingup_loop_of_the_scenario_lqr() -> None:
    check_swingup("lqr")


@pytest.mark.slow
def test_swingup_loop_of_the_scenario_mpc() -> None:
    check_swingup("mpc")


def test_swingup_batch_rows_are_the_single_runs() -> None:
    """A batch (noise-free encoders: no draws) whose runs hand over at different samples:
    each row equals its NumPy single run (the NumPy law takes one run at a time)."""
    from rotorlab.scenarios.swingup import _replay_modes

    setup, law, loop = swingup("lqr")
    loop = {**loop, "sensors": None, "t_final": 5.0}
    X0 = np.array([[0.0, 0.05, 0.0, 0.0], [0.0, -0.2, 0.0, 0.0]])
    bound = bind(setup.model, law, **{**loop, "x0": X0})
    assert bound.compiled is not None, bound.compiled_note
    batch = simulate(setup.model, law, fast=True, **{**loop, "x0": X0})
    hand = []
    for i in range(2):
        one = simulate(setup.model, law, fast=False, **{**loop, "x0": X0[i]})
        run = batch.run(i)
        assert run.outcome == one.outcome
        for name in ("x", "u_cmd", "u", "y", "estimates"):
            np.testing.assert_allclose(
                getattr(run, name), getattr(one, name), **SWING_TOL, err_msg=name
            )
        modes, switches = _replay_modes(law, one)
        assert switches == 1
        hand.append(int(np.argmax(modes == 1)))
    assert hand[0] != hand[1]
