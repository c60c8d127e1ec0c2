"""H-infinity synthesis: closed forms, python-control's hinfsyn (slycot SB10AD), cvxpy LMIs."""

from __future__ import annotations

import warnings

import control as ct
import cvxpy as cp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rotorlab.design import (
    HinfOutputFeedback,
    HinfStateFeedback,
    hinf_output_feedback,
    hinf_state_feedback,
    mixed_sensitivity_plant,
)
from rotorlab.errors import (
    ArgumentTypeError,
    DimensionError,
    DomainError,
    InfeasibleGammaError,
    NotDetectableError,
    NotStabilizableError,
    ParameterError,
)
from rotorlab.linear import StateSpace, hinf_norm, is_stable

pytest.importorskip("slycot")  # python-control's hinfsyn needs it (test extra)


# ----------------------------------------------------------------------------- helpers
def _scalar_sf_plant(a, b1, b2, c, d):
    """x' = a x + b1 w + b2 u, z = [c x; d u]; inputs [w, u]."""
    return StateSpace([[a]], [[b1, b2]], [[c], [0.0]], [[0.0, 0.0], [0.0, d]])


def _scalar_sf_optimum(a, b1, b2, c, d):
    """Optimal gamma of the scalar problem above (derivation in the test below)."""
    if a < 0:
        return abs(b1 * c * d) / np.sqrt(a * a * d * d + b2 * b2 * c * c)
    return abs(b1 * d / b2)


def _general_plant(rng, n, nw, nu, nz, ny, *, d22=True):
    """A random plant with D11 = 0 and general (scaled, cross-coupled) D12, D21, D22."""
    A = rng.standard_normal((n, n))
    B1 = rng.standard_normal((n, nw))
    B2 = rng.standard_normal((n, nu))
    C1 = rng.standard_normal((nz, n))
    C2 = rng.standard_normal((ny, n))
    D12 = rng.standard_normal((nz, nu))  # full column rank (nz >= nu) almost surely
    D21 = rng.standard_normal((ny, nw))  # full row rank (nw >= ny)
    D22 = rng.standard_normal((ny, nu)) if d22 else np.zeros((ny, nu))
    B = np.hstack([B1, B2])
    C = np.vstack([C1, C2])
    D = np.block([[np.zeros((nz, nw)), D12], [D21, D22]])
    return StateSpace(A, B, C, D)


def _to_ct(P: StateSpace):
    return ct.ss(P.A, P.B, P.C, P.D)


# ----------------------------------------------------------------------------- state feedback
@pytest.mark.parametrize("a", [-3.0, -0.5, 0.0, 0.7, 2.0])
def test_scalar_state_feedback_closed_form(a):
    # Closed loop with u = -k x: T_zw = [c; -d k] b1 / (s - a + b2 k), a first-order low-pass
    # whose peak is at w = 0:  f(k) = |b1| sqrt(c^2 + d^2 k^2) / (b2 k - a)  (b2 k > a).
    # f'(k) = 0  <=>  -a d^2 k - b2 c^2 = 0, so for a < 0:  k* = -b2 c^2 / (a d^2) and
    #   gamma* = |b1 c d| / sqrt(a^2 d^2 + b2^2 c^2);
    # for a >= 0 f decreases for all admissible k: gamma* = |b1| d / |b2| (k -> inf, not
    # attained). (Riccati check: X^2 (b2^2/d^2 - b1^2/gamma^2) - 2 a X - c^2 = 0 has a
    # stabilizing X >= 0 iff gamma > gamma*.)
    b1, b2, c, d = 1.5, 2.0, 3.0, 0.5
    gstar = _scalar_sf_optimum(a, b1, b2, c, d)
    r = hinf_state_feedback(_scalar_sf_plant(a, b1, b2, c, d), nu=1, rtol=1e-6)
    assert isinstance(r, HinfStateFeedback)
    # the iteration brackets the optimum: gamma_lower < gamma* <= gamma <= (1 + ~2 rtol)
    assert r.gamma_lower < gstar * (1 + 1e-12)
    assert gstar <= r.gamma <= gstar * (1 + 3e-6)
    k = float(r.K[0, 0])
    f = abs(b1) * np.sqrt(c * c + d * d * k * k) / (b2 * k - a)
    assert r.closed_loop_norm == pytest.approx(f, rel=1e-9)  # hinf_norm vs the formula
    assert r.closed_loop_norm <= r.gamma
    assert r.poles[0].real < 0 and r.poles[0] == pytest.approx(a - b2 * k)


