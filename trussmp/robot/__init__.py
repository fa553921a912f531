"""The spatial cellular robot: module files, URDF export, kinematics and grip IK."""

from .ik import GripSolution, grip_residual, reach_ok, solve_grip_ik, solve_grip_ik_detailed
from .model import Robot, load_robot
from .modules import ModuleSpec, RobotSpec, load_robot_spec, reversed_spec, robot_spec_from_dict
from .shapes import LinkShape
from .urdf import spec_to_urdf, write_urdf

__all__ = [
    "GripSolution",
    "LinkShape",
    "ModuleSpec",
    "Robot",
    "RobotSpec",
    "grip_residual",
    "load_robot",
    "load_robot_spec",
    "reach_ok",
    "reversed_spec",
    "robot_spec_from_dict",
    "solve_grip_ik",
    "solve_grip_ik_detailed",
    "spec_to_urdf",
    "write_urdf",
]
