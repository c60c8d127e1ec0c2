# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Reference 004: the 12-state quadcopter case study, with rotorlab
#
# **The document.** 004 is a simulation report (MATLAB/Simulink), "CASE STUDY:
# QUADCOPTER / Quadcopter exercise - Simulation Report": a first page with one run of
# the 7-checkpoint course (observer, 0.1 kg payload, 7/7 checkpoints, average 3.357 s),
# then a project report. It is `reference/004_b57790f18b30a6de.txt` (docs/references.md).
#
# **Sections covered here:** 1.1 (state-space model by linearization at hover; the
# symbolic B), 1.2 (figure 2: linear against nonlinear step response; Tustin
# discretization, eq. 6-9, T_s = 0.05 s), 2.1 (reference gains N_x, N_u of eq. 10-11;
# LQR with the weights of footnote 1; "with the payload all checkpoints are missed"),
# 2.2 (integral action, eq. 13-14; the controllability rank 15 of footnote 2; the
# weights of footnote 3), 2.3 (Kalman filter with the noise variances of eq. 15 and
# σ²_state = 1e-6), and the first page (the course flown with LQG and the payload).
#
# Each cell prints 004's number (where it prints one) beside ours. Run as a script
# (`python examples/ref004_quadcopter_course.py`) or open with jupytext.

# %%
import os
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use(os.environ.get("MPLBACKEND", "Agg"))
import matplotlib.pyplot as plt
import numpy as np
import scipy.linalg as sla
from scipy.integrate import solve_ivp

from rotorlab.design import kalman, lqi, lqr, tracking_gains
from rotorlab.laws import IntegralStateFeedback, StateFeedback
from rotorlab.linear import StateSpace, controllability, with_integral_action
from rotorlab.modeling import linearize, operating_point
from rotorlab.models import Quadrotor6DOF
from rotorlab.scenarios import get_scenario
from rotorlab.scenarios.quad_course import weight_matrices
from rotorlab.sim import RK4, FullStateOutput, PayloadChange, StepReference, simulate

OUT = Path(tempfile.mkdtemp(prefix="rotorlab-004-"))

# %% [markdown]
# ## 1.1 The model and its equilibrium
#
# 004 linearizes at hover at the origin with zero angles (eq. 1). rotorlab's
# `Quadrotor6DOF` with the "004" preset has the states `(x, y, z, vx, vy, vz, phi,
# theta, psi, p, q, r)` and the inputs `(thrust, tau_x, tau_y, tau_z)`; 004's inputs are
# the four motor commands `c_i` (rotor thrust `k cm c_i`), which the model's mixer maps.

# %%
model = Quadrotor6DOF.preset("004")
prm = model.params
print(f"m = {prm.m} kg, l = {prm.l} m, Ixx = {prm.Ixx}, Iyy = {prm.Iyy}, Izz = {prm.Izz} kg m²")
x_eq, u_eq = model.hover_state(), model.hover_input()
op = operating_point(model, x_eq, u_eq, label="hover")
print(f"hover input {u_eq} (N, N m), residual |f| = {op.residual:.1e}")
c_hover = np.full(4, prm.m * prm.g / (4 * prm.thrust_gain))
print(f"sum of hover motor commands: 004 163.5, ours {c_hover.sum():.1f}")

# %%
lin = linearize(model, op)  # complex step: exact to round-off
# B in 004's inputs (motor commands): B_c = B · d(thrust, tau)/dc
mixer = model.motor_commands_to_inputs(np.eye(4)).T  # column j: inputs of command e_j
B_c = lin.B @ mixer
print(f"B(6,1)  = k cm / m      : 004 0.06, ours {B_c[5, 0]:.4f}")
print(f"B(10,1) = L k cm / Ixx  : 004 1.5,  ours {B_c[9, 0]:.4f}")
print(f"B(12,1) = b cm / Izz    : 004 0.1,  ours {B_c[11, 0]:.4f}")
print("A(4,4) = -Kd/m (drag):", lin.A[3, 3])

# %% [markdown]
# ## 1.2 Figure 2: the linear and the nonlinear model, step response
#
# A thrust step of +10 % of the weight and a small roll torque step from hover, 1 s: the
# linear model (exact ZOH response, `expm`) beside the nonlinear one (`solve_ivp`).

# %%
du = np.array([0.1 * prm.m * prm.g, 2e-4, 0.0, 0.0])
t_grid = np.linspace(0.0, 1.0, 101)
sol = solve_ivp(
    lambda t, x: model.f(x, u_eq + du), (0, 1), x_eq, t_eval=t_grid, rtol=1e-10, atol=1e-12
)
n, m = lin.B.shape
x_lin = []
for tk in t_grid:
    blk = np.zeros((n + m, n + m))
    blk[:n, :n], blk[:n, n:] = lin.A * tk, lin.B * tk
    x_lin.append(x_eq + sla.expm(blk)[:n, n:] @ du)
x_lin = np.array(x_lin)
gap = np.max(np.abs(sol.y.T - x_lin), axis=0)
print(
    f"max |nonlinear - linear| over 1 s: z {gap[2]:.2e} m, y {gap[1]:.2e} m, phi {gap[6]:.2e} rad"
)
fig, axes = plt.subplots(1, 3, figsize=(10, 3))
for ax, i, label in zip(axes, (2, 1, 6), ("z (m)", "y (m)", "phi (rad)"), strict=True):
    ax.plot(t_grid, sol.y[i], label="nonlinear")
    ax.plot(t_grid, x_lin[:, i], "--", label="linear")
    ax.set_xlabel("t (s)")
    ax.set_ylabel(label)
