"""An independent second check of trajectories: Pinocchio kinematics and coal geometry.

Nothing here comes from :mod:`trussmp.collision` or the robot's module file: the robot's
kinematics and shapes are read from its URDF (``pin.buildModelsFromUrdf``), every
``<collision>`` element as written (a capsule is a cylinder plus two end spheres there),
placed by Pinocchio's forward kinematics; the truss, obstacles and allowed-contact rule
are rebuilt with coal. The rule is the one the FCL scene documents, implemented another
way: every strut is cut at its end zones into up to three coal cylinders (zone of the
first node, middle, zone of the second node), and per stance the pieces and balls a
gripper may touch are left out of that gripper's static set.

Which links are grippers, and which links are neighbours, comes from the URDF's tree:
gripper ``A``/``B`` is the link with collision geometry nearest to the docking frame
``dock_a``/``dock_b``; links joined by one joint are neighbours and never checked
against each other (self pairs are links two or more joints apart). The strut end zone
is ``node_radius`` plus the gripper body's length along its docking axis.

Margin: every robot element grows by ``margin`` (spheres and cylinders in radius, boxes
by ``2 * margin`` per side, a cylinder also ``2 * margin`` in length unless both its ends
carry a sphere of its radius, which makes the union exactly the inflated capsule).

Broad phase, so that the cost follows the robot's neighbourhood and not the truss: per
stance only the static shapes within reach of the holding gripper's docking point are
kept (the reach is a bound from the URDF's joint offsets), and they go into coal
``DynamicAABBTreeCollisionManager`` trees (one for the body, one per gripper without what
that gripper may touch), collided against the robot's own trees.

Stances are duck-typed: anything with ``gripper`` ("A"/"B"), ``node``, ``base_pose`` (4x4)
and optionally ``allowed`` (gripper -> node ids), such as ``trussmp.collision.Stance``.
:func:`check_files` checks a written plan from its files alone.
"""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from .errors import TrajectoryFileError, TrussmpError
from .truss import Truss

log = logging.getLogger(__name__)

GROUPS = ("body", "A", "B")


@dataclass(frozen=True)
class Failure:
    """A sample (``t`` = 0) or a point ``t`` in (0, 1] along the segment from sample ``index``."""

    index: int
    t: float
    q: np.ndarray = field(repr=False)
    gripper: str
    node: int
    contacts: tuple[str, ...]

    def __str__(self) -> str:
        where = f"sample {self.index}" if self.t == 0.0 else f"segment {self.index}->{self.index + 1} at t={self.t:.3f}"
        return f"{where} (stance {self.gripper} on node {self.node}): " + "; ".join(self.contacts)


@dataclass(frozen=True, eq=False)
class FileStance:
    """A stance read from a trajectory file (what :func:`check_files` builds)."""

    gripper: str
    node: int
    base_pose: np.ndarray
    allowed: dict[str, frozenset[int]] = field(default_factory=dict)


def _frame(R: np.ndarray, t: np.ndarray) -> pin.SE3:
    return pin.SE3(np.ascontiguousarray(R, dtype=float), np.ascontiguousarray(t, dtype=float))


