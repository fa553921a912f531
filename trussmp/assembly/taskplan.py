"""``plan_task_mission``: a mission whose robots carry task lists, planned into joint motions on one clock.

What :func:`trussmp.plan_mission` calls when a robot has ``tasks:`` (docs/assembly.md, "Task lists
executed"): validation (one-line errors), the order of the steps and the members' lives
(:mod:`~trussmp.assembly.schedule`), the walks of the robots that move first (:mod:`~trussmp.assembly.moves`),
each life solved backwards (:mod:`~trussmp.assembly.sites`; before any motion, or when it is picked once
one of its robots has walked after an arm task) and the steps played, walks among them
(:mod:`~trussmp.assembly.execute`), trying the next solved site when a motion is not found.
"""

from __future__ import annotations

import copy
import logging
import math
import time
from typing import Any

import numpy as np

from ..motion.swing import SwingOptions
from ..robot import load_robot
from ..truss import Truss, load_truss
from .bases import first_sites as _first_sites
from .bases import rack_list as _rack_list
from .bases import rebase as _rebase
from .bases import upfront as _upfront
from .execute import (
    Executor,
    MotionFailed,
    Segment,
    TaskOptions,
    TaskRun,
    Unsolvable,
    _place_idle,
    lives_of,
    rack_poses,
    rack_spacing,
)
from .member import Member, MemberError, check_holdable
from .moves import Arrival, plan_walk, plan_walk_from
from .redock import redock
from .scenes import Pose, SafetyStop, shape_obstacles, with_strut
from .schedule import leading_moves, schedule
from .sites import Actor, Life, SiteSearch
from .stock import AssemblyInputError
from .tasks import check_task_lists

log = logging.getLogger(__name__)


def _validate(mission: Any, truss: Truss, robots: dict[str, Any], actors: dict[str, Actor]) -> None:
    if mission.moving_obstacles:
        raise AssemblyInputError("obstacles: moving obstacles are not modelled together with task lists")
    for r in mission.robots:
        if not r.n_tasks:
            raise AssemblyInputError(f"robots.{r.name[:30]}: in a mission with task lists every robot carries one")
        if r.goal != r.start:
            raise AssemblyInputError(f"robots.{r.name[:30]}.goal: a robot with a task list stays on its start "
                                     f"node {r.start}; leave goal out")
        for i, t in enumerate(r.tasks):  # a member the picking gripper cannot hold, before anything else
            if t.kind == "pick" and not isinstance(t.member, str):
                try:
                    check_holdable(Member("m", float(t.member), radius=truss.strut_radius,
                                          seat_radius=truss.node_radius), robots[r.name].spec, actors[r.name].free)
                except MemberError as exc:
                    why = str(exc).removeprefix("member m: ")
                    raise AssemblyInputError(f"robots.{r.name[:30]}.tasks[{i}].pick: the member's {why}") from None


def _racked(lives: dict[str, Any], truss: Truss, actors: dict[str, Actor], o: TaskOptions, mission: Any
            ) -> dict[str, np.ndarray]:
    """Every member's rack slot pose (:func:`~trussmp.assembly.rack.rack_poses`), the slots spaced for the
    widest jaws of the team's grippers."""
    jaw = max(float(c.radius) for a in actors.values() for c in (a.robot.spec.modules[0], a.robot.spec.modules[-1]))
    radius = max((lf.member.radius for lf in lives.values()), default=truss.strut_radius)
    return rack_poses(lives, truss, o.depot_offset, rack_spacing(radius, jaw, mission.margin))


def _first_task(steps: list[Any], robot: str) -> tuple[str, int] | None:
    """(robot, task index) of ``robot``'s first arm task (either side of a handover), or None."""
    for st in steps:
        if st.kind == "walk":
            continue
        if st.robot == robot:
            return robot, st.index
        if st.other == robot and st.other_index is not None:
            return robot, st.other_index
    return None


