"""SimResult: accessors, lossless CSV and .npz round trips, batches, validation."""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pytest

from rotorlab.design import kalman, lqr
from rotorlab.errors import DimensionError, InvalidNamesError, InvalidOptionError
from rotorlab.laws import OutputFeedback, StateFeedback, SteadyStateKalman
from rotorlab.linear import StateSpace, discretize
from rotorlab.models import Model, Params
from rotorlab.sim import Event, Outcome, SimResult, StateBounds, StepReference, simulate


class _NoParams(Params):
    pass


class Cart(Model):
    """Double integrator with a force bound; outputs position only."""

    states: ClassVar[tuple[str, ...]] = ("pos", "vel")
    inputs: ClassVar[tuple[str, ...]] = ("force",)
    outputs: ClassVar[tuple[str, ...]] = ("pos",)
    disturbances: ClassVar[tuple[str, ...]] = ("push",)
    params_type: ClassVar[type[Params]] = _NoParams
    units: ClassVar[dict[str, str]] = {"pos": "m", "vel": "m/s", "force": "N", "push": "N"}

    def f(self, x: Any, u: Any, d: Any = None, p: Any = None) -> np.ndarray:
        acc = u[..., 0] + (0.0 if d is None else d[..., 0])
        return np.stack([x[..., 1], acc + 0.0 * x[..., 0]], axis=-1)

    def h(self, x: Any, u: Any, p: Any = None) -> np.ndarray:
        return x[..., :1].copy()

    @property
    def input_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array([-0.8]), np.array([0.8])


def cart_law() -> OutputFeedback:
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    sysd = discretize(StateSpace(A, [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]]), 0.05, "zoh")
    K = lqr(sysd, np.eye(2), np.array([[1.0]])).K
    est = SteadyStateKalman.from_design(sysd, kalman(sysd, np.eye(2), [[1e-2]]), "predictor")
    return OutputFeedback(StateFeedback(K, Nx=np.array([[1.0], [0.0]])), est)


def run(x0: Any, t_final: float = 2.0) -> SimResult:
    return simulate(
        Cart(),
        cart_law(),
        x0=x0,
        t_final=t_final,
        dt_law=0.05,
        reference=StepReference([0.0, 0.5], [[1.0 / 3.0], [2.0]]),
        stop=StateBounds(upper={"pos": 2.5}),
    )


def assert_same(a: SimResult, b: SimResult) -> None:
    for name in ("t", "x", "y", "y_true", "u_cmd", "u", "r", "d", "estimates"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))  # bitwise: lossless
    for g in ("states", "inputs", "outputs", "measurements", "disturbances", "references"):
        assert getattr(a, g) == getattr(b, g)
    assert a.estimate_names == b.estimate_names
    assert a.units == b.units
    assert a.events == b.events
    assert a.outcome == b.outcome and a.outcomes == b.outcomes and a.lengths == b.lengths


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_single_run_round_trip_is_lossless(tmp_path: Path, suffix: str) -> None:
    res = run([0.0, 0.0])
    assert any(e.kind == "saturation onset" for e in res.events)
    assert any(e.kind == "reference step" for e in res.events)
    path = tmp_path / f"run{suffix}"
    (res.to_csv if suffix == ".csv" else res.to_npz)(path)
    assert_same(SimResult.load(path), res)


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_batch_round_trip_keeps_nan_tails_and_outcomes(tmp_path: Path, suffix: str) -> None:
    res = run([[0.0, 0.0], [2.4, 3.0], [-1.0, 0.5]])
    assert res.outcomes[1].status == "diverged" and res.outcomes[0].ok
    assert np.isnan(res.x[-1, 1]).all()
    path = tmp_path / f"batch{suffix}"
    (res.to_csv if suffix == ".csv" else res.to_npz)(path)
    back = SimResult.load(path)
    assert_same(back, res)
    assert_same(back.run(1), res.run(1))


def test_csv_header_has_names_and_units(tmp_path: Path) -> None:
    res = run([0.0, 0.0], t_final=0.1)
    path = tmp_path / "r.csv"
    res.to_csv(path)
    head = path.read_text().splitlines()[1].split(",")
    assert head[:3] == ["t [s]", "x.pos [m]", "x.vel [m/s]"]
    assert "u.force [N]" in head and "u_cmd.force [N]" in head and "d.push [N]" in head
    # the estimator's state names (StateSpace defaults x0, x1) take the states' units by position
    assert "estimates.x0 [m]" in head and "estimates.x1 [m/s]" in head


def test_accessors() -> None:
    res = run([0.0, 0.0])
    np.testing.assert_array_equal(res.state("vel"), res.x[:, 1])
    np.testing.assert_array_equal(res.input("force"), res.u[:, 0])
    np.testing.assert_array_equal(res.output("pos"), res.y_true[:, 0])
    np.testing.assert_array_equal(res.measurement("pos"), res.y[:, 0])
    np.testing.assert_array_equal(res.estimate("x1"), res.estimates[:, 1])  # type: ignore[index]
    assert np.max(np.abs(res.input("force"))) <= 0.8
    with pytest.raises(InvalidNamesError, match=r"no state named 'speed'.*\['pos', 'vel'\]"):
        res.state("speed")
    with pytest.raises(DimensionError, match="needs a batch"):
        res.run(0)


def test_validation() -> None:
    with pytest.raises(InvalidOptionError, match="status"):
        Outcome("exploded", "", 0.0)
    with pytest.raises(InvalidOptionError, match="kind"):
        Event(0.0, "")
    res = run([0.0, 0.0], t_final=0.1)
    kw = {
        g: getattr(res, g)
        for g in (
            "t",
            "y",
            "y_true",
            "u_cmd",
            "u",
            "r",
            "d",
            "estimates",
            "states",
            "inputs",
            "outputs",
            "measurements",
            "disturbances",
            "references",
            "estimate_names",
            "units",
            "events",
            "outcome",
        )
    }
    with pytest.raises(DimensionError, match=r"x must have shape \(3, \[N,\] 2\)"):
        SimResult(x=np.zeros((3, 5)), **kw)
    with pytest.raises(InvalidOptionError, match=r"\.npz or \.csv"):
        SimResult.load("result.txt")


@pytest.mark.parametrize(
    "name", ["EagleQuadcopter", "Helicopter3DOF", "Quadrotor6DOF", "WheelPendulum"]
)
def test_every_model_signal_has_a_unit(name):
    """Units live with the models (``Model.units``) and reach every result column."""
    import rotorlab.models as models

    cls = getattr(models, name)
    signals = (*cls.states, *cls.inputs, *cls.outputs, *cls.disturbances)
    assert {s for s in signals if not cls.units.get(s)} == set()
