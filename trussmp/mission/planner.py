"""``plan_mission``: several robots on one truss, conflict-free on one clock.

Steps: load the truss (plus the mission's static obstacles) and every robot; plan each
robot alone (its own optimum with the moving obstacles: the lower bound); try
prioritised planning; if it is not already optimal, run CCBS (trussmp.mission.ccbs)
from the solo plans and keep the better plan. Independent planning (every robot
alone, conflicts ignored) and prioritised planning are reported as baselines.
"""

from __future__ import annotations

import logging
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import fcl
import numpy as np

from ..errors import QueryError
from ..motion import RefineOptions, SwingOptions, load_trajectory
from ..motion.failures import NO_FREE_APPROACH, START_BLOCKED, TIME_LIMIT
from ..robot import Robot, load_robot
from ..steps import build_step_graph
from ..truss import Truss, load_truss
from .bodies import Body, KeyframeBody, TrajectoryBody, bounding_radius
from .ccbs import Agent, Search, SearchResult, ban_twins, ccbs, prioritised, refine_solo
from .format import Mission, MissionFileError, load_mission
from .motion import Failed, Placed, Refiner, mirror_signs, mirrored
from .result import MissionPlan, MissionStatus, RobotPlan
from .sipp import Constraints, Sipp
from .timeline import INF, DurationModel, Heuristic, StateSpace

log = logging.getLogger(__name__)

METHODS = ("auto", "ccbs", "prioritised")


@dataclass
class MissionOptions:
    """method: ``auto`` (prioritised first, CCBS unless that is already optimal), ``ccbs`` or
    ``prioritised``. budget: constraint-tree nodes CCBS may expand. horizon_s: latest finish
    SIPP considers (default: twice the longest solo plan plus the sum of all). swing_checks:
    validity checks per OMPL attempt (``SwingOptions.max_checks``, a work budget). refine_budget: grip choices
    the refinement may try per swing while backtracking (``RefineOptions.retry_budget``). refine_backtrack:
    swings the refinement may back up (``RefineOptions.max_backtrack``); 0 by default: in a mission a
    route whose step fails costs a new route at route level, far less than backing up through it.
    max_rounds: motion-level rounds per robot in prioritised and solo planning. restarts: priority
    orders prioritised planning may try after the first fails (the failing robot promoted). baselines: also
    run prioritised planning when CCBS alone is asked for. suboptimality: CCBS's focal bound w >= 1
    (its plan's sum of durations is within w x the least cost it still had open; 1: best-first)."""

    method: str = "auto"
    budget: int = 200
    horizon_s: float | None = None
    swing_checks: int = 2500
    refine_budget: int = 6
    refine_backtrack: int = 0
    max_rounds: int = 60
    baselines: bool = True
    resolution: float = 0.01
    suboptimality: float = 1.05
    restarts: int = 8

    @classmethod
    def from_mission(cls, o: dict[str, Any], **given: Any) -> MissionOptions:
        """The options of a mission file's ``options:`` block; ``given`` (not None) take precedence."""
        d: dict[str, Any] = {"method": o.get("method", "auto"), "budget": int(o.get("budget", 200)),
                             "horizon_s": o.get("horizon_s"), "swing_checks": int(o.get("swing_checks", 2500)),
                             "max_rounds": int(o.get("max_rounds", 60)),
                             "suboptimality": float(o.get("suboptimality", 1.05)),
                             "restarts": int(o.get("restarts", 8))}
        d |= {k: v for k, v in given.items() if v is not None}
        return cls(**d)

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise QueryError(f"method: expected one of {', '.join(METHODS)}, got {self.method!r}")
        if self.budget < 1 or self.max_rounds < 1:
            raise QueryError("budget and max_rounds must be >= 1")
        if self.restarts < 0:
            raise QueryError("restarts must be >= 0")
        if not (self.suboptimality >= 1.0 and math.isfinite(self.suboptimality)):
            raise QueryError(f"suboptimality: expected a number >= 1, got {self.suboptimality!r}")


