# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Reference 003: the robust quadrotor (E-SSPC + nonlinear H-infinity), with rotorlab
#
# **The document.** 003 is a journal article, "Critically Leveraging Theory for Optimal
# Control of Quadrotor Unmanned Aircraft Systems" (Pham and Han, Appl. Sci. 2024, 14(6),
# 2414): a 6-DOF quadrotor in Euler angles, an error-model state-space predictive
# controller (E-SSPC) in the outer loop, a nonlinear H-infinity controller in the inner
# loop, a Kalman filter, and Dryden wind at three sea states. It is
# `reference/003_5c3489f755d6c511.txt` (docs/references.md).
#
# **Sections covered here:** 2 (the model: table 1, the Euler-Lagrange form
# M(η) η̈ + C(η, η̇) η̇ = τ_η), 3.2-3.3 (the E-SSPC and nonlinear H-infinity laws as
# rotorlab's `ESSPC`, `NonlinearHinfAttitude` and their cascade, with the settings of
# `rotorlab/scenarios/data/robust.toml`), 3.5 and table 2 (Dryden turbulence at the sea
# states), 4.4 (the move from (0.3, 0.2, 0) m to (0.5, 0.5, 0.2) m with a 0.5 rad yaw
# error, here its first 2 s; `rotorlab run robust-track` flies all 8 s and reports
# the settling times), 4.5 (ITAE and ISE).

# %%
import os
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use(os.environ.get("MPLBACKEND", "Agg"))
import matplotlib.pyplot as plt
import numpy as np

from rotorlab.laws import ESSPC_REFERENCES
from rotorlab.linear import controllability
from rotorlab.metrics import ise, itae, step_info
from rotorlab.modeling import linearize, operating_point
from rotorlab.models import Quadrotor6DOF
from rotorlab.scenarios.robust import cascade_law, load_config
from rotorlab.sim import RK4, SEA_STATES_003, DrydenWind, FullStateOutput, StepReference, simulate

OUT = Path(tempfile.mkdtemp(prefix="rotorlab-003-"))

# %% [markdown]
# ## 2. The model (table 1) and its Euler-Lagrange form
#
# Table 1's inertias violate the rigid-body triangle inequality (Ixx + Iyy = 0.008 <
# Izz = 0.0084); rotorlab keeps them as printed and says so.

# %%
quad = Quadrotor6DOF.preset("003")
prm = quad.params
print(
    f"m = {prm.m} kg (003: 1.74), l = {prm.l} m (003: 0.21), Ixx = Iyy = {prm.Ixx}, Izz = {prm.Izz}"
)
eta = np.array([0.2, -0.1, 0.4])
M = quad.inertia_matrix(eta)
print("M(η) symmetric:", np.allclose(M, M.T), "; eigenvalues", np.linalg.eigvalsh(M).round(5))
op = operating_point(quad, quad.hover_state(), quad.hover_input(), label="hover")
plant = linearize(quad, op).discretize(0.002, "zoh")
print(controllability(plant))

# %% [markdown]
# ## 3.2-3.3 The cascade: E-SSPC outside, nonlinear H-infinity inside
#
# The settings of `robust.toml` (horizons, weights, the H-infinity weights ω1-ω3, ω_u
# and γ); the H-infinity design is closed-form (003's gains).

# %%
cfg = load_config()
dt_law = float(cfg["run"]["dt_law"])
law = cascade_law(quad, cfg, dt_law)
print(f"inner loop every {dt_law} s, outer every {law.outer_every} inner steps")
print("references of the E-SSPC:", ESSPC_REFERENCES)

# %% [markdown]
# ## 4.4 The move to (0.5, 0.5, 0.2) m, first 2 s
#
# From hover at (0.3, 0.2, 0) m with the yaw 0.5 rad off, towards (0.5, 0.5, 0.2) m and
# yaw 0, the true state fed back (003's case without the Kalman filter). 003 reports
# transients of 0.2-0.3 s; this loop, with rotorlab's settings and the model's thrust
# limit (thrust-to-weight 2, assumed), rises in 0.6-0.7 s and overshoots by 20-40 %
# (printed below): 003's transient times are not reproduced with these settings.

# %%
tr = cfg["track"]
x0 = quad.hover_state(tr["x0"])
x0[6:9] = tr["eta0"]
r = np.zeros(len(ESSPC_REFERENCES))
r[:3], r[-1] = tr["xr"], tr["psi_r"]
res = simulate(
    FullStateOutput(quad),
    law,
    x0=x0,
    u0=quad.hover_input(),
    t_final=2.0,
    dt_law=dt_law,
    reference=StepReference([0.0], [r]),
    integrator=RK4(dt=dt_law),
    fast=False,
)
err = res.x[:, :3] - np.asarray(tr["xr"])
print(f"{res.outcome.status}: position at 2 s {res.x[-1, :3].round(3)} m (target {tr['xr']})")
print(f"yaw at 2 s: {res.state('psi')[-1]:.4f} rad (from 0.5)")
# 003 sect. 4.4 prints transient times of 0.3, 0.2, 0.3 s for x, y, z (robust.toml's
# transient_003); ours are the 2 % rise and the overshoot of this step
for i, axis in enumerate("xyz"):
    info = step_info(res.t, res.x[:, i], target=tr["xr"][i])
    print(
        f"{axis}: transient 003 {tr['transient_003'][i]} s; ours rise {info.rise_time:.2f} s, "
        f"overshoot {100 * info.overshoot:.0f} %"
    )
for i, axis in enumerate("xyz"):
    print(f"{axis}: ITAE {itae(res.t, err[:, i]):.4f} m s², ISE {ise(res.t, err[:, i]):.5f} m² s")

fig, ax = plt.subplots(figsize=(6, 3))
for i, axis in enumerate("xyz"):
    ax.plot(res.t, res.x[:, i], label=axis)
ax.set_xlabel("t (s)")
ax.set_ylabel("position (m)")
ax.legend()
fig.tight_layout()
fig.savefig(OUT / "track_first_2s.png", dpi=80)
plt.close(fig)

# %% [markdown]
# ## 3.5 and table 2: Dryden turbulence at the sea states
#
# rotorlab reads table 2's intensity as σ / Ū and its gust scale ±g as a 3σ bound
# (003 does not define its columns). A 60 s sample of each sea state's wind (per axis):

# %%
rng = np.random.default_rng(3)
for name, sea in SEA_STATES_003.items():
    wind = DrydenWind.sea_state(name)
    state = wind.init(rng, ())
    samples = []
    for k in range(3000):
        w, state = wind.sample(state, 0.02 * k)
        samples.append(w)
    std = np.std(np.array(samples), axis=0)
    print(
        f"{name:8s} (table 2: {100 * sea.turbulence_intensity:.0f} %, "
        f"±{sea.gust_amplitude:g} m/s): "
        f"sample σ per axis {std.round(3)} m/s"
    )
print("figures in", OUT)
