"""Joint-space swings planned with OMPL (RRTConnect by default) against a validity checker.

The planner sees only ``is_valid(q)`` and ``is_motion_valid(q1, q2)`` (a
:class:`trussmp.collision.StanceChecker` or anything alike): it knows no geometry.
Every returned path is re-validated densely by ``is_motion_valid`` on each segment.
"""

from __future__ import annotations

import atexit
import logging
import os
import sys
import time
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from ..errors import OptionError

log = logging.getLogger(__name__)

_OMPL_READY = False


class Checker(Protocol):
    def is_valid(self, q: np.ndarray) -> bool: ...

    def is_motion_valid(self, q1: np.ndarray, q2: np.ndarray, resolution: float | None = None) -> bool: ...


def _ompl():
    """Import OMPL once: quiet logs, and silence nanobind's leak report at exit (API notes, pitfall 10)."""
    global _OMPL_READY
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    if not _OMPL_READY:
        ou.setLogLevel(ou.LOG_ERROR)

        def _quiet_exit() -> None:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(os.open(os.devnull, os.O_WRONLY), 2)

        atexit.register(_quiet_exit)
        _OMPL_READY = True
    return ob, og, ou


#: planners of ompl 2.0.1's Python bindings that fail on this problem, and how (benchmarks/results/motion.md)
BROKEN_PLANNERS = {
    "AORRTC": "crashes the process (segmentation fault inside solve) in ompl 2.0.1's Python bindings",
    "SORRTstar": "does not return from solve within its time limit in ompl 2.0.1's Python bindings",
}


def ompl_planners() -> list[str]:
    """Names of the OMPL geometric planners usable as swing planners."""
    _, og, _ = _ompl()
    skip = {"SimpleSetup", "PathGeometric", "PathSimplifier", "Discretization", "DiscretizationCellData"}
    return sorted(n for n in dir(og) if n[:1].isupper() and n not in skip and n not in BROKEN_PLANNERS
                  and callable(getattr(og, n)))


def check_planner(name: str) -> None:
    """Raise :class:`OptionError` unless ``name`` is a usable OMPL geometric planner."""
    if name in BROKEN_PLANNERS:
        raise OptionError(f"swing planner {name}: {BROKEN_PLANNERS[name]}")
    if name not in ompl_planners():
        raise OptionError(f"swing planner: unknown OMPL planner {name!r} (known: {', '.join(ompl_planners())})")


def seed_ompl(seed: int) -> None:
    """Seed OMPL's global RNG (0 is not a seed OMPL accepts: it becomes 1).

    Re-seeding after the first plan makes OMPL log that sampling may not be
    deterministic; in OMPL 2.0.1 the re-seeded runs do repeat (tested), so the
    message is silenced.
    """
    _, _, ou = _ompl()
    ou.setLogLevel(ou.LOG_NONE)
    try:
        ou.RNG.setSeed(int(seed) if int(seed) > 0 else 1)
    finally:
        ou.setLogLevel(ou.LOG_ERROR)


@dataclass(frozen=True)
class SwingOptions:
    """How a swing is searched.

    planner: any OMPL geometric planner by name. time_limit: seconds per attempt.
    resolution: max joint step (rad) of every motion check; OMPL itself checks at
    ``planning_resolution`` (coarser, faster) and every path it returns is then
    re-validated at ``resolution`` (a path that fails is planned again). direct_first: try the
    straight joint-space segment before calling OMPL. simplify_time: seconds for
    OMPL's time-bounded shortcutting; 0 (default) runs a fixed number of shortcut
    passes instead, which repeats for a seed. attempts: OMPL attempts before giving up.
    """

    planner: str = "RRTConnect"
    time_limit: float = 0.5
    resolution: float = 0.01
    planning_resolution: float = 0.03
    direct_first: bool = True
    simplify_time: float = 0.0
    attempts: int = 2
    planner_range: float = 0.0

    def __post_init__(self) -> None:
        if not self.time_limit > 0:
            raise OptionError(f"swing time_limit: must be positive, got {self.time_limit!r}")
        if not self.resolution > 0:
            raise OptionError(f"swing resolution: must be positive, got {self.resolution!r}")
        if self.attempts < 1:
            raise OptionError(f"swing attempts: must be >= 1, got {self.attempts!r}")
        if self.planner_range < 0:
            raise OptionError(f"swing planner_range: must be >= 0, got {self.planner_range!r}")