class RobotContext:
    """Everything one robot model needs: the robot, its collision scene and refiner, its
    state space, duration model, heuristic and SIPP (robots of one model share them)."""

    def __init__(self, truss: Truss, graph, robot: Robot, margin: float, seed: int, swing_checks: int,
                 refine_budget: int = 6, refine_backtrack: int = 0) -> None:
        from ..collision import Scene

        self.truss, self.robot = truss, robot
        options = RefineOptions(swing=SwingOptions(max_checks=swing_checks), margin=margin,
                                retry_budget=refine_budget, max_backtrack=refine_backtrack)
        self.scene = Scene(truss, robot, margin)
        self.refiner = Refiner(truss, robot, self.scene, options, seed, graph)
        self.space = StateSpace(graph)
        self.model = DurationModel(self.space, float(np.min(robot.max_velocity)), options.grip_time)
        self.heuristic = Heuristic(self.space, self.model)
        self.sipp: Sipp | None = None


def _node_zone(truss: Truss, robots: list[Robot], margin: float) -> float:
    """Radius around a ball centre that a robot docked there fills: ball + longest gripper shape."""
    grip = max((bounding_radius(s.kind, tuple(s.dims), 0.0) * 2 for r in robots for s in r.collision_shapes()
                if s.gripper is not None), default=0.1)
    return truss.node_radius + grip + margin


def _obstacle_node_constraints(truss: Truss, ob: KeyframeBody, zone: float, cons: Constraints) -> None:
    """Ball heads the obstacle comes within ``zone`` of are forbidden to every robot then (route level)."""
    t0, t1 = float(ob.times[0]), float(ob.times[-1])
    P = ob.poses_at(ob.times)[:, 0, :3, 3]
    path_len = float(np.linalg.norm(np.diff(P, axis=0), axis=1).sum()) if len(P) > 1 else 0.0
    n = max(2, math.ceil(path_len / 0.02) + 1)
    ts = np.linspace(t0, t1, n) if t1 > t0 else np.array([t0])
    poses = ob.poses_at(ts)[:, 0]
    lo = P.min(axis=0) - ob.radii[0] - zone
    hi = P.max(axis=0) + ob.radii[0] + zone
    near = np.flatnonzero(np.all((truss.xyz >= lo) & (truss.xyz <= hi), axis=1))
    geom = ob.geoms[0]
    obj = fcl.CollisionObject(geom, fcl.Transform())
    req, res = fcl.CollisionRequest(), fcl.CollisionResult()
    dt = (ts[1] - ts[0]) if len(ts) > 1 else 0.0
    for v in near.tolist():
        ball = fcl.CollisionObject(fcl.Sphere(zone), fcl.Transform(truss.xyz[v]))
        hit = []
        for T in poses:
            obj.setTransform(fcl.Transform(T[:3, :3], T[:3, 3]))
            hit.append(bool(fcl.collide(obj, ball, req, res)))
        hit_arr = np.array(hit)
        if not hit_arr.any():
            continue
        k = 0
        while k < len(ts):
            if not hit_arr[k]:
                k += 1
                continue
            m = k
            while m + 1 < len(ts) and hit_arr[m + 1]:
                m += 1
            a = 0.0 if k == 0 else ts[k] - dt
            b = INF if m == len(ts) - 1 else ts[m] + dt
            cons.forbid_node(v, max(0.0, a), b)
            k = m + 1


def _trajectory_obstacle(ob, margin: float, truss: Truss, cons: Constraints) -> TrajectoryBody:
    """Another robot's trajectory file as a moving obstacle; the ball heads it grips are taken."""
    tr = load_trajectory(ob.trajectory)
    robot = load_robot(tr.robot_path) if tr.robot_path is not None else load_robot("default")
    t = tr.t + ob.t_offset
    for g in tr.grips:
        gt = float(g["t"]) + ob.t_offset
        release = min((float(s["t_start"]) + ob.t_offset for s in tr.swings
                       if s.get("from_node") == g["node"] and float(s["t_start"]) + ob.t_offset >= gt - 1e-9),
                      default=INF)
        try:
            v = truss.index(int(g["node"]))
        except Exception:
            raise MissionFileError(f"obstacle {ob.name!r}: its trajectory grips node {g['node']}, "
                                   "which is not in the mission's truss") from None
        cons.forbid_node(v, max(0.0, gt if gt > t[0] + 1e-9 else 0.0), release)
    return TrajectoryBody(ob.name, robot, t, tr.q, tr.stance, tr.base_pose, margin)