def test_scalar_state_feedback_gain_tends_to_the_optimal_gain():
    a, b1, b2, c, d = -1.0, 1.0, 1.0, 2.0, 1.0
    r = hinf_state_feedback(_scalar_sf_plant(a, b1, b2, c, d), nu=1, rtol=1e-9)
    kstar = -b2 * c * c / (a * d * d)  # = 4
    # X - X* ~ sqrt(gamma - gamma*) at the square-root branch point: rtol 1e-9 -> ~1e-4
    assert r.K[0, 0] == pytest.approx(kstar, rel=1e-3)


def test_state_feedback_gamma_below_optimum_refused_above_accepted():
    a, b1, b2, c, d = 1.0, 1.0, 2.0, 1.0, 1.0
    P = _scalar_sf_plant(a, b1, b2, c, d)
    gstar = _scalar_sf_optimum(a, b1, b2, c, d)  # 0.5
    with pytest.raises(InfeasibleGammaError, match=r"smallest achievable gamma is about 0\.50"):
        hinf_state_feedback(P, nu=1, gamma=0.98 * gstar)
    r = hinf_state_feedback(P, nu=1, gamma=1.05 * gstar)
    assert r.gamma == 1.05 * gstar and r.gamma_lower == 0.0
    assert r.closed_loop_norm < r.gamma and is_stable(r.closed_loop)


