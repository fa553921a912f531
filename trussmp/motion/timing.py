"""Time parameterisation of joint paths under per-joint velocity and acceleration limits.

Three laws (:data:`TIMING_LAWS`):

- ``"topp"`` (default): the path is cut at the rests the gait needs (release, the
  retreat and approach corners, grip); between them the polyline's corners are
  blended and re-validated densely (:mod:`trussmp.motion.smoothing`), and each piece
  is timed by TOPP-RA (``toppra``), time-optimal under the joint speed and acceleration
  limits times a safety factor, rest to rest (a straight piece by its closed-form
  trapezoid, the same optimum). Where a blend collides it shrinks, and
  finally the robot rests at that waypoint.
- ``"quintic"``: every straight segment is a rest-to-rest "smootherstep"
  s(d) = 10 d^3 - 15 d^4 + 6 d^5 (zero velocity and acceleration at both ends). Its
  peaks are 15/8 (velocity) and 10/sqrt(3) (acceleration) times the mean, so the
  duration T = max_j max(15/8 |dq_j| / v_j, sqrt(10/sqrt(3) |dq_j| / a_j)).
- ``"step"``: every straight segment follows the seed's ADAMS STEP law
  h0 + (h1 - h0) d^2 (3 - 2 d), d = (t - t0)/(t1 - t0): peak speed 1.5 x mean, peak
  acceleration 6 |dq| / T^2, so T = max_j max(1.5 |dq_j| / v_j, sqrt(6 |dq_j| / a_j)).

The rest-to-rest laws stay exactly on the collision-checked polyline. All laws sample
so that no joint moves more than ``max_step`` between two samples, and every rest is
a sample; same path in, same samples out.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..errors import OptionError
from ._toppra import import_toppra
from .smoothing import SmoothPiece, smooth_polyline

log = logging.getLogger(__name__)

TIMING_LAWS = ("topp", "quintic", "step")
DEFAULT_TIMING = "topp"
MAX_STEP = math.radians(0.9)
#: joint moves (rad) at or below this are no motion
EPS = 1e-12

V_PEAK = 15.0 / 8.0
A_PEAK = 10.0 / math.sqrt(3.0)
STEP_V_PEAK = 1.5
STEP_A_PEAK = 6.0


def check_timing(law: str) -> None:
    if law not in TIMING_LAWS:
        raise OptionError(f"timing: unknown law {str(law)[:40]!r} (known: {', '.join(TIMING_LAWS)})")


def smootherstep(d: np.ndarray) -> np.ndarray:
    d = np.clip(d, 0.0, 1.0)
    return d * d * d * (10.0 + d * (-15.0 + 6.0 * d))


def step_law(d: np.ndarray) -> np.ndarray:
    """The seed's ADAMS STEP shape d^2 (3 - 2 d) on [0, 1] (0 -> 0, 1 -> 1, zero slope at both)."""
    d = np.clip(d, 0.0, 1.0)
    return d * d * (3.0 - 2.0 * d)


def step(t: np.ndarray, t0: float, h0: np.ndarray, t1: float, h1: np.ndarray) -> np.ndarray:
    """ADAMS STEP(t, t0, h0, t1, h1) = h0 + (h1 - h0) d^2 (3 - 2 d), d = (t - t0)/(t1 - t0), clamped."""
    d = (np.asarray(t, float) - t0) / (t1 - t0)
    return np.asarray(h0, float) + np.multiply.outer(step_law(d), np.asarray(h1, float) - np.asarray(h0, float))


_SHAPES = {"quintic": (smootherstep, V_PEAK, A_PEAK), "step": (step_law, STEP_V_PEAK, STEP_A_PEAK)}


