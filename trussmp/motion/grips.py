"""Grips: a node, an approach direction, and the docking pose they define.

For the default 5-DOF chain the three pitch axes are parallel and the two twist
joints spin the grippers about their approach axes, so the landing approach must
lie in the plane spanned by the holding approach and the step vector. Candidates
for the next grip are therefore rotations of the holding approach within that
plane, ordered by how far they tilt, and filtered against the node's struts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry import rot_z_to
from ..truss import Truss

#: tilts (deg) tried for a landing approach, in order of preference
DEFAULT_TILTS = (0.0, 15.0, -15.0, 30.0, -30.0, 45.0, -45.0)
#: an approach closer than this to one of the node's struts is rejected (deg)
MIN_STRUT_ANGLE = 20.0


@dataclass(frozen=True)
class Grip:
    """A gripper docked on ``node`` with its docking frame's z along ``approach``."""

    node: int
    gripper: str
    approach: tuple[float, float, float]
    pose: np.ndarray  # 4x4 world pose of the docking frame

    def to_dict(self, t: float | None = None) -> dict:
        d = {"node": self.node, "gripper": self.gripper, "approach": [float(v) for v in self.approach]}
        if t is not None:
            d["t"] = float(t)
        return d


def grip_pose(truss: Truss, node: int, approach: np.ndarray) -> np.ndarray:
    """A docking pose at ``node`` with z along ``approach`` (rotation about z arbitrary)."""
    T = np.eye(4)
    T[:3, :3] = rot_z_to(np.asarray(approach, dtype=float))
    T[:3, 3] = truss.xyz[truss.index(node)]
    return T


def strut_directions(truss: Truss, node: int) -> np.ndarray:
    """Unit vectors from ``node`` along each strut incident to it."""
    i = truss.index(node)
    idx = truss.strut_indices
    other = np.concatenate([idx[idx[:, 0] == i, 1], idx[idx[:, 1] == i, 0]])
    d = truss.xyz[other] - truss.xyz[i]
    return d / np.linalg.norm(d, axis=1, keepdims=True) if len(d) else np.zeros((0, 3))


def clears_struts(truss: Truss, node: int, approach: np.ndarray, min_angle_deg: float = MIN_STRUT_ANGLE) -> bool:
    d = strut_directions(truss, node)
    if len(d) == 0:
        return True
    return bool(np.all(d @ np.asarray(approach, float) < math.cos(math.radians(min_angle_deg))))


def rotate_in_plane(a: np.ndarray, step: np.ndarray, angle_deg: float) -> np.ndarray:
    """Rotate ``a`` by ``angle_deg`` toward ``step`` within the plane of the two (about their normal)."""
    a = np.asarray(a, float) / np.linalg.norm(a)
    n = np.cross(a, step)
    if np.linalg.norm(n) < 1e-9:  # step along the approach: any plane; pick one
        n = np.cross(a, [1.0, 0, 0]) if abs(a[0]) < 0.9 else np.cross(a, [0, 1.0, 0])
    n /= np.linalg.norm(n)
    th = math.radians(angle_deg)
    # Rodrigues with axis n: positive angles turn a toward step
    return a * math.cos(th) + np.cross(n, a) * math.sin(th) + n * (n @ a) * (1 - math.cos(th))


def landing_candidates(truss: Truss, holding_approach: np.ndarray, holding_node: int, target_node: int,
                       tilts: tuple[float, ...] = DEFAULT_TILTS) -> list[np.ndarray]:
    """Approach directions for docking on ``target_node``, coplanar with the holding approach and the step."""
    p_h = truss.xyz[truss.index(holding_node)]
    p_t = truss.xyz[truss.index(target_node)]
    step = p_t - p_h
    out: list[np.ndarray] = []
    for tilt in tilts:
        a = rotate_in_plane(holding_approach, step, tilt)
        if clears_struts(truss, target_node, a) and not any(np.allclose(a, b, atol=1e-9) for b in out):
            out.append(a)
    return out


def start_candidates(truss: Truss, node: int) -> list[np.ndarray]:
    """Approach directions for the first grip: up, down, then the horizontal axes."""
    cands = [np.array(v, float) for v in ((0, 0, 1), (0, 0, -1), (1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0))]
    return [a for a in cands if clears_struts(truss, node, a)]
