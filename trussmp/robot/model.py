"""The robot's kinematics through Pinocchio, for both stances.

The Pinocchio model is rooted at gripper A's docking frame ``dock_a`` (see
:mod:`trussmp.robot.urdf` for the frames). Stance ``"A"`` places that root at
``base_pose``. Stance ``"B"`` re-roots the same chain at ``dock_b``: every world
placement is ``base_pose @ inv(M_dock_b(q)) @ M_x(q)``, which is exact and keeps
``q`` in the A -> B order with unchanged joint signs, and link frames are the same
physical frames in both stances.
"""

from __future__ import annotations

import logging
import os
from functools import cached_property
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import QueryError, RobotFileError
from .modules import RobotSpec, load_robot_spec, resolve_robot_path
from .shapes import LinkShape
from .urdf import cell_primitive, spec_to_urdf, write_urdf

log = logging.getLogger(__name__)

STANCES = ("A", "B")


def _check_stance(stance: str) -> str:
    if stance not in STANCES:
        raise QueryError(f"stance must be 'A' or 'B', got {stance!r}")
    return stance


def inv_pose(T: np.ndarray) -> np.ndarray:
    """Inverse of a 4x4 rigid transform."""
    out = np.eye(4)
    R = T[:3, :3].T
    out[:3, :3] = R
    out[:3, 3] = -R @ T[:3, 3]
    return out


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


