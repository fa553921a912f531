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

from ..mission.timeline import INF
from ..truss import Truss
from .bound import lower_bound, relay_lower_bound
from .insertion import CONNECTOR_M, STROKE_M, InstalledScene, lateral_candidates, member_sweep
from .legs import Structure, intervals_to_cons, plan_leg, plan_legs
from .problem import AssemblyProblem, NewMember, _pair, check_problem
from .relay import HANDOVER_RANGE_OF_REACH, PICK_RANGE_OF_REACH, RelayGeometry, RelayRanges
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

    def __post_init__(self) -> None:
        if self.solo not in ("alone", "allowed"):
            raise AssemblyInputError(f"options.solo: expected alone or allowed, got {str(self.solo)[:30]!r}")
        if self.carry not in ("relay", "stowed"):
            raise AssemblyInputError(f"options.carry: expected relay or stowed, got {str(self.carry)[:30]!r}")
        for key in ("handover_s", "pick_s", "insert_speed_m_s", "seat_s", "release_s", "stroke_m", "connector_m"):
            v = getattr(self, key)
            bad = not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0
            if bad or (key == "insert_speed_m_s" and v == 0):
                raise AssemblyInputError(f"options.{key}: expected a finite number >= 0, got {v!r}"[:120])
        for key in ("max_member_m", "reach_m", "pick_range_m", "handover_range_m"):
            v = getattr(self, key)
            if v is not None and (not math.isfinite(v) or v <= 0):
                raise AssemblyInputError(f"options.{key}: expected a positive number, got {v!r}"[:120])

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

    # ---- relay carrying: no robot steps while it holds a member ----------------------------------
    ranges = RelayRanges(
        o.pick_range_m if o.pick_range_m is not None else PICK_RANGE_OF_REACH * reach,
        o.handover_range_m if o.handover_range_m is not None else HANDOVER_RANGE_OF_REACH * reach,
        tuple(float(x) for x in pos[depot.node] + np.asarray(o.rack_offset, float)))  # type: ignore[arg-type]
    plan.ranges = ranges
    geo = RelayGeometry(pos, depot.node, ranges)
    min_len = 1 if (o.solo == "allowed" or len(names) == 1) else 2
    hold = dict.fromkeys(names, 0.0)  # a robot of a chain stays on its stand until the relay ends
    since = dict.fromkeys(names, 0.0)  # since when it stands where it stands
    rack: list[tuple[float, float]] = []  # pick slots at the one rack (serial)
    relay_tasks: dict[str, list[dict[str, Any]]] = tasks
    if o.carry == "relay":
        res[depot.node] = [(0.0, INF, "rack")]  # the rack stands over the depot's ball head: no robot grips it

    def install_stands(m: NewMember, nodes: frozenset[int]) -> set[int]:
        st_blocked = problem.target.blocked_nodes
        return {s for s in nodes if s not in (m.a, m.b, depot.node) and s not in st_blocked and _near(s, m)}

    def avail(r: str, s: int, st: Structure) -> float:
        if rpos[r] == s:
            return tfree[r]
        return max(tfree[r], hold[r]) + st.travel(rpos[r], s)

    def assign(chain: tuple[int, ...], st: Structure) -> tuple[list[str], list[float]] | None:
        """Robots for the chain's stands: a robot standing on one takes it, the rest go to the robot that
        gets there first (estimated; ties by name)."""
        who: list[str | None] = [None] * len(chain)
        for i, s in enumerate(chain):
            for r in names:
                if rpos[r] == s:
                    who[i] = r
        used = {r for r in who if r is not None}
        for i, s in enumerate(chain):
            if who[i] is None:
                opts = sorted((avail(r, s, st), names.index(r), r) for r in names if r not in used)
                if not opts or opts[0][0] >= INF:
                    return None
                who[i] = opts[0][2]
                used.add(opts[0][2])
        ws = [w for w in who if w is not None]
        return ws, [avail(r, s, st) for r, s in zip(ws, chain, strict=True)]

    def rack_slot(t: float) -> float:
        """Earliest start >= t of a pick that overlaps no other at the rack."""
        for _ in range(len(rack) + 2):
            clash = [hi for lo, hi in rack if lo < t + o.pick_s - 1e-9 and hi > t + 1e-9]
            if not clash:
                return t
            t = max(clash)
        return t

    def seat_start(m: NewMember, seat_nodes: tuple[int, ...], t_arr: float, resv: dict, me: str) -> float | None:
        """When the member may seat: its ball heads in place, members seating later than that not finding it
        in their path, and no other robot gripping a ball head it seats on."""
        s = max([t_arr] + [ready[n] for n in seat_nodes])
        for _ in range(10_000):
            s2 = s
            for _m2, sw2, end2 in committed:
                if end2 > s2 and _hits_strut(sw2, m.key) is not None:
                    s2 = max(s2, end2)
            for n in seat_nodes:
                for lo, hi, who in sorted(resv.get(n, [])):
                    if who not in (me, "rack") and lo < s2 + o.install_s - 1e-9 and hi > s2 + 1e-9:
                        s2 = hi
            if s2 >= INF:
                return None
            if s2 <= s + 1e-9:
                return s2
            s = s2
        return None

    def relay_reason(m: NewMember, nodes: frozenset[int]) -> str:
        """Why member ``m`` has no relay on the structure ``nodes`` (which is all there will be)."""
        if not (m.a in nodes or m.b in nodes):
            return "neither of its ball heads is ever in place"
        ins = install_stands(m, nodes)
        if not ins:
            return f"no ball head within reach ({reach:.3f} m) of both its ends"
        need = geo.hops_needed(nodes, {m.a, m.b}, ins, min_len)
        k = len(names)
        if need is None and min_len > 1 and geo.hops_needed(nodes, {m.a, m.b}, ins) == 1:
            return ("only a robot picking and installing it alone reaches it (solo installs are for a team of one: "
                    "options.solo allowed)")
        if need is None:
            return (f"no stand within reach of both its ends is linked to the rack by stands within the handover "
                    f"range ({ranges.handover_m:.3f} m) of each other and the pick range ({ranges.pick_m:.3f} m)")
        if k == 1:
            return (f"no stand within reach ({reach:.3f} m) of both its ends is within the pick range "
                    f"({ranges.pick_m:.3f} m) of the rack at node {depot.node}: a relay of {need} robots is needed")
        return f"it needs a relay of {need} robots, the team has {k}"

    def relay_candidates(nodes: frozenset[int], st: Structure) -> list[tuple]:
        cands = []
        prefer = set(rpos.values())
        for m in sorted(remaining.values(), key=lambda m: m.key):
            if m.key in refused or not (m.a in nodes or m.b in nodes):
                continue
            ins = install_stands(m, nodes)
            if not ins:
                continue
            ends_in = [n for n in (m.a, m.b) if n in ready]
            best = None
            for s, chain in sorted(geo.chains(nodes, {m.a, m.b}, ins, len(names), prefer, min_len).items()):
                got = assign(chain, st)
                if got is None:
                    continue
                who, arr = got
                t = max(arr[0], rack_slot(arr[0])) + o.pick_s
                for a_i in arr[1:]:
                    t = max(t, a_i) + o.handover_s
                est = max(t, max(ready[n] for n in ends_in)) + o.install_s
                key = (est, len(chain), s)
                if best is None or key < best[0]:
                    best = (key, chain, who)
            if best is None:
                continue
            unlock = sum(1 for y in remaining.values() if y.key != m.key and (set(y.key) & set(m.key)) - set(ready))
            cands.append((best[0][0], -unlock, m.key, best[1], best[2], m))
        cands.sort(key=lambda c: c[:3])
        return cands

    def try_relay(st: Structure, m: NewMember, chain: tuple[int, ...], who: list[str], sw: tuple) -> bool:
        """Plan the chain's walks, the pick, the handovers and the install; commit if every leg is found."""
        nonlocal order
        sweep, a, b, new_node, _free = sw
        seat_nodes = (a,) if new_node is not None else (a, b)
        resv = {n: list(v) for n, v in res.items()}
        arrivals: list[float] = []
        moves: list[tuple[str, list[int], float, float]] = []
        for r, s in zip(who, chain, strict=True):
            if rpos[r] == s:
                arrivals.append(tfree[r])
                continue
            t_go = max(tfree[r], hold[r])
            x = rpos[r]
            resv[x] = [iv for iv in resv.get(x, []) if not (iv[2] == r and iv[1] >= INF)] + [(since[r], t_go, r)]
            leg = plan_leg(st, r, x, s, t_go, resv, o, stats)
            if leg is None:
                return False
            route, t_arr, occ = leg
            for node, ivs in occ.items():
                for lo, hi in ivs:
                    resv.setdefault(node, []).append((lo, hi, r))
            resv.setdefault(s, []).append((t_arr, INF, r))
            arrivals.append(t_arr)
            moves.append((r, route, t_go, t_arr))
        p0 = rack_slot(arrivals[0])
        pick_t = (p0, p0 + o.pick_s)
        t = pick_t[1]
        hos: list[tuple[float, float]] = []
        for a_i in arrivals[1:]:
            h0 = max(t, a_i)
            hos.append((h0, h0 + o.handover_s))
            t = h0 + o.handover_s
        s0 = seat_start(m, seat_nodes, t, resv, who[-1])
        if s0 is None:
            return False
        inst_t = (s0, s0 + o.install_s)
        # commit
        res.clear()
        res.update(resv)
        for node in seat_nodes:
            res.setdefault(node, []).append((inst_t[0], inst_t[1], who[-1]))
        rack.append(pick_t)
        for r, route, t_go, t_arr in moves:
            relay_tasks[r].append({"task": "move", "nodes": route, "t": [t_go, t_arr]})
            rpos[r], since[r] = route[-1], t_arr
        key = [m.a, m.b]
        ends = [pick_t[1]] + [h[1] for h in hos] + [inst_t[1]]
        relay_tasks[who[0]].append({"task": "pick", "depot": depot.node, "member": m.kind, "length": m.length,
                                    "between": key, "stand": chain[0], "t": list(pick_t)})
        for i, h in enumerate(hos):
            g, tk = who[i], who[i + 1]
            relay_tasks[g].append({"task": "handover", "partner": tk, "role": "give", "between": key,
                                   "stand": chain[i], "t": list(h)})
            relay_tasks[tk].append({"task": "handover", "partner": g, "role": "take", "between": key,
                                    "stand": chain[i + 1], "t": list(h)})
        relay_tasks[who[-1]].append({"task": "install", "between": [a, b], "member": m.kind, "stand": chain[-1],
                                     "t": list(inst_t)})
        relay_tasks[who[-1]].append({"task": "release", "t": [inst_t[1], inst_t[1]]})
        for i, r in enumerate(who):  # its part ends with the handover it gives (the installer's: the install)
            tfree[r] = ends[i + 1]
            hold[r] = inst_t[1]
        plan.installs.append(Install(order, m.a, m.b, m.kind, who[-1], chain[-1], new_node, pick_t, inst_t,
                                     sweep.kind, sweep.direction, tuple(zip(who, chain, strict=True)), tuple(hos)))
        order += 1
        committed.append((m, sweep, inst_t[1]))
        installed.append(m.key)
        scene.add_strut(m.a, m.b, m.radius)
        version[0] += 1
        free_cache.clear()
        if new_node is not None:
            ready[new_node] = inst_t[1]
            scene.add_node(new_node)
            res.setdefault(new_node, []).append((0.0, inst_t[1], "new ball head"))
        del remaining[m.key]
        return True

    def relay_step_aside(st: Structure, skip: set[str], tried: list[tuple[int, int]]) -> str | None:
        """A robot standing on a ball head a member tried now seats on steps, once its relay is over, to the
        nearest ball head no member still to come seats on (failing that: none of the first three tried, or
        of the first one)."""
        blockers = {n for key in tried for n in key}
        every = {depot.node} | {n for m in remaining.values() for n in m.key}
        tiers = [every, {n for key in tried[:3] for n in key} | {depot.node}, set(tried[0]) | {depot.node}]
        for avoid in tiers:
            for r in sorted(names, key=lambda r: (max(tfree[r], hold[r]), names.index(r))):
                x = rpos[r]
                if r in skip or x not in blockers:
                    continue
                others = {rpos[w] for w in names if w != r}
                spots = sorted((n for n in st.ids if n not in avoid and n not in others),
                               key=lambda n: (st.travel(x, n), n))
                for n in spots:
                    if st.travel(x, n) >= INF:
                        break
                    t_go = max(tfree[r], hold[r])
                    resv = {k: list(v) for k, v in res.items()}
                    resv[x] = [iv for iv in resv.get(x, []) if not (iv[2] == r and iv[1] >= INF)] + \
                        [(since[r], t_go, r)]
                    leg = plan_leg(st, r, x, n, t_go, resv, o, stats)
                    if leg is None:
                        continue
                    route, t_arr, occ = leg
                    for node, ivs in occ.items():
                        for lo, hi in ivs:
                            resv.setdefault(node, []).append((lo, hi, r))
                    resv.setdefault(n, []).append((t_arr, INF, r))
                    res.clear()
                    res.update(resv)
                    relay_tasks[r].append({"task": "move", "nodes": route, "t": [t_go, t_arr]})
                    rpos[r], since[r], tfree[r], hold[r] = n, t_arr, t_arr, t_arr
                    stats["step_asides"] = stats.get("step_asides", 0) + 1
                    return r
        return None

    def relay_loop() -> None:
        stepped: set[str] = set()
        while remaining:
            stats["dispatches"] += 1
            if stats["dispatches"] > o.max_dispatches:
                plan.reason = f"work budget of {o.max_dispatches} dispatches spent with {len(remaining)} members left"
                return
            nodes = frozenset(ready)  # ball heads still to arrive are forbidden until they do (res)
            st = structure(nodes)
            stats["structures"] = len(cache)
            cands = relay_candidates(nodes, st)
            ordered: list[tuple[tuple, tuple]] = []
            deferred: list[tuple[tuple, tuple]] = []
            for c in cands:
                sw = free_sweep(c[5], c[3][-1])
                if sw[0] is None:
                    continue
                (deferred if blocks_later(c[5]) is not None else ordered).append((c, sw))
            ordered += deferred
            done = False
            for c, sw in ordered[:o.tries_per_dispatch]:
                if try_relay(st, c[5], c[3], c[4], sw):
                    done = True
                    break
            if done:
                stepped.clear()
                continue
            if not ordered:
                for m in sorted(remaining.values(), key=lambda m: m.key):
                    ins = install_stands(m, nodes)
                    why = relay_reason(m, nodes)
                    if ins and geo.chains(nodes, {m.a, m.b}, ins, len(names), min_len=min_len):
                        s = min(ins, key=lambda s: (np.linalg.norm(pos[s] - pos[m.a]), s))
                        fs = free_sweep(m, s) if (m.a in ready or m.b in ready) else (None, why)
                        why = fs[1] if fs[0] is None else "no relay could be planned"
                    refused[m.key] = why
                return
            stats["waits"] += 1
            moved = relay_step_aside(st, stepped, [c[2] for c, _sw in ordered])
            if moved is None:
                for c, _sw in ordered:
                    refused[c[2]] = "no relay's walks or seat found: the other robots' stands are in the way"
                plan.reason = (f"{len(remaining)} member(s) left: no relay's walks or seat found (robots in the way); "
                               f"first: {ordered[0][0][2][0]}-{ordered[0][0][2][1]}")
                return
            stepped.add(moved)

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
        relay_loop()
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
