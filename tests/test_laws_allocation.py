"""RotorPriorityAllocation and Allocated, checked against linear programs (scipy linprog).

The allocation keeps, in order, the roll/pitch torques, the collective thrust and the yaw
torque of ``u = (thrust, tau_x, tau_y, tau_z)`` inside the rotor limits ``0 <= F <= f_max``
(``u = M F``). Each priority is an independent small LP over the rotor bounds, solved
here by HiGHS (tight feasibility tolerances), not by the closed forms the code uses:

- roll/pitch: the largest ``s`` with ``(s tau_x, s tau_y)`` and zero yaw held by some
  collective thrust;
- thrust: the range ``[T_min, T_max]`` of collective thrust holding the output's roll/pitch
  torques together with some fraction ``s`` in [0, 1] of the commanded yaw (the module
  docstring's step 2, since commit 870ec2f; before it the range was the one with zero
  yaw, which moved feasible commands);
- yaw: the largest ``s`` in [0, 1] with ``s tau_z`` fitting the output's thrust and
  roll/pitch torques.

The plant is 004's quadrotor (``Quadrotor6DOF.preset("004")``, "+" layout, f_max =
2.4525 N, l = 0.25 m, kappa = 1/30 m); an "x" layout mixer checks that nothing depends on
the "+" structure.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from rotorlab.errors import DimensionError, NonFiniteError, ParameterError
from rotorlab.laws import Allocated, IntegralStateFeedback, RotorPriorityAllocation, StateFeedback
from rotorlab.models import Quadrotor6DOF

MODEL = Quadrotor6DOF.preset("004")
PLUS = RotorPriorityAllocation.for_model(MODEL)
FM = float(MODEL.params.max_rotor_thrust)
# "x" layout: rotors at (+d, +d), (-d, +d), (-d, -d), (+d, -d), 1 and 3 spinning alike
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
LO, HI = MODEL.input_bounds

# HiGHS' default feasibility tolerance is 1e-7; these one- and two-variable LPs are
# solved to round-off with 1e-10, so the LP answers below are references accurate to
# ~1e-10. Presolve is off: with these tolerances it declared a degenerate but feasible LP
# (a yaw variable of range 1e-11 N m) infeasible.
_HIGHS = {
    "primal_feasibility_tolerance": 1e-10,
    "dual_feasibility_tolerance": 1e-10,
    "presolve": False,
}


# ---------------------------------------------------------------------- LP references
# The rotor limits are widened by this much (N) in every LP: the output u_out is exact
# only to round-off (~1e-15 N per rotor), and where the allocation is degenerate (roll/
# pitch scaled to the full rotor spread) the exact LP has a single feasible point that
# round-off can leave empty. 1e-12 N is ~400 eps of f_max, far below LP_TOL.
_SLACK = 1e-12


def _lp(c, A, lo, hi, bounds):
    """Solve min c z subject to lo <= A z <= hi (rows = rotors) and the variable bounds."""
    A = np.asarray(A, dtype=float)
    res = linprog(
        c,
        A_ub=np.vstack([A, -A]),
        b_ub=np.concatenate([np.asarray(hi) + _SLACK, _SLACK - np.asarray(lo)]),
        bounds=bounds,
        method="highs",
        options=_HIGHS,
    )
    assert res.status == 0, res.message
    return res.x


def lp_roll_pitch_scale(alloc, u, s_cap=2.0):
    """Largest s in [0, s_cap] with (T, s tau_x, s tau_y, 0) feasible for some T."""
    G = np.linalg.inv(alloc.mixer)
    g = G[:, 1] * u[1] + G[:, 2] * u[2]
    z = _lp(
        [-1.0, 0.0],
        np.column_stack([g, G[:, 0]]),
        np.zeros(4),
        np.full(4, alloc.f_max),
        [(0.0, s_cap), (None, None)],
    )
    return z[0]


def lp_thrust_range(alloc, tau_x, tau_y, tau_z):
    """[T_min, T_max] of the collective thrust holding (tau_x, tau_y) with some yaw torque
    w = s tau_z, s in [0, 1] (LP variables T and w)."""
    G = np.linalg.inv(alloc.mixer)
    off = G[:, 1] * tau_x + G[:, 2] * tau_y
    bounds = [(None, None), (min(0.0, tau_z), max(0.0, tau_z))]
    args = (G[:, [0, 3]], -off, alloc.f_max - off, bounds)
    return _lp([1.0, 0.0], *args)[0], _lp([-1.0, 0.0], *args)[0]


def lp_yaw(alloc, u3, tau_z):
    """s tau_z for the largest s in [0, 1] with (u3, s tau_z) feasible (u3 = thrust,
    tau_x, tau_y). The LP variable is the torque w = s tau_z itself (coefficients of
    order 1 / (4 kappa) whatever tau_z is, so HiGHS' scaling cannot blow up round-off)."""
    G = np.linalg.inv(alloc.mixer)
    off = G[:, :3] @ u3
    bounds = [(min(0.0, tau_z), max(0.0, tau_z))]
    return _lp([-np.sign(tau_z)], G[:, [3]], -off, alloc.f_max - off, bounds)[0]


def random_commands(rng, n):
    """Thrust in [0, 12] N (the rotors give at most 4 f_max = 9.81 N), torques up to twice
    the reachable box."""
    return np.column_stack(
        [rng.uniform(0.0, 12.0, n), rng.uniform(-2.0 * HI[1:], 2.0 * HI[1:], (n, 3))]
    )


def _unit(v):
    """v / |v|, without under- or overflow for tiny or huge entries."""
    v = v / np.abs(v).max()
    return v / np.linalg.norm(v)


def priority_errors(alloc, u, u_out):
    """Largest deviation of u_out from each LP priority; and which branches were hit."""
    s_rp = lp_roll_pitch_scale(alloc, u)
    errs = {}
    branch = {"rp_scaled": s_rp < 1.0 - 1e-6, "rp_exact": s_rp > 1.0 + 1e-6}
    # roll/pitch: the command's torques scaled by min(1, s_rp) (same direction)
    errs["rp"] = float(np.abs(u_out[1:3] - min(1.0, s_rp) * u[1:3]).max())
    if branch["rp_exact"]:  # clearly feasible: kept exactly
        errs["rp_exact"] = float(np.abs(u_out[1:3] - u[1:3]).max())
    # direction kept: the output's roll/pitch component across the command's direction
    # (N m) is zero and the one along it positive. Only for torques well above the
    # round-off of the rotor sums (eps * 10 N ~ 2e-15 N m), which erases smaller ones
    if np.abs(u[1:3]).max() > 1e-9:
        a = _unit(u[1:3])
        errs["rp_direction"] = abs(float(a[0] * u_out[2] - a[1] * u_out[1]))
        assert a @ u_out[1:3] > 0.0
    t_min, t_max = lp_thrust_range(alloc, u_out[1], u_out[2], u[3])
    errs["thrust"] = abs(float(u_out[0] - np.clip(u[0], t_min, t_max)))
    branch["thrust_clipped"] = not (t_min + 1e-6 < u[0] < t_max - 1e-6)
    yaw = lp_yaw(alloc, u_out[:3], u[3])
    errs["yaw"] = abs(float(u_out[3] - yaw))
    branch["yaw_partial"] = 1e-6 * abs(u[3]) < abs(yaw) < (1.0 - 1e-6) * abs(u[3])
    F = alloc.rotor_thrusts(u_out)
    errs["feasible"] = float(max(0.0, -F.min(), F.max() - alloc.f_max))
    return errs, branch


# Bounds on the LP comparisons. The code computes the same optimum in closed form; both
# sides are exact up to round-off of N-sized quantities (eps * 10 N ~ 2e-15) and the LP
# tolerance 1e-10 above, so 1e-9 (N or N m) leaves a margin of 10 over the LP tolerance
# and would still catch any wrong priority (those show up at 1e-3 and above).
LP_TOL = 1e-9
# Output rotor thrusts are clipped to [0, f_max] and mapped back through M and M^-1:
# round-off of a few flops on 2.45 N values (~1e-15); 1e-12 is a generous bound.
ROUND_OFF = 1e-12


# ---------------------------------------------------------------------- construction
def test_for_model_is_the_models_mixer():
    rng = np.random.default_rng(3)
    F = rng.uniform(0.0, FM, (20, 4))
    u = MODEL.rotor_thrusts_to_inputs(F)
    # matrix products of O(1) numbers: round-off only
    np.testing.assert_allclose(PLUS.mixer @ F.T, u.T, rtol=0, atol=1e-14)
    np.testing.assert_allclose(PLUS.rotor_thrusts(u), MODEL.inputs_to_rotor_thrusts(u), atol=1e-14)
    assert PLUS.f_max == FM == 2.4525  # 004's max rotor thrust (N)


def _feasible_commands(alloc):
    """500 random rotor-thrust vectors in the box plus its 16 vertices, mapped to u."""
    rng = np.random.default_rng(0)
    F = rng.uniform(0.0, FM, (500, 4))
    corners = FM * np.array(np.meshgrid(*[[0.0, 1.0]] * 4)).reshape(4, -1).T
    return np.vstack([F, corners]) @ alloc.mixer.T


def test_feasible_commands_are_returned_unchanged():
    # F = (2.4, 0.5, 0.0, 0.5) N: u = (3.4, 0.6, 0.0, 0.04667). Without its yaw the roll
    # torque would need T >= 4.8 N; the yaw makes the room. Before commit 870ec2f the
    # allocation returned (4.8, 0.6, 0.0, 0.007) here (thrust +1.4 N, 85 % of the yaw lost)
    u = PLUS.mixer @ np.array([2.4, 0.5, 0.0, 0.5])
    np.testing.assert_allclose(PLUS(u), u, rtol=0, atol=ROUND_OFF)  # round trip only
    for alloc in (PLUS, CROSS):
        u = _feasible_commands(alloc)
        # a feasible command is not touched; only the M^-1 / M round trip's round-off
        np.testing.assert_allclose(alloc(u), u, rtol=0, atol=ROUND_OFF)


def test_priorities_match_linear_programs_on_random_commands():
    rng = np.random.default_rng(2026)
    U = random_commands(rng, 300)
    out = PLUS(U)
    worst: dict[str, float] = {}
    hits = {"rp_scaled": 0, "rp_exact": 0, "thrust_clipped": 0, "yaw_partial": 0}
    for u, u_out in zip(U, out, strict=True):
        errs, branch = priority_errors(PLUS, u, u_out)
        for k, v in errs.items():
            worst[k] = max(worst.get(k, 0.0), v)
        for k, v in branch.items():
            hits[k] += int(v)
    assert worst["feasible"] <= ROUND_OFF
    assert worst["rp_exact"] <= ROUND_OFF  # kept exactly: nothing but round-off
    # across-direction torque: round-off of N-sized rotor sums (~1e-15 N m)
    assert worst["rp_direction"] <= ROUND_OFF
    for k in ("rp", "thrust", "yaw"):
        assert worst[k] <= LP_TOL, (k, worst[k])
    # the sample exercises every branch of the allocation, each many times
    assert min(hits.values()) >= 20, hits


@settings(max_examples=60, deadline=None)
@given(
    cross=st.booleans(),
    thrust=st.floats(-2.0, 12.0, allow_subnormal=False),
    # subnormal torques: see test_subnormal_yaw_torque_does_not_warn
    torque=st.tuples(*(st.floats(-2.0 * h, 2.0 * h, allow_subnormal=False) for h in HI[1:])),
)
def test_priorities_match_linear_programs_hypothesis(cross, thrust, torque):
    alloc = CROSS if cross else PLUS
    u = np.array([thrust, *torque])
    u_out = alloc(u)
    errs, _ = priority_errors(alloc, u, u_out)
    assert errs["feasible"] <= ROUND_OFF
    # across-direction torque: round-off (see above)
    assert errs.get("rp_direction", 0.0) <= ROUND_OFF
    for k in ("rp", "thrust", "yaw"):
        assert errs[k] <= LP_TOL, (k, errs[k])


def test_subnormal_yaw_torque_does_not_warn():
    # the divisions by a subnormal yaw share overflow to inf, which is silenced (an error
    # under this project's filterwarnings otherwise); the command is feasible, so it comes
    # back unchanged up to the round-off of mixing through rotor thrusts of ~1.25 N, which
    # absorbs the 1e-310 N yaw share entirely
    u = np.array([5.0, 0.0, 0.0, 2.225073858507e-311])
    np.testing.assert_allclose(PLUS(u), u, rtol=0, atol=1e-15)


def test_batch_equals_row_by_row():
    rng = np.random.default_rng(7)
    U = random_commands(rng, 50)
    rows = np.array([PLUS(u) for u in U])
    # the same float operations, vectorized: identical up to the last bit (allow 1 ulp-ish)
    np.testing.assert_allclose(PLUS(U), rows, rtol=0, atol=1e-15)
    assert PLUS(U).shape == (50, 4) and PLUS(U[0]).shape == (4,)
    # a (k, m, 4) stack works too
    np.testing.assert_allclose(PLUS(U.reshape(5, 10, 4)).reshape(50, 4), rows, rtol=0, atol=1e-15)


def test_yaw_gives_way_first_near_full_thrust():
    # 9 N of collective (hover is 4.905 N) with a roll and a yaw demand that the rotors
    # cannot all deliver: roll is kept exactly, thrust next, yaw takes the cut. Per rotor:
    # c + (0.4, 0, -0.4, 0) N of roll (tau_x / (2 l)) + s (1, -1, 1, -1) 1.125 N of yaw
    # (|tau_z| / (4 kappa) = 0.15 * 7.5).
    out = PLUS(np.array([9.0, 0.2, 0.0, 0.15]))
    # positive yaw raises rotor 1 (the roll already puts it at c + 0.4): the largest c over
    # s in [0, 1] is at s = 0, c = f_max - 0.4, T = 4 (f_max - 0.4) = 8.21 N, and no yaw fits
    t_max = 4.0 * (FM - 0.2 / (2.0 * 0.25))
    assert t_max == pytest.approx(8.21, abs=1e-12)  # 9.81 - 1.6 N, float round-off
    # closed forms of 2.45 N sums: round-off only
    np.testing.assert_allclose(out, [t_max, 0.2, 0.0, 0.0], rtol=0, atol=ROUND_OFF)
    # negative yaw lowers rotor 1 and raises rotors 2, 4: c <= f_max - 0.4 + 1.125 s and
    # c <= f_max - 1.125 s, largest at s = 0.4 / 2.25 (T_max = 4 (f_max - 0.2) = 9.01 N),
    # so the 9 N (c = 2.25) is kept; then rotors 2, 4 allow s = (f_max - 2.25) / 1.125
    # = 0.18, a yaw torque of -0.027 N m
    out = PLUS(np.array([9.0, 0.2, 0.0, -0.15]))
    np.testing.assert_allclose(out, [9.0, 0.2, 0.0, -0.027], rtol=0, atol=ROUND_OFF)


# ---------------------------------------------------------------------- errors
def _plus_matrix():
    return np.array(PLUS.mixer)


def test_bad_mixer_and_limits_are_refused():
    with pytest.raises(DimensionError):
        RotorPriorityAllocation(np.eye(3), FM)
    with pytest.raises(DimensionError):
        RotorPriorityAllocation(np.ones((4, 5)), FM)
    singular = _plus_matrix()
    singular[2] = singular[1]  # pitch row = roll row: not invertible
    with pytest.raises(ParameterError, match="singular"):
        RotorPriorityAllocation(singular, FM)
    unequal = _plus_matrix()
    # unequal arms: equal rotor thrusts give a roll torque, so the collective thrust
    # alone (zero torques) needs unequal rotor thrusts
    unequal[1] = [0.25, 0.0, -0.125, 0.0]
    with pytest.raises(ParameterError, match="equally"):
        RotorPriorityAllocation(unequal, FM)
    negative = _plus_matrix()
    negative[0] *= -1.0  # equal share but negative: thrust would pull downward
    with pytest.raises(ParameterError, match="equally"):
        RotorPriorityAllocation(negative, FM)
    nan = _plus_matrix()
    nan[1, 1] = np.nan
    with pytest.raises(NonFiniteError):
        RotorPriorityAllocation(nan, FM)
    for bad in (0.0, -1.0, np.inf, np.nan):
        with pytest.raises(ParameterError, match="f_max"):
            RotorPriorityAllocation(_plus_matrix(), bad)


def test_wrong_command_size_is_refused():
    for bad in (np.zeros(3), np.zeros((2, 5)), np.zeros((4, 3))):
        with pytest.raises(DimensionError):
            PLUS(bad)


# ---------------------------------------------------------------------- Allocated
def test_allocated_state_feedback_equals_allocation_of_the_inner_command():
    rng = np.random.default_rng(11)
    K = rng.normal(scale=2.0, size=(4, 12))
    x_eq, u_eq = MODEL.hover_state(), MODEL.hover_input()
    inner = StateFeedback(K, x_eq=x_eq, u_eq=u_eq)
    law = Allocated(inner, PLUS)
    assert (law.nin, law.nref, law.nout) == (12, 0, 4)
    assert law.init() == inner.init()
    x = x_eq + rng.normal(scale=0.5, size=(40, 12))
    u, s = law.step(law.init(), x, np.zeros((40, 0)))
    u_in, s_in = inner.step(inner.init(), x, np.zeros((40, 0)))
    np.testing.assert_array_equal(u, PLUS(u_in))  # the same computation: bit-identical
    assert s == s_in
    # the random gains make most of these commands infeasible: the wrapper really acted
    assert np.mean(np.any(np.abs(u - u_in) > 1e-6, axis=1)) > 0.5


def test_allocated_forwards_step_measured():
    rng = np.random.default_rng(12)
    C_s = np.eye(12)[:3]
    inner = IntegralStateFeedback(
        rng.normal(size=(4, 12)),
        rng.normal(size=(4, 3)),
        C_s,
        x_eq=MODEL.hover_state(),
        u_eq=MODEL.hover_input(),
        measured_index=(0, 1, 2),
    )
    law = Allocated(inner, PLUS)
    assert law.nref == inner.nref == 3
    x = MODEL.hover_state() + rng.normal(scale=0.3, size=12)
    r = rng.normal(size=3)
    y = x[[0, 1, 2, 6, 7, 8]]
    state = law.init()
    u, s = law.step_measured(state, x, r, y)
    u_in, s_in = inner.step_measured(state, x, r, y)
    np.testing.assert_array_equal(u, PLUS(u_in))
    np.testing.assert_array_equal(s.z, s_in.z)


def test_allocated_refuses_a_controller_without_four_outputs():
    with pytest.raises(DimensionError):
        Allocated(StateFeedback(np.ones((3, 12))), PLUS)
