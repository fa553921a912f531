"""Assembly sequence planning: which member goes in when, by which robot, from which ball head.

Given the structure in place (a truss whose ``base`` ball heads are fixed to the
ground), a target truss that contains it plus new members, a depot (a rack at a ball
head) and a team of robots, the planner grows the structure one member at a time, as
list scheduling in the spirit of Yun et al. (ICRA 2009: climbing robots that carry
truss elements over the truss they build) and of McEvoy, Komendera and Correll
(assembly sequences that keep every intermediate structure feasible):

* **connected**: a member is eligible once a ball head it joins is in place; a member
  whose second ball head is not in place brings that ball head with it. Every
  intermediate structure is therefore connected to the base (through the ground).
* **reachable**: the installing robot stands docked on a ball head ``s`` of the
  current structure (not one the member joins) within its reach of both ends; it
  gets there, and to the depot, over the current structure's step graph
  (:func:`trussmp.steps.build_step_graph`; steps and durations as the mission layer
  models them: :mod:`trussmp.mission.timeline`, routes by its SIPP).
* **collision-free insertion**: the member's insertion stroke
  (:mod:`trussmp.assembly.insertion`) is checked with FCL against every member
  committed before it; an insertion that meets one is refused, and a member whose
  seated pose would block every insertion of a member still to come is put off while
  that member can still go in first (it is refused only when no order is left).
* **parallel, no shared ball heads**: robots are dispatched in order of when they are
  free; each leg (to the depot, to the stand) is planned by the mission layer's SIPP
  against every ball head the other robots grip (docked, swinging, picking at the
  depot, installing, and the member's ends while it seats), so no two robots grip one
  ball head at a common time.

The level of detail is routes and timed tasks over the step graph: swing slots from
the mission layer's duration model, fixed times for picking and seating, no joint
trajectories for carried members (the carried member does not change the gait here).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..mission.sipp import Constraints, Sipp
from ..mission.timeline import BANNED, INF, DurationModel, Heuristic, StateSpace
from ..steps import build_step_graph
from ..truss import Truss
from .insertion import CONNECTOR_M, STROKE_M, InstalledScene, lateral_candidates, member_sweep
from .stock import LENGTH_TOL_M, AssemblyInputError, Depot

log = logging.getLogger(__name__)

FOUND, NO_PLAN = "FOUND", "NO_PLAN"


@dataclass(frozen=True)
class AssemblyOptions:
    """Times (s) and sizes (m) of the tasks, and the work budget.

    ``pick_s``: dock the member's grasp at the depot and take it out; an installation takes
    ``stroke_m / insert_speed_m_s + seat_s + release_s``. ``max_member_m`` (default: the grippers'
    ``max_member_length`` of the robot's module file, as :func:`trussmp.assembly.member.check_holdable`
    reads it) is the longest member a gripper holds.
    ``reach_m`` (default: the robot's step reach, :func:`trussmp.robot.reach.robot_reach`) bounds
    the stand node's distance to both ends. ``max_dispatches`` bounds the scheduler's work.
    """

    pick_s: float = 4.0
    insert_speed_m_s: float = 0.05
    seat_s: float = 2.0
    release_s: float = 1.0
    stroke_m: float = STROKE_M
    connector_m: float = CONNECTOR_M
    max_member_m: float | None = None
    reach_m: float | None = None
    lateral_directions: int = 12
    max_dispatches: int = 20000
    tries_per_dispatch: int = 12
    wait_s: float = 5.0
    sipp_expansions: int = 50_000

    def __post_init__(self) -> None:
        for key in ("pick_s", "insert_speed_m_s", "seat_s", "release_s", "stroke_m", "connector_m"):
            v = getattr(self, key)
            bad = not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0
            if bad or (key == "insert_speed_m_s" and v == 0):
                raise AssemblyInputError(f"options.{key}: expected a finite number >= 0, got {v!r}"[:120])
        for key in ("max_member_m", "reach_m"):
            v = getattr(self, key)
            if v is not None and (not math.isfinite(v) or v <= 0):
                raise AssemblyInputError(f"options.{key}: expected a positive number, got {v!r}"[:120])

    @property
    def install_s(self) -> float:
        return self.stroke_m / self.insert_speed_m_s + self.seat_s + self.release_s


@dataclass(frozen=True)
class NewMember:
    """A member of the target not in place: ball heads ``a``, ``b`` (ids), its length and depot kind."""

    a: int
    b: int
    length: float
    kind: str
    radius: float

    @property
    def key(self) -> tuple[int, int]:
        return (self.a, self.b)


@dataclass
class Install:
    """One installation as planned: member a-b by ``robot`` standing on ``stand``; ``new_node``: the
    ball head it brought (or None); times on the common clock; the insertion sweep used."""

    order: int
    a: int
    b: int
    kind: str
    robot: str
    stand: int
    new_node: int | None
    pick_t: tuple[float, float]
    install_t: tuple[float, float]
    insertion: str
    direction: tuple[float, float, float]

    def to_dict(self) -> dict[str, Any]:
        return {"order": self.order, "member": [self.a, self.b], "kind": self.kind, "robot": self.robot,
                "stand": self.stand, "new_node": self.new_node, "pick_s": list(self.pick_t),
                "install_s": list(self.install_t), "insertion": self.insertion,
                "direction": [round(x, 6) for x in self.direction]}


@dataclass
class AssemblyProblem:
    """What to build: ``start`` (in place) -> ``target``; ``base``: ball heads fixed to the ground."""

    start: Truss
    target: Truss
    depot: Depot
    robot_starts: tuple[int, ...]
    robot: str = "default"
    base: frozenset[int] | None = None  # default: every ball head of ``start``
    names: tuple[str, ...] = ()


@dataclass
class AssemblyPlan:
    status: str
    reason: str
    installs: list[Install] = field(default_factory=list)
    tasks: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    events: list[dict[str, Any]] = field(default_factory=list)
    makespan: float = 0.0
    lower_bound: dict[str, float] = field(default_factory=dict)
    refused: list[dict[str, Any]] = field(default_factory=list)
    truss_after: Truss | None = None
    stats: dict[str, int] = field(default_factory=dict)
    time_s: float = 0.0
    robots: tuple[str, ...] = ()

    @property
    def found(self) -> bool:
        return self.status == FOUND

    def to_dict(self) -> dict[str, Any]:
        lb = self.lower_bound.get("bound", 0.0)
        return {"format": "trussmp.assembly-plan/1", "status": self.status, "reason": self.reason,
                "makespan_s": round(self.makespan, 6), "lower_bound_s": {k: round(v, 6) for k, v in
                                                                          self.lower_bound.items()},
                "makespan_over_lower_bound": round(self.makespan / lb, 6) if lb > 0 else None,
                "robots": list(self.robots), "installs": [i.to_dict() for i in self.installs],
                "refused": self.refused, "tasks": self.tasks, "events": self.events, "stats": self.stats}


# ----------------------------------------------------------------------------------------------
def _check_problem(p: AssemblyProblem, max_member: float) -> tuple[list[NewMember], frozenset[int]]:
    """Validate the problem (bad input raises); the new members, in a canonical order, and the base."""
    s, t = p.start, p.target
    tpos = {int(i): t.xyz[k] for k, i in enumerate(t.node_ids)}
    for k, i in enumerate(s.node_ids.tolist()):
        if i not in tpos:
            raise AssemblyInputError(f"target: lacks ball head {i} of the starting structure")
        if float(np.linalg.norm(tpos[i] - s.xyz[k])) > 1e-6:
            raise AssemblyInputError(f"target: ball head {i} is not where the starting structure has it")
    have = {_pair(e) for e in s.struts.tolist()}
    want = {_pair(e) for e in t.struts.tolist()}
    missing = sorted(have - want)
    if missing:
        raise AssemblyInputError(f"target: lacks strut {missing[0][0]}-{missing[0][1]} of the starting structure")
    present = set(s.node_ids.tolist())
    base = frozenset(present) if p.base is None else frozenset(int(b) for b in p.base)
    for b in sorted(base):
        if b not in present:
            raise AssemblyInputError(f"base: node {b} is not a ball head of the starting structure")
    # the starting structure must be connected to the ground (base nodes joined through it)
    comp = _components(present, have, base)
    loose = sorted(n for n in present if comp[n] != comp[-1])
    if loose:
        raise AssemblyInputError(f"truss: ball head {loose[0]} of the starting structure is not connected to the base")
    new = sorted(want - have)
    touched = {n for e in new for n in e}
    for n in sorted(set(tpos) - present):
        if n not in touched:
            raise AssemblyInputError(f"target: new ball head {n} is joined by no new member")
    depot = p.depot
    if depot.node not in tpos:
        raise AssemblyInputError(f"depot: unknown node {depot.node}")
    if depot.node not in present:
        raise AssemblyInputError(f"depot: node {depot.node} is not a ball head of the starting structure")
    members = []
    for a, b in new:
        d = float(np.linalg.norm(tpos[a] - tpos[b]))
        if depot.kinds:
            kind = depot.kind_for(d)
            if kind is None:
                longest = max(k.length for k in depot.kinds)
                raise AssemblyInputError(
                    f"target strut {a}-{b}: ball heads {d:.4f} m apart, no depot member of that length "
                    f"(longest {longest:.4f} m)")
            name, radius, length = kind.name, kind.radius, kind.length
        else:
            name, radius, length = f"L{round(d * 1000)}", t.strut_radius, d
        if length > max_member + 1e-12:
            raise AssemblyInputError(f"target strut {a}-{b}: member {length:.3f} m long, longer than any gripper "
                                     f"of the team holds ({max_member:.3f} m)")
        if abs(length - d) > LENGTH_TOL_M:  # unreachable with kind_for, kept as the invariant
            raise AssemblyInputError(f"target strut {a}-{b}: member {length:.4f} m does not span {d:.4f} m")
        members.append(NewMember(a, b, d, name, radius))
    counts: dict[str, int] = {}
    for m in members:
        counts[m.kind] = counts.get(m.kind, 0) + 1
    for kd in depot.kinds:
        if kd.count is not None and counts.get(kd.name, 0) > kd.count:
            raise AssemblyInputError(f"depot: kind {kd.name[:30]!r}: {counts[kd.name]} needed, {kd.count} stocked")
    starts = p.robot_starts
    if not starts:
        raise AssemblyInputError("robots: expected at least one robot")
    for i, n in enumerate(starts):
        if n not in present:
            raise AssemblyInputError(f"robots[{i}]: start node {n} is not a ball head of the starting structure")
        if n in starts[:i]:
            raise AssemblyInputError(f"robots[{i}]: start node {n} is also robots[{starts.index(n)}]'s start")
    return members, base


def _pair(e: Any) -> tuple[int, int]:
    a, b = int(e[0]), int(e[1])
    return (a, b) if a <= b else (b, a)


def _components(nodes: set[int], struts: set[tuple[int, int]], base: frozenset[int]) -> dict[int, int]:
    """Union-find labels; label of the ground is stored at key -1 (base nodes join it)."""
    parent = {n: n for n in nodes} | {-1: -1}

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for a, b in struts:
        parent[find(a)] = find(b)
    for b in base:
        parent[find(b)] = find(-1)
    return {n: find(n) for n in parent}


class _Structure:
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


def _intervals_to_cons(res: dict[int, list[tuple[float, float, str]]], me: str, t0: float,
                       idx: dict[int, int]) -> Constraints:
    cons = Constraints()
    for node, ivs in res.items():
        if node not in idx:
            continue
        for a, b, who in ivs:
            if who != me and b > t0 + 1e-9:
                cons.forbid_node(idx[node], max(0.0, a - t0), b - t0 if b < INF else INF)
    return cons


def _holdable_length(robot: Any) -> float:
    """Longest member either gripper holds, as the member model reads the module file."""
    from .member import DEFAULT_MAX_MEMBER_LENGTH

    cells = (robot.spec.modules[0], robot.spec.modules[-1])
    return max(float(getattr(c, "max_member_length", None) or DEFAULT_MAX_MEMBER_LENGTH) for c in cells)


def plan_assembly(problem: AssemblyProblem, options: AssemblyOptions | None = None) -> AssemblyPlan:
    """Plan the order of installations and every robot's timed tasks (see the module docstring)."""
    from ..robot import load_robot
    from ..robot.reach import robot_reach

    o = options or AssemblyOptions()
    t_wall = time.perf_counter()
    robot = load_robot(problem.robot)
    max_member = o.max_member_m if o.max_member_m is not None else _holdable_length(robot)
    reach = o.reach_m if o.reach_m is not None else robot_reach(robot).max
    vmax = float(np.min(robot.max_velocity))
    members, base = _check_problem(problem, max_member)
    names = problem.names or tuple(f"r{i + 1}" for i in range(len(problem.robot_starts)))
    if len(names) != len(problem.robot_starts) or len(set(names)) != len(names):
        raise AssemblyInputError("robots: names must be distinct, one per robot")
    target, depot = problem.target, problem.depot
    pos = {int(i): target.xyz[k] for k, i in enumerate(target.node_ids)}
    plan = AssemblyPlan(NO_PLAN, "", robots=names)
    cache: dict[frozenset[int], _Structure] = {}
    installed: list[tuple[int, int]] = [_pair(e) for e in problem.start.struts.tolist()]

    def structure(nodes: frozenset[int]) -> _Structure:
        if nodes not in cache:
            cache[nodes] = _Structure(target, nodes, installed_at(nodes), reach, vmax)
        return cache[nodes]

    def installed_at(nodes: frozenset[int]) -> list[tuple[int, int]]:
        return [e for e in installed if e[0] in nodes and e[1] in nodes]

    # ---- the depot must be reachable from every robot on the starting structure
    ready: dict[int, float] = {int(n): 0.0 for n in problem.start.node_ids.tolist()}
    s0 = structure(frozenset(ready))
    for name, n in zip(names, problem.robot_starts):
        if s0.travel(n, depot.node) >= INF:
            plan.reason = (f"depot node {depot.node} is not reachable from {name}'s start node {n} on the step graph "
                           f"of the starting structure (reach {reach:.3f} m)")
            plan.time_s = time.perf_counter() - t_wall
            return plan
    lb = lower_bound(problem, members, o, reach, vmax, base)
    plan.lower_bound = lb

    scene = InstalledScene(pos, target.node_radius, target.strut_radius, target.obstacles)
    for n in ready:
        scene.add_node(n)
    for a, b in installed:
        scene.add_strut(a, b)
    committed: list[tuple[NewMember, object, float]] = []  # member, chosen sweep, install end
    remaining = {m.key: m for m in members}
    res: dict[int, list[tuple[float, float, str]]] = {}  # node -> (from, until, robot) reservations
    rpos = dict(zip(names, problem.robot_starts))
    tfree = dict.fromkeys(names, 0.0)
    idle_since = dict.fromkeys(names, 0.0)
    for name, n in rpos.items():
        res.setdefault(n, []).append((0.0, INF, name))
    tasks: dict[str, list[dict[str, Any]]] = {n: [] for n in names}
    stats = {"dispatches": 0, "sipp_calls": 0, "insertion_checks": 0, "structures": 0, "waits": 0}
    refused: dict[tuple[int, int], str] = {}

    def sweep_options(m: NewMember, a: int, b: int, new_end: bool, stand: int) -> list:
        if new_end:
            return [member_sweep(pos[a], pos[b], m.radius, target.node_radius, True, pos[stand], o.stroke_m,
                                 o.connector_m)]
        return [member_sweep(pos[a], pos[b], m.radius, target.node_radius, False, pos[stand], o.stroke_m,
                             o.connector_m, w) for w in lateral_candidates(pos[a], pos[b], pos[stand],
                                                                            o.lateral_directions)]

    free_cache: dict[tuple, tuple] = {}
    strut_objs: dict[tuple[int, int], object] = {}
    version = [0]

    def free_sweep(m: NewMember, stand: int) -> tuple:
        """(sweep, a, b, new node, free sweeps) of the first free insertion of ``m`` from ``stand`` against
        everything committed, or (None, reason); cached until the next commit."""
        ck = (version[0], m.key, stand)
        if ck in free_cache:
            return free_cache[ck]
        a, b = m.a, m.b
        new_node = None
        if a not in ready and b in ready:
            a, b = b, a
        if b not in ready:
            new_node = b
        first = None
        free = []
        for sw in sweep_options(m, a, b, new_node is not None, stand):
            stats["insertion_checks"] += 1
            hit = scene.first_hit(sw, (a, b), new_node is not None)
            if hit is None:
                free.append(sw)
            first = first or hit
        out = (free[0], a, b, new_node, free) if free else (None, f"its insertion meets {first}")
        free_cache[ck] = out
        return out

    def _hits_strut(sw, e: tuple[int, int]) -> str | None:
        import fcl

        if e not in strut_objs:
            tmp = InstalledScene(pos, target.node_radius, target.strut_radius)
            tmp.add_strut(*e)
            strut_objs[e] = next(iter(tmp.struts.values()))[0]
        obj = strut_objs[e]
        return f"strut {e[0]}-{e[1]}" if any(fcl.collide(s, obj) for s in sw.objects) else None

    def blocks_later(m: NewMember) -> NewMember | None:
        """A remaining member that can go in now but in no direction once ``m`` is seated."""
        for y in sorted(remaining.values(), key=lambda y: y.key):
            if y.key == m.key or not (y.a in ready or y.b in ready):
                continue
            stand = _any_stand(y)
            if stand is None:
                continue
            fy = free_sweep(y, stand)
            if fy[0] is not None and all(_hits_strut(sw, m.key) is not None for sw in fy[4]):
                return y
        return None

    def _any_stand(y: NewMember) -> int | None:
        for s in sorted(ready):
            if s not in (y.a, y.b, depot.node) and _near(s, y):
                return s
        return None

    def _near(s: int, m: NewMember) -> bool:
        r = reach + 1e-9
        return bool(np.linalg.norm(pos[s] - pos[m.a]) <= r and np.linalg.norm(pos[s] - pos[m.b]) <= r)

    fails = dict.fromkeys(names, 0)

    def _step_aside(st: _Structure, me: str, x: int, t0: float) -> bool:
        """An idle robot that found no work steps to the nearest ball head no member still to come needs
        (not an end, not the depot, not a stand of one), so that it does not block the others for good."""
        needed = {depot.node}
        for m in remaining.values():
            needed |= {m.a, m.b}
            needed |= {s for s in st.ids if _near(s, m)}
        spots = [n for n in st.ids if n not in needed and n != x
                 and not any(w != me and hi >= INF for _, hi, w in res.get(n, []))]
        if x not in needed or not spots:
            return False
        for n in sorted(spots, key=lambda n: (st.travel(x, n), n)):
            if st.travel(x, n) >= INF:
                break
            cons = _intervals_to_cons(res, me, t0, st.idx)
            stats["sipp_calls"] += 1
            r = st.sipp.plan(st.idx[x], st.idx[n], cons, max_expansions=o.sipp_expansions)
            if r.route is None:
                continue
            t_arr = t0 + r.route.finish
            res[x] = [iv for iv in res.get(x, []) if not (iv[2] == me and iv[1] >= INF)]
            res[x].append((idle_since[me], t0, me))
            for v, iv in r.route.occupancy().items():
                for lo, hi in iv:
                    if lo + t0 < t_arr:
                        res.setdefault(st.ids[v], []).append((lo + t0, min(hi + t0, t_arr), me))
            res.setdefault(n, []).append((t_arr, INF, me))
            tasks[me].append({"task": "move", "nodes": [st.ids[v] for v in r.route.nodes], "t": [t0, t_arr]})
            rpos[me], tfree[me], idle_since[me] = n, t_arr, t_arr
            stats["step_asides"] = stats.get("step_asides", 0) + 1
            return True
        return False

    order = 0
    while remaining:
        stats["dispatches"] += 1
        if stats["dispatches"] > o.max_dispatches:
            plan.reason = f"work budget of {o.max_dispatches} dispatches spent with {len(remaining)} members left"
            break
        me = min(names, key=lambda n: (tfree[n], names.index(n)))
        t0 = tfree[me]
        nodes_now = frozenset(n for n, t in ready.items() if t <= t0 + 1e-9)
        st = structure(nodes_now)
        stats["structures"] = len(cache)
        x = rpos[me]
        to_depot = st.travel(x, depot.node)
        # candidate (member, stand) pairs, ranked by their estimated install end
        cands: list[tuple[float, int, tuple[int, int], int, NewMember]] = []
        for m in sorted(remaining.values(), key=lambda m: m.key):
            if m.key in refused:
                continue
            ends_in = [n for n in (m.a, m.b) if n in ready]
            if not ends_in:
                continue
            stands = [s for s in st.ids
                      if s not in (m.a, m.b, depot.node) and _near(s, m) and s not in st.truss.blocked_nodes]
            best = None
            for s in stands:
                go = st.travel(depot.node, s)
                if go >= INF:
                    continue
                est = max(t0 + to_depot + o.pick_s + go, max(ready[n] for n in ends_in)) + o.install_s
                if best is None or (est, s) < best:
                    best = (est, s)
            if best is None:
                continue
            unlock = sum(1 for y in remaining.values() if y.key != m.key and (set(y.key) & set(m.key)) - set(ready))
            cands.append((best[0], -unlock, m.key, best[1], m))
        cands.sort(key=lambda c: c[:4])
        ordered: list[tuple[int, NewMember, tuple]] = []
        deferred: list[tuple[int, NewMember, tuple]] = []
        for _est, _, _key, stand, m in cands:
            sw = free_sweep(m, stand)
            if sw[0] is None:
                continue
            (deferred if blocks_later(m) is not None else ordered).append((stand, m, sw))
        ordered += deferred
        leg = None
        for stand, m, (_sw, a, b, new_node, _) in ordered[:o.tries_per_dispatch]:
            seat_nodes = (a,) if new_node is not None else (a, b)

            def earliest(t_arr: float, m: NewMember = m, seat_nodes: tuple[int, ...] = seat_nodes,
                         me: str = me) -> float | None:
                """When the member may seat: its ball heads in place, members seating later than that not
                finding it in their path, and no other robot gripping a ball head it seats on."""
                s = max([t_arr] + [ready[n] for n in seat_nodes])
                for _ in range(10_000):
                    s2 = s
                    for _m2, sw2, end2 in committed:
                        if end2 > s2 and _hits_strut(sw2, m.key) is not None:
                            s2 = max(s2, end2)
                    for n in seat_nodes:
                        for lo, hi, who in sorted(res.get(n, [])):
                            if who != me and lo < s2 + o.install_s - 1e-9 and hi > s2 + 1e-9:
                                s2 = hi
                    if s2 >= INF:
                        return None
                    if s2 <= s + 1e-9:
                        return s2
                    s = s2
                return None

            leg = _plan_legs(st, me, x, depot.node, stand, t0, res, o, stats, earliest)
            if leg is not None:
                sweep = _sw
                break
        if leg is None:
            later = sorted(t for n, t in tfree.items() if n != me and t > t0 + 1e-9)
            pending = [t for t in ready.values() if t > t0 + 1e-9]
            nxt = min(later + pending, default=None)
            if nxt is None and not ordered:
                # nothing is left that any order could insert: say why for each member
                for m in sorted(remaining.values(), key=lambda m: m.key):
                    spot = _any_stand(m) if (m.a in ready or m.b in ready) else None
                    if not (m.a in ready or m.b in ready):
                        refused[m.key] = "neither of its ball heads is ever in place"
                    elif spot is None:
                        refused[m.key] = f"no ball head within reach ({reach:.3f} m) of both its ends"
                    else:
                        why = free_sweep(m, spot)
                        refused[m.key] = why[1] if why[0] is None else "no route to a stand node from the depot"
                break
            fails[me] += 1
            if fails[me] >= 3 and _step_aside(st, me, x, t0):
                fails[me] = 0
                continue
            tfree[me] = nxt if nxt is not None else t0 + o.wait_s
            stats["waits"] += 1
            continue
        fails[me] = 0
        legs, pick_t, inst_t = leg
        # commit
        res[x] = [iv for iv in res.get(x, []) if not (iv[2] == me and iv[1] >= INF)]
        res[x].append((idle_since[me], t0, me))
        for _route, occ in legs:
            for node, ivs in occ.items():
                for lo, hi in ivs:
                    res.setdefault(node, []).append((lo, hi, me))
        res.setdefault(depot.node, []).append((pick_t[0], pick_t[1], me))
        for node in seat_nodes:
            res.setdefault(node, []).append((inst_t[0], inst_t[1], me))
        res.setdefault(stand, []).append((legs[-1][0][2], INF, me))
        idle_since[me] = inst_t[1]
        for k, (route, _) in enumerate(legs):
            if len(route[0]) > 1:
                tasks[me].append({"task": "move", "nodes": route[0], "t": [route[1], route[2]]})
            if k == 0:
                tasks[me].append({"task": "pick", "depot": depot.node, "member": m.kind, "t": list(pick_t)})

        tasks[me].append({"task": "install", "between": [a, b], "member": m.kind, "stand": stand,
                          "t": list(inst_t)})
        tasks[me].append({"task": "release", "t": [inst_t[1], inst_t[1]]})
        plan.installs.append(Install(order, m.a, m.b, m.kind, me, stand, new_node, pick_t, inst_t, sweep.kind,
                                     sweep.direction))
        order += 1
        committed.append((m, sweep, inst_t[1]))
        installed.append(m.key)
        scene.add_strut(m.a, m.b, m.radius)
        version[0] += 1
        free_cache.clear()
        if new_node is not None:
            ready[new_node] = inst_t[1]
            scene.add_node(new_node)
        del remaining[m.key]
        rpos[me], tfree[me] = stand, inst_t[1]
    plan.stats = stats
    plan.tasks = tasks
    plan.refused = [{"member": list(k), "reason": r} for k, r in sorted(refused.items())]
    plan.installs.sort(key=lambda i: (i.install_t[0], i.order))
    plan.events = _events(plan.installs, depot.node)
    plan.makespan = max((i.install_t[1] for i in plan.installs), default=0.0)
    if not remaining:
        plan.status, plan.reason = FOUND, ""
        plan.truss_after = _truss_after(problem.start, target, [(i.a, i.b) for i in plan.installs])
    elif not plan.reason:
        first, r = sorted(refused.items())[0] if refused else (next(iter(remaining)), "not scheduled")
        plan.reason = f"{len(remaining)} member(s) cannot be installed; first: {first[0]}-{first[1]}: {r}"
    plan.time_s = time.perf_counter() - t_wall
    return plan


def _plan_legs(st: _Structure, me: str, x: int, depot: int, stand: int, t0: float,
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
        if frm == goal:
            legs.append((([goal], t, t), {}))
            t_arr = t
        else:
            cons = _intervals_to_cons(res, me, t, st.idx)
            stats["sipp_calls"] += 1
            r = st.sipp.plan(st.idx[frm], st.idx[goal], cons, max_expansions=o.sipp_expansions)
            if r.route is None:
                return None
            t_arr = t + r.route.finish
            occ = {st.ids[v]: [(lo + t, min(hi + t, t_arr)) for lo, hi in iv if lo + t < t_arr]
                   for v, iv in r.route.occupancy().items()}
            legs.append((([st.ids[v] for v in r.route.nodes], t, t_arr), occ))
        if goal == depot and len(legs) == 1:
            pick = (t_arr, t_arr + o.pick_s)
            t = pick[1]
    start = earliest(legs[-1][0][2])
    if start is None:
        return None
    return legs, pick, (start, start + o.install_s)


def _events(installs: list[Install], depot: int) -> list[dict[str, Any]]:
    ev: list[dict[str, Any]] = []
    for i in installs:
        ev.append({"t": i.pick_t[1], "event": "grasp", "robot": i.robot, "member": [i.a, i.b], "depot": depot})
        ev.append({"t": i.install_t[1], "event": "install", "robot": i.robot, "member": [i.a, i.b],
                   "new_node": i.new_node})
        ev.append({"t": i.install_t[1], "event": "release", "robot": i.robot, "member": [i.a, i.b]})
    ev.sort(key=lambda e: (e["t"], e["robot"], e["event"]))
    return ev


def _truss_after(start: Truss, target: Truss, added: list[tuple[int, int]]) -> Truss:
    """The structure after the installs: the target's ball heads joined so far, the start's struts plus ``added``."""
    struts = [tuple(map(int, e)) for e in start.struts.tolist()] + [tuple(e) for e in added]
    nodes = sorted(set(start.node_ids.tolist()) | {n for e in added for n in e})
    ids = np.array(nodes, dtype=np.int64)
    return Truss(ids, target.xyz[target.indices(ids)], np.array(struts, dtype=np.int64).reshape(-1, 2),
                 target.node_radius, target.strut_radius, target.obstacles,
                 frozenset(b for b in target.blocked_nodes if b in set(nodes)), name=f"{target.name}_after",
                 units=target.units, note=target.note)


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
    st = _Structure(target, nodes, [_pair(e) for e in target.struts.tolist()], reach, vmax)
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
    dmax = max(depth.values(), default=0)
    chain = (o.pick_s + go_min + dmax * o.install_s) if dmax > 0 else 0.0
    if members and dmax == 0:
        chain = o.pick_s + go_min + o.install_s
    return {"bound": max(work, depot_b, chain), "work": work, "depot": depot_b, "chain": chain}