def _check_task(truss: Truss, graph, name: str, start: int, goal: int) -> None:
    for role, nid in (("start", start), ("goal", goal)):
        try:
            i = truss.index(nid)
        except Exception:
            raise QueryError(f"robot {name!r}: {role} node {nid} is not in truss {truss.name!r}") from None
        if not graph.usable[i]:
            raise QueryError(f"robot {name!r}: {role} node {nid} is blocked or covered by an obstacle")


def plan_mission(mission: Mission | str | os.PathLike, options: MissionOptions | None = None,
                 seed: int | None = None) -> MissionPlan:
    """Plan every robot of ``mission`` (a :class:`Mission` or a mission file) conflict-free.

    Returns a :class:`MissionPlan`; an unsolvable mission is a status (``NO_PLAN``, ``BUDGET``,
    ``NO_MOTION``) with a message, bad input raises a :class:`~trussmp.TrussmpError`.
    """
    t_start = time.perf_counter()
    if not isinstance(mission, Mission):
        mission = load_mission(mission)
    if any(t.n_tasks for t in mission.robots):  # pick, handover, install, release: the assembly layer
        from ..assembly.execute import TaskOptions
        from ..assembly.taskplan import plan_task_mission

        return plan_task_mission(mission, mission.seed if seed is None else seed, TaskOptions.of(mission))
    if options is None:
        options = MissionOptions.from_mission(mission.options)
    seed = mission.seed if seed is None else seed
    truss = load_truss(mission.truss)
    if mission.static_obstacles:
        truss = truss.with_obstacles(tuple(truss.obstacles) + tuple(mission.static_obstacles))
    graph = build_step_graph(truss, *mission.reach)
    robots: dict[str, Robot] = {}
    for task in mission.robots:
        if task.robot not in robots:
            robots[task.robot] = load_robot(task.robot)
        _check_task(truss, graph, task.name, task.start, task.goal)
    # a robot that starts on gripper B is planned as its mirror image on gripper A (same motion)
    mirror: dict[str, np.ndarray] = {}
    for task in mission.robots:
        if task.holding == "B" and task.robot not in mirror:
            signs = mirror_signs(robots[task.robot])
            if signs is None:
                raise QueryError(f"robot {task.name!r}: holding B needs a robot whose two ends are alike "
                                 "(the refinement starts on gripper A); use holding A")
            mirror[task.robot] = signs
    contexts = {k: RobotContext(truss, graph, r, mission.margin, seed, options.swing_checks, options.refine_budget,
                                 options.refine_backtrack)
                for k, r in robots.items()}
    # moving obstacles: bodies for the motion level, forbidden ball heads for the route level
    shared = Constraints()
    bodies: list[Body] = []
    zone = _node_zone(truss, list(robots.values()), mission.margin)
    for ob in mission.moving_obstacles:
        if ob.trajectory is not None:
            bodies.append(_trajectory_obstacle(ob, mission.margin, truss, shared))
        else:
            kb = KeyframeBody(ob)
            _obstacle_node_constraints(truss, kb, zone, shared)
            bodies.append(kb)
    for ctx in contexts.values():
        ctx.sipp = Sipp(ctx.space, ctx.model, ctx.heuristic, shared)
    # canonical order: never the listing order or the names
    tasks = sorted(mission.robots, key=lambda r: (r.start, r.goal, r.robot))
    agents = [Agent(r.name, truss.index(r.start), truss.index(r.goal), contexts[r.robot], (r.start, r.goal, r.robot))
              for r in tasks]
    search = Search(agents, shared, bodies, INF, mission.margin, options.resolution)
    plan = MissionPlan(MissionStatus.NO_MOTION, mission=mission, truss=truss)

    # warm start: each robot's plan as `trussmp plan` makes it (shortest route, lazy replanning) teaches
    # the duration model which swings exist and how long they take, and which steps to leave out
    t0 = time.perf_counter()
    for a in agents:
        _warm_start(a, truss, graph)
    search.stats.motion_time_s += time.perf_counter() - t0
    # each robot alone: the lower bound, the root of CCBS and the independent baseline
    solo: list[tuple[Any, Placed]] = []
    for i in range(len(agents)):
        out = refine_solo(search, i, options.max_rounds)
        if isinstance(out, str):
            plan.message = f"robot {agents[i].name!r} cannot reach its goal even alone: {out}"
            _finish(plan, search, t_start)
            return plan
        _protect(agents[i], out[0])
        solo.append(out)
    # the durations may have been learnt after an early robot's solo plan: re-plan until stable
    for i in range(len(agents)):
        out = refine_solo(search, i, options.max_rounds)
        if not isinstance(out, str):
            _protect(agents[i], out[0])
            solo[i] = out
    solo_t = [r.finish for r, _ in solo]
    search.horizon = options.horizon_s or (2 * max(solo_t) + sum(solo_t))
    independent = _independent(search, [p for _, p in solo])
    plan.baselines["independent"] = independent
    order = sorted(range(len(agents)), key=lambda i: (-solo_t[i], agents[i].key))

    best: SearchResult | None = None
    method = ""
    pp: SearchResult | None = None
    if options.method in ("auto", "prioritised") or options.baselines:
        t0 = time.perf_counter()
        pp = prioritised(search, order, options.max_rounds, options.restarts)
        pp_time = time.perf_counter() - t0
        plan.baselines["prioritised"] = _summary(pp, solo_t)
        plan.timings["prioritised"] = pp_time
        if pp.status == "FOUND" and options.method != "ccbs":
            best, method = pp, "prioritised"
    # CCBS's plan is within w x the least cost it has open, which is at most the optimum: a
    # prioritised plan within w x the sum of the solo optima (a lower bound of every plan) meets
    # that bound already
    lb = math.fsum(solo_t)
    if options.method == "ccbs" or (options.method == "auto" and
                                    (best is None or _sum(best) > options.suboptimality * lb + 1e-6)):
        t0 = time.perf_counter()
        cb = ccbs(search, options.budget, [r for r, _ in solo], options.suboptimality,
                  _sum(best) if best is not None else math.inf)
        plan.timings["ccbs"] = time.perf_counter() - t0
        plan.stats["ccbs_status"] = cb.status
        if cb.status == "FOUND" and (best is None or _sum(cb) <= _sum(best) + 1e-9):
            best, method = cb, "ccbs"
        elif best is None:
            plan.status = MissionStatus(cb.status)
            plan.message = cb.message
            plan.conflicts = cb.history
    if best is None:
        if pp is not None and options.method == "prioritised":
            plan.status = MissionStatus(pp.status)
            plan.message = pp.message
        _finish(plan, search, t_start)
        return plan
    assert best.routes is not None and best.placed is not None
    plan.status, plan.method, plan.conflicts = MissionStatus.FOUND, method, best.history
    makespan = max(r.finish for r in best.routes)
    # the lower bound: each robot alone, under what the duration model knows by now (the model
    # learns during the search, so the solo plan made at the start may no longer be the optimum)
    lower = []
    for i in range(len(agents)):
        r0 = search.plan_one(i, Constraints())
        lower.append(min(solo_t[i], r0.finish) if r0 is not None else solo_t[i])
    by_name = {}
    for i, (a, r, p) in enumerate(zip(agents, best.routes, best.placed)):
        ids = list(search.ids(i, r))
        first = r.swings[0].t0 if r.swings else 0.0
        wait = r.finish - sum(p.refined.slots)
        task = next(t for t in mission.robots if t.name == a.name)
        traj = p.trajectory(makespan)
        if task.holding == "B":
            traj = mirrored(traj, mirror[task.robot])
        by_name[a.name] = RobotPlan(a.name, ids[0], ids[-1], ids, first, r.finish, max(0.0, wait),
                                    list(search.ids(i, solo[i][0])), lower[i], traj, a.ctx.robot)
    plan.robots = [by_name[t.name] for t in mission.robots]  # listing order for output
    _finish(plan, search, t_start)
    return plan


