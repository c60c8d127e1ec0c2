"""H-infinity output feedback with D11 != 0 and for discrete plants: cvxpy LMIs
(Gahinet and Apkarian 1994), python-control's hinfsyn (SB10AD) on the bilinear
equivalent, SLICOT's discrete SB10DD, closed forms, a sampled mixed-sensitivity design."""

from __future__ import annotations

import warnings

import control as ct
import cvxpy as cp
import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from rotorlab.design import hinf_output_feedback, mixed_sensitivity_plant
from rotorlab.errors import DomainError, InfeasibleGammaError, NotDetectableError
from rotorlab.linear import StateSpace, discretize, hinf_norm

slycot = pytest.importorskip("slycot")  # SB10AD / SB10DD (test extra)


# ----------------------------------------------------------------------------- helpers
def _random_plant(rng, n, nw, nu, nz, ny, dt=None):
    """A random generalized plant with every D block nonzero (D11 included)."""
    A = rng.standard_normal((n, n))
    if dt is not None:  # spectral radius spread around 1: stable and unstable plants
        A *= rng.uniform(0.3, 1.5) / max(1e-3, np.max(np.abs(np.linalg.eigvals(A))))
    B = rng.standard_normal((n, nw + nu))
    C = rng.standard_normal((nz + ny, n))
    D = rng.standard_normal((nz + ny, nw + nu))
    return StateSpace(A, B, C, D, dt)


def _dims(rng):
    n = int(rng.integers(1, 5))
    nu, ny = int(rng.integers(1, 3)), int(rng.integers(1, 3))
    # nz > nu and nw > ny: z has a part u cannot reach, w a part y does not see
    return n, ny + int(rng.integers(1, 3)), nu, nu + int(rng.integers(1, 3)), ny


def _blocks(P: StateSpace, nu: int, ny: int):
    nw, nz = P.ninputs - nu, P.noutputs - ny
    B1, B2 = P.B[:, :nw], P.B[:, nw:]
    C1, C2 = P.C[:nz], P.C[nz:]
    return P.A, B1, B2, C1, C2, P.D[:nz, :nw], P.D[:nz, nw:], P.D[nz:, :nw]


def _lmi_gamma(P: StateSpace, nu: int, ny: int) -> float | None:
    """Optimal output-feedback gamma from the LMIs of Gahinet and Apkarian (1994),
    theorem 4.3 (continuous) and 5.3 (discrete): symmetric R, S with [[R, I], [I, S]] >= 0
    and the bounded-real inequalities projected on the null spaces of [B2^T, D12^T] and
    [C2, D21]."""
    A, B1, B2, C1, C2, D11, D12, D21 = _blocks(P, nu, ny)
    n, nw, nz = A.shape[0], B1.shape[1], C1.shape[0]
    WR = sla.block_diag(sla.null_space(np.hstack([B2.T, D12.T])), np.eye(nw))
    WS = sla.block_diag(sla.null_space(np.hstack([C2, D21])), np.eye(nz))
    R = cp.Variable((n, n), symmetric=True)
    S = cp.Variable((n, n), symmetric=True)
    g = cp.Variable()
    Iw, Iz = np.eye(nw), np.eye(nz)
    if P.dt is None:
        MR = cp.bmat(
            [[A @ R + R @ A.T, R @ C1.T, B1], [C1 @ R, -g * Iz, D11], [B1.T, D11.T, -g * Iw]]
        )
        MS = cp.bmat(
            [[A.T @ S + S @ A, S @ B1, C1.T], [B1.T @ S, -g * Iw, D11.T], [C1, D11, -g * Iz]]
        )
    else:
        MR = cp.bmat(
            [
                [A @ R @ A.T - R, A @ R @ C1.T, B1],
                [C1 @ R @ A.T, -g * Iz + C1 @ R @ C1.T, D11],
                [B1.T, D11.T, -g * Iw],
            ]
        )
        MS = cp.bmat(
            [
                [A.T @ S @ A - S, A.T @ S @ B1, C1.T],
                [B1.T @ S @ A, -g * Iw + B1.T @ S @ B1, D11.T],
                [C1, D11, -g * Iz],
            ]
        )
    cons = [
        WR.T @ (0.5 * (MR + MR.T)) @ WR << 0,
        WS.T @ (0.5 * (MS + MS.T)) @ WS << 0,
        cp.bmat([[R, np.eye(n)], [np.eye(n), S]]) >> 0,
    ]
    prob = cp.Problem(cp.Minimize(g), cons)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prob.solve(solver="CLARABEL")
    return float(g.value) if prob.status == "optimal" else None


