"""Smoothing of collision-checked joint polylines by corner blends, re-validated densely.

A polyline W_0..W_m is replaced by straight pieces joined at each interior corner W_i
by a quadratic Bezier blend from W_i - r_i u_in to W_i + r_i u_out (u the unit segment
directions): the blend is tangent to both segments, so the path is C1 and needs no stop
at W_i. A blend stays inside the triangle of its three control points, i.e. within r_i
of the corner. The blended path is sampled densely and interpolated by a C2 cubic
spline (the path a time parameterisation follows); that spline is re-validated at
``resolution`` (max joint step, rad) against the stance's checker and the joint limits.
Where it collides, the nearest corner's blend is shrunk (radius halved, ``levels``
times) and finally dropped: the path is split there and the robot rests at W_i
(the polyline itself was validated by the planner). Everything is deterministic.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from scipy.interpolate import CubicSpline

#: blend radius as a fraction of half the shorter adjacent segment, tried in order; then rest
BLEND_LEVELS = (1.0, 0.5, 0.25, 0.125)
#: corners turning by more than this (deg) are not blended (the blend would reverse in place)
MAX_TURN_DEG = 175.0


@dataclass
class SmoothPiece:
    """One rest-to-rest piece: a C2 cubic spline q(s), s in [0, length], through ``knots``."""

    s: np.ndarray
    knots: np.ndarray
    spline: CubicSpline
    #: the polyline waypoints this piece smooths (its first and last are rests)
    corners: np.ndarray

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def dense(self, resolution: float) -> np.ndarray:
        """Points of the spline no more than ``resolution`` apart in any joint (both ends included)."""
        n = max(1, math.ceil(_max_joint_step_bound(self) / resolution))
        while True:
            q = self.spline(np.linspace(0.0, self.length, n + 1))
            q[0], q[-1] = self.knots[0], self.knots[-1]
            step = float(np.abs(np.diff(q, axis=0)).max()) if n else 0.0
            if step <= resolution:
                return q
            n = math.ceil(n * step / resolution) + 1


@dataclass
class SmoothResult:
    """The pieces of a smoothed polyline and how often a blend had to give way."""

    pieces: list[SmoothPiece]
    #: times a blend was shrunk because the spline collided or left the joint limits
    shrunk: int = 0
    #: corners where no blend was valid, so the robot rests there
    rests: list[int] = field(default_factory=list)


def _max_joint_step_bound(piece: SmoothPiece) -> float:
    # the knots are at most ds apart along the path; a first guess of the joint travel
    return float(np.abs(np.diff(piece.knots, axis=0)).sum(axis=0).max())


def _dedupe(points: np.ndarray, tol: float = 1e-12) -> np.ndarray:
    keep = [0]
    for i in range(1, len(points)):
        if np.abs(points[i] - points[keep[-1]]).max() > tol:
            keep.append(i)
    return points[keep]


def blended_points(poly: np.ndarray, radii: np.ndarray, ds: float) -> tuple[np.ndarray, np.ndarray, list[tuple]]:
    """Dense samples (s, q) of ``poly`` with corner i (1..m-1) blended at radius ``radii[i]``.

    s is a path parameter equal to arc length on the straight parts; on a blend of radius r
    it runs over 2 r (the Bezier's control-leg length), which keeps ds/dq continuous at the
    joins. Returns (s, q, spans) with spans[i] = (corner index, s_from, s_to) of each blend.
    """
    m = len(poly) - 1
    seg = np.diff(poly, axis=0)
    L = np.linalg.norm(seg, axis=1)
    u = seg / L[:, None]
    ss: list[np.ndarray] = []
    qs: list[np.ndarray] = []
    spans: list[tuple] = []
    s0 = 0.0
    for i in range(m):
        r_in = radii[i] if i > 0 else 0.0
        r_out = radii[i + 1] if i + 1 < m else 0.0
        a = poly[i] + r_in * u[i]
        b = poly[i + 1] - r_out * u[i]
        lin = max(0.0, L[i] - r_in - r_out)
        n = max(1, math.ceil(lin / ds))
        d = np.linspace(0.0, 1.0, n + 1)
        if not qs:
            ss.append(s0 + d * lin)
            qs.append(a + d[:, None] * (b - a))
        elif lin > 1e-12:  # two blends may meet with no straight part between them
            ss.append(s0 + d[1:] * lin)
            qs.append(a + d[1:, None] * (b - a))
        s0 += lin
        if r_out > 0:
            w = poly[i + 1]
            c = w + r_out * u[i + 1]
            n = max(2, math.ceil(2 * r_out / ds))
            tau = np.linspace(0.0, 1.0, n + 1)[1:]
            bez = ((1 - tau) ** 2)[:, None] * b + (2 * (1 - tau) * tau)[:, None] * w + (tau**2)[:, None] * c
            ss.append(s0 + tau * 2 * r_out)
            qs.append(bez)
            spans.append((i + 1, s0, s0 + 2 * r_out))
            s0 += 2 * r_out
    return np.concatenate(ss), np.concatenate(qs), spans


def _spline(s: np.ndarray, q: np.ndarray) -> CubicSpline:
    from scipy.interpolate import CubicSpline  # imported here: only the "topp" timing needs it

    return CubicSpline(s, q, bc_type="natural", axis=0)


def _first_invalid(piece: SmoothPiece, valid: Callable[[np.ndarray], bool], resolution: float) -> float | None:
    """Path parameter of the first invalid point of the densely sampled spline, or None."""
    q = piece.dense(resolution)
    s = np.linspace(0.0, piece.length, len(q))
    for k in range(len(q)):
        if not valid(q[k]):
            return float(s[k])
    return None


def smooth_polyline(poly: np.ndarray, valid: Callable[[np.ndarray], bool], lower: np.ndarray | None = None,
                    upper: np.ndarray | None = None, resolution: float = 0.01, ds: float = 0.01,
                    levels: tuple[float, ...] = BLEND_LEVELS) -> SmoothResult:
    """Blend the corners of ``poly`` (m, nq) where the blended spline stays valid; rest where not.

    ``valid(q)`` is the stance's collision test (e.g. ``StanceChecker.is_valid``); joint
    limits ``lower``/``upper`` are tested too. The straight segments of ``poly`` are
    assumed valid (the planner validated them at ``resolution``); a rest corner's pieces
    are re-checked all the same, so a returned piece is valid at every dense sample.
    """
    poly = _dedupe(np.asarray(poly, dtype=float))
    lo = -np.inf if lower is None else np.asarray(lower, float) - 1e-9
    hi = np.inf if upper is None else np.asarray(upper, float) + 1e-9

    def ok(q: np.ndarray) -> bool:
        return bool(np.all(q >= lo) and np.all(q <= hi)) and valid(q)

    out = SmoothResult([])
    m = len(poly) - 1
    if m < 1:  # no motion
        return out
    level = np.zeros(m + 1, dtype=int)  # per corner: index into levels; len(levels) = rest
    seg = np.diff(poly, axis=0)
    L = np.linalg.norm(seg, axis=1)
    for i in range(1, m):
        cosang = float(seg[i - 1] @ seg[i] / (L[i - 1] * L[i]))
        if math.degrees(math.acos(max(-1.0, min(1.0, cosang)))) > MAX_TURN_DEG:
            level[i] = len(levels)
            out.rests.append(i)
    lo_i = 0
    while lo_i < m:
        # the piece runs from corner lo_i to the next rest corner (or the end)
        hi_i = next((j for j in range(lo_i + 1, m) if level[j] >= len(levels)), m)
        sub = poly[lo_i: hi_i + 1]
        radii = np.zeros(len(sub))
        for j in range(1, len(sub) - 1):
            c = lo_i + j
            radii[j] = levels[level[c]] * 0.5 * min(L[c - 1], L[c])
        s, q, spans = blended_points(sub, radii, ds)
        q[0], q[-1] = sub[0], sub[-1]
        piece = SmoothPiece(s, q, _spline(s, q), sub)
        bad = _first_invalid(piece, ok, resolution) if spans else None
        if bad is None:
            out.pieces.append(piece)
            lo_i = hi_i
            continue
        # the blend nearest the invalid point gives way
        corner = min(spans, key=lambda sp: 0.0 if sp[1] <= bad <= sp[2] else min(abs(bad - sp[1]), abs(bad - sp[2])))[0]
        level[lo_i + corner] += 1
        out.shrunk += 1
        if level[lo_i + corner] >= len(levels):
            out.rests.append(int(lo_i + corner))
    out.rests.sort()
    return out
