"""The robot as the verifier sees it: kinematics and collision elements read from its URDF alone.

Grippers, neighbours and self pairs come from the URDF's link tree (see :mod:`trussmp.verify`);
every collision element is grown by the margin as a coal shape.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from ..errors import TrussmpError

GROUPS = ("body", "A", "B")


def frame(R: np.ndarray, t: np.ndarray) -> pin.SE3:
    return pin.SE3(np.ascontiguousarray(R, dtype=float), np.ascontiguousarray(t, dtype=float))


def bounding_radius(geom: Any) -> float:
    """Radius of a sphere about the geometry's own origin that contains it."""
    if isinstance(geom, coal.Sphere):
        return float(geom.radius)
    if isinstance(geom, coal.Cylinder):
        return float(np.hypot(geom.radius, geom.halfLength))
    if isinstance(geom, coal.Capsule):
        return float(geom.radius + geom.halfLength)
    if isinstance(geom, coal.Box):
        return float(np.linalg.norm(geom.halfSide))
    geom.computeLocalAABB()
    return float(np.linalg.norm(geom.aabb_center) + geom.aabb_radius)


def _extent(geom: Any, M: pin.SE3, axis: np.ndarray) -> tuple[float, float]:
    """Interval a geometry placed at ``M`` covers along the unit ``axis``."""
    c = float(axis @ M.translation)
    a = M.rotation.T @ axis  # the axis in the geometry's frame
    if isinstance(geom, coal.Sphere):
        h = float(geom.radius)
    elif isinstance(geom, coal.Cylinder):
        h = abs(a[2]) * geom.halfLength + geom.radius * float(np.sqrt(max(0.0, 1.0 - a[2] ** 2)))
    elif isinstance(geom, coal.Capsule):
        h = abs(a[2]) * geom.halfLength + geom.radius
    elif isinstance(geom, coal.Box):
        h = float(np.abs(a) @ np.asarray(geom.halfSide))
    else:
        h = bounding_radius(geom)
    return c - h, c + h


def read_urdf(robot: Any) -> tuple[pin.Model, pin.GeometryModel]:
    """Pinocchio model (on a free-flyer root) and collision model of a URDF path, text or robot object."""
    path = getattr(robot, "urdf_path", None) if not isinstance(robot, (str, os.PathLike)) else None
    text = getattr(robot, "urdf", None) if not isinstance(robot, (str, os.PathLike)) else None
    if isinstance(robot, os.PathLike) or (isinstance(robot, str) and "<robot" not in robot):
        path = robot
    elif isinstance(robot, str):
        text = robot
    if text is None and path is not None:
        path = Path(path)
        if not path.is_file():
            raise TrussmpError(f"URDF file {str(path)[:80]!r} does not exist")
        model, gm, _ = pin.buildModelsFromUrdf(str(path), str(path.parent), pin.JointModelFreeFlyer())
        return model, gm
    if text is None:
        raise TrussmpError("robot: expected a URDF path, URDF text, or an object with 'urdf'")
    model = pin.buildModelFromXML(text, pin.JointModelFreeFlyer())
    return model, pin.buildGeomFromUrdfString(model, text, pin.GeometryType.COLLISION)


def _hops(adj: dict[int, list[int]], start: int) -> dict[int, int]:
    dist = {start: 0}
    todo = [start]
    while todo:
        nxt = []
        for a in todo:
            for b in adj.get(a, ()):
                if b not in dist:
                    dist[b] = dist[a] + 1
                    nxt.append(b)
        todo = nxt
    return dist