def _brl_gamma(cl: StateSpace) -> float:
    """Smallest gamma of the discrete bounded-real lemma: X > 0 with
    [[A^T X A - X, A^T X B, C^T], [B^T X A, B^T X B - g I, D^T], [C, D, -g I]] <= 0."""
    A, B, C, D = cl.A, cl.B, cl.C, cl.D
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    X = cp.Variable((n, n), symmetric=True)
    g = cp.Variable()
    M = cp.bmat(
        [
            [A.T @ X @ A - X, A.T @ X @ B, C.T],
            [B.T @ X @ A, B.T @ X @ B - g * np.eye(m), D.T],
            [C, D, -g * np.eye(p)],
        ]
    )
    prob = cp.Problem(cp.Minimize(g), [X >> 1e-9 * np.eye(n), 0.5 * (M + M.T) << 0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prob.solve(solver="CLARABEL")
    # near-optimal closed loops have poles at |z| ~ 0.9999: Clarabel may flag its answer
    # inaccurate (measured 4e-6 relative to hinf_norm then)
    assert prob.status in ("optimal", "optimal_inaccurate")
    return float(g.value)


def _sb10dd_achieves(P: StateSpace, nu: int, ny: int, gamma: float) -> bool:
    """Whether SLICOT's discrete SB10DD returns a controller at ``gamma`` whose closed loop
    is stable with norm <= gamma. (SB10DD raises below the optimum, but close to it it can
    also return a controller that misses the level: seed 85970 of the property test below,
    at 0.999 times our gamma_lower, gave a closed loop of norm 1.003 times that level.)"""
    dt = P.dt
    try:
        out = slycot.sb10dd(P.nstates, P.ninputs, P.noutputs, nu, ny, gamma, P.A, P.B, P.C, P.D)
    except Exception:  # SlycotArithmeticError (info 1-9): not achievable at this gamma
        return False
    cl = _ct(P).lft(ct.ss(out[1], out[2], out[3], out[4], dt))
    if np.max(np.abs(np.linalg.eigvals(cl.A))) >= 1.0:
        return False
    return bool(ct.linfnorm(cl)[0] <= gamma)


def _ct(P: StateSpace):
    return ct.ss(P.A, P.B, P.C, P.D, 0 if P.dt is None else P.dt)


# ----------------------------------------------------------------------------- D11 != 0
def test_continuous_d11_against_lmi_and_sb10ad_controller():
    rng = np.random.default_rng(23)
    for _ in range(6):
        n, nw, nu, nz, ny = _dims(rng)
        P = _random_plant(rng, n, nw, nu, nz, ny)
        r = hinf_output_feedback(P, ny=ny, nu=nu)
        ref = _lmi_gamma(P, nu, ny)
        assert ref is not None
        # ours is a feasible level <= (1 + ~2e-4) above the optimum; Clarabel's gap ~1e-7
        assert r.gamma == pytest.approx(ref, rel=3e-4)
        assert r.gamma_lower < ref * (1 + 1e-6)
        assert r.closed_loop_norm <= r.gamma
        assert np.any(r.controller.D)  # with D11 != 0 the central controller is proper
        # python-control closes the loop with our controller: same norm, stable
        K = r.controller
        cl = _ct(P).lft(ct.ss(K.A, K.B, K.C, K.D))
        assert np.all(np.linalg.eigvals(cl.A).real < 0)
        assert ct.linfnorm(cl)[0] == pytest.approx(r.closed_loop_norm, rel=1e-6)
        # SB10AD (python-control 0.10.2, slycot 0.7.1) is no reference with D11 != 0: on
        # plants 1 and 2 of this seed it reports gamma 0.487 and 0.069, below the D11 bounds
        # 1.58 and 2.13 that no controller beats (ours: 1.808, 2.169), and its controllers'
        # loops have norms up to 5.6 times its gamma (638 for 113 on plant 6). Its loop can
        # still be no better than the optimum:
        Ks = ct.hinfsyn(_ct(P), ny, nu)[0]
        assert ct.linfnorm(_ct(P).lft(Ks))[0] >= r.gamma_lower


@pytest.mark.parametrize("dt", [None, 0.1])
def test_d11_edge_shapes_against_lmi(dt):
    # the partition's empty blocks: nz = nu (no z1: D1111, D1112 empty) or nw = ny (no w1).
    # Seed 47: Clarabel solves all 8 LMIs (on seeds 44-46 it gave up on 8 of 24; ours
    # matched the other 16 to <= 8.3e-5)
    rng = np.random.default_rng(47)
    checked = 0
    for nw, nu, nz, ny in [(2, 1, 1, 1), (1, 1, 2, 1), (2, 2, 2, 1), (2, 1, 3, 2)]:
        P = _random_plant(rng, int(rng.integers(1, 4)), nw, nu, nz, ny, dt=dt)
        r = hinf_output_feedback(P, ny=ny, nu=nu)
        assert r.closed_loop_norm <= r.gamma
        ref = _lmi_gamma(P, nu, ny)
        if ref is None:  # Clarabel gives up on some of these shapes
            continue
        # Clarabel's optimum is itself off by up to ~1e-4 on these (once below ours, which
        # a verified closed loop attains)
        assert r.gamma == pytest.approx(ref, rel=3e-4)
        checked += 1
    assert checked >= 3


# ----------------------------------------------------------------------------- discrete
def _scalar_continuous(a: float) -> StateSpace:
    # x' = a x + w1 + u, z = [x; u], y = x + w2 (the DGKF textbook scalar problem)
    return StateSpace(
        [[a]],
        [[1.0, 0.0, 1.0]],
        [[1.0], [0.0], [1.0]],
        [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]],
    )


@pytest.mark.parametrize("a", [0.5, 2.0])
def test_discrete_first_order_closed_form(a):
    # The continuous problem: X = Y = (a + sqrt(a^2 + 1 - g^-2)) / (1 - g^-2) (scalar
    # Riccati 2 a X + 1 - (1 - g^-2) X^2 = 0), coupling X Y < g^2 <=> X < g; the optimum
    # solves X(g) = g (a = 1: 1 + sqrt 3, as in test_design_hinf).
    def coupling(g):
        e = 1.0 - g**-2
        return (a + np.sqrt(a * a + e)) / e - g

    gstar = brentq(coupling, 1.0 + 1e-9, 100.0, xtol=1e-14)
    # The discrete plant whose bilinear equivalent (z = (1 + s) / (1 - s)) it is, by hand:
    # A = (1 + a) / (1 - a), B = sqrt2 Bc / (1 - a), C = sqrt2 Cc / (1 - a),
    # D = Dc + Cc Bc / (1 - a). a = 2 gives A = -3 (unstable, oscillating), a = 0.5 gives 3.
    f = 1.0 / (1.0 - a)
    Pc = _scalar_continuous(a)
    P = StateSpace(
        [[(1 + a) * f]],
        np.sqrt(2) * f * Pc.B,
        np.sqrt(2) * f * Pc.C,
        Pc.D + f * Pc.C @ Pc.B,
        dt=0.02,
    )
    assert np.any(P.D[:2, :2])  # D11 != 0: the discrete problem is a general one
    r = hinf_output_feedback(P, ny=1, nu=1, rtol=1e-6)
    assert r.gamma_lower < gstar * (1 + 1e-9) and gstar <= r.gamma <= gstar * (1 + 5e-6)
    assert r.closed_loop_norm <= r.gamma and np.all(np.abs(r.poles) < 1.0)
    assert r.controller.dt == 0.02 and r.closed_loop.dt == 0.02
    assert hinf_output_feedback(Pc, ny=1, nu=1, rtol=1e-6).gamma == pytest.approx(r.gamma, rel=3e-6)
    with pytest.raises(InfeasibleGammaError, match=f"about {gstar:.3g}"):
        hinf_output_feedback(P, ny=1, nu=1, gamma=0.99 * gstar)
    ok = hinf_output_feedback(P, ny=1, nu=1, gamma=1.05 * gstar)
    assert ok.gamma == 1.05 * gstar and ok.closed_loop_norm < ok.gamma


def test_discrete_against_hinfsyn_on_the_bilinear_equivalent():
    # Random continuous plants with D11 = 0, mapped to discrete by python-control's own
    # Tustin map with T = 2 (s = (z - 1) / (z + 1)); the discrete optimum is the continuous
    # one, SB10AD's gamma on the continuous plant. The discrete plant has D11 != 0.
    # (Seed 9: on seed 8 SB10AD takes 7 s on one plant; on seed 10 it reports gamma 3.32
    # for a plant whose optimum is 27.02 by the LMI above and ours, its own controller's
    # closed loop having norm 73.9: SB10AD's reported gamma is not always a reference,
    # even with D11 = 0. On seed 9 its gammas agree with ours.)
    rng = np.random.default_rng(9)
    done = 0
    for _ in range(8):
        n, nw, nu, nz, ny = _dims(rng)
        Pc = _random_plant(rng, n, nw, nu, nz, ny)
        D = Pc.D.copy()
        D[:nz, :nw] = 0.0
        Pc = Pc.replace(D=D)
        try:
            gam = ct.hinfsyn(_ct(Pc), ny, nu)[2]
        except Exception:  # a random plant SB10AD refuses is no reference
            continue
        Pd = ct.sample_system(_ct(Pc), 2.0, method="bilinear")
        P = StateSpace(Pd.A, Pd.B, Pd.C, Pd.D, dt=0.01)
        r = hinf_output_feedback(P, ny=ny, nu=nu)
        # both iterate to ~1e-4 (measured |ratio - 1| <= 1.5e-4 on these plants)
        assert r.gamma == pytest.approx(gam, rel=5e-4)
        assert r.closed_loop_norm <= r.gamma
        assert np.all(np.abs(r.poles) < 1.0)
        # python-control closes the discrete loop with our discrete controller
        K = r.controller
        cl = _ct(P).lft(ct.ss(K.A, K.B, K.C, K.D, 0.01))
        assert ct.linfnorm(cl)[0] == pytest.approx(r.closed_loop_norm, rel=1e-6)
        done += 1
    assert done >= 6


def test_discrete_against_lmis():
    rng = np.random.default_rng(31)
    for _ in range(5):
        n, nw, nu, nz, ny = _dims(rng)
        P = _random_plant(rng, n, nw, nu, nz, ny, dt=0.05)
        r = hinf_output_feedback(P, ny=ny, nu=nu)
        ref = _lmi_gamma(P, nu, ny)
        assert ref is not None
        assert r.gamma == pytest.approx(ref, rel=3e-4)  # as in the continuous test
        # the discrete bounded-real lemma certifies the closed loop's norm (<= gamma);
        # Clarabel's optimum agrees with hinf_norm to <= 4e-6 relative on these loops
        assert _brl_gamma(r.closed_loop) == pytest.approx(r.closed_loop_norm, rel=2e-5)
        assert r.closed_loop_norm <= r.gamma


def test_discrete_with_d12_and_d21_zero_against_lmi():
    # z does not see u directly, y is noise-free: singular for SB10DD (it needs D12, D21
    # of full rank) but regular in discrete time, since u reaches z one step later and the
    # bilinear equivalent's D12 = -C1 (A + I)^-1 B2 (and D21) have full rank
    rng = np.random.default_rng(5)
    for _ in range(4):
        P = _random_plant(rng, int(rng.integers(1, 5)), 2, 1, 2, 1, dt=0.1)
        D = P.D.copy()
        D[:2, 2:] = 0.0  # D12
        D[2:, :2] = 0.0  # D21
        P = P.replace(D=D)
        r = hinf_output_feedback(P, ny=1, nu=1)
        assert r.gamma == pytest.approx(_lmi_gamma(P, 1, 1), rel=3e-4)
        assert r.closed_loop_norm <= r.gamma and np.all(np.abs(r.poles) < 1.0)
        assert not _sb10dd_achieves(P, 1, 1, 2.0 * r.gamma)


@settings(derandomize=True, max_examples=50, deadline=None)
@given(seed=st.integers(0, 2**31))
def test_discrete_properties_and_sb10dd_bracket(seed):
    rng = np.random.default_rng(seed)
    n, nw, nu, nz, ny = _dims(rng)
    dt = float(rng.choice([0.001, 0.05, 1.0]))
    P = _random_plant(rng, n, nw, nu, nz, ny, dt=dt)
    r = hinf_output_feedback(P, ny=ny, nu=nu, rtol=1e-3)
    # internally stable, the actual loop's norm below the level, the level bracketed
    assert np.all(np.abs(r.poles) < 1.0)
    assert r.closed_loop_norm <= r.gamma
    assert hinf_norm(r.closed_loop).value == pytest.approx(r.closed_loop_norm, rel=1e-9)
    assert 0.0 < r.gamma_lower < r.gamma <= r.gamma_lower * (1 + 1e-3) ** 3
    # SLICOT's discrete synthesis (its own Riccati equations, not the bilinear map) agrees
    # on the bracket, 0.1 % either side of it: it reaches 1.001 gamma and cannot reach
    # 0.999 gamma_lower
    assert _sb10dd_achieves(P, nu, ny, r.gamma * 1.001)
    assert not _sb10dd_achieves(P, nu, ny, r.gamma_lower * 0.999)
    K = r.controller
    assert K.dt == dt and r.closed_loop.dt == dt
    assert K.inputs == P.outputs[nz:] and K.outputs == P.inputs[nw:]
    assert K.states == tuple(f"{x}_hat" for x in P.states)


def test_discrete_mixed_sensitivity():
    # the lightly damped plant of test_design_hinf sampled at 20 Hz (ZOH), weights sampled
    # too: W1 low-pass 0.5 / (s + 1e-3), W2 = 0.1, W3 = 50 / (s + 100) (roll-off)
    dt = 0.05
    Gc = StateSpace(
        [[0.0, 1.0], [-2.0, -0.5]], [[0.0], [1.0]], [[1.0, 0.0]], inputs=["u"], outputs=["y"]
    )
    G = discretize(Gc, dt)
    W1c = StateSpace([[-1e-3]], [[1.0]], [[0.5]])
    W3c = StateSpace([[-100.0]], [[1.0]], [[50.0]])
    W1, W3 = discretize(W1c, dt), discretize(W3c, dt)
    P = mixed_sensitivity_plant(G, W1=W1, W2=0.1, W3=W3)
    assert P.dt == dt
    r = hinf_output_feedback(P, ny=1, nu=1)
    assert _sb10dd_achieves(P, 1, 1, r.gamma * 1.001)
    assert not _sb10dd_achieves(P, 1, 1, r.gamma_lower * 0.999)
    K = r.controller
    # the loop u = K (r - y): |W1 S|, |W2 K S|, |W3 T| below gamma up to Nyquist
    for w in np.concatenate([[0.0], np.logspace(-3, np.log10(np.pi / dt), 400)]):
        z = np.exp(1j * w * dt)

        def ev(S, z=z):
            return (S.C @ np.linalg.solve(z * np.eye(S.nstates) - S.A, S.B) + S.D)[0, 0]

        g, k = ev(G), ev(K)
        S = 1.0 / (1.0 + g * k)
        stack = np.array([ev(W1) * S, 0.1 * k * S, ev(W3) * g * k * S])
        assert np.linalg.norm(stack) <= r.gamma * (1 + 1e-9)  # the norm bounds the peak
    # sampled faster, the design tends to the continuous one (gamma 0.593607): measured
    # relative gaps 8.5e-3 at 20 Hz, 1.6e-3 at 100 Hz, 6.9e-5 at 1 kHz (about 0.1 dt)
    Pc = mixed_sensitivity_plant(Gc, W1=W1c, W2=0.1, W3=W3c)
    gc = hinf_output_feedback(Pc, ny=1, nu=1).gamma
    P3 = mixed_sensitivity_plant(
        discretize(Gc, 1e-3), W1=discretize(W1c, 1e-3), W2=0.1, W3=discretize(W3c, 1e-3)
    )
    assert hinf_output_feedback(P3, ny=1, nu=1).gamma == pytest.approx(gc, rel=3e-4)
    assert r.gamma == pytest.approx(gc, rel=2e-2)
    assert np.all(np.abs(r.poles) < 1.0) and r.closed_loop_norm <= r.gamma


# ----------------------------------------------------------------------------- refusals
def test_discrete_poles_near_z_minus_1():
    # The map z = (1 + s) / (1 - s) sends z = -1 to s = infinity: a pole at -1 + 1e-5 gave
    # a continuous equivalent 1e5 times stiffer and an optimum 11 % too high. Such plants
    # are mapped through P(-z) instead (z = +1 to infinity); a pole exactly at -1 too.
    for a in [-0.9, -0.99999, -1.0, -1.001]:
        P = StateSpace(
            [[a, 0.3], [0.0, 0.5]],
            [[1.0, 0.0, 1.0], [0.5, 0.0, 1.0]],
            [[1.0, 0.0], [0.0, 0.0], [1.0, 1.0]],
            [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]],
            dt=0.1,
        )
        r = hinf_output_feedback(P, ny=1, nu=1)
        assert r.gamma == pytest.approx(_lmi_gamma(P, 1, 1), rel=3e-4)  # measured <= 6e-5
        assert _sb10dd_achieves(P, 1, 1, r.gamma * 1.001)
        assert not _sb10dd_achieves(P, 1, 1, r.gamma_lower * 0.999)
        assert r.closed_loop_norm <= r.gamma and np.all(np.abs(r.poles) < 1.0)


