"""From a node route to a collision-checked, timed joint trajectory (flipping gait).

The robot holds node n_k with one gripper while the other swings from n_(k-1) to
n_(k+1); then the roles swap. It starts with gripper A on the start node and B
stowed, and ends with a gripper docked on the goal. Each swing is: retreat from the
node being left along its approach, a joint-space swing (direct, or OMPL), and the
approach along the landing approach into the dock. Grips are chosen by a depth-first
search with backtracking over approach candidates and IK branches, so consecutive
grips are consistent for the chain; its retry budget is constant per swing, so a
step that cannot be made costs the same on a long route as on a short one; once one
swing of a step has spent every OMPL attempt, each further approach or visit of that
step gets a single attempt. When a step cannot be refined, :func:`plan_motion` removes it from the step graph and
plans the route again (lazy replanning); it learns by local context
(:mod:`trussmp.motion.context`): every step sharing the failed step's context is
removed too, and swings that succeeded are replayed on their twins after
re-validation.

Seeding: ``rng`` is a numpy Generator, an int seed or ``None`` (fresh entropy), as in
:func:`trussmp.routing.plan_route`; the same seed gives the same plan.
"""

from __future__ import annotations

import contextlib
import logging
import math
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..collision import Scene, Stance
from ..robot import Robot, load_robot
from ..robot.ik import reach_ok, solve_grip_ik_detailed
from ..routing import as_rng, plan_route
from ..routing.base import Objective, RouteResult
from ..status import Status
from ..steps import StepGraph, build_step_graph
from ..truss import Truss
from .context import StepMemory, grip_query_key, holder_spins, round_bytes
from .failures import (
    CLASS_REASONS,
    GRIP_BLOCKED,
    IK_UNREACHABLE,
    NO_FREE_APPROACH,
    REASON_RANK,
    START_BLOCKED,
    SWING_NOT_FOUND,
    TIME_LIMIT,
    StepFailure,
    boxed_in,
    dead_ends,
)
from .feasibility import StepScreen
from .grips import Grip, approaches_plane_bound, grip_pose, landing_candidates, start_candidates
from .lookahead import ApproachLookahead, screen_route, with_start_hint
from .options import RefineOptions
from .release import releasable
from .stow import first_free_stow, stow_candidates
from .swing import TIME_LIMIT_MESSAGE, SwingResult, ompl_seeded, plan_swing
from .timing import time_swing
from .trajectory import Trajectory

log = logging.getLogger(__name__)

#: the one status enum of trussmp (a route never answers NO_MOTION)
MotionStatus = Status


@dataclass
class MotionPlan:
    status: MotionStatus
    route: RouteResult | None
    trajectory: Trajectory | None
    failures: list[StepFailure] = field(default_factory=list)
    routes_tried: list[list[int]] = field(default_factory=list)
    time_s: float = 0.0
    message: str = ""
    #: the step graph's reach: {"min": m, "max": m, "source": "robot" | "option" | "graph"}
    reach: dict[str, Any] | None = None

    @property
    def found(self) -> bool:
        return self.status is MotionStatus.FOUND

    def to_dict(self) -> dict[str, Any]:
        tr = self.trajectory
        return {"status": str(self.status), "route": self.route.nodes if self.route else [],
                "route_planner": self.route.planner if self.route else None,
                "length_m": self.route.length if self.route and self.route.found else None,
                "routes_tried": self.routes_tried, "failures": [str(f) for f in self.failures],
                "duration_s": tr.duration if tr else None, "samples": len(tr) if tr else 0,
                "swings": tr.swings if tr else [], "time_s": self.time_s, "message": self.message,
                "reach": self.reach}


def _other(g: str) -> str:
    return "B" if g == "A" else "A"


@dataclass
class _Swing:
    k: int
    holder: str
    base: np.ndarray
    path: np.ndarray
    method: str
    plan_time: float
    landing: np.ndarray
    q_end: np.ndarray
    #: the stance's checker built by the search, reused for timing (None: build it again)
    checker: Any = None


class _TimeLimitFired(Exception):
    """A swing's wall-clock safety stop fired: abandon the whole search."""


#: swings kept per local context (they differ by which side of a joint limit the state is on)
MAX_SWING_VARIANTS = 4
#: a replayed swing must put the free gripper this close (m, rad) to where the grip must be
REPLAY_TOL_M = 1e-6
REPLAY_TOL_RAD = 1e-5


