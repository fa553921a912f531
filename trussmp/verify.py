"""An independent second check of trajectories: Pinocchio kinematics and coal geometry.

Nothing here comes from :mod:`trussmp.collision`: the robot's geometry is read from its
URDF (``pin.buildGeomFromUrdfString``), placed by Pinocchio's own forward kinematics, and
the truss, obstacles and allowed-contact rule are rebuilt with coal. The rule is the same
one the FCL scene documents, implemented another way: every strut is cut at its end zones
into up to three coal cylinders (zone of the first node, middle, zone of the second node),
and per stance the collision pairs a gripper may touch are switched off.

Geometry matches the scene's: URDF cylinders become coal capsules where the robot's
``collision_shapes()`` say ``"capsule"`` (same radius, same overall length), the robot side
is inflated by ``margin`` (radius + margin, cylinder/box sizes + 2 margin), struts start
where their rim meets the ball head, self pairs skip chain neighbours.

Stances are duck-typed: anything with ``gripper`` ("A"/"B"), ``node``, ``base_pose`` (4x4)
and optionally ``allowed`` (gripper -> node ids), such as ``trussmp.collision.Stance``.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from .errors import TrussmpError
from .truss import Truss

log = logging.getLogger(__name__)

_TOL = 1e-9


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


def _frame(R: np.ndarray, t: np.ndarray) -> pin.SE3:
    return pin.SE3(np.ascontiguousarray(R, dtype=float), np.ascontiguousarray(t, dtype=float))


def _z_to(d: np.ndarray) -> np.ndarray:
    """A rotation taking local z to ``d`` (Gram-Schmidt on the least-aligned world axis)."""
    z = np.asarray(d, float) / np.linalg.norm(d)
    a = np.eye(3)[int(np.argmin(np.abs(z)))]
    x = a - (a @ z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


@dataclass
class _Piece:
    strut: int
    nodes: tuple[int, int]
    in_first: bool
    in_second: bool


class Verifier:
    """Pinocchio + coal collision model of a robot on a truss; see the module docstring."""

    def __init__(self, truss: Truss, robot: Any, margin: float = 0.005, *, end_zone: float | None = None,
                 min_index_gap: int = 2, dock_frames: tuple[str, str] | None = None) -> None:
        self.truss = truss
        self.margin = float(margin)
        urdf: str = robot.urdf
        self.model = pin.buildModelFromXML(urdf)
        self.data = self.model.createData()
        gm = pin.buildGeomFromUrdfString(self.model, urdf, pin.GeometryType.COLLISION)
        shapes = {s.link: s for s in robot.collision_shapes()}
        # q order: the robot's joint_names; Pinocchio's own order may differ
        names = list(robot.joint_names)
        self._q_index = np.array([self.model.idx_qs[self.model.getJointId(n)] for n in names], dtype=np.intp)
        if dock_frames is None:
            dock_frames = tuple(getattr(robot, "dock_frames", ("dock_a", "dock_b")))  # type: ignore[assignment]
        assert dock_frames is not None
        self._dock = {g: self.model.getFrameId(f) for g, f in zip(("A", "B"), dock_frames, strict=True)}
        for g, fid in self._dock.items():
            if fid >= self.model.nframes:
                raise TrussmpError(f"URDF has no docking frame {dock_frames['AB'.index(g)]!r}")

        # ---- robot geometry from the URDF -----------------------------------------------
        self.gmodel = pin.GeometryModel()
        self._robot: list[int] = []
        self._link: list[str] = []
        self._chain: list[int] = []
        self._gripper: list[str | None] = []
        grip_len = 0.0
        for go in gm.geometryObjects:
            link = self.model.frames[go.parentFrame].name
            if link not in shapes:
                raise TrussmpError(f"URDF link {link!r} has collision geometry but no collision shape")
            shape = shapes[link]
            geom, length = self._robot_geometry(go.geometry, shape)
            if shape.gripper is not None:
                grip_len = max(grip_len, length)
            obj = pin.GeometryObject(go.name, go.parentJoint, go.parentFrame, go.placement, geom)
            self._robot.append(self.gmodel.addGeometryObject(obj))
            self._link.append(link)
            self._chain.append(int(shape.index))
            self._gripper.append(shape.gripper)
        if not self._robot:
            raise TrussmpError("the robot's URDF has no collision geometry")
        self.end_zone = float(truss.node_radius + grip_len) if end_zone is None else float(end_zone)

        # ---- truss and obstacles on the universe joint --------------------------------------
        self._label: dict[int, str] = {}
        self._ball: dict[int, int] = {}  # node id -> geometry index
        self._pieces: dict[int, _Piece] = {}
        rn, rs = truss.node_radius, truss.strut_radius
        c0 = float(np.sqrt(rn * rn - rs * rs)) if rs < rn else rn
        for k, (i, j) in enumerate(truss.strut_indices):
            a, b = (int(v) for v in truss.struts[k])
            p, d = truss.xyz[i], truss.xyz[j] - truss.xyz[i]
            length = float(np.linalg.norm(d))
            u = d / length
            R = _z_to(u)
            lo, hi = c0, length - c0
            cuts = sorted({lo, hi, min(max(self.end_zone, lo), hi), min(max(length - self.end_zone, lo), hi)})
            for s0, s1 in zip(cuts[:-1], cuts[1:], strict=True):
                if s1 - s0 <= 1e-9:
                    continue
                gid = self._static(f"strut{k}_{s0:.4f}", coal.Cylinder(rs, s1 - s0), _frame(R, p + u * (s0 + s1) / 2),
                                   f"strut {k} (nodes {a}-{b})")
                self._pieces[gid] = _Piece(k, (a, b), s1 <= self.end_zone + 1e-9, s0 >= length - self.end_zone - 1e-9)
        for i, nid in enumerate(truss.node_ids.tolist()):
            M = _frame(np.eye(3), truss.xyz[i])
            self._ball[nid] = self._static(f"node{nid}", coal.Sphere(rn), M, f"node {nid}")
        for ob in truss.obstacles:
            geom, M = self._obstacle(ob)
            self._static(f"obstacle_{ob.name}", geom, M, f"obstacle {ob.name!r}")

        # ---- explicit pairs: robot x static, robot x robot (non-neighbours) ---------------------
        statics = [g for g in range(self.gmodel.ngeoms) if g not in set(self._robot)]
        self._pair_index: dict[tuple[int, int], int] = {}
        for r in self._robot:
            for s in statics:
                self._add_pair(r, s)
        for x, r1 in enumerate(self._robot):
            for r2 in self._robot[x + 1:]:
                if abs(self._chain[x] - self._chain[self._robot.index(r2)]) >= min_index_gap:
                    self._add_pair(r1, r2)
        self.gdata = pin.GeometryData(self.gmodel)  # after every object and pair
        self._n_pairs = len(self.gmodel.collisionPairs)
        log.debug("verifier: %d geometries, %d pairs, end zone %.3f m", self.gmodel.ngeoms, self._n_pairs,
                  self.end_zone)

    # ---- construction ------------------------------------------------------------------------
    def _robot_geometry(self, g: Any, shape: Any) -> tuple[Any, float]:
        """Inflated coal geometry for one URDF collision element, and its length."""
        m = self.margin
        where = f"link {shape.link!r}"
        if isinstance(g, coal.Cylinder):
            r, h = float(g.radius), 2.0 * float(g.halfLength)
            if shape.kind == "capsule":
                if abs(r - shape.dims[0]) > _TOL or abs(h - (shape.dims[1] + 2 * shape.dims[0])) > _TOL:
                    raise TrussmpError(f"{where}: URDF cylinder (r={r}, h={h}) does not match capsule {shape.dims}")
                return coal.Capsule(r + m, h - 2 * r), h
            if shape.kind == "cylinder":
                if abs(r - shape.dims[0]) > _TOL or abs(h - shape.dims[1]) > _TOL:
                    raise TrussmpError(f"{where}: URDF cylinder (r={r}, h={h}) does not match cylinder {shape.dims}")
                return coal.Cylinder(r + m, h + 2 * m), max(h, 2 * r)
        if isinstance(g, coal.Sphere) and shape.kind == "sphere":
            return coal.Sphere(float(g.radius) + m), 2 * float(g.radius)
        if isinstance(g, coal.Box) and shape.kind == "box":
            side = 2.0 * np.asarray(g.halfSide, float)
            return coal.Box(*(side + 2 * m)), float(side.max())
        raise TrussmpError(f"{where}: URDF geometry {type(g).__name__} does not match collision shape {shape.kind!r}")

    def _static(self, name: str, geom: Any, M: pin.SE3, label: str) -> int:
        gid = self.gmodel.addGeometryObject(pin.GeometryObject(name, 0, 0, M, geom))
        self._label[gid] = label
        return gid

    @staticmethod
    def _obstacle(ob: Any) -> tuple[Any, pin.SE3]:
        kind = ob.kind
        if kind == "box":
            return coal.Box(*np.asarray(ob.size, float)), _frame(ob.rotation, ob.center)
        if kind == "sphere":
            return coal.Sphere(float(ob.radius)), _frame(np.eye(3), ob.center)
        if kind == "cylinder":
            d = np.asarray(ob.end, float) - np.asarray(ob.start, float)
            return coal.Cylinder(float(ob.radius), float(np.linalg.norm(d))), _frame(_z_to(d), (ob.start + ob.end) / 2)
        if kind == "mesh":
            bvh = coal.BVHModelOBBRSS()
            bvh.beginModel(len(ob.faces), len(ob.vertices))
            bvh.addVertices(np.asarray(ob.vertices, float))
            bvh.addTriangles(np.asarray(ob.faces, dtype=np.int64))
            bvh.endModel()
            return bvh, pin.SE3.Identity()
        raise TrussmpError(f"obstacle {ob.name!r}: unknown kind {kind!r}")

    def _add_pair(self, a: int, b: int) -> None:
        self._pair_index[(a, b)] = len(self.gmodel.collisionPairs)
        self.gmodel.addCollisionPair(pin.CollisionPair(a, b))

    # ---- stance ------------------------------------------------------------------------------------
    def _allowed(self, stance: Any, gripper: str) -> set[int]:
        extra = {int(n) for n in dict(getattr(stance, "allowed", {}) or {}).get(gripper, ())}
        return extra | {int(stance.node)} if gripper == stance.gripper else extra

    def _activate(self, stance: Any) -> None:
        """All pairs on, then off for what a gripper may touch in this stance."""
        gd = self.gdata
        for p in range(self._n_pairs):
            gd.activateCollisionPair(p)
        for x, r in enumerate(self._robot):
            g = self._gripper[x]
            if g is None:
                continue
            nodes = self._allowed(stance, g)
            for n in nodes:
                if n in self._ball:
                    gd.deactivateCollisionPair(self._pair_index[(r, self._ball[n])])
            for gid, pc in self._pieces.items():
                if (pc.in_first and pc.nodes[0] in nodes) or (pc.in_second and pc.nodes[1] in nodes):
                    gd.deactivateCollisionPair(self._pair_index[(r, gid)])

    def _place(self, q: np.ndarray, stance: Any) -> None:
        """Robot geometry in the world: the holding gripper's docking frame at ``base_pose``."""
        qp = np.zeros(self.model.nq)
        qp[self._q_index] = np.asarray(q, dtype=float)
        pin.framesForwardKinematics(self.model, self.data, qp)
        pin.updateGeometryPlacements(self.model, self.data, self.gmodel, self.gdata)
        dock = self.data.oMf[self._dock[stance.gripper]]
        base = np.asarray(stance.base_pose, float)
        world = _frame(base[:3, :3], base[:3, 3]) * dock.inverse()
        for r in self._robot:
            self.gdata.oMg[r] = world * self.gdata.oMg[r]

    # ---- queries ------------------------------------------------------------------------------------
    def collisions(self, q: np.ndarray, stance: Any, *, activate: bool = True) -> list[str]:
        """What collides at ``q``: ``"link l1 <-> strut 12 (nodes 3-7)"``, ``"self: link a <-> link b"``."""
        if activate:
            self._activate(stance)
        self._place(q, stance)
        if not pin.computeCollisions(self.gmodel, self.gdata, False):
            return []
        out: list[str] = []
        seen: set[tuple[int, str]] = set()
        robot = {r: x for x, r in enumerate(self._robot)}
        for p, cp in enumerate(self.gmodel.collisionPairs):
            if not self.gdata.activeCollisionPairs[p] or not self.gdata.collisionResults[p].isCollision():
                continue
            a, b = cp.first, cp.second
            if b in robot:
                text = f"self: link {self._link[robot[a]]} <-> link {self._link[robot[b]]}"
            else:
                text = f"link {self._link[robot[a]]} <-> {self._label[b]}"
            if (a, text) not in seen:
                seen.add((a, text))
                out.append(text)
        return out

    def is_valid(self, q: np.ndarray, stance: Any, *, activate: bool = True) -> bool:
        """True if nothing collides at ``q`` (stops at the first collision)."""
        if activate:
            self._activate(stance)
        self._place(q, stance)
        return not pin.computeCollisions(self.gmodel, self.gdata, True)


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
