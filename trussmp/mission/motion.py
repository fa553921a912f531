"""Motion level: refine each robot's route with the single-robot pipeline, put it on the mission clock.

A route is refined by :func:`trussmp.refine_route` (grips, OMPL swings, timing) exactly
as ``trussmp plan`` does, once per distinct route (cached). The timed route says when
each swing starts and how long its slot is; the refined swing is played from the
start of its slot and the robot then holds still, docked, until its next swing: so a
waiting robot holds still with both grippers docked (or, before its first swing, with
gripper A on the start node and B stowed). The result is one trajectory per robot on
the common clock, t = 0 being the mission's start.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

from ..motion import RefineOptions, Trajectory, refine_route
from ..motion.context import StepMemory
from ..motion.failures import GRIP_BLOCKED, IK_UNREACHABLE, SWING_NOT_FOUND
from .bodies import TrajectoryBody, shape_poses
from .timeline import INF, TimedRoute

log = logging.getLogger(__name__)

#: failures that hold for every twin of the step (same local context), as ``plan_motion`` learns them
_TWIN_FAILURES = (IK_UNREACHABLE, GRIP_BLOCKED, SWING_NOT_FOUND)


@dataclass
class Refined:
    """A route refined on its own clock: the trajectory, each swing's slot (motion + dwell), and
    the sample index range of each swing ``[lo, hi]`` (``lo`` exclusive except for the first)."""

    route_ids: tuple[int, ...]
    traj: Trajectory
    slots: list[float]
    bounds: list[tuple[int, int]]
    starts: list[float]
    sample_poses: np.ndarray | None = None


@dataclass
class Failed:
    """The refinement of a route failed at step ``holding -> target`` (node ids)."""

    route_ids: tuple[int, ...]
    holding: int
    target: int
    reason: str
    kind: str = ""  # the failure reason's category (trussmp.motion.failures), "" if unknown


class Refiner:
    """Refines routes of one robot model (cached per route), with a fixed seed for every route so
    that the result does not depend on which robot asks or in which order."""

    def __init__(self, truss, robot, scene, options: RefineOptions, seed: int, graph=None) -> None:
        self.truss, self.robot, self.scene, self.options, self.seed = truss, robot, scene, options, seed
        self.cache: dict[tuple[int, ...], Refined | Failed] = {}
        self.calls = 0
        # swings learnt on one route are replayed on every later route that makes the same swing
        # (exactly, without re-checking, when the state is the same; re-validated on a twin step):
        # a wait or a time shift never changes a swing, and most new routes share most swings
        # translation twins only (coarse=False): the mission layer bans a failed step's twins in its own
        # duration model and has no relaxation when class-wide bans leave a robot without a route
        # (with class keys, 2 of 13 instances of 8 robots on the 882-node prism lost every solo plan)
        self.memory = StepMemory(graph, scene=scene, coarse=False) if graph is not None and options.learn else None
        self._banned_keys: set[int] = set()

    def new_twin_failures(self) -> list[tuple[int, int]]:
        """Directed steps (node indices) whose local context failed since the last call: every twin
        of a step the robot could not make, as ``plan_motion`` removes them (trussmp.motion.context)."""
        m = self.memory
        if m is None or not (m.failed - self._banned_keys):
            return []
        new = np.array(sorted(m.failed - self._banned_keys), dtype=np.int64)
        self._banned_keys |= m.failed
        fw, bw = m.edge_keys
        e = m.graph.edges
        out = [(int(a), int(b)) for a, b in e[np.isin(fw, new)]]
        out += [(int(b), int(a)) for a, b in e[np.isin(bw, new)]]
        return sorted(out)

    def refine(self, route_ids: tuple[int, ...]) -> Refined | Failed:
        hit = self.cache.get(route_ids)
        if hit is not None:
            return hit
        self.calls += 1
        t0 = time.perf_counter()
        traj, fail = refine_route(self.truss, list(route_ids), self.robot, self.scene, self.options, rng=self.seed,
                                  memory=self.memory)
        log.info("refined a route of %d steps in %.2f s: %s", len(route_ids) - 1, time.perf_counter() - t0,
                 "ok" if traj is not None else fail)
        if traj is None:
            failed = Failed(route_ids, fail.holding, fail.target, str(fail), fail.reason) if fail \
                else Failed(route_ids, route_ids[0], route_ids[1], "refinement failed")
            if self.memory is not None and failed.kind in _TWIN_FAILURES:
                self.memory.learn_failure(failed.holding, failed.target)
            out: Refined | Failed = failed
        else:
            out = _segments(route_ids, traj, self.options.grip_time)
        self.cache[route_ids] = out
        return out


def _segments(route_ids, traj: Trajectory, grip_time: float) -> Refined:
    starts = [float(sw["t_start"]) for sw in traj.swings]
    ends = [*starts[1:], float(traj.swings[-1]["t_end"]) + grip_time]
    slots = [b - a for a, b in zip(starts, ends)]
    bounds = []
    lo = 0
    for e in ends:
        hi = int(np.searchsorted(traj.t, e + 1e-9, side="right")) - 1
        bounds.append((lo, hi))
        lo = hi
    return Refined(tuple(route_ids), traj, slots, bounds, starts)


@dataclass
class Placed:
    """One robot's refined trajectory on the mission clock, with where each sample came from."""

    name: str
    timed: TimedRoute
    refined: Refined
    t: np.ndarray
    own: np.ndarray  # index of each sample in the refined trajectory
    offsets: list[float] = field(default_factory=list)  # mission time - own time, per swing
    _body: TrajectoryBody | None = None

    @property
    def finish(self) -> float:
        return self.timed.finish

    def body(self, robot, margin: float) -> TrajectoryBody:
        if self._body is None:
            tr = self.refined.traj
            if self.refined.sample_poses is None:
                self.refined.sample_poses = shape_poses(robot, tr.q, tr.stance, tr.base_pose)
            self._body = TrajectoryBody(self.name, robot, self.t, tr.q[self.own], [tr.stance[i] for i in self.own],
                                        tr.base_pose[self.own], margin, self.refined.sample_poses[self.own])
        return self._body

    def segment_at(self, t: float) -> tuple[str, int]:
        """("swing", k) if ``t`` lies in swing k's slot (1-based), else ("wait", j): waiting in
        state j of :meth:`TimedRoute.states` (0 = before the first swing)."""
        for sw in self.timed.swings:
            if sw.t0 - 1e-9 <= t < sw.t1:
                return "swing", sw.k
        j = 0
        for i, (_, _, _, a, _) in enumerate(self.timed.states()):
            if t >= a - 1e-9:
                j = i
        return "wait", j

    def trajectory(self, until: float) -> Trajectory:
        """The mission-clock trajectory, held still after the robot finishes up to ``until``."""
        tr = self.refined.traj
        t, own = self.t, self.own
        if until > t[-1] + 1e-9:
            t, own = np.append(t, until), np.append(own, own[-1])
        swings, grips = [], []
        for k, sw in enumerate(tr.swings):
            off = self.offsets[k]
            swings.append(sw | {"t_start": sw["t_start"] + off, "t_end": sw["t_end"] + off,
                                "wait_before_s": float(self.timed.swings[k].t0
                                                       - (self.timed.swings[k - 1].t1 if k else 0.0))})
        for g in tr.grips:
            kg = next((i for i, sw in enumerate(tr.swings) if abs(sw["t_end"] - g["t"]) < 1e-9), None)
            grips.append(g | {"t": g["t"] + (self.offsets[kg] if kg is not None else 0.0)})
        out = Trajectory(list(tr.joint_names), t.copy(), tr.q[own].copy(), [tr.stance[i] for i in own],
                         [tr.stance_node[i] for i in own], tr.base_pose[own].copy(), swings, grips,
                         list(tr.route), dict(tr.meta), tr.truss_path, tr.robot_path, tr.robot_urdf_path)
        return out


