"""Quick start with the Python API: load the robot, solve one case, plot it.

Run as a script (``python examples/quickstart.py [OUT_DIR]``) or cell by cell in a
notebook. The test suite runs it headless.
"""

# %% Load the robot and check the model
import sys
from pathlib import Path

import numpy as np

import parapath as pp
from parapath.reporting.figures import save_figure, time_series_figure

robot = pp.default_robot()
pose = pp.forward_kinematics(robot.geometry, np.radians([60.0, 50.0, 80.0]))
print("strokes at the start [mm]:", np.round(pose.stroke * 1e3, 3))

# %% The paper's problem with the weighting (0.8, 0.2)
problem = pp.paper_problem(weights=(0.8, 0.2), energy_measure="mean_absolute_power")
result = pp.minimize(problem, method="hybrid", seed=0)
print(
    f"f = {result.f:.4f}, E = {result.energy:.4g} {problem.energy_unit}, T = {result.time:.3f} s"
)
print(f"first-order optimality {result.first_order_optimality:.1e}, feasible {result.feasible}")

# %% Sample the optimum and plot the torques against the guess
guess = problem.states(problem.x_guess, 201)
best = problem.states(result.x, 201)
fig = time_series_figure(
    guess["t"], guess["tau"], best["t"], best["tau"], quantity="torque", title="torques"
)
out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("results/quickstart")
print("wrote", save_figure(fig, out / "torques.png"))
