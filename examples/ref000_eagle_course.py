# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Reference 000: the EAGLE course slides, with rotorlab
#
# **The document.** 000 is a set of course slides, "Attitude control and autonomous
# navigation of quadcopters" (v3.1.12, 2017), sections I-X: state-space systems,
# stabilization, LQR, reference tracking, observers and Kalman filters, quaternions,
# attitude dynamics and control of the EAGLE quadcopter, implementation, navigation.
# It is `reference/000_303bc55e5c84e60c.txt` (docs/references.md).
#
# **Sections covered here:** II-III ("why using rank is a bad idea": controllability by
# SVD), IV-V (LQR; the reference gain F with 000's check `norm(X F - I, Inf) < 1e-12`;
# the equilibrium parametrization W G = [0; I]; integral action against the d = 0.01
# state disturbance), VI (the 3-state LQG example; the measurement bias d^y = 3 with a
# plain and a bias-augmented Kalman filter), VII (quaternions: Hamilton product, Euler
# ZYX), VIII (the EAGLE model at hover, its motor constants and mixer).
#
# Sign conventions: 000 writes `u = K x` with `A + B K`, and observers with
# `+ L (ŷ - y)`; rotorlab's `K` and `L` are the negatives of 000's (docs/conventions.md).

# %%
import os
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use(os.environ.get("MPLBACKEND", "Agg"))
import matplotlib.pyplot as plt
import numpy as np

from rotorlab.design import kalman, lqi, lqr, reference_gain, tracking_gains
from rotorlab.laws import IntegralStateFeedback, OutputFeedback, StateFeedback, SteadyStateKalman
from rotorlab.linear import StateSpace, controllability, with_output_disturbance
from rotorlab.modeling import linearize, operating_point
from rotorlab.models import EagleQuadcopter
from rotorlab.rotation import deg2quat, qmul, qrotate, to_euler

OUT = Path(tempfile.mkdtemp(prefix="rotorlab-000-"))

# %% [markdown]
# ## II-III Why using rank is a bad idea
#
# `A = [[1, e], [e, e]]`, `B = [0; 1]`: the controllability matrix has full rank for any
# e != 0, but a singular value of about e: nearly uncontrollable, which only the SVD
# shows. 000's remedy is `rank(ctrb(A, B), 1e-6)`.

# %%
for eps in (1e-3, 1e-8):
    sys_e = StateSpace([[1.0, eps], [eps, eps]], [[0.0], [1.0]])
    rep = controllability(sys_e)
    rep_tol = controllability(sys_e, tol=1e-6)
    print(
        f"e = {eps:g}: rank {rep.rank}, smallest singular value {rep.smallest_singular_value:.1e}, "
        f"rank with tol 1e-6: {rep_tol.rank}"
    )

# %% [markdown]
# ## IV-V LQR and reference tracking
#
# 000's example `A = [[1, 1], [0, 0.5]]`, `B = [0; 1]`, `C = [1, 0.1]`, `D = 0.1`,
# sample time 1.

# %%
A = np.array([[1.0, 1.0], [0.0, 0.5]])
B = np.array([[0.0], [1.0]])
C = np.array([[1.0, 0.1]])
D = np.array([[0.1]])
SYS = StateSpace(A, B, C, D, 1.0)
K2 = lqr(SYS, np.eye(2), 2.0 * np.eye(1)).K
F = reference_gain(SYS, K2)
E = np.linalg.solve(np.eye(2) - A + B @ K2, B)
X = (C - D @ K2) @ E + D
print(
    f"Q = I, R = 2: norm(X F - I, Inf) = {np.linalg.norm(X @ F - 1, np.inf):.1e} "
    "(000 asserts < 1e-12)"
)
K20 = lqr(SYS, np.eye(2), 20.0 * np.eye(1)).K
rho = np.max(np.abs(np.linalg.eigvals(A - B @ K20)))
print(f"Q = I, R = 20: closed-loop pole modulus 000 0.5777, ours {rho:.4f}")
print(f"rotorlab's K = {K20.ravel().round(4)} (000's dlqr-based K is its negative)")

# %% [markdown]
# The reference 1.2 (k < 15), 0.8 (k < 40), -0.3, and 000's state disturbance d = 0.01 on
# both states: the G-parametrized law (`(x_e, u_e) = G r`, W G = [0; I]) settles with an
# offset; the LQI (`z+ = z + r - y`, Q = I, R = 20) removes it.

# %%
tg = tracking_gains(SYS)
d_lqi = lqi(SYS, np.eye(3), 20.0 * np.eye(1))
laws = {
    "LQR + G": StateFeedback(K20, Nx=tg.Nx, Nu=tg.Nu),
    "LQI": IntegralStateFeedback.from_system(SYS, d_lqi.Kx, d_lqi.Kz),
}
d = np.array([0.01, 0.01])
ref = np.array([1.2 if k < 15 else (0.8 if k < 40 else -0.3) for k in range(100)])
traces = {}
for label, law in laws.items():
    x, s, ys = np.array([1.0, 0.0]), law.init(), []
    for r in ref:
        u, s = law.step(s, x, np.array([r]))
        ys.append((C @ x + D @ u)[0])
        x = A @ x + B @ u + d
    traces[label] = np.array(ys)
    print(f"{label:8s}: y[99] - r = {traces[label][-1] - ref[-1]:+.4f}")

