"""The previous tie pass (walk the shortest-path DAG back from the goal, rank with dicts), kept as the
reference the tests compare the current ``trussmp.routing.ties`` with route for route (a helper module, not a test).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from trussmp.routing.base import IndexWeights, RouteQuery

#: ranking of equal-cost routes is skipped when (tied routes x route length) exceeds this
TIE_BREAK_MAX_WORK = 50_000
_TIE_RTOL = 1e-12
#: up to this many tied routes are listed and ranked one by one; more go through the DP
_ENUMERATE_MAX = 16
#: Eq. 20 indices (mm-scaled, ~10^2..10^5) that agree to this many decimals rank as equal
_INDEX_DIGITS = 6


def _tolerance(query: RouteQuery) -> float:
    """Absolute slack under which two costs count as equal: costs are sums of a few hundred terms at most."""
    g = query.graph
    span = 4 * float(np.linalg.norm(g.xyz[query.goal] - g.xyz[query.start]))
    return _TIE_RTOL * max(1.0, span / (g.reach_max if query.objective.kind == "steps" else 1.0))


def _best_tied(query: RouteQuery, dist: Any, closed: bytearray | None) -> tuple[list[int], int]:
    """The tied-optimal route with the lowest Eq. 20 index, and how many routes tie.

    ``dist`` holds the search's distances (a list or an array indexed by node);
    ``closed`` (or None: every node) marks the nodes whose distance is final.
    """
    preds, dd = _tie_dag(query, dist, closed)
    return _rank_dag(query, preds, dd)


def _tie_dag(query: RouteQuery, dist: Any, closed: bytearray | None) -> tuple[dict[int, list[int]], dict[int, float]]:
    """The tie DAG back from the goal: each of its nodes -> its tied predecessors (ascending), and its distance.

    The tied predecessors of ``v`` are the neighbours ``u`` with ``dist[u] + w(u, v) == dist[v]``
    within the tolerance, read from v's row of the CSR arrays (one pass, each DAG node once).
    """
    g = query.graph
    indptr, indices, weights = g.indptr, g.indices, g.weights
    unit = query.objective.kind == "steps"
    tol = _tolerance(query)
    start, goal = query.start, query.goal
    listed = isinstance(dist, list)
    dd: dict[int, float] = {goal: float(dist[goal])}
    preds: dict[int, list[int]] = {}
    stack = [goal]
    pop, push = stack.pop, stack.append
    while stack:
        v = pop()
        if v == start:
            preds[v] = []
            continue
        a, b = int(indptr[v]), int(indptr[v + 1])
        row = indices[a:b]
        nb = row.tolist()
        ws = [1.0] * (b - a) if unit else weights[a:b].tolist()
        dv = dd[v]
        # du + w <= dv + 2 tol follows from the test below (the subtraction of near values is exact):
        # one comparison rules out most neighbours
        reach = dv + 2 * tol
        ps = []
        if listed:
            for u, w in zip(nb, ws):
                du = dist[u]
                if du + w <= reach and du + w - dv <= tol and dv - du - w <= tol and (closed is None or closed[u]):
                    ps.append(u)  # nb is sorted, so is ps
                    if u not in dd:
                        dd[u] = du
                        push(u)
        else:
            for u, du, w in zip(nb, dist[row].tolist(), ws):
                if du + w - dv <= tol and dv - du - w <= tol and (closed is None or closed[u]):
                    ps.append(u)
                    if u not in dd:
                        dd[u] = du
                        push(u)
        preds[v] = ps
    return preds, dd


def _rank_dag(query: RouteQuery, preds: dict[int, list[int]], dd: dict[int, float]) -> tuple[list[int], int]:
    """The ranking half of ``_best_tied``, over the DAG ``preds`` (node -> tied predecessors) back from the goal."""
    g = query.graph
    goal = query.goal
    # the first route: smallest-index tied predecessor at each node
    rev = [goal]
    while ps := preds[rev[-1]]:
        rev.append(ps[0])
    first = rev[::-1]
    if not any(len(ps) > 1 for ps in preds.values()):  # the DAG is one path
        return first, 1
    cap = TIE_BREAK_MAX_WORK // max(1, len(first)) + 1
    count: dict[int, int] = {}
    order = sorted(preds, key=dd.__getitem__)  # tied predecessors are strictly closer to the start
    get = count.__getitem__
    for v in order:
        ps = preds[v]
        if not ps:
            count[v] = 1
        elif len(ps) == 1:
            count[v] = count[ps[0]]
        else:
            c = sum(map(get, ps))
            count[v] = c if c < cap else cap
    total = count[goal]
    if total <= 1:
        return first, total
    ids = g.truss.node_ids
    if total >= cap:
        # too many to rank: follow the smallest-id tied predecessor back from the goal,
        # which does not depend on the search order either
        rev = [goal]
        while ps := preds[rev[-1]]:
            rev.append(min(ps, key=lambda p: ids[p]))
        return rev[::-1], total
    best_length = math.fsum(math.dist(a, b) for a, b in zip(g.xyz[first[:-1]].tolist(), g.xyz[first[1:]].tolist()))
    if total <= _ENUMERATE_MAX:
        return _rank_enumerated(query, preds, best_length), total
    return _rank_tied(query, preds, order, best_length), total


def _rank_enumerated(query: RouteQuery, preds: dict[int, list[int]], best_length: float) -> list[int]:
    """The few-ties case of ``_rank_tied``: list the tied routes and rank each by the same exact index."""
    g = query.graph
    wts = IndexWeights()
    with_length = query.objective.kind == "steps"
    cos_tol = query.objective.cos_tol - 1e-12
    routes: list[list[int]] = []
    partial = [[query.goal]]
    while partial:
        rev = partial.pop()
        ps = preds[rev[-1]]
        if not ps:
            routes.append(rev[::-1])
        partial.extend([*rev, p] for p in ps)
    best_key = None
    best_route: list[int] = []
    for route in routes:
        pos = g.xyz[route].tolist()
        zs = [p[2] for p in pos]
        dz = _exact_scale(zs)
        zi = [int(z * dz) for z in zs]
        n, s1, s2 = len(zi), sum(zi), sum(z * z for z in zi)
        hsd = math.sqrt((n * s2 - s1 * s1) / (n * n)) / dz  # as in _rank_tied: the same value for any scale
        seg = []
        for a, b in zip(pos, pos[1:]):
            d = (b[0] - a[0], b[1] - a[1], b[2] - a[2])
            seg.append((*d, math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])))
        turns = sum((s[0] * t[0] + s[1] * t[1] + s[2] * t[2]) / (s[3] * t[3]) < cos_tol for s, t in zip(seg, seg[1:]))
        if with_length:
            dl = _exact_scale([s[3] for s in seg])
            length = sum(int(s[3] * dl) for s in seg) / dl
        else:
            length = best_length
        index = wts.i * length * 1000 + wts.j * hsd * 1000 + wts.k * turns  # Eq. 20
        key = (round(index, _INDEX_DIGITS), g.truss.node_ids[route].tolist())
        if best_key is None or key < best_key:
            best_key, best_route = key, route
    return best_route


def _exact_scale(values: list[float]) -> int:
    """A power of two D such that every value * D is an integer (floats are dyadic rationals)."""
    return max((v.as_integer_ratio()[1] for v in values), default=1)


def _rank_tied(query: RouteQuery, preds: dict[int, list[int]], order: list[int], best_length: float) -> list[int]:
    """The tied route with the lowest (Eq. 20 index, node ids), by dynamic programming over the DAG.

    Eq. 20 is I = i*L + j*h + k*T (L, h in mm). Along a route it depends only on the
    node count n, the sums of the heights and of their squares (h^2 = S2/n - (S1/n)^2),
    the turn count T and (for ``steps``, whose ties differ in length) the summed
    length. Those sums are kept as exact integers (heights and lengths scaled by a
    power of two), so routes with the same signature have bit-identical indices
    whatever their order, and of those only the lexicographically smallest id prefix
    can win; a state is (node, previous node, signature). The index is compared
    to ``_INDEX_DIGITS`` decimals, so that rounding noise does not decide: routes whose
    indices agree that far are ranked by their node ids. Turns are judged as
    ``route_metrics`` judges them. Same answer as enumerating every tied route.
    """
    g = query.graph
    wts = IndexWeights()
    with_length = query.objective.kind == "steps"
    cos_tol = query.objective.cos_tol - 1e-12
    nodes = sorted(preds)
    pos_list = g.xyz[nodes].tolist()
    dz = _exact_scale([p[2] for p in pos_list])
    idmap = dict(zip(nodes, g.truss.node_ids[nodes].tolist()))
    pos = dict(zip(nodes, pos_list))
    zi = {v: int(p[2] * dz) for v, p in zip(nodes, pos_list)}
    # the DAG's edges u -> v: (dx, dy, dz, sqrt(dx*dx + dy*dy + dz*dz)), each a correctly rounded
    # IEEE operation, so every length is bit-identical to route_metrics' array pass
    ends = []
    seg: dict[tuple[int, int], tuple[float, float, float, float]] = {}
    succ: dict[int, list[int]] = {v: [] for v in nodes}
    sqrt = math.sqrt
    for v in nodes:  # v ascending, so every successor list is sorted
        xv, yv, zv = pos[v]
        for u in preds[v]:
            xu, yu, zu = pos[u]
            dx, dy, dzv = xv - xu, yv - yu, zv - zu
            seg[u, v] = (dx, dy, dzv, sqrt(dx * dx + dy * dy + dzv * dzv))
            succ[u].append(v)
            if with_length:
                ends.append((u, v))
    if with_length:
        len_list = [seg[e][3] for e in ends]
        dl = _exact_scale(len_list)
        li = {e: int(x * dl) for e, x in zip(ends, len_list)}
    else:
        dl, li = 1, {}
    s0 = query.start

    def index_of(n: int, s1: int, s2: int, sl: int, t: int) -> float:
        hsd = math.sqrt((n * s2 - s1 * s1) / (n * n)) / dz  # exact integers, one correctly rounded division
        length = sl / dl if with_length else best_length
        return wts.i * length * 1000 + wts.j * hsd * 1000 + wts.k * t  # Eq. 20

    # branch and bound: an upper bound from a few greedy tied routes (each keeps to one height)
    upper = math.inf
    for z_ref in {zi[s0], zi[query.goal]}:
        route = [s0]
        cands = succ[s0]
        while cands:
            pick = cands[0]
            if len(cands) > 1:  # the successor nearest in height, then the smallest index
                best_d = abs(zi[pick] - z_ref)
                for c in cands[1:]:
                    dc = abs(zi[c] - z_ref)
                    if dc < best_d:
                        pick, best_d = c, dc
            route.append(pick)
            cands = succ[pick]
        zs = [zi[v] for v in route]
        turns = 0
        for a, b, c in zip(route, route[1:], route[2:]):
            sa, sb = seg[a, b], seg[b, c]
            if (sa[0] * sb[0] + sa[1] * sb[1] + sa[2] * sb[2]) / (sa[3] * sb[3]) < cos_tol:
                turns += 1
        sl = sum(li.get(e, 0) for e in zip(route, route[1:])) if with_length else 0
        upper = min(upper, index_of(len(zs), sum(zs), sum(z * z for z in zs), sl, turns))
    bound = upper + 10.0 ** (1 - _INDEX_DIGITS)  # a margin above the rounding of the comparison
    # most nodes any completion from v can still add: the height spread of a prefix can shrink
    # by adding points at its mean, at most to n / (n + m) of its variance
    more = dict.fromkeys(nodes, 0)
    # fewest nodes any completion adds, and the heights (scaled) every completion stays within
    less = dict.fromkeys(nodes, 0)
    zlo: dict[int, float] = {}
    zhi: dict[int, float] = {}
    inf = math.inf
    for u in reversed(order):
        su = succ[u]
        if su:
            mo, le = -1, inf
            lo, hi = inf, -inf
            for v in su:
                mv, lv, z = more[v], less[v], zi[v]
                if mv > mo:
                    mo = mv
                if lv < le:
                    le = lv
                zl, zh = zlo.get(v, z), zhi.get(v, z)
                if z < lo:
                    lo = z
                if zl < lo:
                    lo = zl
                if z > hi:
                    hi = z
                if zh > hi:
                    hi = zh
            more[u], less[u] = 1 + mo, 1 + int(le)
            zlo[u], zhi[u] = lo, hi
    # what the DP reads of each node: its height (scaled) and square, id, completion sizes and heights
    info = {v: (zi[v], zi[v] * zi[v], idmap[v], less[v], more[v], zlo.get(v, 0), zhi.get(v, 0)) for v in nodes}

    def sd_floor(n1: int, s1v: int, s2v: int, v: int) -> float:
        """Lowest height spread (scaled) any completion of a prefix ending at v can reach.

        The m nodes still to come lie within [zlo, zhi]; the spread is least with all of them
        at the prefix mean clamped to that interval: var = var_p n/N + n m d^2 / N^2 (N = n + m,
        d = how far the mean lies outside the interval), minimised over the possible m.
        The DP below inlines the cases with one or no m to consider.
        """
        var_p = (n1 * s2v - s1v * s1v) / (n1 * n1)  # exact integers, one rounding
        lo, hi = less[v], more[v]
        if hi == 0:
            return math.sqrt(max(0.0, var_p))
        mean = s1v / n1
        d = max(zlo[v] - mean, mean - zhi[v], 0.0)
        if d == 0.0 or hi - lo > 8:
            return math.sqrt(max(0.0, var_p * n1 / (n1 + hi)))
        if lo == hi:  # one possible m: the same expression as below, without the generator
            return math.sqrt(max(0.0, var_p * n1 / (n1 + lo) + n1 * lo * d * d / (n1 + lo) ** 2))
        return math.sqrt(max(0.0, min(var_p * n1 / (n1 + m) + n1 * m * d * d / (n1 + m) ** 2
                                      for m in range(lo, hi + 1))))

    # state (prev, n, S1, S2, SL) -> (T, id prefix): of two states that differ only in T the one
    # with fewer turns always ends with the lower index (k*T counts 0.1 per turn), so only the
    # fewest turns are kept, and of those the lexicographically smallest prefix
    # a prefix is kept as a chain (last id, chain of the rest): extending it costs O(1), and it is
    # spelled out (ids from the start) only when two candidates for one state tie on turns
    states: dict[int, dict[tuple, tuple[int, Any]]] = {v: {} for v in nodes}
    states[s0][(-1, 1, zi[s0], zi[s0] ** 2, 0)] = (0, (idmap[s0], None))
    scale = wts.j * 1000 / dz
    wk, wi = wts.k, wts.i * 1000
    length_term = None if with_length else wi * best_length
    for u in order:  # ascending distance from the start: a topological order of the DAG
        here = states[u] if u == query.goal else states.pop(u)
        if not here:
            continue
        items = list(here.items())
        for v in succ[u]:
            nxt = states[v]
            zv, zz, idv, lo_m, hi_m, zl_v, zh_v = info[v]
            lv = li[u, v] if with_length else 0
            sb = seg[u, v]
            for (pu, n, s1, s2, sl), (t, prefix) in items:
                tv = t
                if pu >= 0:
                    sa = seg[pu, u]
                    if (sa[0] * sb[0] + sa[1] * sb[1] + sa[2] * sb[2]) / (sa[3] * sb[3]) < cos_tol:
                        tv += 1
                n1, s1v, s2v, slv = n + 1, s1 + zv, s2 + zz, sl + lv
                # sd_floor(n1, s1v, s2v, v), inlined where it has one or no m to consider
                var_p = (n1 * s2v - s1v * s1v) / (n1 * n1)
                if hi_m == 0:
                    sd = sqrt(var_p) if var_p > 0.0 else 0.0
                else:
                    mean = s1v / n1
                    d = zl_v - mean
                    e = mean - zh_v
                    if e > d:
                        d = e
                    if d == 0.0 or d < 0.0 or hi_m - lo_m > 8:
                        x = var_p * n1 / (n1 + hi_m)
                        sd = sqrt(x) if x > 0.0 else 0.0
                    elif lo_m == hi_m:
                        x = var_p * n1 / (n1 + lo_m) + n1 * lo_m * d * d / (n1 + lo_m) ** 2
                        sd = sqrt(x) if x > 0.0 else 0.0
                    else:
                        sd = sd_floor(n1, s1v, s2v, v)
                lower = wk * tv + scale * sd
                lower += wi * (slv / dl) if length_term is None else length_term
                if lower > bound:
                    continue
                key = (u, n1, s1v, s2v, slv)
                old = nxt.get(key)
                if old is None or tv < old[0] or (tv == old[0] and _spelled((idv, prefix)) < _spelled(old[1])):
                    nxt[key] = (tv, (idv, prefix))
    ranked = [(round(index_of(n, s1, s2, sl, t), _INDEX_DIGITS), prefix)
              for (_, n, s1, s2, sl), (t, prefix) in states[query.goal].items()]
    assert ranked  # the goal lies on the DAG of shortest routes
    low = min(r[0] for r in ranked)
    best = min(_spelled(prefix) for index, prefix in ranked if index == low)
    index_of_id = {nid: v for v, nid in idmap.items()}  # ids are unique: every DAG node has its own
    return [index_of_id[nid] for nid in best]


def _spelled(chain: Any) -> tuple[int, ...]:
    """The ids of a prefix chain (last id, chain of the rest), from the start."""
    out = []
    while chain is not None:
        out.append(chain[0])
        chain = chain[1]
    return tuple(reversed(out))
