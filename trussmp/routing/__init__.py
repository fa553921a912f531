"""Route planners behind one call shape and a name registry.

``plan_route(graph, start, goal, planner="astar", options=None, rng=None)`` validates
the query, answers NO_ROUTE at once when start and goal lie in different components
of the step graph, and dispatches to the named planner.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import OptionError, QueryError
from ..safe_input import short
from ..steps import StepGraph
from .base import Objective, RouteQuery, RouteResult, Status, make_result, route_metrics
from .exact import ExactOptions, astar, dijkstra

#: a planner: (query, an instance of its options class, a random generator) -> result. Exact
#: planners get a generator they never draw from (the caller's ``rng`` is not even checked).
PlannerFn = Callable[[RouteQuery, Any, np.random.Generator], RouteResult]
#: the generator handed to exact planners
_UNUSED_RNG = np.random.default_rng(0)


@dataclass(frozen=True)
class PlannerInfo:
    name: str
    fn: PlannerFn
    options: type
    description: str
    exact: bool = False


PLANNERS: dict[str, PlannerInfo] = {}


def register(name: str, fn: PlannerFn, options: type, description: str, exact: bool = False) -> None:
    PLANNERS[name] = PlannerInfo(name, fn, options, description, exact)


register("astar", astar, ExactOptions, "A* with a straight-line heuristic (exact)", exact=True)
register("dijkstra", dijkstra, ExactOptions, "Dijkstra's algorithm (exact)", exact=True)


def list_planners() -> list[PlannerInfo]:
    return [PLANNERS[k] for k in sorted(PLANNERS)]


def get_planner(name: str) -> PlannerInfo:
    try:
        return PLANNERS[name]
    except KeyError:
        raise OptionError(f"planner: unknown planner {short(name)} (known: {', '.join(sorted(PLANNERS))})") from None


def as_rng(rng: np.random.Generator | int | None) -> np.random.Generator:
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None:
        return np.random.default_rng()
    if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool):
        if rng < 0:
            raise OptionError(f"seed: must be a non-negative integer, got {rng}")
        return np.random.default_rng(int(rng))
    raise OptionError(f"rng: expected a numpy Generator, an int seed or None, got {type(rng).__name__}")


def make_query(graph: StepGraph, start: int, goal: int, objective: Objective | str = "length",
               time_limit: float | None = None) -> RouteQuery:
    """Validate start/goal (node ids) and wrap them as a query on node indices."""
    truss = graph.truss
    s = truss.index(start, "start")
    g = truss.index(goal, "goal")
    if start == goal:
        raise QueryError(f"start and goal are the same node ({start})")
    for role, nid, i in (("start", start, s), ("goal", goal, g)):
        if truss.blocked_mask[i]:
            raise QueryError(f"{role} node {nid} is blocked")
        if not graph.usable[i]:
            raise QueryError(f"{role} node {nid} is covered by an obstacle")
    if isinstance(objective, str):
        objective = Objective(objective)
    if time_limit is not None and (isinstance(time_limit, bool) or not isinstance(time_limit, (int, float, np.integer))
                                   or not 0 < time_limit < 1e300):
        raise OptionError(f"time_limit: must be a positive number of seconds, got {short(time_limit)}")
    return RouteQuery(graph, s, g, objective, time_limit)


def plan_route(graph: StepGraph, start: int, goal: int, planner: str = "astar", options: Any = None,
               rng: np.random.Generator | int | None = None, objective: Objective | str = "length",
               time_limit: float | None = None) -> RouteResult:
    """Plan a route of node ids from ``start`` to ``goal`` with the named planner."""
    info = get_planner(planner)
    t0 = time.perf_counter()
    query = make_query(graph, start, goal, objective, time_limit)
    query.t0 = t0
    if options is None:
        options = info.options()
    elif not isinstance(options, info.options):
        raise OptionError(f"options: planner {planner!r} takes {info.options.__name__}, got {type(options).__name__}")
    gen = _UNUSED_RNG if info.exact else as_rng(rng)
    if not graph.connected(query.start, query.goal):
        return make_result(query, planner, None, Status.NO_ROUTE,
                           message=f"no chain of steps within reach joins node {start} to node {goal}")
    return info.fn(query, options, gen)


# the seed's planners (their modules need nothing from this one but ``base``)
from .aco import ACOOptions, aco  # noqa: E402
from .fusion import FusionOptions, fusion_aco  # noqa: E402
from .gsa import GSAOptions, gsa  # noqa: E402

register("aco", aco, ACOOptions, "traditional ant colony (Ant System, edge pheromone; the seed's ACO)")
register("gsa", gsa, GSAOptions, "gravitational search over random-key routes (the seed's Sec. 3.4)")
register("fusion-aco", fusion_aco, FusionOptions,
         "GSA-seeded layered multi-heuristic ant colony with node pheromone (the seed's N-ACO)")

__all__ = ["PLANNERS", "Objective", "PlannerInfo", "RouteQuery", "RouteResult", "Status", "as_rng",
           "get_planner", "list_planners", "make_query", "plan_route", "register", "route_metrics"]