fig, ax = plt.subplots(figsize=(7, 3))
ax.step(range(100), ref, "k:", where="post", label="r")
for label, y in traces.items():
    ax.plot(y, label=label)
ax.set_xlabel("k")
ax.set_ylabel("y")
ax.legend()
fig.tight_layout()
fig.savefig(OUT / "tracking_with_disturbance.png", dpi=80)
plt.close(fig)

# %% [markdown]
# ## VI The 3-state LQG example
#
# `Q_lqr = 5 I`, `R_lqr = 4`, `Q_kal = 10 I`, `R_kal = 0.01 I`: the closed loop and the
# estimator are stable, and the estimation error of a noiseless run vanishes.

# %%
A3 = np.array([[0.5, -0.9, -0.1], [0.9, 0.5, 0.1], [0.1, 0.0, 1.0]])
B3 = np.array([[1.0], [0.0], [0.0]])
C3 = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, -0.5]])
SYS3 = StateSpace(A3, B3, C3, None, 1.0)
K3 = lqr(SYS3, 5.0 * np.eye(3), 4.0 * np.eye(1)).K
kd3 = kalman(SYS3, 10.0 * np.eye(3), 0.01 * np.eye(2))
lqg = OutputFeedback(StateFeedback(K3), SteadyStateKalman.from_design(SYS3, kd3))
x, s = np.array([2.0, -1.0, 3.0]), lqg.init()
errors = []
for _ in range(30):
    xhat = lqg.estimator.estimate(s.estimator, C3 @ x)
    errors.append(np.linalg.norm(x - xhat))
    u, s = lqg.step(s, C3 @ x, np.zeros(0))
    x = A3 @ x + B3 @ u
print(
    f"|eig(A - B K)| max {np.max(np.abs(np.linalg.eigvals(A3 - B3 @ K3))):.3f}, "
    f"|eig(A - L C)| max {np.max(np.abs(kd3.poles)):.3f}"
)
print(f"estimation error: {errors[0]:.2f} at k = 0, {errors[-1]:.1e} at k = 29")

# %% [markdown]
# ## VI Measurement bias d^y = 3
#
# `A = [[1, 1.2], [0.1, 0.5]]`, R = 80, `Q_o = diag(20, 20)`, `R_o = 100`. The plain
# filter converges to a biased estimate, `E[e] = -(I - A + L C)^-1 L d^y`; the filter of
# the model augmented with a constant output disturbance estimates d^y instead.

# %%
A_b = np.array([[1.0, 1.2], [0.1, 0.5]])
SYS_B = StateSpace(A_b, B, C, D, 1.0)
K_b = lqr(SYS_B, np.eye(2), 80.0 * np.eye(1)).K
aug = with_output_disturbance(SYS_B)
filters = {
    "plain": (
        K_b,
        SteadyStateKalman.from_design(
            SYS_B, kalman(SYS_B, np.diag([20.0, 20.0]), 100 * np.eye(1)), "predictor"
        ),
    ),
    "augmented": (
        np.hstack([K_b, np.zeros((1, 1))]),
        SteadyStateKalman.from_design(
            aug, kalman(aug, np.diag([20.0, 20.0, 0.1]), 100 * np.eye(1)), "predictor"
        ),
    ),
}
rng = np.random.default_rng(0)
for label, (gain, est) in filters.items():
    law = OutputFeedback(StateFeedback(gain), est)
    x, s, err = np.array([-1.0, 10.0]), law.init(), []
    for _ in range(1500):
        u = law.command(s, None, np.zeros(0))
        y = C @ x + D @ u + 0.05 * rng.normal(size=1) + 3.0
        err.append(x - s.estimator.x[:2])
        _, s = law.step(s, y, np.zeros(0))
        x = A_b @ x + B @ u + 0.02 * rng.normal(size=2)
    mean_err = np.mean(err[1000:], axis=0)
    extra = f", d^y estimate {s.estimator.x[2]:.2f} (true 3)" if label == "augmented" else ""
    print(f"{label:9s}: mean estimation error {mean_err.round(3)}{extra}")

# %% [markdown]
# ## VII Quaternions (scalar first, Hamilton, body -> world)

# %%
q = deg2quat(30.0, 10.0, -5.0)  # yaw, pitch, roll in degrees
print("q =", q.round(4), " Euler ZYX (roll, pitch, yaw) deg:", np.degrees(to_euler(q)).round(3))
q_yaw = deg2quat(90.0, 0.0, 0.0)
print("90° yaw rotates body x to world:", qrotate(q_yaw, [1.0, 0.0, 0.0]).round(12))
print("q ⊗ q* =", qmul(q, q * [1, -1, -1, -1]).round(12))

# %% [markdown]
# ## VIII The EAGLE at hover

# %%
eagle = EagleQuadcopter()
prm = eagle.params
x_h, u_h = eagle.hover_state(), eagle.hover_input()
print(f"m = {prm.m} kg (000: 1.85 kg), tau_m = {prm.tau_m} s (000: 35 ms)")
print(f"hover: relative motor voltages {u_h.round(4)}")
lin = linearize(eagle, operating_point(eagle, x_h, u_h, label="hover"))
print("linearized at hover:", lin.nstates, "states,", lin.ninputs, "inputs")
print("figures in", OUT)
