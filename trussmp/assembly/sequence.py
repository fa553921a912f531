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
* **carried by relay** (the default, :mod:`trussmp.assembly.relayplan`): no robot steps while it holds
  a member; a chain of standing robots picks it at the rack, hands it over and installs it, and robots
  walk only empty-handed. ``carry="stowed"`` keeps the earlier model of a robot that walks depot ->
  stand with the member stowed on its body (not the shipped bipeds).
* **parallel, no shared ball heads**: every walk is planned by the mission layer's SIPP against every
  ball head the other robots grip (docked, swinging, picking, standing in a relay, installing, and the
  member's ends while it seats), so no two robots grip one ball head at a common time.

The level of detail is routes and timed tasks over the step graph: swing slots from the mission
layer's duration model, fixed times for picking, handing over and seating, route-level pick and
handover ranges calibrated against the joint-level site search (docs/assembly-planning.md).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any

import numpy as np

from ..mission.timeline import INF
from ..truss import Truss
from .bound import lower_bound, relay_lower_bound
from .insertion import CONNECTOR_M, STROKE_M, InstalledScene, lateral_candidates, member_sweep
from .legs import Structure, earliest_seat, intervals_to_cons, plan_legs
from .problem import AssemblyProblem, NewMember, _pair, check_problem
from .relay import ROLES
from .relayplan import run_relay
from .stock import AssemblyInputError

__all__ = ["AssemblyOptions", "AssemblyPlan", "AssemblyProblem", "Install", "lower_bound", "plan_assembly"]

log = logging.getLogger(__name__)

#: PARTIAL: the members installed are a plan; the rest are refused, each with its reason
FOUND, PARTIAL, NO_PLAN = "FOUND", "PARTIAL", "NO_PLAN"


@dataclass(frozen=True)
class AssemblyOptions:
    """Times (s) and sizes (m) of the tasks, and the work budget.

    ``pick_s``: dock the member's grasp at the depot and take it out; an installation takes
    ``stroke_m / insert_speed_m_s + seat_s + release_s``. ``max_member_m`` (default: the grippers'
    ``max_member_length`` of the robot's module file, as :func:`trussmp.assembly.member.check_holdable`
    reads it) is the longest member a gripper holds.
    ``reach_m`` (default: the robot's step reach, :func:`trussmp.robot.reach.robot_reach`) bounds
    the stand node's distance to both ends. ``max_dispatches`` bounds the scheduler's work.

    ``carry``: ``relay`` (default) -- no robot steps while it holds a member: the member goes from the
    rack to its seat along a chain of standing robots (:mod:`trussmp.assembly.relay`), each handover
    taking ``handover_s``; ``pick_range_m`` (stand node to the racked member's centre, the rack at the
    depot node + ``rack_offset``) and ``handover_range_m`` (node to node) default to the calibrated
    fractions of ``reach_m``. ``solo``: ``alone`` (default) -- a robot picks and installs a member by
    itself (a chain of one) only when it is the whole team: the site search solves such a life (one
    grasp for both) for a quarter of the stands tried, a relay of two for most (docs/assembly-planning.md);
    ``allowed`` -- chains of one whenever they exist. ``carry`` ``stowed`` -- the model of a robot that
    stows the member on its body and walks with it (both grippers free to step; not the shipped robots).
    ``avoid``: entries ``(A, B, role, stand, stand2)`` -- member A-B never picked from ``stand`` (role
    ``pick``), handed over from ``stand`` to ``stand2`` (``handover``) or installed from ``stand``
    (``install``; ``stand2`` repeats it): what the joint level found unworkable (:mod:`trussmp.assembly.build`).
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
    carry: str = "relay"
    handover_s: float = 4.0
    pick_range_m: float | None = None
    handover_range_m: float | None = None
    rack_offset: tuple[float, float, float] = (0.0, 0.0, 0.3)
    solo: str = "alone"
    avoid: tuple[tuple[int, int, str, int, int], ...] = ()

    def __post_init__(self) -> None:
        if self.solo not in ("alone", "allowed"):
            raise AssemblyInputError(f"options.solo: expected alone or allowed, got {str(self.solo)[:30]!r}")
        if self.carry not in ("relay", "stowed"):
            raise AssemblyInputError(f"options.carry: expected relay or stowed, got {str(self.carry)[:30]!r}")
        for key in ("handover_s", "pick_s", "insert_speed_m_s", "seat_s", "release_s", "stroke_m", "connector_m"):
            v = getattr(self, key)
            bad = isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0
            if bad or (key == "insert_speed_m_s" and v == 0):
                raise AssemblyInputError(f"options.{key}: expected a finite number >= 0, got {v!r}"[:120])
        for key in ("max_member_m", "reach_m", "pick_range_m", "handover_range_m"):
            v = getattr(self, key)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                                  or v <= 0):
                raise AssemblyInputError(f"options.{key}: expected a positive number, got {v!r}"[:120])
        for e in self.avoid if isinstance(self.avoid, (tuple, list)) else [None]:
            if not (isinstance(e, (tuple, list)) and len(e) == 5 and e[2] in ROLES
                    and all(isinstance(x, int) and not isinstance(x, bool) for x in (e[0], e[1], e[3], e[4]))):
                raise AssemblyInputError(f"options.avoid: expected entries (A, B, pick|handover|install, STAND, "
                                         f"STAND), got {e!r}"[:120])
        off = self.rack_offset
        if not (isinstance(off, (tuple, list)) and len(off) == 3
                and all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in off)):
            raise AssemblyInputError(f"options.rack_offset: expected three finite numbers (m), got {off!r}"[:120])

    @property
    def install_s(self) -> float:
        return self.stroke_m / self.insert_speed_m_s + self.seat_s + self.release_s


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
    #: relay carrying: (robot, stand) of every robot of the chain, picker first; handover slots between them
    relay: tuple[tuple[str, int], ...] = ()
    handover_t: tuple[tuple[float, float], ...] = ()

    def to_dict(self) -> dict[str, Any]:
        d = {"order": self.order, "member": [self.a, self.b], "kind": self.kind, "robot": self.robot,
             "stand": self.stand, "new_node": self.new_node, "pick_s": list(self.pick_t),
             "install_s": list(self.install_t), "insertion": self.insertion,
             "direction": [round(x, 6) for x in self.direction]}
        if self.relay:
            d["relay"] = [{"robot": r, "stand": s} for r, s in self.relay]
            d["handover_s"] = [list(h) for h in self.handover_t]
        return d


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
    carry: str = "relay"
    ranges: Any = None  # relay.RelayRanges of a relay plan

    @property
    def found(self) -> bool:
        return self.status == FOUND

    def to_dict(self) -> dict[str, Any]:
        lb = self.lower_bound.get("bound", 0.0)
        return {"format": "trussmp.assembly-plan/1", "status": self.status, "reason": self.reason,
                "makespan_s": round(self.makespan, 6), "lower_bound_s": {k: round(v, 6) for k, v in
                                                                          self.lower_bound.items()},
                "makespan_over_lower_bound": round(self.makespan / lb, 6) if lb > 0 else None,
                "carry": self.carry, **({"relay_ranges_m": {"pick": round(self.ranges.pick_m, 6),
                                                             "handover": round(self.ranges.handover_m, 6),
                                                             "rack": [round(x, 6) for x in self.ranges.rack]}}
                                        if self.ranges is not None else {}),
                "robots": list(self.robots), "installs": [i.to_dict() for i in self.installs],
                "refused": self.refused, "tasks": self.tasks, "events": self.events, "stats": self.stats}


# ----------------------------------------------------------------------------------------------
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
    members, base = check_problem(problem, max_member)
    names = problem.names or tuple(f"r{i + 1}" for i in range(len(problem.robot_starts)))
    if len(names) != len(problem.robot_starts) or len(set(names)) != len(names):
        raise AssemblyInputError("robots: names must be distinct, one per robot")
    target, depot = problem.target, problem.depot
    pos = {int(i): target.xyz[k] for k, i in enumerate(target.node_ids)}
    plan = AssemblyPlan(NO_PLAN, "", robots=names, carry=o.carry)
    cache: dict[frozenset[int], Structure] = {}
    installed: list[tuple[int, int]] = [_pair(e) for e in problem.start.struts.tolist()]

    def structure(nodes: frozenset[int]) -> Structure:
        if nodes not in cache:
            cache[nodes] = Structure(target, nodes, installed_at(nodes), reach, vmax)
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
    if o.carry == "stowed":
        plan.lower_bound = lower_bound(problem, members, o, reach, vmax, base)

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

    def _step_aside(st: Structure, me: str, x: int, t0: float) -> bool:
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
            cons = intervals_to_cons(res, me, t0, st.idx)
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

    def _stowed_loop() -> None:
        """The stowed model: a robot walks depot -> stand carrying the member (see the options)."""
        nonlocal order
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
                    return earliest_seat(m.key, seat_nodes, t_arr, ready, committed, _hits_strut, res, me,
                                         o.install_s)

                leg = plan_legs(st, me, x, depot.node, stand, t0, res, o, stats, earliest)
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

    if o.carry == "stowed":
        _stowed_loop()
    else:
        geo, min_len = run_relay(SimpleNamespace(plan=plan, o=o, names=names, res=res, rpos=rpos, tfree=tfree,
                                                 tasks=tasks, stats=stats, refused=refused, remaining=remaining,
                                                 ready=ready, installed=installed, committed=committed, scene=scene,
                                                 version=version, free_cache=free_cache, structure=structure,
                                                 free_sweep=free_sweep, blocks_later=blocks_later,
                                                 _hits_strut=_hits_strut, _near=_near, pos=pos, depot=depot,
                                                 problem=problem, reach=reach, cache=cache, Install=Install))
    plan.stats = stats
    plan.tasks = {r: sorted(ts, key=lambda t: t["t"][0]) for r, ts in tasks.items()}  # stable: list order on ties
    plan.refused = [{"member": list(k), "reason": r} for k, r in sorted(refused.items())]
    plan.installs.sort(key=lambda i: (i.install_t[0], i.order))
    plan.events = _events(plan.installs, depot.node)
    plan.makespan = max((i.install_t[1] for i in plan.installs), default=0.0)
    if o.carry == "relay":
        built = [m for m in members if m.key in {(i.a, i.b) for i in plan.installs}]
        plan.lower_bound = relay_lower_bound(problem, built, o, reach, vmax, geo, min_len)
    if plan.installs:
        plan.truss_after = _truss_after(problem.start, target, [(i.a, i.b) for i in plan.installs])
    if not remaining:
        plan.status, plan.reason = FOUND, ""
    else:
        if not plan.reason:
            first, r = sorted(refused.items())[0] if refused else (next(iter(remaining)), "not scheduled")
            plan.reason = f"{len(remaining)} member(s) cannot be installed; first: {first[0]}-{first[1]}: {r}"
        if plan.installs:
            plan.status = PARTIAL
    plan.time_s = time.perf_counter() - t_wall
    return plan


def _events(installs: list[Install], depot: int) -> list[dict[str, Any]]:
    ev: list[dict[str, Any]] = []
    for i in installs:
        picker = i.relay[0][0] if i.relay else i.robot
        ev.append({"t": i.pick_t[1], "event": "grasp", "robot": picker, "member": [i.a, i.b], "depot": depot})
        for k, h in enumerate(i.handover_t):
            ev.append({"t": h[1], "event": "handover", "robot": i.relay[k][0], "taker": i.relay[k + 1][0],
                       "member": [i.a, i.b], "stands": [i.relay[k][1], i.relay[k + 1][1]]})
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