axes[0].legend()
fig.tight_layout()
fig.savefig(OUT / "fig2_linear_vs_nonlinear.png", dpi=80)
plt.close(fig)

# %% [markdown]
# Tustin at T_s = 0.05 s: `discretize(..., "tustin")` against 004's eq. (6)-(9) written out.

# %%
Ts = 0.05
plant = lin.discretize(Ts, "tustin")
I = np.eye(n)
inv = np.linalg.inv(I - lin.A * Ts / 2)
eq6_9 = (
    inv @ (I + lin.A * Ts / 2),
    inv @ lin.B * Ts,
    lin.C @ inv,
    lin.D + lin.C @ inv @ lin.B * Ts / 2,
)
diffs = [
    np.max(np.abs(a - b)) for a, b in zip((plant.A, plant.B, plant.C, plant.D), eq6_9, strict=True)
]
print("max |ours - eq. 6-9| for Ad, Bd, Cd, Dd:", [f"{d:.1e}" for d in diffs])

# %% [markdown]
# ## 2.1 Reference gains and LQR (footnote 1)

# %%
print(controllability(plant))
tg = tracking_gains(plant, ["x", "y", "z"])
print("Nx", tg.Nx.shape, "Nu", tg.Nu.shape, "(004: 12x3 and 4x3)")
w1 = dict(w_z=25, w_pos=9.5, w_angle=0.4, w_v=0.4, w_angv=1.1, w_stab=2, w_inp=0.1)
Q, R = weight_matrices(w1, model, integral=False)
d_lqr = lqr(plant, Q, R)
print(f"LQR: spectral radius of A - B K = {np.max(np.abs(d_lqr.poles)):.4f} (< 1: stable)")

# %% [markdown]
# ## 2.2 Integral action (eq. 13-14, footnotes 2 and 3)

# %%
aug = with_integral_action(plant, ["x", "y", "z"])
aug_u = StateSpace(aug.A, aug.B[:, :4], aug.C, dt=Ts)  # driven by the plant inputs only
rep = controllability(aug_u)
print(f"controllability rank of the augmented system: 004 15, ours {rep.rank}")
w3 = dict(w_int=2, w_z=1, w_pos=1, w_angle=5, w_v=1, w_angv=1.1, w_stab=10, w_inp=2)
Qi, Ri = weight_matrices(w3, model, integral=True)
d_lqi = lqi(plant, Qi, Ri, ["x", "y", "z"])
print(f"LQI: spectral radius = {np.max(np.abs(d_lqi.poles)):.4f}")

# %% [markdown]
# A 1 m step in x and z with the 0.1 kg payload the design does not know, 6 s, full
# state: the LQR (no integrator) hovers low, the LQI reaches the reference (004: "proper
# flight height is not reached" without an integrator; "the quadcopter is able to
# handle the payload with integral control").

# %%
lqr_law = StateFeedback(
    d_lqr.K,
    Nx=tg.Nx,
    Nu=tg.Nu,
    x_eq=x_eq,
    u_eq=u_eq,
    u_min=model.input_bounds[0],
    u_max=model.input_bounds[1],
)
lqi_law = IntegralStateFeedback.from_system(
    plant,
    d_lqi.Kx,
    d_lqi.Kz,
    ["x", "y", "z"],
    x_eq=x_eq,
    u_eq=u_eq,
    u_min=model.input_bounds[0],
    u_max=model.input_bounds[1],
    anti_windup="clamping",
)
step = StepReference([0.0], [[1.0, 0.0, 1.0]])
results = {}
for label, law in (("LQR", lqr_law), ("LQI", lqi_law)):
    results[label] = simulate(
        FullStateOutput(model),
        law,
        x0=x_eq,
        u0=u_eq,
        t_final=6.0,
        dt_law=Ts,
        reference=step,
        disturbances=[PayloadChange(0.1)],
        integrator=RK4(dt=Ts / 5),
        fast=False,
    )
for label, res in results.items():
    z_end = res.state("z")[-1]
    print(f"{label}: z(6 s) = {z_end:.3f} m (reference 1 m), x(6 s) = {res.state('x')[-1]:.3f} m")

# %% [markdown]
# ## 2.3 Kalman filter (eq. 15, σ²_state = 1e-6)
#
# Eq. (15) lists five variances for six outputs (an entry dropped): all three
# positions get σ²_pos = 2.5e-5 m², the three angles σ²_ang = 7.57e-5 rad².

# %%
Rv = np.diag([2.5e-5] * 3 + [7.57e-5] * 3)
kf = kalman(plant, 1e-6 * np.eye(12), Rv)
rho_est = np.max(np.abs(np.linalg.eigvals(plant.A - kf.L @ plant.C)))
print(f"Kalman: spectral radius of A - L C = {rho_est:.4f}")

# %% [markdown]
# ## First page: the course with LQG and the 0.1 kg payload
#
# The `quad-course` scenario wires these parts (the LQI of its TOML, retuned, with a
# Kalman filter that estimates the payload's thrust bias) and flies rotorlab's own
# 7-checkpoint course on 004's step references: 004 does not print its checkpoints,
# so the segment times are comparable in kind, not one for one.

# %%
report = get_scenario("quad-course").run(controller="lqg", reference="steps", plots=False)
times_004 = [3.550, 3.700, 4.150, 4.450, 4.100, 2.350, 1.200]
print(f"checkpoints: 004 7/7, ours {report['checkpoints_reached']}/{report['checkpoints_total']}")
for i, (a, b) in enumerate(zip(times_004, report["segment_times_s"], strict=True)):
    print(f"segment {i + 1}: 004 {a:.3f} s, ours {b:.3f} s")
print(f"average: 004 3.357 s, ours {report['average_time_s']:.3f} s")
print("figures and data in", OUT)
