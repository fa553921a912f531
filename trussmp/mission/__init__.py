"""Several robots on one truss: mission files, conflict-based search in continuous time, checks.

``plan_mission(mission)`` plans every robot of a ``trussmp.mission/1`` file conflict-free
on one clock (CCBS over SIPP at route level, FCL robot-robot checks at motion level),
``check_mission(folder)`` checks a saved plan independently. See docs/mission-format.md.
"""

from __future__ import annotations

from .check import MissionCheck, check_mission
from .format import (
    FORMAT,
    Keyframe,
    Mission,
    MissionFileError,
    MovingObstacle,
    RobotTask,
    load_mission,
    mission_from_dict,
)
from .planner import METHODS, MissionOptions, plan_mission
from .result import MissionPlan, MissionStatus, RobotPlan

__all__ = [
    "FORMAT",
    "METHODS",
    "Keyframe",
    "Mission",
    "MissionCheck",
    "MissionFileError",
    "MissionOptions",
    "MissionPlan",
    "MissionStatus",
    "MovingObstacle",
    "RobotPlan",
    "RobotTask",
    "check_mission",
    "load_mission",
    "mission_from_dict",
    "plan_mission",
]
