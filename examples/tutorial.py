# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Tutorial: from the paper's problem to your own robot
#
# This notebook walks through parapath's Python API: the paper's CaPaMan problem, one
# optimisation, the energy-time Pareto front, the energy a drive draws, the Delta robot's
# pick-and-place cycle and a robot of your own given as an MJCF file. Every run uses a
# small evaluation budget (`BUDGET`), so the whole notebook takes well under a minute;
# raise it for converged results. It is kept as a pair: `examples/tutorial.py`
# (jupytext percent format, the one to edit and diff) and `examples/tutorial.ipynb`.
#
# Units: SI inside (m, rad, s, N m, J); degrees and millimetres only where a name says so.

# %%
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import parapath as pp
from parapath.config import load_config
from parapath.problem import cycle_summary, return_problem

BUDGET = 400  # evaluations per optimisation: small, for a quick tour
HERE = Path.cwd()  # the notebook runs in examples/

# %% [markdown]
# ## 1. The paper's problem
#
# Oliveira, Saramago, Carvalho & Ceccarelli plan a rest-to-rest move of CaPaMan with
# degree-4 B-splines and minimise `f = w1 E/E0 + w2 T/T0`. `paper_problem` builds
# that problem; `mean_absolute_power` is the energy measure that reproduces their Table 2
# (`docs/problem.md`, section 7).

# %%
problem = pp.paper_problem(weights=(0.8, 0.2), energy_measure="mean_absolute_power")
print(problem.robot.name, "with", problem.n_var, "design variables (control points and T)")
print(f"guess: T0 = {problem.time_guess} s, E0 = {problem.energy_guess:.4g} {problem.energy_unit}")

# %% [markdown]
# ## 2. One optimisation
#
# `minimize` runs a method (the gradient-based `hybrid` by default) and returns a
# `Result`: the cost, energy, travel time, the verdict on a dense time grid and the
# trajectory a controller can use.

# %%
result = pp.minimize(problem, method="hybrid", seed=0, budget=BUDGET)
unit = problem.energy_unit
print(f"f = {result.f:.4f}, E = {result.energy:.4g} {unit}, T = {result.time:.3f} s")
print("feasible on the dense grid:", result.feasible)

guess = problem.states(problem.x_guess, 201)
best = problem.states(result.x, 201)
fig, axes = plt.subplots(1, 2, figsize=(10, 3.2))
for k in range(3):
    axes[0].plot(guess["t"], np.degrees(guess["q"][:, k]), "--", color=f"C{k}")
    axes[0].plot(best["t"], np.degrees(best["q"][:, k]), color=f"C{k}", label=f"crank {k + 1}")
    axes[1].plot(guess["t"], guess["tau"][:, k], "--", color=f"C{k}")
    axes[1].plot(best["t"], best["tau"][:, k], color=f"C{k}")
axes[0].set(xlabel="t [s]", ylabel="crank angle [deg]", title="guess dashed, optimum solid")
axes[1].set(xlabel="t [s]", ylabel="torque [N m]", title="actuator torques")
axes[0].legend()
fig.tight_layout()

# %% [markdown]
# ## 3. The Pareto front
#
# Instead of one weighting, `pareto` finds the whole energy-time trade-off: the energy
# minimised at fixed travel times, each solve warm-started from its neighbour
# (`method="nsga2"` gives the evolutionary front). The weighted optimum should sit on it.

# %%
front = pp.pareto(problem, seed=0, n_points=5)
order = np.argsort(front.time)
fig, ax = plt.subplots(figsize=(5, 3.2))
ax.plot(front.time[order], front.energy[order], "o-", ms=4, label=f"front ({len(order)} points)")
ax.plot(result.time, result.energy, "*", ms=12, label="w = (0.8, 0.2)")
ax.plot(problem.time_guess, problem.energy_guess, "kx", label="guess")
ax.set(xlabel="travel time T [s]", ylabel=f"E [{problem.energy_unit}]")
ax.legend()
fig.tight_layout()

# %% [markdown]
# ## 4. The energy a drive draws
#
# `examples/electrical.toml` puts motor and gearbox models behind the cranks
# (`docs/actuators.md`): the objective becomes the electrical energy (copper, friction and
# gearbox losses included, regeneration over a common bus) and the motor limits hold in
# continuous time.

# %%
electrical, cfg = load_config(HERE / "electrical.toml")
drive = pp.minimize(electrical, method=cfg.method, seed=0, budget=BUDGET)
print(f"electrical energy {drive.energy:.4g} {electrical.energy_unit}, T = {drive.time:.3f} s")
print("feasible (motor torque, current and speed limits too):", drive.feasible)

# %% [markdown]
# ## 5. The Delta robot's pick-and-place cycle
#
# `examples/delta_pick_place.toml` is the Adept cycle on a Delta robot over a keep-out box.
# The way back is the same problem with start and end swapped; `cycle_summary` adds the
# two moves.

# %%
out, cfg = load_config(HERE / "delta_pick_place.toml")
moves = [pp.minimize(p, cfg.method, seed=0, budget=BUDGET) for p in (out, return_problem(out))]
print(cycle_summary(moves).line())

st = out.states(moves[0].x, 201)
xyz = out.robot.platform_pose(st["q"])[0] * 1e3
fig, ax = plt.subplots(figsize=(5, 3))
ax.plot(xyz[:, 0], xyz[:, 2])
ax.set(xlabel="x [mm]", ylabel="z [mm]", title="Delta: the platform centre, out", aspect="equal")
fig.tight_layout()

# %% [markdown]
# ## 6. Bring your own robot: an MJCF file
#
# `examples/five_bar.toml` names an MJCF model (`examples/robots/five_bar.xml`), its
# actuated joints and the platform site; parapath closes the loop, solves the inverse
# kinematics and the dynamics from MuJoCo (`docs/mjcf.md`). No Python model is written.

# %%
five_bar, cfg = load_config(HERE / "five_bar.toml")
fb = pp.minimize(five_bar, cfg.method, seed=0, budget=BUDGET)
print(f"{five_bar.robot.name}: T = {fb.time:.3f} s, E = {fb.energy:.4g} {five_bar.energy_unit}")

sk = five_bar.robot.skeleton(five_bar.states(fb.x, 5)["q"].T)
fig, ax = plt.subplots(figsize=(5, 3.5))
for i in range(sk.n_states):
    for link in sk.links:
        a, b = sk.points[link.a][i] * 1e3, sk.points[link.b][i] * 1e3
        ax.plot([a[0], b[0]], [a[2], b[2]], color=plt.cm.viridis(i / (sk.n_states - 1)))
ax.set(xlabel="x [mm]", ylabel="z [mm]", title="the five-bar along its optimum", aspect="equal")
fig.tight_layout()

# %% [markdown]
# ## Next
#
# - `parapath paper` reproduces the paper's Table 2 and Figures 5-10 into a report with a
#   3D view of the mechanism; `parapath delta` does the same for the Delta cycle.
# - `parapath optimize CONFIG --report` writes the result files and a report for any robot.
# - `parapath sweep` runs many optimisations on Dask (`docs/sweeps.md`).
