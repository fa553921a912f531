"""Things that move on the mission's clock, and FCL checks of two of them at common times.

A :class:`Body` is a set of collision shapes with a pose per time: a robot following a
timed trajectory (its module's capsules, placed by ``Robot.shape_placements``), or a
rigid obstacle following keyframes. After its last sample a body holds its last pose
for good. Two bodies are checked at the union of their sample times, with extra
times between samples so that no joint moves more than ``resolution`` rad (and no
keyframed obstacle more than ``resolution`` m) from one checked time to the next.
A bounding sphere per chunk of samples prunes pairs that are far apart, per shape
spheres prune shape pairs, FCL decides the rest. Shapes are inflated by ``margin``
each, so two robots keep 2 x margin apart.
"""

from __future__ import annotations

from dataclasses import dataclass

import fcl
import numpy as np

FOREVER = 1e9
_CHUNK = 16
#: how far (m) a shape may move between two samples of a trajectory beyond what the samples show
_SLACK = 0.1


def inflated_geometry(kind: str, dims: tuple[float, ...], margin: float):
    """FCL geometry of a primitive grown by ``margin`` (capsule dims: radius, cylinder-part length)."""
    if kind == "capsule":
        return fcl.Capsule(dims[0] + margin, dims[1])
    if kind == "cylinder":
        return fcl.Cylinder(dims[0] + margin, dims[1] + 2 * margin)
    if kind == "sphere":
        return fcl.Sphere(dims[0] + margin)
    if kind == "box":
        return fcl.Box(dims[0] + 2 * margin, dims[1] + 2 * margin, dims[2] + 2 * margin)
    raise ValueError(f"unknown shape kind {kind!r}")


def bounding_radius(kind: str, dims: tuple[float, ...], margin: float) -> float:
    if kind == "capsule":
        return float(dims[1] / 2 + dims[0] + margin)
    if kind == "cylinder":
        return float(np.hypot(dims[1] / 2 + margin, dims[0] + margin))
    if kind == "sphere":
        return float(dims[0] + margin)
    return float(np.linalg.norm(np.asarray(dims) / 2 + margin))


def shape_poses(robot, q: np.ndarray, stance, base: np.ndarray) -> np.ndarray:
    """``robot.shape_placements`` of many samples at once: q (n, nq), stance letters (n,), base poses
    (n, 4, 4) -> (n, k, 4, 4), by the batched forward kinematics (one numpy pass per stance letter)."""
    q = np.asarray(q, float).reshape(-1, robot.nq)
    base = np.asarray(base, float).reshape(-1, 4, 4)
    st = np.array(list(stance))
    offsets = np.array([sh.offset for sh in robot.collision_shapes()])
    out = np.empty((len(q), len(offsets), 4, 4))
    for letter in ("A", "B"):
        rows = np.flatnonzero(st == letter)
        if len(rows):
            X = robot.link_placements_batch(q[rows], letter, None)
            out[rows] = base[rows][:, None] @ X @ offsets
    return out


