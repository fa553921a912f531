"""The robot's reach: the longest step it can dock, the step graph's default ``reach_max``.

A step of length ``d`` is measured with the holding gripper upright (approach +z) on
one ball and the target ball at the same height, ``d`` away. The free gripper must
dock on it along a landing approach that follows the grip rules of
:mod:`trussmp.motion.grips`: in the plane of the holding approach and the step,
tilted by an angle from the holding approach (+ = towards the step).

The reach is the longest ``d`` at which the grip IK docks for *every* landing tilt in
[-slack, +slack], checked at -slack, 0 and +slack (the binding side is the one the
tilt leans away from the holder). The slack is the grip search's first alternative
approach (15 deg, the smallest non-zero of ``DEFAULT_TILTS``): a step at the bare
kinematic limit docks along one approach only, with the chain stretched straight,
and then the grip search has no choice of landing approach left.

Each longest step is found by bisection over ``d`` with the grip IK
(:func:`trussmp.robot.ik.solve_grip_ik_detailed`), bracketed from above by the
analytic bound of :func:`trussmp.robot.ik.reach_ok` (the two grippers' first bending
joints at most ``Robot.max_reach`` apart). For upright grips at tilt 0 the two agree
(the bending joints are then exactly ``d`` apart), which the tests check.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..motion.grips import DEFAULT_TILTS, rotate_in_plane
from .ik import solve_grip_ik_detailed
from .model import Robot

#: landing-approach slack (deg) the reach leaves the grip search
APPROACH_SLACK_DEG = min(abs(t) for t in DEFAULT_TILTS if t != 0)
#: bisection tolerance (m)
REACH_TOL = 1e-3
#: IK restarts per distance tried (seeded: the reach is the same on every run)
REACH_IK_RESTARTS = 12

_CACHE: dict[tuple[str, float, float], RobotReach] = {}


@dataclass(frozen=True)
class RobotReach:
    """A robot's reach (m): ``max`` is the step graph's default ``reach_max``.

    ``upright``: the longest step with both grips upright (tilt 0); ``per_tilt``: the
    longest step per landing tilt (deg) and holding gripper; ``bound``: the analytic
    upright bound ``Robot.max_reach``.
    """

    min: float
    max: float
    upright: float
    slack_deg: float
    bound: float
    per_tilt: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"min": self.min, "max": self.max, "upright": self.upright, "slack_deg": self.slack_deg,
                "bound": self.bound, "per_tilt": dict(self.per_tilt)}


def _step_target(d: float, tilt_deg: float) -> tuple[np.ndarray, np.ndarray]:
    target = np.array([d, 0.0, 0.0])
    return target, rotate_in_plane(np.array([0.0, 0.0, 1.0]), target, tilt_deg)


def docks(robot: Robot, d: float, tilt_deg: float = 0.0, stance: str = "A", q0: np.ndarray | None = None,
          restarts: int = REACH_IK_RESTARTS) -> np.ndarray | None:
    """A joint vector docking a step of length ``d`` (upright holder, equal height, landing tilt), or None."""
    target, a = _step_target(d, tilt_deg)
    sols = solve_grip_ik_detailed(robot, stance, np.eye(4), target, a, q0=q0, rng=np.random.default_rng(0),
                                  max_solutions=1, restarts=restarts)
    return sols[0].q if sols else None


def _upper_bound(robot: Robot, tilt_deg: float, stance: str) -> float:
    """Largest ``d`` passing the necessary condition of ``reach_ok`` (bending joints <= max_reach apart)."""
    hold, free = ("A", "B") if stance == "A" else ("B", "A")
    t = math.radians(tilt_deg)
    oh, of = robot.dock_offset(hold), robot.dock_offset(free)
    dz = of * math.cos(t) - oh
    r2 = robot.max_reach**2 - dz * dz
    return max(0.0, math.sqrt(r2) - of * math.sin(t)) if r2 > 0 else 0.0


def longest_docked_step(robot: Robot, tilt_deg: float = 0.0, stance: str = "A", tol: float = REACH_TOL) -> float:
    """The longest equal-height step the free gripper docks on with this landing tilt (0 if none)."""
    hi = _upper_bound(robot, tilt_deg, stance) + tol
    if hi <= tol:
        return 0.0
    step = max(tol, 0.02 * hi)
    lo, q = hi - step, None
    while lo > 0:  # walk down from the bound to the first distance that docks
        q = docks(robot, lo, tilt_deg, stance)
        if q is not None:
            break
        hi, lo = lo, lo - step
    if q is None:
        return 0.0
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        q_mid = docks(robot, mid, tilt_deg, stance, q0=q)
        if q_mid is not None:
            lo, q = mid, q_mid
        else:
            hi = mid
    return float(lo)


def _symmetric(robot: Robot) -> bool:
    mods = [(m.type, m.axis, m.length) for m in robot.spec.modules]
    return mods == mods[::-1]


def robot_reach(robot: Robot, slack_deg: float = APPROACH_SLACK_DEG, tol: float = REACH_TOL) -> RobotReach:
    """The robot's reach, computed once per robot (cached on its URDF text)."""
    key = (robot.urdf, float(slack_deg), float(tol))
    if key in _CACHE:
        return _CACHE[key]
    stances = ("A",) if _symmetric(robot) else ("A", "B")
    per: dict[str, float] = {}
    for stance in stances:
        for tilt in (0.0, slack_deg, -slack_deg):
            per[f"{stance}{tilt:+g}"] = longest_docked_step(robot, tilt, stance, tol)
    per = {k: round(math.floor(v / tol) * tol, 9) for k, v in per.items()}  # whole multiples of tol
    upright = min(v for k, v in per.items() if float(k[1:]) == 0.0)
    out = RobotReach(0.0, min(per.values()), upright, float(slack_deg), float(robot.max_reach), per)
    _CACHE[key] = out
    return out
