"""The step graph: which ball heads the robot can step between.

A step is a node pair with ``reach_min <= distance <= reach_max`` whose nodes are
both usable (not blocked, ball head clear of obstacles) and whose straight segment
keeps ``clearance`` from every obstacle. Steps are *not* the struts: the robot grips
ball heads and may step to any node within reach. Built with a KD-tree
(``scipy.spatial.cKDTree.query_pairs``) into CSR arrays, so 10^6 nodes fit.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .errors import QueryError
from .truss import Truss

log = logging.getLogger(__name__)

#: the seed truss's step lengths are 0.705 to 1.405 m
DEFAULT_REACH = (0.0, 1.41)


def check_reach(reach_min: float, reach_max: float) -> tuple[float, float]:
    for name, v in (("reach_min", reach_min), ("reach_max", reach_max)):
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating)) or not np.isfinite(v):
            raise QueryError(f"{name}: expected a finite number of metres, got {v!r}")
    if reach_max <= 0:
        raise QueryError(f"reach_max: must be positive, got {reach_max!r} m")
    if reach_min < 0:
        raise QueryError(f"reach_min: must be >= 0, got {reach_min!r} m")
    if reach_min > reach_max:
        raise QueryError(f"reach_min ({reach_min!r} m) is greater than reach_max ({reach_max!r} m)")
    return float(reach_min), float(reach_max)


def _segment_hits(obstacle, p0: np.ndarray, p1: np.ndarray, radius: float) -> np.ndarray:
    """Mask of segments p0[k]-p1[k] whose radius-``radius`` capsule touches ``obstacle`` (FCL, exact)."""
    import fcl

    from .geometry import rot_z_to

    lo, hi = obstacle.aabb()
    slo = np.minimum(p0, p1) - radius
    shi = np.maximum(p0, p1) + radius
    cand = np.flatnonzero(np.all((slo <= hi) & (shi >= lo), axis=1))
    hits = np.zeros(len(p0), dtype=bool)
    if len(cand) == 0:
        return hits
    obj = obstacle.fcl_object()
    req = fcl.CollisionRequest()
    for k in cand:
        d = p1[k] - p0[k]
        length = float(np.linalg.norm(d))
        cap = fcl.CollisionObject(fcl.Capsule(radius, length), fcl.Transform(rot_z_to(d), (p0[k] + p1[k]) / 2))
        hits[k] = fcl.collide(cap, obj, req, fcl.CollisionResult()) > 0
    return hits


def _ball_hits(obstacle, centres: np.ndarray, radius: float) -> np.ndarray:
    """Mask of balls of ``radius`` at ``centres`` that touch or lie inside ``obstacle``."""
    import fcl

    lo, hi = obstacle.aabb()
    cand = np.flatnonzero(np.all((centres - radius <= hi) & (centres + radius >= lo), axis=1))
    hits = np.zeros(len(centres), dtype=bool)
    if len(cand) == 0:
        return hits
    hits[cand] = obstacle.contains(centres[cand])
    obj = obstacle.fcl_object()
    req = fcl.CollisionRequest()
    for k in cand[~hits[cand]]:
        ball = fcl.CollisionObject(fcl.Sphere(radius), fcl.Transform(centres[k]))
        hits[k] = fcl.collide(ball, obj, req, fcl.CollisionResult()) > 0
    return hits


@dataclass(eq=False)
class StepGraph:
    """Undirected steps in CSR form over the truss's node indices.

    ``edges`` (E, 2) index pairs with ``lengths`` (E,); ``indptr``/``indices``/``weights``
    the symmetric CSR adjacency (2E entries); ``edge_of`` maps each CSR entry back to
    its undirected edge.
    """

    truss: Truss
    reach_min: float
    reach_max: float
    clearance: float
    usable: np.ndarray
    edges: np.ndarray
    lengths: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray
    weights: np.ndarray
    edge_of: np.ndarray
    removed_steps: frozenset[tuple[int, int]] = frozenset()

    @property
    def n_nodes(self) -> int:
        return self.truss.n_nodes

    @property
    def n_steps(self) -> int:
        return len(self.edges)

    @property
    def xyz(self) -> np.ndarray:
        return self.truss.xyz

    def degree(self, i: int) -> int:
        return int(self.indptr[i + 1] - self.indptr[i])

    def neighbors(self, i: int) -> np.ndarray:
        return self.indices[self.indptr[i] : self.indptr[i + 1]]

    def has_step(self, i: int, j: int) -> bool:
        return bool(np.any(self.neighbors(i) == j))

    def step_pairs_ids(self) -> np.ndarray:
        """(E, 2) steps as node ids (smaller index first)."""
        return self.truss.node_ids[self.edges]

    @cached_property
    def csr(self) -> csr_matrix:
        """The adjacency as a scipy CSR matrix of step lengths, sharing this graph's arrays (no copy)."""
        n = self.n_nodes
        return csr_matrix((self.weights, self.indices, self.indptr), shape=(n, n), copy=False)

    @cached_property
    def components(self) -> np.ndarray:
        """Connected-component label per node (scipy, C speed), numbered in order of each component's lowest node.

        The adjacency is symmetric, so its strong components are the connected ones; that
        form needs no transposed copy of the CSR arrays.
        """
        n, labels = connected_components(self.csr, directed=True, connection="strong")
        first = np.full(n, len(labels), dtype=np.int64)
        np.minimum.at(first, labels, np.arange(len(labels)))
        rank = np.empty(n, dtype=labels.dtype)
        rank[np.argsort(first, kind="stable")] = np.arange(n, dtype=labels.dtype)
        return rank[labels]

    def connected(self, i: int, j: int) -> bool:
        return bool(self.components[i] == self.components[j])

    @cached_property
    def adjacency_lists(self) -> tuple[list[int], list[int], list[float]]:
        """CSR as Python lists, built on first use (the colony planners' inner loops index these)."""
        return self.indptr.tolist(), self.indices.tolist(), self.weights.tolist()

    @cached_property
    def xyz_flat(self) -> list[float]:
        """Node coordinates as one flat Python list (x0, y0, z0, x1, ...), built on first use."""
        return self.xyz.ravel().tolist()

    @cached_property
    def directions(self) -> np.ndarray:
        """Unit vector of every CSR entry (from its row node to its column node)."""
        rows = np.repeat(np.arange(self.n_nodes), np.diff(self.indptr))
        d = self.xyz[self.indices] - self.xyz[rows]
        return d / self.weights[:, None]

    def without_steps(self, pairs) -> StepGraph:
        """A copy with the given steps (node-id pairs) removed, e.g. found infeasible for the robot."""
        drop = {tuple(sorted((int(a), int(b)))) for a, b in pairs}
        if not drop:
            return self
        # edges are index pairs (smaller first): one int64 code per pair, matched in one pass
        idx = np.sort(self.truss.indices(np.array(sorted(drop), dtype=np.int64).ravel()).reshape(-1, 2), axis=1)
        n = self.n_nodes
        keep = ~np.isin(self.edges[:, 0] * n + self.edges[:, 1], idx[:, 0] * n + idx[:, 1])
        return _from_edges(self.truss, self.reach_min, self.reach_max, self.clearance, self.usable,
                           self.edges[keep], self.lengths[keep], self.removed_steps | frozenset(drop))

    def info(self) -> dict:
        return {"steps": self.n_steps, "usable_nodes": int(self.usable.sum()),
                "reach_m": [self.reach_min, self.reach_max],
                "mean_degree": float(2 * self.n_steps / max(1, self.n_nodes))}