def place(name: str, timed: TimedRoute, refined: Refined) -> Placed:
    """Play each refined swing from the start of its slot; hold still in between (see module docstring)."""
    tr = refined.traj
    ts: list[float] = [0.0]
    own: list[int] = [0]
    offsets = []
    for k, sw in enumerate(timed.swings):
        lo, hi = refined.bounds[k]
        off = sw.t0 - refined.starts[k]
        offsets.append(off)
        if sw.t0 > ts[-1] + 1e-9:  # wait: hold the last configuration until the swing starts
            ts.append(sw.t0)
            own.append(own[-1])
        idx = np.arange(lo + 1, hi + 1)
        ts.extend((tr.t[idx] + off).tolist())
        own.extend(idx.tolist())
    if timed.finish > ts[-1] + 1e-9:
        ts.append(timed.finish)
        own.append(own[-1])
    return Placed(name, timed, refined, np.array(ts), np.array(own, dtype=np.int64), offsets)


def slot_shortfalls(timed: TimedRoute, refined: Refined) -> list[tuple[int, float]]:
    """(transition, refined slot) of every swing whose refined motion is longer than its planned slot."""
    out = []
    for sw, actual in zip(timed.swings, refined.slots):
        if actual > (sw.t1 - sw.t0) + 1e-6:
            out.append((sw.transition, actual))
    return out


