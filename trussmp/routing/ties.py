"""Ranking of equal-cost routes: the tied route with the lowest Eq. 20 index, then the smallest node ids.

The tied routes form the shortest-path DAG that reaches the goal. ``_tie_dag_closed`` takes it
from a heap search's closed nodes (their CSR rows tested in a few array passes, then what
reaches the goal), ``_tie_dag_field`` from a full distance field (walked back from the goal);
``_rank_dag`` counts its routes and lists (few) or ranks them by dynamic programming with
bounds (many), ``_rank_tied``. Both DAG builders apply the same test, so A* and Dijkstra rank
the same routes.
"""

from __future__ import annotations

import gc
import math
from operator import itemgetter
from typing import Any

import numpy as np

from .base import IndexWeights, RouteQuery

#: ranking of equal-cost routes is skipped when (tied routes x route length) exceeds this
TIE_BREAK_MAX_WORK = 50_000
_TIE_RTOL = 1e-12
#: up to this many tied routes are listed and ranked one by one; more go through the DP
_ENUMERATE_MAX = 16
#: Eq. 20 indices (mm-scaled, ~10^2..10^5) that agree to this many decimals rank as equal
_INDEX_DIGITS = 6
_WEIGHTS = IndexWeights()


def _tolerance(query: RouteQuery) -> float:
    """Absolute slack under which two costs count as equal: costs are sums of a few hundred terms at most."""
    g = query.graph
    span = 4 * float(np.linalg.norm(g.xyz[query.goal] - g.xyz[query.start]))
    return _TIE_RTOL * max(1.0, span / (g.reach_max if query.objective.kind == "steps" else 1.0))


def _best_tied(query: RouteQuery, dist: Any, closed: bytearray | None,
               settled: tuple[list[int], list[float]] | None = None,
               tol: float | None = None) -> tuple[list[int], int]:
    """The tied-optimal route with the lowest Eq. 20 index, and how many routes tie.

    ``dist`` holds the search's distances (a list or an array indexed by node);
    ``closed`` (or None: every node) marks the nodes whose distance is final, and
    ``settled`` lists them with their distances (made from ``closed`` when not given);
    ``tol``: ``_tolerance(query)``, if the caller has it.
    """
    # the pass makes a few thousand short-lived containers and no reference cycles: with the cyclic
    # collector on, they would set off its scans (of the whole heap, now and then), which cost
    # more than the pass itself
    collecting = gc.isenabled()
    gc.disable()
    try:
        if tol is None:
            tol = _tolerance(query)
        if closed is None:
            nodes, heads, tails = _tie_dag_field(query, dist, tol)
        else:
            if settled is None:
                done = np.flatnonzero(np.frombuffer(closed, dtype=np.bool_)).tolist()
                settled = done, [dist[i] for i in done]
            nodes, heads, tails = _tie_dag_closed(query, dist[query.goal], closed, settled, tol)
        return _rank_dag(query, nodes, heads, tails)
    finally:
        if collecting:
            gc.enable()