def _z_to(d: np.ndarray) -> np.ndarray:
    """A rotation taking local z to ``d`` (Gram-Schmidt on the least-aligned world axis)."""
    z = np.asarray(d, float) / np.linalg.norm(d)
    a = np.eye(3)[int(np.argmin(np.abs(z)))]
    x = a - (a @ z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _z_to_many(U: np.ndarray) -> np.ndarray:
    """:func:`_z_to` for each row of ``U`` (unit vectors), vectorised."""
    k = np.argmin(np.abs(U), axis=1)
    A = np.eye(3)[k]
    X = A - np.sum(A * U, axis=1)[:, None] * U
    X /= np.linalg.norm(X, axis=1)[:, None]
    Y = np.cross(U, X)
    return np.stack([X, Y, U], axis=2)


def _radius(geom: Any) -> float:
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
        h = _radius(geom)
    return c - h, c + h


@dataclass
class _Piece:
    nodes: tuple[int, int]
    in_first: bool
    in_second: bool


class Verifier:
    """Pinocchio + coal collision model of a robot (its URDF) on a truss; see the module docstring.

    ``robot``: a URDF file path, URDF text, or an object with ``urdf`` (text) or
    ``urdf_path``. ``joint_names``: the order of ``q`` (default: the robot's
    ``joint_names`` if it has them, else the URDF's joint order).
    """

    def __init__(self, truss: Truss, robot: Any, margin: float = 0.005, *, end_zone: float | None = None,
                 min_index_gap: int = 2, dock_frames: tuple[str, str] | None = None,
                 joint_names: Sequence[str] | None = None) -> None:
        if not np.isfinite(margin) or margin < 0:
            raise TrussmpError(f"margin: expected a non-negative length, got {margin!r}")
        self.truss = truss
        self.margin = float(margin)
        self.model, gm = self._read_urdf(robot)
        self.data = self.model.createData()
        self.gmodel = gm
        self.gdata = pin.GeometryData(gm)
        names = list(joint_names if joint_names is not None else getattr(robot, "joint_names", None)
                     or [self.model.names[j] for j in range(1, self.model.njoints)])
        for n in names:
            if not self.model.existJointName(n):
                raise TrussmpError(f"URDF has no joint {n!r}")
        self._q_index = np.array([self.model.idx_qs[self.model.getJointId(n)] for n in names], dtype=np.intp)
        if dock_frames is None:
            dock_frames = tuple(getattr(robot, "dock_frames", ("dock_a", "dock_b")))  # type: ignore[assignment]
        assert dock_frames is not None
        self._dock: dict[str, int] = {}
        for g, name in zip(("A", "B"), dock_frames, strict=True):
            if not self.model.existFrame(name):
                raise TrussmpError(f"URDF has no docking frame {name!r}")
            self._dock[g] = self.model.getFrameId(name)
        self._robot_side(min_index_gap)
        self.end_zone = float(truss.node_radius + self._grip_len) if end_zone is None else float(end_zone)
        self._static_side()
        self._stance_key: Any = None
        self._moving: list[tuple[int, Any]] = []
        self._mgr: dict[str, Any] = {}
        log.debug("verifier: %d robot elements, %d static shapes, %d self pairs, end zone %.3f m",
                  len(self._objs), len(self._sobjs), len(self._self_pairs), self.end_zone)

    # ---- construction ------------------------------------------------------------------------
    @staticmethod
    def _read_urdf(robot: Any) -> tuple[pin.Model, pin.GeometryModel]:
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

    @staticmethod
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

    def _robot_side(self, min_gap: int) -> None:
        gm = self.gmodel
        if gm.ngeoms == 0:
            raise TrussmpError("the robot's URDF has no collision geometry")
        link_of, adj = self._links()
        link = [link_of[go.parentFrame] for go in gm.geometryObjects]
        self._link = [self.model.frames[f].name for f in link]
        # grippers: the geometry-carrying link nearest each docking frame
        self._group = ["body"] * gm.ngeoms
        carrying = set(link)
        for g, fid in self._dock.items():
            hops = self._hops(adj, link_of[fid])
            near = min(carrying, key=lambda f: (hops.get(f, 1 << 30), f))
            for i, f in enumerate(link):
                if f == near:
                    if self._group[i] != "body":
                        raise TrussmpError(f"URDF link {self._link[i]!r} is nearest to both docking frames")
                    self._group[i] = g
        # self pairs: links at least min_gap joints apart
        hop = {f: self._hops(adj, f) for f in carrying}
        pairs = [(a, b) for a in range(gm.ngeoms) for b in range(a + 1, gm.ngeoms)
                 if hop[link[a]].get(link[b], 1 << 30) >= min_gap]
        self._self_pairs = np.array(pairs, dtype=np.intp).reshape(-1, 2)
        # inflated coal objects, one per URDF collision element
        m = self.margin
        self._objs: list[Any] = []
        self._geoms: list[Any] = []
        self._rad = np.zeros(gm.ngeoms)
        for i, go in enumerate(gm.geometryObjects):
            g = self._inflate(i, go.geometry, m)
            self._geoms.append(g)
            self._objs.append(coal.CollisionObject(g))
            self._rad[i] = _radius(g)
        n = gm.ngeoms
        # squared centre distance below which a self pair may touch
        self._self_reach = (self._rad[self._self_pairs[:, 0]] + self._rad[self._self_pairs[:, 1]]) ** 2
        self._p0, self._p1 = self._self_pairs[:, 0].copy(), self._self_pairs[:, 1].copy()
        self._members = {k: [i for i in range(n) if self._group[i] == k] for k in GROUPS}
        self._joint = np.array([go.parentJoint for go in gm.geometryObjects])
        # gripper length along its docking axis, and reach bounds from each docking frame
        q0 = self._q0 = pin.neutral(self.model)
        self._centres = np.empty((gm.ngeoms, 3))
        pin.framesForwardKinematics(self.model, self.data, q0)
        pin.updateGeometryPlacements(self.model, self.data, gm, self.gdata)
        self._grip_len = 0.0
        for g, fid in self._dock.items():
            D = self.data.oMf[fid]
            z = D.rotation[:, 2]
            iv = [_extent(go.geometry, self.gdata.oMg[i], z) for i, go in enumerate(gm.geometryObjects)
                  if self._group[i] == g]
            if iv:
                self._grip_len = max(self._grip_len, max(b for _, b in iv) - min(a for a, _ in iv))
        self._reach = {g: self._reach_bound(fid) for g, fid in self._dock.items()}

    def _inflate(self, i: int, g: Any, m: float) -> Any:
        where = f"URDF link {self._link[i]!r}"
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
            if j == i or self._link[j] != self._link[i] or other.parentJoint != go.parentJoint \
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
            best = max(best, d + _radius(g))
        return best

    def _static_side(self) -> None:
        truss = self.truss
        self._sobjs: list[Any] = []
        self._label: list[str] = []
        self._centre: list[np.ndarray] = []
        self._srad: list[float] = []
        self._ball: dict[int, int] = {}  # node id -> static index
        self._pieces: dict[int, _Piece] = {}
        self._at_node: dict[int, list[int]] = {}  # node id -> strut pieces touching it
        rn, rs = truss.node_radius, truss.strut_radius
        c0 = float(np.sqrt(rn * rn - rs * rs)) if rs < rn else rn
        idx = truss.strut_indices
        D = truss.xyz[idx[:, 1]] - truss.xyz[idx[:, 0]]
        L = np.linalg.norm(D, axis=1)
        Rs = _z_to_many(D / L[:, None]) if len(D) else np.zeros((0, 3, 3))
        for k, (i, _j) in enumerate(idx.tolist()):
            a, b = (int(v) for v in truss.struts[k])
            p = truss.xyz[i]
            length = float(L[k])
            u = D[k] / length
            R = Rs[k]
            lo, hi = c0, length - c0
            cuts = sorted({lo, hi, min(max(self.end_zone, lo), hi), min(max(length - self.end_zone, lo), hi)})
            for s0, s1 in zip(cuts[:-1], cuts[1:], strict=True):
                if s1 - s0 <= 1e-9:
                    continue
                sid = self._add(coal.Cylinder(rs, s1 - s0), R, p + u * (s0 + s1) / 2, f"strut {k} (nodes {a}-{b})")
                self._pieces[sid] = _Piece((a, b), s1 <= self.end_zone + 1e-9, s0 >= length - self.end_zone - 1e-9)
                self._at_node.setdefault(a, []).append(sid)
                self._at_node.setdefault(b, []).append(sid)
        for i, nid in enumerate(truss.node_ids.tolist()):
            self._ball[nid] = self._add(coal.Sphere(rn), np.eye(3), truss.xyz[i], f"node {nid}")
        for ob in truss.obstacles:
            geom, R, t = self._obstacle(ob)
            self._add(geom, R, t, f"obstacle {ob.name!r}")
        self._centre_arr = np.array(self._centre).reshape(-1, 3)
        self._srad_arr = np.array(self._srad)
        self._local: dict[str, Any] = {}

    def _add(self, geom: Any, R: np.ndarray, t: np.ndarray, label: str) -> int:
        R = np.ascontiguousarray(R, dtype=float)
        t = np.ascontiguousarray(t, dtype=float)
        obj = coal.CollisionObject(geom, R, t)
        obj.computeAABB()
        self._sobjs.append(obj)
        self._label.append(label)
        geom.computeLocalAABB()
        self._centre.append(R @ np.asarray(geom.aabb_center, float) + t)
        self._srad.append(float(geom.aabb_radius))
        return len(self._sobjs) - 1

    @staticmethod
    def _obstacle(ob: Any) -> tuple[Any, np.ndarray, np.ndarray]:
        kind = ob.kind
        if kind == "box":
            return coal.Box(*np.asarray(ob.size, float)), np.asarray(ob.rotation, float), np.asarray(ob.center, float)
        if kind == "sphere":
            return coal.Sphere(float(ob.radius)), np.eye(3), np.asarray(ob.center, float)
        if kind == "cylinder":
            d = np.asarray(ob.end, float) - np.asarray(ob.start, float)
            mid = (np.asarray(ob.start, float) + np.asarray(ob.end, float)) / 2
            return coal.Cylinder(float(ob.radius), float(np.linalg.norm(d))), _z_to(d), mid
        if kind == "mesh":
            bvh = coal.BVHModelOBBRSS()
            bvh.beginModel(len(ob.faces), len(ob.vertices))
            bvh.addVertices(np.asarray(ob.vertices, float))
            bvh.addTriangles(np.asarray(ob.faces, dtype=np.int64))
            bvh.endModel()
            return bvh, np.eye(3), np.zeros(3)
        raise TrussmpError(f"obstacle {ob.name!r}: unknown kind {kind!r}")

    # ---- stance ------------------------------------------------------------------------------------
    @staticmethod
    def _allowed(stance: Any, gripper: str) -> set[int]:
        extra = {int(n) for n in dict(getattr(stance, "allowed", {}) or {}).get(gripper, ())}
        return extra | {int(stance.node)} if gripper == stance.gripper else extra

    def _skipped(self, stance: Any, gripper: str) -> set[int]:
        """Static indices gripper ``gripper`` may touch in ``stance``."""
        nodes = self._allowed(stance, gripper)
        out = {self._ball[n] for n in nodes if n in self._ball}
        for n in nodes:
            for sid in self._at_node.get(n, ()):
                pc = self._pieces[sid]
                if (pc.in_first and pc.nodes[0] == n) or (pc.in_second and pc.nodes[1] == n):
                    out.add(sid)
        return out

    def _activate(self, stance: Any) -> None:
        """Static shapes within reach of the stance, in one coal tree per robot group."""
        base = np.asarray(stance.base_pose, float)
        reach = self._reach[stance.gripper] + self.margin + 1e-6
        near = np.flatnonzero(np.linalg.norm(self._centre_arr - base[:3, 3], axis=1) <= reach + self._srad_arr)
        near_set = near.tolist()
        local: dict[str, Any] = {}
        self._near: dict[str, list[int]] = {}
        for k in GROUPS:
            skip = self._skipped(stance, k) if k != "body" else set()
            ids = [s for s in near_set if s not in skip]
            mgr = coal.DynamicAABBTreeCollisionManager()
            for s in ids:
                mgr.registerObject(self._sobjs[s])
            mgr.setup()
            local[k] = mgr
            self._near[k] = ids
        self._local = local
        self._stance_key = stance
        self._base = _frame(base[:3, :3], base[:3, 3])
        # elements on the holding docking frame's joint fill the same space for every q:
        # placed and checked against the statics once per stance
        fixed = self._joint == self.model.frames[self._dock[stance.gripper]].parentJoint
        self._moving = [(i, self._objs[i]) for i in range(len(self._objs)) if not fixed[i]]
        self._mgr = {}
        for k in GROUPS:
            ids = [i for i in self._members[k] if not fixed[i]]
            if ids:
                mgr = coal.DynamicAABBTreeCollisionManager()
                for i in ids:
                    mgr.registerObject(self._objs[i])
                mgr.setup()
                self._mgr[k] = mgr
        self._place_all(self._q0[self._q_index], stance)
        req = coal.CollisionRequest()
        self._fixed_hit = any(coal.collide(self._objs[i], self._sobjs[s], req, coal.CollisionResult())
                              for k in GROUPS for i in self._members[k] if fixed[i] for s in self._near[k])

    def _place_all(self, q: np.ndarray, stance: Any) -> None:
        moving = self._moving
        self._moving = list(enumerate(self._objs))
        try:
            self._place(q, stance)
        finally:
            self._moving = moving

    def _place(self, q: np.ndarray, stance: Any) -> np.ndarray:
        """Robot elements in the world (the holding gripper's docking frame at ``base_pose``); their centres.

        The URDF's root hangs on a free-flyer joint: one pass finds the docking frame with
        the root at the origin, the second puts the root where that frame lands on ``base_pose``.
        """
        model, data = self.model, self.data
        qp = self._q0.copy()
        qp[self._q_index] = np.asarray(q, dtype=float)
        pin.forwardKinematics(model, data, qp)
        dock = pin.updateFramePlacement(model, data, self._dock[stance.gripper])
        qp[:7] = pin.SE3ToXYZQUAT(self._base * dock.inverse())
        pin.updateGeometryPlacements(model, data, self.gmodel, self.gdata, qp)
        oMg = self.gdata.oMg
        centres = self._centres
        for i, obj in self._moving:
            M = oMg[i]
            obj.setTransform(M)
            obj.computeAABB()
            centres[i] = M.translation
        for mgr in self._mgr.values():
            mgr.update()
        return centres

    def _self_candidates(self, centres: np.ndarray) -> np.ndarray:
        """Self pairs whose bounding spheres overlap."""
        d = centres[self._p0] - centres[self._p1]
        return self._self_pairs[np.einsum("ij,ij->i", d, d) <= self._self_reach]

    # ---- queries ------------------------------------------------------------------------------------
    def collisions(self, q: np.ndarray, stance: Any, *, activate: bool = True) -> list[str]:
        """What collides at ``q``: ``"link l1 <-> strut 12 (nodes 3-7)"``, ``"self: link a <-> link b"``."""
        if activate or self._stance_key is None:
            self._activate(stance)
        centres = self._place(q, stance)
        out: list[str] = []
        req = coal.CollisionRequest()
        for k in GROUPS:
            for i in self._members[k]:
                for s in self._near[k]:
                    res = coal.CollisionResult()
                    if coal.collide(self._objs[i], self._sobjs[s], req, res):
                        text = f"link {self._link[i]} <-> {self._label[s]}"
                        if text not in out:
                            out.append(text)
        for a, b in self._self_candidates(centres).tolist():
            res = coal.CollisionResult()
            if coal.collide(self._objs[a], self._objs[b], req, res):
                text = f"self: link {self._link[a]} <-> link {self._link[b]}"
                if text not in out:
                    out.append(text)
        return out

    def is_valid(self, q: np.ndarray, stance: Any, *, activate: bool = True) -> bool:
        """True if nothing collides at ``q`` (stops at the first collision)."""
        if activate or self._stance_key is None:
            self._activate(stance)
        if self._fixed_hit:
            return False
        centres = self._place(q, stance)
        for k, mgr in self._mgr.items():
            cb = coal.CollisionCallBackDefault()
            mgr.collide(self._local[k], cb)
            if cb.data.result.isCollision():
                return False
        req = coal.CollisionRequest()
        for a, b in self._self_candidates(centres).tolist():
            if coal.collide(self._objs[a], self._objs[b], req, coal.CollisionResult()):
                return False
        return True


def _same_stance(s1: Any, s2: Any) -> bool:
    if s1 is s2:
        return True
    a1 = {g: frozenset(v) for g, v in dict(getattr(s1, "allowed", {}) or {}).items()}
    a2 = {g: frozenset(v) for g, v in dict(getattr(s2, "allowed", {}) or {}).items()}
    return (s1.gripper == s2.gripper and int(s1.node) == int(s2.node) and a1 == a2
            and np.allclose(np.asarray(s1.base_pose, float), np.asarray(s2.base_pose, float), atol=1e-12))


def verify_configurations(truss: Truss, robot: Any, qs: np.ndarray | Sequence[np.ndarray],
                          stances: Any | Sequence[Any], *, resolution: float | None = 0.01,
                          margin: float = 0.005, end_zone: float | None = None,
                          verifier: Verifier | None = None) -> list[Failure]:
    """Check every sample and, with ``resolution`` (rad), the straight segment to the next sample.

    ``stances`` is one stance for all samples or one per sample. A segment is checked only
    between samples of the same stance (a change of stance is a re-grip, not a motion), at
    ``ceil(max |dq| / resolution)`` evenly spaced interior points. Returns the failures,
    empty if the trajectory is collision-free.
    """
    Q = np.atleast_2d(np.asarray(qs, dtype=float))
    if hasattr(stances, "gripper"):
        stances = [stances] * len(Q)
    stances = list(stances)
    if len(stances) != len(Q):
        raise TrussmpError(f"stances: expected 1 or {len(Q)} stances, got {len(stances)}")
    v = verifier if verifier is not None else Verifier(truss, robot, margin, end_zone=end_zone)
    failures: list[Failure] = []
    current = None
    for i, (q, st) in enumerate(zip(Q, stances, strict=True)):
        if current is None or not _same_stance(current, st):
            v._activate(st)
            current = st
        if not v.is_valid(q, st, activate=False):
            hits = tuple(v.collisions(q, st, activate=False))
            failures.append(Failure(i, 0.0, q.copy(), st.gripper, int(st.node), hits))
        if resolution is None or i + 1 == len(Q) or not _same_stance(st, stances[i + 1]):
            continue
        dq = Q[i + 1] - q
        n = int(np.ceil(np.abs(dq).max() / resolution))
        for k in range(1, n):
            qk = q + (k / n) * dq
            if not v.is_valid(qk, st, activate=False):
                failures.append(Failure(i, k / n, qk, st.gripper, int(st.node),
                                        tuple(v.collisions(qk, st, activate=False))))
                break
    return failures


# ---- a written plan, from its files alone ------------------------------------------------------------
def file_stances(doc: dict[str, Any], where: str = "trajectory.json") -> list[FileStance]:
    """One stance per sample of a parsed trajectory file.

    The holding gripper may touch its stance node; the free gripper the nodes the current
    swing leaves and reaches (the swing whose ``t_start`` was passed last).
    """
    try:
        swings = sorted(((float(sw["t_start"]), {int(sw["to_node"])} | (
            {int(sw["from_node"])} if sw.get("from_node") is not None else set())) for sw in doc.get("swings", [])),
            key=lambda x: x[0])
        out: list[FileStance] = []
        cache: dict[tuple, FileStance] = {}
        k = 0
        for i, s in enumerate(doc["samples"]):
            t = float(s["t"])
            while k + 1 < len(swings) and t > swings[k + 1][0] + 1e-12:
                k += 1
            nodes = frozenset(swings[k][1]) if swings else frozenset()
            g = s["stance"]
            if g not in ("A", "B"):
                raise TrajectoryFileError(f"{where}: samples[{i}].stance: expected 'A' or 'B'")
            bp = np.asarray(s["base_pose"], dtype=float)
            if bp.shape != (4, 4):
                raise TrajectoryFileError(f"{where}: samples[{i}].base_pose: expected a 4x4 matrix")
            key = (g, int(s["stance_node"]), bp.tobytes(), nodes)
            if key not in cache:
                cache[key] = FileStance(g, int(s["stance_node"]), bp, {"B" if g == "A" else "A": nodes})
            out.append(cache[key])
        return out
    except (KeyError, TypeError, ValueError) as exc:
        raise TrajectoryFileError(f"{where}: malformed samples or swings ({str(exc)[:40]})") from None


def check_files(path: str | os.PathLike, margin: float = 0.0, resolution: float | None = 0.01) -> list[Failure]:
    """Collisions of a written plan, read from ``trajectory.json`` (or its folder) alone.

    Reads the trajectory, the truss file and the URDF it names (``truss``, ``robot_urdf``,
    relative to the trajectory file), and checks every sample and the segments between
    samples at ``margin`` (default 0: true contact). Returns the failures, empty if none.
    """
    from .truss import load_truss

    p = Path(path)
    if p.is_dir():
        p = p / "trajectory.json"
    where = str(p)[-60:]
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise TrajectoryFileError(f"{where}: cannot read ({str(exc)[:40]})") from None
    if not isinstance(doc, dict):
        raise TrajectoryFileError(f"{where}: expected a JSON object at top level")
    files = {}
    for key in ("truss", "robot_urdf"):
        v = doc.get(key)
        if not isinstance(v, str) or not v:
            raise TrajectoryFileError(f"{where}: {key}: expected a file path")
        f = Path(v) if Path(v).is_absolute() else p.parent / v
        if not f.is_file():
            raise TrajectoryFileError(f"{where}: {key}: no such file {str(f)[-60:]!r}")
        files[key] = f
    truss = load_truss(files["truss"])
    names = doc.get("joint_names")
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise TrajectoryFileError(f"{where}: joint_names: expected a list of names")
    try:
        Q = np.array([s["q"] for s in doc["samples"]], dtype=float).reshape(-1, len(names))
    except (KeyError, TypeError, ValueError):
        raise TrajectoryFileError(f"{where}: samples: each needs a q of {len(names)} numbers") from None
    v = Verifier(truss, files["robot_urdf"], margin, joint_names=names)
    return verify_configurations(truss, None, Q, file_stances(doc, where), resolution=resolution, verifier=v)
