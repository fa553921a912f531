"""One C++ call per configuration: Pinocchio kinematics, coal broad and narrow phase.

For a robot with a Pinocchio model (a serial chain of revolute joints, shapes on link
frames), every stance gets a Pinocchio model rooted at the holding dock (the robot's
own model when gripper A holds, the same chain reversed when gripper B holds) and a
``GeometryModel`` of the robot's bodies (each shape on its link frame, padded by
``margin + BROAD_SLACK``) and of the stance's candidate static rows, placed in the dock
frame, with one collision pair per (body, static) the contact rules leave (a gripper's
allowed strut is cut to its part past the end zones, as in
:mod:`~trussmp.collision.prefilter`) and per self pair. ``first_hit(q)`` runs forward
kinematics, placement, the broad phase and coal's narrow phase in one call
(``pinocchio.computeCollisions`` with a tree broad-phase manager) and names the pair it
stopped at. The padding makes it conservative: a clear answer is final, a hit is
confirmed pair-exactly by the FCL path of :class:`~trussmp.collision.checker.StanceChecker`.

The robot's bodies are a list of (shape index, parent joint, placement in that joint);
:func:`robot_bodies` reads it from the robot, so extra bodies on a link frame only add
rows to that list.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from ..robot.shapes import LinkShape
from .prefilter import _robot_geometry, _static_object
from .rules import SKIP, ContactRules, Stance
from .table import BROAD_SLACK, StaticTable


@dataclass(frozen=True)
class Body:
    """Robot shape ``shape`` carried by joint ``joint`` of the robot's model at ``placement`` (4x4)."""

    shape: int
    joint: int
    placement: np.ndarray


def robot_bodies(robot: Any, shapes: list[LinkShape], apply_offset: bool) -> list[Body] | None:
    """The robot's collision shapes as bodies of its Pinocchio model; None if it has no such model.

    Shape ``i`` rides on the frame named ``robot.cell_names[i]`` (its link frame), at the
    shape's ``offset`` in that frame unless the robot's placements already include it.
    """
    model = getattr(robot, "model", None)
    names = getattr(robot, "cell_names", None)
    if not isinstance(model, pin.Model) or names is None or len(names) != len(shapes):
        return None
    out = []
    for i, name in enumerate(names):
        f = model.frames[model.getFrameId(name, pin.BODY)]
        M = f.placement.homogeneous
        if apply_offset:
            M = M @ np.asarray(shapes[i].offset, dtype=float)
        out.append(Body(i, int(f.parentJoint), M))
    return out


def _revolute_axis(jm: Any) -> np.ndarray | None:
    name = jm.shortname()
    if name in ("JointModelRX", "JointModelRY", "JointModelRZ"):
        a = np.zeros(3)
        a["XYZ".index(name[-1])] = 1.0
        return a
    if name == "JointModelRevoluteUnaligned":
        return np.asarray(jm.axis, dtype=float)
    return None


class Chain:
    """The robot's model rooted at one dock: ``model``, ``q`` order and where each joint's frame went."""

    def __init__(self, model: Any, perm: np.ndarray | None, frame_of: dict[int, tuple[int, np.ndarray]]) -> None:
        self.model = model
        self.data = model.createData()
        self.perm = perm
        #: original joint -> (joint of this model, placement of the original joint frame in it)
        self.frame_of = frame_of

    @staticmethod
    def root_placement(base_pose: np.ndarray) -> np.ndarray:
        """Placement taking world coordinates into this model's root (the holding dock) frame."""
        R = base_pose[:3, :3]
        M = np.eye(4)
        M[:3, :3] = R.T
        M[:3, 3] = -R.T @ base_pose[:3, 3]
        return M


def chain_from(model: Any, stance: str) -> Chain | None:
    """The chain rooted at dock A (the model itself) or dock B (reversed); None if not a serial revolute chain."""
    nj = int(model.njoints)
    axes = [None] + [_revolute_axis(model.joints[j]) for j in range(1, nj)]
    if any(a is None for a in axes[1:]) or any(int(model.parents[j]) != j - 1 for j in range(1, nj)):
        return None
    if any(int(model.nqs[j]) != 1 for j in range(1, nj)):
        return None
    if stance == "A":
        return Chain(model, None, {j: (j, np.eye(4)) for j in range(nj)})
    fb = model.frames[model.getFrameId("dock_b", pin.BODY)]
    if int(fb.parentJoint) != nj - 1:
        return None
    n = nj - 1
    F = fb.placement
    rev = pin.Model()
    parent = 0
    iq = []
    for k in range(1, n + 1):
        j = n + 1 - k  # original joint
        place = F.inverse() if k == 1 else model.jointPlacements[j + 1].inverse()
        axis = -np.asarray(axes[j], dtype=float)
        parent = rev.addJoint(parent, pin.JointModelRevoluteUnaligned(*axis.tolist()), place, f"r{j}")
        rev.appendBodyToJoint(parent, pin.Inertia.Zero(), pin.SE3.Identity())
        iq.append(int(model.idx_qs[j]))
    # original joint i's frame T_i = (frame of reversed joint n - i) @ M_{i+1}^-1, T_n = root @ F^-1
    frame_of: dict[int, tuple[int, np.ndarray]] = {n: (0, F.inverse().homogeneous)}
    for i in range(n):
        frame_of[i] = (n - i, model.jointPlacements[i + 1].inverse().homogeneous)
    return Chain(rev, np.array(iq, dtype=np.intp), frame_of)


#: overlap (m) of two padded shapes beyond which their collision needs no exact confirmation
#: (far above the padding, 2 x BROAD_SLACK, and the solvers' tolerances)
DEEP_HIT = 1e-3

#: static objects up to which checking every AABB pair (naive broad phase) beats a tree
NAIVE_MAX = 128