@dataclass
class SwingResult:
    ok: bool
    path: np.ndarray  # (m, nq) waypoints, first = start, last = goal
    method: str  # "direct" | planner name | "failed"
    plan_time_s: float
    checks: int = 0
    message: str = ""
    stats: dict = field(default_factory=dict)


def _path_ok(checker: Checker, path: np.ndarray, resolution: float) -> bool:
    return all(checker.is_motion_valid(a, b, resolution) for a, b in zip(path[:-1], path[1:]))


def plan_swing(checker: Checker, q_start: np.ndarray, q_goal: np.ndarray, lower: np.ndarray, upper: np.ndarray,
               options: SwingOptions = SwingOptions()) -> SwingResult:
    """A collision-free joint path from ``q_start`` to ``q_goal`` within [lower, upper]."""
    t0 = time.perf_counter()
    q_start = np.asarray(q_start, dtype=float)
    q_goal = np.asarray(q_goal, dtype=float)
    res = options.resolution
    if not checker.is_valid(q_start):
        return SwingResult(False, np.zeros((0, len(q_start))), "failed", time.perf_counter() - t0,
                           message="start configuration collides")
    if not checker.is_valid(q_goal):
        return SwingResult(False, np.zeros((0, len(q_start))), "failed", time.perf_counter() - t0,
                           message="goal configuration collides")
    if options.direct_first and checker.is_motion_valid(q_start, q_goal, res):
        return SwingResult(True, np.stack([q_start, q_goal]), "direct", time.perf_counter() - t0)
    ob, og, _ = _ompl()
    n = len(q_start)
    check_planner(options.planner)
    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i in range(n):
        bounds.setLow(i, float(lower[i]))
        bounds.setHigh(i, float(upper[i]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    si = ss.getSpaceInformation()

    def valid(s) -> bool:
        return bool(checker.is_valid(np.array(s[0:n])))

    ss.setStateValidityChecker(valid)
    # OMPL's resolution is a fraction of the space's extent; the L2 step bounds every joint's step
    extent = float(np.linalg.norm(np.asarray(upper) - np.asarray(lower)))
    si.setStateValidityCheckingResolution(min(0.5, max(res, options.planning_resolution) / extent))
    a, b = space.allocState(), space.allocState()
    a[0:n] = q_start.tolist()
    b[0:n] = q_goal.tolist()
    ss.setStartAndGoalStates(a, b)
    message = "no path found"
    for attempt in range(options.attempts):
        planner = getattr(og, options.planner)(si)
        if options.planner_range > 0 and hasattr(planner, "setRange"):
            planner.setRange(options.planner_range)
        ss.setPlanner(planner)
        ss.clear()
        status = ss.solve(options.time_limit)
        if not ss.haveExactSolutionPath():
            message = f"{options.planner}: {status.asString()} after {options.time_limit} s"
            continue
        path_obj = ss.getSolutionPath()
        if options.simplify_time > 0:
            ss.simplifySolution(options.simplify_time)
        else:  # a fixed number of shortcut passes: repeatable for a seed, unlike a time budget
            ps = og.PathSimplifier(si)
            for _ in range(2):
                ps.reduceVertices(path_obj)
                ps.collapseCloseVertices(path_obj)
            ps.ropeShortcutPath(path_obj)
            ps.reduceVertices(path_obj)
        path = np.array([s[0:n] for s in path_obj.getStates()])
        del path_obj
        path[0], path[-1] = q_start, q_goal
        if _path_ok(checker, path, res):
            return SwingResult(True, path, options.planner, time.perf_counter() - t0,
                               stats={"attempt": attempt + 1, "waypoints": len(path)})
        message = f"{options.planner}: path failed dense re-validation"
        log.debug("swing attempt %d: %s", attempt + 1, message)
    return SwingResult(False, np.zeros((0, n)), "failed", time.perf_counter() - t0, message=message)
