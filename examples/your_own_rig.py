# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Your own rig: a cart-pole from its energies to C in the loop
#
# This notebook starts where a lab team starts: a rig that is not one of rotorlab's,
# here an inverted pendulum on a cart (a pole of mass `m` and length `l` on a cart of
# mass `M`, pushed by a force `F`, |F| <= 10 N). It walks the whole workflow with
# rotorlab's public API:
#
# 1. the model from its kinetic and potential energy (`rotorlab.modeling.lagrangian_model`);
# 2. trim at the upright equilibrium, linearize, discretize (zero-order hold, 20 ms);
# 3. controllability and observability from the two measured outputs (cart position,
#    pole angle);
# 4. an LQG (LQR + steady-state Kalman filter) and an MPC with the force bound, both
#    fed the Kalman estimate;
# 5. closed-loop simulations of the nonlinear model with sensor noise;
# 6. the LQG generated as ANSI C, compiled, and flown in the loop in place of the
#    Python law (software in the loop), step for step equal to it.
#
# Conventions (docs/conventions.md): SI units, `u = u_eq - K (x - x_eq)`, observers
# `x̂⁺ = A x̂ + B u + L (y - C x̂)`. Run it as a script (`python examples/your_own_rig.py`)
# or open it in Jupyter with jupytext.

# %%
import os
import shutil
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use(os.environ.get("MPLBACKEND", "Agg"))
import matplotlib.pyplot as plt
import numpy as np
import sympy as sp
from sympy.physics import mechanics

from rotorlab.design import kalman, lqr, mpc
from rotorlab.laws import MPC, OutputFeedback, StateFeedback, SteadyStateKalman
from rotorlab.linear import controllability, observability
from rotorlab.metrics import iae
from rotorlab.modeling import lagrangian_model, linearize, trim
from rotorlab.sim import RK4, Sensor, simulate

OUT = Path(tempfile.mkdtemp(prefix="rotorlab-own-rig-"))

# %% [markdown]
# ## 1. The model from its energies
#
# Coordinates: cart position `p` (m) and pole angle `theta` (rad, 0 upright, positive
# tipping towards +p). The pole is a uniform rod (inertia `m l² / 3` about its hinge);
# the cart has viscous friction `c` and the hinge `c_theta`.

# %%
p, theta = mechanics.dynamicsymbols("p theta")
t = mechanics.dynamicsymbols._t
M, m, l, c, c_theta, g, F = sp.symbols("M m l c c_theta g F")
pd, thd = p.diff(t), theta.diff(t)
# centre of the rod at (p + l/2 sin(theta), l/2 cos(theta))
xc, yc = p + l / 2 * sp.sin(theta), l / 2 * sp.cos(theta)
T = M * pd**2 / 2 + m * (xc.diff(t) ** 2 + yc.diff(t) ** 2) / 2 + m * l**2 / 24 * thd**2
V = m * g * yc
D = (c * pd**2 + c_theta * thd**2) / 2  # Rayleigh dissipation
params = {"M": 0.5, "m": 0.2, "l": 0.6, "c": 0.1, "c_theta": 0.002, "g": 9.81}
cartpole = lagrangian_model(
    T,
    V,
    [p, theta],
    forces=[F, 0],
    dissipation=D,
    inputs=[F],
    params=params,
    input_bounds=(-10.0, 10.0),
    name="CartPole",
)
print("states:", cartpole.states, " inputs:", cartpole.inputs)

# %% [markdown]
# ## 2. Trim, linearize, discretize
#
# `trim` solves `f(x, u) = 0` near a guess with the chosen states and inputs held; the
# upright pole with the cart at rest needs zero force. `linearize` differentiates the
# model at the operating point (here `method="exact"`: the sympy Jacobians).

# %%
op = trim(cartpole, x_guess=np.zeros(4), u_guess=np.zeros(1), fixed_states=("p",))
print(f"trim: x = {op.x}, u = {op.u}, residual {op.residual:.1e}")
lin = linearize(cartpole, op, method="exact")  # outputs: the coordinates (p, theta)
print("continuous poles:", np.round(np.linalg.eigvals(lin.A), 3))
DT = 0.02  # s
plant = lin.discretize(DT, "zoh")
print(controllability(plant))
print(observability(plant))

# %% [markdown]
# ## 3. LQG: LQR on the state, Kalman filter from (p, theta)
#
# Sensor noise: encoder-grade position (σ = 1 mm) and angle (σ = 2 mrad); the filter is
# designed with these variances and a process noise on the force channel.

# %%
Q = np.diag([10.0, 50.0, 1.0, 1.0])
R = np.array([[0.1]])
K = lqr(plant, Q, R)
print("LQR gain K:", np.round(K.K, 3))
print(
    "closed-loop |eig(A - B K)|:", np.round(np.abs(np.linalg.eigvals(plant.A - plant.B @ K.K)), 4)
)
Rv = np.diag([1e-3**2, 2e-3**2])  # m², rad²
Qw = 0.05 * plant.B @ plant.B.T + 1e-8 * np.eye(4)  # force noise of 0.22 N rms
kf = kalman(plant, Qw, Rv)
estimator = SteadyStateKalman(plant, kf.L, kf.M)
lqg = OutputFeedback(StateFeedback(K.K, u_min=-10.0, u_max=10.0), estimator)

