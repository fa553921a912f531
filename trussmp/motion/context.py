"""Local context of a step, so that what is learnt about one step applies to its twins.

Whether the robot can step from a holding node to a target node depends on the
geometry around the two nodes, not on their ids. A step's *context key* is a hash
of the displacement from the holding node to the target (rounded to ``decimals``
digits of a metre) and of the two nodes' *neighbourhood signatures*: the struts,
ball heads and blocked nodes within ``radius`` of each node, as positions relative
to that node (rounded, sorted). Only translations are factored out (exact and
cheap); rotated or mirrored twins get different keys. A node with an obstacle
within ``radius`` gets a signature of its own, so obstacle scenes never share.

A step's coarser *class key* (:func:`step_class_keys`) keeps only what decides most
failures: the displacement and the struts at the two nodes themselves (as vectors from
each node), made invariant under the 48 axis permutations and sign flips (the cube's
symmetries: the point group of cubic and octet lattices), so that a step that fails at
one boundary node of a lattice removes its rotated and mirrored twins at every other.

:class:`StepMemory` holds what one planning run learns: step contexts that failed
(every step of the graph sharing one is dropped before the next route is planned)
and swings that succeeded (replayed on a twin after re-validation in the actual
scene, so a wrong key can cost time but never give a colliding plan).
"""

from __future__ import annotations

import hashlib
import itertools
import math
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.spatial import cKDTree

from ..steps import StepGraph
from ..truss import Truss

if TYPE_CHECKING:
    from ..robot import Robot

#: neighbourhood radius beyond the step graph's reach (m): the robot's links have a width
DEFAULT_RADIUS_MARGIN = 0.25


def _digest(*parts: bytes) -> int:
    h = hashlib.blake2b(digest_size=8)
    for p in parts:
        h.update(len(p).to_bytes(8, "little"))
        h.update(p)
    return int.from_bytes(h.digest(), "little", signed=True)


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from point ``p`` to each segment ``a[i]``-``b[i]``."""
    ab = b - a
    denom = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-18)
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / denom, 0.0, 1.0)
    return np.linalg.norm(a + t[:, None] * ab - p, axis=1)


def _point_code(p: np.ndarray) -> np.ndarray:
    """One int64 per integer point (coordinates within +-2**19): orders points lexicographically."""
    q = p.astype(np.int64) + (1 << 19)
    return (q[:, 0] << 40) | (q[:, 1] << 20) | q[:, 2]


def node_signatures(truss: Truss, radius: float, decimals: int = 3) -> np.ndarray:
    """(n,) int64 hash per node of the struts, ball heads and blocked nodes within ``radius``."""
    xyz = truss.xyz
    n = len(xyz)
    scale = 10.0**decimals
    struts = truss.strut_indices
    a, b = xyz[struts[:, 0]], xyz[struts[:, 1]]
    mids = (a + b) / 2
    half = float(np.max(np.linalg.norm(b - a, axis=1)) / 2) if len(struts) else 0.0
    node_tree = cKDTree(xyz)
    strut_tree = cKDTree(mids) if len(struts) else None
    blocked = truss.blocked_mask
    near_obstacle = np.zeros(n, dtype=bool)
    for ob in truss.obstacles:
        lo, hi = ob.aabb()
        gap = np.maximum(np.maximum(np.asarray(lo) - xyz, xyz - np.asarray(hi)), 0.0)
        near_obstacle |= np.linalg.norm(gap, axis=1) <= radius
    head = np.array([truss.node_radius, truss.strut_radius, radius], dtype=float).tobytes()
    out = np.empty(n, dtype=np.int64)
    for i in range(n):
        p = xyz[i]
        if near_obstacle[i]:  # unique: obstacle shapes are not compared
            out[i] = _digest(head, b"obstacle", np.int64(i).tobytes())
            continue
        nb = np.array(sorted(node_tree.query_ball_point(p, radius)), dtype=np.int64)
        rel_nodes = np.rint((xyz[nb] - p) * scale).astype(np.int64)
        flags = blocked[nb].astype(np.int64)[:, None]
        nodes_part = np.hstack([rel_nodes, flags])
        nodes_part = nodes_part[np.lexsort(nodes_part.T[::-1])]
        if strut_tree is not None:
            cand = np.array(sorted(strut_tree.query_ball_point(p, radius + half)), dtype=np.int64)
            if len(cand):
                cand = cand[_segment_distance(p, a[cand], b[cand]) <= radius]
            ea = np.rint((a[cand] - p) * scale).astype(np.int64)
            eb = np.rint((b[cand] - p) * scale).astype(np.int64)
            # each strut as (smaller endpoint, larger endpoint) by a scalar code of the endpoint
            ca, cb = _point_code(ea), _point_code(eb)
            first = ca <= cb
            lo_e = np.where(first[:, None], ea, eb)
            hi_e = np.where(first[:, None], eb, ea)
            st = np.hstack([lo_e, hi_e]).reshape(-1, 6)
            st = st[np.lexsort(st.T[::-1])] if len(st) else st
        else:
            st = np.zeros((0, 6), dtype=np.int64)
        out[i] = _digest(head, nodes_part.tobytes(), st.tobytes())
    return out


def step_key(sig: np.ndarray, xyz: np.ndarray, i: np.ndarray, j: np.ndarray, decimals: int = 3) -> np.ndarray:
    """Context keys of the directed steps ``i[k] -> j[k]`` (node indices), vectorised."""
    i = np.asarray(i, dtype=np.int64).reshape(-1)
    j = np.asarray(j, dtype=np.int64).reshape(-1)
    d = np.rint((xyz[j] - xyz[i]) * 10.0**decimals).astype(np.int64)
    # a fixed odd-multiplier mix of the five integers: exact equality of the tuple <=> equal key
    # (up to 64-bit collisions, which only cost a wasted re-validation or an over-eager removal)
    cols = [d[:, 0], d[:, 1], d[:, 2], sig[i], sig[j]]
    h = np.full(len(i), np.int64(0x243F6A8885A308D3 & 0x7FFFFFFFFFFFFFFF), dtype=np.int64)
    with np.errstate(over="ignore"):
        for c in cols:
            h = (h ^ c.astype(np.int64)) * np.int64(0x100000001B3)
            h ^= h >> np.int64(29)
    return h


def cube_symmetries() -> np.ndarray:
    """The 48 signed permutation matrices (integer, (48, 3, 3)): the cube's point group."""
    out = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1, -1), repeat=3):
            m = np.zeros((3, 3), dtype=np.int64)
            for r, (c, sgn) in enumerate(zip(perm, signs)):
                m[r, c] = sgn
            out.append(m)
    return np.array(out)


