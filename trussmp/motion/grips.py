"""Grips: a node, an approach direction, and the docking pose they define.

Approach candidates come from a node's *free cone*: the directions at least
``min_angle`` from every strut at that node whose first ``ray_length`` metres stay
out of every obstacle. The cone is sampled on a Fibonacci sphere plus the bisectors
of pairs and triples of the node's struts (the middle of each gap between them), and every
direction is scored by its clearance (smallest angle to a strut).

Some chains can only dock along approaches in one plane: on the default 5-DOF biped
the three pitch axes are parallel and the two twist joints spin the grippers about
their approach axes, so the landing approach must lie in the plane spanned by the
holding approach and the step (:func:`approaches_plane_bound` tells such robots
apart). For them the landing candidates are rotations of the holding approach within
that plane: first the preferred tilts (:data:`DEFAULT_TILTS`, as on the seed's truss),
then the rest of the in-plane circle ranked by tilt and clearance. For other robots the
candidates are the whole free cone, ranked the same way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..geometry import rot_z_to
from ..truss import Truss

if TYPE_CHECKING:
    from ..robot import Robot

#: tilts (deg) tried first for a landing approach, in order of preference
DEFAULT_TILTS = (0.0, 15.0, -15.0, 30.0, -30.0, 45.0, -45.0)
#: an approach closer than this to one of the node's struts is rejected (deg)
MIN_STRUT_ANGLE = 20.0
#: points of the Fibonacci sphere sampling a node's free cone
SPHERE_SAMPLES = 256
#: an approach whose first metres (the gripper and its first cell) enter an obstacle is rejected (m)
RAY_LENGTH = 0.4
#: at most this many approach candidates are returned per grip (each costs an IK solve)
MAX_CANDIDATES = 12
#: candidates closer than this to one already chosen are dropped (deg)
MIN_SEPARATION = 10.0
#: landing approaches more than this from the next step's direction are tried last (deg)
AWAY_ANGLE = 140.0
#: ranking: a candidate's score is its angle to the holding approach minus this times its clearance (deg)
CLEARANCE_WEIGHT = 1.0
#: width (deg) of the bands in which candidates near a preferred approach go first
PREFER_BAND = 30.0
#: in-plane sampling step for plane-bound robots (deg)
PLANE_STEP = 5.0

_AXES = tuple(np.array(v, float) for v in ((0, 0, 1), (0, 0, -1), (1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0)))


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


def strut_clearance(truss: Truss, node: int, directions: np.ndarray) -> np.ndarray:
    """Smallest angle (deg) from each direction to the node's struts (180 with no struts)."""
    dirs = np.atleast_2d(np.asarray(directions, float))
    d = strut_directions(truss, node)
    if len(d) == 0:
        return np.full(len(dirs), 180.0)
    return np.degrees(np.arccos(np.clip(dirs @ d.T, -1.0, 1.0))).min(axis=1)


def clears_struts(truss: Truss, node: int, approach: np.ndarray, min_angle_deg: float = MIN_STRUT_ANGLE) -> bool:
    d = strut_directions(truss, node)
    if len(d) == 0:
        return True
    return bool(np.all(d @ np.asarray(approach, float) < math.cos(math.radians(min_angle_deg))))


def clears_obstacles(truss: Truss, node: int, directions: np.ndarray, ray_length: float = RAY_LENGTH) -> np.ndarray:
    """Mask: the segment from the ball's surface out to ``ray_length`` along each direction misses every obstacle."""
    dirs = np.atleast_2d(np.asarray(directions, float))
    ok = np.ones(len(dirs), dtype=bool)
    if not truss.obstacles or ray_length <= 0:
        return ok
    p = truss.xyz[truss.index(node)]
    ts = np.linspace(truss.node_radius, ray_length, max(2, int(ray_length / 0.02) + 1))
    pts = p[None, None, :] + ts[None, :, None] * dirs[:, None, :]  # (k, s, 3)
    flat = pts.reshape(-1, 3)
    hit = np.zeros(len(flat), dtype=bool)
    for ob in truss.obstacles:
        hit |= np.asarray(ob.contains(flat), dtype=bool)
    return ok & ~hit.reshape(len(dirs), len(ts)).any(axis=1)