def _from_edges(truss, reach_min, reach_max, clearance, usable, edges, lengths, removed=frozenset()) -> StepGraph:
    """Symmetric CSR of undirected ``edges`` (index pairs, smaller first), columns sorted within each row.

    One counting sort in C (scipy's COO -> CSR, which also sorts each row's columns):
    no Python-level work per edge and no global sort.
    """
    n = truss.n_nodes
    e = len(edges)
    idx_dtype = np.int32 if 2 * e < 2**31 and n < 2**31 else np.int64
    a = edges[:, 0].astype(idx_dtype)
    b = edges[:, 1].astype(idx_dtype)
    eid = np.arange(e, dtype=idx_dtype)
    m = coo_matrix((np.concatenate([eid, eid]), (np.concatenate([a, b]), np.concatenate([b, a]))),
                   shape=(n, n)).tocsr()
    del a, b, eid
    m.sort_indices()  # a no-op when COO -> CSR already sorted them
    indptr = m.indptr.astype(idx_dtype, copy=False)
    indices = m.indices.astype(idx_dtype, copy=False)
    edge_of = m.data.astype(idx_dtype, copy=False)
    weights = lengths[edge_of]
    return StepGraph(truss, reach_min, reach_max, clearance, usable, edges, lengths, indptr,
                     indices, weights, edge_of, frozenset(removed))


