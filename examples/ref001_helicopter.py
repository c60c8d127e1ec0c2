# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Reference 001: the 3-DOF lab helicopter, with rotorlab
#
# **The document.** 001 is a lab report, "TTK4115 - Linear System Theory / Helicopter
# lab assignment" (NTNU, Simulink and QuaRC): the 3-DOF helicopter with pitch p,
# elevation e and travel lambda, driven by the front and back motor voltages. It is
# `reference/001_0b527b12f4e65a51.txt` (docs/references.md).
#
# **Sections covered here:** part I (the nonlinear model eq. 9, trim eq. 10-11, the
# linearization eq. 17-18 and its gains eq. 20), part II (the PD pitch loop eq. 21-26
# and table 1), part III (LQR on (p, p_dot, e_dot) with Q = diag(100, 30, 1000),
# R = diag(0.1, 1), eq. 45-46; the feedforward P, eq. 44 and 47; the fastest eigenvalue
# -9.83), part IV (observability with (p, e, lambda), with (e, lambda), not with
# (e, p), eq. 53-65; observer poles on a circle of radius sigma and in a 45° sector),
# and a closed-loop pitch step on the nonlinear model.
#
# Each cell prints 001's number (where it prints one) beside ours.

# %%
import os
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use(os.environ.get("MPLBACKEND", "Agg"))
import matplotlib.pyplot as plt
import numpy as np

from rotorlab.design import feedforward_gain, lqr, observer_gain, pd_from_frequency, poles_on_arc
from rotorlab.laws import StateFeedback
from rotorlab.linear import StateSpace, observability
from rotorlab.modeling import linearize, trim
from rotorlab.models import Helicopter3DOF
from rotorlab.sim import RK4, FullStateOutput, StepReference, simulate

OUT = Path(tempfile.mkdtemp(prefix="rotorlab-001-"))

# %% [markdown]
# ## Part I: model, trim, linearization
#
# rotorlab's inputs are the motor voltages `(V_f, V_b)`; 001 works with their sum and
# difference `V_s = V_f + V_b`, `V_d = V_f - V_b` (eq. 2), so `T` maps one to the other.

# %%
heli = Helicopter3DOF()
op = trim(heli, np.zeros(6), np.full(2, 3.0), fixed_states=("p", "p_dot", "e", "e_dot", "lam_dot"))
V_s_trim = float(op.u.sum())
print(f"trim: V_s* = {V_s_trim:.2f} V (001 measured 6.5 V), V_d* = {op.u[0] - op.u[1]:.1e} V")
lin = linearize(heli, op)
T = np.array([[1.0, 1.0], [1.0, -1.0]])  # (V_s, V_d) = T (V_f, V_b)
B_sd = lin.B @ np.linalg.inv(T)  # B in 001's inputs
K1, K2, K3 = B_sd[1, 1], B_sd[3, 0], lin.A[5, 0]
print(f"K1: 001 0.611 (eq. 4 inertias) / 0.6125 (table 2), ours {K1:.4f}")
print(f"K2: 001 0.0983, ours {K2:.4f}")
print(f"K3: 001 0.6117 (printed without its sign), ours {K3:.4f}")

# %% [markdown]
# 001's K3 is negative by its own equations (`K3 = -L4 L2 / (J_lambda L3)` with
# `L4 < 0` and `L2 < 0`), and its travel-rate loop with `K_rp < 0` is stable only so.
#
# ## Part II: PD pitch loop, table 1 (zeta = 1)

# %%
table_1 = {
    np.pi / 3: (1.80, 3.43),
    np.pi / 2: (4.04, 5.14),
    3 * np.pi / 4: (9.08, 7.71),
    np.pi: (16.15, 10.28),
}
for w0, (kpp, kpd) in table_1.items():
    d = pd_from_frequency(0.611, w0, zeta=1.0)  # 001's printed K1
    print(
        f"omega0 = {w0:.3f}: Kpp 001 {kpp:5.2f} ours {d.Kp:5.2f}; "
        f"Kpd 001 {kpd:5.2f} ours {d.Kd:5.2f}"
    )

