"""The static scene: a truss, its obstacles and a robot's shapes, queried per stance."""

from __future__ import annotations

import logging

import numpy as np
import pinocchio as pin

from ..errors import TrussmpError
from ..robot.shapes import LinkShape
from ..truss import Truss
from .checker import PassPool, StanceChecker
from .kinematic import Chain, chain_from
from .placement import RobotPlacement
from .report import Contact
from .rules import ContactRules, Stance, default_end_zone, self_pairs
from .table import RobotLike, RobotTable, StaticTable

log = logging.getLogger(__name__)


class Scene:
    """Static truss + obstacles and a robot's collision shapes, queried per configuration.

    ``robot`` provides ``collision_shapes()`` and ``link_placements(q, stance, base_pose)``
    (world placements of the carrying link frames; shape ``offset`` is applied here unless
    ``placements_include_offset``), optionally ``link_placements_batch(Q, stance, base_pose)``.
    ``margin``: clearance (m), applied to the robot shapes. ``end_zone``: axial length (m)
    of a strut's end zone, default node radius + longest gripper shape. ``min_index_gap``:
    self-collision only between shapes whose chain indices differ by at least this much.
    The contact rules are those of :mod:`trussmp.collision.rules`.
    """

    def __init__(
        self,
        truss: Truss,
        robot: RobotLike,
        margin: float = 0.005,
        *,
        end_zone: float | None = None,
        min_index_gap: int = 2,
        self_collision: bool = True,
        placements_include_offset: bool | None = None,
    ) -> None:
        if not np.isfinite(margin) or margin < 0:
            raise TrussmpError(f"margin: expected a non-negative length, got {margin!r}")
        self.truss = truss
        self.robot = robot
        self.margin = float(margin)
        self.shapes: list[LinkShape] = list(robot.collision_shapes())
        if not self.shapes:
            raise TrussmpError("robot has no collision shapes")
        self.end_zone = float(default_end_zone(truss.node_radius, self.shapes) if end_zone is None else end_zone)
        self.min_index_gap = int(min_index_gap)
        if placements_include_offset is None:
            placements_include_offset = bool(getattr(robot, "placements_include_offset", False))
        self.table = StaticTable(truss)
        self.robot_table = RobotTable(self.shapes, self.margin)
        self.placement = RobotPlacement(robot, self.shapes, not placements_include_offset)
        self.n_joints = self.placement.n_joints
        self.self_pairs = self_pairs(self.shapes, self.min_index_gap, self_collision)
        self._checkers: dict[int, StanceChecker] = {}
        #: check each configuration with one Pinocchio + coal call first (False: numpy + FCL only)
        self.fast_pass = True
        self._chains: dict[str, Chain | None] = {}
        self._prepared: dict[tuple, StanceChecker] = {}
        #: the built one-call passes, bounded in number (memory)
        self.passes = PassPool()
        log.debug("scene: %d static objects, %d robot shapes, %d self pairs, end zone %.3f m",
                  len(self.table), len(self.shapes), len(self.self_pairs), self.end_zone)

    def chain(self, gripper: str) -> Chain | None:
        """The robot's Pinocchio chain rooted at ``gripper``'s dock (built once), None if it has none."""
        if gripper not in self._chains:
            model = getattr(self.robot, "model", None)
            self._chains[gripper] = chain_from(model, gripper) if isinstance(model, pin.Model) else None
        return self._chains[gripper]

    @staticmethod
    def _stance_key(stance: Stance) -> tuple:
        allowed = tuple(sorted((g, tuple(sorted(v))) for g, v in stance.allowed.items()))
        return stance.gripper, int(stance.node), stance.base_pose.tobytes(), allowed

    def prepared(self, stance: Stance) -> StanceChecker | None:
        """A checker built before for a stance equal to ``stance`` (same holder, node, pose, contacts), if any."""
        return self._prepared.get(self._stance_key(stance))

    def remember(self, stance: Stance, checker: StanceChecker) -> None:
        """Keep what ``checker`` built for ``stance`` for later checkers of equal stances (last 64)."""
        if len(self._prepared) >= 64:
            self._prepared.pop(next(iter(self._prepared)))
        self._prepared[self._stance_key(stance)] = checker

    @property
    def static_labels(self) -> list[str]:
        """Names of the static objects in registration order (struts, nodes, obstacles)."""
        return [e.label for e in self.table.entries]

    def contact_rules(self, stance: Stance) -> ContactRules:
        """The allowed contacts of ``stance`` in this scene."""
        return ContactRules(self.table, self.shapes, stance, self.end_zone)

    def shape_poses(self, q: np.ndarray, stance: Stance) -> np.ndarray:
        """(k, 4, 4) world poses of the robot's collision shapes."""
        return self.placement.poses(q, stance)

    # ---- queries -----------------------------------------------------------------------
    def checker(self, stance: Stance, resolution: float = 0.01) -> StanceChecker:
        """Validity functions bound to one stance (what a swing planner is given)."""
        return StanceChecker(self, stance, resolution)

    def _cached(self, stance: Stance) -> StanceChecker:
        ch = self._checkers.get(id(stance))
        if ch is None or ch.stance is not stance:
            if len(self._checkers) >= 16:
                self._checkers.pop(next(iter(self._checkers)))
            ch = self._checkers[id(stance)] = StanceChecker(self, stance)
        return ch

    def is_valid(self, q: np.ndarray, stance: Stance) -> bool:
        """True if ``q`` in ``stance`` is collision-free (early exit at the first hit)."""
        return self._cached(stance).is_valid(q)

    def is_motion_valid(self, q1: np.ndarray, q2: np.ndarray, stance: Stance, resolution: float = 0.01) -> bool:
        """True if the straight joint-space segment q1 -> q2 is collision-free at ``resolution`` rad."""
        return self._cached(stance).is_motion_valid(q1, q2, resolution)

    def report(self, q: np.ndarray, stance: Stance) -> list[Contact]:
        """Every colliding pair at ``q`` (allowed contacts left out)."""
        return self._cached(stance).report(q)
