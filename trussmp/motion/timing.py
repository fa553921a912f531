"""Time parameterisation of joint paths under per-joint velocity and acceleration limits.

Each straight joint-space segment is a rest-to-rest motion with the quintic
"smootherstep" s(d) = 10 d^3 - 15 d^4 + 6 d^5 (zero velocity and acceleration at
both ends, like the seed's ADAMS STEP drives but with continuous acceleration).
Its peaks are 15/8 (velocity) and 10/sqrt(3) (acceleration) times the mean, so the
duration T = max_j max(15/8 |dq_j| / v_j, sqrt(10/sqrt(3) |dq_j| / a_j)) respects
every limit exactly. Stopping at every waypoint keeps the motion on the collision-
checked polyline (a blended spline would leave it); shortcutting leaves few waypoints.
"""

from __future__ import annotations

import math

import numpy as np

V_PEAK = 15.0 / 8.0
A_PEAK = 10.0 / math.sqrt(3.0)


def smootherstep(d: np.ndarray) -> np.ndarray:
    d = np.clip(d, 0.0, 1.0)
    return d * d * d * (10.0 + d * (-15.0 + 6.0 * d))


def segment_duration(dq: np.ndarray, vmax: np.ndarray, amax: np.ndarray) -> float:
    a = np.abs(dq)
    return float(max(np.max(V_PEAK * a / vmax), np.max(np.sqrt(A_PEAK * a / amax)), 0.0))


def time_parameterise(path: np.ndarray, vmax: np.ndarray, amax: np.ndarray, t0: float = 0.0,
                      max_step: float = math.radians(0.9)) -> tuple[np.ndarray, np.ndarray]:
    """Times and samples of ``path`` (m, nq), each segment rest-to-rest.

    Samples are spaced so that no joint moves more than ``max_step`` rad between two
    samples; every waypoint is a sample. Returns (t (k,), q (k, nq)).
    """
    path = np.asarray(path, dtype=float)
    ts = [np.array([t0])]
    qs = [path[:1]]
    t = t0
    for a, b in zip(path[:-1], path[1:]):
        dq = b - a
        T = segment_duration(dq, vmax, amax)
        if T <= 0:
            continue
        # the largest step happens at peak velocity: V_PEAK * |dq| / n per sample
        n = max(2, math.ceil(V_PEAK * float(np.abs(dq).max()) / max_step))
        d = np.linspace(0.0, 1.0, n + 1)[1:]
        ts.append(t + d * T)
        qs.append(a + smootherstep(d)[:, None] * dq)
        t += T
    return np.concatenate(ts), np.concatenate(qs)