def _sf_lmi_gamma(P: StateSpace, nu: int) -> float | None:
    """Optimal state-feedback gamma from the bounded-real LMI (Q = P^-1, Y = -K Q)."""
    n, nw = P.nstates, P.ninputs - nu
    A, B1, B2, C1, D12 = P.A, P.B[:, :nw], P.B[:, nw:], P.C, P.D[:, nw:]
    p = C1.shape[0]
    Q = cp.Variable((n, n), symmetric=True)
    Y = cp.Variable((nu, n))
    g = cp.Variable()
    M = cp.bmat(
        [
            [A @ Q + Q @ A.T + B2 @ Y + Y.T @ B2.T, B1, Q @ C1.T + Y.T @ D12.T],
            [B1.T, -g * np.eye(nw), np.zeros((nw, p))],
            [C1 @ Q + D12 @ Y, np.zeros((p, nw)), -g * np.eye(p)],
        ]
    )
    prob = cp.Problem(cp.Minimize(g), [Q >> 1e-9 * np.eye(n), 0.5 * (M + M.T) << 0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prob.solve(solver="CLARABEL")
    return float(g.value) if prob.status == "optimal" else None


def test_state_feedback_against_cvxpy_lmi():
    rng = np.random.default_rng(16)
    checked = 0
    for _ in range(10):
        n, nw, nu, nz = (int(v) for v in rng.integers(1, 4, size=4))
        A = rng.standard_normal((n, n))
        B = np.hstack([rng.standard_normal((n, nw)), rng.standard_normal((n, nu))])
        C1 = rng.standard_normal((nz + nu, n))  # cross term D12^T C1 != 0
        D12 = rng.standard_normal((nz + nu, nu))  # general scaling
        P = StateSpace(A, B, C1, np.hstack([np.zeros((nz + nu, nw)), D12]))
        r = hinf_state_feedback(P, nu=nu, rtol=1e-7)
        ref = _sf_lmi_gamma(P, nu)
        if ref is None:
            continue
        checked += 1
        # Clarabel's interior point stops at ~1e-8 gaps; measured agreement ~1e-6
        assert r.gamma == pytest.approx(ref, rel=1e-4)
        assert r.closed_loop_norm <= r.gamma
        assert np.all(r.poles.real < 0)
    assert checked >= 7


def test_state_feedback_closed_loop_matches_python_control():
    rng = np.random.default_rng(4)
    A = rng.standard_normal((4, 4))
    B = rng.standard_normal((4, 3))
    C = rng.standard_normal((3, 4))
    D = np.hstack([np.zeros((3, 1)), rng.standard_normal((3, 2))])
    P = StateSpace(A, B, C, D)
    r = hinf_state_feedback(P, nu=2)
    # python-control: the plant with y = x closed by the static u = -K x
    Pc = ct.ss(A, B, np.vstack([C, np.eye(4)]), np.vstack([D, np.zeros((4, 3))]))
    cl = Pc.lft(ct.ss(np.zeros((0, 0)), np.zeros((0, 4)), np.zeros((2, 0)), -r.K))
    assert ct.linfnorm(cl)[0] == pytest.approx(r.closed_loop_norm, rel=1e-8)
    assert r.states == P.states and r.inputs == P.inputs[1:]


# ----------------------------------------------------------------------- discrete state feedback
def _dsf_lmi_gamma(P: StateSpace, nu: int) -> float | None:
    """Optimal discrete state-feedback gamma from the discrete bounded-real LMI."""
    n, nw = P.nstates, P.ninputs - nu
    A, B1, B2, C1, D12 = P.A, P.B[:, :nw], P.B[:, nw:], P.C, P.D[:, nw:]
    p = C1.shape[0]
    Q = cp.Variable((n, n), symmetric=True)
    Y = cp.Variable((nu, n))
    g = cp.Variable()
    AQ, CQ = A @ Q + B2 @ Y, C1 @ Q + D12 @ Y
    M = cp.bmat(
        [
            [Q, AQ, B1, np.zeros((n, p))],
            [AQ.T, Q, np.zeros((n, nw)), CQ.T],
            [B1.T, np.zeros((nw, n)), g * np.eye(nw), np.zeros((nw, p))],
            [np.zeros((p, n)), CQ, np.zeros((p, nw)), g * np.eye(p)],
        ]
    )
    prob = cp.Problem(cp.Minimize(g), [Q >> 1e-9 * np.eye(n), 0.5 * (M + M.T) >> 0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prob.solve(solver="CLARABEL")
    return float(g.value) if prob.status == "optimal" else None


def test_discrete_state_feedback_against_cvxpy_lmi():
    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(6):
        n, nw, nu, nz = (int(v) for v in rng.integers(1, 4, size=4))
        A = 0.6 * rng.standard_normal((n, n))
        B = rng.standard_normal((n, nw + nu))
        C1 = rng.standard_normal((nz + nu, n))
        D12 = rng.standard_normal((nz + nu, nu))
        P = StateSpace(A, B, C1, np.hstack([np.zeros((nz + nu, nw)), D12]), dt=0.1)
        r = hinf_state_feedback(P, nu=nu, rtol=1e-7)
        assert r.closed_loop.dt == 0.1
        assert np.all(np.abs(r.poles) < 1.0)
        assert r.closed_loop_norm <= r.gamma
        ref = _dsf_lmi_gamma(P, nu)
        if ref is None:
            continue
        checked += 1
        assert r.gamma == pytest.approx(ref, rel=1e-4)  # measured agreement ~2e-6
    assert checked >= 5


def test_discrete_scalar_state_feedback_against_a_gain_scan():
    # x+ = a x + b1 w + b2 u, z = [c x; d u], u = -k x: T(z) = [c; -d k] b1 / (z - a + b2 k),
    # whose peak is at z = +1 or -1: |b1| sqrt(c^2 + d^2 k^2) / (1 - |a - b2 k|). The
    # optimal gamma is the minimum of that over the stabilizing k (a dense scan here).
    a, b1, b2, c, d = 1.2, 0.5, 1.0, 1.0, 0.3
    P = StateSpace([[a]], [[b1, b2]], [[c], [0.0]], [[0.0, 0.0], [0.0, d]], dt=0.05)
    r = hinf_state_feedback(P, nu=1, rtol=1e-8)
    k = np.linspace((a - 1) / b2, (a + 1) / b2, 400_001)[1:-1]
    f = abs(b1) * np.sqrt(c * c + d * d * k * k) / (1 - np.abs(a - b2 * k))
    assert r.gamma == pytest.approx(f.min(), rel=1e-6)  # scan step 5e-6 in k: error ~1e-9
    assert r.K[0, 0] == pytest.approx(k[np.argmin(f)], rel=1e-2)  # flat minimum
    with pytest.raises(InfeasibleGammaError):
        hinf_state_feedback(P, nu=1, gamma=0.99 * f.min())
    assert hinf_state_feedback(P, nu=1, gamma=1.01 * f.min()).closed_loop_norm < 1.01 * f.min()


# ----------------------------------------------------------------------------- output feedback
def test_output_feedback_against_hinfsyn_normalized():
    # the DGKF normalized case: z = [C1 x; u], y = C2 x + v, w = [d; v]
    rng = np.random.default_rng(1)
    # 8 plants: SB10AD takes 0.05-0.6 s on these but ~10 s on plants 10 and 11 of this seed
    for _ in range(8):
        n, nw, nu, nz, ny = (int(v) for v in rng.integers(1, 4, size=5))
        A = rng.standard_normal((n, n))
        B = np.hstack(
            [rng.standard_normal((n, nw)), np.zeros((n, ny)), rng.standard_normal((n, nu))]
        )
        C = np.vstack(
            [rng.standard_normal((nz, n)), np.zeros((nu, n)), rng.standard_normal((ny, n))]
        )
        D = np.zeros((nz + nu + ny, nw + ny + nu))
        D[nz : nz + nu, nw + ny :] = np.eye(nu)
        D[nz + nu :, nw : nw + ny] = np.eye(ny)
        P = StateSpace(A, B, C, D)
        r = hinf_output_feedback(P, ny=ny, nu=nu)
        _, _, gam, _ = ct.hinfsyn(_to_ct(P), ny, nu)
        # both iterate to ~1e-4; measured |ratio - 1| <= 1.7e-4 over 20 plants (ours is a
        # feasible level, so it lies above the optimum by up to ~2 rtol)
        assert r.gamma == pytest.approx(gam, rel=5e-4)
        assert r.closed_loop_norm <= r.gamma
        assert r.gamma_lower < r.gamma
        assert np.all(r.poles.real < 0)


def test_output_feedback_general_d12_d21_d22_against_hinfsyn():
    # scaled D12, D21, cross terms D12^T C1 != 0, B1 D21^T != 0 and D22 != 0: SB10AD
    # handles all of them, so its optimal gamma is a reference for our normalization
    rng = np.random.default_rng(7)
    done = 0
    for _ in range(12):
        n = int(rng.integers(1, 5))
        nu, ny = int(rng.integers(1, 3)), int(rng.integers(1, 3))
        nz, nw = nu + int(rng.integers(0, 2)), ny + int(rng.integers(0, 2))
        P = _general_plant(rng, n, nw, nu, nz, ny)
        try:
            _, _, gam, _ = ct.hinfsyn(_to_ct(P), ny, nu)
        except Exception:  # a random plant SB10AD refuses is no reference
            continue
        r = hinf_output_feedback(P, ny=ny, nu=nu)
        assert r.gamma == pytest.approx(gam, rel=5e-4)
        assert r.closed_loop_norm <= r.gamma
        # the closed loop rebuilt by python-control from our controller (positive feedback)
        Kc = ct.ss(r.controller.A, r.controller.B, r.controller.C, r.controller.D)
        cl = _to_ct(P).lft(Kc)
        assert ct.linfnorm(cl)[0] == pytest.approx(r.closed_loop_norm, rel=1e-6)
        assert np.all(np.linalg.eigvals(cl.A).real < 0)
        done += 1
    assert done >= 8


def test_output_feedback_not_better_than_state_feedback():
    rng = np.random.default_rng(11)
    P = _general_plant(rng, 3, 2, 1, 2, 1, d22=False)
    of = hinf_output_feedback(P, ny=1, nu=1)
    sf = hinf_state_feedback(P.select(outputs=P.outputs[:2]), nu=1)
    # measuring only y cannot do better than measuring the whole state
    assert of.gamma >= sf.gamma * (1 - 1e-4)


def test_output_feedback_gamma_below_refused_above_works():
    # python-control's hinfsyn example plant, with z = [x; u] (its z = x + u has a zero at
    # s = 0 on the u -> z path, which SB10AD and we both refuse; see below)
    P = StateSpace(
        [[1.0]],
        [[1.0, 0.0, 1.0]],
        [[1.0], [0.0], [1.0]],
        [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]],
    )
    r = hinf_output_feedback(P, ny=1, nu=1)
    gam = ct.hinfsyn(_to_ct(P), 1, 1)[2]
    assert r.gamma == pytest.approx(gam, rel=2e-4)
    # closed form: X = Y = (1 + sqrt(2 - g^-2)) / (1 - g^-2) (scalar Riccati 2 X + 1 -
    # (1 - g^-2) X^2 = 0), and the coupling X Y < g^2 is X < g, i.e.
    # 1 + sqrt(2 - g^-2) < g - 1/g, with equality at g = 1 + sqrt(3) = 2.7320508
    assert r.gamma == pytest.approx(1 + np.sqrt(3), rel=2e-4)
    assert r.gamma_lower < 1 + np.sqrt(3) <= r.gamma
    with pytest.raises(InfeasibleGammaError, match=r"about 2\.73"):
        hinf_output_feedback(P, ny=1, nu=1, gamma=2.6)
    ok = hinf_output_feedback(P, ny=1, nu=1, gamma=3.0)
    assert isinstance(ok, HinfOutputFeedback)
    assert ok.gamma == 3.0 and ok.closed_loop_norm < 3.0
    assert ok.controller.inputs == P.outputs[2:] and ok.controller.outputs == P.inputs[2:]
    assert ok.controller.states == ("x0_hat",)


# ----------------------------------------------------------------------------- refusals
def _normalized_scalar():
    # x' = x + w1 + u, z = [x; u], y = x + w2
    return StateSpace(
        [[1.0]],
        [[1.0, 0.0, 1.0]],
        [[1.0], [0.0], [1.0]],
        [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]],
    )


def test_regularity_condition_refused_like_sb10ad():
    # z = x + u: [[A - s, B2], [C1, D12]] = [[1 - s, 1], [1, 1]] is singular at s = 0
    P = StateSpace([[1.0]], [[0.0, 1.0]], [[1.0], [1.0]], [[0.0, 1.0], [1.0, 0.0]])
    with pytest.raises(DomainError, match=r"rank \[\[A - jwI, B2\], \[C1, D12\]\].*s = \[0\]"):
        hinf_output_feedback(P, ny=1, nu=1)
    with pytest.raises(Exception, match="full column rank"):
        ct.hinfsyn(_to_ct(P), 1, 1)  # SB10AD refuses it for the same reason


def test_discrete_regularity_on_the_unit_circle_refused():
    # x+ = 2 x + w + u, z = x + u: A - B2 D12^-1 C1 = 1, an invariant zero at z = 1
    P = StateSpace([[2.0]], [[1.0, 1.0]], [[1.0]], [[0.0, 1.0]], dt=0.1)
    with pytest.raises(DomainError, match=r"z = \[1\].*unit circle"):
        hinf_state_feedback(P, nu=1)


def test_filter_regularity_refused():
    # x' = u, z = [x; u], y = x + w: w does not reach the integrator (B1 = 0), so
    # [[A - s, B1], [C2, D21]] = [[-s, 0], [1, 1]] is singular at s = 0
    P = StateSpace(
        [[0.0]],
        [[0.0, 1.0]],
        [[1.0], [0.0], [1.0]],
        [[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]],
    )
    with pytest.raises(DomainError, match=r"\[\[A - jwI, B1\], \[C2, D21\]\]"):
        hinf_output_feedback(P, ny=1, nu=1)


def test_rank_and_structure_refusals():
    P = _normalized_scalar()
    D = P.D.copy()
    D[1, 2] = 0.0  # D12 = 0: u not penalized
    with pytest.raises(DomainError, match="D12"):
        hinf_output_feedback(P.replace(D=D), ny=1, nu=1)
    D = P.D.copy()
    D[2, 1] = 0.0  # D21 = 0: noise-free measurement
    with pytest.raises(DomainError, match="D21"):
        hinf_output_feedback(P.replace(D=D), ny=1, nu=1)
    D = P.D.copy()
    D[0, 0] = 0.3  # D11 != 0: output feedback handles it, state feedback refuses it
    with pytest.raises(DimensionError, match="D11"):
        hinf_state_feedback(P.replace(D=D).select(outputs=["y0", "y1"]), nu=1)


def test_stabilizability_and_detectability_refusals():
    P = _normalized_scalar()
    B = P.B.copy()
    B[0, 2] = 0.0  # u does not reach the unstable mode
    with pytest.raises(NotStabilizableError, match="B2"):
        hinf_output_feedback(P.replace(B=B), ny=1, nu=1)
    with pytest.raises(NotStabilizableError):
        hinf_state_feedback(P.replace(B=B).select(outputs=["y0", "y1"]), nu=1)
    C = P.C.copy()
    C[2, 0] = 0.0  # y does not see it
    with pytest.raises(NotDetectableError, match="C2"):
        hinf_output_feedback(P.replace(C=C), ny=1, nu=1)


def test_argument_refusals():
    P = _normalized_scalar()
    with pytest.raises(DimensionError, match="nu = 3"):
        hinf_output_feedback(P, ny=1, nu=3)
    with pytest.raises(DimensionError, match="ny = 0"):
        hinf_output_feedback(P, ny=0, nu=1)
    with pytest.raises(ArgumentTypeError):
        hinf_output_feedback(P, ny=1.0, nu=1)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="gamma must be > 0"):
        hinf_output_feedback(P, ny=1, nu=1, gamma=-1.0)
    with pytest.raises(ParameterError, match="rtol"):
        hinf_output_feedback(P, ny=1, nu=1, rtol=0.0)
    with pytest.raises(ArgumentTypeError):
        hinf_state_feedback(np.eye(2), nu=1)  # type: ignore[arg-type]


def test_results_are_frozen():
    r = hinf_state_feedback(_scalar_sf_plant(1.0, 1.0, 1.0, 1.0, 1.0), nu=1)
    with pytest.raises(ValueError):
        r.K[0, 0] = 1.0
    assert hinf_norm(r.closed_loop).value == pytest.approx(r.closed_loop_norm)


# ----------------------------------------------------------------------------- mixed sensitivity
def _ms_setup():
    # lightly damped second-order plant, low-pass W1 (performance up to ~1 rad/s),
    # static W2 (control effort), high-pass-like W3 = 50 / (s + 100) (roll-off)
    G = StateSpace(
        [[0.0, 1.0], [-2.0, -0.5]], [[0.0], [1.0]], [[1.0, 0.0]], inputs=["u"], outputs=["y"]
    )
    W1 = StateSpace([[-1e-3]], [[1.0]], [[0.5]])
    W3 = StateSpace([[-100.0]], [[1.0]], [[50.0]])
    return G, W1, W3


def _ct_ss(S: StateSpace):
    return ct.ss(S.A, S.B, S.C, S.D)


def test_mixed_sensitivity_plant_matches_augw():
    G, W1, W3 = _ms_setup()
    W2 = StateSpace([[-10.0]], [[1.0]], [[2.0]], [[0.1]])
    for kw, ref in [
        ({"W1": W1, "W2": W2, "W3": W3}, (W1, W2, W3)),
        ({"W1": W1, "W2": 0.1}, (W1, ct.tf(0.1, 1), None)),
        ({"W3": W3}, (None, None, W3)),
    ]:
        P = mixed_sensitivity_plant(G, **kw)
        args = [
            None if w is None else (w if not isinstance(w, StateSpace) else _ct_ss(w)) for w in ref
        ]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # python-control's augw uses its deprecated connect()
            Pc = ct.augw(_ct_ss(G), *args)
        assert P.ninputs == Pc.ninputs and P.noutputs == Pc.noutputs
        for w in [0.0, 0.3, 1.4, 10.0, 1e3]:
            ours = P.C @ np.linalg.solve(1j * w * np.eye(P.nstates) - P.A, P.B) + P.D
            theirs = ct.evalfr(Pc, 1j * w)
            assert np.allclose(ours, theirs, rtol=1e-12, atol=1e-12)  # same algebra
    P = mixed_sensitivity_plant(G, W1=W1, W2=0.1, W3=W3)
    assert P.inputs == ("y_ref", "u")
    assert P.outputs == ("z1_y0", "z2_0", "z3_y0", "e_y")
    assert P.states == ("x0", "x1", "W1_x0", "W3_x0")


def test_mixed_sensitivity_design_against_hinfsyn():
    G, W1, W3 = _ms_setup()
    P = mixed_sensitivity_plant(G, W1=W1, W2=0.1, W3=W3)
    r = hinf_output_feedback(P, ny=1, nu=1)
    gam = ct.hinfsyn(_ct_ss(P), 1, 1)[2]
    assert r.gamma == pytest.approx(gam, rel=5e-4)
    # the loop u = K (r - y): |W1 S|, |W2 K S|, |W3 T| all below gamma at every frequency
    K = r.controller
    for w in np.logspace(-3, 3, 200):
        s = 1j * w
        g = (G.C @ np.linalg.solve(s * np.eye(2) - G.A, G.B))[0, 0]
        k = (K.C @ np.linalg.solve(s * np.eye(K.nstates) - K.A, K.B))[0, 0]
        S = 1.0 / (1.0 + g * k)
        w1 = (W1.C @ np.linalg.solve(s * np.eye(1) - W1.A, W1.B))[0, 0]
        w3 = (W3.C @ np.linalg.solve(s * np.eye(1) - W3.A, W3.B))[0, 0]
        stack = np.array([w1 * S, 0.1 * k * S, w3 * g * k * S])
        assert np.linalg.norm(stack) <= r.gamma * (1 + 1e-9)


def test_mixed_sensitivity_refusals():
    G, W1, _ = _ms_setup()
    with pytest.raises(ParameterError, match="at least one"):
        mixed_sensitivity_plant(G)
    with pytest.raises(DimensionError, match="W2 must have 1 inputs"):
        mixed_sensitivity_plant(G, W2=StateSpace([[-1.0]], [[1.0, 1.0]], [[1.0]]))
    with pytest.raises(DomainError, match="same time domain"):
        mixed_sensitivity_plant(G, W1=W1.replace(A=[[0.5]], dt=0.1))
    # a proper W1 (nonzero D) gives D11 != 0, which hinf_output_feedback handles
    P = mixed_sensitivity_plant(G, W1=W1.replace(D=[[0.2]]), W2=0.1)
    assert np.any(P.D[:1, :1])
    r = hinf_output_feedback(P, ny=1, nu=1)
    assert r.gamma == pytest.approx(ct.hinfsyn(_ct_ss(P), 1, 1)[2], rel=5e-4)
    assert r.closed_loop_norm <= r.gamma


# ----------------------------------------------------------------------------- properties
@settings(derandomize=True, max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**31), n=st.integers(1, 4), nu=st.integers(1, 2), ny=st.integers(1, 2))
def test_properties_on_random_plants(seed, n, nu, ny):
    rng = np.random.default_rng(seed)
    P = _general_plant(rng, n, ny + 1, nu, nu + 1, ny)
    of = hinf_output_feedback(P, ny=ny, nu=nu, rtol=1e-3)
    # internally stable, the norm of the actual loop below the level, the level bracketed
    assert np.all(of.poles.real < 0)
    assert of.closed_loop_norm <= of.gamma
    assert hinf_norm(of.closed_loop).value == pytest.approx(of.closed_loop_norm, rel=1e-9)
    assert 0.0 < of.gamma_lower < of.gamma <= of.gamma_lower * (1 + 1e-3) ** 3
    with pytest.raises(InfeasibleGammaError):
        hinf_output_feedback(P, ny=ny, nu=nu, gamma=of.gamma_lower)
    # X, Y >= 0 and the coupling condition at the design level
    assert np.min(np.linalg.eigvalsh(of.X)) >= -1e-8 * max(1.0, np.max(np.abs(of.X)))
    assert np.min(np.linalg.eigvalsh(of.Y)) >= -1e-8 * max(1.0, np.max(np.abs(of.Y)))
    assert np.max(np.abs(np.linalg.eigvals(of.X @ of.Y))) < of.gamma**2
    # measuring the whole state cannot do worse than measuring y
    z = list(P.outputs[: P.noutputs - ny])
    sf = hinf_state_feedback(P.select(outputs=z), nu=nu, rtol=1e-3)
    assert sf.gamma <= of.gamma * (1 + 2e-3)
    assert sf.closed_loop_norm <= sf.gamma and np.all(sf.poles.real < 0)
