"""Local context of a step, so that what is learnt about one step applies to its twins.

Whether the robot can step from a holding node to a target node depends on the
geometry around the two nodes, not on their ids. A step's *context key* is a hash
of the displacement from the holding node to the target (rounded to ``decimals``
digits of a metre) and of the two nodes' *neighbourhood signatures*: the struts,
ball heads and blocked nodes within ``radius`` of each node, as positions relative
to that node (rounded, sorted). Only translations are factored out (exact and
cheap); rotated or mirrored twins get different keys. A node with an obstacle
within ``radius`` gets a signature of its own, so obstacle scenes never share.

:class:`StepMemory` holds what one planning run learns: step contexts that failed
(every step of the graph sharing one is dropped before the next route is planned)
and swings that succeeded (replayed on a twin after re-validation in the actual
scene, so a wrong key can cost time but never give a colliding plan).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from ..steps import StepGraph
from ..truss import Truss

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
    hits: int = 0
    misses: int = 0
    rejected: int = 0
    _sig: np.ndarray | None = None
    _keys: tuple[np.ndarray, np.ndarray] | None = None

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

    def learn_failure(self, holding: int, target: int) -> int:
        """Record the context of a failed step; return its key."""
        k = self.key(holding, target)
        self.failed.add(k)
        return k

    def failed_pairs(self) -> list[tuple[int, int]]:
        """Node-id pairs of every step of the graph whose context (either direction) failed."""
        if not self.failed:
            return []
        fw, bw = self.edge_keys
        bad = np.array(sorted(self.failed), dtype=np.int64)
        mask = np.isin(fw, bad) | np.isin(bw, bad)
        ids = self.graph.truss.node_ids[self.graph.edges[mask]]
        return [(int(a), int(b)) for a, b in ids]