def fibonacci_sphere(n: int = SPHERE_SAMPLES) -> np.ndarray:
    """``n`` nearly uniform unit vectors (golden-angle spiral)."""
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    r = np.sqrt(np.clip(1.0 - z * z, 0.0, None))
    phi = math.pi * (3.0 - math.sqrt(5.0)) * k
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def strut_bisectors(truss: Truss, node: int, max_triples: int = 16) -> np.ndarray:
    """Unit bisectors of every pair of the node's struts, of every triple (up to ``max_triples`` struts:
    the middle of a gap framed by three), and the direction opposite their mean."""
    d = strut_directions(truss, node)
    n = len(d)
    sums = [np.zeros((0, 3))]
    if n >= 2:
        i, j = np.triu_indices(n, 1)
        if n <= max_triples:  # each pair, then the triples that extend it
            groups = [g for a, b in zip(i.tolist(), j.tolist()) for g in ((a, b, -1),
                      *((a, b, c) for c in range(b + 1, n)))]
            g = np.array(groups)
            sums.append(d[g[:, 0]] + d[g[:, 1]] + np.where(g[:, 2:] >= 0, d[g[:, 2]], 0.0))
        else:
            sums.append(d[i] + d[j])
    if n:
        sums.append(-d.sum(axis=0, keepdims=True))
    s = np.vstack(sums)
    norm = np.linalg.norm(s, axis=1)
    keep = norm > 1e-6
    return s[keep] / norm[keep, None]


def free_directions(truss: Truss, node: int, min_angle_deg: float = MIN_STRUT_ANGLE,
                    samples: int = SPHERE_SAMPLES, ray_length: float = RAY_LENGTH) -> tuple[np.ndarray, np.ndarray]:
    """The node's free cone, sampled: (directions (k, 3), clearance deg (k,)), best clearance first.

    Samples are the six axis directions, the strut bisectors and a Fibonacci sphere;
    kept are those at least ``min_angle_deg`` from every strut whose first ``ray_length``
    metres miss every obstacle. An empty result means the ball head is boxed in.
    """
    cand = np.vstack([np.array(_AXES), strut_bisectors(truss, node), fibonacci_sphere(samples)])
    clr = strut_clearance(truss, node, cand)
    keep = (clr >= min_angle_deg) & clears_obstacles(truss, node, cand, ray_length)
    cand, clr = cand[keep], clr[keep]
    order = np.argsort(-clr, kind="stable")
    return cand[order], clr[order]


def approaches_plane_bound(robot: Robot) -> bool:
    """True if the chain can only dock with both approaches in one plane with the step.

    That is the case when, besides the twists that spin either gripper about its own
    approach, every joint turns about the same kind of bending axis (all pitch or all
    yaw, hence parallel): the chain then moves in one plane, as the default 5-DOF biped.
    """
    axes = [j.axis for j in robot.spec.joints]
    inner = np.nonzero(~(robot.free_twist_joints("A") | robot.free_twist_joints("B")))[0]
    kinds = {axes[i] for i in inner}
    return len(kinds) <= 1 and "twist" not in kinds


def _angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.degrees(np.arccos(np.clip(np.atleast_2d(a) @ np.asarray(b, float), -1.0, 1.0)))