class UrdfRobot:
    """Kinematics and inflated collision elements of a robot, from its URDF alone.

    ``objs[i]`` is the coal object of URDF collision element ``i`` (grown by ``margin``),
    ``link[i]`` its link name, ``group[i]`` "body", "A" or "B"; ``self_pairs`` the element
    pairs on links ``min_index_gap`` or more joints apart; ``reach[g]`` bounds the distance
    from docking frame ``g`` to any element for every q; ``grip_len`` is the longest gripper
    body along its docking axis.
    """

    def __init__(self, robot: Any, margin: float, *, min_index_gap: int = 2,
                 dock_frames: tuple[str, str] | None = None, joint_names: Sequence[str] | None = None) -> None:
        self.margin = float(margin)
        self.model, gm = read_urdf(robot)
        self.data = self.model.createData()
        self.gmodel = gm
        self.gdata = pin.GeometryData(gm)
        names = list(joint_names if joint_names is not None else getattr(robot, "joint_names", None)
                     or [self.model.names[j] for j in range(1, self.model.njoints)])
        for n in names:
            if not self.model.existJointName(n):
                raise TrussmpError(f"URDF has no joint {n!r}")
        self.q_index = np.array([self.model.idx_qs[self.model.getJointId(n)] for n in names], dtype=np.intp)
        frames: tuple[str, ...] = tuple(dock_frames if dock_frames is not None
                                        else getattr(robot, "dock_frames", ("dock_a", "dock_b")))
        self.dock: dict[str, int] = {}
        for g, name in zip(("A", "B"), frames, strict=True):
            if not self.model.existFrame(name):
                raise TrussmpError(f"URDF has no docking frame {name!r}")
            self.dock[g] = self.model.getFrameId(name)
        self._build(min_index_gap)

    def _links(self) -> tuple[dict[int, int], dict[int, list[int]]]:
        """Body frame of each frame's link, and the URDF's link graph (body frame -> neighbours)."""
        frames = self.model.frames
        link_of: dict[int, int] = {}
        for f in range(self.model.nframes):
            x = f
            while frames[x].type != pin.FrameType.BODY and x != frames[x].parentFrame:
                x = frames[x].parentFrame
            link_of[f] = x
        adj: dict[int, list[int]] = {f: [] for f in set(link_of.values())}
        for f in range(self.model.nframes):
            if frames[f].type != pin.FrameType.BODY:
                continue
            p = frames[f].parentFrame
            if p == f:
                continue
            lp = link_of[p]
            if lp != f:
                adj.setdefault(f, []).append(lp)
                adj.setdefault(lp, []).append(f)
        return link_of, adj

    def _build(self, min_gap: int) -> None:
        gm = self.gmodel
        if gm.ngeoms == 0:
            raise TrussmpError("the robot's URDF has no collision geometry")
        link_of, adj = self._links()
        link = [link_of[go.parentFrame] for go in gm.geometryObjects]
        self.link = [self.model.frames[f].name for f in link]
        # grippers: the geometry-carrying link nearest each docking frame
        self.group = ["body"] * gm.ngeoms
        carrying = set(link)
        for g, fid in self.dock.items():
            hops = _hops(adj, link_of[fid])
            near = min(carrying, key=lambda f: (hops.get(f, 1 << 30), f))
            for i, f in enumerate(link):
                if f == near:
                    if self.group[i] != "body":
                        raise TrussmpError(f"URDF link {self.link[i]!r} is nearest to both docking frames")
                    self.group[i] = g
        # self pairs: links at least min_gap joints apart
        hop = {f: _hops(adj, f) for f in carrying}
        pairs = [(a, b) for a in range(gm.ngeoms) for b in range(a + 1, gm.ngeoms)
                 if hop[link[a]].get(link[b], 1 << 30) >= min_gap]
        self.self_pairs = np.array(pairs, dtype=np.intp).reshape(-1, 2)
        # inflated coal objects, one per URDF collision element
        m = self.margin
        self.objs: list[Any] = []
        self._geoms: list[Any] = []
        rad = np.zeros(gm.ngeoms)
        for i, go in enumerate(gm.geometryObjects):
            g = self._inflate(i, go.geometry, m)
            self._geoms.append(g)
            self.objs.append(coal.CollisionObject(g))
            rad[i] = bounding_radius(g)
        n = gm.ngeoms
        # squared centre distance below which a self pair may touch
        self._self_reach = (rad[self.self_pairs[:, 0]] + rad[self.self_pairs[:, 1]]) ** 2
        self._p0, self._p1 = self.self_pairs[:, 0].copy(), self.self_pairs[:, 1].copy()
        self.members = {k: [i for i in range(n) if self.group[i] == k] for k in GROUPS}
        self.joint = np.array([go.parentJoint for go in gm.geometryObjects])
        # gripper length along its docking axis, and reach bounds from each docking frame
        q0 = self.q0 = pin.neutral(self.model)
        self._centres = np.empty((gm.ngeoms, 3))
        pin.framesForwardKinematics(self.model, self.data, q0)
        pin.updateGeometryPlacements(self.model, self.data, gm, self.gdata)
        self.grip_len = 0.0
        for g, fid in self.dock.items():
            D = self.data.oMf[fid]
            z = D.rotation[:, 2]
            iv = [_extent(go.geometry, self.gdata.oMg[i], z) for i, go in enumerate(gm.geometryObjects)
                  if self.group[i] == g]
            if iv:
                self.grip_len = max(self.grip_len, max(b for _, b in iv) - min(a for a, _ in iv))
        self.reach = {g: self._reach_bound(fid) for g, fid in self.dock.items()}

    def _inflate(self, i: int, g: Any, m: float) -> Any:
        where = f"URDF link {self.link[i]!r}"
        if isinstance(g, coal.Sphere):
            return coal.Sphere(float(g.radius) + m)
        if isinstance(g, coal.Cylinder):
            r, h = float(g.radius), 2.0 * float(g.halfLength)
            return coal.Cylinder(r + m, h if self._capped(i) else h + 2 * m)
        if isinstance(g, coal.Box):
            return coal.Box(*(2.0 * np.asarray(g.halfSide, float) + 2 * m))
        if isinstance(g, coal.Capsule):
            return coal.Capsule(float(g.radius) + m, 2.0 * float(g.halfLength))
        if m == 0.0:
            return g
        raise TrussmpError(f"{where}: cannot grow a {type(g).__name__} by a margin")

    def _capped(self, i: int) -> bool:
        """True if cylinder element ``i`` carries, on its link, a sphere of its radius at each end."""
        gm = self.gmodel
        go = gm.geometryObjects[i]
        r, h = float(go.geometry.radius), float(go.geometry.halfLength)
        M = go.placement
        ends = [M.translation + s * h * M.rotation[:, 2] for s in (-1.0, 1.0)]
        found = 0
        for j, other in enumerate(gm.geometryObjects):
            if j == i or self.link[j] != self.link[i] or other.parentJoint != go.parentJoint \
                    or not isinstance(other.geometry, coal.Sphere) or abs(other.geometry.radius - r) > 1e-12:
                continue
            p = other.placement.translation
            found += sum(1 for e in ends if np.linalg.norm(p - e) < 1e-9)
        return found >= 2

    def _reach_bound(self, dock: int) -> float:
        """Largest distance from docking frame ``dock`` to any robot element, for every q.

        Revolute joints keep the distance between consecutive joint origins, so the sum of
        the joint offsets along the tree path bounds it (triangle inequality).
        """
        model = self.model

        def up(j: int) -> list[int]:
            out = [j]
            while j != 0:
                j = model.parents[j]
                out.append(j)
            return out

        fr = model.frames[dock]
        a = up(fr.parentJoint)
        best = 0.0
        for go, g in zip(self.gmodel.geometryObjects, self._geoms, strict=True):
            b = up(go.parentJoint)
            common = next(j for j in a if j in b)
            path = [j for j in a[: a.index(common)]] + [j for j in b[: b.index(common)]]
            d = float(np.linalg.norm(fr.placement.translation)) + float(np.linalg.norm(go.placement.translation))
            d += sum(float(np.linalg.norm(model.jointPlacements[j].translation)) for j in path)
            best = max(best, d + bounding_radius(g))
        return best

    def fixed(self, gripper: str) -> np.ndarray:
        """Mask of the elements on the joint of ``gripper``'s docking frame (the same space for every q)."""
        return np.asarray(self.joint == self.model.frames[self.dock[gripper]].parentJoint)

    def place(self, q: np.ndarray, base: pin.SE3, gripper: str, elements: Sequence[int]) -> np.ndarray:
        """Put ``elements`` in the world, ``gripper``'s docking frame at ``base``; the element centres.

        The URDF's root hangs on a free-flyer joint: one pass finds the docking frame with
        the root at the origin, the second puts the root where that frame lands on ``base``.
        """
        model, data = self.model, self.data
        qp = self.q0.copy()
        qp[self.q_index] = np.asarray(q, dtype=float)
        pin.forwardKinematics(model, data, qp)
        dock = pin.updateFramePlacement(model, data, self.dock[gripper])
        qp[:7] = pin.SE3ToXYZQUAT(base * dock.inverse())
        pin.updateGeometryPlacements(model, data, self.gmodel, self.gdata, qp)
        oMg = self.gdata.oMg
        centres = self._centres
        for i in elements:
            M = oMg[i]
            obj = self.objs[i]
            obj.setTransform(M)
            obj.computeAABB()
            centres[i] = M.translation
        return centres

    def self_candidates(self, centres: np.ndarray) -> np.ndarray:
        """Self pairs whose bounding spheres overlap."""
        d = centres[self._p0] - centres[self._p1]
        return self.self_pairs[np.einsum("ij,ij->i", d, d) <= self._self_reach]


__all__ = ["GROUPS", "UrdfRobot", "bounding_radius", "frame", "read_urdf"]
