"""Glover-McFarlane H-infinity loop shaping: closed forms, the general four-block
synthesis of hinf_output_feedback (an independent algorithm), python-control's loops."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest

from rotorlab.design import HinfLoopShaping, hinf_loop_shaping, hinf_output_feedback
from rotorlab.errors import DimensionError, DomainError, NotDetectableError, ParameterError
from rotorlab.linear import StateSpace, frequency_response

pytest.importorskip("slycot")  # python-control's linfnorm (test extra)


def _four_block(G: StateSpace) -> StateSpace:
    """Inputs [w1, w2, u], outputs [v, u, v]: v = w1 + G (u + w2), the loop z = [v; u]
    has T = [I; K] (I - G K)^-1 [I, G] under u = K v (positive feedback)."""
    A, B, C, D = G.A, G.B, G.C, G.D
    n, nu, ny = G.nstates, G.ninputs, G.noutputs
    return StateSpace(
        A,
        np.hstack([np.zeros((n, ny)), B, B]),
        np.vstack([C, np.zeros((nu, n)), C]),
        np.block(
            [
                [np.eye(ny), D, D],
                [np.zeros((nu, ny)), np.zeros((nu, nu)), np.eye(nu)],
                [np.eye(ny), D, D],
            ]
        ),
    )


def _ct(S: StateSpace):
    return ct.ss(S.A, S.B, S.C, S.D)


@pytest.mark.parametrize("a", [-2.0, 0.0, 1.5])
@pytest.mark.parametrize("b", [0.5, 3.0])
def test_first_order_closed_form(a, b):
    # G = b / (s - a): X solves 2 a X - b^2 X^2 + 1 = 0, Z solves 2 a Z - Z^2 + b^2 = 0,
    # so X = (a + r) / b^2, Z = a + r with r = sqrt(a^2 + b^2), and
    # gamma_min = sqrt(1 + X Z) = sqrt(1 + (a + r)^2 / b^2). G = 1/s: sqrt 2 (the classic
    # b_opt = 1/sqrt 2 of the integrator).
    r = np.hypot(a, b)
    res = hinf_loop_shaping(StateSpace([[a]], [[b]], [[1.0]]))
    assert isinstance(res, HinfLoopShaping)
    assert res.X[0, 0] == pytest.approx((a + r) / b**2, rel=1e-12)
    assert res.Z[0, 0] == pytest.approx(a + r, rel=1e-12)
    gmin = np.sqrt(1 + (a + r) ** 2 / b**2)
    assert res.gamma_min == pytest.approx(gmin, rel=1e-12)
    assert res.epsilon_max == pytest.approx(1 / gmin, rel=1e-12)
    assert res.gamma == pytest.approx(1.1 * gmin, rel=1e-12)
    # the actual loop: margin between 1 / gamma and the optimum
    assert 1 / res.gamma <= res.epsilon <= res.epsilon_max
    cl = _ct(_four_block(res.shaped_plant)).lft(_ct(res.controller))
    assert 1 / ct.linfnorm(cl)[0] == pytest.approx(res.epsilon, rel=1e-8)


def test_integrator_closed_form():
    res = hinf_loop_shaping(StateSpace([[0.0]], [[1.0]], [[1.0]]), factor=1.5)
    assert res.gamma_min == pytest.approx(np.sqrt(2), rel=1e-12)
    assert res.gamma == pytest.approx(1.5 * np.sqrt(2), rel=1e-12)


def test_random_plants_against_the_general_four_block_synthesis():
    # gamma_min in closed form against the gamma-iteration of hinf_output_feedback on the
    # four-block plant (D11 = [[I, D], [0, 0]] != 0: its general formulas), with D = 0 and
    # D != 0; the controller's loop rebuilt and measured by python-control
    rng = np.random.default_rng(2)
    for k in range(6):
        n, nu, ny = int(rng.integers(1, 5)), int(rng.integers(1, 3)), int(rng.integers(1, 3))
        A = rng.standard_normal((n, n))
        B = rng.standard_normal((n, nu))
        C = rng.standard_normal((ny, n))
        D = rng.standard_normal((ny, nu)) if k % 2 else np.zeros((ny, nu))
        G = StateSpace(A, B, C, D)
        res = hinf_loop_shaping(G)
        o = hinf_output_feedback(_four_block(G), ny=ny, nu=nu, rtol=1e-5)
        # the optimum lies in (gamma_lower, gamma]; gamma_lower is within 1e-5, gamma within
        # ~2e-5 above it, except where the central controller is ill-conditioned close to
        # the optimum and the verification raises gamma (the plant with gamma_min = 218:
        # 1.5e-4)
        assert o.gamma_lower <= res.gamma_min * (1 + 1e-9) <= o.gamma * (1 + 2e-9)
        assert res.gamma_min == pytest.approx(o.gamma_lower, rel=1.1e-5)
        assert res.gamma_min == pytest.approx(o.gamma, rel=3e-4)
        Kc = _ct(res.controller)
        cl = _ct(_four_block(G)).lft(Kc)
        assert np.all(np.linalg.eigvals(cl.A).real < 0)
        assert 1 / ct.linfnorm(cl)[0] == pytest.approx(res.epsilon, rel=1e-8)
        assert 1 / res.gamma <= res.epsilon <= res.epsilon_max
        # feedback(G, K, +1) is stable: the loop the user closes
        assert np.all(ct.feedback(_ct(G), Kc, sign=1).poles().real < 0)


def test_weights_shape_the_loop():
    # a lightly damped plant; W1 = (s + 1) / s (integral action), W2 = 10 / (s + 10)
    # (sensor roll-off)
    G = StateSpace(
        [[0.0, 1.0], [-4.0, -0.4]], [[0.0], [4.0]], [[1.0, 0.0]], inputs=["u"], outputs=["y"]
    )
    W1 = StateSpace([[0.0]], [[1.0]], [[1.0]], [[1.0]])
    W2 = StateSpace([[-10.0]], [[1.0]], [[10.0]])
    res = hinf_loop_shaping(G, W1=W1, W2=W2)
    Gs, Ks, K = res.shaped_plant, res.shaped_controller, res.controller
    assert Gs.states == ("W1_x0", "x0", "x1", "W2_x0")
    assert K.inputs == ("y",) and K.outputs == ("u",)
    for w in [0.01, 0.3, 2.0, 30.0]:
        s = 1j * w
        g = frequency_response(G, w)[0, 0]
        w1, w2 = (s + 1) / s, 10 / (s + 10)
        assert frequency_response(Gs, w)[0, 0] == pytest.approx(w2 * g * w1, rel=1e-12)
        k = frequency_response(K, w)[0, 0]
        assert k == pytest.approx(w1 * frequency_response(Ks, w)[0, 0] * w2, rel=1e-10)
    # K holds W1's integrator: the loop gain grows as 1/w at low frequency, and the loop
    # feedback(G, K, +1) is stable
    lg = [
        abs(frequency_response(G, w)[0, 0] * frequency_response(K, w)[0, 0]) for w in (1e-3, 1e-4)
    ]
    assert lg[1] == pytest.approx(10 * lg[0], rel=1e-3) and lg[0] > 100
    assert np.all(ct.feedback(_ct(G), _ct(K), sign=1).poles().real < 0)
    # static weights are numbers times I
    r2 = hinf_loop_shaping(G, W1=2.0)
    assert frequency_response(r2.shaped_plant, 1.0)[0, 0] == pytest.approx(
        2 * frequency_response(G, 1.0)[0, 0], rel=1e-12
    )


def test_refusals():
    G = StateSpace([[0.0]], [[1.0]], [[1.0]])
    with pytest.raises(DomainError, match="continuous"):
        hinf_loop_shaping(G.replace(A=[[0.5]], dt=0.1))
    with pytest.raises(ParameterError, match="factor"):
        hinf_loop_shaping(G, factor=1.0)
    with pytest.raises(DimensionError, match="W1 must be square"):
        hinf_loop_shaping(G, W1=StateSpace([[-1.0]], [[1.0, 1.0]], [[1.0]]))
    # W1 = 1/s against the plant's zero at s = 0: y does not see W1's integrator
    Gz = StateSpace([[-1.0]], [[1.0]], [[-1.0]], [[1.0]])  # s / (s + 1)
    with pytest.raises(NotDetectableError, match="not detectable"):
        hinf_loop_shaping(Gz, W1=StateSpace([[0.0]], [[1.0]], [[1.0]]))
