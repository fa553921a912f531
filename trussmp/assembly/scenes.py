"""Collision scenes for one arm motion of a task list: the structure as built so far, the other robots
(docked and still while this one moves) and the members they hold, as static obstacles.

The other robots' collision shapes are placed by their own kinematics at their current joints and
written as the truss format's obstacles (a capsule as a cylinder and two spheres, exactly the
shape), so the moving robot's :class:`~trussmp.collision.Scene` checks them like any obstacle,
with no allowed contact. A member a gripper is about to close on (or has just opened) can be left
out of one motion: the straight approach or retreat of that gripper, whose jaws touch it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from ..collision import Scene, Stance
from ..collision.placement import RobotPlacement
from ..motion.swing import SwingOptions, SwingResult, plan_swing
from ..motion.timing import MAX_STEP, time_parameterise
from ..obstacles import Box, Cylinder, Obstacle, Sphere
from ..truss import Truss
from .member import Member


@dataclass
class Pose:
    """A robot (or a robot holding a member: a :class:`~trussmp.assembly.HoldingRobot`) at joints ``q``."""

    name: str
    robot: Any
    stance: str
    node: int
    base: np.ndarray
    q: np.ndarray
    member: str | None = None  # name of the member it holds
    allowed: dict[str, set[int]] = field(default_factory=dict)  # nodes a gripper may touch (one it lets go of)


def shape_obstacles(pose: Pose, skip_member: bool = False, skip_cells: tuple[str, ...] = ()) -> list[Obstacle]:
    """The collision shapes of ``pose`` as static obstacles (``skip_member``: leave the held member out;
    ``skip_cells``: leave these cells out, e.g. a gripper whose jaws are on the member another robot moves)."""
    shapes = pose.robot.collision_shapes()
    P = RobotPlacement(pose.robot, shapes, True).poses(pose.q, Stance(pose.stance, pose.node, pose.base))
    out: list[Obstacle] = []
    for s, T in zip(shapes, P, strict=True):
        if (skip_member and s.name.startswith("member:")) or s.link in skip_cells:
            continue
        tag = f"{pose.name}:{s.name}"
        c, z = T[:3, 3], T[:3, 2]
        if s.kind in ("capsule", "cylinder"):
            r, h = float(s.dims[0]), float(s.dims[1])
            out.append(Cylinder(tag, c - 0.5 * h * z, c + 0.5 * h * z, r))
            if s.kind == "capsule":
                out += [Sphere(f"{tag}:end{k}", c + sg * 0.5 * h * z, r) for k, sg in enumerate((-1.0, 1.0))]
        elif s.kind == "sphere":
            out.append(Sphere(tag, c.copy(), float(s.dims[0])))
        else:
            out.append(Box(tag, c.copy(), np.asarray(s.dims, float),
                           np.degrees(pin.rpy.matrixToRpy(T[:3, :3]))))
    return out


def member_obstacle(member: Member, pose: np.ndarray, name: str) -> Obstacle:
    """A member's tube (between its connectors) at world pose ``pose`` as an obstacle."""
    h = member.body_half_length()
    c, x = pose[:3, 3], pose[:3, 0]
    return Cylinder(name, c - h * x, c + h * x, member.radius)


def with_strut(truss: Truss, a: int, b: int) -> Truss:
    """``truss`` with one more strut between nodes ``a`` and ``b`` (an installed member)."""
    struts = np.vstack([truss.struts, [[a, b]]]).astype(truss.struts.dtype)
    out = dataclasses.replace(truss, struts=struts)
    out.__post_init__()
    return out


def scene_for(truss: Truss, robot: Any, others: list[Obstacle], margin: float) -> Scene:
    t = truss.with_obstacles(tuple(others)) if others else truss
    return Scene(t, robot, margin)


@dataclass
class Motion:
    """One planned joint motion of one robot: its path, samples (times from 0) and how it was found."""

    robot: str
    kind: str  # swing | approach | retreat | stroke
    path: np.ndarray
    t: np.ndarray
    q: np.ndarray
    method: str
    checks: int = 0


def plan_motion(scene: Scene, pose: Pose, q_goal: np.ndarray, kind: str, options: SwingOptions,
                straight: bool = False, path: np.ndarray | None = None) -> tuple[Motion | None, str]:
    """A collision-free motion of ``pose``'s robot to ``q_goal`` in ``scene``; (None, reason) if none.

    ``straight``: only the straight joint segment (an approach, retreat or insertion stroke), no
    search; ``path``: that fixed joint polyline instead (from ``pose.q`` to ``q_goal``).
    """
    r = pose.robot
    checker = scene.checker(Stance(pose.stance, pose.node, pose.base, pose.allowed))
    if straight or path is not None:
        P = np.stack([pose.q, q_goal]) if path is None else np.asarray(path, float)
        ok = all(checker.is_valid(q) for q in P) and \
            all(checker.is_motion_valid(a, b, options.resolution) for a, b in zip(P[:-1], P[1:]))
        res = SwingResult(ok, P, "straight" if ok else "failed", 0.0,
                          message="" if ok else f"the fixed {kind} collides")
    else:
        res = plan_swing(checker, pose.q, q_goal, r.lower, r.upper, options)
        if res.timed_out:  # the wall-clock safety stop, not the work budget: say so, try nothing else
            raise SafetyStop(f"{kind} of {pose.name}: an OMPL attempt ran past its {options.time_limit:.0f} s "
                             "wall-clock safety limit (the plan would depend on the machine's load)")
    if not res.ok:
        ends = ""
        if not (straight or path is not None):  # say whether the ends themselves are free
            start, goal = ("free" if checker.is_valid(q) else "in collision: " + "; ".join(
                map(str, checker.report(q)[:2])) for q in (pose.q, q_goal))
            ends = f"; start {start}, goal {goal}"
        return None, (res.message or "no path") + ends
    t, q = time_parameterise(res.path, r.max_velocity * 0.99, r.max_acceleration * 0.99, 0.0, MAX_STEP, "quintic")
    return Motion(pose.name, kind, res.path, t, q, res.method, res.checks), ""


class SafetyStop(Exception):
    """A wall-clock safety limit fired: the mission ends with this reason (never a retry elsewhere)."""


__all__ = ["Motion", "Pose", "SafetyStop", "member_obstacle", "plan_motion", "scene_for", "shape_obstacles",
           "with_strut"]