def segment_duration(dq: np.ndarray, vmax: np.ndarray, amax: np.ndarray, law: str = "quintic") -> float:
    """Shortest rest-to-rest duration of the straight segment ``dq`` under ``law`` (quintic or step)."""
    _, vp, ap = _SHAPES[law]
    a = np.abs(dq)
    return float(max(np.max(vp * a / vmax), np.max(np.sqrt(ap * a / amax)), 0.0))


def time_parameterise(path: np.ndarray, vmax: np.ndarray, amax: np.ndarray, t0: float = 0.0,
                      max_step: float = MAX_STEP, law: str = "quintic") -> tuple[np.ndarray, np.ndarray]:
    """Times and samples of ``path`` (m, nq), each segment rest-to-rest (``law`` quintic or step).

    Samples are spaced so that no joint moves more than ``max_step`` rad between two
    samples; every waypoint is a sample. Returns (t (k,), q (k, nq)).
    """
    shape, vp, _ = _SHAPES[law]
    path = np.asarray(path, dtype=float)
    ts = [np.array([t0])]
    qs = [path[:1]]
    t = t0
    for a, b in zip(path[:-1], path[1:]):
        dq = b - a
        if np.abs(dq).max() <= EPS:  # no motion (the end waypoint is within EPS of the last sample)
            continue
        T = segment_duration(dq, vmax, amax, law)
        # the largest step happens at peak velocity: vp * |dq| / n per sample
        n = max(2, math.ceil(vp * float(np.abs(dq).max()) / max_step))
        d = np.linspace(0.0, 1.0, n + 1)[1:]
        ts.append(t + d * T)
        q = a + shape(d)[:, None] * dq
        q[-1] = b
        qs.append(q)
        t += T
    return np.concatenate(ts), np.concatenate(qs)


def topp_piece(piece: SmoothPiece, vmax: np.ndarray, amax: np.ndarray, max_step: float = MAX_STEP,
               safety: float = 0.99, grid_ds: float = 0.01) -> tuple[np.ndarray, np.ndarray] | None:
    """Time-optimal rest-to-rest timing of ``piece`` by TOPP-RA; (t from 0, q) or None if it fails.

    Limits are ``safety`` x ``vmax`` / ``amax``; TOPP-RA enforces them at gridpoints
    ``grid_ds`` apart in the path parameter, with constant path acceleration between.
    """
    toppra = import_toppra()  # without matplotlib.pyplot
    algo, constraint, SplineInterpolator = toppra.algorithm, toppra.constraint, toppra.SplineInterpolator

    v = safety * np.asarray(vmax, float)
    a = safety * np.asarray(amax, float)
    path = SplineInterpolator(piece.s, piece.knots, bc_type="natural")
    n_grid = max(20, math.ceil(piece.length / grid_ds))
    grid = np.linspace(0.0, piece.length, n_grid + 1)
    cons = [constraint.JointVelocityConstraint(np.stack([-v, v], axis=1)),
            constraint.JointAccelerationConstraint(np.stack([-a, a], axis=1))]
    inst = algo.TOPPRA(cons, path, gridpoints=grid, parametrizer="ParametrizeConstAccel")
    traj = inst.compute_trajectory(0.0, 0.0)
    if traj is None or not math.isfinite(traj.duration) or traj.duration <= 0:
        return None
    T = float(traj.duration)
    n = max(2, math.ceil(T * float(np.max(v)) / max_step))
    while True:
        t = np.linspace(0.0, T, n + 1)
        q = np.asarray(traj(t), dtype=float)
        q[0], q[-1] = piece.knots[0], piece.knots[-1]
        worst = float(np.abs(np.diff(q, axis=0)).max())
        if worst <= max_step:
            break
        n = math.ceil(n * worst / max_step) + 1
    # TOPP-RA meets the limits at its gridpoints; where the path's curvature changes fast between
    # them the samples can exceed them slightly: then stretch time (speeds / k, accelerations / k^2)
    k = _excess(t, q, np.asarray(vmax, float), np.asarray(amax, float))
    if k > 1.0:
        log.debug("TOPP-RA samples exceed the limits by up to %.2f %%; time stretched", 100 * (k * k - 1))
        t = t * k
    return t, q