def _pick(dirs: np.ndarray, first: list[np.ndarray], limit: int, separation: float) -> list[np.ndarray]:
    """``first`` (deduplicated), then ``dirs`` in order, each at least ``separation`` from those chosen."""
    out: list[np.ndarray] = []
    cos_sep = math.cos(math.radians(separation))
    for a in first:
        if len(out) < limit and not any(np.allclose(a, b, atol=1e-9) for b in out):
            out.append(a)
    for a in dirs:
        if len(out) >= limit:
            break
        if all(float(a @ b) < cos_sep for b in out):
            out.append(a)
    return out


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
                       tilts: tuple[float, ...] = DEFAULT_TILTS, plane_bound: bool = True,
                       min_angle_deg: float = MIN_STRUT_ANGLE, limit: int = MAX_CANDIDATES,
                       next_node: int | None = None, prefer: np.ndarray | None = None,
                       first: np.ndarray | None = None) -> list[np.ndarray]:
    """Approach directions for docking on ``target_node``, at most ``limit``, in order of preference.

    Plane-bound robots: rotations of the holding approach in the plane of it and the
    step, first by ``tilts`` (in that order), then every ``PLANE_STEP`` deg of the circle
    in the free cone ranked by tilt minus clearance. Other robots: the free cone ranked
    by angle to the holding approach minus clearance. When the step runs along the
    holding approach, any plane through it will do, so plane-bound robots get the free
    cone too. With ``next_node`` given, approaches pointing more than
    :data:`AWAY_ANGLE` deg away from the next step (the robot would stand on the far
    side of the ball from it) go last. With ``prefer`` (e.g. a holding approach known to let
    the robot make the next step), candidates are ordered by their angle to it in bands of
    :data:`PREFER_BAND` deg, the order above kept within a band. With ``first`` (an approach planned
    ahead, :mod:`trussmp.motion.lookahead`), the candidate within 1 deg of it goes first.
    Every candidate is at least ``min_angle_deg`` from each strut at the target and clear of obstacles.
    """
    p_h = truss.xyz[truss.index(holding_node)]
    p_t = truss.xyz[truss.index(target_node)]
    step = p_t - p_h
    h = np.asarray(holding_approach, float) / np.linalg.norm(holding_approach)

    def ok(dirs: np.ndarray) -> np.ndarray:
        return ((strut_clearance(truss, target_node, dirs) >= min_angle_deg)
                & clears_obstacles(truss, target_node, dirs))

    def demote(cands: list[np.ndarray]) -> list[np.ndarray]:
        if prefer is not None and cands:  # nearest the preferred approach first, in 30 deg bands
            pa = np.asarray(prefer, float) / np.linalg.norm(prefer)
            band = np.floor(_angle_deg(np.array(cands), pa).ravel() / PREFER_BAND)
            cands = [cands[i] for i in np.argsort(band, kind="stable")]
        if next_node is None:
            return cands
        nxt = truss.xyz[truss.index(next_node)] - p_t
        nxt = nxt / np.linalg.norm(nxt)
        lim = math.cos(math.radians(AWAY_ANGLE))
        return [a for a in cands if a @ nxt >= lim] + [a for a in cands if a @ nxt < lim]

    def put_first(cands: list[np.ndarray]) -> list[np.ndarray]:
        return cands if first is None else hinted_first(cands, first)

    degenerate = np.linalg.norm(np.cross(h, step)) < 1e-6 * np.linalg.norm(step)
    if plane_bound and not degenerate:
        preferred = [rotate_in_plane(h, step, t) for t in tilts]
        pref = np.array(preferred).reshape(-1, 3)
        first_tilts = [a for a, good in zip(preferred, ok(pref) if len(pref) else []) if good]
        angles = np.arange(-180.0 + PLANE_STEP, 180.0 + 1e-9, PLANE_STEP)
        ring = np.array([rotate_in_plane(h, step, t) for t in angles])
        good = ok(ring)
        ring, angles = ring[good], angles[good]
        clr = strut_clearance(truss, target_node, ring) if len(ring) else np.zeros(0)
        score = np.abs(angles) - CLEARANCE_WEIGHT * clr
        rest = ring[np.argsort(score, kind="stable")]
        return put_first(demote(_pick(rest, first_tilts, limit, MIN_SEPARATION)))
    dirs, clr = free_directions(truss, target_node, min_angle_deg)
    if len(dirs) == 0:
        return []
    score = _angle_deg(dirs, h).ravel() - CLEARANCE_WEIGHT * clr
    return put_first(demote(_pick(dirs[np.argsort(score, kind="stable")], [], limit, MIN_SEPARATION)))


def hinted_first(cands: list[np.ndarray], hint: np.ndarray | None, tol_deg: float = 1.0) -> list[np.ndarray]:
    """``cands`` with the one within ``tol_deg`` of ``hint`` moved to the front (unchanged if none is)."""
    if hint is None or not cands:
        return cands
    h = np.asarray(hint, float) / np.linalg.norm(hint)
    ang = _angle_deg(np.array(cands), h).ravel()
    i = int(np.argmin(ang))
    return cands if ang[i] > tol_deg else [cands[i], *cands[:i], *cands[i + 1:]]


def start_candidates(truss: Truss, node: int, min_angle_deg: float = MIN_STRUT_ANGLE,
                     limit: int = MAX_CANDIDATES // 2) -> list[np.ndarray]:
    """Approach directions for the first grip: up, down, the horizontal axes, then the free cone by clearance."""
    axes = np.array(_AXES)
    good = (strut_clearance(truss, node, axes) >= min_angle_deg) & clears_obstacles(truss, node, axes)
    first = [a for a, g in zip(_AXES, good) if g]
    dirs, _ = free_directions(truss, node, min_angle_deg)
    return _pick(dirs, first, max(limit, len(first)), MIN_SEPARATION)
