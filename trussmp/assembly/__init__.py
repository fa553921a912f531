"""Truss assembly: members as payloads (:mod:`.member`, :mod:`.payload`), explicit joint drive
scripts (:mod:`.drives`), the seed's Sec. 5 transfer-and-install simulation (:mod:`.sec5`); assembly
sequences (:mod:`.sequence`) and mission task lists (:mod:`.tasks`)."""

from .drives import Drive, DriveError, RobotJoints, drive_joints, drive_times, validate_drives
from .member import (
                     DEFAULT_MAX_MEMBER_LENGTH,
                     POSE_TOL_DEG,
                     POSE_TOL_M,
                     Depot,
                     Grasp,
                     Member,
                     MemberError,
                     check_handover,
                     check_holdable,
                     member_from_json,
                     pose_difference,
)
from .payload import HeldMember, HoldingRobot, cell_to_dock, held_urdf

__all__ = ["DEFAULT_MAX_MEMBER_LENGTH", "POSE_TOL_DEG", "POSE_TOL_M", "Depot", "Drive", "DriveError", "Grasp",
           "HeldMember", "HoldingRobot", "Member", "MemberError", "RobotJoints", "cell_to_dock", "check_handover",
           "check_holdable", "drive_joints", "drive_times", "held_urdf", "member_from_json", "pose_difference",
           "validate_drives"]
