"""Placing the robot's shapes in the world: poses per configuration, fixed shapes, reach."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..robot.shapes import LinkShape
from .rules import Stance
from .table import RobotLike


def shape_signature(shape: LinkShape, T: np.ndarray) -> np.ndarray:
    """What determines the space ``shape`` fills at pose ``T`` (centre, plus axis or rotation)."""
    if shape.kind == "sphere" or (shape.kind == "capsule" and shape.dims[1] == 0.0):
        return T[:3, 3]
    if shape.kind in ("capsule", "cylinder"):
        return np.concatenate([T[:3, 3], T[:3, 2]])
    return T[:3, :4].ravel()


class RobotPlacement:
    """World poses of a robot's collision shapes (link placements @ shape offsets)."""

    def __init__(self, robot: RobotLike, shapes: list[LinkShape], apply_offset: bool) -> None:
        self.robot = robot
        self.shapes = shapes
        self.apply_offset = apply_offset
        self.offsets = np.stack([np.asarray(s.offset, dtype=float) for s in shapes])
        names = getattr(robot, "joint_names", None)
        self.n_joints: int | None = len(names) if names is not None else None
        self._batch = getattr(robot, "link_placements_batch", None)
        self._fixed: dict[str, frozenset[int]] = {}
        self._reach: dict[tuple[bytes, bytes, bytes], float | None] = {}

    def poses(self, q: np.ndarray, stance: Stance) -> np.ndarray:
        """(k, 4, 4) world poses of the shapes at ``q``."""
        P = np.asarray(self.robot.link_placements(np.asarray(q, dtype=float), stance.gripper, stance.base_pose))
        return P @ self.offsets if self.apply_offset else P

    def poses_batch(self, Q: np.ndarray, stance: Stance) -> np.ndarray:
        """(n, k, 4, 4) world poses for the rows of ``Q`` (batched FK when the robot has it)."""
        Q = np.asarray(Q, dtype=float)
        if self._batch is not None:
            P = np.asarray(self._batch(Q, stance.gripper, stance.base_pose))
        else:
            P = np.stack([np.asarray(self.robot.link_placements(q, stance.gripper, stance.base_pose)) for q in Q])
        return P @ self.offsets if self.apply_offset else P

    def fixed_shapes(self, stance: Stance) -> frozenset[int]:
        """Shapes that fill the same space for every ``q`` in this stance (found once per holding gripper)."""
        got = self._fixed.get(stance.gripper)
        if got is None:
            # rigid motions keep what is fixed: judge it at the identity pose (no rounding of far coordinates)
            got = self._fixed[stance.gripper] = self._fixed_shapes(Stance(stance.gripper, stance.node))
        return got

    def _fixed_shapes(self, stance: Stance) -> frozenset[int]:
        """Shapes that fill the same space for every ``q`` in this stance.

        Found by comparing three configurations: a link rigid on the holding gripper, a
        sphere centred on the axis of the joint that turns it, a capsule spinning about its
        own axis. Their collisions with the truss are then computed once per stance.
        """
        if not self.n_joints:
            return frozenset()
        rng = np.random.default_rng(12345)
        W = [self.poses(q, stance) for q in (np.zeros(self.n_joints), *rng.uniform(-1.0, 1.0, (2, self.n_joints)))]
        out = []
        for n, s in enumerate(self.shapes):
            sig = [shape_signature(s, w[n]) for w in W]
            if all(np.allclose(sig[0], x, rtol=0.0, atol=1e-12) for x in sig[1:]):
                out.append(n)
        return frozenset(out)

    def reach(self, sphere_shape: np.ndarray, sphere_z: np.ndarray, sphere_radius: np.ndarray) -> float | None:
        """Upper bound on how far any bounding sphere reaches from the holding dock; None if unknown (cached)."""
        key = (sphere_shape.tobytes(), sphere_z.tobytes(), sphere_radius.tobytes())
        if key not in self._reach:
            self._reach[key] = self._reach_bound(sphere_shape, sphere_z, sphere_radius)
        return self._reach[key]

    def _reach_bound(self, sphere_shape: np.ndarray, sphere_z: np.ndarray, sphere_radius: np.ndarray) -> float | None:
        """Upper bound on how far any bounding sphere reaches from the holding dock; None if unknown.

        Along the kinematic tree from either dock: the sum of all joint and dock offsets plus
        the farthest sphere from its link frame (triangle inequality).
        """
        model: Any = getattr(self.robot, "model", None)
        cells = getattr(self.robot, "cell_names", None)
        if model is None or cells is None or len(cells) != len(self.shapes):
            return None
        import pinocchio as pin  # only a Pinocchio-modelled robot gets here

        chain = sum(float(np.linalg.norm(model.jointPlacements[j].translation)) for j in range(1, model.njoints))
        docks = sum(float(np.linalg.norm(model.frames[model.getFrameId(n, pin.BODY)].placement.translation))
                    for n in ("dock_a", "dock_b"))
        far = 0.0
        for n, name in enumerate(cells):
            jMf = model.frames[model.getFrameId(name, pin.BODY)].placement.homogeneous @ self.offsets[n]
            own = sphere_shape == n
            local = jMf[:3, 3][None, :] + sphere_z[own, None] * jMf[:3, 2][None, :]
            far = max(far, float((np.linalg.norm(local, axis=1) + sphere_radius[own]).max(initial=0.0)))
        return chain + docks + far
