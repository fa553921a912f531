"""Grip inverse kinematics: dock the free gripper on a ball head.

A grip fixes the free docking frame's origin (the ball centre, 3 constraints) and its
z axis (the approach direction, 2 constraints); the spin about the approach is free.
The joints that only spin the free gripper about its own axis (``Robot.free_twist_joints``)
cannot help, so they keep their ``q0`` value (0 without ``q0``). On the default biped
the remaining 4 joints meet the 5 constraints only when both docking points and both
approach axes lie in one plane (upright grips always do).

Solver: damped least squares on [position error; axis error], each step clamped to
0.3 rad, started from ``q0`` and random seeds; converged solutions that differ in some
joint by more than ``distinct`` rad (angles compared modulo 2 pi) are distinct branches.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .model import Robot, _check_stance

log = logging.getLogger(__name__)

#: damped least squares gives up on a seed after this many steps without progress
STALL = 12
#: a query seeded with q0 gives up when its first this many seeds all end farther than HOPELESS_POS (m) from the
#: target: measured on lattice plans, solvable grips converge within 1e-6 m from their first seeds,
#: unsolvable ones stay 0.25 m or more away (their later seeds only cost time)
HOPELESS_SEEDS = 6
HOPELESS_POS = 0.05
#: default acceptance: 0.1 mm and 0.05 deg
TOL_POS = 1e-4
TOL_ANG = math.radians(0.05)


@dataclass(frozen=True)
class GripSolution:
    """One converged grip: joint vector, residuals (m, rad) and a branch label.

    ``branch`` lists the signs of the bending (non-twist) joints, e.g. ``"+-+"``.
    """

    q: np.ndarray
    pos_err: float
    ang_err: float
    branch: str


def _unit(v: np.ndarray) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    return a / np.linalg.norm(a)


def _base_frame(base_pose: np.ndarray | None) -> np.ndarray:
    return np.eye(4) if base_pose is None else np.asarray(base_pose, dtype=float)


def grip_residual(
    robot: Robot, q: np.ndarray, stance: str, base_pose: np.ndarray | None, target_pos: np.ndarray, approach: np.ndarray
) -> tuple[float, float]:
    """(position error m, axis error rad) of the free docking frame against a grip target."""
    T = robot.dock_pose(q, stance, base_pose)
    a = _unit(approach)
    pe = float(np.linalg.norm(T[:3, 3] - np.asarray(target_pos, dtype=float)))
    ae = float(np.arccos(np.clip(T[:3, 2] @ a, -1.0, 1.0)))
    return pe, ae


def reach_ok(
    robot: Robot,
    stance: str,
    base_pose: np.ndarray | None,
    target_pos: np.ndarray,
    approach: np.ndarray,
    margin: float = 1e-6,
) -> bool:
    """Quick necessary condition: the two grippers' first bending joints can be that far apart."""
    B = _base_frame(base_pose)
    hold, free = ("A", "B") if stance == "A" else ("B", "A")
    a = _unit(approach)
    s = B[:3, 3] + robot.dock_offset(hold) * B[:3, 2]
    w = np.asarray(target_pos, dtype=float) + robot.dock_offset(free) * a
    return bool(np.linalg.norm(w - s) <= robot.max_reach + margin)


def _wrap(d: np.ndarray) -> np.ndarray:
    return (d + np.pi) % (2.0 * np.pi) - np.pi


def _dls(
    robot: Robot,
    q: np.ndarray,
    stance: str,
    B: np.ndarray,
    p_t: np.ndarray,
    a_t: np.ndarray,
    active: np.ndarray,
    iters: int,
    max_step: float,
    lam: float,
) -> np.ndarray:
    lo, hi = robot.lower, robot.upper
    eye = np.eye(int(active.sum()))
    prev = np.inf
    stall = 0
    e = np.empty(6)
    Jt = np.empty((6, int(active.sum())))
    dq = np.zeros(len(q))
    for _ in range(iters):
        T, J = robot.dock_pose_and_jacobian(q, stance, B)
        z = T[:3, 2]
        e[:3] = p_t - T[:3, 3]
        e[3:] = a_t - z
        en = float(e @ e)
        if en < 1e-22:
            break
        if en > prev * 0.999:
            stall += 1
            if stall > STALL:
                break
        else:
            stall = 0
        prev = min(prev, en)
        Ja = J[:, active]
        Jt[:3] = Ja[:3]
        w = Ja[3:]  # d z / dt = w x z for each joint's angular velocity column
        Jt[3] = w[1] * z[2] - w[2] * z[1]
        Jt[4] = w[2] * z[0] - w[0] * z[2]
        Jt[5] = w[0] * z[1] - w[1] * z[0]
        # damping grows with the error so far steps stay tame; tiny near convergence;
        # (Jt^T Jt + l^2 I)^-1 Jt^T e equals Jt^T (Jt Jt^T + l^2 I)^-1 e, and is smaller here
        lam2 = lam * lam * min(1.0, en) + 1e-12
        dq[active] = np.linalg.solve(Jt.T @ Jt + lam2 * eye, Jt.T @ e)
        m = np.abs(dq).max()
        if m > max_step:
            dq *= max_step / m
        q = np.clip(q + dq, lo, hi)
    return q