def _lengths(xyz: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """Euclidean length of every pair: differences gathered one coordinate at a time (three 1-D
    gathers beat one (E, 3) gather), summed by the same einsum as ever, so lengths are unchanged to the bit."""
    d = np.empty((len(pairs), 3))
    for c in range(3):
        x = np.ascontiguousarray(xyz[:, c])
        np.subtract(x[pairs[:, 1]], x[pairs[:, 0]], out=d[:, c])
    return np.sqrt(np.einsum("ij,ij->i", d, d))


def build_step_graph(
    truss: Truss,
    reach_min: float = DEFAULT_REACH[0],
    reach_max: float = DEFAULT_REACH[1],
    clearance: float | None = None,
) -> StepGraph:
    """Steps of ``truss`` for a robot that reaches between ``reach_min`` and ``reach_max`` metres.

    ``clearance`` (m, default: the ball-head radius) is the free radius a node's ball
    and a step's straight segment must keep from obstacles.
    """
    reach_min, reach_max = check_reach(reach_min, reach_max)
    clearance = truss.node_radius if clearance is None else float(clearance)
    if not np.isfinite(clearance) or clearance < 0:
        raise QueryError(f"clearance: must be >= 0 m, got {clearance!r}")
    xyz = truss.xyz
    usable = ~truss.blocked_mask
    for ob in truss.obstacles:
        hit = _ball_hits(ob, xyz, truss.node_radius + clearance)
        if hit.any():
            log.info("obstacle %r covers %d node(s)", ob.name, int(hit.sum()))
        usable &= ~hit
    # query_pairs gives each pair once with i < j (the edges' convention); everything after is whole-array numpy
    pairs = cKDTree(xyz).query_pairs(reach_max, output_type="ndarray")
    pairs = pairs.astype(np.int64, copy=False).reshape(-1, 2)
    length = _lengths(xyz, pairs)
    keep = (length > 0) & (length <= reach_max)
    if reach_min > 0:
        keep &= length >= reach_min
    if not usable.all():
        keep &= usable[pairs[:, 0]] & usable[pairs[:, 1]]
    if not keep.all():
        pairs, length = pairs[keep], length[keep]
    del keep
    for ob in truss.obstacles:
        hit = _segment_hits(ob, xyz[pairs[:, 0]], xyz[pairs[:, 1]], max(clearance, 1e-6))
        pairs, length = pairs[~hit], length[~hit]
    if len(pairs) and bool(np.any(pairs[:, 0] > pairs[:, 1])):  # not expected from scipy; cheap to make sure
        pairs = np.sort(pairs, axis=1)
    return _from_edges(truss, reach_min, reach_max, clearance, usable, pairs, length)