def test_discrete_refusals():
    # A with eigenvalues at both z = 1 and z = -1: both bilinear maps are singular
    P = StateSpace(
        [[1.0, 0.0], [0.0, -1.0]],
        [[1.0, 0.0, 1.0], [1.0, 0.0, 1.0]],
        [[1.0, 1.0], [0.0, 0.0], [1.0, 1.0]],
        [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]],
        dt=0.1,
    )
    with pytest.raises(DomainError, match="both z = 1 and z = -1"):
        hinf_output_feedback(P, ny=1, nu=1)
    # z = x + u with x+ = u + w: G_zu = (z + 1) / z vanishes at z = -1 although D12 = 1
    P = StateSpace(
        [[0.0]], [[1.0, 0.0, 1.0]], [[1.0], [1.0]], [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]], 0.1
    )
    with pytest.raises(DomainError, match=r"z = -1 \(the Nyquist.*D12 - C1 \(A \+ I\)\^-1 B2"):
        hinf_output_feedback(P, ny=1, nu=1)
    # the flipped map (pole at -0.9) checks the rank at z = +1 instead: z = x - u / 1.9
    # with x+ = -0.9 x + w + u has G_zu = 1 / (z + 0.9) - 1 / 1.9, zero at z = 1
    P = StateSpace(
        [[-0.9]], [[1.0, 0.0, 1.0]], [[1.0], [1.0]], [[0.0, 0.0, -1 / 1.9], [0.0, 1.0, 0.0]], 0.1
    )
    with pytest.raises(DomainError, match=r"z = 1 \(zero frequency.*D12 \+ C1 \(I - A\)\^-1 B2"):
        hinf_output_feedback(P, ny=1, nu=1)
    # z = x + u with x+ = 2 x + w + u: an invariant zero at z = 1, on the unit circle
    P = StateSpace(
        [[2.0]], [[1.0, 0.0, 1.0]], [[1.0], [1.0]], [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]], 0.1
    )
    with pytest.raises(DomainError, match=r"A - zI, B2.*z = \[1\].*unit circle"):
        hinf_output_feedback(P, ny=1, nu=1)
    # y blind to the unstable mode (|z| = 1.5)
    P = StateSpace(
        [[1.5, 0.0], [0.0, 0.5]],
        [[1.0, 0.0, 1.0], [1.0, 0.0, 1.0]],
        [[1.0, 1.0], [0.0, 0.0], [0.0, 1.0]],
        [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]],
        dt=0.1,
    )
    with pytest.raises(NotDetectableError, match=r"\[1\.5\].*unit circle"):
        hinf_output_feedback(P, ny=1, nu=1)
