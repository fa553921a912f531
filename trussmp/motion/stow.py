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



def first_free_stow(robot: Robot, is_valid: Callable[[np.ndarray], bool]) -> np.ndarray | None:
    """The first of :func:`stow_candidates` that ``is_valid`` accepts, or None."""
    return next((q for q in stow_candidates(robot) if is_valid(q)), None)
