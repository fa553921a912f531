"""Ranking of equal-cost routes: the tied route with the lowest Eq. 20 index, then the smallest node ids.

The tied routes form the shortest-path DAG back from the goal; ``_tie_dag`` spans it
(by reading each node's neighbours), ``_rank_dag``
counts its routes and lists (few) or ranks them by dynamic programming with bounds (many).
"""

from __future__ import annotations

import gc
import math
from typing import Any

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order

from .base import IndexWeights, RouteQuery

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
    # the pass makes a few thousand short-lived containers and no reference cycles: with the cyclic
    # collector on, they would set off its scans (of the whole heap, now and then), which cost
    # more than the pass itself
    collecting = gc.isenabled()
    gc.disable()
    try:
        tol = _tolerance(query)
        if closed is None:
            nodes, heads, tails = _tie_dag_field(query, dist, tol)
        else:
            nodes, heads, tails = _tie_dag_closed(query, dist, closed, tol)
        return _rank_dag(query, nodes, heads, tails)
    finally:
        if collecting:
            gc.enable()


def _tie_dag_closed(query: RouteQuery, dist: list[float], closed: bytearray,
                    tol: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The tie DAG of a heap search, from the rows of its closed nodes in a few array passes.

    The tied predecessors of ``v`` are its closed neighbours ``u`` with ``dist[u] + w(u, v) == dist[v]``
    within the tolerance; the DAG is what reaches the goal along such steps. Returns its nodes
    (graph indices) in ascending distance (then index) and its steps as positions in that list,
    ``heads[e]`` reached from ``tails[e]``, grouped by head in ascending node index and, within a
    head, in the order of its CSR row (ascending index).
    """
    g = query.graph
    indptr, indices = g.indptr, g.indices
    goal = query.goal
    cl = np.frombuffer(closed, dtype=np.bool_)
    cand = np.flatnonzero(cl)
    k = int(np.searchsorted(cand, goal))  # the goal is never closed (the search does not expand it)
    cand = np.insert(cand, k, goal)
    m = len(cand)
    dc = np.array([dist[i] for i in cand.tolist()])
    a = indptr[cand]
    lens = indptr[cand + 1] - a
    rowpos = np.repeat(np.arange(m), lens)
    ent = np.arange(len(rowpos)) + np.repeat(a - (np.cumsum(lens) - lens), lens)
    u = indices[ent]
    sel = cl[u]  # predecessors are closed (so never the goal)
    u, rowpos, ent = u[sel], rowpos[sel], ent[sel]
    pos = np.empty(g.n_nodes, dtype=np.int64)
    pos[cand] = np.arange(m)
    up = pos[u]
    du, dv = dc[up], dc[rowpos]
    w: Any = 1.0 if query.objective.kind == "steps" else g.weights[ent]
    tight = (du + w - dv <= tol) & (dv - du - w <= tol)  # the same float operations as the walk-back
    vp, upp = rowpos[tight], up[tight]
    ip = np.zeros(m + 1, dtype=np.int64)
    np.cumsum(np.bincount(vp, minlength=m), out=ip[1:])
    back = csr_matrix((np.ones(len(vp)), upp, ip), shape=(m, m))
    reached = np.sort(breadth_first_order(back, k, directed=True, return_predecessors=False))
    order = reached[np.argsort(dc[reached], kind="stable")]
    newpos = np.full(m, -1, dtype=np.int64)
    newpos[order] = np.arange(len(order))
    heads = newpos[vp]
    keep = heads >= 0  # a head on the DAG has every tail on it
    return cand[order], heads[keep], newpos[upp[keep]]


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
    first_nodes = [node_list[p] for p in first]
    best_length = math.fsum(math.dist(a, b) for a, b in zip(g.xyz[first_nodes[:-1]].tolist(),
                                                             g.xyz[first_nodes[1:]].tolist()))
    if total <= _ENUMERATE_MAX:
        return _rank_enumerated(query, node_list, preds, best_length), total
    return _rank_tied(query, nodes, heads, tails, best_length), total


def _rank_enumerated(query: RouteQuery, nodes: list[int], preds: list[list[int]], best_length: float) -> list[int]:
    """The few-ties case of ``_rank_tied``: list the tied routes and rank each by the same exact index.

    ``preds``: the tied predecessors of each DAG position (``nodes``: their graph indices; 0 is the start).
    """
    g = query.graph
    wts = IndexWeights()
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


def _rank_tied(query: RouteQuery, nodes: np.ndarray, heads: np.ndarray, tails: np.ndarray,
               best_length: float) -> list[int]:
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
    Same answer as enumerating every tied route. DAG positions: 0 the start, the last the goal,
    ``heads``/``tails`` the steps (see ``_tie_dag_closed``).
    """
    g = query.graph
    wts = IndexWeights()
    with_length = query.objective.kind == "steps"
    cos_tol = query.objective.cos_tol - 1e-12
    m, n_e = len(nodes), len(heads)
    goal = m - 1
    xyz = g.xyz[nodes]
    heights, inv = np.unique(xyz[:, 2], return_inverse=True)
    height_list = heights.tolist()
    dz = _exact_scale(height_list)
    base = int(height_list[0] * dz)
    zu = [int(z * dz) - base for z in height_list]
    zi = [zu[k] for k in inv.tolist()]
    ids = g.truss.node_ids[nodes].tolist()
    # the steps: (dx, dy, dz, length) by array operations that round as route_metrics' scalar ones
    d = xyz[heads] - xyz[tails]
    seg_len = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2])
    if with_length:
        lengths, linv = np.unique(seg_len, return_inverse=True)
        length_list = lengths.tolist()
        dl = _exact_scale(length_list)
        lu = [int(x * dl) for x in length_list]
        li = [lu[k] for k in linv.tolist()]
    else:
        dl, li = 1, [0] * n_e
    # successors of each position (step ids, grouped by tail, heads in ascending node index)
    out = np.argsort(tails, kind="stable")
    outdeg = np.bincount(tails, minlength=m)
    ostart = np.cumsum(outdeg) - outdeg
    out_list = out.tolist()
    bounds_o = np.cumsum(outdeg).tolist()
    succ = [out_list[a - k:a] for a, k in zip(bounds_o, outdeg.tolist())]
    head_list = heads.tolist()
    # turn flags of every (step in, step out) pair at a node, in one array pass
    k_out = outdeg[heads]
    pin = np.repeat(np.arange(n_e), k_out)
    first_pair = np.cumsum(k_out) - k_out
    pout = out[np.repeat(ostart[heads] - first_pair, k_out) + np.arange(len(pin))]
    a_, b_ = d[pin], d[pout]
    dot = a_[:, 0] * b_[:, 0] + a_[:, 1] * b_[:, 1] + a_[:, 2] * b_[:, 2]
    flag_list = (dot / (seg_len[pin] * seg_len[pout]) < cos_tol).astype(np.int64).tolist()
    ends = np.cumsum(k_out).tolist()
    turn = [flag_list[a - k:a] for a, k in zip(ends, k_out.tolist())]
    turn.append([0] * len(succ[0]))  # step in -1: the start, no turn there

    def index_of(n: int, s1: int, s2: int, sl: int, t: int) -> float:
        hsd = math.sqrt((n * s2 - s1 * s1) / (n * n)) / dz  # exact integers, one correctly rounded division
        length = sl / dl if with_length else best_length
        return wts.i * length * 1000 + wts.j * hsd * 1000 + wts.k * t  # Eq. 20

    # branch and bound: an upper bound from a few greedy tied routes (each keeps to one height)
    upper = math.inf
    for z_ref in {zi[0], zi[goal]}:
        x, e_in = 0, -1
        n, s1, s2, sl, t = 1, zi[0], zi[0] * zi[0], 0, 0
        while x != goal:
            cands = succ[x]
            j = 0
            if len(cands) > 1:  # the successor nearest in height, then the smallest index
                best_d = abs(zi[head_list[cands[0]]] - z_ref)
                for jj in range(1, len(cands)):
                    dc = abs(zi[head_list[cands[jj]]] - z_ref)
                    if dc < best_d:
                        j, best_d = jj, dc
            e = cands[j]
            t += turn[e_in][j]
            x, e_in = head_list[e], e
            z = zi[x]
            n, s1, s2, sl = n + 1, s1 + z, s2 + z * z, sl + li[e]
        upper = min(upper, index_of(n, s1, s2, sl, t))
    bound = upper + 10.0 ** (1 - _INDEX_DIGITS)  # a margin above the rounding of the comparison
    # most and fewest nodes any completion from a node can still add (an upper bound: the height
    # spread of a prefix can shrink by adding points at its mean, at most to n / (n + m) of its
    # variance), and the heights (scaled) every completion stays within
    inf = math.inf
    more, less = [0] * m, [0] * m
    zlo, zhi = zi[:], zi[:]
    for x in range(m - 2, -1, -1):
        mo, le = -1, inf
        lo, hi = inf, -inf
        for e in succ[x]:
            v = head_list[e]
            mv, lv, z = more[v], less[v], zi[v]
            if mv > mo:
                mo = mv
            if lv < le:
                le = lv
            zl, zh = zlo[v], zhi[v]
            if z < lo:
                lo = z
            if zl < lo:
                lo = zl
            if z > hi:
                hi = z
            if zh > hi:
                hi = zh
        more[x], less[x] = 1 + mo, 1 + int(le)
        zlo[x], zhi[x] = lo, hi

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

    # what the DP reads of each step's head: height (scaled) and square, id, completion sizes and heights
    info = [(head_list[e], zi[v], zi[v] * zi[v], ids[v], less[v], more[v], zlo[v], zhi[v], li[e])
            for e, v in enumerate(head_list)]
    # state (step in, n, S1, S2, SL) -> (T, id prefix): of two states that differ only in T the one
    # with fewer turns always ends with the lower index (k*T counts 0.1 per turn), so only the
    # fewest turns are kept, and of those the lexicographically smallest prefix
    # a prefix is kept as a chain (last id, chain of the rest): extending it costs O(1), and it is
    # spelled out (ids from the start) only when two candidates for one state tie on turns
    states: list[Any] = [{} for _ in range(m)]
    states[0][(-1, 1, zi[0], zi[0] ** 2, 0)] = (0, (ids[0], None))
    scale = wts.j * 1000 / dz
    wk, wi = wts.k, wts.i * 1000
    length_term = None if with_length else wi * best_length
    sqrt = math.sqrt
    for x in range(goal):  # ascending distance from the start: a topological order of the DAG
        here = states[x]
        states[x] = None
        if not here:
            continue
        items = list(here.items())
        for j, e_out in enumerate(succ[x]):
            v, zv, zz, idv, lo_m, hi_m, zl_v, zh_v, lv = info[e_out]
            nxt = states[v]
            for (e_in, n, s1, s2, sl), (t, prefix) in items:
                tv = t + turn[e_in][j]
                n1, s1v, s2v, slv = n + 1, s1 + zv, s2 + zz, sl + lv
                # sd_floor(n1, s1v, s2v, v), inlined where it has one or no m to consider
                var_p = (n1 * s2v - s1v * s1v) / (n1 * n1)
                if hi_m == 0:
                    sd = sqrt(var_p) if var_p > 0.0 else 0.0
                else:
                    mean = s1v / n1
                    dd = zl_v - mean
                    ee = mean - zh_v
                    if ee > dd:
                        dd = ee
                    if dd <= 0.0 or hi_m - lo_m > 8:
                        y = var_p * n1 / (n1 + hi_m)
                        sd = sqrt(y) if y > 0.0 else 0.0
                    elif lo_m == hi_m:
                        y = var_p * n1 / (n1 + lo_m) + n1 * lo_m * dd * dd / (n1 + lo_m) ** 2
                        sd = sqrt(y) if y > 0.0 else 0.0
                    else:
                        sd = sd_floor(n1, s1v, s2v, v)
                lower = wk * tv + scale * sd
                lower += wi * (slv / dl) if length_term is None else length_term
                if lower > bound:
                    continue
                key = (e_out, n1, s1v, s2v, slv)
                old = nxt.get(key)
                if old is None or tv < old[0] or (tv == old[0] and _spelled((idv, prefix)) < _spelled(old[1])):
                    nxt[key] = (tv, (idv, prefix))
    ranked = [(round(index_of(n, s1, s2, sl, t), _INDEX_DIGITS), prefix)
              for (_, n, s1, s2, sl), (t, prefix) in states[goal].items()]
    assert ranked  # the goal lies on the DAG of shortest routes
    low = min(r[0] for r in ranked)
    best = min(_spelled(prefix) for index, prefix in ranked if index == low)
    node_of_id = dict(zip(ids, nodes.tolist()))  # ids are unique: every DAG node has its own
    return [node_of_id[nid] for nid in best]


def _spelled(chain: Any) -> tuple[int, ...]:
    """The ids of a prefix chain (last id, chain of the rest), from the start."""
    out = []
    while chain is not None:
        out.append(chain[0])
        chain = chain[1]
    return tuple(reversed(out))
