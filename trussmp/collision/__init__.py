"""The planner's FCL collision scene: is a robot configuration (or a joint-space motion) collision-free?

Split by idea: :mod:`.table` (explicit identities of static objects and robot shapes),
:mod:`.rules` (stances and every allowed-contact rule), :mod:`.placement` (robot poses),
:mod:`.scene` (the static scene), :mod:`.checker` (batched per-stance checks),
:mod:`.report` (contacts) and :mod:`.reference` (the per-configuration scene it replaced).
"""

from .checker import StanceChecker, bisection_order
from .report import Contact
from .rules import GRIPPERS, ContactRules, Stance, shape_length
from .scene import Scene
from .table import RobotLike, StaticEntry, strut_span

__all__ = ["GRIPPERS", "Contact", "ContactRules", "RobotLike", "Scene", "Stance", "StanceChecker", "StaticEntry",
           "bisection_order", "shape_length", "strut_span"]
