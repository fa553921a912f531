"""Exact route planners on the step graph: A* and Dijkstra, straight on its CSR arrays.

Objectives ``length`` and ``steps`` search over nodes. ``turns`` searches over
(node, incoming step) states so that the per-turn penalty is charged exactly; an
optimal walk under it is a simple path (cutting a loop never adds cost).
Heuristics: straight-line distance to the goal (length, turns) and that distance
over the reach (steps); both are admissible and consistent.

Both read the graph's ``indptr``/``indices``/``weights`` one row slice per expanded
node: nothing is built per graph or per query beyond a few arrays of the node count.
Dijkstra for ``length`` and ``steps`` takes its distance field from scipy's
``csgraph.dijkstra`` (C); A* is a heap search in Python.

Optimal routes are often not unique (the paper truss has two of exactly
4509.902 mm from 9 to 21). The tie pass takes the shortest-path DAG that reaches the
goal (the tied predecessors of ``v`` are the neighbours ``u`` with
``dist[u] + w(u, v) == dist[v]`` within rounding: for A* read from the rows of the
nodes it closed, for Dijkstra's distance field walked back from the goal) and
returns the tied route with the lowest Eq. 20 index (then the smallest node ids) —
or, with too many ties to rank, the one through the smallest-id tied predecessors.
The ranking lives in ``ties.py``. The DAG is the same whichever search filled
``dist``, so A* and Dijkstra agree route for route.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np
from scipy.sparse.csgraph import dijkstra as _scipy_dijkstra

from .base import RouteQuery, RouteResult, Status, make_result
from .ties import TIE_BREAK_MAX_WORK, _best_tied, _tolerance

__all__ = ["TIE_BREAK_MAX_WORK", "ExactOptions", "astar", "dijkstra"]

_CHECK_EVERY = 4096


@dataclass(frozen=True)
class ExactOptions:
    """No tunables: exact planners are parameter-free."""


def _heuristic(query: RouteQuery, use: bool) -> np.ndarray | None:
    """h for every node: straight-line distance to the goal (over the reach for ``steps``), or None for h = 0."""
    if not use:
        return None
    g = query.graph
    # a hair below the true bound keeps it admissible under rounding
    scale = (1 - 1e-12) / (g.reach_max if query.objective.kind == "steps" else 1.0)
    d = g.xyz - g.xyz[query.goal]
    h = np.sqrt(np.einsum("ij,ij->i", d, d))
    h *= scale
    return h


def _time_out(query: RouteQuery, name: str, expansions: int, where: str = "") -> RouteResult:
    return make_result(query, name, None, Status.TIME_LIMIT, expansions=expansions,
                       message=f"time limit {query.time_limit} s reached{where}")


def _no_route(query: RouteQuery, name: str, expansions: int) -> RouteResult:
    return make_result(query, name, None, expansions=expansions,
                       message="goal is not connected to start by steps within reach")


def _astar_nodes(query: RouteQuery, name: str, use_h: bool, rank_ties: bool = True) -> RouteResult:
    """Heap search over nodes on the CSR arrays (A* with ``use_h``, else Dijkstra in Python).

    With ``rank_ties`` it drains the plateau f == best (so that every node of a tied
    route is closed; ``_astar_drain``, which keeps no parents), takes the tie DAG from
    the closed nodes and ranks the tied routes; without, it stops at the goal and
    returns the parent chain (kept for measuring what the ranking costs).
    """
    if rank_ties:
        tol = _tolerance(query)
        best, dist, closed, settled, expansions = _astar_drain(query, use_h, tol)
    else:
        best, dist, closed, parent, expansions = _astar_search(query, use_h, False)
    if expansions < 0:
        return _time_out(query, name, -expansions)
    goal = query.goal
    if best == math.inf:
        return _no_route(query, name, expansions)
    if not rank_ties:
        route = [goal]
        while parent[route[-1]] >= 0:
            route.append(parent[route[-1]])
        return make_result(query, name, route[::-1], expansions=expansions)
    route, n_tied = _best_tied(query, dist, closed, settled, tol)
    return make_result(query, name, route, expansions=expansions, extra={"tied_routes": n_tied})


def _astar_search(query: RouteQuery, use_h: bool, drain: bool):
    """The heap search of ``_astar_nodes``: (best, dist, closed, parent, expansions).

    With ``drain`` it drains the plateau f == best (so that every tied route is closed);
    ``_astar_drain`` is the same search without parents, for the tie pass.
    A time-out gives expansions < 0.
    """
    g = query.graph
    indptr, indices, weights = g.indptr, g.indices, g.weights
    unit = query.objective.kind == "steps"
    h = _heuristic(query, use_h)
    start, goal = query.start, query.goal
    inf = math.inf
    dist = [inf] * g.n_nodes  # flat lists: cheaper than dicts or numpy scalars in the loop
    dist[start] = 0.0
    parent = {start: -1}
    closed = bytearray(g.n_nodes)
    heap = [(0.0 if h is None else float(h[start]), 0.0, start)]
    push, pop = heapq.heappush, heapq.heappop
    expansions = 0
    best = inf
    tol = _tolerance(query)
    while heap:
        f, gu, u = pop(heap)
        if f > best + tol:
            break
        if closed[u]:
            continue
        if u == goal:
            best = gu
            if not drain:
                break
            continue  # drain the plateau f == best so that every tied route is closed
        closed[u] = 1
        expansions += 1
        if expansions % _CHECK_EVERY == 0 and query.out_of_time():
            return best, dist, closed, parent, -expansions
        a, b = int(indptr[u]), int(indptr[u + 1])
        nb = indices[a:b]
        nds = [gu + 1.0] * (b - a) if unit else (gu + weights[a:b]).tolist()
        hs = h[nb].tolist() if h is not None else None
        for k, v in enumerate(nb.tolist()):
            nd = nds[k]
            if nd < dist[v] and not closed[v]:
                dist[v] = nd
                parent[v] = u
                push(heap, (nd if hs is None else nd + hs[k], nd, v))
    return best, dist, closed, parent, expansions


def _astar_drain(query: RouteQuery, use_h: bool, tol: float):
    """``_astar_search`` with ``drain``, for the tie pass: (best, dist, closed, settled, expansions).

    The same expansions in the same order; it keeps no parents (the route comes from the tie
    DAG) and lists the closed nodes with their distances, ``settled`` = (nodes, distances), in
    the order it closed them. A time-out gives expansions < 0.
    """
    g = query.graph
    indptr, indices, weights = g.indptr, g.indices, g.weights
    unit = query.objective.kind == "steps"
    h = _heuristic(query, use_h)
    start, goal = query.start, query.goal
    inf = math.inf
    dist = [inf] * g.n_nodes
    dist[start] = 0.0
    closed = bytearray(g.n_nodes)
    heap = [(0.0 if h is None else float(h[start]), 0.0, start)]
    push, pop = heapq.heappush, heapq.heappop
    settled: tuple[list[int], list[float]] = ([], [])
    add_node, add_dist = settled[0].append, settled[1].append
    expansions = 0
    best = inf
    while heap:
        f, gu, u = pop(heap)
        if f > best + tol:
            break
        if closed[u]:
            continue
        if u == goal:
            best = gu
            continue  # drain the plateau f == best so that every tied route is closed
        closed[u] = 1
        add_node(u)
        add_dist(gu)
        expansions += 1
        if expansions % _CHECK_EVERY == 0 and query.out_of_time():
            return best, dist, closed, settled, -expansions
        a, b = int(indptr[u]), int(indptr[u + 1])
        nb = indices[a:b]
        nds = [gu + 1.0] * (b - a) if unit else (gu + weights[a:b]).tolist()
        hs = h[nb].tolist() if h is not None else None
        for k, v in enumerate(nb.tolist()):
            nd = nds[k]
            if nd < dist[v] and not closed[v]:
                dist[v] = nd
                push(heap, (nd if hs is None else nd + hs[k], nd, v))
    return best, dist, closed, settled, expansions


def _scipy_nodes(query: RouteQuery, name: str) -> RouteResult:
    """Dijkstra: scipy's single-source distance field (C), then the tie pass on its shortest-path DAG.

    The time limit, a safety stop, is checked after the distance field (one C call).
    """
    g = query.graph
    unit = query.objective.kind == "steps"
    dist = _scipy_dijkstra(g.csr, directed=True, indices=query.start, unweighted=unit)
    best = float(dist[query.goal])
    if not math.isfinite(best):
        return _no_route(query, name, int(np.isfinite(dist).sum()) - 1)
    tol = _tolerance(query)
    expansions = int(np.count_nonzero(dist <= best + tol)) - 1  # the nodes a goal-stopping search settles
    if query.out_of_time():
        return _time_out(query, name, expansions, " (checked after the distance field)")
    route, n_tied = _best_tied(query, dist, None)
    return make_result(query, name, route, expansions=expansions, extra={"tied_routes": n_tied})


def _search_turns(query: RouteQuery, name: str, use_h: bool) -> RouteResult:
    """Search over (node, incoming step); ties keep the first route found.

    States are CSR entries (the step used to arrive); -1 is the start state.
    """
    g = query.graph
    indptr, indices, weights, xyz = g.indptr, g.indices, g.weights, g.xyz
    cos_tol = query.objective.cos_tol - 1e-12
    penalty = query.objective.turn_penalty
    h = _heuristic(query, use_h)
    start, goal = query.start, query.goal
    dist: dict[int, float] = {-1: 0.0}
    parent: dict[int, int] = {-1: -2}
    closed: set[int] = set()
    # heap entries: (f, g, state, node, node arrived from)
    heap = [(0.0 if h is None else float(h[start]), 0.0, -1, start, -1)]
    expansions = 0
    while heap:
        _, gs, s, u, prev = heapq.heappop(heap)
        if s in closed:
            continue
        if u == goal:
            route = [u]
            while s >= 0:
                s = parent[s]
                route.append(int(indices[s]) if s >= 0 else start)
            return make_result(query, name, route[::-1], expansions=expansions)
        closed.add(s)
        expansions += 1
        if expansions % _CHECK_EVERY == 0 and query.out_of_time():
            return _time_out(query, name, expansions)
        a, b = int(indptr[u]), int(indptr[u + 1])
        nb = indices[a:b]
        nds = gs + weights[a:b]
        if prev >= 0:
            din = xyz[u] - xyz[prev]
            din /= math.sqrt(float(din @ din))
            cos = (xyz[nb] - xyz[u]) @ din / weights[a:b]
            nds = nds + np.where(cos < cos_tol, penalty, 0.0)
        hs = h[nb].tolist() if h is not None else None
        for i, (v, nd) in enumerate(zip(nb.tolist(), nds.tolist())):
            k = a + i
            if k in closed:
                continue
            if nd < dist.get(k, math.inf):
                dist[k] = nd
                parent[k] = s
                heapq.heappush(heap, (nd if hs is None else nd + hs[i], nd, k, v, u))
    return _no_route(query, name, expansions)


def astar(query: RouteQuery, options: ExactOptions, rng: np.random.Generator) -> RouteResult:
    """A* with an admissible straight-line heuristic."""
    if query.objective.kind == "turns":
        return _search_turns(query, "astar", True)
    return _astar_nodes(query, "astar", True)


def dijkstra(query: RouteQuery, options: ExactOptions, rng: np.random.Generator) -> RouteResult:
    """Dijkstra's algorithm: scipy's distance field for ``length``/``steps``, a heap search for ``turns``."""
    if query.objective.kind == "turns":
        return _search_turns(query, "dijkstra", False)
    return _scipy_nodes(query, "dijkstra")
