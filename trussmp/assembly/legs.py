"""Robots' legs over one structure in place: step graph, states, swing slots and SIPP of the mission layer."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..mission.sipp import Constraints, Sipp
from ..mission.timeline import BANNED, INF, DurationModel, Heuristic, StateSpace
from ..steps import build_step_graph
from ..truss import Truss

if TYPE_CHECKING:
    from .sequence import AssemblyOptions


class Structure:
    """Step graph, state space, duration model and SIPP of one set of ball heads in place (cached)."""

    def __init__(self, target: Truss, nodes: frozenset[int], struts: list[tuple[int, int]], reach: float,
                 vmax: float) -> None:
        ids = np.array(sorted(nodes), dtype=np.int64)
        xyz = target.xyz[target.indices(ids)]
        st = np.array(struts, dtype=np.int64).reshape(-1, 2)
        self.truss = Truss(ids, xyz, st, target.node_radius, target.strut_radius, target.obstacles,
                           frozenset(b for b in target.blocked_nodes if b in nodes), name=target.name)
        self.graph = build_step_graph(self.truss, 0.0, reach)
        self.space = StateSpace(self.graph)
        self.model = DurationModel(self.space, vmax)
        self.h = Heuristic(self.space, self.model)
        self.sipp = Sipp(self.space, self.model, self.h)
        self.ids = ids.tolist()
        self.idx = {n: i for i, n in enumerate(self.ids)}

    def travel(self, a: int, b: int) -> float:
        """Time (s) from docked on ``a`` (other gripper free) to docked on ``b``, no other robot."""
        if a == b:
            return 0.0
        v = self.h.to_goal(self.idx[b])[self.space.state(None, self.idx[a])]
        return INF if v >= BANNED else float(v)


def intervals_to_cons(res: dict[int, list[tuple[float, float, str]]], me: str, t0: float,
                       idx: dict[int, int]) -> Constraints:
    cons = Constraints()
    for node, ivs in res.items():
        if node not in idx:
            continue
        for a, b, who in ivs:
            if who != me and b > t0 + 1e-9:
                cons.forbid_node(idx[node], max(0.0, a - t0), b - t0 if b < INF else INF)
    return cons


def plan_legs(st: Structure, me: str, x: int, depot: int, stand: int, t0: float,
               res: dict[int, list[tuple[float, float, str]]], o: AssemblyOptions, stats: dict[str, int],
               earliest: Any) -> tuple | None:
    """Two SIPP legs (x -> depot, pick, depot -> stand) from t0 and the install slot; None if none is found.

    SIPP keeps each leg's goal free of the other robots for good, so the robot may wait at the
    stand until ``earliest(arrival)`` lets the member seat.
    """
    legs: list[tuple[tuple[list[int], float, float], dict[int, list[tuple[float, float]]]]] = []
    t = t0
    pick = (t0, t0)
    for frm, goal in ((x, depot), (depot, stand)):
        leg = plan_leg(st, me, frm, goal, t, res, o, stats)
        if leg is None:
            return None
        nodes, t_arr, occ = leg
        legs.append(((nodes, t, t_arr), occ))
        if goal == depot and len(legs) == 1:
            pick = (t_arr, t_arr + o.pick_s)
            t = pick[1]
    start = earliest(legs[-1][0][2])
    if start is None:
        return None
    return legs, pick, (start, start + o.install_s)


def plan_leg(st: Structure, me: str, frm: int, goal: int, t: float, res: dict[int, list[tuple[float, float, str]]],
             o: AssemblyOptions, stats: dict[str, int]) -> tuple[list[int], float, dict[int, list]] | None:
    """One empty-handed SIPP leg ``frm`` -> ``goal`` from time ``t`` against every ball head another robot grips
    (``res``); (nodes, arrival, occupancy on the common clock) or None. The goal stays free for good."""
    if frm == goal:
        return [goal], t, {}
    cons = intervals_to_cons(res, me, t, st.idx)
    stats["sipp_calls"] += 1
    r = st.sipp.plan(st.idx[frm], st.idx[goal], cons, max_expansions=o.sipp_expansions)
    if r.route is None:
        return None
    t_arr = t + r.route.finish
    occ = {st.ids[v]: [(lo + t, min(hi + t, t_arr)) for lo, hi in iv if lo + t < t_arr]
           for v, iv in r.route.occupancy().items()}
    return [st.ids[v] for v in r.route.nodes], t_arr, occ


def earliest_seat(key: tuple[int, int], seat_nodes: tuple[int, ...], t_arr: float, ready: dict[int, float],
                  committed: list, hits: Any, resv: dict[int, list[tuple[float, float, str]]], me: str,
                  install_s: float, ignore: tuple[str, ...] = ()) -> float | None:
    """When a member may seat, arriving at ``t_arr``: its ball heads in place (``ready``), no member seating
    later than that finding it in their path (``hits(sweep, key)``), and no other robot (but ``me`` and
    the owners in ``ignore``) gripping a ball head it seats on during the install; None if never."""
    s = max([t_arr] + [ready[n] for n in seat_nodes])
    for _ in range(10_000):
        s2 = s
        for _m2, sw2, end2 in committed:
            if end2 > s2 and hits(sw2, key) is not None:
                s2 = max(s2, end2)
        for n in seat_nodes:
            for lo, hi, who in sorted(resv.get(n, [])):
                if who != me and who not in ignore and lo < s2 + install_s - 1e-9 and hi > s2 + 1e-9:
                    s2 = hi
        if s2 >= INF:
            return None
        if s2 <= s + 1e-9:
            return s2
        s = s2
    return None