def plan_task_mission(mission: Any, seed: int, options: TaskOptions | None = None) -> Any:
    """Plan a mission whose robots carry task lists; returns a :class:`~trussmp.mission.result.MissionPlan`
    (``FOUND`` with ``execution`` set, or ``NO_MOTION`` with the reason). Bad input raises."""
    from ..mission.result import MissionPlan, MissionStatus

    t_start = time.perf_counter()
    o = options or TaskOptions()
    truss = load_truss(mission.truss)
    if mission.static_obstacles:
        truss = truss.with_obstacles(tuple(truss.obstacles) + tuple(mission.static_obstacles))
    robots = {}
    for r in mission.robots:
        truss.index(r.start, f"robot {r.name[:30]!r} start")
        robots[r.name] = load_robot(r.robot)
    actors = {r.name: Actor(r.name, robots[r.name], r.holding, r.start) for r in mission.robots}
    _validate(mission, truss, robots, actors)
    tasks = {r.name: r.tasks for r in mission.robots}
    xyz = {int(n): truss.xyz[i] for i, n in enumerate(truss.node_ids.tolist())}
    check_task_lists(tasks, xyz, {})
    lead = {n: leading_moves(ts) for n, ts in tasks.items()}
    movers = [r.name for r in sorted(mission.robots, key=lambda r: (r.start, r.name)) if lead[r.name]]
    final = {n: (lead[n][-1] if lead[n] else a.node) for n, a in actors.items()}
    order = [r.name for r in sorted(mission.robots, key=lambda r: (r.start, r.name))]
    steps, lives = schedule(tasks, order, truss, {n: rb.spec for n, rb in robots.items()},
                            {n: a.free for n, a in actors.items()}, {n: a.node for n, a in actors.items()})
    plan = MissionPlan(MissionStatus.NO_MOTION, mission=mission, truss=truss, method="tasks")
    rng = np.random.default_rng(seed)
    stands = {n: xyz[v] for n, v in final.items()}
    walks: list[Arrival] = []
    try:
        if movers:
            got = _walks(mission, truss, actors, movers, lead, lives, stands, rng, o, seed)
            if isinstance(got, str):
                raise Unsolvable(got)
            walks = got
        ex, solved = _execute(mission, truss, actors, lives, steps, stands, xyz, rng, o, seed, walks)
    except (Unsolvable, SafetyStop) as exc:
        plan.message = str(exc)
        plan.failed_at = getattr(exc, "where", None)
        plan.time_s = time.perf_counter() - t_start
        return plan
    run = TaskRun(truss, ex.truss, actors, robots, solved, ex.segments, ex.events, ex.payloads, ex.held, ex.clock)
    run.walks = {n: [w for w in [*walks, *ex.walks] if w.name == n] for n in actors}
    run.walks = {n: ws for n, ws in run.walks.items() if ws}
    run.lead = {w.name for w in walks}
    run.initial, run.q0 = ex.initial, ex.q0
    run.events.sort(key=lambda e: (e["t"], ["redock", "grasp", "handover", "install", "release"].index(e["event"])))
    _fill(plan, run, mission, robots)
    plan.time_s = time.perf_counter() - t_start
    plan.timings = {"total": plan.time_s}
    return plan


def _start_pose(truss: Truss, a: Actor, obstacles_truss: Truss) -> tuple[np.ndarray, np.ndarray] | None:
    """Where a robot that has still to walk waits: as the refinement starts it (first free start
    approach, first collision-free stowed pose)."""
    from ..collision import Scene, Stance
    from ..motion.grips import grip_pose, start_candidates
    from ..motion.stow import stow_candidates

    scene = Scene(obstacles_truss, a.robot, 0.005)
    for a0 in start_candidates(truss, a.node):
        base = grip_pose(truss, a.node, a0)
        st = Stance("A", a.node, base, {"B": set()})
        for q in stow_candidates(a.robot):
            if scene.is_valid(q, st):
                return base, q
    return None