# %% [markdown]
# ## Part III: LQR with feedforward on (p, p_dot, e_dot)

# %%
idx = [0, 1, 3]  # p, p_dot, e_dot
sys3 = StateSpace(
    lin.A[np.ix_(idx, idx)],
    B_sd[idx, :],
    np.eye(3)[[0, 2], :],
    states=["p", "p_dot", "e_dot"],
    inputs=["V_s", "V_d"],
    outputs=["p", "e_dot"],
)
d_lqr = lqr(sys3, np.diag([100.0, 30.0, 1000.0]), np.diag([0.1, 1.0]))
print("K (001 eq. 46: [[0, 0, 100], [10, 7.92, 0]]):\n", np.round(d_lqr.K, 3))
print(f"fastest eigenvalue: 001 -9.83, ours {np.min(d_lqr.poles.real):.2f}")
P = feedforward_gain(sys3, d_lqr.K)
print("P (001 eq. 47: [[0, 100], [10, 0]]):\n", np.round(P, 3))

# %% [markdown]
# ## Part IV: observability and observers

# %%
for outputs in (["p", "e", "lam"], ["e", "lam"], ["e", "p"]):
    C = np.eye(6)[[heli.states.index(o) for o in outputs], :]
    rep = observability(StateSpace(lin.A, lin.B, C, states=heli.states, outputs=outputs))
    print(
        f"measuring {outputs}: rank {rep.rank}/6 ({'observable' if rep.full else 'not observable'})"
    )
C_pel = np.eye(6)[[0, 2, 4], :]
sys6 = StateSpace(lin.A, lin.B, C_pel, states=heli.states, outputs=["p", "e", "lam"])
for label, poles in (
    ("circle, sigma = 20", poles_on_arc(6, 20.0, np.pi / 2)),
    ("45° sector, sigma = 28", poles_on_arc(6, 28.0, np.pi / 4)),
):
    L = observer_gain(sys6, poles)
    lam = np.linalg.eigvals(sys6.A - L @ sys6.C)
    print(
        f"observer {label}: slowest real part {lam.real.max():.2f} 1/s, "
        f"|L| max {np.abs(L).max():.0f}"
    )

# %% [markdown]
# ## A pitch step on the nonlinear helicopter
#
# The LQR + feedforward law `u = u* + P r - K x` (001 eq. 44) in the motor voltages, run
# at 500 Hz with the full state measured, for a 0.3 rad pitch command and zero elevation
# rate, 4 s.

# %%
Tinv = np.linalg.inv(T)
K6 = np.zeros((2, 6))
K6[:, idx] = Tinv @ d_lqr.K
law = StateFeedback(
    K6, x_eq=op.x, u_eq=op.u, Nu=Tinv @ P, u_min=heli.input_bounds[0], u_max=heli.input_bounds[1]
)
res = simulate(
    FullStateOutput(heli),
    law,
    x0=op.x,
    u0=op.u,
    t_final=4.0,
    dt_law=0.002,
    reference=StepReference([0.0], [[0.3, 0.0]]),
    integrator=RK4(dt=0.002),
    fast=False,
)
p_end, edot_end = res.state("p")[-1], res.state("e_dot")[-1]
print(
    f"{res.outcome.status}: p(4 s) = {p_end:.3f} rad (command 0.3), "
    f"e_dot(4 s) = {edot_end:.4f} rad/s"
)
fig, ax = plt.subplots(figsize=(6, 3))
ax.plot(res.t, res.state("p"), label="p")
ax.plot(res.t, res.state("e_dot"), label="e_dot")
ax.set_xlabel("t (s)")
ax.legend()
fig.tight_layout()
fig.savefig(OUT / "pitch_step.png", dpi=80)
plt.close(fig)
print("figure:", OUT / "pitch_step.png")