def _excess(t: np.ndarray, q: np.ndarray, vmax: np.ndarray, amax: np.ndarray) -> float:
    """Time stretch k >= 1 that brings the finite-difference speeds and accelerations of (t, q) within limits."""
    dt = np.diff(t)
    v = np.diff(q, axis=0) / dt[:, None]
    kv = float((np.abs(v) / vmax).max(initial=0.0))
    if len(dt) < 2:
        return max(1.0, kv)
    a = 2 * np.diff(v, axis=0) / (dt[1:] + dt[:-1])[:, None]
    ka = float((np.abs(a) / amax).max(initial=0.0))
    return max(1.0, kv, math.sqrt(ka)) * (1.0 + 1e-12) if max(kv, ka) > 1.0 else 1.0


def trapezoid(a: np.ndarray, b: np.ndarray, vmax: np.ndarray, amax: np.ndarray, max_step: float = MAX_STEP,
              safety: float = 0.99) -> tuple[np.ndarray, np.ndarray]:
    """Time-optimal rest-to-rest timing of the straight segment a -> b: (t from 0, q).

    On a line q = a + s (b - a) the limits bound s' <= min_j v_j / |dq_j| and s'' <= min_j a_j / |dq_j|,
    so the optimum is the trapezoid (or triangle) in s: what TOPP-RA computes for a line, in closed form.
    """
    dq = np.asarray(b, float) - np.asarray(a, float)
    moving = np.abs(dq) > EPS
    if not moving.any():
        return np.array([0.0]), np.asarray(a, float)[None]
    sd = float(np.min(safety * np.asarray(vmax, float)[moving] / np.abs(dq[moving])))
    sdd = float(np.min(safety * np.asarray(amax, float)[moving] / np.abs(dq[moving])))
    if sd * sd / sdd >= 1.0:  # triangle: the speed limit is never reached
        t_acc = math.sqrt(1.0 / sdd)
        sd, t_flat = sdd * t_acc, 0.0
    else:
        t_acc = sd / sdd
        t_flat = (1.0 - sd * t_acc) / sd
    T = 2 * t_acc + t_flat
    n = max(2, math.ceil(sd * float(np.abs(dq).max()) * T / max_step))
    t = np.linspace(0.0, T, n + 1)
    tb = np.maximum(T - t, 0.0)
    s = np.where(t < t_acc, 0.5 * sdd * t * t,
                 np.where(t <= t_acc + t_flat, 0.5 * sd * t_acc + sd * (t - t_acc), 1.0 - 0.5 * sdd * tb * tb))
    q = np.asarray(a, float) + np.clip(s, 0.0, 1.0)[:, None] * dq
    q[-1] = b
    return t, q


@dataclass
class SwingTiming:
    """How a swing's path was timed: pieces (rest to rest), blends shrunk, waypoints rested at."""

    law: str
    pieces: int = 0
    shrunk: int = 0
    rests: list[int] = field(default_factory=list)
    topp_failures: int = 0
    #: TOPP-RA pieces whose sampled segments collided (timed rest-to-rest instead)
    segment_fallbacks: int = 0


