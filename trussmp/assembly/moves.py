"""Route moves: each robot's leading ``move`` tasks before the arm tasks, and walks after arm tasks.

A robot whose list starts with ``move`` tasks walks the route through those nodes (A* legs over the
step graph, refined into swings by :func:`trussmp.motion.refine.refine_route`; a single move is
planned by :func:`trussmp.plan_motion`, lazy replanning included) before any arm task runs. Robots
move one at a time (canonical order), empty-handed; the others are docked and still: their bodies
are static obstacles and the ball heads they grip are blocked (a robot still to walk waits in the
pose its own walk starts from, which the planner checks when it walks). A robot that arrives is docked on
two ball heads; it stands on the node it moved to with the gripper that landed there, and its first
arm motion lets go of the other (which that gripper may touch as it leaves).

A walk after arm tasks (:func:`plan_walk_from`) starts where the robot is: docked with a base that is
fixed, its free gripper wherever its last motion left it; the first swing goes from there.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import QueryError
from ..motion.options import RefineOptions
from ..motion.swing import SwingOptions
from ..truss import Truss
from .scenes import Pose, shape_obstacles
from .sites import Actor


@dataclass
class Arrival:
    """Where a robot stands after its moves, and the samples of its walk (times from 0)."""

    name: str
    traj: Any  # trussmp Trajectory of the walk
    stance: str
    node: int
    base: np.ndarray
    q: np.ndarray
    leaving: int  # the node the other gripper still touches
    t0: float = 0.0  # when the walk starts on the mission clock


def _blocked(truss: Truss, nodes: set[int], obstacles: list) -> Truss:
    # in metres: the robots' shapes as obstacles have coordinates a file in mm would not give back bit for bit
    t = dataclasses.replace(truss, blocked_nodes=frozenset(truss.blocked_nodes) | frozenset(nodes), units="m")
    t.__post_init__()
    return t.with_obstacles(tuple(obstacles)) if obstacles else t


def plan_walk(truss: Truss, actor: Actor, nodes: list[int], others: list[Pose], taken: set[int],
              reach: tuple[float, float], margin: float, swing_checks: int, seed: int,
              stow: np.ndarray | None = None) -> Arrival | str:
    """The walk of ``actor`` from its start through ``nodes`` (``stow``: the free gripper's pose at the
    start); the reason if none is found."""
    from ..motion.refine import plan_motion, refine_route
    from ..routing import plan_route
    from ..steps import build_step_graph

    obstacles = [o for p in others for o in shape_obstacles(p)]
    tr = _blocked(truss, taken, obstacles)
    traj: Any
    opts = RefineOptions(swing=SwingOptions(max_checks=swing_checks), margin=margin, timing="quintic",
                         stow=None if stow is None else tuple(float(v) for v in stow))
    if len(nodes) == 1:
        try:
            plan = plan_motion(tr, actor.node, nodes[0], robot=actor.robot, reach=reach, options=opts, rng=seed)
        except QueryError as exc:  # e.g. the goal is a ball head another robot grips: no walk, said so
            return f"robot {actor.name!r}: no walk from node {actor.node} to {nodes[0]} ({str(exc)[:120]})"
        if not plan.found or plan.trajectory is None:
            why = plan.message if len(plan.message) <= 160 else plan.message[:157] + "..."
            return f"robot {actor.name!r}: no walk from node {actor.node} to {nodes[0]} ({why})"
        traj = plan.trajectory
    else:
        graph = build_step_graph(tr, *reach)
        route = [actor.node]
        for n in nodes:
            res = plan_route(graph, route[-1], n, "astar")
            if not res.found:
                return f"robot {actor.name!r}: no route from node {route[-1]} to {n}"
            route += [int(v) for v in res.nodes[1:]]
        traj, fail = refine_route(tr, route, actor.robot, options=opts, rng=seed)
        if traj is None:
            return f"robot {actor.name!r}: the route {' -> '.join(map(str, route))} does not refine ({fail})"
    g = traj.stance[-1]
    q = traj.q[-1].copy()
    base = actor.robot.dock_pose(q, g, traj.base_pose[-1])
    return Arrival(actor.name, traj, "B" if g == "A" else "A", int(traj.route[-1]), base, q,
                   int(traj.stance_node[-1]))


def _refiner_from(base: np.ndarray, q: np.ndarray, leaving: bool, land: np.ndarray | None = None) -> Any:
    from ..motion.failures import START_BLOCKED, StepFailure
    from ..motion.refine import _Refiner

    class FromPose(_Refiner):
        """The refinement's grip and swing search, started from a robot already docked: the holding
        gripper's docking frame ``base`` on the route's first node and the joints ``q`` (no start grip
        or stowed pose is chosen). ``land``: the approach the last swing must dock with (the only
        landing candidate it tries; it must lie in the plane of the holding approach and the step)."""

        landing = False

        def _swing(self, k: int, holder: str, base: np.ndarray, q_prev: np.ndarray,
                   left_approach: np.ndarray | None, done: list) -> Any:
            if land is None or k != len(self.route) - 1:
                return super()._swing(k, holder, base, q_prev, left_approach, done)
            h = base[:3, 2] / np.linalg.norm(base[:3, 2])
            nrm = np.cross(h, self.p(self.route[k]) - self.p(self.route[k - 1]))
            nrm /= max(float(np.linalg.norm(nrm)), 1e-12)
            tilt = float(np.degrees(np.arctan2(land @ np.cross(nrm, h), land @ h)))  # rotate_in_plane's angle
            saved = self.opt
            self.opt, self.landing = dataclasses.replace(saved, tilts=(tilt,)), True
            try:
                return super()._swing(k, holder, base, q_prev, left_approach, done)
            finally:
                self.opt, self.landing = saved, False

        def ik(self, holder: str, base: np.ndarray, target: np.ndarray, approach: np.ndarray, q0: Any, n: int,
               restarts: int) -> list[np.ndarray]:
            if (self.landing and land is not None and np.allclose(target, self.p(self.route[-1]), atol=1e-9)
                    and float(np.asarray(approach) @ land) < np.cos(np.radians(LAND_TOL_DEG))):
                return []  # the last landing docks with the approach asked for, no other
            return super().ik(holder, base, target, approach, q0, n, restarts)

        def run(self) -> Any:
            self.start_at_approach, self.reached = False, 0
            if leaving:  # the free gripper still docked on route[0]: the gait goes on, backing off it
                out = self._swing(2, "A", base, q, self.robot.dock_pose(q, "A", base)[:3, 2], [])
            else:
                out = self._swing(1, "A", base, q, None, [])
            if out is None and self.failure is None:
                self.failure = StepFailure(self.route[0], self.route[1], START_BLOCKED,
                                           "no swing from the pose the robot stands in")
            return out

    return FromPose


#: a landing asked for (``plan_walk_from(land=...)``) accepts an approach within this angle of it (deg)
LAND_TOL_DEG = 0.5

#: routes tried by a walk from a docked pose (each failing step leaves the step graph before the next)
WALK_REPLANS = 8


def plan_walk_from(truss: Truss, actor: Actor, q: np.ndarray, nodes: list[int], obstacles: list, taken: set[int],
                   reach: tuple[float, float], margin: float, swing_checks: int, seed: int,
                   leaving: int | None = None, land: np.ndarray | None = None) -> Arrival | str:
    """A walk after arm tasks: ``actor`` docked on ``actor.node`` with gripper ``actor.stance`` at its
    fixed base ``actor.base``, its joints at ``q``, walks through ``nodes`` over ``truss`` (the structure
    as built so far); ``obstacles``: the other robots' bodies, the members they hold and the racked ones;
    ``taken``: ball heads the others grip. A* legs over the step graph refined from that very pose (the
    first swing starts from ``q``, collision-checked), a failing step removed and the route planned again
    (up to :data:`WALK_REPLANS` routes). A robot standing on gripper B is planned as its mirror image on
    gripper A (:func:`trussmp.mission.motion.mirror_signs`). ``leaving``: the node the free gripper is
    still docked on (a robot that walked and walks again before any arm motion): the first swing then
    backs off it along its approach, as the gait does. ``land``: the approach (world, unit) of the last landing
    (a re-docking walk out and back, :mod:`trussmp.assembly.redock`; world directions: the mirror image of a
    robot standing on gripper B lands with the same one). The reason if no walk is found."""
    from ..mission.motion import mirror_signs, mirrored
    from ..motion.refine import _recursion_room, _trajectory
    from ..motion.swing import ompl_seeded
    from ..routing import plan_route
    from ..steps import build_step_graph

    who = f"robot {actor.name!r}"
    for n in nodes:
        if n in taken:
            return f"{who}: no walk to node {n} (another robot grips that ball head)"
    assert actor.base is not None
    q = np.asarray(q, float)
    signs = None
    if actor.stance == "B":
        signs = mirror_signs(actor.robot)
        if signs is None or not np.array_equal(signs[::-1] * signs, np.ones(len(signs))):
            return (f"{who}: stands on gripper B and its two ends are not alike (a walk is planned from "
                    "gripper A)")
        q = q[::-1] * signs
    tr = _blocked(truss, taken, obstacles)
    opts = RefineOptions(swing=SwingOptions(max_checks=swing_checks), margin=margin, timing="quintic")
    from ..collision import Scene

    scene = Scene(tr, actor.robot, margin)
    graph = build_step_graph(tr, *reach)
    removed: list[tuple[int, int]] = []
    cls = _refiner_from(actor.base, q, leaving is not None, None if land is None else np.asarray(land, float))
    head = [] if leaving is None else [leaving]
    gen = np.random.default_rng(seed)
    why = ""
    for _ in range(WALK_REPLANS if land is None else 1):  # a re-docking walk: the direct route or none
        g = graph.without_steps(removed)
        route = [actor.node]
        for n in nodes:
            if n == route[-1]:
                continue
            res = plan_route(g, route[-1], n, "astar")
            if not res.found:
                tail = f" ({why})" if why else ""
                return f"{who}: no route from node {route[-1]} to {n}{tail}"
            route += [int(v) for v in res.nodes[1:]]
        if len(route) < 2:
            return f"{who}: walks to node {actor.node}, where it stands"
        route = head + route
        ref = cls(scene, actor.robot, tr, route, opts, gen)
        with ompl_seeded(int(gen.integers(1, 2**31 - 1))), _recursion_room(len(route)):
            swings = ref.run()
        if swings is not None:
            traj = _trajectory(swings, actor.robot, tr, route, opts, None, scene)
            if head:  # the node it left is not a node of this walk (nor its first grip)
                traj.route, traj.grips = route[1:], traj.grips[1:]
            break
        f = ref.failure
        why = str(f)[:120] if f is not None else "no swing"
        if f is None or f.holding == f.target:
            return f"{who}: the route {' -> '.join(map(str, route))} does not refine ({why})"
        removed.append((f.holding, f.target))
    else:
        tried = WALK_REPLANS if land is None else 1
        return f"{who}: no walk through {', '.join(map(str, nodes))} refines in {tried} route(s) ({why})"
    if signs is not None:
        traj = mirrored(traj, signs)
    g_last = traj.stance[-1]
    q_end = traj.q[-1].copy()
    base = actor.robot.dock_pose(q_end, g_last, traj.base_pose[-1])
    return Arrival(actor.name, traj, "B" if g_last == "A" else "A", int(traj.route[-1]), base, q_end,
                   int(traj.stance_node[-1]))


__all__ = ["Arrival", "plan_walk", "plan_walk_from"]
