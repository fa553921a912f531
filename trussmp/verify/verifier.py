"""The verifier: a URDF robot against a truss's coal shapes, per stance, with a broad phase."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any

import coal
import numpy as np

from ..errors import TrussmpError
from ..truss import Truss
from .statics import StaticShapes
from .urdf_robot import GROUPS, UrdfRobot, frame

log = logging.getLogger(__name__)


def _allowed(stance: Any, gripper: str) -> set[int]:
    extra = {int(n) for n in dict(getattr(stance, "allowed", {}) or {}).get(gripper, ())}
    return extra | {int(stance.node)} if gripper == stance.gripper else extra


class Verifier:
    """Pinocchio + coal collision model of a robot (its URDF) on a truss; see :mod:`trussmp.verify`.

    ``robot``: a URDF file path, URDF text, or an object with ``urdf`` (text) or
    ``urdf_path``. ``joint_names``: the order of ``q`` (default: the robot's
    ``joint_names`` if it has them, else the URDF's joint order). ``urdf`` is the robot
    read from the URDF, ``statics`` the truss and obstacles.
    """

    def __init__(self, truss: Truss, robot: Any, margin: float = 0.005, *, end_zone: float | None = None,
                 min_index_gap: int = 2, dock_frames: tuple[str, str] | None = None,
                 joint_names: Sequence[str] | None = None) -> None:
        if not np.isfinite(margin) or margin < 0:
            raise TrussmpError(f"margin: expected a non-negative length, got {margin!r}")
        self.truss = truss
        self.margin = float(margin)
        self.urdf = UrdfRobot(robot, self.margin, min_index_gap=min_index_gap, dock_frames=dock_frames,
                              joint_names=joint_names)
        self.end_zone = float(truss.node_radius + self.urdf.grip_len) if end_zone is None else float(end_zone)
        self.statics = StaticShapes(truss, self.end_zone)
        self._stance_key: Any = None
        self._moving: list[int] = []
        self._mgr: dict[str, Any] = {}
        self._local: dict[str, Any] = {}
        self._near: dict[str, list[int]] = {}
        self._fixed_hit = False
        log.debug("verifier: %d robot elements, %d static shapes, %d self pairs, end zone %.3f m",
                  len(self.urdf.objs), len(self.statics.objs), len(self.urdf.self_pairs), self.end_zone)

    def near(self, group: str) -> list[int]:
        """Static indices in the coal tree of ``group`` ("body", "A", "B") for the active stance."""
        return list(self._near.get(group, ()))

    def activate(self, stance: Any) -> None:
        """Make ``stance`` the active one: static shapes within reach, in one coal tree per robot group."""
        robot, statics = self.urdf, self.statics
        base = np.asarray(stance.base_pose, float)
        reach = robot.reach[stance.gripper] + self.margin + 1e-6
        near_set = statics.near(base[:3, 3], reach)
        local: dict[str, Any] = {}
        self._near = {}
        for k in GROUPS:
            skip = statics.touchable(_allowed(stance, k)) if k != "body" else set()
            ids = [s for s in near_set if s not in skip]
            mgr = coal.DynamicAABBTreeCollisionManager()
            for s in ids:
                mgr.registerObject(statics.objs[s])
            mgr.setup()
            local[k] = mgr
            self._near[k] = ids
        self._local = local
        self._stance_key = stance
        self._base = frame(base[:3, :3], base[:3, 3])
        # elements on the holding docking frame's joint fill the same space for every q:
        # placed and checked against the statics once per stance
        fixed = robot.fixed(stance.gripper)
        self._moving = [i for i in range(len(robot.objs)) if not fixed[i]]
        self._mgr = {}
        for k in GROUPS:
            ids = [i for i in robot.members[k] if not fixed[i]]
            if ids:
                mgr = coal.DynamicAABBTreeCollisionManager()
                for i in ids:
                    mgr.registerObject(robot.objs[i])
                mgr.setup()
                self._mgr[k] = mgr
        robot.place(robot.q0[robot.q_index], self._base, stance.gripper, range(len(robot.objs)))
        req = coal.CollisionRequest()
        self._fixed_hit = any(coal.collide(robot.objs[i], statics.objs[s], req, coal.CollisionResult())
                              for k in GROUPS for i in robot.members[k] if fixed[i] for s in self._near[k])

    def _place(self, q: np.ndarray, stance: Any) -> np.ndarray:
        centres = self.urdf.place(q, self._base, stance.gripper, self._moving)
        for mgr in self._mgr.values():
            mgr.update()
        return centres

    def collisions(self, q: np.ndarray, stance: Any, *, activate: bool = True) -> list[str]:
        """What collides at ``q``: ``"link l1 <-> strut 12 (nodes 3-7)"``, ``"self: link a <-> link b"``."""
        if activate or self._stance_key is None:
            self.activate(stance)
        robot, statics = self.urdf, self.statics
        centres = self._place(q, stance)
        out: list[str] = []
        req = coal.CollisionRequest()
        for k in GROUPS:
            for i in robot.members[k]:
                for s in self._near[k]:
                    res = coal.CollisionResult()
                    if coal.collide(robot.objs[i], statics.objs[s], req, res):
                        text = f"link {robot.link[i]} <-> {statics.labels[s]}"
                        if text not in out:
                            out.append(text)
        for a, b in robot.self_candidates(centres).tolist():
            res = coal.CollisionResult()
            if coal.collide(robot.objs[a], robot.objs[b], req, res):
                text = f"self: link {robot.link[a]} <-> link {robot.link[b]}"
                if text not in out:
                    out.append(text)
        return out

    def is_valid(self, q: np.ndarray, stance: Any, *, activate: bool = True) -> bool:
        """True if nothing collides at ``q`` (stops at the first collision)."""
        if activate or self._stance_key is None:
            self.activate(stance)
        if self._fixed_hit:
            return False
        robot = self.urdf
        centres = self._place(q, stance)
        for k, mgr in self._mgr.items():
            cb = coal.CollisionCallBackDefault()
            mgr.collide(self._local[k], cb)
            if cb.data.result.isCollision():
                return False
        req = coal.CollisionRequest()
        for a, b in robot.self_candidates(centres).tolist():
            if coal.collide(robot.objs[a], robot.objs[b], req, coal.CollisionResult()):
                return False
        return True


__all__ = ["Verifier"]