def _mix(v: np.ndarray) -> np.ndarray:
    """One well-spread int64 per row of an int64 array (..., 3)."""
    h = np.full(v.shape[:-1], np.int64(0x2545F4914F6CDD1D), dtype=np.int64)
    with np.errstate(over="ignore"):
        for c in range(v.shape[-1]):
            h = (h ^ v[..., c]) * np.int64(0x100000001B3)
            h ^= h >> np.int64(31)
            h = h * np.int64(0x5851F42D4C957F2D)
            h ^= h >> np.int64(29)
    return h


def node_patterns(truss: Truss, decimals: int = 3) -> np.ndarray:
    """(48, n) int64: per cube symmetry g and node, an order-free hash of the node's struts
    (vectors to their far ends, rounded to ``decimals`` digits of a metre) after applying g.
    A node with an obstacle within 1 m gets a value of its own."""
    xyz = truss.xyz
    n = len(xyz)
    G = cube_symmetries()
    out = np.zeros((len(G), n), dtype=np.int64)
    s = truss.strut_indices
    if len(s):
        ends = np.concatenate([s[:, 0], s[:, 1]])
        vec = np.concatenate([xyz[s[:, 1]] - xyz[s[:, 0]], xyz[s[:, 0]] - xyz[s[:, 1]]])
        v = np.rint(vec * 10.0**decimals).astype(np.int64)
        hv = _mix(np.einsum("gij,rj->gri", G, v))  # (48, 2S)
        with np.errstate(over="ignore"):
            for g in range(len(G)):
                np.add.at(out[g], ends, hv[g])  # a sum is order-free (a multiset hash)
    for ob in truss.obstacles:
        lo, hi = ob.aabb()
        gap = np.maximum(np.maximum(np.asarray(lo) - xyz, xyz - np.asarray(hi)), 0.0)
        near = np.nonzero(np.linalg.norm(gap, axis=1) <= 1.0)[0]
        out[:, near] = [_digest(b"obstacle", np.int64(i).tobytes()) for i in near]
    return out