def _manager(n_static: int) -> Any:
    """Pinocchio's per-joint broad-phase manager type for ``n_static`` static objects."""
    if n_static <= NAIVE_MAX:
        return pin.TreeBroadPhaseManager_NaiveCollisionManager
    return pin.TreeBroadPhaseManager_SSaPCollisionManager


class KinematicPass:
    """``first_hit(q)``: None when no padded body touches what it may not, else the pair it found.

    A pair is ``("self", a, b)`` (shape indices) or ``("static", n, row)``.
    """

    def __init__(self, chain: Chain, bodies: list[Body], shapes: list[LinkShape], table: StaticTable,
                 rules: ContactRules, stance: Stance, candidates: np.ndarray, moving: np.ndarray,
                 self_pairs: list[tuple[int, int]], margin: float, end_zone: float) -> None:
        pad = margin + BROAD_SLACK
        self.chain = chain
        gm = pin.GeometryModel()
        gid: dict[int, int] = {}
        by_shape = {b.shape: b for b in bodies}
        used = set(moving.tolist()) | {x for p in self_pairs for x in p}
        for n in sorted(used):
            b = by_shape[n]
            joint, pre = chain.frame_of[b.joint]
            go = pin.GeometryObject(f"shape{n}", joint, pin.SE3(pre @ b.placement), _robot_geometry(shapes[n], pad))
            gid[n] = gm.addGeometryObject(go)
        root = pin.SE3(chain.root_placement(stance.base_pose))
        geoms: dict[Any, Any] = table.derived.setdefault("coal_geometry", {})
        sid: dict[tuple[int, tuple[float, float] | None], int] = {}
        labels: list[tuple[str, int, int]] = []
        idx = table.truss.strut_indices

        def static_id(row: int, part: tuple[float, float] | None) -> int:
            key = (row, part)
            got = sid.get(key)
            if got is None:
                pair = geoms.get(key)
                if pair is None:
                    obj = _static_object(table, row, part)
                    M = np.eye(4)
                    M[:3, :3] = np.asarray(obj.getRotation(), dtype=float)
                    M[:3, 3] = np.asarray(obj.getTranslation(), dtype=float)
                    pair = geoms[key] = (obj.collisionGeometry(), pin.SE3(M))
                go = pin.GeometryObject(f"row{row}", 0, root * pair[1], pair[0])
                got = sid[key] = gm.addGeometryObject(go)
            return got

        allowed_idx = {g: {table.truss.index(v, "allowed") for v in stance.allowed_nodes(g)} for g in ("A", "B")}
        ruled: dict[int, dict[int, Any]] = {}
        for (n, r), rule in rules.pairs.items():
            ruled.setdefault(n, {})[r] = rule
        pairs: list[tuple[int, int]] = []
        exact: list[bool] = []  # False: the static is an obstacle's enclosing sphere
        cand = candidates.tolist()
        full = [static_id(r, None) for r in cand]
        solid = [table.entries[r].kind != "obstacle" for r in cand]
        for n in moving.tolist():
            own = ruled.get(n)
            g = gid[n]
            if not own:  # no allowed contact: every candidate counts whole
                pairs.extend((g, i) for i in full)
                labels.extend(("static", n, r) for r in cand)
                exact.extend(solid)
                continue
            allowed = allowed_idx.get(shapes[n].gripper or "", set())
            for c, r in enumerate(cand):
                rule = own.get(r)
                if rule is SKIP:
                    continue
                if rule is None:
                    pairs.append((g, full[c]))
                else:
                    k = table.entries[r].index
                    s0, s1 = table.span[k]
                    length = s1 + s0
                    if int(idx[k, 0]) in allowed:
                        s0 = max(s0, end_zone)
                    if int(idx[k, 1]) in allowed:
                        s1 = min(s1, length - end_zone)
                    pairs.append((g, static_id(r, (float(s0), float(s1)))))
                labels.append(("static", n, r))
                exact.append(solid[c])
        for sa, sb in self_pairs:
            pairs.append((gid[sa], gid[sb]))
            labels.append(("self", sa, sb))
            exact.append(True)
        # one call for all pairs (stored in (first, second) order; adding them one by one is 30x slower)
        mask = np.zeros((len(gm.geometryObjects),) * 2, dtype=bool)
        where = {}
        for k, (i, j) in enumerate(pairs):
            mask[i, j] = True
            where[(i, j)] = k
        gm.setCollisionPairs(mask, True)
        order = [where[(cp.first, cp.second)] for cp in gm.collisionPairs]
        self.labels = [labels[k] for k in order]
        self.exact = [exact[k] for k in order]
        self.gmodel = gm
        self.gdata = pin.GeometryData(gm)
        self.manager = _manager(len(sid))(chain.model, gm, self.gdata)
        self.callback = pin.CollisionCallBackDefault(gm, self.gdata, True)
        self._model, self._data, self._perm = chain.model, chain.data, chain.perm

    def first_hit(self, q: np.ndarray) -> tuple[tuple[str, int, int], bool] | None:
        """None if ``q`` is clear of every pair (padded), else the first pair found touching and ``deep``.

        ``deep``: the pair's true shapes overlap by more than :data:`DEEP_HIT`, so the
        exact FCL check of that pair cannot say otherwise.
        """
        x = q if self._perm is None else q[self._perm]
        if not pin.computeCollisions(self._model, self._data, self.manager, self.callback, x):
            return None
        k = self.callback.collisionPairIndex
        return self.labels[k], self.exact[k] and self.gdata.collisionResults[k].distance_lower_bound < -DEEP_HIT


def coal_version() -> str:
    """coal's version string (for benchmark tables)."""
    return str(getattr(coal, "__version__", "?"))
