"""The per-configuration FCL scene as it was first built: the reference for the fast checker.

Same semantics as :mod:`trussmp.collision` (margin, allowed contacts, end zones, self
pairs; see :mod:`trussmp.collision.rules`): a static ``DynamicAABBTreeCollisionManager``,
a robot manager moved per query and a Python narrow-phase callback. Kept unchanged so
tests and ``benchmarks/bench_collision.py`` can compare the two (``ReferenceScene``).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import fcl
import numpy as np

from ..errors import TrussmpError
from ..geometry import rot_z_to
from ..robot.shapes import LinkShape
from ..truss import Truss
from .report import Contact
from .rules import GRIPPERS, Stance, shape_length
from .table import RobotLike, strut_span

log = logging.getLogger(__name__)

#: rule value: the pair may touch anywhere
_SKIP = object()


@dataclass(frozen=True)
class _Static:
    kind: str  # strut | node | obstacle
    label: str
    index: int  # strut index, node index or obstacle index
    nodes: tuple[int, ...] = ()
    obstacle: str | None = None


def _inflated_geometry(shape: LinkShape, margin: float) -> Any:
    """FCL geometry of ``shape`` grown by ``margin`` (capsule dims: radius, cylinder-part length)."""
    d = shape.dims
    if shape.kind == "capsule":
        return fcl.Capsule(d[0] + margin, d[1])
    if shape.kind == "cylinder":
        return fcl.Cylinder(d[0] + margin, d[1] + 2 * margin)
    if shape.kind == "sphere":
        return fcl.Sphere(d[0] + margin)
    if shape.kind == "box":
        return fcl.Box(d[0] + 2 * margin, d[1] + 2 * margin, d[2] + 2 * margin)
    raise TrussmpError(f"collision shape {shape.name!r}: unknown kind {shape.kind!r}")


def _bounding_radius(shape: LinkShape, margin: float) -> float:
    d = shape.dims
    if shape.kind == "capsule":
        return float(d[1] / 2 + d[0] + margin)
    if shape.kind == "cylinder":
        return float(np.hypot(d[1] / 2 + margin, d[0] + margin))
    if shape.kind == "sphere":
        return float(d[0] + margin)
    return float(np.linalg.norm(np.asarray(d) / 2 + margin))


class ReferenceScene:
    """Static truss + obstacles and a robot's collision shapes, queried per configuration.

    ``robot`` provides ``collision_shapes()`` and ``link_placements(q, stance, base_pose)``
    (world placements of the carrying link frames; shape ``offset`` is applied here unless
    ``placements_include_offset``). ``margin``: clearance (m), applied to the robot shapes.
    ``end_zone``: axial length (m) of a strut's end zone, default node radius + longest
    gripper shape. ``min_index_gap``: self-collision only between shapes whose chain indices
    differ by at least this much.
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
        grip = [s for s in self.shapes if s.gripper is not None]
        if end_zone is None:
            end_zone = truss.node_radius + max((shape_length(s) for s in grip), default=0.0)
        self.end_zone = float(end_zone)
        self.min_index_gap = int(min_index_gap)
        if placements_include_offset is None:
            placements_include_offset = bool(getattr(robot, "placements_include_offset", False))
        self._apply_offset = not placements_include_offset
        self._offsets = np.stack([np.asarray(s.offset, dtype=float) for s in self.shapes])

        # ---- static side -------------------------------------------------------------
        self._static: list[Any] = []
        self._info: list[_Static] = []
        self._static_id: dict[int, int] = {}
        xyz, idx = truss.xyz, truss.strut_indices
        self._span = strut_span(truss)
        self._dir = np.zeros((len(idx), 3))
        for k, (i, j) in enumerate(idx):
            a, b = (int(v) for v in truss.struts[k])
            axis = xyz[j] - xyz[i]
            self._dir[k] = axis / np.linalg.norm(axis)
            s0, s1 = self._span[k]
            obj, geom = self._cylinder(k, s0, s1, with_geometry=True)
            self._add_static(obj, _Static("strut", f"strut {k} (nodes {a}-{b})", k, (a, b)), geom)
        for i, nid in enumerate(truss.node_ids.tolist()):
            geom = fcl.Sphere(truss.node_radius)
            obj = fcl.CollisionObject(geom, fcl.Transform(xyz[i]))
            self._add_static(obj, _Static("node", f"node {nid}", i, (nid,)), geom)
        for k, ob in enumerate(truss.obstacles):
            obj = ob.fcl_object()
            info = _Static("obstacle", f"obstacle {ob.name!r}", k, (), ob.name)
            self._add_static(obj, info, self._geometry_of(obj, *ob.aabb()))
        self.static_manager = fcl.DynamicAABBTreeCollisionManager()
        self.static_manager.registerObjects(self._static)
        self.static_manager.setup()
        # struts incident to each node index
        self._incident: list[list[int]] = [[] for _ in range(truss.n_nodes)]
        for k, (i, j) in enumerate(idx):
            self._incident[int(i)].append(k)
            self._incident[int(j)].append(k)
        self._far_cache: dict[tuple[int, bool, bool], Any] = {}

        # static objects by their (fixed, exact) translation: callbacks get fresh wrappers,
        # and the pose is the cheapest thing a wrapper gives back; -1 marks shared poses
        self._static_key: dict[bytes, int] = {}
        for si, obj in enumerate(self._static):
            key = obj.getTranslation().tobytes()
            self._static_key[key] = -1 if key in self._static_key else si

        # ---- robot side --------------------------------------------------------------
        names = getattr(robot, "joint_names", None)
        self.n_joints = len(names) if names is not None else None
        pairs = [(a, b) for a in range(len(self.shapes)) for b in range(a + 1, len(self.shapes))
                 if abs(self.shapes[a].index - self.shapes[b].index) >= self.min_index_gap]
        if not self_collision:
            pairs = []
        self._self_pairs = np.array(pairs, dtype=np.int64).reshape(-1, 2)
        radii = np.array([_bounding_radius(s, self.margin) for s in self.shapes])
        self._self_reach = (radii[self._self_pairs[:, 0]] + radii[self._self_pairs[:, 1]]) ** 2
        self._checkers: dict[int, ReferenceChecker] = {}
        self._request = fcl.CollisionRequest(num_max_contacts=1, enable_contact=True)
        self._plain = fcl.CollisionRequest()
        log.debug("scene: %d static objects, %d robot shapes, %d self pairs, end zone %.3f m",
                  len(self._static), len(self.shapes), len(pairs), self.end_zone)

    @property
    def static_labels(self) -> list[str]:
        """Names of the static objects in registration order (struts, nodes, obstacles)."""
        return [i.label for i in self._info]

    # ---- construction --------------------------------------------------------
    def _add_static(self, obj: Any, info: _Static, geom: Any) -> None:
        self._static_id[id(geom)] = len(self._static)
        self._static.append(obj)
        self._info.append(info)

    @staticmethod
    def _geometry_of(obj: Any, lo: np.ndarray, hi: np.ndarray) -> Any:
        """The Python geometry inside an FCL object built elsewhere.

        python-fcl only hands it back in contacts, so collide with a sphere that encloses
        the object's bounds (the sphere-vs-anything test reports full containment).
        """
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        probe_geom = fcl.Sphere(float(np.linalg.norm(hi - lo)) / 2 + 1e-3)
        probe = fcl.CollisionObject(probe_geom, fcl.Transform((lo + hi) / 2))
        res = fcl.CollisionResult()
        fcl.collide(probe, obj, fcl.CollisionRequest(num_max_contacts=1, enable_contact=True), res)
        if not res.contacts:
            raise TrussmpError("cannot identify the FCL geometry of an obstacle")
        c = res.contacts[0]
        return c.o2 if c.o1 is probe_geom else c.o1

    def _cylinder(self, k: int, s0: float, s1: float, with_geometry: bool = False) -> Any:
        """Strut ``k``'s cylinder over the axial interval [s0, s1] from its first node."""
        p0 = self.truss.xyz[self.truss.strut_indices[k, 0]]
        u = self._dir[k]
        geom = fcl.Cylinder(self.truss.strut_radius, s1 - s0)
        obj = fcl.CollisionObject(geom, fcl.Transform(rot_z_to(u), p0 + u * (s0 + s1) / 2))
        return (obj, geom) if with_geometry else obj

    def _far_part(self, k: int, cut_first: bool, cut_second: bool) -> Any:
        """Strut ``k`` without the end zone(s) at its first/second node; ``_SKIP`` if nothing is left."""
        key = (k, cut_first, cut_second)
        if key not in self._far_cache:
            s0, s1 = self._span[k]
            length = s1 + s0
            if cut_first:
                s0 = max(s0, self.end_zone)
            if cut_second:
                s1 = min(s1, length - self.end_zone)
            self._far_cache[key] = self._cylinder(k, s0, s1) if s1 - s0 > 1e-9 else _SKIP
        return self._far_cache[key]

    def allowed_rules(self, stance: Stance) -> dict[tuple[int, int], Any]:
        """(shape index, static index) -> ``_SKIP`` or the strut part that still counts."""
        rules: dict[tuple[int, int], Any] = {}
        n_struts = self.truss.n_struts
        idx = self.truss.strut_indices
        for g in GRIPPERS:
            nodes = stance.allowed_nodes(g)
            if not nodes:
                continue
            node_idx = {self.truss.index(n, "allowed") for n in nodes}
            struts = sorted({k for i in node_idx for k in self._incident[i]})
            for si, s in enumerate(self.shapes):
                if s.gripper != g:
                    continue
                for i in node_idx:
                    rules[(si, n_struts + i)] = _SKIP
                for k in struts:
                    far = self._far_part(k, int(idx[k, 0]) in node_idx, int(idx[k, 1]) in node_idx)
                    rules[(si, k)] = far
        return rules

    # ---- placing the robot -----------------------------------------------------------
    def shape_poses(self, q: np.ndarray, stance: Stance) -> np.ndarray:
        """(k, 4, 4) world poses of the robot's collision shapes."""
        P = np.asarray(self.robot.link_placements(np.asarray(q, dtype=float), stance.gripper, stance.base_pose))
        return P @ self._offsets if self._apply_offset else P

    def _signature(self, n: int, T: np.ndarray) -> np.ndarray:
        """What determines the space shape ``n`` fills at pose ``T`` (centre, plus axis or rotation)."""
        s = self.shapes[n]
        if s.kind == "sphere" or (s.kind == "capsule" and s.dims[1] == 0.0):
            return T[:3, 3]
        if s.kind in ("capsule", "cylinder"):
            return np.concatenate([T[:3, 3], T[:3, 2]])
        return T[:3, :4].ravel()

    def _fixed_shapes(self, stance: Stance) -> frozenset[int]:
        """Shapes that fill the same space for every ``q`` in this stance.

        Found by comparing three configurations: a link rigid on the holding gripper, a
        sphere centred on the axis of the joint that turns it, a capsule spinning about its
        own axis. Their collisions with the truss are then computed once per stance.
        """
        if not self.n_joints:
            return frozenset()
        rng = np.random.default_rng(12345)
        W = [self.shape_poses(q, stance) for q in
             (np.zeros(self.n_joints), *rng.uniform(-1.0, 1.0, (2, self.n_joints)))]
        out = []
        for n in range(len(self.shapes)):
            sig = [self._signature(n, w[n]) for w in W]
            if all(np.allclose(sig[0], x, rtol=0.0, atol=1e-12) for x in sig[1:]):
                out.append(n)
        return frozenset(out)

    # ---- queries -----------------------------------------------------------------------
    def checker(self, stance: Stance, resolution: float = 0.01) -> ReferenceChecker:
        """Validity functions bound to one stance (what a swing planner is given)."""
        return ReferenceChecker(self, stance, resolution)

    def _cached(self, stance: Stance) -> ReferenceChecker:
        ch = self._checkers.get(id(stance))
        if ch is None or ch.stance is not stance:
            if len(self._checkers) >= 16:
                self._checkers.pop(next(iter(self._checkers)))
            ch = self._checkers[id(stance)] = ReferenceChecker(self, stance)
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


