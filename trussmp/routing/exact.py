"""Exact route planners on the step graph: A* and Dijkstra.

Objectives ``length`` and ``steps`` search over nodes. ``turns`` searches over
(node, incoming step) states so that the per-turn penalty is charged exactly; an
optimal walk under it is a simple path (cutting a loop never adds cost).
Heuristics: straight-line distance to the goal (length, turns) and that distance
over the reach (steps); both are admissible and consistent.

Optimal routes are often not unique (the paper truss has two of exactly
4509.902 mm from 9 to 21). For ``length`` and ``steps`` the search drains the
plateau of equal cost, keeps every tied parent, and returns the tied route with
the lowest Eq. 20 index (then the smallest node ids) — or, with too many ties to
rank, the one through the smallest-id tied predecessors — so the answer does not
depend on search order and A* and Dijkstra agree route for route.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

from .base import RouteQuery, RouteResult, Status, make_result, route_metrics

_CHECK_EVERY = 4096
#: ranking of equal-cost routes is skipped when (tied routes x route length) exceeds this
TIE_BREAK_MAX_WORK = 50_000
_TIE_RTOL = 1e-12


@dataclass(frozen=True)
class ExactOptions:
    """No tunables: exact planners are parameter-free."""


def _heuristic(query: RouteQuery, use: bool):
    """h(v): straight-line distance to the goal (over the reach for ``steps``), or 0."""
    if not use:
        return lambda v: 0.0
    g = query.graph
    flat = g.xyz_flat
    gx, gy, gz = flat[3 * query.goal : 3 * query.goal + 3]
    # a hair below the true bound keeps it admissible under rounding
    scale = (1 - 1e-12) / (g.reach_max if query.objective.kind == "steps" else 1.0)
    sqrt = math.sqrt

    def h(v: int) -> float:
        k = 3 * v
        dx, dy, dz = flat[k] - gx, flat[k + 1] - gy, flat[k + 2] - gz
        return sqrt(dx * dx + dy * dy + dz * dz) * scale

    return h


def _reconstruct(parent: dict[int, int], s: int) -> list[int]:
    out = [s]
    while parent[s] >= 0:
        s = parent[s]
        out.append(s)
    return out[::-1]


def _time_out(query: RouteQuery, name: str, expansions: int) -> RouteResult:
    return make_result(query, name, None, Status.TIME_LIMIT, expansions=expansions,
                       message=f"time limit {query.time_limit} s reached")


def _no_route(query: RouteQuery, name: str, expansions: int) -> RouteResult:
    return make_result(query, name, None, expansions=expansions,
                       message="goal is not connected to start by steps within reach")


def _search_nodes(query: RouteQuery, name: str, use_h: bool) -> RouteResult:
    g = query.graph
    indptr, indices, weights = g.adjacency_lists
    unit = query.objective.kind == "steps"
    h = _heuristic(query, use_h)
    start, goal = query.start, query.goal
    inf = math.inf
    dist = [inf] * g.n_nodes  # flat lists: cheaper than dicts in the inner loop
    dist[start] = 0.0
    parent: dict[int, int] = {start: -1}
    ties: dict[int, list[int]] = {}
    closed = bytearray(g.n_nodes)
    heap = [(h(start), 0.0, start)]
    push, pop = heapq.heappush, heapq.heappop
    expansions = 0
    best = inf
    # costs are sums of a few hundred terms at most: 1e-12 relative covers rounding
    tol = _TIE_RTOL * max(1.0, 4 * float(np.linalg.norm(g.xyz[goal] - g.xyz[start])) / (g.reach_max if unit else 1.0))
    while heap:
        f, gu, u = pop(heap)
        if f > best + tol:
            break
        if closed[u]:
            continue
        if u == goal:
            best = gu
            continue  # drain the plateau f == best so that every tied parent is seen
        closed[u] = 1
        expansions += 1
        if expansions % _CHECK_EVERY == 0 and query.out_of_time():
            return _time_out(query, name, expansions)
        for k in range(indptr[u], indptr[u + 1]):
            v = indices[k]
            nd = gu + 1.0 if unit else gu + weights[k]
            dv = dist[v]
            if nd < dv:
                if closed[v]:
                    continue
                if dv - nd <= tol:
                    ties.setdefault(v, []).append(parent[v])
                elif v in ties:
                    del ties[v]
                dist[v] = nd
                parent[v] = u
                push(heap, (nd + h(v), nd, v))
            elif nd - dv <= tol:
                ties.setdefault(v, []).append(u)
    if best == math.inf:
        return _no_route(query, name, expansions)
    route, n_tied = _best_tied(query, parent, ties, dist)
    return make_result(query, name, route, expansions=expansions, extra={"tied_routes": n_tied})


def _best_tied(query: RouteQuery, parent: dict[int, int], ties: dict[int, list[int]],
               dist: list[float]) -> tuple[list[int], int]:
    """The tied-optimal route with the lowest Eq. 20 index, and how many routes tie."""
    first = _reconstruct(parent, query.goal)
    if not ties:
        return first, 1

    def preds(v: int) -> list[int]:
        return sorted({parent[v], *ties.get(v, ())}) if parent[v] >= 0 else []

    # nodes on some tied route, found backwards from the goal (iteratively: routes can be long)
    seen = {query.goal}
    stack = [query.goal]
    while stack:
        for p in preds(stack.pop()):
            if p not in seen:
                seen.add(p)
                stack.append(p)
    cap = TIE_BREAK_MAX_WORK // max(1, len(first)) + 1
    count: dict[int, int] = {}
    for v in sorted(seen, key=dist.__getitem__):  # tied parents are strictly closer to the start
        ps = preds(v)
        count[v] = 1 if not ps else min(cap, sum(count[p] for p in ps))
    total = count[query.goal]
    if total <= 1:
        return first, total
    g = query.graph
    if total >= cap:
        # too many to rank: follow the smallest-id tied predecessor back from the goal,
        # which does not depend on the search order either
        ids = g.truss.node_ids
        rev = [query.goal]
        while ps := preds(rev[-1]):
            rev.append(min(ps, key=lambda p: ids[p]))
        return rev[::-1], total
    routes: list[list[int]] = []
    partial = [[query.goal]]
    while partial:
        rev = partial.pop()
        ps = preds(rev[-1])
        if not ps:
            routes.append(rev[::-1])
        for p in ps:
            partial.append([*rev, p])
    g = query.graph
    best = min(routes, key=lambda r: (route_metrics(g, r, query.objective).index, g.truss.node_ids[r].tolist()))
    return best, total


def _search_turns(query: RouteQuery, name: str, use_h: bool) -> RouteResult:
    """Search over (node, incoming step); ties keep the first route found.

    States are CSR entries (the step used to arrive); -1 is the start state.
    """
    g = query.graph
    indptr, indices, weights = g.adjacency_lists
    dirs = g.directions
    cos_tol = query.objective.cos_tol - 1e-12
    penalty = query.objective.turn_penalty
    h = _heuristic(query, use_h)
    start, goal = query.start, query.goal
    dist: dict[int, float] = {-1: 0.0}
    parent: dict[int, int] = {-1: -2}
    closed: set[int] = set()
    heap = [(h(start), 0.0, -1, start)]
    expansions = 0
    while heap:
        _, gs, s, u = heapq.heappop(heap)
        if s in closed:
            continue
        if u == goal:
            route = [u]
            while s >= 0:
                s = parent[s]
                route.append(indices[s] if s >= 0 else start)
            return make_result(query, name, route[::-1], expansions=expansions)
        closed.add(s)
        expansions += 1
        if expansions % _CHECK_EVERY == 0 and query.out_of_time():
            return _time_out(query, name, expansions)
        din = dirs[s] if s >= 0 else None
        for k in range(indptr[u], indptr[u + 1]):
            if k in closed:
                continue
            nd = gs + weights[k]
            if din is not None and float(din @ dirs[k]) < cos_tol:
                nd += penalty
            if nd < dist.get(k, math.inf):
                dist[k] = nd
                parent[k] = s
                v = indices[k]
                heapq.heappush(heap, (nd + h(v), nd, k, v))
    return _no_route(query, name, expansions)


def astar(query: RouteQuery, options: ExactOptions, rng: np.random.Generator) -> RouteResult:
    """A* with an admissible straight-line heuristic."""
    if query.objective.kind == "turns":
        return _search_turns(query, "astar", True)
    return _search_nodes(query, "astar", True)


def dijkstra(query: RouteQuery, options: ExactOptions, rng: np.random.Generator) -> RouteResult:
    """Dijkstra's algorithm (A* with a zero heuristic)."""
    if query.objective.kind == "turns":
        return _search_turns(query, "dijkstra", False)
    return _search_nodes(query, "dijkstra", False)