def _walks(mission: Any, truss: Truss, actors: dict[str, Actor], movers: list[str], lead: dict[str, list[int]],
           lives: dict[str, Any], stands: dict[str, np.ndarray], rng: np.random.Generator, o: TaskOptions,
           seed: int) -> list[Arrival] | str:
    """The movers' walks, one after the other (canonical order). The others' bases come from a first site
    solve with every mover standing where it goes; a mover still to walk waits in the pose its walk will
    start from (checked when it walks); after its walk a mover stands where it arrived, its base fixed."""
    starts = {n: actors[n].node for n in movers}
    for n in movers:
        actors[n].node = lead[n][-1]
    try:
        _first_sites(lives, truss, actors, stands, mission.margin, rng, o, _racked(lives, truss, actors, o, mission))
    finally:
        for n in movers:
            actors[n].node, actors[n].base = starts[n], None
    still = {n: b for n, b in actors.items() if n not in movers}
    _place_idle(still, truss, {n: truss.xyz[i] for i, n in enumerate(truss.node_ids.tolist())})
    poses: dict[str, Pose] = {}
    for n, b in still.items():
        assert b.base is not None
        b.q_stow = SiteSearch(truss, actors, stands, mission.margin, rng)._stow(b, b.base)
        if b.q_stow is None:
            return f"robot {n!r}: no collision-free stowed pose on node {b.node}"
        poses[n] = Pose(n, b.robot, b.stance, b.node, b.base, b.q_stow)
    waiting: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for n in movers:
        sp = _start_pose(truss, actors[n], truss)
        if sp is None:
            return f"robot {n!r}: no collision-free start grip and stowed pose on node {actors[n].node}"
        waiting[n] = sp
        poses[n] = Pose(n, actors[n].robot, "A", actors[n].node, sp[0], sp[1])
    out: list[Arrival] = []
    taken = {b.node: {b.node} for b in actors.values()}
    clock = 0.0
    for n in movers:
        a = actors[n]
        others = [p for m, p in poses.items() if m != n]
        blocked = set().union(*(v for m, v in taken.items() if m != a.node))
        arr = plan_walk(truss, a, lead[n], others, blocked, mission.reach, mission.margin, o.swing_checks, seed,
                        stow=waiting[n][1])
        if isinstance(arr, str):
            return arr
        tr = arr.traj
        if out and not (np.allclose(tr.base_pose[0], waiting[n][0], atol=1e-9)
                        and np.allclose(tr.q[0], waiting[n][1])):
            return f"robot {n!r}: its walk starts in another pose than the robots that walked before it avoided"
        arr.t0 = clock
        clock += float(tr.t[-1] - tr.t[0])
        del taken[a.node]
        taken[arr.node] = {arr.node, arr.leaving}
        a.stance, a.node, a.base = arr.stance, arr.node, arr.base
        poses[n] = Pose(n, a.robot, tr.stance[-1], int(tr.stance_node[-1]), tr.base_pose[-1], arr.q)
        out.append(arr)
    return out