def step_class_keys(truss: Truss, i: np.ndarray, j: np.ndarray, decimals: int = 3,
                    patterns: np.ndarray | None = None) -> np.ndarray:
    """Class keys of the directed steps ``i[k] -> j[k]`` (node indices): the displacement and the
    struts at both nodes, minimised over the cube's symmetries (equal for rotated or mirrored twins)."""
    i = np.asarray(i, dtype=np.int64).reshape(-1)
    j = np.asarray(j, dtype=np.int64).reshape(-1)
    pat = node_patterns(truss, decimals) if patterns is None else patterns
    G = cube_symmetries()
    d = np.rint((truss.xyz[j] - truss.xyz[i]) * 10.0**decimals).astype(np.int64)
    hd = _mix(np.einsum("gij,kj->gki", G, d))  # (48, k)
    parts = np.stack([hd, pat[:, i], pat[:, j]], axis=-1)  # (48, k, 3)
    return _mix(parts).min(axis=0)


@dataclass
class StepMemory:
    """What a planning run learns about steps, keyed by local context.

    ``graph`` is the full step graph; keys of all its steps (both directions) are
    computed once, lazily. ``failed`` holds failed contexts; ``swings`` successful
    swings by (context, state) key -> up to a few recorded joint paths and landings,
    replayed on twins only after re-validation in the actual scene. A memory belongs to
    one truss, scene and set of refinement options (one :func:`plan_motion` call).
    """

    graph: StepGraph
    radius: float | None = None
    decimals: int = 3
    failed: set[int] = field(default_factory=set)
    swings: dict[tuple, list[tuple]] = field(default_factory=dict)
    #: the scene the swings were validated in; ``exact`` (swings by node ids and exact state)
    #: is reused without re-validation only in that scene
    scene: object | None = None
    exact: dict[tuple, tuple] = field(default_factory=dict)
    #: the stance checkers of the most recent exact swings (their collision objects are the bulk of
    #: a memory: kept for at most ``keep_checkers`` swings, rebuilt when an older one is replayed)
    checkers: OrderedDict[tuple, Any] = field(default_factory=OrderedDict)
    keep_checkers: int = 64
    #: failure classes (coarse keys, :func:`step_class_keys`) learnt; the default way failures generalise
    failed_classes: set[int] = field(default_factory=set)
    class_order: list[int] = field(default_factory=list)
    #: learn failures by class key (True) or by the exact context key (False)
    coarse: bool = True
    #: grip IK queries that found no solution, by the holder-relative geometry (see ``refine``)
    ik_failed: set[tuple] = field(default_factory=set)
    #: steps (holding, target node ids) where a swing failed with every OMPL attempt (see ``refine``)
    swing_exhausted: set[tuple[int, int]] = field(default_factory=set)
    hits: int = 0
    misses: int = 0
    rejected: int = 0
    _sig: np.ndarray | None = None
    _keys: tuple[np.ndarray, np.ndarray] | None = None
    _class_keys: tuple[np.ndarray, np.ndarray] | None = None
    _patterns: np.ndarray | None = None

    def remember(self, ident: tuple, record: tuple, checker: Any) -> None:
        """An exact swing (path, method, approach, docked q) and the checker it was validated with."""
        self.exact[ident] = record
        self.checkers[ident] = checker
        self.checkers.move_to_end(ident)
        while len(self.checkers) > self.keep_checkers:
            self.checkers.popitem(last=False)

    def recall(self, ident: tuple) -> tuple[tuple, Any] | None:
        """The exact swing remembered for ``ident`` and its checker if still kept (else None)."""
        rec = self.exact.get(ident)
        if rec is None:
            return None
        chk = self.checkers.get(ident)
        if chk is not None:
            self.checkers.move_to_end(ident)
        return rec, chk

    @property
    def patterns(self) -> np.ndarray:
        if self._patterns is None:
            self._patterns = node_patterns(self.graph.truss, self.decimals)
        return self._patterns

    @property
    def signatures(self) -> np.ndarray:
        if self._sig is None:
            r = self.radius if self.radius is not None else self.graph.reach_max + DEFAULT_RADIUS_MARGIN
            self._sig = node_signatures(self.graph.truss, r, self.decimals)
        return self._sig

    def key(self, holding: int, target: int) -> int:
        """Context key of the directed step between two node ids."""
        t = self.graph.truss
        return int(step_key(self.signatures, t.xyz, np.array([t.index(holding)]), np.array([t.index(target)]),
                            self.decimals)[0])

    @property
    def edge_keys(self) -> tuple[np.ndarray, np.ndarray]:
        """Keys of every step of the graph, forwards (edges[:,0] -> edges[:,1]) and backwards."""
        if self._keys is None:
            e = self.graph.edges
            xyz = self.graph.truss.xyz
            self._keys = (step_key(self.signatures, xyz, e[:, 0], e[:, 1], self.decimals),
                          step_key(self.signatures, xyz, e[:, 1], e[:, 0], self.decimals))
        return self._keys

    @property
    def class_keys(self) -> tuple[np.ndarray, np.ndarray]:
        """Class keys of every step of the graph, forwards and backwards."""
        if self._class_keys is None:
            e = self.graph.edges
            t, pat = self.graph.truss, self.patterns
            self._class_keys = (step_class_keys(t, e[:, 0], e[:, 1], self.decimals, pat),
                                step_class_keys(t, e[:, 1], e[:, 0], self.decimals, pat))
        return self._class_keys

    def class_key(self, holding: int, target: int) -> int:
        """Class key of the directed step between two node ids."""
        t = self.graph.truss
        return int(step_class_keys(t, np.array([t.index(holding)]), np.array([t.index(target)]), self.decimals,
                                   self.patterns)[0])

    def learn_failure(self, holding: int, target: int, by_class: bool | None = None) -> int:
        """Record the context of a failed step (its class key if ``by_class``, default ``coarse``);
        return that key."""
        if self.coarse if by_class is None else by_class:
            k = self.class_key(holding, target)
            self.learn_class(k)
            return k
        k = self.key(holding, target)
        self.failed.add(k)
        return k

    def learn_class(self, key: int) -> None:
        if key not in self.failed_classes:
            self.failed_classes.add(key)
            self.class_order.append(key)

    def forget_last_class(self) -> bool:
        """Stop removing the twins of the class learnt last (e.g. when no route avoids them all)."""
        if not self.class_order:
            return False
        self.failed_classes.discard(self.class_order.pop())
        return True

    def failed_pairs(self) -> list[tuple[int, int]]:
        """Node-id pairs of every step of the graph whose context or class (either direction) failed."""
        if not self.failed and not self.failed_classes:
            return []
        mask = np.zeros(len(self.graph.edges), dtype=bool)
        for learnt, keys in ((self.failed, self.edge_keys if self.failed else None),
                             (self.failed_classes, self.class_keys if self.failed_classes else None)):
            if keys is None:
                continue
            bad = np.array(sorted(learnt), dtype=np.int64)
            mask |= np.isin(keys[0], bad) | np.isin(keys[1], bad)
        ids = self.graph.truss.node_ids[self.graph.edges[mask]]
        return [(int(a), int(b)) for a, b in ids]