__all__ = ["INF", "Failed", "Placed", "Refined", "Refiner", "place", "slot_shortfalls"]


def mirror_signs(robot, samples: int = 4) -> np.ndarray | None:
    """Signs ``s`` such that ``q' = s * q[::-1]`` held on gripper B places every shape where ``q`` held
    on gripper A does (the robot's end-to-end symmetry), or None if the robot has none.

    The refinement always starts on gripper A; a robot that starts on gripper B is planned as
    its mirror image (the same motion in the world) and its trajectory is mapped back."""
    import itertools

    rng = np.random.default_rng(0)
    qs = [robot.random_q(rng) for _ in range(samples)]
    base = np.eye(4)
    for signs in itertools.product((1.0, -1.0), repeat=robot.nq):
        s = np.array(signs)
        ok = True
        for q in qs:
            q2 = s * q[::-1]
            if not (robot.within_limits(q2) and np.allclose(robot.dock_pose(q, "A", base),
                                                            robot.dock_pose(q2, "B", base), atol=1e-7)):
                ok = False
                break
            a = robot.shape_placements(q, "A", base)[:, :3, 3]
            b = robot.shape_placements(q2, "B", base)[:, :3, 3]
            if not np.allclose(np.sort(a.round(7), axis=0), np.sort(b.round(7), axis=0), atol=1e-6):
                ok = False
                break
        if ok and robot.within_limits(s * robot.lower[::-1]) and robot.within_limits(s * robot.upper[::-1]):
            return s
    return None


def mirrored(traj: Trajectory, signs: np.ndarray) -> Trajectory:
    """The trajectory of the mirror robot (:func:`mirror_signs`): joints reversed (with ``signs``),
    grippers A and B swapped everywhere; every shape follows the same motion in the world."""
    swap = {"A": "B", "B": "A"}
    q = traj.q[:, ::-1] * signs
    swings = [sw | {"stance": swap.get(str(sw.get("stance")), sw.get("stance"))} for sw in traj.swings]
    grips = [g | {"gripper": swap.get(str(g.get("gripper")), g.get("gripper"))} for g in traj.grips]
    return Trajectory(list(traj.joint_names), traj.t.copy(), np.ascontiguousarray(q),
                      [swap[s] for s in traj.stance], list(traj.stance_node), traj.base_pose.copy(), swings, grips,
                      list(traj.route), dict(traj.meta), traj.truss_path, traj.robot_path, traj.robot_urdf_path)