def _execute(mission: Any, truss: Truss, actors: dict[str, Actor], lives: dict[str, Any], steps: list,
             stands: dict[str, np.ndarray], xyz: dict[int, np.ndarray], rng: np.random.Generator, o: TaskOptions,
             seed: int, walks: list[Arrival]) -> tuple[Executor, dict[str, Life]]:
    """Sites solved and steps played, the next site of a life tried when one of its motions is not found.

    The lives before the first one whose robots walk after an arm task are solved before any motion
    (choosing the bases of robots that have not walked); that one and every later life is solved when
    its first step comes, from where its robots then stand, their bases fixed. A walk after arm tasks is
    planned when its step comes (:func:`trussmp.assembly.moves.plan_walk_from`), from the robot's pose
    then, over the structure as built so far; a walk planned once is reused when a later site is tried and
    everything it depends on is as it was."""
    solved: dict[str, Life] = {}
    gens: dict[str, Any] = {}
    after: dict[str, dict[str, Any]] = {}  # bases right after each life was chosen
    pre: dict[str, tuple[Truss, dict[str, Any]]] = {}  # the structure and bases before each life was chosen
    names = list(lives)
    upfront = _upfront(lives)
    pos0 = {n: (a.stance, a.node) for n, a in actors.items()}
    base0: dict[str, Any] = {}
    slots = _racked(lives, truss, actors, o, mission)
    racks = {n: (lf.member, slots[n]) for n, lf in lives.items()}
    index = {n: i for i, n in enumerate(actors)}
    cache: dict[tuple, Arrival | str] = {}

    def walker(ex: Executor, st: Any) -> Arrival | str:
        n = st.robot
        a = ex.actors[n]
        key = (n, st.index, st.nodes, st.land, ex.truss.struts.tobytes(), tuple(sorted(ex.racked)),
               tuple((m, b.stance, b.node, np.asarray(b.base).tobytes(), ex.q[m].tobytes(), ex.leaving.get(m),
                      None if ex.holding[m] is None else ex.holding[m].member.name)  # type: ignore[union-attr]
                     for m, b in ex.actors.items()))
        if key not in cache:
            wseed = int(np.random.SeedSequence([seed, index[n], st.index]).generate_state(1)[0])
            cache[key] = plan_walk_from(ex.truss, a, ex.q[n], list(st.nodes), ex.obstacles(n), ex.taken(n),
                                        mission.reach, mission.margin, o.swing_checks, wseed, ex.leaving.get(n),
                                        None if st.land is None else np.asarray(st.land, float))
        got = cache[key]
        return got if isinstance(got, str) else copy.deepcopy(got)

    attempts = 0
    failed: dict[str, tuple[str, int] | None] = {}  # life -> the task of its latest failed motion
    while True:
        try:
            current = truss
            for name in list(upfront):
                life = lives[name]
                if name not in solved:
                    if name not in gens:
                        search = SiteSearch(current, actors, stands, mission.margin, rng, o.handover_samples,
                                            _rack_list(lives, slots))
                        gens[name] = lives_of(search, life, actors, slots[name])
                        pre[name] = (current, {n: a.base for n, a in actors.items()})
                    try:
                        solved[name] = next(gens[name])
                    except (StopIteration, Unsolvable) as exc:
                        up = list(upfront)
                        j = up.index(name)
                        who = exc.where[0] if isinstance(exc, Unsolvable) and exc.where else None
                        got = None if j == 0 else _rebase(up, name, who, lives, gens, actors, pre, current,
                                                          stands, mission.margin, rng, o, slots)
                        if got is not None:  # earlier lives, solved another way, leave bases that serve it
                            for m, (sol, bases) in got.items():
                                solved[m], after[m] = sol, bases
                            current = with_strut(current, *life.ends)
                            continue
                        if name != names[0] and all(actors[r].base is not None for r in life.stands):
                            # the bases earlier lives chose do not serve it: solved when its turn comes, its
                            # robots free to re-dock then (trussmp.assembly.redock)
                            log.info("member %s: not solved with the bases of the earlier lives (%s)", name, exc)
                            upfront = {k: v for k, v in upfront.items() if names.index(k) < names.index(name)}
                            gens.pop(name, None)
                            break
                        if isinstance(exc, Unsolvable):
                            raise Unsolvable(str(exc), exc.where or failed.get(name)) from None
                        raise Unsolvable(f"member {name}: no site left after {attempts} failed motion plans",
                                         failed.get(name)) from None
                    after[name] = {n: a.base for n, a in actors.items()}
                current = with_strut(current, *life.ends)
            _predict_bases(lives, upfront, current, actors, xyz, rng, o, mission, slots)
            _place_idle(actors, truss, xyz)
            placed: list = []  # the robots stowed so far: a robot's stowed pose clears theirs
            for a in actors.values():
                if a.base is None:
                    raise Unsolvable(f"robot {a.name!r}: no base orientation chosen on node {a.node}")
                a.q_stow = SiteSearch(truss, actors, stands, mission.margin, rng,
                                      racked=_rack_list(lives, slots))._stow(a, a.base, placed)
                if a.q_stow is None:  # where its leading moves took it: its first arm task's stand is to blame
                    raise Unsolvable(f"robot {a.name!r}: no collision-free stowed pose on node {a.node}",
                                     _first_task(steps, a.name))
                placed += shape_obstacles(Pose(a.name, a.robot, a.stance, a.node, a.base, a.q_stow))
            base0 = {n: a.base for n, a in actors.items()}
            depots = {n: racks[n] for n in lives}
            # one seed for every attempt: the motions before the life that failed replay as they were
            ex = Executor(truss, actors, solved, depots, mission.margin, SwingOptions(max_checks=o.swing_checks),
                          seed, walker, o.escalated_checks)
            ex.lives_all = lives
            ex.initial = {n: (a.stance, a.node, np.asarray(a.base).copy()) for n, a in actors.items()}
            for r in actors:  # the first life that set a robot's base chose it
                chose = next((m for m in upfront if after.get(m, {}).get(r) is not None), None)
                if chose is not None and r not in {w.name for w in walks}:
                    ex.base_life[r] = chose
            ex.q0 = {n: q.copy() for n, q in ex.q.items()}
            for w in walks:
                tr = w.traj
                ex.segments.append(Segment(w.name, "walk", "moves", tr.t - tr.t[0] + w.t0, tr.q, "refined",
                                           list(tr.stance), [int(v) for v in tr.stance_node], tr.base_pose,
                                           (w.stance, w.node, w.base)))
                ex.clock = w.t0 + float(tr.t[-1] - tr.t[0])
                ex.q[w.name] = w.q.copy()
                ex.leaving[w.name] = w.leaving
            for st in steps:
                if st.kind != "walk" and st.member not in solved:
                    _solve_now(st.member, lives[st.member], ex, actors, gens, solved, after, xyz, rng, o, mission,
                               slots, attempts, failed)
                ex.run(st)
            return ex, solved
        except MotionFailed as exc:
            attempts += 1
            failed[exc.member] = exc.where  # what a life with no site left is blamed for
            log.info("site candidate %d: %s", attempts, exc)
            if attempts >= o.site_attempts:
                raise Unsolvable(f"{exc} (after {attempts} site candidates)", exc.where) from None
            k = names.index(exc.member)  # this life takes its next candidate, later lives start again
            for n in names[k:]:
                solved.pop(n, None)
                if n != exc.member:
                    gens.pop(n, None)
            for n, (g, v) in pos0.items():  # where the robots stood before the first motion
                actors[n].stance, actors[n].node = g, v
            for n, b in (after[exc.member] if exc.member in upfront else base0).items():
                actors[n].base = b


