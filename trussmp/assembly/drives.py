"""Explicit joint drive scripts: ``(robot, joint, t0, t1, angle)`` rows, as the seed's Table 5 gives them.

Each row drives one joint by ``angle`` (rad, an increment on the joint's value at ``t0``)
along the ADAMS STEP law h0 + (h1 - h0) d^2 (3 - 2 d), d = (t - t0) / (t1 - t0) (seed
Eq. 21, :func:`trussmp.motion.timing.step`); a joint without a drive at time ``t``
holds its value. Every robot of the script shares one clock. A script is checked
before anything is computed: unknown robot or joint, ``t1 <= t0``, non-finite values,
two drives of one joint that overlap in time, or a joint driven past its limits raise
one-line :class:`DriveError`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import TrussmpError
from ..motion.timing import step, step_accel, step_rate
from ..safe_input import short


class DriveError(TrussmpError):
    """A drive script is malformed; the message names the row and field."""


@dataclass(frozen=True)
class Drive:
    """Drive ``joint`` of ``robot`` by ``angle`` rad from ``t0`` to ``t1`` s (STEP law)."""

    robot: str
    joint: str
    t0: float
    t1: float
    angle: float

    def to_json(self) -> dict[str, object]:
        return {"robot": self.robot, "joint": self.joint, "t0": self.t0, "t1": self.t1,
                "angle_deg": math.degrees(self.angle), "law": "step"}


@dataclass(frozen=True)
class RobotJoints:
    """What a drive script needs of a robot: joint names, initial angles and limits (rad)."""

    joint_names: tuple[str, ...]
    q0: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


def validate_drives(drives: Sequence[Drive], robots: Mapping[str, RobotJoints]) -> None:
    """Raise :class:`DriveError` for the first bad row (see the module docstring)."""
    spans: dict[tuple[str, str], list[tuple[float, float, int]]] = {}
    for k, d in enumerate(drives):
        w = f"drive {k + 1}"
        if d.robot not in robots:
            raise DriveError(f"{w}: unknown robot {short(d.robot)} (known: {', '.join(sorted(robots))[:60]})")
        names = robots[d.robot].joint_names
        if d.joint not in names:
            raise DriveError(f"{w}: robot {d.robot} has no joint {short(d.joint)} (joints: {', '.join(names)[:60]})")
        for f in ("t0", "t1", "angle"):
            v = getattr(d, f)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise DriveError(f"{w}: {f} must be a finite number, got {short(v)}")
        if not d.t1 > d.t0:
            raise DriveError(f"{w}: t1 = {d.t1:g} s must be later than t0 = {d.t0:g} s")
        spans.setdefault((d.robot, d.joint), []).append((float(d.t0), float(d.t1), k))
    for (r, j), lst in spans.items():
        lst.sort()
        for (_a0, a1, ka), (b0, _b1, kb) in zip(lst[:-1], lst[1:], strict=False):
            if b0 < a1:
                raise DriveError(f"drive {kb + 1}: joint {j} of robot {r} is already driven by drive {ka + 1} "
                                 f"until {a1:g} s (starts {b0:g} s)")
    # limits: a joint's value after each of its drives
    for (r, j), lst in spans.items():
        rj = robots[r]
        i = rj.joint_names.index(j)
        q = float(rj.q0[i])
        for _t0, _t1, k in lst:
            q += float(drives[k].angle)
            if not rj.lower[i] - 1e-9 <= q <= rj.upper[i] + 1e-9:
                raise DriveError(f"drive {k + 1}: joint {j} of robot {r} ends at {math.degrees(q):.1f} deg, outside "
                                 f"its limits [{math.degrees(rj.lower[i]):.1f}, {math.degrees(rj.upper[i]):.1f}] deg")


def drive_times(drives: Sequence[Drive], t_end: float | None = None, dt: float = 0.01) -> np.ndarray:
    """The common clock: from 0 to ``t_end`` (default the last ``t1``) every ``dt`` s, every t0/t1 included."""
    if not dt > 0:
        raise DriveError(f"dt: must be positive, got {dt!r}")
    end = max((d.t1 for d in drives), default=0.0) if t_end is None else float(t_end)
    n = max(1, round(end / dt))
    ts = np.linspace(0.0, end, n + 1)
    extra = [v for d in drives for v in (d.t0, d.t1) if 0.0 <= v <= end]
    return np.unique(np.round(np.concatenate([ts, extra]), 12))


def drive_joints(drives: Sequence[Drive], robots: Mapping[str, RobotJoints], t: np.ndarray,
                 derivative: int = 0) -> dict[str, np.ndarray]:
    """Joint angles (or their 1st/2nd time derivatives) of every robot at times ``t``: name -> (n, nq)."""
    validate_drives(drives, robots)
    t = np.asarray(t, float)
    out = {}
    for name, rj in robots.items():
        q = np.zeros((len(t), len(rj.joint_names))) if derivative else np.tile(np.asarray(rj.q0, float), (len(t), 1))
        out[name] = q
    f: Callable[..., np.ndarray] = (step, step_rate, step_accel)[derivative]
    for d in drives:
        i = robots[d.robot].joint_names.index(d.joint)
        out[d.robot][:, i] += f(t, d.t0, 0.0, d.t1, d.angle)
    return out


__all__ = ["Drive", "DriveError", "RobotJoints", "drive_joints", "drive_times", "validate_drives"]