def _warm_start(a: Agent, truss: Truss, graph, max_replans: int = 25) -> None:
    """The robot's plan as ``trussmp plan`` makes it (shortest route, lazy replanning: a step it cannot
    make leaves the graph with its twins), refined by the mission's refiner so that its swings are
    replayed later and the duration model learns their slots."""
    from ..routing import plan_route

    ctx = a.ctx
    ids = truss.node_ids
    start, goal = int(ids[a.start]), int(ids[a.goal])
    exact: list[tuple[int, int]] = []
    twins = ctx.refiner.memory is not None
    for _ in range(max_replans + 1):
        res = None
        if twins:
            res = plan_route(graph.without_steps(exact + ctx.refiner.memory.failed_pairs()), start, goal, "astar")
            if not res.found:
                twins = False
        if not twins:
            res = plan_route(graph.without_steps(exact), start, goal, "astar")
        if res is None or not res.found:
            return
        route = tuple(int(v) for v in res.nodes)
        ref = ctx.refiner.refine(route)
        if isinstance(ref, Failed):
            exact.append((ref.holding, ref.target))
            ctx.model.ban_step(truss.index(ref.holding), truss.index(ref.target))
            ban_twins(ctx)
            if ref.kind == NO_FREE_APPROACH:
                exact.extend((int(ids[j]), ref.target) for j in graph.neighbors(truss.index(ref.target)))
            elif ref.kind in (START_BLOCKED, TIME_LIMIT):
                return
            continue
        idx = [truss.index(v) for v in route]
        s = ctx.space.state(None, idx[0])
        made = []
        for k in range(1, len(idx)):
            tr = ctx.space.transition(s, idx[k])
            ctx.model.learn(tr, ref.slots[k - 1])
            made.append(tr)
            s = ctx.space.state(idx[k - 1], idx[k])
        # refined whole: the failures of the robots warmed up after this one must not cut it off
        ctx.model.protect(made)
        return