def _predict_bases(lives: dict[str, Any], upfront: dict[str, Any], current: Truss, actors: dict[str, Actor],
                   xyz: dict[int, np.ndarray], rng: np.random.Generator, o: TaskOptions, mission: Any,
                   slots: dict[str, np.ndarray]) -> None:
    """Bases of the robots no life solved before any motion chose, from a first solve of the later lives:
    a robot that walks before its part stands (base free) on the node its walk goes to, the others where
    they are; the bases kept are those of the robots that had none and stand where they start (a robot
    that walks gets its arrival's). A life that does not solve so leaves its robots to the idle placement."""
    for name, life in lives.items():
        if name in upfront:
            continue
        free = [r for r in life.stands if actors[r].base is None and life.stands[r] == actors[r].node]
        if not free:
            continue
        keep = {n: (a.node, a.base) for n, a in actors.items()}
        moved = [r for r, v in life.stands.items() if v != actors[r].node]
        for r in moved:
            actors[r].node, actors[r].base = life.stands[r], None
        here = {n: xyz[a.node] for n, a in actors.items()}
        chosen: dict[str, Any] = {}
        try:
            search = SiteSearch(current, actors, here, mission.margin, rng, o.handover_samples,
                                _rack_list(lives, slots))
            next(lives_of(search, life, actors, slots[name]))
            chosen = {r: actors[r].base for r in free}
        except (Unsolvable, StopIteration):
            pass
        for n, (v, b) in keep.items():
            actors[n].node, actors[n].base = v, b
        for r, b in chosen.items():
            actors[r].base = b
        current = with_strut(current, *life.ends)


def _solve_now(name: str, life: Any, ex: Executor, actors: dict[str, Actor], gens: dict[str, Any],
               solved: dict[str, Life], after: dict[str, Any], xyz: dict[int, np.ndarray], rng: np.random.Generator,
               o: TaskOptions, mission: Any, slots: dict[str, np.ndarray], attempts: int,
               failed: dict[str, tuple[str, int] | None]) -> None:
    """Solve a life when its first step comes: its robots stand where their latest walks took them (the
    schedule's stands for this life), every base fixed, over the structure as built so far."""
    for r, node in life.stands.items():
        if actors[r].node != node:
            raise Unsolvable(f"member {name}: robot {r!r} stands on node {actors[r].node}, not on node {node} "
                             "where its tasks of this member are")
        try:  # after a walk the other gripper may be the free one
            check_holdable(life.member, actors[r].robot.spec, actors[r].free)
        except MemberError as exc:
            raise Unsolvable(f"robot {r!r} on node {node} after its walk: {exc}") from None
    if name not in gens:
        here = {n: xyz[a.node] for n, a in actors.items()}
        search = SiteSearch(ex.truss, actors, here, mission.margin, rng, o.handover_samples,
                            _rack_list(ex.lives_all, slots))
        gens[name] = lives_of(search, life, actors, slots[name])
    try:
        solved[name] = next(gens[name])
    except StopIteration:
        raise Unsolvable(f"member {name}: no site left after {attempts} failed motion plans",
                         failed.get(name)) from None
    except Unsolvable as exc:  # with the bases its robots have: one that holds nothing may re-dock
        def fresh_search() -> SiteSearch:
            return SiteSearch(ex.truss, actors, {n: xyz[a.node] for n, a in actors.items()}, mission.margin, rng,
                              o.handover_samples, _rack_list(ex.lives_all, slots))

        got = redock(ex, name, life, slots[name], fresh_search, mission.reach)
        if isinstance(got, str):
            raise Unsolvable(f"{exc}; {got}", exc.where or failed.get(name)) from None
        solved[name], _gen, events = got  # not kept: a retry re-docks from where the robots then are
        gens.pop(name, None)
        ex.events.extend(events)
    after[name] = {n: a.base for n, a in actors.items()}