class Robot:
    """A cellular robot: joint limits, collision shapes, forward kinematics, Jacobian.

    ``q`` is always ordered as ``joint_names`` (gripper A -> gripper B), in radians.
    ``base_pose`` is the world pose (4x4) of the holding gripper's docking frame;
    ``None`` means identity.
    """

    def __init__(self, spec: RobotSpec, urdf_path: str | os.PathLike | None = None) -> None:
        self.spec = spec
        self.name = spec.name
        self.urdf: str = spec_to_urdf(spec)
        self.urdf_path: Path | None = Path(urdf_path) if urdf_path is not None else None
        self.model = pin.buildModelFromXML(self.urdf)
        self.data = self.model.createData()
        self.joint_names: tuple[str, ...] = spec.joint_names
        names = [self.model.names[i] for i in range(1, self.model.njoints)]
        if names != list(self.joint_names):
            raise RobotFileError(f"Pinocchio joint order {names} differs from the spec {list(self.joint_names)}")
        self.nq: int = int(self.model.nq)
        self.lower: np.ndarray = self.model.lowerPositionLimit.copy()
        self.upper: np.ndarray = self.model.upperPositionLimit.copy()
        self.max_velocity: np.ndarray = np.array([m.max_speed for m in spec.joints], dtype=float)
        self.max_acceleration: np.ndarray = np.array([m.max_accel for m in spec.joints], dtype=float)
        self.cell_names: tuple[str, ...] = tuple(m.name for m in spec.modules)
        self._frame = {n: self.model.getFrameId(n, pin.BODY) for n in (*self.cell_names, "dock_a", "dock_b")}
        frames = [self.model.frames[self._frame[n]] for n in self.cell_names]
        self._parents = np.array([f.parentJoint for f in frames], dtype=np.intp)
        self._jMf = np.array([f.placement.homogeneous.copy() for f in frames])
        fb = self.model.frames[self._frame["dock_b"]]
        self._dockb_joint = int(fb.parentJoint)
        self._dockb_jMf = fb.placement.copy()
        self._dockb_id = self._frame["dock_b"]
        self._docka_id = self._frame["dock_a"]
        self._oMi = self.data.oMi
        self._nj = int(self.model.njoints)
        # which joints twist about the gripper axis next to each dock (no effect on a grip)
        log.debug("robot %s: %d cells, joints %s", self.name, len(self.cell_names), self.joint_names)

    # ----------------------------------------------------------------- basics
    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nq={self.nq})"

    def within_limits(self, q: np.ndarray, tol: float = 1e-9) -> bool:
        """True if ``q`` is inside the joint limits (with ``tol`` slack)."""
        q = np.asarray(q, dtype=float)
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))

    def random_q(self, rng: np.random.Generator | None = None) -> np.ndarray:
        """Uniform random configuration within the joint limits."""
        rng = rng if rng is not None else np.random.default_rng()
        return rng.uniform(self.lower, self.upper)

    def write_urdf(self, path: str | os.PathLike) -> Path:
        """Write the URDF atomically to ``path`` and remember it as ``urdf_path``."""
        self.urdf_path = write_urdf(self.urdf, path)
        return self.urdf_path

    # ------------------------------------------------------------------ shapes
    @cached_property
    def _shapes(self) -> tuple[LinkShape, ...]:
        n = len(self.spec.modules)
        out = []
        for i, m in enumerate(self.spec.modules):
            p = cell_primitive(m, i, n)
            grip = ("A" if i == 0 else "B") if m.type == "grab" else None
            out.append(LinkShape(name=m.name, link=m.name, kind=p.kind, dims=p.dims, offset=p.offset(),
                                 gripper=grip, index=i))
        return tuple(out)

    def collision_shapes(self) -> list[LinkShape]:
        """One primitive per cell, in chain order (``index`` = cell position, 0 = gripper A).

        Exactly the bodies the URDF describes (:func:`trussmp.robot.urdf.cell_primitive`,
        where a capsule is written as a cylinder plus two end spheres): links and twisting
        cells are capsules along the chain, pitch/yaw cells a hinge barrel along their joint
        axis, grippers a capsule from the surface of the largest grippable ball to the
        cell's end. Shapes of neighbouring cells touch by construction: skip pairs with
        ``|index_i - index_j| <= 1``.
        """
        return list(self._shapes)

    # --------------------------------------------------------------- kinematics
    def _fk(self, q: np.ndarray) -> np.ndarray:
        """Joint placements (njoints, 4, 4) in the dock_a-rooted model."""
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        oMi = self._oMi
        return np.array([oMi[j].homogeneous for j in range(self._nj)])

    def _dock_b(self) -> pin.SE3:
        """dock_b in the root frame, after a forward-kinematics pass."""
        return self._oMi[self._dockb_joint] * self._dockb_jMf

    def _root(self, stance: str, base_pose: np.ndarray | None) -> np.ndarray | None:
        """World pose of the model root (dock_a) for this stance; None = identity."""
        if stance == "A":
            return None if base_pose is None else np.asarray(base_pose, dtype=float)
        if stance != "B":
            _check_stance(stance)
        root = self._dock_b().inverse().homogeneous
        return root if base_pose is None else np.asarray(base_pose, dtype=float) @ root

    def link_placements(self, q: np.ndarray, stance: str = "A", base_pose: np.ndarray | None = None) -> np.ndarray:
        """World placements (k, 4, 4) of the link frames carrying ``collision_shapes()``.

        Same order as ``collision_shapes()``. The shapes' own ``offset`` is NOT applied:
        a shape's world pose is ``link_placements(...)[i] @ shapes[i].offset``
        (or use :meth:`shape_placements`).
        """
        X = self._fk(q)[self._parents] @ self._jMf
        root = self._root(stance, base_pose)
        return X if root is None else root @ X

    @cached_property
    def _batch_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[int], list[int]]:
        """Per joint: ``M``, ``M @ K`` and ``M @ K^2`` (K = the axis' cross-product matrix), parent, q index.

        A revolute joint's placement in its parent is ``M @ rot(axis, q)`` and
        ``rot = I + sin(q) K + (1 - cos(q)) K^2`` (Rodrigues).
        """
        A, B, C, parents, iq = [], [], [], [], []
        for j in range(1, self._nj):
            name = self.model.joints[j].shortname()
            if name not in ("JointModelRX", "JointModelRY", "JointModelRZ"):
                raise RobotFileError(f"batched kinematics: joint {self.model.names[j]!r} is a {name}")
            axis = np.zeros(3)
            axis["XYZ".index(name[-1])] = 1.0
            K = np.zeros((4, 4))
            K[:3, :3] = _skew(axis)
            M = self.model.jointPlacements[j].homogeneous
            A.append(M)
            B.append(M @ K)
            C.append(M @ K @ K)
            parents.append(int(self.model.parents[j]))
            iq.append(int(self.model.idx_qs[j]))
        return np.array(A), np.array(B), np.array(C), parents, iq

    def link_placements_batch(self, Q: np.ndarray, stance: str = "A",
                              base_pose: np.ndarray | None = None) -> np.ndarray:
        """:meth:`link_placements` for many configurations at once: ``Q`` (n, nq) -> (n, k, 4, 4).

        Plain numpy over the serial chain (equal to the Pinocchio pass to rounding).
        """
        _check_stance(stance)
        Q = np.asarray(Q, dtype=float).reshape(-1, self.nq)
        A, B, C, parents, iq = self._batch_tables
        qj = Q[:, iq]
        L = A + np.sin(qj)[:, :, None, None] * B + (1.0 - np.cos(qj))[:, :, None, None] * C
        n = len(Q)
        oMi = np.empty((n, self._nj, 4, 4))
        oMi[:, 0] = np.eye(4)
        for j, p in enumerate(parents, start=1):
            oMi[:, j] = L[:, j - 1] if p == 0 else oMi[:, p] @ L[:, j - 1]
        X = oMi[:, self._parents] @ self._jMf
        if stance == "B":
            Db = oMi[:, self._dockb_joint] @ self._dockb_jMf.homogeneous
            Rt = np.swapaxes(Db[:, :3, :3], 1, 2)
            root = np.zeros((n, 4, 4))
            root[:, :3, :3] = Rt
            root[:, :3, 3] = -np.einsum("nij,nj->ni", Rt, Db[:, :3, 3])
            root[:, 3, 3] = 1.0
            if base_pose is not None:
                root = np.asarray(base_pose, dtype=float) @ root
            return root[:, None] @ X
        return X if base_pose is None else np.asarray(base_pose, dtype=float) @ X

    @cached_property
    def _offsets(self) -> np.ndarray:
        return np.array([s.offset for s in self._shapes])

    def shape_placements(self, q: np.ndarray, stance: str = "A", base_pose: np.ndarray | None = None) -> np.ndarray:
        """World placements (k, 4, 4) of the collision shapes themselves (offsets applied)."""
        return self.link_placements(q, stance, base_pose) @ self._offsets

    def relative_dock(self, q: np.ndarray, stance: str = "A") -> np.ndarray:
        """Pose of the free gripper's docking frame in the holding gripper's docking frame."""
        _check_stance(stance)
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        Mb = self._dock_b()
        return (Mb if stance == "A" else Mb.inverse()).homogeneous

    def dock_pose(self, q: np.ndarray, stance: str = "A", base_pose: np.ndarray | None = None) -> np.ndarray:
        """World pose (4x4) of the FREE gripper's docking frame.

        This is also the ``base_pose`` of the other stance for the same ``q``.
        """
        rel = self.relative_dock(q, stance)
        return rel if base_pose is None else np.asarray(base_pose, dtype=float) @ rel

    def jacobian(self, q: np.ndarray, stance: str = "A", base_pose: np.ndarray | None = None) -> np.ndarray:
        """6 x nq Jacobian of the free docking frame: rows [v; w] in world axes at its origin.

        ``v`` is the velocity of the docking frame's origin and ``w`` its angular velocity.
        """
        return self.dock_pose_and_jacobian(q, stance, base_pose)[1]

    def dock_pose_and_jacobian(
        self, q: np.ndarray, stance: str = "A", base_pose: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(dock_pose(...), jacobian(...))`` from one kinematics pass."""
        _check_stance(stance)
        q = np.asarray(q, dtype=float)
        # computeFrameJacobian(LOCAL) does not refresh data.oMi/oMf: do each step explicitly
        pin.computeJointJacobians(self.model, self.data, q)
        Mb = pin.updateFramePlacement(self.model, self.data, self._dockb_id).homogeneous.copy()
        J = pin.getFrameJacobian(self.model, self.data, self._dockb_id, pin.LOCAL)
        if stance == "A":
            T = Mb
            R = Mb[:3, :3]
            Jw = np.vstack([R @ J[:3], R @ J[3:]])
        else:
            # dock_a seen from dock_b: T = inv(M_b); dT/dt has spatial twist -V_b (dock_b axes),
            # so the origin p of T moves with -v_b - w_b x p
            T = inv_pose(Mb)
            Jw = np.vstack([-J[:3] + _skew(T[:3, 3]) @ J[3:], -J[3:]])
        if base_pose is not None:
            B = np.asarray(base_pose, dtype=float)
            R0 = B[:3, :3]
            T = B @ T
            Jw = np.vstack([R0 @ Jw[:3], R0 @ Jw[3:]])
        return T, Jw

    def free_twist_joints(self, stance: str = "A") -> np.ndarray:
        """Boolean mask of joints that only spin the free gripper about its own approach axis.

        These are the twisting cells between the free gripper and the nearest
        non-twisting joint; they do not change where or along which axis it docks.
        """
        _check_stance(stance)
        mask = np.zeros(self.nq, dtype=bool)
        joints = self.spec.joints
        order = range(self.nq - 1, -1, -1) if stance == "A" else range(self.nq)
        for i in order:
            if joints[i].axis != "twist":
                break
            mask[i] = True
        return mask

    def dock_offset(self, gripper: str) -> float:
        """Distance from a gripper's docking point along its axis to its nearest non-twisting joint."""
        if gripper not in ("A", "B"):
            raise QueryError(f"gripper must be 'A' or 'B', got {gripper!r}")
        mods = self.spec.modules if gripper == "A" else self.spec.modules[::-1]
        d = 0.0
        for m in mods:
            if m.is_joint and m.axis != "twist":
                return d + m.length / 2.0
            d += m.length
        return d

    @cached_property
    def max_reach(self) -> float:
        """Upper bound on the distance between the two grippers' first bending joints (m)."""
        mods = self.spec.modules
        bend = [i for i, m in enumerate(mods) if m.is_joint and m.axis != "twist"]
        if len(bend) < 2:
            return 0.0
        i0, i1 = bend[0], bend[-1]
        return mods[i0].length / 2.0 + sum(m.length for m in mods[i0 + 1 : i1]) + mods[i1].length / 2.0


def load_robot(path: str | os.PathLike | RobotSpec = "default") -> Robot:
    """Build a :class:`Robot` from a module file, ``"default"`` or a :class:`RobotSpec`.

    If a URDF with the same stem sits next to the module file and matches the generated
    text, it is recorded as ``urdf_path``.
    """
    spec = path if isinstance(path, RobotSpec) else load_robot_spec(resolve_robot_path(path))
    robot = Robot(spec)
    if spec.source is not None:
        cand = spec.source.with_suffix(".urdf")
        try:
            if cand.is_file() and cand.read_text(encoding="utf-8") == robot.urdf:
                robot.urdf_path = cand
        except OSError:
            pass
    return robot
