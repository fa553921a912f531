"""Motion refinement: grips, swings (OMPL), timing, trajectories and their checks."""

from .checks import TrajectoryCheck, check_trajectory, trajectory_stances
from .refine import MotionPlan, MotionStatus, RefineOptions, StepFailure, plan_motion, refine_route
from .swing import SwingOptions, SwingResult, ompl_planners, plan_swing
from .timing import time_parameterise
from .trajectory import Trajectory, load_trajectory, trajectory_from_dict

__all__ = ["MotionPlan", "MotionStatus", "RefineOptions", "StepFailure", "SwingOptions", "SwingResult",
           "Trajectory", "TrajectoryCheck", "check_trajectory", "load_trajectory", "ompl_planners", "plan_motion",
           "plan_swing", "refine_route", "time_parameterise", "trajectory_from_dict", "trajectory_stances"]
