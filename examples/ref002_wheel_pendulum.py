# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Reference 002: the rotational wheel pendulum, with rotorlab
#
# **The document.** 002 is a project report, "Project Report / Group 14 (1C) Rotational
# Wheel Pendulum" (TU Delft, Systems & Control integration project): a double pendulum
# (a motor-driven first arm, a point mass on a passive second arm) with four equilibria
# and |u| <= 1; first-principles model, grey-box identification, Luenberger observer,
# Kalman filter, LQR and MPC. It is `reference/002_02f8816993d030d0.txt`
# (docs/references.md).
#
# **Sections covered here:** 1.1-1.2 (Euler-Lagrange model, the four equilibria and
# their stability), 2.6 (the identified model, eq. 2.3), 2.7 (ZOH at h = 0.01 s,
# eq. 2.5), 3.1 (Luenberger observer at z = 0.001...0.004, eq. 3.1-3.2), 3.2 (Kalman
# filter), 4.2 and 5.3 (MPC with N = 10, the DARE terminal cost, |u| <= 1, the weights
# Q = diag(70, 10, 1, 1), R = 1 at [0 pi 0 0]), and section 5's "disturbance to the
# second arm by a human" on the nonlinear pendulum, LQR beside MPC.
#
# Each cell prints 002's number (where it prints one) beside ours.

# %%
import os
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use(os.environ.get("MPLBACKEND", "Agg"))
import matplotlib.pyplot as plt
import numpy as np

from rotorlab.design import kalman, lqr, mpc, observer_gain
from rotorlab.laws import MPC, Observer, OutputFeedback, StateFeedback
from rotorlab.linear import controllability, observability
from rotorlab.metrics import itae
from rotorlab.modeling import linearize
from rotorlab.models import WheelPendulum
from rotorlab.models.pendulum import EQUILIBRIA
from rotorlab.sim import RK4, push_002, simulate

OUT = Path(tempfile.mkdtemp(prefix="rotorlab-002-"))

# %% [markdown]
# ## 1.1-1.2 The model and its four equilibria
#
# States `(alpha, beta, alpha_dot, beta_dot)`, input the normalized motor torque `u`.
# 002 (sections 2.3, 3.2.1) calls `[pi, 0, 0, 0]` stable; its own eq. (1.9) makes it
# unstable: only the hanging equilibrium is stable.

# %%
pend = WheelPendulum()
for name in EQUILIBRIA:
    lin = linearize(pend, pend.equilibrium(name))
    lam = np.linalg.eigvals(lin.A)
    verdict = "stable" if np.all(lam.real < 0) else "unstable"
    print(f"{name:9s}: max Re(eig A) = {lam.real.max():8.3f} 1/s -> {verdict}")

# %% [markdown]
# ## 2.6 The identified model (eq. 2.3) at the hanging equilibrium

# %%
lin = linearize(pend, pend.equilibrium("down-down"))
printed_A = {
    (2, 0): -79.53,
    (2, 1): 2.231,
    (2, 2): -64.1,
    (3, 0): 87.29,
    (3, 1): -110.1,
    (3, 2): 70.36,
}
for (i, j), v in printed_A.items():
    print(f"A[{i},{j}]: 002 {v:9.4g}, ours {lin.A[i, j]:9.4g}")
print(f"B[2]: 002 298.8, ours {lin.B[2, 0]:.4g};  B[3]: 002 -327.9, ours {lin.B[3, 0]:.4g}")

# %% [markdown]
# ## 2.7 ZOH at h = 0.01 s (eq. 2.5)
#
# 002's printed Π is not the ZOH of its printed eq. 2.3 to all its digits: the velocity
# rows differ by up to 8.7e-4, more than the rounding of eq. 2.3 explains
# (tests/test_reference_002_linear.py derives the bound).

# %%
H = 0.01
plant = lin.discretize(H, "zoh")
PI_002 = np.array(
    [
        [0.9968, 0.0001, 0.0074, 0.0000],
        [0.0036, 0.9945, 0.0029, 0.0100],
        [-0.5859, 0.0164, 0.5249, 0.0001],
        [0.6414, -1.0923, 0.5201, 0.9936],
    ]
)
err = np.abs(plant.A - PI_002)
print(
    f"max |Pi_ours - Pi_002|: position rows {err[:2].max():.1e}, velocity rows {err[2:].max():.1e}"
)
print(controllability(plant))
print(observability(plant))

# %% [markdown]
# ## 3.1 Luenberger observer at z = 0.001, 0.002, 0.003, 0.004
#
# Near-deadbeat placement is ill-conditioned: 002's printed L misses its own poles by
# 0.022, and its entry L[3, 0] = 69.8398 looks like a slip for 68.84.