def _tie_dag_closed(query: RouteQuery, goal_dist: float, closed: bytearray, settled: tuple[list[int], list[float]],
                    tol: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The tie DAG of a heap search, from the rows of its closed nodes in a few array passes.

    The tied predecessors of ``v`` are its closed neighbours ``u`` with ``dist[u] + w(u, v) == dist[v]``
    within the tolerance; the DAG is what reaches the goal along such steps. ``settled``: the
    closed nodes and their distances. Returns the DAG's nodes (graph indices) in ascending
    distance (a topological order) and its steps as positions in that list, ``heads[e]`` reached
    from ``tails[e]``, those of one head together, in the order of its CSR row (ascending index).
    """
    g = query.graph
    indptr, indices = g.indptr, g.indices
    cl = np.frombuffer(closed, dtype=np.bool_)
    # the closed nodes, then the goal (never closed: the search does not expand it); a last
    # infinite distance for the neighbours that are not closed (index arrays are intp: faster)
    cand = np.array(settled[0] + [query.goal], dtype=np.intp)
    dc = np.array(settled[1] + [goal_dist, math.inf])
    m = len(cand)
    k = m - 1
    a = indptr[cand]
    lens = indptr[cand + 1] - a
    rowpos = np.repeat(np.arange(m), lens)
    ent = np.arange(len(rowpos)) + np.repeat(a - (np.cumsum(lens) - lens), lens)
    u = indices[ent].astype(np.intp)
    pos = np.empty(g.n_nodes, dtype=np.intp)
    pos[cand] = np.arange(m)
    up = np.where(cl[u], pos[u], m)  # predecessors are closed
    du, dv = dc[up], dc[rowpos]
    w: Any = 1.0 if query.objective.kind == "steps" else g.weights[ent]
    tight = np.flatnonzero((du + w - dv <= tol) & (dv - du - w <= tol))  # the same float operations as the walk
    vp, upp = rowpos[tight], up[tight]
    # what reaches the goal along tight steps (tails of one head are contiguous: heads ascend)
    ip = [0, *np.cumsum(np.bincount(vp, minlength=m)).tolist()]
    tail_list = upp.tolist()
    seen = bytearray(m)
    seen[k] = 1
    stack = [k]
    while stack:
        v = stack.pop()
        for x in tail_list[ip[v]:ip[v + 1]]:
            if not seen[x]:
                seen[x] = 1
                stack.append(x)
    on_dag = np.frombuffer(seen, dtype=np.bool_)
    reached = np.flatnonzero(on_dag)
    # ascending distance; equal distances (unrelated nodes) in the order the search closed them
    order = reached[np.argsort(dc[reached], kind="stable")]
    newpos = np.empty(m, dtype=np.intp)
    newpos[order] = np.arange(len(order))
    keep = np.flatnonzero(on_dag[vp])  # a head on the DAG has every tail on it
    heads = newpos[vp[keep]]
    return cand[order], heads, newpos[upp[keep]]


def _tie_dag_field(query: RouteQuery, dist: np.ndarray,
                   tol: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``_tie_dag_closed`` for a full distance field (every node final): walked back from the goal.

    A distance field settles the whole graph, so the walk reads only the rows of the DAG's nodes
    (each once; one comparison rules out most neighbours). Same return value.
    """
    g = query.graph
    indptr, indices, weights = g.indptr, g.indices, g.weights
    unit = query.objective.kind == "steps"
    start, goal = query.start, query.goal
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
        ws = [1.0] * (b - a) if unit else weights[a:b].tolist()
        dv = dd[v]
        ps = []
        for u, du, w in zip(row.tolist(), dist[row].tolist(), ws):
            if du + w - dv <= tol and dv - du - w <= tol:
                ps.append(u)
                if u not in dd:
                    dd[u] = du
                    push(u)
        preds[v] = ps
    nodes = sorted(preds, key=lambda x: (dd[x], x))
    at = {v: i for i, v in enumerate(nodes)}
    heads, tails = [], []
    for v in sorted(preds):
        for u in preds[v]:
            heads.append(at[v])
            tails.append(at[u])
    return np.array(nodes, dtype=np.int64), np.array(heads, dtype=np.int64), np.array(tails, dtype=np.int64)


def _rank_dag(query: RouteQuery, nodes: np.ndarray, heads: np.ndarray,
              tails: np.ndarray) -> tuple[list[int], int]:
    """The ranking half of ``_best_tied``, over the DAG of ``_tie_dag_closed`` (positions 0 = start .. last = goal)."""
    g = query.graph
    m = len(nodes)
    node_list = nodes.tolist()
    if len(heads) == m - 1:  # every node but the start has one tied predecessor: the DAG is one path
        one = [0] * m
        for v, u in zip(heads.tolist(), tails.tolist()):
            one[v] = u
        rev = [m - 1]
        while rev[-1]:
            rev.append(one[rev[-1]])
        return [node_list[p] for p in reversed(rev)], 1
    preds: list[list[int]] = [[] for _ in range(m)]
    for v, u in zip(heads.tolist(), tails.tolist()):
        preds[v].append(u)
    # the first route: smallest-index tied predecessor at each node
    rev = [m - 1]
    while ps := preds[rev[-1]]:
        rev.append(ps[0])
    first = rev[::-1]
    cap = TIE_BREAK_MAX_WORK // max(1, len(first)) + 1
    count = [1] * m  # positions are in ascending distance: a topological order
    for v in range(1, m):
        ps = preds[v]
        if len(ps) == 1:
            count[v] = count[ps[0]]
        else:
            c = 0
            for p in ps:
                c += count[p]
            count[v] = c if c < cap else cap
    total = count[m - 1]
    if total >= cap:
        # too many to rank: follow the smallest-id tied predecessor back from the goal,
        # which does not depend on the search order either
        ids = g.truss.node_ids[nodes].tolist()
        rev = [m - 1]
        while ps := preds[rev[-1]]:
            rev.append(min(ps, key=ids.__getitem__))
        return [node_list[p] for p in reversed(rev)], total
    xyz = g.xyz[nodes]
    xyz_list = xyz.tolist()
    pts = [xyz_list[p] for p in first]
    best_length = math.fsum(map(math.dist, pts, pts[1:]))
    if total <= _ENUMERATE_MAX:
        return _rank_enumerated(query, node_list, preds, best_length), total
    return _rank_tied(query, nodes, xyz, heads, tails, count, best_length), total


def _rank_enumerated(query: RouteQuery, nodes: list[int], preds: list[list[int]], best_length: float) -> list[int]:
    """The few-ties case of ``_rank_tied``: list the tied routes and rank each by the same exact index.

    ``preds``: the tied predecessors of each DAG position (``nodes``: their graph indices; 0 is the start).
    """
    g = query.graph
    wts = _WEIGHTS
    with_length = query.objective.kind == "steps"
    cos_tol = query.objective.cos_tol - 1e-12
    routes: list[list[int]] = []
    partial = [[len(nodes) - 1]]
    while partial:
        rev = partial.pop()
        ps = preds[rev[-1]]
        if not ps:
            routes.append([nodes[p] for p in reversed(rev)])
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


def _rank_tied(query: RouteQuery, nodes: np.ndarray, xyz: np.ndarray, heads: np.ndarray, tails: np.ndarray,
               count: list[int], best_length: float) -> list[int]:
    """The tied route with the lowest (Eq. 20 index, node ids), by dynamic programming over the DAG.

    Eq. 20 is I = i*L + j*h + k*T (L, h in mm). Along a route it depends only on the
    node count n, the sums of the heights and of their squares (h^2 = S2/n - (S1/n)^2),
    the turn count T and (for ``steps``, whose ties differ in length) the summed
    length. Those sums are kept as exact integers (heights and lengths scaled by a
    power of two, heights less the lowest: n*S2 - S1^2 does not change), so routes with
    the same signature have bit-identical indices whatever their order, and of those only
    the lexicographically smallest id prefix can win; a state is (step in, signature).
    The index is compared to ``_INDEX_DIGITS`` decimals, so that rounding noise does not
    decide: routes whose indices agree that far are ranked by their node ids. Turns are
    judged as ``route_metrics`` judges them (the same float operations, here on arrays).
    Same answer as enumerating every tied route.

    Two shortcuts leave the answer as it is: a position with one route from the start
    (``count`` 1) has one state, carried forward without a table; a position with one route
    to the goal completes every state that reaches it at once (the sums of that route are
    added), so the table is kept only for positions with several routes on both sides,
    and bounds (greedy routes, completion sizes and heights) are computed only if one such
    position is reached. DAG positions: 0 the start, the last the goal, ``heads``/``tails``
    the steps (see ``_tie_dag_closed``).
    """
    g = query.graph
    wts = _WEIGHTS
    with_length = query.objective.kind == "steps"
    cos_tol = query.objective.cos_tol - 1e-12
    m, n_e = len(nodes), len(heads)
    goal = m - 1
    z_list = xyz[:, 2].tolist()
    z_set = set(z_list)
    dz = _exact_scale(list(z_set))
    base = int(min(z_set) * dz)
    z_int = {z: int(z * dz) - base for z in z_set}
    zi = [z_int[z] for z in z_list]
    ids = g.truss.node_ids[nodes].tolist()
    # the steps, numbered by tail (the steps out of x are ostart[x] .. ostart[x] + outdeg[x] - 1,
    # heads in ascending node index), and their (dx, dy, dz, length) by array operations that
    # round as route_metrics' scalar ones
    perm = np.argsort(tails, kind="stable")
    heads, tails = heads[perm], tails[perm]
    outdeg = np.bincount(tails, minlength=m)
    ostart_a = np.cumsum(outdeg) - outdeg
    d = xyz[heads] - xyz[tails]
    sq = d * d
    seg_len = np.sqrt(sq[:, 0] + sq[:, 1] + sq[:, 2])  # (dx*dx + dy*dy) + dz*dz, as route_metrics sums
    if with_length:
        len_list = seg_len.tolist()
        len_set = set(len_list)
        dl = _exact_scale(list(len_set))
        l_int = {x: int(x * dl) for x in len_set}
        li = [l_int[x] for x in len_list]
    else:
        dl, li = 1, [0] * n_e
    head_list = heads.tolist()
    ostart, odeg = ostart_a.tolist(), outdeg.tolist()
    # turn flags of every (step in, step out) pair at a node, in one array pass: the pairs of step e
    # are flags[fp[e]] .. flags[fp[e] + odeg[head] - 1]; the start's (no turn) come last
    k_out = outdeg[heads]
    fp_a = np.cumsum(k_out) - k_out
    pin = np.repeat(np.arange(n_e), k_out)
    pout = np.repeat(ostart_a[heads] - fp_a, k_out) + np.arange(len(pin))
    prod = d[pin] * d[pout]
    flags = ((prod[:, 0] + prod[:, 1] + prod[:, 2]) / (seg_len[pin] * seg_len[pout]) < cos_tol).tolist()
    fp = fp_a.tolist()
    fp_start = len(flags)
    flags += [False] * odeg[0]

    def index_of(n: int, s1: int, s2: int, sl: int, t: int) -> float:
        hsd = math.sqrt((n * s2 - s1 * s1) / (n * n)) / dz  # exact integers, one correctly rounded division
        length = sl / dl if with_length else best_length
        return wts.i * length * 1000 + wts.j * hsd * 1000 + wts.k * t  # Eq. 20

    # positions with one route to the goal, and the sums along it (nodes, heights, squares, lengths
    # after it, turns after it)
    suffix: list[Any] = [None] * m  # (nodes, S1, S2, SL, T) of the one route on, or None
    suffix[goal] = (1, zi[goal], zi[goal] * zi[goal], 0, 0)
    for x in range(m - 2, -1, -1):
        if odeg[x] == 1:
            e = ostart[x]
            y = head_list[e]
            sy = suffix[y]
            if sy is not None:
                z = zi[x]
                suffix[x] = (sy[0] + 1, sy[1] + z, sy[2] + z * z, sy[3] + li[e],
                             sy[4] + flags[fp[e]] if y != goal else 0)  # no turn at the goal
    margin = 10.0 ** (1 - _INDEX_DIGITS)  # above the rounding of the comparison
    upper = math.inf  # the lowest index of a complete route so far
    low = math.inf  # its rounded value
    done: list[tuple[Any, int]] = []  # (prefix chain, position it completes at) of the routes at ``low``
    ranks: Any = None  # the bounds the table needs, made on first use

    def make_bounds() -> tuple[float, list[Any]]:
        """Greedy upper bound and, per step, what the table reads of its head."""
        best_upper = math.inf
        for z_ref in {zi[0], zi[goal]}:  # greedy tied routes that each keep to one height
            x, f_in = 0, fp_start
            n, s1, s2, sl, t = 1, zi[0], zi[0] * zi[0], 0, 0
            while x != goal:
                a = ostart[x]
                j = 0
                if odeg[x] > 1:  # the successor nearest in height, then the smallest index
                    best_d = abs(zi[head_list[a]] - z_ref)
                    for jj in range(1, odeg[x]):
                        dc = abs(zi[head_list[a + jj]] - z_ref)
                        if dc < best_d:
                            j, best_d = jj, dc
                e = a + j
                t += flags[f_in + j]
                x, f_in = head_list[e], fp[e]
                z = zi[x]
                n, s1, s2, sl = n + 1, s1 + z, s2 + z * z, sl + li[e]
            best_upper = min(best_upper, index_of(n, s1, s2, sl, t))
        # most and fewest nodes any completion from a node can still add (the height spread of a
        # prefix can shrink by adding points at its mean, at most to n / (n + m) of its variance),
        # and the heights (scaled) every completion stays within
        more, less = [0] * m, [0] * m
        zlo: list[Any] = zi[:]  # the goal's: its own height (never read)
        zhi = zlo[:]
        for x in range(m - 2, -1, -1):
            mo, le = -1, math.inf
            lo, hi = math.inf, -math.inf
            for v in head_list[ostart[x]:ostart[x] + odeg[x]]:
                mv, lv, z = more[v], less[v], zi[v]
                if mv > mo:
                    mo = mv
                if lv < le:
                    le = lv
                zl, zh = zlo[v], zhi[v]
                lo = min(lo, z, zl)
                hi = max(hi, z, zh)
            more[x], less[x] = 1 + mo, 1 + int(le)
            zlo[x], zhi[x] = lo, hi
        info = [(z * z, lo, hi, zl, zh) for z, lo, hi, zl, zh in zip(zi, less, more, zlo, zhi)]
        return best_upper, info

    def sd_floor(n1: int, s1v: int, s2v: int, lo: int, hi: int, zl: float, zh: float) -> float:
        """Lowest height spread (scaled) any completion of a prefix can reach.

        The m nodes still to come (lo <= m <= hi) lie within [zl, zh]; the spread is least with
        all of them at the prefix mean clamped to that interval: var = var_p n/N + n m d^2 / N^2
        (N = n + m, d = how far the mean lies outside the interval), minimised over m.
        """
        var_p = (n1 * s2v - s1v * s1v) / (n1 * n1)  # exact integers, one rounding
        mean = s1v / n1
        dd = max(zl - mean, mean - zh, 0.0)
        if dd == 0.0 or hi - lo > 8:
            return math.sqrt(max(0.0, var_p * n1 / (n1 + hi)))
        return math.sqrt(max(0.0, min(var_p * n1 / (n1 + k) + n1 * k * dd * dd / (n1 + k) ** 2
                                      for k in range(lo, hi + 1))))

    # state (step in, n, S1, S2, SL) -> (T, id prefix): of two states that differ only in T the one
    # with fewer turns always ends with the lower index (k*T counts 0.1 per turn), so only the
    # fewest turns are kept, and of those the lexicographically smallest prefix
    # a prefix is kept as a chain (last position, chain of the rest): extending it costs O(1), and it
    # is spelled out (ids from the start) only when two candidates for one state tie on turns
    # the state of a position with one route from the start: (step in, n, S1, S2, SL, T, prefix)
    one: list[Any] = [None] * m
    one[0] = (fp_start, 1, zi[0], zi[0] * zi[0], 0, 0, (0, None))
    table: dict[int, dict[tuple, tuple[int, Any]]] = {}
    scale = wts.j * 1000 / dz
    wi, wj, wk = wts.i, wts.j, wts.k
    fixed = None if with_length else wi * best_length * 1000  # Eq. 20's first term, as index_of has it
    sqrt = math.sqrt
    for x in range(goal):  # ascending distance from the start: a topological order of the DAG
        if suffix[x] is not None:
            continue  # states are completed where they enter a single route
        a = ostart[x]
        if count[x] == 1:  # its one state: to single routes and to positions with one route, directly
            f_in, n, s1, s2, sl, t, prefix = one[x]
            rest = []
            for j in range(odeg[x]):
                e_out = a + j
                v = head_list[e_out]
                tj = t + flags[f_in + j]
                sv = suffix[v]
                if sv is not None:  # the route ends along v's one route: its index at once (index_of, inlined)
                    nn, ss1 = n + sv[0], s1 + sv[1]
                    hsd = sqrt((nn * (s2 + sv[2]) - ss1 * ss1) / (nn * nn)) / dz
                    first = wi * ((sl + li[e_out] + sv[3]) / dl) * 1000 if fixed is None else fixed
                    index = first + wj * hsd * 1000 + wk * (tj + sv[4] + (flags[fp[e_out]] if v != goal else 0))
                    if index > upper + margin:
                        continue  # its rounded value is above the lowest one
                    if index < upper:
                        upper = index
                    r = round(index, _INDEX_DIGITS)
                    if r < low:
                        low, done = r, [(prefix, v)]
                    elif r == low:
                        done.append((prefix, v))
                elif count[v] == 1:  # v's one route runs through x
                    zv = zi[v]
                    one[v] = (fp[e_out], n + 1, s1 + zv, s2 + zv * zv, sl + li[e_out], tj, (v, prefix))
                else:
                    rest.append(j)
            if not rest:
                continue
            items = [((f_in, n, s1, s2, sl), (t, prefix))]
            out_js: Any = rest
        else:
            here = table.pop(x, None)
            if not here:
                continue
            items = list(here.items())
            out_js = range(odeg[x])
        for j in out_js:
            e_out = a + j
            v = head_list[e_out]
            zv = zi[v]
            lv = li[e_out]
            sv = suffix[v]
            if sv is not None:  # every state ends along v's one route: its index at once (index_of, inlined)
                tail_t = sv[4] + (flags[fp[e_out]] if v != goal else 0)
                sn, s1_, s2_, sl_ = sv[0], sv[1], sv[2], lv + sv[3]
                for (f_in, n, s1, s2, sl), (t, prefix) in items:
                    n += sn
                    s1 += s1_
                    hsd = sqrt((n * (s2 + s2_) - s1 * s1) / (n * n)) / dz
                    first = wi * ((sl + sl_) / dl) * 1000 if fixed is None else fixed
                    index = first + wj * hsd * 1000 + wk * (t + flags[f_in + j] + tail_t)  # Eq. 20
                    if index > upper + margin:
                        continue  # its rounded value is above the lowest one
                    if index < upper:
                        upper = index
                    r = round(index, _INDEX_DIGITS)
                    if r < low:
                        low, done = r, [(prefix, v)]
                    elif r == low:
                        done.append((prefix, v))
                continue
            if ranks is None:
                greedy, ranks = make_bounds()
                upper = min(upper, greedy)
            zz, lo_m, hi_m, zl_v, zh_v = ranks[v]
            nxt = table.setdefault(v, {})
            bound = upper + margin
            f_out = fp[e_out]
            for (f_in, n, s1, s2, sl), (t, prefix) in items:
                tv = t + flags[f_in + j]
                n1, s1v, s2v, slv = n + 1, s1 + zv, s2 + zz, sl + lv
                lower = wk * tv + scale * sd_floor(n1, s1v, s2v, lo_m, hi_m, zl_v, zh_v)
                lower += wi * 1000 * (slv / dl) if fixed is None else fixed
                if lower > bound:
                    continue
                key = (f_out, n1, s1v, s2v, slv)
                old = nxt.get(key)
                if old is None or tv < old[0] or (tv == old[0] and _spelled((v, prefix), ids) < _spelled(old[1], ids)):
                    nxt[key] = (tv, (v, prefix))
    assert done  # the goal lies on the DAG of shortest routes
    best: tuple[tuple[int, ...], list[int]] | None = None
    for prefix, v in done:
        route = []
        while prefix is not None:
            route.append(prefix[0])
            prefix = prefix[1]
        route.reverse()
        while True:
            route.append(v)
            if v == goal:
                break
            v = head_list[ostart[v]]
        if len(done) == 1:
            return nodes[route].tolist()
        key = itemgetter(*route)(ids)  # routes have two nodes at least: a tuple of ids
        if best is None or key < best[0]:
            best = key, route
    assert best is not None
    return nodes[best[1]].tolist()


def _spelled(chain: Any, ids: list[int]) -> tuple[int, ...]:
    """The ids of a prefix chain (last position, chain of the rest), from the start."""
    out = []
    while chain is not None:
        out.append(ids[chain[0]])
        chain = chain[1]
    return tuple(reversed(out))