class _Refiner:
    """Depth-first grip and swing search along one route."""

    def __init__(self, scene: Scene, robot: Robot, truss: Truss, route: list[int], options: RefineOptions,
                 rng: np.random.Generator, on_swing: Callable[[int, int], None] | None = None,
                 memory: StepMemory | None = None,
                 hint: Callable[[int, int], np.ndarray | None] | None = None) -> None:
        self.on_swing = on_swing
        self.hint = hint
        self.scene, self.robot, self.truss, self.route = scene, robot, truss, route
        self.opt, self.rng = options, rng
        self.memory = memory
        self.failure: StepFailure | None = None
        self.deepest = -1
        self.reached = 0
        self.budget = options.retry_budget
        self.plane_bound = approaches_plane_bound(robot)
        self.ik_failed: set[tuple] = memory.ik_failed if memory is not None else set()
        # per holding gripper: does a full-turn twist next to it spin the whole chain about its approach?
        self.holder_spins = {g: holder_spins(robot, g) for g in ("A", "B")}
        # steps (holding, target) where a swing already failed with every OMPL attempt: the other
        # approaches and visits of that step get one attempt each (a constant cost per failing step)
        self.exhausted: set[tuple[int, int]] = memory.swing_exhausted if memory is not None else set()
        self.one_attempt = replace(options.swing, attempts=1)
        # IK seeds of the retreat checks at docks (the search's own draws stay as they were); see run
        self.release_rng, self.start_at_approach = np.random.default_rng(0), False

    def p(self, node: int) -> np.ndarray:
        return self.truss.xyz[self.truss.index(node)]

    def _fail(self, k: int, reason: str, detail: str = "") -> None:
        # keep the failure of the deepest swing reached; at equal depth the most specific reason
        if k > self.deepest or (k == self.deepest and self.failure is not None
                                and REASON_RANK[reason] > REASON_RANK[self.failure.reason]):
            self.deepest = k
            self.failure = StepFailure(self.route[k - 1], self.route[k], reason, detail)

    def ik(self, holder: str, base: np.ndarray, target: np.ndarray, approach: np.ndarray, q0, n: int,
           restarts: int) -> list[np.ndarray]:
        # a query that found no solution before (here or at a twin: the same geometry seen from the
        # holding gripper) is not solved again: failed solves run every restart and dominate the cost
        key = grip_query_key(holder, base, target, approach, restarts, self.holder_spins[holder])
        if key in self.ik_failed:
            return []
        sols = solve_grip_ik_detailed(self.robot, holder, base, target, approach, q0=q0, rng=self.rng,
                                      max_solutions=n, restarts=restarts)
        if not sols:
            self.ik_failed.add(key)
        return [s.q for s in sols]

    def stow_pose(self, stance: Stance) -> np.ndarray | None:
        if self.opt.stow is not None:
            q = np.asarray(self.opt.stow, dtype=float)
            return q if self.scene.is_valid(q, stance) else None
        return first_free_stow(self.robot, lambda q: self.scene.is_valid(q, stance))

    def run(self) -> list[_Swing] | None:
        n0 = self.route[0]
        starts = with_start_hint(start_candidates(self.truss, n0), self.hint, self.route)
        if not starts:
            self.failure = StepFailure(n0, self.route[1], START_BLOCKED, f"{NO_FREE_APPROACH} at node {n0}: "
                                       f"{boxed_in(n0)}")
            return None
        for mode in (False, True) if self.opt.retreat > 0 and self.opt.stow is None else (False,):
            if mode and self.deepest > 1:  # the first swing was made from a fold: no approach start then
                break
            self.start_at_approach, self.reached = mode, 0
            for a0 in starts:
                base = grip_pose(self.truss, n0, a0)
                stow = stow_candidates(self.robot)[0] if mode else self.stow_pose(Stance("A", n0, base, {"B": set()}))
                out = None if stow is None else self._swing(1, "A", base, stow, None, [])
                if out is not None:
                    return out
        if self.failure is None:
            self.failure = StepFailure(n0, self.route[1], START_BLOCKED,
                                       f"no collision-free start grip and stowed pose on node {n0}")
        return None

    def _cache_key(self, k: int, holder: str, base: np.ndarray, q_prev: np.ndarray,
                   left_approach: np.ndarray | None) -> tuple | None:
        """Key of swing k in its local context: the step's context, the holding approach, the
        node being left and where the robot's shapes are (relative to the holding node, 0.1 mm),
        so that states differing only by a spin about a gripper axis share a key."""
        if self.memory is None:
            return None
        h, t = self.route[k - 1], self.route[k]
        frm = self.route[k - 2] if k >= 2 else None
        d_from = None if frm is None else self.p(frm) - self.p(h)
        shapes = self.robot.shape_placements(q_prev, holder, base)[:, :3, 3] - self.p(h)
        return (self.memory.key(h, t), holder, round_bytes(base[:3, 2], 6), round_bytes(shapes, 4),
                round_bytes(d_from, 3), round_bytes(left_approach, 6))

    def _identity(self, k: int, holder: str, base: np.ndarray, q_prev: np.ndarray) -> tuple:
        """Exact identity of swing k's start (node ids and the state's bytes)."""
        return (tuple(self.route[max(0, k - 2): k + 1]), holder, np.asarray(base).tobytes(),
                np.asarray(q_prev).tobytes())

    def _free_at(self, q: np.ndarray, holder: str, base: np.ndarray, point: np.ndarray, approach: np.ndarray) -> bool:
        dock = self.robot.dock_pose(q, holder, base)
        return bool(np.linalg.norm(dock[:3, 3] - point) < REPLAY_TOL_M
                    and float(dock[:3, 2] @ approach) > math.cos(REPLAY_TOL_RAD))

    def _replay(self, key: tuple | None, k: int, holder: str, base: np.ndarray, q_prev: np.ndarray,
                checker: Callable[[], Any], made: list[Any]) -> tuple[np.ndarray, str, np.ndarray, np.ndarray] | None:
        """A cached swing for this context, re-validated in the actual scene, or None."""
        if key is None or self.memory is None:
            return None
        ident = self._identity(k, holder, base, q_prev)
        same = self.memory.recall(ident) if self.memory.scene is self.scene else None
        if same is not None:  # this very swing, validated in this very scene before: nothing to re-check
            self.memory.hits += 1
            if same[1] is not None and not made:
                made.append(same[1])
            return same[0]
        variants = self.memory.swings.get(key)
        if not variants:
            self.memory.misses += 1
            return None
        target = self.p(self.route[k])
        for path, method, a, left, n_head in variants:
            path = path + (q_prev - path[0])  # the same motion from this state (offsets = spins about axes)
            path[0] = q_prev
            q_dock = path[-1]
            ok = (self.robot.within_limits(path.min(axis=0)) and self.robot.within_limits(path.max(axis=0))
                  and self._free_at(q_dock, holder, base, target, a)
                  and (self.opt.retreat == 0
                       or self._free_at(path[-2], holder, base, target + self.opt.retreat * a, a))
                  and (n_head < 2 or left is None
                       or self._free_at(path[1], holder, base, self.p(self.route[k - 2]) + self.opt.retreat * left,
                                        left))
                  and all(checker().is_motion_valid(path[i], path[i + 1]) for i in range(len(path) - 1)))
            if ok:
                self.memory.hits += 1
                self.memory.remember(ident, (path, method, a, q_dock), checker())
                return path, method, a, q_dock
        self.memory.rejected += 1
        return None

    def _swing(self, k: int, holder: str, base: np.ndarray, q_prev: np.ndarray, left_approach: np.ndarray | None,
               done: list[_Swing]) -> list[_Swing] | None:
        """Plan swings k..K given the holder's pose and the current configuration."""
        route = self.route
        if k == len(route):
            return done
        if k > self.reached:  # a swing not reached before: a fresh retry budget
            self.reached = k
            self.budget = self.opt.retry_budget
        h_node, t_node = route[k - 1], route[k]
        from_node = route[k - 2] if k >= 2 else None
        free = _other(holder)
        allowed = {t_node} | ({from_node} if from_node is not None else set())
        stance = Stance(holder, h_node, base, {free: allowed})
        made: list[Any] = []

        def lazy_checker() -> Any:  # built only when needed: its cost grows with the truss
            if not made:
                made.append(self.scene.checker(stance, self.opt.swing.resolution))
            return made[0]

        holding_approach = base[:3, 2]
        ckey = None if k == 1 and self.start_at_approach else self._cache_key(k, holder, base, q_prev, left_approach)
        replay = self._replay(ckey, k, holder, base, q_prev, lazy_checker, made)
        if replay is not None:
            path, method, a, q_dock = replay
            self.budget -= 1
            rec = _Swing(k, holder, base, path, method, 0.0, a, q_dock, made[0] if made else None)
            if self.on_swing is not None:
                self.on_swing(k, len(route) - 1)
            out = self._swing(k + 1, free, self.robot.dock_pose(q_dock, holder, base), q_dock, holding_approach,
                              [*done, rec])
            if out is not None or self.budget <= 0 or self.reached - k > self.opt.max_backtrack:
                return out
        checker = lazy_checker()
        # retreat from the node being left, along its approach
        waypoints_head = [q_prev]
        if from_node is not None and self.opt.retreat > 0:
            assert left_approach is not None
            q_ret = self.ik(holder, base, self.p(from_node) + self.opt.retreat * left_approach, left_approach,
                            q_prev, 1, self.opt.retreat_ik_restarts)
            if not q_ret or np.abs(q_ret[0] - q_prev).max() > self.opt.retreat_max_jump:
                self._fail(k, SWING_NOT_FOUND, f"cannot retreat from node {from_node}")
                return None
            if not checker.is_motion_valid(q_prev, q_ret[0]):
                self._fail(k, SWING_NOT_FOUND, f"retreat from node {from_node} collides")
                return None
            waypoints_head.append(q_ret[0])
        tries = 0
        any_ik = False
        next_node = route[k + 1] if k + 1 < len(route) else None
        prefer = self.hint(t_node, next_node) if self.hint is not None and next_node is not None else None
        ex = getattr(self.hint, "exact", False)  # a planned approach (lookahead): that one first
        cands = landing_candidates(self.truss, holding_approach, h_node, t_node, self.opt.tilts, self.plane_bound,
                                   next_node=next_node, prefer=None if ex else prefer, first=prefer if ex else None)
        if not cands:
            self._fail(k, NO_FREE_APPROACH, f"node {t_node}: {boxed_in(t_node)}")
            return None
        for a in cands:
            backing_up = k < self.reached  # a deeper swing was reached (and failed) since this one
            if backing_up and self.budget <= 0:
                return None
            target = self.p(t_node)
            sols = self.ik(holder, base, target, a, q_prev, self.opt.ik_solutions, self.opt.ik_restarts)
            any_ik |= bool(sols)
            if backing_up and not sols:  # an approach that cannot dock is a grip choice tried, too
                self.budget -= 1
            for q_dock in sols:
                if (tries >= self.opt.max_tries or self.budget <= 0
                        or self.reached - k > self.opt.max_backtrack):
                    return None
                if not checker.is_valid(q_dock):
                    self._fail(k, GRIP_BLOCKED, f"docked on node {t_node} the robot collides: "
                               + "; ".join(str(c) for c in checker.report(q_dock)[:2]))
                    continue
                if k + 1 < len(route) and not releasable(self, holder, base, q_dock, h_node):
                    self._fail(k + 1, SWING_NOT_FOUND, f"cannot retreat from node {h_node}")
                    continue
                tries += 1
                self.budget -= 1
                tail = [q_dock]
                if self.opt.retreat > 0:
                    pre = self.ik(holder, base, target + self.opt.retreat * a, a, q_dock, 1,
                                  self.opt.retreat_ik_restarts)
                    if (not pre or np.abs(pre[0] - q_dock).max() > self.opt.retreat_max_jump
                            or not checker.is_motion_valid(pre[0], q_dock)):
                        self._fail(k, GRIP_BLOCKED, f"no clear approach into node {t_node}")
                        continue
                    tail = [pre[0], q_dock]
                sw = (SwingResult(True, np.array(tail[:1]), "start at the approach", 0.0) if k == 1
                      and self.start_at_approach and len(tail) == 2 else plan_swing(
                          checker, waypoints_head[-1], tail[0], self.robot.lower, self.robot.upper,
                          self.one_attempt if (h_node, t_node) in self.exhausted else self.opt.swing))
                if sw.timed_out:
                    self.failure = StepFailure(h_node, t_node, TIME_LIMIT,
                                               sw.message.removeprefix(f"{TIME_LIMIT_MESSAGE}: "))
                    raise _TimeLimitFired
                if not sw.ok:
                    self.exhausted.add((h_node, t_node))
                    self._fail(k, SWING_NOT_FOUND, sw.message)
                    continue
                path = np.vstack([np.array(waypoints_head[:-1]).reshape(-1, self.robot.nq), sw.path,
                                  np.array(tail[1:]).reshape(-1, self.robot.nq)])
                rec = _Swing(k, holder, base, path, sw.method, sw.plan_time_s, a, q_dock, checker)
                if ckey is not None and self.memory is not None:
                    if self.memory.scene is self.scene:
                        self.memory.remember(self._identity(k, holder, base, q_prev), (path, sw.method, a, q_dock),
                                             checker)
                    variants = self.memory.swings.setdefault(ckey, [])
                    if len(variants) < MAX_SWING_VARIANTS:
                        variants.append((path.copy(), sw.method, np.array(a, dtype=float),
                                         None if left_approach is None else np.array(left_approach),
                                         len(waypoints_head)))
                if self.on_swing is not None:
                    self.on_swing(k, len(route) - 1)
                new_base = self.robot.dock_pose(q_dock, holder, base)
                out = self._swing(k + 1, free, new_base, q_dock, holding_approach, [*done, rec])
                if out is not None:
                    return out
        if not any_ik:
            target = self.p(t_node)
            if not any(reach_ok(self.robot, holder, base, target, a) for a in cands):
                dist = float(np.linalg.norm(target - self.p(h_node)))
                self._fail(k, IK_UNREACHABLE, f"out of reach: node {t_node} is {dist:.3f} m from node {h_node} and "
                           f"no free approach brings it within the chain's {self.robot.max_reach:.2f} m")
            else:
                self._fail(k, IK_UNREACHABLE, f"no IK solution docks on node {t_node} from node {h_node}")
        return None