def time_swing(path: np.ndarray, vmax: np.ndarray, amax: np.ndarray, t0: float = 0.0, law: str = DEFAULT_TIMING,
               valid: Callable[[np.ndarray], bool] | None = None, rest_at: Sequence[int] = (),
               lower: np.ndarray | None = None, upper: np.ndarray | None = None, max_step: float = MAX_STEP,
               resolution: float = 0.01, safety: float = 0.99,
               segment: Callable[[np.ndarray, np.ndarray], bool] | None = None
               ) -> tuple[np.ndarray, np.ndarray, SwingTiming]:
    """Times and samples of one swing's joint polyline ``path`` (m, nq) under ``law``.

    ``topp``: the robot rests at the first and last waypoint and at the waypoint indices
    ``rest_at`` (the gait's straight retreat and approach); in between, corners are
    blended where the blended path passes ``valid(q)`` (the stance's collision test) and
    the joint limits at every point no more than ``resolution`` apart, and each piece is
    timed by TOPP-RA. The rest-to-rest laws stop at every waypoint. Returns (t, q, info).
    With ``segment(q1, q2)`` (the stance's motion test), a TOPP-RA piece whose straight
    segments between samples do not all pass it (the spline through the blend's knots can
    cut a corner by a fraction of a millimetre) is timed rest-to-rest along its polyline
    instead, as when TOPP-RA fails.
    """
    check_timing(law)
    path = np.asarray(path, dtype=float)
    info = SwingTiming(law)
    if law != "topp":
        t, q = time_parameterise(path, vmax, amax, t0, max_step, law)
        info.pieces = max(0, len(path) - 1)
        return t, q, info
    if valid is None:
        raise OptionError("timing topp: needs a validity test of the swing's stance")
    cuts = sorted({0, len(path) - 1} | {int(i) for i in rest_at if 0 < int(i) < len(path) - 1})
    ts, qs = [np.array([t0])], [path[:1]]
    clock = float(t0)
    for i0, i1 in zip(cuts[:-1], cuts[1:]):
        sub = path[i0: i1 + 1]
        res = smooth_polyline(sub, valid, lower, upper, resolution)
        info.shrunk += res.shrunk
        info.rests += [i0 + r for r in res.rests]
        for piece in res.pieces:
            out: tuple[np.ndarray, np.ndarray] | None
            cut = False
            if len(piece.corners) == 2:  # a straight piece: its time-optimal timing in closed form
                out = trapezoid(piece.corners[0], piece.corners[1], vmax, amax, max_step, safety)
            else:
                out = topp_piece(piece, vmax, amax, max_step, safety)
                if out is not None and segment is not None and not all(
                        segment(out[1][j], out[1][j + 1]) for j in range(len(out[1]) - 1)):
                    log.info("a sampled segment of a blended %d-waypoint piece collides; rest-to-rest instead",
                             len(piece.corners))
                    info.segment_fallbacks += 1
                    out, cut = None, True
            if out is None:  # keep to the piece's polyline, resting at its waypoints
                if not cut:
                    info.topp_failures += 1
                    log.warning("TOPP-RA found no timing of a %d-waypoint piece; rest-to-rest quintic instead",
                                len(piece.corners))
                tt, qq = time_parameterise(piece.corners, vmax, amax, 0.0, max_step, "quintic")
            else:
                tt, qq = out
            ts.append(clock + tt[1:])
            qs.append(qq[1:])
            clock += float(tt[-1])
            info.pieces += 1
    return np.concatenate(ts), np.concatenate(qs), info


def step_rate(t: np.ndarray, t0: float, h0: float, t1: float, h1: float) -> np.ndarray:
    """Time derivative of :func:`step`: 6 (h1 - h0) d (1 - d) / (t1 - t0) inside (t0, t1), else 0."""
    T = t1 - t0
    d = np.clip((np.asarray(t, float) - t0) / T, 0.0, 1.0)
    return 6.0 * (h1 - h0) * d * (1.0 - d) / T


def step_accel(t: np.ndarray, t0: float, h0: float, t1: float, h1: float) -> np.ndarray:
    """Second time derivative of :func:`step`: 6 (h1 - h0) (1 - 2 d) / (t1 - t0)^2 inside [t0, t1], else 0."""
    T = t1 - t0
    tt = np.asarray(t, float)
    d = (tt - t0) / T
    inside = (d >= 0.0) & (d <= 1.0)
    return np.where(inside, 6.0 * (h1 - h0) * (1.0 - 2.0 * d) / (T * T), 0.0)
