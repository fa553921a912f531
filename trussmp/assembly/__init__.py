"""Truss assembly: members as payloads (:mod:`.member`, :mod:`.payload`), explicit joint drive
scripts (:mod:`.drives`) and the seed's Sec. 5 transfer-and-install simulation (:mod:`.sec5`)."""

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

__all__ = ["DEFAULT_MAX_MEMBER_LENGTH", "POSE_TOL_DEG", "POSE_TOL_M", "Depot", "Grasp", "HeldMember",
           "HoldingRobot", "Member", "MemberError", "cell_to_dock", "check_handover", "check_holdable", "held_urdf",
           "member_from_json", "pose_difference"]