def _trajectory(swings: list[_Swing], robot: Robot, truss: Truss, route: list[int], options: RefineOptions,
                route_res: RouteResult | None, scene: Scene | None = None) -> Trajectory:
    vmax, amax = robot.max_velocity, robot.max_acceleration
    ts: list[np.ndarray] = []
    qs: list[np.ndarray] = []
    st: list[str] = []
    sn: list[int] = []
    bp: list[np.ndarray] = []
    records: list[dict[str, Any]] = []
    grips: list[dict[str, Any]] = []
    t = 0.0
    first = swings[0]
    grips.append(Grip(route[0], "A", tuple(first.base[:3, 2]), first.base).to_dict(0.0))
    scene = scene or Scene(truss, robot, options.margin)
    for sw in swings:
        # rest at release and grip, and where the straight retreat / approach meet the swing
        ends = ([1] if sw.k >= 2 and options.retreat > 0 else []) + ([len(sw.path) - 2] if options.retreat > 0 else [])
        frm = route[sw.k - 2] if sw.k >= 2 else None
        stance = Stance(sw.holder, route[sw.k - 1], sw.base,
                        {_other(sw.holder): {route[sw.k]} | ({frm} if frm is not None else set())})
        checker = sw.checker or scene.checker(stance, options.swing.resolution)
        tt, qq, timing = time_swing(sw.path, vmax, amax, t, options.timing, checker.is_valid, ends, robot.lower,
                                    robot.upper, resolution=options.swing.resolution, segment=checker.is_motion_valid)
        if ts:  # the first sample repeats the previous swing's last: drop it
            tt, qq = tt[1:], qq[1:]
        t_start = t
        t = float(tt[-1]) if len(tt) else t
        if options.grip_time > 0:
            tt = np.append(tt, t + options.grip_time)
            qq = np.vstack([qq, qq[-1]])
            t += options.grip_time
        n = len(tt)
        ts.append(tt)
        qs.append(qq)
        st += [sw.holder] * n
        sn += [route[sw.k - 1]] * n
        bp.append(np.repeat(sw.base[None], n, axis=0))
        dock = robot.dock_pose(sw.q_end, sw.holder, sw.base)
        grips.append(Grip(route[sw.k], _other(sw.holder), tuple(sw.landing), dock).to_dict(t - options.grip_time))
        records.append({"index": sw.k, "stance": sw.holder, "holding_node": route[sw.k - 1],
                        "from_node": route[sw.k - 2] if sw.k >= 2 else None, "to_node": route[sw.k],
                        "t_start": t_start, "t_end": t - options.grip_time, "method": sw.method,
                        "plan_time_s": sw.plan_time, "waypoints": len(sw.path),
                        "joint_path_length_rad": float(np.linalg.norm(np.diff(sw.path, axis=0), axis=1).sum()),
                        "landing_approach": [float(v) for v in sw.landing],
                        "timing": {"law": timing.law, "pieces": timing.pieces, "blends_shrunk": timing.shrunk,
                                   "rests_added": len(timing.rests)}})
    tr = Trajectory(list(robot.joint_names), np.concatenate(ts), np.concatenate(qs), st, sn,
                    np.concatenate(bp), records, grips, list(route),
                    {"route_planner": route_res.planner if route_res else None,
                     "swing_planner": options.swing.planner, "margin_m": options.margin,
                     "timing": options.timing})
    tr.truss_path = truss.source
    tr.robot_path = getattr(robot.spec, "source", None)
    tr.robot_urdf_path = getattr(robot, "urdf_path", None)
    return tr