class ReferenceChecker:
    """``is_valid(q)``, ``is_motion_valid(q1, q2)`` and ``report(q)`` for one stance of a scene.

    Owns its own robot FCL objects, so checkers of different stances can be used in turn.
    Shapes whose pose does not depend on ``q`` in this stance (the holding gripper's
    body) are checked against the truss once, here, and left out of the per-query broad phase.
    """

    def __init__(self, scene: ReferenceScene, stance: Stance, resolution: float = 0.01) -> None:
        if not resolution > 0:
            raise TrussmpError(f"resolution: expected a positive angle, got {resolution!r}")
        self.scene = scene
        self.stance = stance
        self.resolution = float(resolution)
        self.checks = 0
        self._rules = scene.allowed_rules(stance)
        self._rule_static = frozenset(si for _, si in self._rules)
        k = len(scene.shapes)
        self._objs: list[Any] = []
        self._geom_shape: dict[int, int] = {}
        for n, s in enumerate(scene.shapes):
            g = _inflated_geometry(s, scene.margin)
            self._geom_shape[id(g)] = n
            self._objs.append(fcl.CollisionObject(g, fcl.Transform()))
        self._fixed = scene._fixed_shapes(stance)
        self._moving = [n for n in range(k) if n not in self._fixed]
        self._moving_objs = [self._objs[n] for n in self._moving]
        # (index, object, needs its rotation): a sphere's rotation does not matter
        self._moving_place = [(n, self._objs[n], len(scene._signature(n, np.eye(4))) > 3) for n in self._moving]
        if self._fixed:
            W = scene.shape_poses(np.zeros(scene.n_joints or 0), stance)
            for n in self._fixed:
                self._set(self._objs[n], W[n])
        self._manager = fcl.DynamicAABBTreeCollisionManager()
        self._manager.registerObjects(self._moving_objs)
        self._manager.setup()
        # self pairs with at least one moving shape; pairs of fixed shapes never change
        pairs = scene._self_pairs
        fixed = np.zeros(k, dtype=bool)
        fixed[list(self._fixed)] = True
        both = fixed[pairs[:, 0]] & fixed[pairs[:, 1]] if len(pairs) else np.zeros(0, dtype=bool)
        self._pairs = pairs[~both]
        self._reach = scene._self_reach[~both]
        self._fixed_pairs = pairs[both]
        self._hit = False
        self._scratch = fcl.CollisionResult()  # reused where only the return value matters
        self._collect: list[Contact] | None = None
        self._robot_key: dict[bytes, int] | None = None
        self._W: np.ndarray | None = None
        # what the fixed shapes hit is the same for every q
        self._fixed_contacts = self._fixed_static_contacts() + self._self_contacts(self._fixed_pairs, None, False)

    @staticmethod
    def _set(obj: Any, T: np.ndarray) -> None:
        obj.setRotation(T[:3, :3])
        obj.setTranslation(T[:3, 3])

    def _place(self, q: np.ndarray) -> np.ndarray:
        W = self.scene.shape_poses(q, self.stance)
        for n, obj, turn in self._moving_place:
            T = W[n]
            if turn:
                obj.setRotation(T[:3, :3])
            obj.setTranslation(T[:3, 3])
        self._manager.update()
        self._W = W
        self._robot_key = None
        return W

    # ---- narrow phase ------------------------------------------------------------------
    def _robot_index(self, o1: Any) -> int:
        """Shape index of a robot object handed to the callback (by its translation)."""
        if self._robot_key is None:
            assert self._W is not None
            keys: dict[bytes, int] = {}
            for n in self._moving:
                key = self._W[n, :3, 3].tobytes()
                keys[key] = -1 if key in keys else n
            self._robot_key = keys
        return self._robot_key.get(o1.getTranslation().tobytes(), -1)

    def _pair(self, o1: Any, o2: Any, _data: Any) -> bool:
        """Broad-phase pair (robot object, static object); True stops the traversal.

        Most pairs are apart, so the cheap test comes first and objects are identified
        (by their exact translation) only when they touch.
        """
        sc = self.scene
        if self._collect is None:
            if not fcl.collide(o1, o2, sc._plain, self._scratch):
                return False
            si = sc._static_key.get(o2.getTranslation().tobytes(), -1)
            if si >= 0 and si not in self._rule_static:
                self._hit = True
                return True
            res = None
        else:
            res = fcl.CollisionResult()
            if not fcl.collide(o1, o2, sc._request, res):
                return False
            si = sc._static_key.get(o2.getTranslation().tobytes(), -1)
        ri = self._robot_index(o1) if si >= 0 else -1
        if ri < 0:  # shared pose key: identify by the contact's geometries
            if res is None:
                res = fcl.CollisionResult()
                fcl.collide(o1, o2, sc._request, res)
            c = res.contacts[0]
            ri = self._geom_shape.get(id(c.o1), -1)
            si = sc._static_id[id(c.o2)] if ri >= 0 else sc._static_id[id(c.o1)]
            if ri < 0:
                ri = self._geom_shape[id(c.o2)]
        return self._judge(ri, si, res)

    def _judge(self, ri: int, si: int, res: Any) -> bool:
        """Apply the allowed-contact rule to a colliding (shape, static) pair; ``res`` has its contact."""
        rule = self._rules.get((ri, si))
        if rule is _SKIP:
            return False
        sc = self.scene
        if self._collect is None:
            if rule is not None and not fcl.collide(self._objs[ri], rule, sc._plain, self._scratch):
                return False
            self._hit = True
            return True
        depth = float(res.contacts[0].penetration_depth) if res is not None and res.contacts else 0.0
        if rule is not None:
            far = fcl.CollisionResult()
            if not fcl.collide(self._objs[ri], rule, sc._request, far):
                return False
            depth = float(far.contacts[0].penetration_depth) if far.contacts else depth
        info = sc._info[si]
        shape = sc.shapes[ri]
        self._collect.append(Contact(shape.link, shape.name, info.kind, info.label,
                                     info.index if info.kind == "strut" else None, info.nodes,
                                     info.obstacle, depth))
        return False

    def _fixed_static_contacts(self) -> list[Contact]:
        sc = self.scene
        self._collect = []
        try:
            for n in sorted(self._fixed):
                obj = self._objs[n]
                for si, st in enumerate(sc._static):
                    res = fcl.CollisionResult()
                    if fcl.collide(obj, st, sc._request, res):
                        self._judge(n, si, res)
            return self._collect
        finally:
            self._collect = None

    def _self_contacts(self, pairs: np.ndarray, reach: np.ndarray | None, first: bool) -> list[Contact]:
        if not len(pairs):
            return []
        if reach is not None:
            assert self._W is not None
            c = self._W[:, :3, 3]
            d = c[pairs[:, 0]] - c[pairs[:, 1]]
            pairs = pairs[np.einsum("ij,ij->i", d, d) <= reach]
        out: list[Contact] = []
        sc = self.scene
        for a, b in pairs.tolist():
            if first:
                if fcl.collide(self._objs[a], self._objs[b], sc._plain, self._scratch):
                    return [Contact(sc.shapes[a].link, sc.shapes[a].name, "self", sc.shapes[b].link)]
                continue
            res = fcl.CollisionResult()
            if fcl.collide(self._objs[a], self._objs[b], sc._request, res):
                depth = float(res.contacts[0].penetration_depth) if res.contacts else 0.0
                out.append(Contact(sc.shapes[a].link, sc.shapes[a].name, "self", sc.shapes[b].link, depth=depth))
        return out

    # ---- queries -------------------------------------------------------------------------
    def is_valid(self, q: np.ndarray) -> bool:
        """True if ``q`` is collision-free."""
        self.checks += 1
        if self._fixed_contacts:
            return False
        self._place(q)
        if self._self_contacts(self._pairs, self._reach, True):
            return False
        self._hit = False
        self._manager.collide(self.scene.static_manager, None, self._pair)
        return not self._hit

    def is_motion_valid(self, q1: np.ndarray, q2: np.ndarray, resolution: float | None = None) -> bool:
        """True if every sample of q1 -> q2 (both ends included, max joint step ``resolution``) is valid.

        Samples are visited coarse to fine (bisection order) so a blocked segment fails early.
        """
        q1 = np.asarray(q1, dtype=float)
        q2 = np.asarray(q2, dtype=float)
        step = self.resolution if resolution is None else float(resolution)
        n = max(1, int(np.ceil(np.abs(q2 - q1).max() / step)))
        for t in _bisection_order(n):
            if not self.is_valid(q1 + (t / n) * (q2 - q1)):
                return False
        return True

    def report(self, q: np.ndarray) -> list[Contact]:
        """All colliding pairs at ``q``: robot vs truss and obstacles, then self-collisions."""
        self._place(q)
        self._collect = []
        try:
            self._manager.collide(self.scene.static_manager, None, self._pair)
            found = self._collect
        finally:
            self._collect = None
        fixed = [c for c in self._fixed_contacts if c.kind != "self"]
        return fixed + found + [c for c in self._fixed_contacts if c.kind == "self"] + \
            self._self_contacts(self._pairs, None, False)


def _bisection_order(n: int) -> Sequence[int]:
    """0..n with the ends first, then midpoints of ever finer halvings."""
    order = [n, 0]
    seen = {0, n}
    step = n
    while step > 1:
        half = step // 2 if step % 2 == 0 else (step + 1) // 2
        for start in range(0, n, step):
            m = start + half
            if m < n and m not in seen:
                seen.add(m)
                order.append(m)
        step = half
    if len(order) < n + 1:
        order.extend(i for i in range(n + 1) if i not in seen)
    return order
