"""rotorlab.ident: excitation signals, experiments on a rig in simulation, the log CSV layout."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from rotorlab.errors import DimensionError, NonFiniteError, ParameterError
from rotorlab.ident import (
    ExperimentLog,
    LogFormatError,
    chirp,
    cosine,
    cosine_experiment,
    drop_test,
    encoders_002,
    input_experiment,
    prbs,
    read_log,
    run_experiment,
    simulate_experiment,
    steps,
    time_grid,
    write_log,
)
from rotorlab.ident.experiments import measure_log
from rotorlab.models import WheelPendulum
from rotorlab.sim import RK4


def test_cosine_and_grid() -> None:
    t = time_grid(1.0, 0.01)
    assert t.size == 101 and t[-1] == pytest.approx(1.0)
    np.testing.assert_allclose(cosine(t, frequency=7.0, amplitude=0.2), 0.2 * np.cos(7.0 * t))
    with pytest.raises(ParameterError, match="whole multiple"):
        time_grid(1.005, 0.01)
    with pytest.raises(ParameterError):
        cosine(t, frequency=-1.0)


def test_chirp_phase_is_the_integral_of_its_frequency() -> None:
    # independent closed form: phase(t) = w0 t + (w1 - w0) t^2 / (2 T) for a linear sweep
    t = time_grid(2.0, 0.001)
    w0, w1 = 2.0, 40.0
    expected = np.cos(w0 * t + (w1 - w0) * t**2 / (2 * 2.0))
    np.testing.assert_allclose(chirp(t, w0=w0, w1=w1), expected, atol=1e-9)
    log_sweep = chirp(t, w0=1.0, w1=10.0, method="logarithmic")
    assert log_sweep[0] == pytest.approx(1.0) and np.all(np.abs(log_sweep) <= 1.0 + 1e-12)
    with pytest.raises(ParameterError):
        chirp(t, w0=0.0, w1=10.0, method="logarithmic")


def test_prbs_is_a_maximum_length_sequence() -> None:
    order, hold = 7, 3
    period = (2**order - 1) * hold
    u = prbs(2 * period, amplitude=0.5, order=order, hold=hold)
    assert set(np.unique(u)) == {-0.5, 0.5}
    np.testing.assert_array_equal(u[:period], u[period:])  # periodic
    bits = u[:period:hold] > 0
    assert bits.sum() == 2 ** (order - 1)  # an m-sequence has one more 1 than 0
    # flat spectrum: circular autocorrelation of the +-1 bits is -1/N off zero lag
    b = np.where(bits, 1.0, -1.0)
    r = np.array([b @ np.roll(b, k) for k in range(1, b.size)]) / b.size
    np.testing.assert_allclose(r, -1.0 / b.size, atol=1e-12)


def test_steps() -> None:
    t = time_grid(3.0, 0.5)
    np.testing.assert_array_equal(
        steps(t, times=[1.0, 2.0], levels=[0.0, 1.0, -1.0]), [0, 0, 1, 1, -1, -1, -1]
    )
    with pytest.raises(DimensionError):
        steps(t, times=[1.0], levels=[0.0])
    with pytest.raises(ParameterError):
        steps(t, times=[2.0, 1.0], levels=[0.0, 1.0, 2.0])


def test_noise_free_experiment_matches_solve_ivp() -> None:
    """The log of a cosine experiment equals an independent ZOH integration (solve_ivp)."""
    model = WheelPendulum()
    exp = cosine_experiment(model, 7.0, amplitude=0.1, t_final=1.0)
    log = run_experiment(model, exp, integrator=RK4(exp.dt / 20))
    assert log.inputs == ("u",) and log.outputs == ("alpha", "beta")
    assert log.units["alpha"] == "rad" and log.units["u"] == "N m"
    x = exp.x0.copy()
    ref = [x[:2].copy()]
    for k in range(exp.u.shape[0] - 1):
        uk = exp.u[k]
        sol = solve_ivp(
            lambda _t, xx, uk=uk: model.f(xx, uk), (0, exp.dt), x, rtol=1e-11, atol=1e-13
        )
        x = sol.y[:, -1]
        ref.append(x[:2].copy())
    # RK4 at dt/20 = 0.5 ms against a 1e-11 adaptive solution: 1e-9 rad is far above
    # RK4's h^4 error on these ~0.1 rad signals and far below any identification effect
    np.testing.assert_allclose(log.y, np.array(ref), atol=1e-9)
    np.testing.assert_array_equal(log.u, exp.u)


def test_drop_test_and_input_experiment() -> None:
    model = WheelPendulum()
    exp = drop_test(model, [0.0, 0.5, 0.0, 0.0], t_final=2.0)
    assert np.all(exp.u == 0) and "beta = 0.5" in exp.description
    log = run_experiment(model, exp, integrator=RK4(0.0025))
    assert log.output("beta")[0] == 0.5
    # the free swing of the second arm: zero crossings every half period
    beta = log.output("beta")
    crossings = np.flatnonzero(np.diff(np.sign(beta)) != 0)
    period = 2 * np.mean(np.diff(log.t[crossings]))
    # linear small-angle estimate 2 pi sqrt(L2/g) of the default L2 = 0.09112 m: 0.606 s;
    # 0.5 rad swings run ~1.6 % slower (the pendulum's amplitude dependence) and the
    # coupling to the first arm shifts it too: 4 %
    assert period == pytest.approx(2 * math.pi * math.sqrt(model.params.L2 / 9.81), rel=0.04)
    with pytest.raises(DimensionError):
        input_experiment(model, np.zeros((10, 2)), dt=0.01, name="bad")
    with pytest.raises(DimensionError):
        drop_test(model, [0.0, 0.5])


def test_sensors_in_the_loop_equal_measure_log() -> None:
    """Open loop, measuring afterwards draws the same noise as measuring in the loop."""
    model = WheelPendulum()
    exp = cosine_experiment(model, 12.0, amplitude=0.1, t_final=0.5)
    sensor = encoders_002()
    a = run_experiment(model, exp, sensors=sensor, rng=np.random.default_rng(3))
    exact = run_experiment(model, exp)
    b = measure_log(exact, sensor, np.random.default_rng(3))
    np.testing.assert_array_equal(a.y, b.y)
    q = 2 * math.pi / 4096
    np.testing.assert_allclose(a.y / q, np.round(a.y / q), atol=1e-9)  # quantized
    assert 0 < np.std(a.y - exact.y) < 5e-3


def test_log_round_trip(tmp_path) -> None:
    model = WheelPendulum()
    log = run_experiment(model, cosine_experiment(model, 4.0, amplitude=0.1, t_final=0.2))
    path = write_log(log, tmp_path / "cos4.csv")
    text = path.read_text().splitlines()
    assert text[0] == "# rotorlab experiment log"
    assert "t [s],u [N m],alpha [rad],beta [rad]" in text
    back = read_log(path, inputs=("u",), outputs=("alpha", "beta"))
    np.testing.assert_array_equal(back.t, log.t)
    np.testing.assert_array_equal(back.y, log.y)
    assert back.name == "cos4" and back.meta["excitation"].startswith("cosine 4 rad/s")
    # columns in another order and extra columns are fine
    only_beta = read_log(path, inputs=("u",), outputs=("beta",))
    np.testing.assert_array_equal(only_beta.y[:, 0], log.output("beta"))


def _write(tmp_path, body: str) -> str:
    p = tmp_path / "log.csv"
    p.write_text(body)
    return str(p)


def test_log_reader_errors_say_what_and_where(tmp_path) -> None:
    io = {"inputs": ("u",), "outputs": ("alpha", "beta")}
    with pytest.raises(LogFormatError, match=r"missing column\(s\) \['beta'\]"):
        read_log(_write(tmp_path, "t [s],u [N m],alpha [rad]\n0,0,0\n0.01,0,0\n"), **io)
    with pytest.raises(NonFiniteError, match=r"data row 1 \(line 4\) at t = 0.01"):
        read_log(
            _write(tmp_path, "# name: x\nt [s],u,alpha,beta\n0,0,0,0\n0.01,0,nan,0\n0.02,0,0,0\n"),
            **io,
        )
    with pytest.raises(NonFiniteError, match="data row 1"):
        read_log(_write(tmp_path, "t [s],u,alpha,beta\n0,0,0,0\n0.01,0,,0\n0.02,0,0,0\n"), **io)
    with pytest.raises(NonFiniteError, match=r"data row 1 \(line 4\)"):  # blank lines skipped
        read_log(_write(tmp_path, "t [s],u,alpha,beta\n0,0,0,0\n\n0.01,0,,0\n"), **io)
    with pytest.raises(LogFormatError, match=r"not strictly increasing at data row 2 \(line 4\)"):
        read_log(_write(tmp_path, "t,u,alpha,beta\n0,0,0,0\n0.02,0,0,0\n0.01,0,0,0\n"), **io)
    with pytest.raises(LogFormatError, match="line 3: 'abc' is not a number"):
        read_log(_write(tmp_path, "t,u,alpha,beta\n0,0,0,0\n0.01,abc,0,0\n"), **io)
    with pytest.raises(LogFormatError, match="in \\[deg\\] but the rig expects \\[rad\\]"):
        read_log(
            _write(tmp_path, "t [s],u [N m],alpha [deg],beta [rad]\n0,0,0,0\n0.01,0,0,0\n"),
            **io,
            units={"alpha": "rad", "beta": "rad", "u": "N m"},
        )
    with pytest.raises(LogFormatError, match="first column must be the time"):
        read_log(_write(tmp_path, "u,t,alpha,beta\n0,0,0,0\n0,0.01,0,0\n"), **io)
    with pytest.raises(LogFormatError, match="3 fields"):
        read_log(_write(tmp_path, "t,u,alpha,beta\n0,0,0,0\n0.01,0,0\n"), **io)
    with pytest.raises(LogFormatError, match="does not exist"):
        read_log(tmp_path / "nope.csv", **io)


def test_log_object_checks() -> None:
    t = np.array([0.0, 0.01, 0.02])
    with pytest.raises(DimensionError):
        ExperimentLog(t, np.zeros((3, 1)), np.zeros((3, 2)), ("u",), ("alpha",))
    with pytest.raises(NonFiniteError, match="data row 2"):
        ExperimentLog(t, np.zeros((3, 1)), np.array([0, 0, np.nan]), ("u",), ("alpha",))
    u = np.zeros((3, 1))
    ExperimentLog(t, u, np.zeros((3, 1)), ("u",), ("alpha",))
    assert u.flags.writeable  # the caller's arrays are copied, not frozen


def test_simulate_experiment_is_run_experiment_compiled() -> None:
    """The compiled fixed-step log equals run_experiment with RK4(dt / substeps), bit for
    bit (the same RK4 arithmetic in the same order), a drop test and a cosine."""
    model = WheelPendulum()
    for exp in (
        drop_test(model, [0.0, 0.5, 0.0, 0.0], t_final=1.0),
        cosine_experiment(model, 12.0, amplitude=0.1, t_final=1.0),
    ):
        a = run_experiment(model, exp, integrator=RK4(exp.dt / 4))
        b = simulate_experiment(model, exp, substeps=4)
        np.testing.assert_array_equal(a.y, b.y)
        np.testing.assert_array_equal(a.u, b.u)
        np.testing.assert_array_equal(a.t, b.t)
        assert (a.inputs, a.outputs, dict(a.units), dict(a.meta)) == (
            b.inputs, b.outputs, dict(b.units), dict(b.meta)
        )  # fmt: skip