# %% [markdown]
# ## 4. MPC with |F| <= 10 N on the same estimate
#
# Horizon 20 samples (0.4 s), the LQR weights, the Riccati solution as terminal cost
# (so where the bound is inactive the MPC is the LQR), solved by DAQP each sample.

# %%
design = mpc(plant, Q, R, 20, u_min=-10.0, u_max=10.0)
mpc_law = OutputFeedback(MPC(design), estimator)

# %% [markdown]
# ## 5. Closed loop on the nonlinear model, with sensor noise
#
# The pole starts 0.2 rad from upright, the cart at 0.3 m; 3 s at 50 Hz. The reference of
# both laws is the operating point (zero): the LQR law takes none, the MPC its tracked
# outputs.

# %%
sensor = Sensor(["p", "theta"], noise_variance=[1e-3**2, 2e-3**2])
x0 = np.array([0.3, 0.2, 0.0, 0.0])
runs = {}
for label, law in (("LQG", lqg), ("MPC + Kalman", mpc_law)):
    runs[label] = simulate(
        cartpole,
        law,
        x0=x0,
        t_final=3.0,
        dt_law=DT,
        sensors=sensor,
        rng=np.random.default_rng(1),
        integrator=RK4(dt=DT / 2),  # 10 ms steps: the fastest pole is 5.7 rad/s
        fast=False,
    )
for label, res in runs.items():
    th = res.x[:, 1]
    print(
        f"{label:13s}: {res.outcome.status}, peak |F| = {np.max(np.abs(res.u_cmd)):.2f} N, "
        f"final |theta| = {abs(th[-1]):.4f} rad, IAE(theta) = {iae(res, output='theta'):.3f} rad s"
    )

# %% [markdown]
# The filter starts at the operating point (zero), not at the true state, so the first
# commands push the wrong way until the estimate catches up; the force bound is then
# active for a few samples. On this start the MPC's commands equal the clipped LQR's to
# round-off (the bound binds only at the head of the horizon, where saturating is also
# the constrained optimum); the MPC earns its cost when constraints bind later in the
# horizon (a rate limit, a track-length bound on the cart: `mpc(..., x_max=...)`).

# %%
lqg_run, mpc_run = runs["LQG"], runs["MPC + Kalman"]
saturated = int(np.sum(np.abs(lqg_run.u_cmd[:, 0]) >= 10.0 - 1e-9))
print(f"LQG samples at the 10 N bound: {saturated}")
print(f"max |F_MPC - F_LQG| = {np.max(np.abs(mpc_run.u_cmd - lqg_run.u_cmd)):.1e} N")

# %%
fig, axes = plt.subplots(3, 1, sharex=True, figsize=(7, 6))
for label, res in runs.items():
    axes[0].plot(res.t, res.x[:, 0], label=label)
    axes[1].plot(res.t, res.x[:, 1], label=label)
    axes[2].plot(res.t, res.u_cmd[:, 0], label=label)
axes[0].set_ylabel("p (m)")
axes[1].set_ylabel("theta (rad)")
axes[2].set_ylabel("F (N)")
axes[2].set_xlabel("t (s)")
axes[0].legend()
fig.tight_layout()
fig.savefig(OUT / "cartpole.png", dpi=80)
plt.close(fig)
print("figure:", OUT / "cartpole.png")

# %% [markdown]
# ## 6. The LQG as C, flown in the loop
#
# `CompiledLaw` generates ANSI C89 for the law (`rotorlab.codegen.generate_c` writes the
# same files for a flight computer: `<name>.h`, `<name>.c`, a Makefile and a test
# program), compiles it as a shared library and calls its `step` from the simulator.
# With the same noise seed, the C law's flight equals the Python law's to round-off.

# %%
if shutil.which("gcc") is None:
    print("gcc not found: skipping the software-in-the-loop run")
else:
    from rotorlab.codegen import CompiledLaw

    c_law = CompiledLaw(lqg, "cartpole_lqg", build_dir=OUT / "c")
    print("generated:", sorted(f.name for f in c_law.generated.directory.glob("*.[ch]")))
    sil = simulate(
        cartpole,
        c_law,
        x0=x0,
        t_final=3.0,
        dt_law=DT,
        sensors=sensor,
        rng=np.random.default_rng(1),
        integrator=RK4(dt=DT / 2),  # 10 ms steps: the fastest pole is 5.7 rad/s
        fast=False,
    )
    gap = float(np.max(np.abs(sil.x - runs["LQG"].x)))
    print(f"C in the loop vs Python: max |x_C - x_py| = {gap:.2e}")
    assert gap < 1e-9, gap  # round-off only

# %% [markdown]
# For the flight computer: `generate_c` writes the law with a Makefile and a test
# program that replays vectors recorded from the Python law (here 500 steps of a noisy
# closed loop on the linear model) and prints `N passed, N failed`.

# %%
if shutil.which("gcc") is not None:
    from rotorlab.codegen import build, generate_c
    from rotorlab.codegen import run as run_c_test

    gen = generate_c(
        lqg, "cartpole_lqg", out_dir=OUT / "flight", steps=500, rng=np.random.default_rng(2)
    )
    print("flight files:", sorted(p.name for p in gen.directory.iterdir()))
    result = run_c_test(build(gen))
    print(f"C test program: {result.passed} passed, {result.failed} failed")
    assert result.failed == 0