class Body:
    """Shapes with poses over time. Subclasses give ``times``, ``poses_at(ts)`` and ``steps(ts)``."""

    name: str
    times: np.ndarray
    geoms: list
    radii: np.ndarray

    def poses_at(self, ts: np.ndarray) -> np.ndarray:  # (T, k, 4, 4)
        raise NotImplementedError

    def steps(self, ts: np.ndarray) -> np.ndarray:
        """Motion measure between consecutive times (rad or m), to subdivide checks."""
        raise NotImplementedError

    def chunks(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(t0, t1, centre (m, 3), radius) bounding the body over consecutive time windows."""
        raise NotImplementedError


class TrajectoryBody(Body):
    """A robot on a timed trajectory: ``t`` (n,), ``q`` (n, nq), stance letters, base poses.

    Between samples ``i`` and ``i + 1`` the joints move linearly in the stance of sample
    ``i + 1`` (the same world pose at sample ``i`` either way: both grippers are docked).
    ``sample_poses`` (n, k, 4, 4), if given, are the shape poses at the samples (cached).
    """

    def __init__(self, name: str, robot, t, q, stance, base, margin: float, sample_poses=None) -> None:
        self.name, self.robot = name, robot
        self.times, self.q = np.asarray(t, float), np.asarray(q, float)
        self.stance, self.base = list(stance), np.asarray(base, float)
        shapes = robot.collision_shapes()
        self.geoms = [inflated_geometry(s.kind, tuple(s.dims), margin) for s in shapes]
        self.radii = np.array([bounding_radius(s.kind, tuple(s.dims), margin) for s in shapes])
        self._sample_poses = sample_poses

    @property
    def sample_poses(self) -> np.ndarray:
        if self._sample_poses is None:
            self._sample_poses = shape_poses(self.robot, self.q, self.stance, self.base)
        return self._sample_poses

    def _locate(self, ts: np.ndarray):
        n = len(self.times)
        i = np.clip(np.searchsorted(self.times, ts, side="right") - 1, 0, n - 1)
        j = np.minimum(i + 1, n - 1)
        dt = self.times[j] - self.times[i]
        with np.errstate(invalid="ignore", divide="ignore"):
            f = np.where(dt > 0, (ts - self.times[i]) / np.where(dt > 0, dt, 1.0), 0.0)
        f = np.clip(f, 0.0, 1.0)
        return i, j, f

    def q_at(self, ts: np.ndarray) -> np.ndarray:
        i, j, f = self._locate(np.asarray(ts, float))
        return self.q[i] + f[:, None] * (self.q[j] - self.q[i])

    def poses_at(self, ts):
        ts = np.asarray(ts, float)
        i, j, f = self._locate(ts)
        out = np.where((f <= 0.0)[:, None, None, None], self.sample_poses[i], self.sample_poses[j])
        mid = np.flatnonzero((f > 0.0) & (f < 1.0))
        if len(mid):
            q = self.q[i[mid]] + f[mid, None] * (self.q[j[mid]] - self.q[i[mid]])
            out[mid] = shape_poses(self.robot, q, [self.stance[x] for x in j[mid]], self.base[j[mid]])
        return out

    def steps(self, ts):
        q = self.q_at(ts)
        return np.abs(np.diff(q, axis=0)).max(axis=1) if len(ts) > 1 else np.zeros(0)

    def chunks(self):
        P = self.sample_poses[:, :, :3, 3]  # (n, k, 3)
        n = len(self.times)
        starts = np.arange(0, max(n - 1, 1), _CHUNK)
        t0, t1, cs, rs = [], [], [], []
        rmax = float(self.radii.max())
        for a in (int(x) for x in starts):
            b = min(a + _CHUNK, n - 1)
            pts = P[a:b + 1].reshape(-1, 3)
            c = (pts.min(axis=0) + pts.max(axis=0)) / 2
            t0.append(self.times[a])
            t1.append(self.times[b])
            cs.append(c)
            rs.append(float(np.linalg.norm(pts - c, axis=1).max()) + rmax + _SLACK)
        pts = P[-1]
        c = (pts.min(axis=0) + pts.max(axis=0)) / 2
        t0.append(self.times[-1])
        t1.append(FOREVER)
        cs.append(c)
        rs.append(float(np.linalg.norm(pts - c, axis=1).max()) + rmax)
        return np.array(t0), np.array(t1), np.array(cs), np.array(rs)


class KeyframeBody(Body):
    """A rigid obstacle following keyframes (see :class:`~trussmp.mission.format.MovingObstacle`)."""

    def __init__(self, obstacle, margin: float = 0.0) -> None:
        self.name = obstacle.name
        self.ob = obstacle
        kind = {"box": "box", "sphere": "sphere", "cylinder": "cylinder"}[obstacle.shape]
        dims = tuple(obstacle.dims)
        self.geoms = [inflated_geometry(kind, dims, margin)]
        self.radii = np.array([bounding_radius(kind, dims, margin)])
        self.times = np.array([k.t for k in obstacle.keyframes], float)

    def poses_at(self, ts):
        return np.array([[self.ob.pose_at(float(t))] for t in np.asarray(ts, float)])

    def steps(self, ts):
        P = self.poses_at(ts)[:, 0]
        if len(P) < 2:
            return np.zeros(0)
        move = np.linalg.norm(np.diff(P[:, :3, 3], axis=0), axis=1)
        turn = np.abs(np.diff(P[:, :3, :3], axis=0)).max(axis=(1, 2))
        return np.maximum(move, turn * self.radii[0])

    def chunks(self):
        P = self.poses_at(self.times)[:, 0, :3, 3]
        r = float(self.radii[0])
        t0, t1, cs, rs = [0.0], [self.times[0]], [P[0]], [r]
        for a in range(len(self.times) - 1):
            c = (P[a] + P[a + 1]) / 2
            t0.append(self.times[a])
            t1.append(self.times[a + 1])
            cs.append(c)
            rs.append(float(np.linalg.norm(P[a + 1] - P[a]) / 2) + r)
        t0.append(self.times[-1])
        t1.append(FOREVER)
        cs.append(P[-1])
        rs.append(r)
        return np.array(t0), np.array(t1), np.array(cs), np.array(rs)


@dataclass(frozen=True)
class Hit:
    """Bodies ``a`` and ``b`` collide at time ``t`` (shapes ``shape_a``, ``shape_b``)."""

    t: float
    shape_a: int
    shape_b: int


def _windows(a: Body, b: Body, t0: float, t1: float) -> list[tuple[float, float]]:
    """Time windows in [t0, t1] where the chunk spheres of ``a`` and ``b`` meet (merged)."""
    A, B = a.chunks(), b.chunks()
    lo = np.maximum(A[0][:, None], B[0][None, :])
    hi = np.minimum(A[1][:, None], B[1][None, :])
    lo, hi = np.maximum(lo, t0), np.minimum(hi, t1)
    d = np.linalg.norm(A[2][:, None, :] - B[2][None, :, :], axis=2)
    ok = (hi >= lo) & (d <= A[3][:, None] + B[3][None, :])
    ia, ib = np.nonzero(ok)
    out: list[tuple[float, float]] = []
    for x, y in sorted(zip(lo[ia, ib].tolist(), hi[ia, ib].tolist())):
        if out and x <= out[-1][1] + 1e-9:
            out[-1] = (out[-1][0], max(out[-1][1], y))
        else:
            out.append((x, y))
    return out


def _grid(a: Body, b: Body, w0: float, w1: float, resolution: float) -> np.ndarray:
    base = np.concatenate([[w0, w1], a.times[(a.times > w0) & (a.times < w1)],
                           b.times[(b.times > w0) & (b.times < w1)]])
    ts = np.unique(base)
    if len(ts) < 2:
        return ts
    step = np.maximum(a.steps(ts), b.steps(ts))
    m = np.maximum(1, np.ceil(step / resolution)).astype(int)
    if np.all(m == 1):
        return ts
    parts = [ts[:1]]
    for k in range(len(ts) - 1):
        parts.append(ts[k] + (ts[k + 1] - ts[k]) * np.arange(1, m[k] + 1) / m[k])
    return np.concatenate(parts)


def collisions(a: Body, b: Body, t0: float = 0.0, t1: float = FOREVER, resolution: float = 0.01,
               first: bool = True, max_points: int = 200_000) -> list[Hit]:
    """Times in [t0, t1] at which ``a`` and ``b`` collide (the first only, or all checked times)."""
    hits: list[Hit] = []
    oa = [fcl.CollisionObject(g, fcl.Transform()) for g in a.geoms]
    ob = [fcl.CollisionObject(g, fcl.Transform()) for g in b.geoms]
    req, res = fcl.CollisionRequest(), fcl.CollisionResult()
    for w0, w1 in _windows(a, b, t0, t1):
        ts = _grid(a, b, w0, w1, resolution)
        if len(ts) > max_points:
            ts = ts[:max_points]
        PA, PB = a.poses_at(ts), b.poses_at(ts)
        d = np.linalg.norm(PA[:, :, None, :3, 3] - PB[:, None, :, :3, 3], axis=3)
        near = d <= a.radii[None, :, None] + b.radii[None, None, :]
        for r in np.flatnonzero(near.any(axis=(1, 2))):
            for i, j in zip(*np.nonzero(near[r])):
                Ta, Tb = PA[r, i], PB[r, j]
                oa[i].setTransform(fcl.Transform(Ta[:3, :3], Ta[:3, 3]))
                ob[j].setTransform(fcl.Transform(Tb[:3, :3], Tb[:3, 3]))
                if fcl.collide(oa[i], ob[j], req, res):
                    hits.append(Hit(float(ts[r]), int(i), int(j)))
                    if first:
                        return hits
                    break
            else:
                continue
    return hits
