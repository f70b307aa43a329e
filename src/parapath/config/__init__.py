"""Problem configuration files and named presets.

A config is a TOML file (or a mapping of the same layout) with the sections below; every
key is optional and defaults to the paper's numerical example (Section 5). Units are in
the key names (deg, mm, s, N m) and converted to SI here::

    preset = "paper"                  # start from a named preset (default "paper")

    [task]                            # either crank angles ...
    alpha_start_deg = [60, 50, 80]    # (<group>_start_deg for revolute, _mm for prismatic
    alpha_end_deg = [90, 120, 100]    #  actuators: the robot's joint_group, e.g. theta)
    # position_start_mm = [x, y, z]   # ... or platform-centre positions (inverse kinematics)
    # position_end_mm = [x, y, z]
    # orientation_start_deg = [yaw, pitch, roll]   # with positions, for a 6-DOF platform:
    # orientation_end_deg = [yaw, pitch, roll]     # Z-Y-X angles of the platform

    [objective]
    weights = [0.8, 0.2]              # (w1, w2), normalised to sum to one
    energy_measure = "mean_absolute_power"   # or "electrical", "mean_electrical_power"
    # actuators = true                # the drive model and motor limits (docs/actuators.md);
                                      # default: on with the electrical measures

    [time]
    guess_s = 2.0                     # T0 of the guess trajectory
    min_s = 1.0
    max_s = 3.0

    [trajectory]
    n_ctrl = 8                        # control points per crank
    samples_per_span = 25             # quadrature grid: samples per knot span (>= 8)
    # n_samples = 101                 # or an explicit odd sample count (>= 8 per span)
    zero_acceleration = false
    guess_shape = 0.0

    [limits]                          # all optional
    torque_max_nm = 1.0               # scalar or one per actuated joint (revolute)
    torque_min_nm = -1.0
    velocity_max_deg_s = 200
    acceleration_max_deg_s2 = 2000
    jerk_max_deg_s3 = 50000
    # force_max_n = 800               # prismatic actuators instead: forces in N and rates
    # force_min_n = -800              # in mm/s^j (velocity_max_mm_s,
    # velocity_max_mm_s = 300         # acceleration_max_mm_s2, jerk_max_mm_s3)
    min_singularity = 0.1

    [path]                            # optional Cartesian limits on the platform centre
    keep_out_mm = [[-127.5, -200, -1300], [127.5, 200, -1080]]   # a box (or a list of boxes)
    keep_out_margin_mm = 5            # clearance from the box (default 0)
    via_mm = [[-152.5, 0, -1075]]     # via points, passed within the tolerance
    via_tolerance_mm = 2              # (default 1)

    [robot]                           # overrides of parapath/robots/capaman/data/capaman.toml, or
    # file = "my_robot.toml"          # a robot file (relative to this config), or
    # kind = "mjcf"                   # a robot from an MJCF file (docs/mjcf.md):
    # file = "five_bar.xml"           #   the MJCF file (relative to this config),
    # actuated = ["j1", "j2"]         #   the actuated joints, platform = "<site/body>"
    [robot.actuators]                 # overrides of the robot's drives (docs/actuators.md)
    # regeneration = "bus"

    [optimizer]
    method = "hybrid"
    seed = 0"""

from ..robots.capaman.model import PAPER_ALPHA_END, PAPER_ALPHA_START
from .loader import load_config, paper_problem, problem_from_config
from .presets import (
    CONFIG_SCHEMA,
    DEFAULT_PRESET,
    PAPER_WEIGHTS,
    PRESETS,
    OptimizerConfig,
    check_config_types,
    merge_config,
)

__all__ = [
    "CONFIG_SCHEMA",
    "DEFAULT_PRESET",
    "PAPER_ALPHA_END",
    "PAPER_ALPHA_START",
    "PAPER_WEIGHTS",
    "PRESETS",
    "OptimizerConfig",
    "check_config_types",
    "load_config",
    "merge_config",
    "paper_problem",
    "problem_from_config",
]