def solve_grip_ik_detailed(
    robot: Robot,
    stance: str,
    base_pose: np.ndarray | None,
    target_pos: np.ndarray,
    approach: np.ndarray,
    q0: np.ndarray | None = None,
    rng: np.random.Generator | int | None = None,
    max_solutions: int = 4,
    tol_pos: float = TOL_POS,
    tol_ang: float = TOL_ANG,
    restarts: int = 12,
    iters: int = 150,
    max_step: float = 0.3,
    lam: float = 0.05,
    distinct: float = 0.05,
) -> list[GripSolution]:
    """Grip IK returning up to ``max_solutions`` distinct branches with residuals.

    Solutions are sorted by joint distance from ``q0`` when given, else by residual. With ``q0``
    (the first seed: the current pose, as in planning), a query without a solution after
    :data:`HOPELESS_SEEDS` seeds all ending over :data:`HOPELESS_POS` m away stops early (the
    target is out of the chain's reach along that approach).
    An empty list means no converged solution within the joint limits.
    """
    _check_stance(stance)
    B = _base_frame(base_pose)
    p_t = np.asarray(target_pos, dtype=float).reshape(3)
    a_t = _unit(np.asarray(approach, dtype=float).reshape(3))
    if not reach_ok(robot, stance, B, p_t, a_t, margin=10 * tol_pos):
        log.debug("grip target %s out of reach", p_t)
        return []
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    free = robot.free_twist_joints(stance)
    active = ~free
    spin = np.zeros(robot.nq) if q0 is None else np.asarray(q0, dtype=float).copy()
    bend = np.array([m.axis != "twist" for m in robot.spec.joints])
    seeds: list[np.ndarray] = []
    if q0 is not None:
        seeds.append(np.clip(np.asarray(q0, dtype=float), robot.lower, robot.upper))
    while len(seeds) < restarts:
        seeds.append(robot.random_q(gen))
    sols: list[GripSolution] = []
    best_pe = math.inf
    for n_seed, s in enumerate(seeds):
        if q0 is not None and not sols and n_seed >= HOPELESS_SEEDS and best_pe > HOPELESS_POS:
            log.debug("grip IK: %d seeds end %.3f m or more from target %s: giving up", n_seed, best_pe, p_t)
            break
        s = s.copy()
        s[free] = spin[free]
        q = _dls(robot, s, stance, B, p_t, a_t, active, iters, max_step, lam)
        pe, ae = grip_residual(robot, q, stance, B, p_t, a_t)
        best_pe = min(best_pe, pe)
        if pe > tol_pos or ae > tol_ang or not robot.within_limits(q):
            continue
        if any(np.abs(_wrap(q - o.q)).max() <= distinct for o in sols):
            continue
        br = "".join("+" if v >= 0 else "-" for v in q[bend])
        sols.append(GripSolution(q=q, pos_err=pe, ang_err=ae, branch=br))
        if len(sols) >= max_solutions:
            break
    if q0 is not None:
        q0a = np.asarray(q0, dtype=float)
        sols.sort(key=lambda o: float(np.abs(_wrap(o.q - q0a)).sum()))
    else:
        sols.sort(key=lambda o: o.pos_err + o.ang_err)
    log.debug("grip IK: %d solution(s) for target %s approach %s", len(sols), p_t, a_t)
    return sols


def solve_grip_ik(
    robot: Robot,
    stance: str,
    base_pose: np.ndarray | None,
    target_pos: np.ndarray,
    approach: np.ndarray,
    q0: np.ndarray | None = None,
    rng: np.random.Generator | int | None = None,
    **options: Any,
) -> list[np.ndarray]:
    """Joint vectors that dock the free gripper at ``target_pos`` along ``approach``.

    ``approach`` points from the target ball out into the robot. Up to ``max_solutions``
    (default 4) distinct branches within joint limits, each within ``tol_pos`` m and
    ``tol_ang`` rad (defaults 0.1 mm, 0.05 deg); ``[]`` if none converged. ``options``
    are those of :func:`solve_grip_ik_detailed`, which also gives residuals and branch labels.
    """
    return [s.q for s in solve_grip_ik_detailed(robot, stance, base_pose, target_pos, approach, q0, rng, **options)]
