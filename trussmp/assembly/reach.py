"""Where a robot's free gripper can hold a member: least-squares pose solves on the robot's own kinematics.

A robot stands on a ball head with its holding gripper; while it has not moved, the
orientation of that gripper's docking frame on the ball (the *base* orientation) is still a
choice, after that it is fixed. :func:`solve_pose` finds joint angles (and, when free, the base
orientation as a rotation vector) that bring a residual of the free docking frame to zero
(scipy's bounded least squares, joint limits as bounds, deterministic starts from a seeded
generator). The residuals used by the task executor:

* :func:`on_axis`: the docking point on a member's axis at ``s`` from end 0, the approach
  normal to the axis (a grasp whose roll and spin are still free: 4 equations);
* :func:`held_at`: a fixed grasp on a member whose axis must lie on a given line
  (position of the grasp point and the member axis direction: 5 equations; the member's
  roll about its own axis is free, a tube and its two socket connectors are round).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

#: a pose solve has converged when every residual is below this (m, or rad for directions)
SOLVE_TOL = 1e-5

Residual = Callable[[np.ndarray, np.ndarray], np.ndarray]  # (base 4x4, q) -> residual vector


@dataclass(frozen=True)
class Solved:
    base: np.ndarray  # 4x4 world pose of the holding gripper's docking frame
    q: np.ndarray
    error: float  # largest residual


def base_pose(node_xyz: np.ndarray, rotvec: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    T[:3, 3] = node_xyz
    return T


def solve_pose(robot, stance: str, node_xyz: np.ndarray, base: np.ndarray | None, residual: Residual,
               rng: np.random.Generator, starts: int = 8, q0: np.ndarray | None = None,
               max_solutions: int = 4, distinct: float = 0.05, tol: float = SOLVE_TOL) -> list[Solved]:
    """Solutions of ``residual(base, q) = 0``; ``base`` None: the base orientation is solved for too.

    ``starts`` least-squares runs (the first from ``q0`` when given, the rest from uniform random
    joints and, for a free base, random orientations drawn from ``rng``); solutions within
    ``distinct`` rad of one found before are dropped. Sorted by residual, then joint distance to ``q0``.
    """
    lo, hi = np.asarray(robot.lower, float), np.asarray(robot.upper, float)
    nq = len(lo)
    free = base is None
    out: list[Solved] = []

    def split(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if free:
            return base_pose(node_xyz, x[nq:]), x[:nq]
        assert base is not None
        return base, x

    def fun(x: np.ndarray) -> np.ndarray:
        B, q = split(x)
        return np.asarray(residual(B, q), float)

    blo = np.concatenate([lo, -np.full(3, np.inf)]) if free else lo
    bhi = np.concatenate([hi, np.full(3, np.inf)]) if free else hi
    for k in range(starts):
        qs = np.clip(np.asarray(q0, float), lo, hi) if (k == 0 and q0 is not None) else rng.uniform(lo, hi)
        x0 = np.concatenate([qs, Rotation.random(random_state=int(rng.integers(2**31))).as_rotvec()]) if free else qs
        x0 = np.clip(x0, blo + 1e-9, bhi - 1e-9)
        try:
            r = least_squares(fun, x0, bounds=(blo, bhi), xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=200)
        except ValueError:
            continue
        err = float(np.abs(r.fun).max())
        if err > tol:
            continue
        B, q = split(r.x)
        if any(np.abs(q - s.q).max() <= distinct and (not free or np.allclose(B, s.base, atol=1e-3)) for s in out):
            continue
        out.append(Solved(B.copy(), q.copy(), err))
        if len(out) >= max_solutions:
            break
    ref = np.zeros(nq) if q0 is None else np.asarray(q0, float)
    out.sort(key=lambda s: (round(s.error, 9), float(np.abs(s.q - ref).sum())))
    return out


def dock(robot, stance: str, base: np.ndarray, q: np.ndarray) -> np.ndarray:
    """World pose of the free gripper's docking frame."""
    return robot.dock_pose(q, stance, base)


def on_axis(robot, stance: str, point: np.ndarray, axis: np.ndarray) -> Residual:
    """Docking point at ``point`` (on a member axis of direction ``axis``), approach normal to the axis."""
    p, u = np.asarray(point, float), np.asarray(axis, float) / np.linalg.norm(axis)

    def f(B: np.ndarray, q: np.ndarray) -> np.ndarray:
        D = robot.dock_pose(q, stance, B)
        return np.concatenate([D[:3, 3] - p, [float(D[:3, 2] @ u)]])

    return f


def held_at(robot, stance: str, point: np.ndarray, axis: np.ndarray, axis_in_dock: np.ndarray,
            extra: Residual | None = None) -> Residual:
    """Docking point at ``point`` and the dock-frame vector ``axis_in_dock`` (the held member's axis)
    along world ``axis``; ``extra`` adds more equations."""
    p, u = np.asarray(point, float), np.asarray(axis, float) / np.linalg.norm(axis)
    a = np.asarray(axis_in_dock, float)

    def f(B: np.ndarray, q: np.ndarray) -> np.ndarray:
        D = robot.dock_pose(q, stance, B)
        r = [D[:3, 3] - p, np.cross(D[:3, :3] @ a, u)]
        if extra is not None:
            r.append(extra(B, q))
        return np.concatenate(r)

    return f


def backed_off(robot, stance: str, base: np.ndarray, q: np.ndarray, distance: float,
               axis: np.ndarray | None = None, steps: int = 20) -> np.ndarray | None:
    """Joints that move the free docking frame ``distance`` m off a member (the retreat before a swing,
    the approach after one) by resolved-rate steps of the least-squares joint rate.

    First along the approach with the orientation held (straight for a chain of five or more joints).
    A chain that cannot (fewer joints) moves its docking point in the first direction normal to the
    member ``axis`` (approach first, then 30 deg steps about the axis) in which it gets at least half
    the distance away: an open gripper is modelled by its state only, so it may leave its member in
    any direction normal to the member. None if no direction works within the joint limits.
    """
    D0 = robot.dock_pose(q, stance, base)
    z = D0[:3, 2]
    dirs: list[tuple[np.ndarray, slice]] = [(z, slice(0, 6))]
    if axis is not None:
        u = np.asarray(axis, float) / np.linalg.norm(axis)
        v = np.cross(u, z)
        dirs += [(np.cos(a) * z + np.sin(a) * v, slice(0, 3)) for a in np.radians(
            [0, 30, -30, 60, -60, 90, -90, 120, -120, 150, -150, 180])]
    for d, rows in dirs:
        qq = np.asarray(q, float).copy()
        for _ in range(steps):
            _, J = robot.dock_pose_and_jacobian(qq, stance, base)
            twist = np.concatenate([d * (distance / steps), np.zeros(3)])
            qq = qq + np.linalg.lstsq(J[rows], twist[rows], rcond=1e-6)[0]
        moved = float((robot.dock_pose(qq, stance, base)[:3, 3] - D0[:3, 3]) @ d)
        if robot.within_limits(qq) and moved >= 0.5 * distance:
            return qq
    return None


__all__ = ["SOLVE_TOL", "Solved", "backed_off", "base_pose", "dock", "held_at", "on_axis", "solve_pose"]