def round_bytes(v: np.ndarray | None, decimals: int) -> bytes:
    """Bytes of ``v`` rounded to ``decimals`` (b"" for None): equal for equal rounded values."""
    # + 0.0 turns -0.0 into 0.0, so that equal values give equal bytes
    return b"" if v is None else (np.round(np.asarray(v, dtype=float), decimals) + 0.0).tobytes()


def holder_spins(robot: Robot, holder: str) -> bool:
    """True if a full-turn twist next to the holding gripper spins the whole chain about its approach."""
    m = robot.free_twist_joints("B" if holder == "A" else "A")
    return bool(m.any() and np.all((robot.upper - robot.lower)[m] >= 2 * math.pi - 1e-9))


def grip_query_key(holder: str, base: np.ndarray, target: np.ndarray, approach: np.ndarray, restarts: int,
                   spins: bool) -> tuple:
    """A grip IK query in the holding gripper's frame (0.1 mm, 1e-4), turned about its approach so
    that the target lies on +x when the holder's twist ``spins`` the chain freely about it: equal for
    the same query at a twin of the step (a failed query need not be solved again)."""
    R = base[:3, :3]
    p = R.T @ (np.asarray(target, float) - base[:3, 3])
    a = R.T @ np.asarray(approach, float)
    if spins:
        ref = p if math.hypot(p[0], p[1]) > 1e-6 else a
        phi = math.atan2(ref[1], ref[0])
        c, s = math.cos(-phi), math.sin(-phi)
        rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        p, a = rz @ p, rz @ a
    return (holder, restarts, (np.round(p, 4) + 0.0).tobytes(), (np.round(a, 4) + 0.0).tobytes())