@contextlib.contextmanager
def _recursion_room(steps: int) -> Iterator[None]:
    """The grip search recurses once per swing (a few frames each): make room for long routes."""
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(max(old, 4 * steps + 1000))
    try:
        yield
    finally:
        sys.setrecursionlimit(old)


def refine_route(truss: Truss, route: list[int], robot: Robot | None = None, scene: Scene | None = None,
                 options: RefineOptions | None = None, rng: np.random.Generator | int | None = None,
                 route_result: RouteResult | None = None, on_swing: Callable[[int, int], None] | None = None,
                 memory: StepMemory | None = None,
                 hint: Callable[[int, int], np.ndarray | None] | None = None
                 ) -> tuple[Trajectory | None, StepFailure | None]:
    """Refine a node route into a trajectory; on failure, the step that failed and why.

    ``rng``: Generator, int seed or ``None`` (fresh entropy), as in ``plan_route``.
    ``on_swing(k, K)`` is called each time swing k of K has been planned (progress).
    ``memory`` replays swings learnt on steps of the same local context (re-validated).
    ``hint(node, next)`` may give a holding approach at ``node`` known to let the robot
    dock on ``next``; landing approaches near it are tried first.
    """
    options = options or RefineOptions()
    robot = robot or load_robot("default")
    scene = scene or Scene(truss, robot, options.margin)
    gen = as_rng(rng)
    ref = _Refiner(scene, robot, truss, list(route), options, gen, on_swing, memory, hint)
    try:
        with ompl_seeded(int(gen.integers(1, 2**31 - 1))), _recursion_room(len(route)):
            swings = ref.run()
    except _TimeLimitFired:
        swings = None
    if swings is None:
        return None, ref.failure
    return _trajectory(swings, robot, truss, list(route), options, route_result, scene), None


