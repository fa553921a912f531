"""Joint-space swings planned with OMPL (RRTConnect by default) against a validity checker.

The planner sees only ``is_valid(q)`` and ``is_motion_valid(q1, q2)`` (a
:class:`trussmp.collision.StanceChecker` or anything alike): it knows no geometry.
Every returned path is re-validated densely by ``is_motion_valid`` on each segment.

Budgets count work: an OMPL attempt stops after ``SwingOptions.max_checks`` calls of
the validity checker (a termination condition on that counter), so for a seed the
same attempts succeed on a quiet or a loaded machine. ``time_limit`` is only a safety
stop; when it fires the swing fails with :data:`TIME_LIMIT_MESSAGE` in its message and
``SwingResult.timed_out`` set, never silently with another path.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from ..errors import OptionError

log = logging.getLogger(__name__)

_OMPL_READY = False
#: the seed last given to OMPL through seed_ompl (OMPL itself reports only its first seed)
_LAST_SEED: int | None = None
#: start of the message of a swing whose wall-clock safety stop fired
TIME_LIMIT_MESSAGE = "time limit"


class Checker(Protocol):
    def is_valid(self, q: np.ndarray) -> bool: ...

    def is_motion_valid(self, q1: np.ndarray, q2: np.ndarray, resolution: float | None = None) -> bool: ...


def _ompl() -> tuple[Any, Any, Any]:
    """Import OMPL once and quieten its log to errors.

    OMPL's bindings (nanobind) print a "leaked instances" report on stderr when the
    interpreter exits after a swing was planned (API notes, pitfall 10). The library
    leaves stderr alone; the ``trussmp`` command silences that report at exit
    (``trussmp.cli.main``), and a script can do the same with
    ``atexit.register(lambda: os.dup2(os.open(os.devnull, os.O_WRONLY), 2))``.
    """
    global _OMPL_READY
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    if not _OMPL_READY:
        ou.setLogLevel(ou.LOG_ERROR)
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
    """Seed OMPL's process-wide RNG seed generator (0 is not a seed OMPL accepts: it becomes 1).

    Re-seeding after the first plan makes OMPL log that sampling may not be
    deterministic; in OMPL 2.0.1 the re-seeded runs do repeat (tested), so the
    message is silenced. Prefer :func:`ompl_seeded`, which puts the previous seed back.
    """
    global _LAST_SEED
    _, _, ou = _ompl()
    seed = int(seed) if int(seed) > 0 else 1
    ou.setLogLevel(ou.LOG_NONE)
    try:
        ou.RNG.setSeed(seed)
    finally:
        ou.setLogLevel(ou.LOG_ERROR)
    _LAST_SEED = seed


@contextmanager
def ompl_seeded(seed: int) -> Iterator[None]:
    """Seed OMPL for the planning inside the block, then re-seed it with the seed it had.

    OMPL has one process-wide seed generator and reports only the first seed it ever
    had (``RNG.getSeed``). On exit it gets back the last seed given through
    :func:`seed_ompl`, else that first seed: a caller who seeded OMPL draws its
    sequence again from the start (the position reached in it cannot be restored).
    A seed set with ``ompl.util.RNG.setSeed`` after OMPL's first draw is not seen.
    """
    _, _, ou = _ompl()
    before = _LAST_SEED if _LAST_SEED is not None else int(ou.RNG.getSeed())
    seed_ompl(seed)
    try:
        yield
    finally:
        seed_ompl(before)


@dataclass(frozen=True)
class SwingOptions:
    """How a swing is searched.

    planner: any OMPL geometric planner by name. max_checks: validity-checker calls
    per OMPL attempt, the budget that decides whether an attempt succeeds. time_limit:
    seconds per attempt, a safety stop only: when it fires the swing fails with
    reason "time limit" and the plan stops with that status. resolution: max joint
    step (rad) of every motion check; OMPL itself checks at ``planning_resolution``
    (coarser, faster) and every path it returns is then re-validated at
    ``resolution`` (a path that fails is planned again). direct_first: try the
    straight joint-space segment before calling OMPL. shortcut_passes: rounds of
    vertex reduction before the rope shortcut (a count, so it repeats for a seed).
    attempts: OMPL attempts before giving up. planner_range: the planner's range
    (0: OMPL's default).
    """

    planner: str = "RRTConnect"
    max_checks: int = 2500
    time_limit: float = 60.0
    resolution: float = 0.01
    planning_resolution: float = 0.03
    direct_first: bool = True
    shortcut_passes: int = 2
    attempts: int = 2
    planner_range: float = 0.0

    def __post_init__(self) -> None:
        if not self.time_limit > 0:
            raise OptionError(f"swing time_limit: must be positive, got {self.time_limit!r}")
        if isinstance(self.max_checks, bool) or not isinstance(self.max_checks, int) or self.max_checks < 1:
            raise OptionError(f"swing max_checks: must be an integer >= 1, got {self.max_checks!r}")
        if not self.resolution > 0:
            raise OptionError(f"swing resolution: must be positive, got {self.resolution!r}")
        if self.attempts < 1 or self.shortcut_passes < 0:
            raise OptionError(f"swing attempts >= 1 and shortcut_passes >= 0, got {self.attempts!r}, "
                              f"{self.shortcut_passes!r}")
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
    timed_out: bool = False  # the wall-clock safety stop fired


class _Budget:
    """OMPL termination condition: ``max_checks`` validity checks, or the wall-clock safety stop."""

    def __init__(self, calls: list[int], max_checks: int, time_limit: float) -> None:
        self.calls, self.max_checks = calls, max_checks
        self.deadline = time.perf_counter() + time_limit
        self.fired = False

    def __call__(self) -> bool:
        if self.calls[0] >= self.max_checks:
            return True
        if time.perf_counter() > self.deadline:
            self.fired = True
            return True
        return False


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

    calls = [0]

    def valid(s) -> bool:
        calls[0] += 1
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
    total = 0
    for attempt in range(options.attempts):
        planner = getattr(og, options.planner)(si)
        if options.planner_range > 0 and hasattr(planner, "setRange"):
            planner.setRange(options.planner_range)
        ss.setPlanner(planner)
        ss.clear()
        calls[0] = 0
        stop = _Budget(calls, options.max_checks, options.time_limit)
        status = ss.solve(ob.PlannerTerminationCondition(stop))
        total += calls[0]
        if stop.fired:  # the safety stop decided: say so, never fall through to another attempt or path
            message = (f"{TIME_LIMIT_MESSAGE}: {options.planner} stopped by the {options.time_limit} s safety stop "
                       f"after {calls[0]} of {options.max_checks} checks")
            log.warning("swing attempt %d: %s", attempt + 1, message)
            return SwingResult(False, np.zeros((0, n)), "failed", time.perf_counter() - t0, total, message,
                               {"attempt": attempt + 1}, timed_out=True)
        if not ss.haveExactSolutionPath():
            message = f"{options.planner}: {status.asString()} after {options.max_checks} checks"
            continue
        path_obj = ss.getSolutionPath()
        ps = og.PathSimplifier(si)  # counted passes: repeatable for a seed, unlike a time budget
        for _ in range(options.shortcut_passes):
            ps.reduceVertices(path_obj)
            ps.collapseCloseVertices(path_obj)
        ps.ropeShortcutPath(path_obj)
        ps.reduceVertices(path_obj)
        path = np.array([s[0:n] for s in path_obj.getStates()])
        del path_obj
        path[0], path[-1] = q_start, q_goal
        if _path_ok(checker, path, res):
            return SwingResult(True, path, options.planner, time.perf_counter() - t0, total,
                               stats={"attempt": attempt + 1, "waypoints": len(path), "checks": total})
        message = f"{options.planner}: path failed dense re-validation"
        log.debug("swing attempt %d: %s", attempt + 1, message)
    return SwingResult(False, np.zeros((0, n)), "failed", time.perf_counter() - t0, total, message=message)
