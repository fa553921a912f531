"""Lower bounds on an assembly's makespan."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..mission.timeline import BANNED, INF
from .legs import Structure
from .problem import AssemblyProblem, NewMember, _pair
from .relay import RelayGeometry

if TYPE_CHECKING:
    from .sequence import AssemblyOptions


def lower_bound(problem: AssemblyProblem, members: list[NewMember], o: AssemblyOptions, reach: float, vmax: float,
                base: frozenset[int]) -> dict[str, float]:
    """Lower bounds (s) on the makespan under the same duration model, on the target's step graph
    (more ball heads never lengthen a shortest route), with no other robot in the way:

    * ``work``: every member costs at least pick + install + the shortest trip depot -> a stand of it and
      back; each robot skips one trip back: ``(sum - k * longest trip back) / k``;
    * ``depot``: visits to the one depot are serial, each holding it for the pick and the first swing
      away from it (that swing pivots on the depot), and the last member is still to be seated;
    * ``chain``: a ball head ``d`` installs away from the base needs ``d`` seatings one after another.
    """
    target, depot = problem.target, problem.depot
    nodes = frozenset(int(n) for n in target.node_ids.tolist())
    st = Structure(target, nodes, [_pair(e) for e in target.struts.tolist()], reach, vmax)
    pos = {int(i): target.xyz[k] for k, i in enumerate(target.node_ids)}
    present = set(problem.start.node_ids.tolist())
    k = len(problem.robot_starts)
    total, back_max, go_min = 0.0, 0.0, INF
    for m in members:
        stands = [s for s in st.ids if s not in (m.a, m.b, depot.node)
                  and max(np.linalg.norm(pos[s] - pos[m.a]), np.linalg.norm(pos[s] - pos[m.b])) <= reach + 1e-9]
        go = min((st.travel(depot.node, s) for s in stands), default=INF)
        back = min((st.travel(s, depot.node) for s in stands), default=INF)
        if go >= INF:
            go = back = 0.0
        total += o.pick_s + o.install_s + go + back
        back_max = max(back_max, back)
        go_min = min(go_min, go)
    go_min = 0.0 if go_min >= INF else go_min
    work = max(0.0, total / k - back_max) if members else 0.0
    # the depot is one ball head: a visit holds it from the pick until the first swing away from it ends
    # (that swing pivots on it; the stand is never the depot)
    s_dep = st.space.state(None, st.idx[depot.node])
    leave = min((st.model.slot(k) for k, _, _ in st.space.successors(s_dep)), default=0.0)
    leave = 0.0 if leave >= BANNED else leave
    depot_b = len(members) * (o.pick_s + leave) + o.install_s if members else 0.0
    # depth of each new ball head: installs needed from the present structure (BFS over target struts)
    depth = _install_depth(members, present)
    dmax = max(depth.values(), default=0)
    chain = (o.pick_s + go_min + dmax * o.install_s) if dmax > 0 else 0.0
    if members and dmax == 0:
        chain = o.pick_s + go_min + o.install_s
    return {"bound": max(work, depot_b, chain), "work": work, "depot": depot_b, "chain": chain}


def relay_lower_bound(problem: AssemblyProblem, members: list[NewMember], o: AssemblyOptions, reach: float,
                      vmax: float, geo: RelayGeometry, min_len: int = 1) -> dict[str, float]:
    """Lower bounds (s) on the makespan of installing ``members`` by relays (no robot steps while it holds
    one), on the target's ball heads and step graph (more ball heads never lengthen a route nor a chain):

    * ``work``: member ``m`` keeps robots busy at least pick + install + 2 x handover x (h(m) - 1), h(m)
      the fewest stands of any chain to a stand of it (at least ``min_len``); the team shares it:
      ``sum / robots``;
    * ``depot``: no pick before a robot reaches a pick stand (``first``, the fastest from the starts),
      the picks at the one rack are serial, and after the last one its member still needs its
      handovers and its install;
    * ``chain``: ``first`` + pick + the fewest handovers + depth x install (a ball head ``d`` installs
      away from the base needs ``d`` seatings one after another).
    """
    target, depot = problem.target, problem.depot
    nodes = frozenset(int(n) for n in target.node_ids.tolist())
    st = Structure(target, nodes, [_pair(e) for e in target.struts.tolist()], reach, vmax)
    pos = geo.pos
    k = len(problem.robot_starts)
    if not members:
        return {"bound": 0.0, "work": 0.0, "depot": 0.0, "chain": 0.0}
    hops = []
    for m in members:
        ins = {s for s in nodes if s not in (m.a, m.b, depot.node)
               and max(np.linalg.norm(pos[s] - pos[m.a]), np.linalg.norm(pos[s] - pos[m.b])) <= reach + 1e-9}
        h = geo.hops_needed(nodes, {m.a, m.b}, ins, min_len)
        hops.append(min_len if h is None else h)
    total = sum(o.pick_s + o.install_s + 2.0 * o.handover_s * (h - 1) for h in hops)
    work = total / k
    first = min((0.0 if s in geo.pick else min((st.travel(s, p) for p in geo.pick if p in st.idx), default=INF))
                for s in problem.robot_starts)
    first = 0.0 if first >= INF else first
    after_last = min(o.handover_s * (h - 1) + o.install_s for h in hops)
    depot_b = first + len(members) * o.pick_s + after_last
    present = set(problem.start.node_ids.tolist())
    depth = _install_depth(members, present)
    dmax = max(1, max(depth.values(), default=0))
    chain = first + o.pick_s + o.handover_s * (min(hops) - 1) + dmax * o.install_s
    return {"bound": max(work, depot_b, chain), "work": work, "depot": depot_b, "chain": chain}


def _install_depth(members: Any, present: Any) -> dict[int, int]:
    """Installs needed to bring each ball head in place from ``present`` (BFS over the new members)."""
    adj: dict[int, set[int]] = {}
    for a, b in (m.key for m in members):
        adj.setdefault(a, set()).add(b)
        adj.setdefault(b, set()).add(a)
    depth = {n: 0 for n in present}
    frontier = list(present)
    while frontier:
        nxt = []
        for n in frontier:
            for v in adj.get(n, ()):
                if v not in depth:
                    depth[v] = depth[n] + 1
                    nxt.append(v)
        frontier = nxt
    return depth
