"""Planning: three-phase closed forms, multi-joint synchronisation, waypoint paths."""

from dualarm.planning.base import TrajectoryBase, TrajectorySample
from dualarm.planning.path import PathTrajectory, plan_path
from dualarm.planning.profile import ThreePhaseProfile
from dualarm.planning.sync import MODES, plan_synchronized
from dualarm.planning.three_phase import (
    DurationBounds,
    JointMove,
    duration_bounds,
    min_duration,
    solve_fixed_accel,
    solve_min_accel,
)
from dualarm.planning.trajectory import Trajectory

__all__ = [
    "MODES",
    "DurationBounds",
    "JointMove",
    "PathTrajectory",
    "ThreePhaseProfile",
    "Trajectory",
    "TrajectoryBase",
    "TrajectorySample",
    "duration_bounds",
    "min_duration",
    "plan_path",
    "plan_synchronized",
    "solve_fixed_accel",
    "solve_min_accel",
]
