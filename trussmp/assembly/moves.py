"""Route moves before the arm tasks: each robot's leading ``move`` tasks, planned one robot at a time.

A robot whose list starts with ``move`` tasks walks the route through those nodes (A* legs over the
step graph, refined into swings by :func:`trussmp.motion.refine.refine_route`; a single move is
planned by :func:`trussmp.plan_motion`, lazy replanning included) before any arm task runs. Robots
move one at a time (canonical order), empty-handed; the others are docked and still: their bodies
are static obstacles and the ball heads they grip are blocked (a robot still to walk waits in the
pose its own walk starts from, which the planner checks when it walks). A robot that arrives is docked on
two ball heads; it stands on the node it moved to with the gripper that landed there, and its first
arm motion lets go of the other (which that gripper may touch as it leaves).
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


__all__ = ["Arrival", "plan_walk"]
