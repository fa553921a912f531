"""Conflict-based search over robots in continuous time (CCBS), and prioritised planning.

High level (Andreychuk et al., "Multi-agent pathfinding with continuous time"): a
constraint tree, best-first on the sum of the robots' finish times. A node holds one
set of constraints and one SIPP plan per robot. Evaluating a node:

1. route level: two robots gripping one ball head at overlapping times (exact, from
   the timed routes) is a conflict;
2. motion level: every robot's route is refined (cached per route) and put on the
   common clock; a refined swing longer than its planned slot updates the duration
   model and the robot is planned again; a step the robot cannot make is banned;
3. moving obstacles: FCL checks of each robot against each moving obstacle, a conflict
   constrains that robot only;
4. robot-robot: FCL checks of every pair at common times (every sample and between).

The earliest conflict splits the node in two, each child constraining one of the two
robots (:func:`constraint_for`): a ball head forbidden while the other holds it, a
swing that may not start within the unsafe interval (found by shifting the swing
until it clears the other robot's action), or a state that may not be held while the
other robot's action sweeps through it. A node without conflicts is the plan. The
search counts expanded nodes (``budget``) and SIPP works under a time ``horizon``: an
open list that runs empty means no plan exists under these constraints within the
horizon; a spent budget says so.

Robots are handled in a canonical order (by start node, goal node, robot file), never
by their listing order or names, so listing order changes nothing but names.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .bodies import FOREVER, Body, TrajectoryBody, collisions
from .motion import Failed, Placed, Refined, place, slot_shortfalls
from .sipp import Constraints
from .timeline import BANNED, INF, TimedRoute

log = logging.getLogger(__name__)

SHIFT_STEP_S = 0.5
MAX_SHIFTS = 8
_PAD = 0.05


@dataclass
class Agent:
    """One robot of the mission as the search sees it (indices are truss node indices)."""

    name: str
    start: int
    goal: int
    ctx: Any  # planner.RobotContext: robot, scene, refiner, space, model, heuristic, sipp
    key: tuple = ()


@dataclass
class Conflict:
    kind: str  # "ball head", "robots", "obstacle"
    t: float
    agents: tuple[int, ...]
    node: int | None = None
    other: str | None = None  # obstacle name
    detail: str = ""


@dataclass
class Stats:
    expansions: int = 0
    generated: int = 0
    sipp_calls: int = 0
    sipp_expansions: int = 0
    route_time_s: float = 0.0
    motion_time_s: float = 0.0
    replans_for_durations: int = 0
    banned_steps: list[str] = field(default_factory=list)


@dataclass
class Node:
    cons: list[Constraints]
    routes: list[TimedRoute]
    history: list[dict] = field(default_factory=list)
    cost: float = 0.0

    def recost(self) -> None:
        self.cost = float(sum(r.finish for r in self.routes))


@dataclass
class SearchResult:
    status: str  # FOUND, NO_PLAN, BUDGET, NO_MOTION
    routes: list[TimedRoute] | None = None
    placed: list[Placed] | None = None
    history: list[dict] = field(default_factory=list)
    message: str = ""
    orders_tried: int = 1


class Search:
    """Shared machinery of CCBS and prioritised planning over one mission."""

    def __init__(self, agents: list[Agent], shared: Constraints, obstacles: list[Body], horizon: float,
                 margin: float, resolution: float = 0.01, sipp_budget: int = 200_000) -> None:
        self.agents, self.shared, self.obstacles = agents, shared, obstacles
        self.horizon, self.margin, self.resolution = horizon, margin, resolution
        self.sipp_budget = sipp_budget
        self.stats = Stats()
        self.last_reason = ""
        # a robot's placed trajectory and the pair checks of two of them are reused across the
        # constraint tree (a child differs from its parent in one robot)
        self.placed_cache: dict[tuple, Placed] = {}
        self.pair_cache: dict[tuple, Conflict | None] = {}
        self.obstacle_cache: dict[tuple, tuple[Conflict, Body] | None] = {}

    # ---- low level --------------------------------------------------------------------
    def plan_one(self, i: int, cons: Constraints) -> TimedRoute | None:
        a = self.agents[i]
        t0 = time.perf_counter()
        res = a.ctx.sipp.plan(a.start, a.goal, cons, self.horizon, self.sipp_budget)
        self.stats.route_time_s += time.perf_counter() - t0
        self.stats.sipp_calls += 1
        self.stats.sipp_expansions += res.expansions
        if res.route is None:
            self.last_reason = f"{a.name}: {res.reason}"
        return res.route

    @staticmethod
    def key(i: int, route: TimedRoute) -> tuple:
        return (i, tuple(route.nodes), tuple((s.t0, s.t1) for s in route.swings))

    def ids(self, i: int, route: TimedRoute) -> tuple[int, ...]:
        ids = self.agents[i].ctx.truss.node_ids
        return tuple(int(ids[v]) for v in route.nodes)

    def realise(self, i: int, route: TimedRoute) -> Placed | Failed | str:
        """The placed trajectory, a :class:`Failed` refinement (the step is banned), or
        ``"durations"`` if a refined swing outgrew its slot (the model learnt it)."""
        a = self.agents[i]
        t0 = time.perf_counter()
        try:
            ref = a.ctx.refiner.refine(self.ids(i, route))
            if isinstance(ref, Failed):
                truss = a.ctx.truss
                h, g = truss.index(ref.holding), truss.index(ref.target)
                pos = next((m for m, sw in enumerate(route.swings) if sw.c == h and sw.n == g), None)
                model = a.ctx.model
                k = route.swings[pos].transition if pos is not None else None
                prev = route.swings[pos - 1].transition if pos else None
                if k is not None and k in model.protected and prev is not None and prev not in model.protected:
                    # a swing made before fails after another way in: that way in is what failed
                    model.ban_exact(prev)
                    self.stats.banned_steps.append(f"{ref.reason} (after the swing before it; that one banned)")
                elif k is not None and model.slot(k) < BANNED:
                    n = model.ban(k)
                    self.stats.banned_steps.append(f"{ref.reason} (and {n - 1} swings like it)")
                ban_twins(a.ctx)
                return ref
            changed = False
            for sw, actual in zip(route.swings, ref.slots):
                changed |= a.ctx.model.learn(sw.transition, actual)
            if changed or slot_shortfalls(route, ref):
                self.stats.replans_for_durations += 1
                return "durations"
            key = self.key(i, route)
            hit = self.placed_cache.get(key)
            if hit is None:
                hit = self.placed_cache[key] = place(a.name, route, ref)
            return hit
        finally:
            self.stats.motion_time_s += time.perf_counter() - t0

    # ---- conflicts ----------------------------------------------------------------------
    def ball_head_conflict(self, routes: list[TimedRoute], only: int | None = None,
                           others: list[int] | None = None) -> Conflict | None:
        occ = [r.occupancy() for r in routes]
        best: Conflict | None = None
        idx = range(len(routes))
        pairs = [(i, j) for i in idx for j in idx if i < j] if only is None else \
            [(only, j) for j in (others or [])]
        for i, j in pairs:
            for v in sorted(set(occ[i]) & set(occ[j])):
                for a0, a1 in occ[i][v]:
                    for b0, b1 in occ[j][v]:
                        lo, hi = max(a0, b0), min(a1, b1)
                        if hi > lo + 1e-9 and (best is None or lo < best.t - 1e-9):
                            best = Conflict("ball head", lo, (i, j), node=v)
        return best

    def body(self, i: int, p: Placed) -> TrajectoryBody:
        return p.body(self.agents[i].ctx.robot, self.margin)

    def obstacle_conflict(self, i: int, p: Placed) -> tuple[Conflict, Body] | None:
        key = self.key(i, p.timed)
        if key in self.obstacle_cache:
            return self.obstacle_cache[key]
        t0 = time.perf_counter()
        best = None
        for ob in self.obstacles:
            hits = collisions(self.body(i, p), ob, resolution=self.resolution)
            if hits and (best is None or hits[0].t < best[0].t):
                best = (Conflict("obstacle", hits[0].t, (i,), other=ob.name), ob)
        self.obstacle_cache[key] = best
        self.stats.motion_time_s += time.perf_counter() - t0
        return best

    def robot_conflict(self, placed: list[Placed], pairs: list[tuple[int, int]]) -> Conflict | None:
        """The earliest collision of any of ``pairs`` (each pair's first collision is cached)."""
        t0 = time.perf_counter()
        best: Conflict | None = None
        for i, j in pairs:
            key = (self.key(i, placed[i].timed), self.key(j, placed[j].timed))
            if key not in self.pair_cache:
                hits = collisions(self.body(i, placed[i]), self.body(j, placed[j]), 0.0, FOREVER, self.resolution)
                c = None
                if hits:
                    si = self.agents[i].ctx.robot.collision_shapes()[hits[0].shape_a].link
                    sj = self.agents[j].ctx.robot.collision_shapes()[hits[0].shape_b].link
                    c = Conflict("robots", hits[0].t, (i, j), detail=f"{si} <-> {sj}")
                self.pair_cache[key] = c
            c = self.pair_cache[key]
            if c is not None and (best is None or c.t < best.t - 1e-9):
                best = c
        self.stats.motion_time_s += time.perf_counter() - t0
        return best

    # ---- constraints ----------------------------------------------------------------------
    def _window(self, p: Placed, t: float) -> tuple[str, int, float, float]:
        kind, k = p.segment_at(t)
        if kind == "swing":
            sw = p.timed.swings[k - 1]
            return kind, k, sw.t0, sw.t1
        st = p.timed.states()[k]
        return kind, k, st[3], st[4]

    def _segment_body(self, i: int, p: Placed, w0: float, w1: float, shift: float = 0.0) -> TrajectoryBody:
        b = self.body(i, p)
        lo = max(int(np.searchsorted(b.times, w0, side="right")) - 1, 0)
        hi = min(int(np.searchsorted(b.times, min(w1, b.times[-1]), side="left")), len(b.times) - 1)
        sl = slice(lo, hi + 1)
        return TrajectoryBody(b.name, b.robot, b.times[sl] + shift, b.q[sl], b.stance[sl.start:sl.stop],
                              b.base[sl], self.margin, b.sample_poses[sl])

    def _other(self, j: int | None, pj: Placed | Body, t: float) -> tuple[Body, float, float, bool]:
        """The other side's segment at time ``t``: (body, from, until, moving?)."""
        if j is None:  # a keyframed obstacle
            ob = pj
            assert isinstance(ob, Body)
            span0, span1 = float(ob.times[0]), float(ob.times[-1])
            if t < span0:
                return ob, 0.0, span0, False
            if t <= span1 and span1 > span0:
                return ob, span0, span1, True
            return ob, span1, INF, False
        assert isinstance(pj, Placed)
        kind, _, w0, w1 = self._window(pj, t)
        return self._segment_body(j, pj, w0, w1), w0, w1, kind == "swing"

    def constraint_for(self, i: int, pi: Placed, j: int | None, pj: Placed | Body, t: float,
                       cons: Constraints) -> dict:
        """Add to ``cons`` (robot i's) the constraint that resolves robot i's side of a geometric
        conflict at time ``t`` with robot j (or an obstacle); returns a description."""
        t_start = time.perf_counter()
        try:
            return self._constraint_for(i, pi, j, pj, t, cons)
        finally:
            self.stats.motion_time_s += time.perf_counter() - t_start

    def _constraint_for(self, i: int, pi: Placed, j: int | None, pj: Placed | Body, t: float,
                        cons: Constraints) -> dict:
        kind, k, w0, w1 = self._window(pi, t)
        other, o0, o1, o_moving = self._other(j, pj, t)
        res = self.resolution
        if kind == "swing":
            sw = pi.timed.swings[k - 1]
            delta: float | None
            if not o_moving:
                delta = (o1 - t) if o1 < INF else INF
            elif j is not None:
                # two swings that meet: this one waits until the other's swing is over. A smallest
                # clearing shift would be met by the other robot shifting too, and the two would chase
                # each other in small steps through the constraint tree
                delta = o1 - w0
            else:
                delta = None
                for m in range(MAX_SHIFTS):
                    d = SHIFT_STEP_S * 2**m
                    if w0 + d >= o1:
                        delta = o1 - w0
                        break
                    seg = self._segment_body(i, pi, w0, w1, d)
                    if not collisions(seg, other, max(w0 + d, o0), min(w1 + d, o1), res):
                        delta = d
                        break
                if delta is None:
                    delta = (o1 - w0) if o1 < INF else INF
            shift = max(delta, SHIFT_STEP_S)
            cons.forbid_start(sw.state_from, sw.n, w0, w0 + shift)
            return {"type": "swing start", "swing": k, "from": w0, "until": w0 + shift}
        state = pi.timed.states()[k][0]
        if o_moving and j is not None:
            # the other robot's whole swing: a robot docked where a swing sweeps through is in the way
            # of all of it (only the hit span would be resolved again and again in small steps, each
            # arrival a little later colliding once more)
            lo, hi = o0, o1
        elif o_moving:
            b = self.body(i, pi)
            idx = b.sample_poses.shape[0] - 1 if k == len(pi.timed.states()) - 1 else \
                max(int(np.searchsorted(b.times, w0, side="right")) - 1, 0)
            pose_body = TrajectoryBody(b.name, b.robot, [0.0], b.q[idx:idx + 1], b.stance[idx:idx + 1],
                                       b.base[idx:idx + 1], self.margin, b.sample_poses[idx:idx + 1])
            hits = collisions(pose_body, other, o0, o1, res, first=False)
            lo = min((h.t for h in hits), default=t) - _PAD
            hi = max((h.t for h in hits), default=t) + _PAD
        else:
            lo, hi = o0, o1
        lo, hi = max(0.0, min(lo, t)), max(hi, t + _PAD)
        cons.forbid_state(state, lo, hi)
        return {"type": "state", "state_index": k, "from": lo, "until": hi}


def ban_twins(ctx: Any) -> int:
    """Remove from the duration model every step whose local context failed (twins included)."""
    pairs = ctx.refiner.new_twin_failures()
    ctx.model.ban_steps(pairs)
    return len(pairs)


# ---- CCBS -------------------------------------------------------------------------------------
def _describe(search: Search, c: Conflict) -> dict:
    names = [search.agents[i].name for i in c.agents]
    d: dict[str, Any] = {"kind": c.kind, "t": round(c.t, 6), "robots": names}
    if c.node is not None:
        d["node"] = int(search.agents[c.agents[0]].ctx.truss.node_ids[c.node])
    if c.other is not None:
        d["obstacle"] = c.other
    if c.detail:
        d["shapes"] = c.detail
    return d


def _evaluate(search: Search, node: Node, check_robots: bool = True) -> tuple[str, Any]:
    """("replanned", None) if node changed and must be re-queued; ("infeasible", reason);
    ("conflict", (Conflict, placed, obstacle body)); ("solution", placed)."""
    c = search.ball_head_conflict(node.routes)
    if c is not None:
        return "conflict", (c, None, None)
    placed: list[Placed] = []
    for i, r in enumerate(node.routes):
        out = search.realise(i, r)
        if not isinstance(out, Placed):
            nr = search.plan_one(i, node.cons[i])
            if nr is None:
                return "infeasible", search.last_reason
            node.routes[i] = nr
            node.recost()
            return "replanned", None
        placed.append(out)
    for i, p in enumerate(placed):
        oc = search.obstacle_conflict(i, p)
        if oc is not None:
            conflict, ob = oc
            cons = node.cons[i].copy()
            desc = search.constraint_for(i, p, None, ob, conflict.t, cons)
            nr = search.plan_one(i, cons)
            if nr is None:
                return "infeasible", search.last_reason
            node.cons[i] = cons
            node.routes[i] = nr
            node.history = [*node.history, _describe(search, conflict) | {"constrained": search.agents[i].name,
                                                                         "constraint": desc}]
            node.recost()
            return "replanned", None
    if check_robots:
        n = len(placed)
        c = search.robot_conflict(placed, [(i, j) for i in range(n) for j in range(i + 1, n)])
        if c is not None:
            return "conflict", (c, placed, None)
    return "solution", placed


def _pop(open_list: list, w: float) -> Node:
    """Focal search (as in ECBS): among open nodes of cost <= w x the least open cost, the one with
    the most constraints (closest to a plan: depth first), then the cheapest, then the oldest.
    w = 1 is plain best-first."""
    fmin = min(e[0] for e in open_list)
    bound = w * fmin + 1e-9
    k = min(range(len(open_list)), key=lambda i: (open_list[i][0] > bound, -open_list[i][1] if w > 1 else 0,
                                                   open_list[i][0], open_list[i][2]))
    return open_list.pop(k)[3]


def ccbs(search: Search, budget: int, root_routes: list[TimedRoute] | None = None,
         suboptimality: float = 1.0, upper: float = INF) -> SearchResult:
    """Conflict-based search; ``budget`` = constraint-tree nodes expanded. ``suboptimality`` w >= 1:
    focal search, the plan's sum of durations is within w x the least cost still open (under the
    duration model); w = 1 is best-first (optimal under the model, often far more expansions: every
    node cheaper than the plan is expanded, and delays grow in small steps). ``upper``: the cost of
    a plan in hand; nodes that cost as much are dropped (status ``BOUND`` when none cheaper is left)."""
    n = len(search.agents)
    cons = [Constraints() for _ in range(n)]
    routes = root_routes
    if routes is None:
        routes = []
        for i in range(n):
            r = search.plan_one(i, cons[i])
            if r is None:
                return SearchResult("NO_MOTION", message=search.last_reason)
            routes.append(r)
    root = Node(cons, list(routes))
    root.recost()
    counter = 0
    heap: list = [(root.cost, 0, counter, root)]
    last: Conflict | None = None
    pruned = 0
    while heap:
        node = _pop(heap, suboptimality)
        verdict, info = _evaluate(search, node)
        if verdict == "replanned":
            counter += 1
            heap.append((node.cost, len(node.history), counter, node))
            continue
        if verdict == "infeasible":
            continue
        if verdict == "solution":
            return SearchResult("FOUND", node.routes, info, node.history)
        conflict, placed, _ = info
        last = conflict
        log.info("CT node %d (cost %.1f): %s", search.stats.expansions, node.cost, _conflict_text(search, conflict))
        search.stats.expansions += 1
        if search.stats.expansions > budget:
            return SearchResult("BUDGET", history=node.history,
                                message=f"no conflict-free plan within {budget} constraint-tree expansions; "
                                        f"last conflict: {_conflict_text(search, conflict)}")
        for side, i in enumerate(conflict.agents):
            j = conflict.agents[1 - side]
            c2 = node.cons[i].copy()
            if conflict.kind == "ball head":
                occ = node.routes[j].occupancy()[conflict.node]
                a, b = next((a, b) for a, b in occ if a <= conflict.t + 1e-9 < b + 1e-9)
                c2.forbid_node(conflict.node, a, b)
                desc = {"type": "ball head", "node": int(search.agents[i].ctx.truss.node_ids[conflict.node]),
                        "from": a, "until": b}
            else:
                desc = search.constraint_for(i, placed[i], j, placed[j], conflict.t, c2)
            r = search.plan_one(i, c2)
            if r is None:
                continue
            child = Node([*node.cons[:i], c2, *node.cons[i + 1:]], [*node.routes[:i], r, *node.routes[i + 1:]],
                         [*node.history, _describe(search, conflict) | {"constrained": search.agents[i].name,
                                                                       "constraint": desc}])
            child.recost()
            counter += 1
            search.stats.generated += 1
            if child.cost >= upper - 1e-9:
                pruned += 1
                continue
            heap.append((child.cost, len(child.history), counter, child))
    if pruned:
        return SearchResult("BOUND", message=f"no plan cheaper than the one in hand ({pruned} branches cost as much)")
    msg = "every branch of the conflict search is infeasible: no conflict-free plan exists " \
          f"within the horizon of {search.horizon:.0f} s under these constraints"
    if last is not None:
        msg += f"; last conflict: {_conflict_text(search, last)}"
    return SearchResult("NO_PLAN", message=msg)


def _conflict_text(search: Search, c: Conflict) -> str:
    names = " and ".join(search.agents[i].name for i in c.agents)
    if c.kind == "ball head":
        nid = int(search.agents[c.agents[0]].ctx.truss.node_ids[c.node])
        return f"{names} both grip ball head {nid} at t = {c.t:.1f} s"
    if c.kind == "obstacle":
        return f"{names} hits moving obstacle {c.other!r} at t = {c.t:.1f} s"
    return f"{names} collide at t = {c.t:.1f} s ({c.detail})"


# ---- prioritised planning --------------------------------------------------------------------
#: consecutive motion-level rounds in which a robot meets the same earlier robot before prioritised
#: planning gives that order up (the earlier robot's motion sweeps where this one must be: only a
#: new order helps)
STALL_ROUNDS = 12


@dataclass
class _Attempt:
    result: SearchResult
    failed: int | None = None  # the robot that found no plan
    blocker: int | None = None  # the earlier robot it last met


def _prioritised_once(search: Search, order: list[int], max_rounds: int) -> _Attempt:
    n = len(search.agents)
    routes: list[TimedRoute | None] = [None] * n
    placed: list[Placed | None] = [None] * n
    history: list[dict] = []
    done: list[int] = []
    for i in order:
        cons = Constraints()
        for j in done:
            for v, ivs in routes[j].occupancy().items():  # type: ignore[union-attr]
                for a, b in ivs:
                    cons.forbid_node(v, a, b)
        blocker: int | None = None
        streak = 0
        for _ in range(max_rounds):
            r = search.plan_one(i, cons)
            if r is None:
                return _Attempt(SearchResult("NO_PLAN", history=history,
                                             message=f"prioritised planning: {search.last_reason}"), i, blocker)
            out = search.realise(i, r)
            if not isinstance(out, Placed):
                continue
            oc = search.obstacle_conflict(i, out)
            if oc is not None:
                desc = search.constraint_for(i, out, None, oc[1], oc[0].t, cons)
                history.append(_describe(search, oc[0]) | {"constrained": search.agents[i].name, "constraint": desc})
                continue
            c = search.robot_conflict([*placed[:i], out, *placed[i + 1:]], [(i, j) for j in done])  # type: ignore
            if c is not None:
                j = c.agents[1]
                streak = streak + 1 if j == blocker else 1
                blocker = j
                desc = search.constraint_for(i, out, j, placed[j], c.t, cons)  # type: ignore[arg-type]
                history.append(_describe(search, c) | {"constrained": search.agents[i].name, "constraint": desc})
                if streak >= STALL_ROUNDS:
                    return _Attempt(SearchResult(
                        "BUDGET", history=history,
                        message=f"prioritised planning: {search.agents[i].name} met {search.agents[j].name} in "
                                f"{streak} rounds in a row"), i, j)
                continue
            routes[i], placed[i] = r, out
            done.append(i)
            break
        else:
            return _Attempt(SearchResult("BUDGET", history=history,
                                         message=f"prioritised planning: {search.agents[i].name} still conflicts "
                                                 f"after {max_rounds} rounds"), i, blocker)
    return _Attempt(SearchResult("FOUND", routes, placed, history))  # type: ignore[arg-type]


def _promoted(order: list[int], i: int, j: int | None) -> list[int]:
    """``order`` with robot i moved just ahead of robot j (to the front when j is unknown)."""
    rest = [k for k in order if k != i]
    at = rest.index(j) if j is not None and j in rest else 0
    return [*rest[:at], i, *rest[at:]]


def prioritised(search: Search, order: list[int], max_rounds: int = 60, restarts: int = 0) -> SearchResult:
    """Plan robots one by one in ``order``; each avoids the ones planned before it (ball heads at
    route level, bodies and moving obstacles at motion level); no robot is ever replanned for a later one.

    ``restarts``: when a robot finds no plan, start again with it promoted just ahead of the robot
    it last met (to the front if none), at most this many times, never twice with one order
    (a work budget: deterministic). The message of a failure says how many orders were tried."""
    tried = [list(order)]
    att = _prioritised_once(search, list(order), max_rounds)
    while att.result.status != "FOUND" and len(tried) <= restarts and att.failed is not None:
        nxt = _promoted(tried[-1], att.failed, att.blocker)
        if nxt in tried:
            nxt = _promoted(tried[-1], att.failed, None)
        if nxt in tried:
            break
        log.info("prioritised planning: %s; again with %s promoted", att.result.message,
                 search.agents[att.failed].name)
        tried.append(nxt)
        att = _prioritised_once(search, nxt, max_rounds)
    res = att.result
    res.orders_tried = len(tried)
    if res.status != "FOUND" and len(tried) > 1:
        res.message += f" (after {len(tried)} priority orders)"
    return res


def refine_solo(search: Search, i: int, max_rounds: int = 60) -> tuple[TimedRoute, Placed] | str:
    """Robot i alone (moving obstacles included): its own optimum, the lower bound of its duration."""
    cons = Constraints()
    for _ in range(max_rounds):
        r = search.plan_one(i, cons)
        if r is None:
            return search.last_reason
        out = search.realise(i, r)
        if not isinstance(out, Placed):
            continue
        oc = search.obstacle_conflict(i, out)
        if oc is not None:
            search.constraint_for(i, out, None, oc[1], oc[0].t, cons)
            continue
        return r, out
    return f"{search.agents[i].name}: no consistent solo plan after {max_rounds} rounds"


__all__ = ["Agent", "Conflict", "Refined", "Search", "SearchResult", "Stats", "ban_twins", "ccbs", "prioritised",
           "refine_solo"]