def _fill(plan: Any, run: TaskRun, mission: Any, robots: dict[str, Any]) -> None:
    from ..mission.result import MissionStatus, RobotPlan

    t, tracks = run.tracks()
    plan.status = MissionStatus.FOUND
    plan.execution = run
    for r in mission.robots:
        segs = [s for s in run.segments if s.robot == r.name and len(s.t) > 1]
        moving = math.fsum(float(s.t[-1] - s.t[0]) for s in segs)
        first = float(segs[0].t[0]) if segs else 0.0
        last = float(segs[-1].t[-1]) if segs else 0.0
        traj = task_trajectory(run, r.name, t, tracks[r.name])
        route = list(traj.route)
        plan.robots.append(RobotPlan(r.name, r.start, route[-1], route, first, last, max(0.0, last - moving),
                                     route, moving, traj, robots[r.name]))
    plan.stats = {"handover_samples": {n: lf.samples for n, lf in run.lives.items()}, "motions": len(run.segments),
                  "ompl_motions": sum(1 for s in run.segments if s.method not in ("direct", "straight"))}


def task_trajectory(run: TaskRun, name: str, t: np.ndarray, track: dict[str, Any]) -> Any:
    """One robot's ``trussmp.trajectory/1`` on the common clock (payloads and arm motions in its meta)."""
    from ..motion.trajectory import Trajectory

    a = run.actors[name]
    assert a.base is not None
    motions = [{"kind": s.kind, "task": s.label, "t_start": float(s.t[0]), "t_end": float(s.t[-1]),
                "method": s.method} for s in run.segments if s.robot == name and len(s.t) > 1 and s.kind != "walk"]
    swings: list[dict[str, Any]] = []
    g0, n0, b0 = run.initial.get(name, (a.stance, a.node, a.base))
    grips = [{"node": n0, "gripper": g0, "approach": np.asarray(b0)[:3, 2].tolist(), "t": 0.0}]
    route = [n0]
    for j, w in enumerate(run.walks.get(name, [])):
        dt = w.t0 - float(w.traj.t[0])
        t_end = float(w.traj.t[-1]) + dt
        for sw in w.traj.swings:  # without the swing's wall-clock planning time: same inputs, same bytes
            swings.append({k: v for k, v in sw.items() if k != "plan_time_s"}
                          | {"index": len(swings) + 1, "t_start": sw["t_start"] + dt, "t_end": sw["t_end"] + dt})
        # the gripper that held the last node but one lets go of it with the first arm motion
        swings.append({"index": len(swings) + 1, "stance": w.stance, "holding_node": w.node, "from_node": w.leaving,
                       "to_node": w.leaving, "t_start": t_end, "t_end": t_end, "let_go": True})
        moved = [dict(g) | {"t": g["t"] + dt} for g in w.traj.grips]
        if j == 0 and name in run.lead:
            grips = moved
            grips[0]["t"] = 0.0  # it held its start node from the start, waiting for its turn to walk
            route = [int(v) for v in w.traj.route]
        else:  # it stood on its first node already
            grips += moved[1:]
            route += [int(v) for v in w.traj.route[1:]]
    return Trajectory(list(a.robot.joint_names), t, track["q"], track["stance"], track["node"], track["base"],
                      swings=swings, grips=grips, route=route,
                      meta={"timing": "quintic rest to rest", "payloads": run.payloads[name], "arm_motions": motions})


__all__ = ["plan_task_mission", "task_trajectory"]
