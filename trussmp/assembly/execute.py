"""Execute a mission's task lists: pick, handover, install and release as collision-checked joint motions.

The executor of :func:`trussmp.assembly.taskplan.plan_task_mission` (what :func:`trussmp.plan_mission` calls
for a mission whose robots carry ``tasks:``):

1. the order of the steps and each member's life (:mod:`trussmp.assembly.schedule`), the leading moves
   walked first, one robot after the other (:mod:`trussmp.assembly.moves`); later moves are walk steps,
   planned when they come from where the robot stands (:meth:`Executor.walk`);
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
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..collision import Stance
from ..motion.swing import SwingOptions, ompl_seeded
from ..truss import Truss
from .member import MemberError, check_handover
from .payload import HeldMember, HoldingRobot
from .rack import RACK_SLOT_AXIS, rack_poses, rack_spacing, slot_offset  # re-exported
from .scenes import Motion, Pose, member_obstacle, plan_motion, scene_for, shape_obstacles, with_strut
from .schedule import MemberLife, Step
from .sites import Actor, Life, SiteSearch

log = logging.getLogger(__name__)


@dataclass
class TaskOptions:
    """handover_samples: taker joint vectors the handover search may try per member (a work budget);
    swing_checks: validity checks per OMPL attempt; escalated_checks: one more attempt with this budget
    when a swing between two free poses is not found (0: none; a narrow passage that the first budget
    misses on one machine's floating point and finds on another's); site_attempts: solved sites
    tried when a motion at one is not found; depot_offset: where a rack holds its member
    (from the depot node's centre, m)."""

    handover_samples: int = 60
    swing_checks: int = 10000
    escalated_checks: int = 40000
    depot_offset: tuple[float, float, float] = (0.0, 0.0, 0.3)
    site_attempts: int = 8

    @staticmethod
    def of(mission: Any, **kw: Any) -> TaskOptions:
        """The options a mission file sets (``handover_samples``, ``swing_checks``, ``rack_offset``), then ``kw``."""
        mo = mission.options
        got: dict[str, Any] = {"handover_samples": int(mo.get("handover_samples", 60)),
                               "swing_checks": int(mo.get("swing_checks", 10000))}
        if "rack_offset" in mo:
            got["depot_offset"] = tuple(float(x) for x in mo["rack_offset"])
        return TaskOptions(**(got | kw))


class Unsolvable(Exception):
    """A task list that cannot be carried out (a status with this reason, never shown as an error);
    ``where``: the (robot, task index) whose motion or site was not found, when one is to blame."""

    def __init__(self, message: str, where: tuple[str, int] | None = None) -> None:
        super().__init__(message)
        self.where = where


class MotionFailed(Unsolvable):
    """No collision-free motion for a step of member ``member``'s life at the chosen site."""

    def __init__(self, message: str, member: str, where: tuple[str, int] | None = None) -> None:
        super().__init__(message, where)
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
    #: per sample, for a walk (its stance changes at every swing); None: the robot's stance for the arm tasks
    stance: list[str] | None = None
    node: list[int] | None = None
    base: np.ndarray | None = None
    #: a walk: the robot's stance, node and base once it has arrived (the gripper that landed holds, the
    #: other still touches the node it left), kept while it waits for its next motion
    end: tuple[str, int, np.ndarray] | None = None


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
    walks: dict[str, list[Any]] = field(default_factory=dict)  # robot -> its moves.Arrival, in time order
    #: robot -> (stance, node, base) at time 0 (a robot that walks later stands elsewhere at the end)
    initial: dict[str, tuple[str, int, np.ndarray]] = field(default_factory=dict)
    q0: dict[str, np.ndarray] = field(default_factory=dict)  # robot -> joints at time 0 (no leading walk)
    lead: set[str] = field(default_factory=set)  # robots whose first walk is their leading moves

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

    def tracks(self) -> tuple[np.ndarray, dict[str, dict[str, Any]]]:
        """The common clock and every robot's joints, stance, stance node and base pose on it (a robot
        holds still while another moves)."""
        cur: dict[str, tuple[np.ndarray, str, int, np.ndarray]] = {}
        for n, a in self.actors.items():
            w = self.walks[n][0] if n in self.lead else None
            g0, n0, b0 = self.initial.get(n, (a.stance, a.node, a.base))
            assert a.q_stow is not None and b0 is not None
            cur[n] = (w.traj.q[0], w.traj.stance[0], int(w.traj.stance_node[0]), w.traj.base_pose[0]) \
                if w is not None else (self.q0.get(n, a.q_stow), g0, n0, b0)
        ts: list[np.ndarray] = [np.array([0.0])]
        out: dict[str, dict[str, Any]] = {n: {"q": [c[0][None]], "stance": [c[1]], "node": [c[2]],
                                              "base": [c[3][None]]} for n, c in cur.items()}
        for s in self.segments:
            k = len(s.t) - 1
            if k <= 0:
                continue
            ts.append(s.t[1:])
            for n, c in cur.items():
                if n == s.robot:
                    a = self.actors[n]
                    st = s.stance[1:] if s.stance is not None else [a.stance] * k
                    nd = s.node[1:] if s.node is not None else [a.node] * k
                    bs = s.base[1:] if s.base is not None else np.repeat(np.asarray(a.base)[None], k, 0)
                    out[n]["q"].append(s.q[1:])
                    out[n]["stance"] += list(st)
                    out[n]["node"] += [int(x) for x in nd]
                    out[n]["base"].append(bs)
                    cur[n] = (s.q[-1], st[-1], int(nd[-1]), bs[-1]) if s.end is None else (s.q[-1], *s.end)
                else:
                    out[n]["q"].append(np.repeat(c[0][None], k, 0))
                    out[n]["stance"] += [c[1]] * k
                    out[n]["node"] += [c[2]] * k
                    out[n]["base"].append(np.repeat(c[3][None], k, 0))
        return np.concatenate(ts), {n: {"q": np.concatenate(d["q"]), "stance": d["stance"], "node": d["node"],
                                        "base": np.concatenate(d["base"])} for n, d in out.items()}


def _reach(robot: Any) -> float:
    return float(np.linalg.norm(robot.relative_dock(np.zeros(robot.nq), "A")[:3, 3]))


class Executor:
    def __init__(self, truss: Truss, actors: dict[str, Actor], lives: dict[str, Life], depots: dict[str, Any],
                 margin: float, swing: SwingOptions, seed: int, walker: Any = None, escalated: int = 0) -> None:
        self.truss, self.actors, self.lives, self.margin, self.swing = truss, actors, lives, margin, swing
        self.escalated = escalated  # TaskOptions.escalated_checks
        #: plans a walk step: (executor, step) -> moves.Arrival or the reason (trussmp.assembly.taskplan)
        self.walker = walker
        self.walks: list[Any] = []
        #: robot -> the life that chose its base (a robot that has not walked yet)
        self.base_life: dict[str, str] = {}
        #: robot -> (stance, node, base) and joints at time 0 (set by the planner before the first step)
        self.initial: dict[str, tuple[str, int, np.ndarray]] = {}
        self.q0: dict[str, np.ndarray] = {}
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
        self.leaving: dict[str, int] = {}  # robot -> node its free gripper still touches (after a walk)
        self.before_install = truss  # the truss before the latest install (the release backs off in it)
        self.lives_all: dict[str, Any] = {}  # every member's life as scheduled (trussmp.assembly.schedule)
        self.task_of: dict[str, int] = {}  # robot -> index of the task whose motions it now plays

    def pose(self, n: str) -> Pose:
        a, h = self.actors[n], self.holding[n]
        rob = a.robot if h is None else HoldingRobot(a.robot, h)
        assert a.base is not None
        allowed = {a.free: {self.leaving[n]}} if n in self.leaving else {}
        return Pose(n, rob, a.stance, a.node, a.base, self.q[n], None if h is None else h.member.name, allowed)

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
        if mo is None and not straight and path is None and self.escalated > self.swing.max_checks \
                and why.endswith("start free, goal free"):  # a narrow passage, not a blocked end: a bigger budget
            wider = replace(self.swing, max_checks=self.escalated, attempts=1,  # its safety stop scaled with it
                            time_limit=self.swing.time_limit * self.escalated / self.swing.max_checks)
            with ompl_seeded(int(self.rng.integers(1, 2**31 - 1))):
                mo, why2 = plan_motion(scene, p, np.asarray(q_goal, float), kind, wider, straight, path)
            why = f"{why}; then {why2}" if mo is None else why
        if mo is None and not straight and path is None and "goal in collision" in why \
                and self._step_aside(n, p, np.asarray(q_goal, float), truss, kind):
            scene = scene_for(truss or self.truss, p.robot, self.obstacles(n, skip_member, skip_rack), self.margin)
            with ompl_seeded(int(self.rng.integers(1, 2**31 - 1))):
                mo, why2 = plan_motion(scene, p, np.asarray(q_goal, float), kind, self.swing, straight, path)
            why = f"{why}; after a robot stepped aside: {why2}" if mo is None else why
        if mo is None and log.isEnabledFor(logging.DEBUG):  # diagnosis: without the other robots and racks
            bare = scene_for(truss or self.truss, p.robot, [], self.margin)
            mo2, why2 = plan_motion(bare, p, np.asarray(q_goal, float), kind, self.swing, straight, path)
            log.debug("robot %s %s without the other robots and racks: %s", n, label, "found" if mo2 else why2)
        if mo is None:
            raise MotionFailed(f"robot {n!r}, {label}: no collision-free {kind} ({why})", self.member,
                               (n, self.task_of[n]) if n in self.task_of else None)
        return self._append(n, mo, label)

    def _step_aside(self, n: str, p: Pose, q_goal: np.ndarray, truss: Truss | None, kind: str) -> bool:
        """Swing idle robots whose bodies ``n``'s goal pose collides with to another stowed pose clear of it
        (each still while ``n`` moves); True if every such robot moved and the goal is then clear of them.

        An idle robot (holding nothing) rests where its last task or walk left it (after a walk, its free
        gripper still on the ball head it came from: the swing away from it is allowed to start there, as
        its next task's would); the lives were solved without knowing those poses, so a goal can land on
        one (docs/assembly.md)."""
        from ..motion.stow import stow_candidates

        t = truss or self.truss
        bare = scene_for(t, p.robot, [], self.margin).checker(Stance(p.stance, p.node, p.base, p.allowed))
        if not bare.is_valid(q_goal):
            return False
        in_way = [o for o in self.actors if o != n and not scene_for(t, p.robot, shape_obstacles(self.pose(o)),
                  self.margin).checker(Stance(p.stance, p.node, p.base, p.allowed)).is_valid(q_goal)]
        if not in_way or any(self.holding[o] is not None for o in in_way):
            return False
        goal_pose = replace(p, name=f"{n}:goal", q=q_goal)  # its shapes named apart from the start's
        for o in in_way:
            a = self.actors[o]
            po = self.pose(o)
            around = [x for x in self.obstacles(o) if not x.name.startswith(f"{n}:")]
            clear = scene_for(t, a.robot, around + shape_obstacles(goal_pose) + shape_obstacles(p), self.margin)
            ch = clear.checker(Stance(po.stance, po.node, po.base))
            label = f"stepping aside for robot {n!r}'s {kind}"
            for q in stow_candidates(a.robot):
                if np.allclose(q, po.q) or not ch.is_valid(q):
                    continue
                scene = scene_for(t, a.robot, self.obstacles(o), self.margin)
                with ompl_seeded(int(self.rng.integers(1, 2**31 - 1))):
                    mo, _why = plan_motion(scene, po, q, "swing", self.swing)
                if mo is not None:
                    self._append(o, mo, label)
                    log.info("robot %s %s", o, label)
                    break
            else:
                return False
        return True

    def _append(self, n: str, mo: Motion, label: str) -> tuple[float, float]:
        self.leaving.pop(n, None)
        t0 = self.clock
        a = self.actors[n]
        k = len(mo.t)
        self.segments.append(Segment(n, mo.kind, label, t0 + mo.t, mo.q, mo.method, [a.stance] * k, [a.node] * k,
                                     np.repeat(np.asarray(a.base, float)[None], k, 0)))
        self.clock = t0 + float(mo.t[-1])
        self.q[n] = mo.q[-1].copy()
        return t0, self.clock

    def _stow(self, n: str) -> np.ndarray:
        """Where ``n`` rests after letting go: its stowed pose, or, when that pose now meets what is around it
        (a member the taker of a handover holds, a robot that stepped aside), the first other stowed pose
        clear of it (the swing there fails as before when none is)."""
        from ..motion.stow import first_free_stow

        q = self.actors[n].q_stow
        assert q is not None
        p = self.pose(n)
        ch = scene_for(self.truss, p.robot, self.obstacles(n), self.margin).checker(
            Stance(p.stance, p.node, p.base, p.allowed))
        if ch.is_valid(q):
            return q
        other = first_free_stow(self.actors[n].robot, ch.is_valid)
        return q if other is None else other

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
    def taken(self, n: str) -> set[int]:
        """Ball heads the robots other than ``n`` grip: their stand nodes, and a node a robot that walked
        still touches with its other gripper."""
        out: set[int] = set()
        for o, a in self.actors.items():
            if o != n:
                out.add(a.node)
                if o in self.leaving:
                    out.add(self.leaving[o])
        return out

    def walk(self, step: Step) -> None:
        """A walk after arm tasks: planned by ``walker`` from where the robot is, its samples a segment
        (stance, node and base per sample), the robot's stance, node, base and stowed pose its arrival's."""
        n = step.robot
        self.task_of[n] = step.index
        taken = self.taken(n)
        for v in step.nodes:
            if v in taken:
                raise Unsolvable(f"robot {n!r}: no walk to node {v} (another robot grips that ball head)")
        arr = self.walker(self, step)
        if isinstance(arr, str):
            life = self.base_life.get(n)
            if life is not None and not any(w.name == n for w in self.walks) and n not in self.leaving:
                # its base on this ball head was chosen by that life: another site may let it walk
                raise MotionFailed(arr, life, (n, step.index))
            raise Unsolvable(arr, (n, step.index))
        tr = arr.traj
        arr.t0 = self.clock
        self.leaving.pop(n, None)
        label = f"task {step.index} (walk)" if step.land is None else f"re-docking on node {step.nodes[-1]}"
        self.segments.append(Segment(n, "walk", label, tr.t - tr.t[0] + self.clock, tr.q,
                                     "refined", list(tr.stance), [int(v) for v in tr.stance_node], tr.base_pose,
                                     (arr.stance, arr.node, arr.base)))
        self.clock += float(tr.t[-1] - tr.t[0])
        a = self.actors[n]
        a.stance, a.node, a.base = arr.stance, arr.node, arr.base
        self.q[n] = arr.q.copy()
        self.leaving[n] = arr.leaving
        still = [(k, member_obstacle(m, P, f"rack:{k}")) for k, (m, P) in sorted(self.racked.items())]
        a.q_stow = SiteSearch(self.truss, self.actors, {}, self.margin, self.rng, racked=still)._stow(a, arr.base)
        if a.q_stow is None:
            raise Unsolvable(f"robot {n!r}: no collision-free stowed pose on node {a.node} after its walk",
                             (n, step.index))  # the walk's stand: the build bans its next arm task's
        self.walks.append(arr)

    def run(self, step: Step) -> None:
        if step.kind == "walk":
            self.walk(step)
            return
        life = self.lives[step.member]
        self.member = step.member
        m = life.member
        n = step.robot
        self.task_of[n] = step.index
        if step.other is not None and step.other_index is not None:
            self.task_of[step.other] = step.other_index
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
            tlabel = f"task {step.other_index} (handover {m.name})"
            try:
                self.move(n, ho.q_giver, "swing", label)
                self.move(tk, ho.q_taker_pre, "swing", tlabel)
            except MotionFailed:  # the giver's handover pose meets the taker where it waits: the taker first
                if not np.array_equal(self.q[n], ho.q_giver):
                    self.move(tk, ho.q_taker_pre, "swing", tlabel)
                    self.move(n, ho.q_giver, "swing", label)
                else:
                    raise
            t_a, t_h = self.move(tk, ho.q_taker, "approach", f"task {step.other_index} (handover {m.name})",
                                 straight=True, skip_member=m.name)
            pg = HoldingRobot(self.actors[n].robot, HeldMember(m, ho.grasp_giver))
            pt = HoldingRobot(self.actors[tk].robot, HeldMember(m, ho.grasp_taker))
            try:
                d, ang = check_handover(m, pg.member_pose(self.q[n], self.actors[n].stance, self.actors[n].base),
                                        pt.member_pose(self.q[tk], self.actors[tk].stance, self.actors[tk].base))
            except MemberError as exc:  # the planned poses disagree: this site fails, not the input
                raise MotionFailed(f"handover of {m.name}: {exc}", m.name, (tk, step.other_index or 0)) from None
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
                                   m.name, (n, step.index))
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