def _protect(a: Agent, route: Any) -> None:
    """A robot's own plan was refined whole: no failure learnt elsewhere takes its swings away."""
    a.ctx.model.protect([sw.transition for sw in route.swings])


def _sum(r: SearchResult) -> float:
    return float(sum(x.finish for x in r.routes or []))


def _summary(r: SearchResult, solo_t: list[float]) -> dict[str, Any]:
    d: dict[str, Any] = {"status": r.status, "orders_tried": r.orders_tried}
    if r.status == "FOUND":
        fin = [x.finish for x in r.routes or []]
        d |= {"makespan_s": max(fin), "sum_of_durations_s": math.fsum(fin),
              "sum_over_lower_bound": math.fsum(fin) / math.fsum(solo_t), "conflicts_resolved": len(r.history)}
    else:
        d["message"] = r.message
    return d


def _independent(search: Search, placed: list[Placed]) -> dict[str, Any]:
    """Every robot alone, conflicts ignored: how many pairs would collide or share a ball head."""
    n = len(placed)
    routes = [p.timed for p in placed]
    bad = 0
    kinds = {"ball head": 0, "robots": 0}
    for i in range(n):
        for j in range(i + 1, n):
            c = search.ball_head_conflict([routes[i], routes[j]])
            if c is not None:
                bad += 1
                kinds["ball head"] += 1
                continue
            if search.robot_conflict(placed, [(i, j)]) is not None:
                bad += 1
                kinds["robots"] += 1
    fin = [r.finish for r in routes]
    return {"pairs": n * (n - 1) // 2, "colliding_pairs": bad, "by_kind": kinds, "collision_free": bad == 0,
            "makespan_s": max(fin), "sum_of_durations_s": math.fsum(fin)}


def _finish(plan: MissionPlan, search: Search, t_start: float) -> None:
    s = search.stats
    contexts = {id(a.ctx): a.ctx for a in search.agents}.values()
    plan.stats |= {"ct_expansions": s.expansions, "ct_generated": s.generated, "sipp_calls": s.sipp_calls,
                   "sipp_expansions": s.sipp_expansions, "refinements": sum(c.refiner.calls for c in contexts),
                   "replans_for_durations": s.replans_for_durations, "banned_steps": s.banned_steps}
    plan.time_s = time.perf_counter() - t_start
    plan.timings |= {"route_level": s.route_time_s, "motion_level": s.motion_time_s, "total": plan.time_s}


__all__ = ["METHODS", "MissionOptions", "Path", "plan_mission"]
