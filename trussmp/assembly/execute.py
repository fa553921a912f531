"""Execute a mission's task lists: pick, handover, install and release as collision-checked joint motions.

``plan_task_mission(mission)`` (what :func:`trussmp.plan_mission` calls for a mission whose robots carry
``tasks:``):

1. the order of the steps and each member's life (:mod:`trussmp.assembly.schedule`);
2. each life solved backwards, install -> handovers -> pick (:mod:`trussmp.assembly.sites`); a robot's
   base orientation on its ball head is chosen by the first life that needs it and kept;
3. the steps played one at a time on one clock (the other robots docked and still, obstacles of the
   moving one together with the members they hold and the members still in their racks): every
   motion a straight joint segment if it is free, else OMPL (:func:`trussmp.motion.swing.plan_swing`),
   each re-validated at 0.01 rad, timed rest to rest (quintic) within the joint limits.

A pick swings the free gripper to 0.1 m off its grasp on the racked member and comes in straight;
closing makes the robot a :class:`~trussmp.assembly.HoldingRobot`. A handover: the giver swings the
member to the handover pose, the taker swings to 0.1 m off its grasp and comes in, the two member
poses are compared (:func:`check_handover`, 1 mm / 1 deg), the giver opens, backs off and swings back
to its stowed pose. An install swings to the pre-insertion pose and strokes onto the seat (the
member's ends on their ball centres within 1 mm); from then on the member is a strut of the truss
every later motion is checked against. A release opens, backs off and swings to the stowed pose.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..motion.swing import SwingOptions, ompl_seeded
from ..robot import load_robot
from ..truss import Truss, load_truss
from .member import Depot, Member, MemberError, check_handover, check_holdable
from .payload import HeldMember, HoldingRobot
from .scenes import Motion, Pose, member_obstacle, plan_motion, scene_for, shape_obstacles, with_strut
from .schedule import MemberLife, Step, schedule
from .sites import Actor, Life, SiteSearch
from .stock import AssemblyInputError
from .tasks import check_task_lists

log = logging.getLogger(__name__)


@dataclass
class TaskOptions:
    """handover_samples: taker joint vectors the handover search may try per member (a work budget);
    swing_checks: validity checks per OMPL attempt; site_attempts: solved sites
    tried when a motion at one is not found; depot_offset: where a rack holds its member
    (from the depot node's centre, m)."""

    handover_samples: int = 60
    swing_checks: int = 10000
    depot_offset: tuple[float, float, float] = (0.0, 0.0, 0.3)
    site_attempts: int = 8


class Unsolvable(Exception):
    """A task list that cannot be carried out (a status with this reason, never shown as an error)."""


class MotionFailed(Unsolvable):
    """No collision-free motion for a step of member ``member``'s life at the chosen site."""

    def __init__(self, message: str, member: str) -> None:
        super().__init__(message)
        self.member = member


def _place_idle(actors: dict[str, Actor], truss: Truss, xyz: dict[int, np.ndarray]) -> None:
    """A robot no life placed: its gripper along the node's first free approach."""
    from ..geometry import rot_z_to
    from ..motion.grips import start_candidates

    for a in actors.values():
        if a.base is None:
            a.base = np.eye(4)
            a.base[:3, :3] = rot_z_to(np.asarray(start_candidates(truss, a.node)[0], float))
            a.base[:3, 3] = xyz[a.node]


@dataclass
class Segment:
    robot: str
    kind: str
    label: str
    t: np.ndarray  # absolute times, first = the clock when it starts
    q: np.ndarray
    method: str


@dataclass
class TaskRun:
    """The executed task lists: the robots' bases and motions on one clock, events, payloads."""

    truss: Truss
    truss_after: Truss
    actors: dict[str, Actor]
    robots: dict[str, Any]
    lives: dict[str, Life]
    segments: list[Segment] = field(default_factory=list)
    events: list[dict[str, Any]] = field(default_factory=list)
    payloads: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    held: dict[str, dict[str, HeldMember]] = field(default_factory=dict)  # robot -> urdf name -> held
    makespan: float = 0.0
    stats: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Fields added to mission.json: members, events, the task lists' solved lives, truss_after."""
        lives = {}
        for n, lf in self.lives.items():
            lives[n] = {"picker": lf.picker, "depot": lf.depot, "rack_pose": np.asarray(lf.depot_pose).tolist(),
                        "grasp_pick": lf.grasp_pick.to_json(),
                        "handovers": [{"giver": h.giver, "taker": h.taker, "grasp_giver": h.grasp_giver.to_json(),
                                       "grasp_taker": h.grasp_taker.to_json()} for h in lf.handovers],
                        "installer": lf.installer, "nodes": list(lf.ends), "stroke": lf.stroke_kind,
                        "handover_samples": lf.samples}
        return {"members": [lf.member.to_json() for lf in self.lives.values()], "events": self.events,
                "lives": lives, "truss_after": "truss_after.json",
                "bases": {n: np.asarray(a.base).tolist() for n, a in self.actors.items()}}

    def joint_tracks(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """The common clock and every robot's joints on it (a robot holds still while another moves)."""
        cur = {n: np.asarray(a.q_stow, float) for n, a in self.actors.items()}
        ts: list[np.ndarray] = [np.array([0.0])]
        qs: dict[str, list[np.ndarray]] = {n: [cur[n][None]] for n in cur}
        for s in self.segments:
            k = len(s.t) - 1
            if k <= 0:
                continue
            ts.append(s.t[1:])
            for n in cur:
                qs[n].append(s.q[1:] if n == s.robot else np.repeat(cur[n][None], k, 0))
            cur[s.robot] = s.q[-1]
        return np.concatenate(ts), {n: np.concatenate(v) for n, v in qs.items()}


def _depot_pose(truss: Truss, node: int, offset: tuple[float, float, float]) -> np.ndarray:
    return Depot(f"rack_{node}", node=node, offset=offset).member_pose(truss)


def _reach(robot: Any) -> float:
    return float(np.linalg.norm(robot.relative_dock(np.zeros(robot.nq), "A")[:3, 3]))


class Executor:
    def __init__(self, truss: Truss, actors: dict[str, Actor], lives: dict[str, Life], depots: dict[str, Any],
                 margin: float, swing: SwingOptions, seed: int) -> None:
        self.truss, self.actors, self.lives, self.margin, self.swing = truss, actors, lives, margin, swing
        self.rng = np.random.default_rng(seed)
        self.q = {n: np.asarray(a.q_stow, float) for n, a in actors.items()}
        self.holding: dict[str, HeldMember | None] = {n: None for n in actors}
        self.racked = dict(depots)  # member name -> (member, pose) still in its rack
        self.clock = 0.0
        self.segments: list[Segment] = []
        self.events: list[dict[str, Any]] = []
        self.payloads: dict[str, list[dict[str, Any]]] = {n: [] for n in actors}
        self.held: dict[str, dict[str, HeldMember]] = {n: {} for n in actors}
        self._since: dict[str, float] = {}
        self.member = ""

    def pose(self, n: str) -> Pose:
        a, h = self.actors[n], self.holding[n]
        rob = a.robot if h is None else HoldingRobot(a.robot, h)
        assert a.base is not None
        return Pose(n, rob, a.stance, a.node, a.base, self.q[n], None if h is None else h.member.name)

    def obstacles(self, n: str, skip_member: str | None = None, skip_rack: str | None = None) -> list:
        out: list = []
        for o in self.actors:
            if o != n:
                out += shape_obstacles(self.pose(o), skip_member=self.holding[o] is not None
                                       and self.holding[o].member.name == skip_member)  # type: ignore[union-attr]
        for name, (m, P) in sorted(self.racked.items()):
            if name != skip_rack:
                out.append(member_obstacle(m, P, f"rack:{name}"))
        return out

    def move(self, n: str, q_goal: np.ndarray, kind: str, label: str, straight: bool = False,
             path: np.ndarray | None = None, truss: Truss | None = None, skip_member: str | None = None,
             skip_rack: str | None = None) -> tuple[float, float]:
        p = self.pose(n)
        scene = scene_for(truss or self.truss, p.robot, self.obstacles(n, skip_member, skip_rack), self.margin)
        with ompl_seeded(int(self.rng.integers(1, 2**31 - 1))):  # each motion its own seed: same plan, same bytes
            mo, why = plan_motion(scene, p, np.asarray(q_goal, float), kind, self.swing, straight, path)
        if mo is None:
            raise MotionFailed(f"robot {n!r}, {label}: no collision-free {kind} ({why})", self.member)
        return self._append(n, mo, label)

    def _append(self, n: str, mo: Motion, label: str) -> tuple[float, float]:
        t0 = self.clock
        self.segments.append(Segment(n, mo.kind, label, t0 + mo.t, mo.q, mo.method))
        self.clock = t0 + float(mo.t[-1])
        self.q[n] = mo.q[-1].copy()
        return t0, self.clock

    def _stow(self, n: str) -> np.ndarray:
        q = self.actors[n].q_stow
        assert q is not None
        return q

    def take(self, n: str, held: HeldMember) -> None:
        self.holding[n] = held
        self._since[n] = self.clock

    def let_go(self, n: str) -> None:
        h = self.holding[n]
        assert h is not None
        a = self.actors[n]
        urdf = f"{a.robot.name}__{h.member.name}.urdf"
        self.held[n][urdf] = h
        self.payloads[n].append({"member": h.member.name, "gripper": h.grasp.gripper, "t_start": self._since[n],
                                 "t_end": self.clock, "grasp": h.grasp.to_json(), "robot_urdf": urdf})
        self.holding[n] = None

    # ---- the steps ---------------------------------------------------------------------------------
    def run(self, step: Step) -> None:
        life = self.lives[step.member]
        self.member = step.member
        m = life.member
        n = step.robot
        label = f"task {step.index} ({step.kind} {m.name})"
        if step.kind == "pick":
            self.move(n, life.q_pick_pre, "swing", label)
            t_a, _ = self.move(n, life.q_pick, "approach", label, straight=True, skip_rack=m.name)
            del self.racked[m.name]
            self.take(n, HeldMember(m, life.grasp_pick))
            self.events.append({"t": self.clock, "event": "grasp", "robot": n, "member": m.name,
                                "depot": life.depot, "approach_s": [t_a, self.clock],
                                "gripper_link": _gripper_link(self.actors[n])})
        elif step.kind == "handover":
            ho = next(h for h in life.handovers if h.giver == n and h.taker == step.other)
            tk = ho.taker
            self.move(n, ho.q_giver, "swing", label)
            self.move(tk, ho.q_taker_pre, "swing", f"task {step.other_index} (handover {m.name})")
            t_a, t_h = self.move(tk, ho.q_taker, "approach", f"task {step.other_index} (handover {m.name})",
                                 straight=True, skip_member=m.name)
            pg = HoldingRobot(self.actors[n].robot, HeldMember(m, ho.grasp_giver))
            pt = HoldingRobot(self.actors[tk].robot, HeldMember(m, ho.grasp_taker))
            d, ang = check_handover(m, pg.member_pose(self.q[n], self.actors[n].stance, self.actors[n].base),
                                    pt.member_pose(self.q[tk], self.actors[tk].stance, self.actors[tk].base))
            self.take(tk, HeldMember(m, ho.grasp_taker))
            self.let_go(n)
            self.move(n, ho.q_giver_away, "retreat", label, straight=True, skip_member=m.name)
            t_r = self.clock
            self.move(n, self._stow(n), "swing", label)
            self.events.append({"t": t_h, "event": "handover", "member": m.name, "giver": n, "taker": tk,
                                "pose_difference_mm": 1000 * d, "pose_difference_deg": ang,
                                "taker_approach_s": [t_a, t_h], "giver_away_s": [t_h, t_r],
                                "giver_gripper_link": _gripper_link(self.actors[n]),
                                "taker_gripper_link": _gripper_link(self.actors[tk])})
            self.events.append({"t": t_h, "event": "release", "robot": n, "member": m.name})
        elif step.kind == "install":
            self.move(n, life.stroke[0], "swing", label)
            self.move(n, life.stroke[-1], "stroke", label, path=life.stroke)
            h = self.holding[n]
            assert h is not None and life.ends is not None
            a, b = (self.truss.xyz[self.truss.index(x)] for x in life.ends)
            P = HoldingRobot(self.actors[n].robot, h).member_pose(self.q[n], self.actors[n].stance,
                                                                 self.actors[n].base)
            err = m.seat_error(P, a, b)
            if err > 1e-3:
                raise MotionFailed(f"robot {n!r}, {label}: the member seats {1000 * err:.2f} mm off its ball heads",
                                   m.name)
            self.before_install = self.truss
            self.truss = with_strut(self.truss, *life.ends)
            self.events.append({"t": self.clock, "event": "install", "robot": n, "member": m.name,
                                "nodes": list(life.ends), "stroke": life.stroke_kind, "seat_error_mm": 1000 * err})
        else:  # release
            self.let_go(n)
            t0 = self.clock
            self.move(n, life.q_away, "retreat", label, straight=True, truss=self.before_install)
            t_c = self.clock
            self.move(n, self._stow(n), "swing", label)
            self.events.append({"t": t0, "event": "release", "robot": n, "member": m.name, "clear_s": t_c,
                                "gripper_link": _gripper_link(self.actors[n])})


def _gripper_link(a: Actor) -> str:
    return a.robot.cell_names[0 if a.free == "A" else -1]


def _lives(search: SiteSearch, life: MemberLife, actors: dict[str, Actor], depot_pose: np.ndarray):
    """Candidate solved lives of one member, best first (the bases they choose set in ``actors`` while
    each is current); raises :class:`Unsolvable` with the reason once none is left."""
    m = life.member
    assert life.installer is not None and life.ends is not None
    picker = actors[life.picker]
    d = float(np.linalg.norm(depot_pose[:3, 3] - search.xyz[life.picker])) - m.length / 2
    if d > _reach(picker.robot):
        raise Unsolvable(f"depot at node {life.depot}: member {m.name} is {d:.2f} m or more from robot "
                         f"{life.picker!r} on node {picker.node}, beyond its reach {_reach(picker.robot):.2f} m")
    count = {"install": 0, "handover": 0}

    def back(k: int, holder: str, grasp: Any):
        if k < 0:
            yield from (([], pk) for pk in search.picks(m, holder, depot_pose, actors[holder].base, grasp))
            return
        giver, taker = life.handovers[k]
        for ho, base_g in search.handovers(m, giver, taker, actors[taker].base, grasp):  # type: ignore[arg-type]
            count["handover"] += 1
            saved = actors[giver].base
            actors[giver].base = base_g
            for sub in back(k - 1, giver, ho.grasp_giver):
                yield sub[0] + [ho], sub[1]
            actors[giver].base = saved

    seat = m.seated_pose(*(search.truss.xyz[search.truss.index(x)] for x in life.ends))
    for base_i, _q_seat, g_i, stroke, kind, q_away in search.installs(m, life.installer, life.ends):
        count["install"] += 1
        saved = {n: a.base for n, a in actors.items()}
        actors[life.installer].base = base_i
        for hos, (base_p, q_pick, q_pre, g_p, _M) in back(len(life.handovers) - 1, life.installer, g_i):
            keep = actors[life.picker].base
            actors[life.picker].base = base_p
            yield Life(m, life.picker, depot_pose, q_pick, q_pre, g_p, hos, life.installer, life.ends, seat,
                       stroke, kind, q_away, samples=search.samples, depot=life.depot)
            actors[life.picker].base = keep
        for n, b in saved.items():
            actors[n].base = b
        if search.samples >= search.budget or count["install"] >= 6:
            break
    if count["install"] == 0:
        raise Unsolvable(f"install of {m.name} between nodes {life.ends[0]} and {life.ends[1]}: robot "
                         f"{life.installer!r} on node {actors[life.installer].node} finds no collision-free seat "
                         "pose with a clear insertion stroke")
    if life.handovers and count["handover"] == 0:
        raise Unsolvable(f"handover of {m.name}: no pose both robots reach without collision in "
                         f"{search.samples} samples")
    raise Unsolvable(f"pick of {m.name} at the depot on node {life.depot}: robot {life.picker!r} reaches no "
                     f"grasp the later tasks need ({count['install']} seat poses, {count['handover']} handover "
                     f"poses, {search.samples} handover samples tried)")


def plan_task_mission(mission: Any, seed: int, options: TaskOptions | None = None) -> Any:
    """Plan a mission whose robots carry task lists; returns a :class:`~trussmp.mission.result.MissionPlan`
    (``FOUND`` with ``execution`` set, or ``NO_MOTION`` with the reason). Bad input raises."""
    from ..mission.result import MissionPlan, MissionStatus, RobotPlan

    t_start = time.perf_counter()
    o = options or TaskOptions()
    truss = load_truss(mission.truss)
    if mission.static_obstacles:
        truss = truss.with_obstacles(tuple(truss.obstacles) + tuple(mission.static_obstacles))
    if mission.moving_obstacles:
        raise AssemblyInputError("obstacles: moving obstacles are not modelled together with task lists")
    for r in mission.robots:
        if not r.n_tasks:
            raise AssemblyInputError(f"robots.{r.name[:30]}: in a mission with task lists every robot carries one")
        if r.goal != r.start:
            raise AssemblyInputError(f"robots.{r.name[:30]}.goal: a robot with a task list stays on its start "
                                     f"node {r.start}; leave goal out")
    tasks = {r.name: r.tasks for r in mission.robots}
    xyz = {int(n): truss.xyz[i] for i, n in enumerate(truss.node_ids.tolist())}
    robots = {}
    for r in mission.robots:
        truss.index(r.start, f"robot {r.name[:30]!r} start")
        robots[r.name] = load_robot(r.robot)
    actors = {r.name: Actor(r.name, robots[r.name], r.holding, r.start) for r in mission.robots}
    for r in mission.robots:  # a member the picking gripper cannot hold, before anything else
        for i, t in enumerate(r.tasks):
            if t.kind == "pick" and not isinstance(t.member, str):
                try:
                    check_holdable(Member("m", float(t.member), radius=truss.strut_radius,
                                          seat_radius=truss.node_radius), robots[r.name].spec, actors[r.name].free)
                except MemberError as exc:
                    why = str(exc).removeprefix("member m: ")
                    raise AssemblyInputError(f"robots.{r.name[:30]}.tasks[{i}].pick: the member's {why}") from None
    check_task_lists(tasks, xyz, {})
    order = [r.name for r in sorted(mission.robots, key=lambda r: (r.start, r.name))]
    steps, lives = schedule(tasks, order, truss, {n: rb.spec for n, rb in robots.items()},
                            {n: a.free for n, a in actors.items()}, {n: a.node for n, a in actors.items()})
    plan = MissionPlan(MissionStatus.NO_MOTION, mission=mission, truss=truss, method="tasks")
    rng = np.random.default_rng(seed)
    stands = {n: xyz[a.node] for n, a in actors.items()}
    solved: dict[str, Life] = {}
    gens: dict[str, Any] = {}
    after: dict[str, dict[str, Any]] = {}  # bases right after each life was chosen
    names = list(lives)
    attempts = 0
    while True:
        try:
            current = truss
            for name in names:
                life = lives[name]
                if name not in solved:
                    if name not in gens:
                        search = SiteSearch(current, actors, stands, mission.margin, rng, o.handover_samples)
                        gens[name] = _lives(search, life, actors, _depot_pose(truss, life.depot, o.depot_offset))
                    try:
                        solved[name] = next(gens[name])
                    except StopIteration:
                        raise Unsolvable(f"member {name}: no site left after {attempts} failed motion plans") from None
                    after[name] = {n: a.base for n, a in actors.items()}
                assert life.ends is not None
                current = with_strut(current, *life.ends)
            _place_idle(actors, truss, xyz)
            for a in actors.values():
                a.q_stow = SiteSearch(truss, actors, stands, mission.margin, rng)._stow(a, a.base)  # type: ignore
                if a.q_stow is None:
                    raise Unsolvable(f"robot {a.name!r}: no collision-free stowed pose on node {a.node}")
            depots = {n: (lf.member, lf.depot_pose) for n, lf in solved.items()}
            ex = Executor(truss, actors, solved, depots, mission.margin, SwingOptions(max_checks=o.swing_checks),
                          seed + 1000 * attempts)
            for st in steps:
                ex.run(st)
            break
        except MotionFailed as exc:
            attempts += 1
            log.info("site candidate %d: %s", attempts, exc)
            if attempts >= o.site_attempts:
                plan.message = f"{exc} (after {attempts} site candidates)"
                plan.time_s = time.perf_counter() - t_start
                return plan
            k = names.index(exc.member)  # this life takes its next candidate, later lives start again
            for n in names[k:]:
                solved.pop(n, None)
                if n != exc.member:
                    gens.pop(n, None)
            for n, b in after[exc.member].items():
                actors[n].base = b
        except Unsolvable as exc:
            plan.message = str(exc)
            plan.time_s = time.perf_counter() - t_start
            return plan
    run = TaskRun(truss, ex.truss, actors, robots, solved, ex.segments, ex.events, ex.payloads, ex.held, ex.clock)
    run.events.sort(key=lambda e: (e["t"], ["grasp", "handover", "install", "release"].index(e["event"])))
    t, Q = run.joint_tracks()
    plan.status = MissionStatus.FOUND
    plan.execution = run
    for r in mission.robots:
        segs = [s for s in run.segments if s.robot == r.name and len(s.t) > 1]
        moving = math.fsum(float(s.t[-1] - s.t[0]) for s in segs)
        first = float(segs[0].t[0]) if segs else 0.0
        last = float(segs[-1].t[-1]) if segs else 0.0
        traj = task_trajectory(run, r.name, t, Q[r.name])
        plan.robots.append(RobotPlan(r.name, r.start, r.start, [r.start], first, last, max(0.0, last - moving),
                                     [r.start], moving, traj, robots[r.name]))
    plan.stats = {"handover_samples": {n: lf.samples for n, lf in solved.items()}, "motions": len(run.segments),
                  "ompl_motions": sum(1 for s in run.segments if s.method not in ("direct", "straight"))}
    plan.time_s = time.perf_counter() - t_start
    plan.timings = {"total": plan.time_s}
    return plan


def task_trajectory(run: TaskRun, name: str, t: np.ndarray, q: np.ndarray) -> Any:
    from ..motion.trajectory import Trajectory

    a = run.actors[name]
    assert a.base is not None
    n = len(t)
    motions = [{"kind": s.kind, "task": s.label, "t_start": float(s.t[0]), "t_end": float(s.t[-1]),
                "method": s.method} for s in run.segments if s.robot == name and len(s.t) > 1]
    return Trajectory(list(a.robot.joint_names), t, q, [a.stance] * n, [a.node] * n, np.repeat(a.base[None], n, 0),
                      grips=[{"node": a.node, "gripper": a.stance, "approach": a.base[:3, 2].tolist(), "t": 0.0}],
                      route=[a.node], meta={"timing": "quintic rest to rest", "payloads": run.payloads[name],
                                            "arm_motions": motions})


__all__ = ["TaskOptions", "TaskRun", "Unsolvable", "plan_task_mission"]