#: seat poses of the installer a life's search tries before it gives up (each with every handover and pick
#: it finds): a life picked and installed by one robot needs one grasp for both, found for a few of them
SEAT_POSES = 16


def _gripper_link(a: Actor) -> str:
    return a.robot.cell_names[0 if a.free == "A" else -1]


def lives_of(search: SiteSearch, life: MemberLife, actors: dict[str, Actor], depot_pose: np.ndarray):
    """Candidate solved lives of one member, best first (the bases they choose set in ``actors`` while
    each is current); raises :class:`Unsolvable` with the reason once none is left."""
    m = life.member
    assert life.installer is not None and life.ends is not None
    picker = actors[life.picker]
    d = float(np.linalg.norm(depot_pose[:3, 3] - search.xyz[life.picker])) - m.length / 2
    if d > _reach(picker.robot):
        raise Unsolvable(f"depot at node {life.depot}: member {m.name} is {d:.2f} m or more from robot "
                         f"{life.picker!r} on node {picker.node}, beyond its reach {_reach(picker.robot):.2f} m")
    count = {"install": 0, "handover": 0, "lives": 0}
    search.seat_stats, search.seat_hits = {}, {}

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
            count["lives"] += 1
            yield Life(m, life.picker, depot_pose, q_pick, q_pre, g_p, hos, life.installer, life.ends, seat,
                       stroke, kind, q_away, samples=search.samples, depot=life.depot)
            actors[life.picker].base = keep
        for n, b in saved.items():
            actors[n].base = b
        if search.samples >= search.budget or count["install"] >= SEAT_POSES:
            break
    if count["lives"]:  # solved sites were tried and their motions failed: the caller names the failed task
        raise Unsolvable(f"member {m.name}: no site left after the motions of {count['lives']} solved site(s) "
                         "failed")
    roles = life.roles or [(life.picker, 0)]  # pick, both sides of each handover, install
    if count["install"] == 0:
        raise Unsolvable(f"install of {m.name} between nodes {life.ends[0]} and {life.ends[1]}: robot "
                         f"{life.installer!r} on node {actors[life.installer].node} finds no collision-free seat "
                         f"pose with a clear insertion stroke ({search.seat_report()})", roles[-1])
    if life.handovers and count["handover"] == 0:  # the last handover (searched first) has no pose
        raise Unsolvable(f"handover of {m.name}: no pose both robots reach without collision in "
                         f"{search.samples} samples", roles[-2] if len(roles) >= 3 else None)
    raise Unsolvable(f"pick of {m.name} at the depot on node {life.depot}: robot {life.picker!r} reaches no "
                     f"grasp the later tasks need ({count['install']} seat poses, {count['handover']} handover "
                     f"poses, {search.samples} handover samples tried)", roles[0])


__all__ = ["RACK_SLOT_AXIS", "Executor", "MotionFailed", "Segment", "TaskOptions", "TaskRun", "Unsolvable", "lives_of",
           "rack_poses", "rack_spacing", "slot_offset"]