# %%
L_002 = np.array([[1.5148, 0.0003], [0.5231, 1.9842], [36.2474, 0.0359], [69.8398, 97.4781]])
L = observer_gain(plant, [0.001, 0.002, 0.003, 0.004])
print("L (ours):\n", np.round(L, 4))
print("L (002):\n", L_002)
print("eig(A - L C), ours:", np.sort(np.linalg.eigvals(plant.A - L @ plant.C).real).round(5))
print(
    "eig(A - L C), 002's L:", np.sort(np.abs(np.linalg.eigvals(plant.A - L_002 @ plant.C))).round(4)
)

# %% [markdown]
# ## 3.2 Kalman filter
#
# Steady-state gains for an encoder-grade measurement noise and a process noise on the
# torque channel (002 tunes its covariances by hand and prints no numbers for them).

# %%
kf = kalman(
    plant, 1e-2 * plant.B @ plant.B.T + 1e-8 * np.eye(4), (2 * np.pi / 4096) ** 2 * np.eye(2)
)
print("Kalman predictor gain L:\n", np.round(kf.L, 4))

# %% [markdown]
# ## 4.2 and 5.3 LQR and MPC at [0 pi 0 0] (first arm down, second arm up)
#
# 002's weights: Q = diag(70, 10, 1, 1), R = 1; MPC with N = 10 and |u| <= 1. Both are fed
# the Luenberger observer's estimate (designed at the same equilibrium). The pendulum
# starts at the equilibrium and the second arm is pushed at t = 0.5 s (002: "external
# (by human) disturbance to the second arm"; rotorlab's `push_002`, magnitude assumed).

# %%
op_up = pend.equilibrium("down-up")
plant_up = linearize(pend, op_up).discretize(H, "zoh")
Q_UP, R1 = np.diag([70.0, 10.0, 1.0, 1.0]), np.eye(1)
obs = Observer(plant_up, observer_gain(plant_up, [0.001, 0.002, 0.003, 0.004]))
x_eq = np.asarray(op_up.x)
K = lqr(plant_up, Q_UP, R1).K
design = mpc(plant_up, Q_UP, R1, 10, u_min=-1.0, u_max=1.0, tracked=["alpha"])
# the controllers act on the absolute estimate x_eq + x̂ (OutputFeedback adds x_eq to the
# observer's deviation estimate and takes y_eq = the equilibrium's angles off y)
controllers = {
    "LQR": StateFeedback(K, x_eq=x_eq, u_min=-1.0, u_max=1.0),
    "MPC": MPC(design, x_eq=x_eq),
}
laws = {
    label: OutputFeedback(ctl, obs, x_eq=x_eq, y_eq=x_eq[:2]) for label, ctl in controllers.items()
}
runs = {}
for label, law in laws.items():
    runs[label] = simulate(
        pend,
        law,
        x0=x_eq,
        u0=[0.0],
        t_final=3.0,
        dt_law=H,
        disturbances=[push_002(0.5)],
        integrator=RK4(dt=H / 2),
        fast=False,
    )
for label, res in runs.items():
    beta_err = res.state("beta") - np.pi
    print(
        f"{label}: {res.outcome.status}, max |beta - pi| = {np.max(np.abs(beta_err)):.3f} rad, "
        f"ITAE(beta) = {itae(res.t, beta_err):.4f} rad s², peak |u| = {np.max(np.abs(res.u)):.2f}"
    )

# %% [markdown]
# This push keeps |u| below the bound, and with the DARE terminal cost an MPC whose
# bound is inactive is the LQR (002 sect. 4.2): the two runs agree to the QP solver's
# tolerance. `rotorlab run pendulum-compare` pushes harder and compares them where the
# bound binds (ITAE, |u|, the QP's latency).

# %%
gap_u = np.max(np.abs(runs["LQR"].u - runs["MPC"].u))
print(f"max |u_MPC - u_LQR| = {gap_u:.1e}")

# %%
fig, axes = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
for label, res in runs.items():
    axes[0].plot(res.t, res.state("beta") - np.pi, label=label)
    axes[1].plot(res.t, res.u[:, 0], label=label)
axes[0].set_ylabel("beta - pi (rad)")
axes[1].set_ylabel("u (-)")
axes[1].set_xlabel("t (s)")
axes[0].legend()
fig.tight_layout()
fig.savefig(OUT / "push_lqr_mpc.png", dpi=80)
plt.close(fig)
print("figure:", OUT / "push_lqr_mpc.png")
