"""Folded start poses of the free gripper, derived from the robot's chain."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..robot import Robot


def stow_candidates(robot: Robot) -> list[np.ndarray]:
    """Folded poses tried for the free gripper at the start, derived from the chain.

    The knee is the middle bending (non-twist) joint: straight; knee folded +-90 deg;
    knee +-90 with the outer bending joints +-45; the first twist at 90 deg with the
    knee +-90; then each other joint alone at +-90 deg, nearest the knee first. Poses are
    clipped to the joint limits and duplicates dropped. On the 5-DOF biped the first seven
    are (0,0,0,0,0), (0,0,+-90,0,0), (0,+-45,+-90,+-45,0) and (90,0,+-90,0,0).
    """
    d = math.radians
    axes = [j.axis for j in robot.spec.joints]
    bend = [i for i, a in enumerate(axes) if a != "twist"]
    twist = [i for i, a in enumerate(axes) if a == "twist"]
    out = [np.zeros(robot.nq)]
    if not bend:
        return out
    knee = bend[len(bend) // 2]

    def pose(values: dict[int, float]) -> np.ndarray:
        q = np.zeros(robot.nq)
        for i, v in values.items():
            q[i] = v
        return q

    for s in (1, -1):
        out.append(pose({knee: s * d(90)}))
    if len(bend) >= 3:
        for s in (1, -1):
            out.append(pose({bend[0]: s * d(45), knee: s * d(90), bend[-1]: s * d(45)}))
    if twist:
        for s in (1, -1):
            out.append(pose({twist[0]: d(90), knee: s * d(90)}))
    # then every other joint folded alone, nearest the knee first
    for j in sorted(range(robot.nq), key=lambda j: (abs(j - knee), j)):
        if j != knee:
            out += [pose({j: d(90)}), pose({j: -d(90)})]
    unique: list[np.ndarray] = []
    for q in (np.clip(q, robot.lower, robot.upper) for q in out):
        if not any(np.array_equal(q, u) for u in unique):
            unique.append(q)
    return unique


#: random joint vectors drawn for the free gripper's start pose when no folded pose is free
START_SAMPLES = 96
#: sampled start poses returned (nearest the first target first)
START_KEEP = 3


def start_poses(robot: Robot, is_valid: Callable[[np.ndarray], bool], stance: str, base: np.ndarray,
                target: np.ndarray | None, seed: int, samples: int = START_SAMPLES,
                keep: int = START_KEEP) -> list[np.ndarray]:
    """Collision-free start poses of the free gripper, holding with ``stance`` at ``base``.

    The first free folded pose of :func:`stow_candidates` when there is one (one pose:
    the seed's trusses start folded). Otherwise, between dense struts (an interior node
    of an octet lattice has 12), ``samples`` joint vectors drawn uniformly within the
    joint limits from ``seed``: the free ones, those whose free gripper is nearest
    ``target`` (the first node to dock on) first, at most ``keep``. Empty: no free pose
    was found. Deterministic for a given ``seed``.
    """
    for q in stow_candidates(robot):
        if is_valid(q):
            return [q]
    rng = np.random.default_rng(seed)
    found = [q for q in (robot.random_q(rng) for _ in range(samples)) if is_valid(q)]
    if target is not None:
        p = np.asarray(target, dtype=float)
        dist = [float(np.linalg.norm(robot.dock_pose(q, stance, base)[:3, 3] - p)) for q in found]
        found = [found[i] for i in np.argsort(dist, kind="stable")]
    return found[:keep]