def plan_motion(truss: Truss, start: int, goal: int, robot: Robot | str | Path | None = None,
                route_planner: str = "astar", route_options: Any = None,
                reach: tuple[float, float] | None = None, objective: Objective | str = "length",
                options: RefineOptions | None = None, rng: np.random.Generator | int | None = None,
                graph: StepGraph | None = None, on_swing: Callable[[int, int], None] | None = None) -> MotionPlan:
    """Route + refinement with lazy replanning: failing steps leave the graph until a route refines.

    ``reach`` (min, max) in metres bounds the step graph's steps; ``None`` takes
    (0, the robot's reach) from :func:`trussmp.robot.reach.robot_reach`. A given
    ``graph`` is used as it is. If a swing's wall-clock safety stop fires, the plan
    stops with status ``TIME_LIMIT`` instead of replanning. ``rng``: Generator, int
    seed or ``None`` (fresh entropy), as in ``plan_route``.

    With ``options.learn``, a failed step removes every step of the graph with the same
    local context (:class:`trussmp.motion.context.StepMemory`) before the next route is
    planned; if that leaves no route, only the steps that failed themselves stay removed
    (and learning stops removing twins). Swings are replayed on twins after re-validation.
    """
    t0 = time.perf_counter()
    options = options or RefineOptions()
    if not isinstance(robot, Robot):
        robot = load_robot(robot or "default")
    if graph is not None:
        reach_info: dict[str, Any] = {"min": graph.reach_min, "max": graph.reach_max, "source": "graph"}
    elif reach is None:
        from ..robot.reach import robot_reach  # here: robot.reach imports motion.grips

        reach_info = {"min": 0.0, "max": robot_reach(robot).max, "source": "robot"}
    else:
        reach_info = {"min": float(reach[0]), "max": float(reach[1]), "source": "option"}
    graph = graph or build_step_graph(truss, reach_info["min"], reach_info["max"])
    graph0 = graph
    scene = Scene(truss, robot, options.margin)
    gen = as_rng(rng)
    failures: list[StepFailure] = []
    tried: list[list[int]] = []
    res: RouteResult | None = None
    full = graph
    memory = StepMemory(full, scene=scene) if options.learn else None
    learn_twins = memory is not None
    exact: list[tuple[int, int]] = []

    def done(status: MotionStatus, traj: Trajectory | None, msg: str) -> MotionPlan:
        return MotionPlan(status, res, traj, failures, tried, time.perf_counter() - t0, msg, reach_info)

    feasible = StepScreen(scene, robot, truss, memory, options) if options.precheck else None
    ahead = ApproachLookahead.for_options(scene, robot, truss, memory, options)
    screens = 0
    replans = 0
    while replans <= options.max_replans:
        if learn_twins:
            assert memory is not None
            res = plan_route(full.without_steps(exact + memory.failed_pairs()), start, goal, route_planner,
                             route_options, rng=gen, objective=objective)
            while not res.found and failures and memory.forget_last_class():
                log.info("no route avoids every twin of the failure classes; keeping the twins of one class fewer")
                res = plan_route(full.without_steps(exact + memory.failed_pairs()), start, goal, route_planner,
                                 route_options, rng=gen, objective=objective)
            if not res.found and failures:
                log.info("no route avoids every twin of a failed step; removing only the failed steps")
                learn_twins = False
        if not learn_twins:
            res = plan_route(full.without_steps(exact), start, goal, route_planner, route_options, rng=gen,
                             objective=objective)
        assert res is not None
        if res.found and (feasible is not None or ahead is not None):
            bad, limit = screen_route(res.nodes, feasible, ahead, learn_twins)
            if bad:  # a step that cannot be made (by class, or along this route): drop it; not a replan
                failures.extend(bad)
                exact.extend((f.holding, f.target) for f in bad)
                screens += 1
                if screens <= limit:
                    continue
        if not res.found:
            if failures:
                return done(MotionStatus.NO_MOTION, None, f"{dead_ends(graph0, failures)}no route is left after "
                            f"removing steps the robot cannot make: {'; '.join(map(str, failures))}")
            return done(MotionStatus.NO_ROUTE, None, res.message or "no route")
        tried.append(res.nodes)
        replans += 1
        traj, fail = refine_route(truss, res.nodes, robot, scene, options, gen, res, on_swing, memory,
                                  ahead or (feasible.hint if feasible is not None else None))
        if traj is not None:
            return done(MotionStatus.FOUND, traj, "" if not failures else
                        "replanned around: " + "; ".join(map(str, failures)))
        assert fail is not None
        failures.append(fail)
        if fail.reason == START_BLOCKED:
            return done(MotionStatus.NO_MOTION, None, f"start node {start}: {fail.detail}")
        if fail.reason == TIME_LIMIT:
            return done(MotionStatus.TIME_LIMIT, None, str(fail))
        log.info("%s; replanning", fail)
        if fail.reason == NO_FREE_APPROACH:  # no step can land there: drop them all at once
            if fail.target == goal:
                return done(MotionStatus.NO_MOTION, None, f"goal node {goal}: {NO_FREE_APPROACH}: {fail.detail}")
            ti = truss.index(fail.target)
            exact.extend((int(truss.node_ids[j]), fail.target) for j in full.neighbors(ti))
            continue
        exact.append((fail.holding, fail.target))
        if memory is not None:
            # a failed grip is geometric (the class's twins fail alike); a swing that was not found
            # depends on the history and the sampler: only its exact local context is learnt
            memory.learn_failure(fail.holding, fail.target, by_class=memory.coarse and fail.reason in CLASS_REASONS)
    return done(MotionStatus.NO_MOTION, None, f"{dead_ends(graph0, failures)}gave up after "
                f"{options.max_replans} replans: " + "; ".join(map(str, failures)))
