"""What the population planners (ACO, GSA, fusion) share.

Option checks, the route cost, the agent walk with backtracking, the roulette wheel,
one iteration over all agents and the per-iteration log (history, first iteration
reaching the final best, iteration at which all agents agree).
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Iterator, Sequence

import numpy as np

from ..errors import OptionError
from ..safe_input import short
from .base import RouteQuery, RouteResult, Status, make_result, route_cost, route_metrics

_COST_RTOL = 1e-9
#: a walk checks the time limit every this many moves
_CHECK_EVERY = 1024

#: (route or None, CSR entries used, moves made)
Walk = tuple[list[int] | None, list[int], int]


# --- option checks ---------------------------------------------------------------------------------------------

#: upper bounds of the size options, checked before any work
MAX_ANTS = 100_000
MAX_GSA_AGENTS = 10_000
MAX_ITERATIONS = 1_000_000


def check_int(name: str, value: object, minimum: int = 1, maximum: int | None = None) -> None:
    """Raise OptionError naming ``name`` unless ``value`` is an integer in [``minimum``, ``maximum``]."""
    if (isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum
            or (maximum is not None and value > maximum)):
        upto = f" and <= {maximum}" if maximum is not None else ""
        raise OptionError(f"{name}: expected an integer >= {minimum}{upto}, got {short(value)}")


def check_float(name: str, value: object, lo: float = 0.0, hi: float = math.inf, lo_open: bool = False,
                hi_open: bool = False) -> None:
    """Raise OptionError naming ``name`` unless ``value`` is a finite number in the interval."""
    ok = not isinstance(value, bool) and isinstance(value, (int, float, np.integer, np.floating))
    if ok:
        v = float(value) if abs(value) < 1e300 else math.inf  # type: ignore[arg-type]
        ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        lb, rb = "(" if lo_open else "[", ")" if hi_open or hi == math.inf else "]"
        raise OptionError(f"{name}: expected a finite number in {lb}{lo}, {hi}{rb}, got {short(value)}")


def check_choice(name: str, value: object, choices: Sequence[str]) -> None:
    if value not in choices:
        raise OptionError(f"{name}: expected one of {', '.join(choices)}, got {short(value)}")


# --- shared machinery ------------------------------------------------------------------------------------------

def cost_function(query: RouteQuery) -> Callable[[list[int], float], float]:
    """Cost of a route (node indices) given its length in metres, under the query's objective."""
    obj = query.objective
    if obj.kind == "length":
        return lambda route, length: length
    if obj.kind == "steps":
        return lambda route, length: float(len(route) - 1)
    graph = query.graph
    return lambda route, length: route_cost(route_metrics(graph, route, obj), obj)


def python_rng(rng: np.random.Generator) -> random.Random:
    """A fast scalar generator seeded from ``rng`` (same seed, same draws)."""
    return random.Random(int(rng.integers(0, 2**63 - 1)))


def roulette(cand: list[tuple[int, float]], total: float, rand: Callable[[], float]) -> int:
    """Pick an entry of ``cand`` ((entry, weight) pairs) with probability weight / ``total``.

    Uniform when every weight underflowed (``total`` 0).
    """
    if total > 0.0:
        r = rand() * total
        for k, p in cand:
            r -= p
            if r <= 0.0:
                return k
        return cand[-1][0]
    return cand[int(rand() * len(cand))][0]


def walk(start: int, goal: int, indices: list[int], visited: bytearray, choose: Callable[[int], int],
         backtrack: bool = True, query: RouteQuery | None = None) -> Walk:
    """One agent's walk from ``start`` to ``goal`` over CSR entries.

    ``choose(w)`` returns the CSR entry to take from node ``w`` (its target not yet in
    ``visited``), or -1 at a dead end: there the walk steps back (the dead node stays
    excluded) or, without ``backtrack``, gives up. ``visited`` must be all zero and is
    left dirty; with ``query`` the walk gives up once its time limit has passed.
    """
    path = [start]
    used: list[int] = []
    visited[start] = 1
    moves = 0
    while path[-1] != goal:
        moves += 1
        if moves % _CHECK_EVERY == 0 and query is not None and query.out_of_time():
            return None, used, moves
        k = choose(path[-1])
        if k < 0:
            if not backtrack or len(path) == 1:
                return None, used, moves
            path.pop()
            used.pop()
            continue
        j = indices[k]
        visited[j] = 1
        path.append(j)
        used.append(k)
    return path, used, moves


class ColonyLog:
    """Per-iteration history and the convergence indices of Table 4."""

    def __init__(self) -> None:
        self.history: list[dict[str, float]] = []
        self.best_route: list[int] | None = None
        self.best_cost = math.inf
        self.converged_iteration: int | None = None
        self.moves = 0

    def iterate(self, query: RouteQuery, n_agents: int, walks: Iterator[Walk],
                cost_of: Callable[[list[int], float], float]
                ) -> tuple[list[list[int] | None], list[float], list[list[int]], bool]:
        """Run one iteration: take the ``n_agents`` lazy ``walks`` (fewer once time runs out) and log it.

        Returns the routes (None: no route), their costs, the CSR entries each used and
        whether the time limit was reached.
        """
        weights = query.graph.adjacency_lists[2]
        routes: list[list[int] | None] = []
        costs: list[float] = []
        used_all: list[list[int]] = []
        timed_out = False
        for route, used, moves in walks:
            self.moves += moves
            routes.append(route)
            used_all.append(used)
            costs.append(cost_of(route, math.fsum(weights[k] for k in used)) if route is not None else math.inf)
            if query.out_of_time():
                timed_out = True
                break
        self.record(routes, costs, n_agents)
        return routes, costs, used_all, timed_out

    def record(self, routes: list[list[int] | None], costs: list[float], n_agents: int) -> None:
        """Log one iteration: ``routes``/``costs`` of the agents that finished (None: discarded)."""
        it = len(self.history) + 1
        done = [(c, r) for r, c in zip(routes, costs) if r is not None]
        it_best = math.inf
        mean = math.inf
        if done:
            it_best, r_best = min(done, key=lambda cr: cr[0])
            mean = math.fsum(c for c, _ in done) / len(done)
            if it_best < self.best_cost * (1 - _COST_RTOL):
                self.best_cost, self.best_route = it_best, list(r_best)
            if (self.converged_iteration is None and len(done) == n_agents
                    and all(r == done[0][1] for _, r in done)):
                self.converged_iteration = it
        self.history.append({"iteration": it, "best_cost": it_best, "mean_cost": mean,
                             "best_so_far": self.best_cost})

    def first_best_iteration(self) -> int | None:
        if self.best_route is None:
            return None
        tol = abs(self.best_cost) * _COST_RTOL
        return next((int(h["iteration"]) for h in self.history if h["best_cost"] <= self.best_cost + tol), None)

    def result(self, query: RouteQuery, name: str, timed_out: bool, **extra: object) -> RouteResult:
        # the time limit is a safety stop: a route found before it fired says so (flag + message)
        ext = {"first_best_iteration": self.first_best_iteration(),
               "converged_iteration": self.converged_iteration, "time_limit_reached": timed_out, **extra}
        msg = f"time limit {query.time_limit} s reached" if timed_out else ""
        if self.best_route is None:
            status = Status.TIME_LIMIT if timed_out else Status.NO_ROUTE
            return make_result(query, name, None, status, iterations=len(self.history), history=self.history,
                               expansions=self.moves, message=msg or "no agent reached the goal", extra=ext)
        return make_result(query, name, self.best_route, Status.FOUND, iterations=len(self.history),
                           history=self.history, expansions=self.moves, message=msg, extra=ext)


def unreachable(query: RouteQuery, name: str) -> RouteResult | None:
    """NO_ROUTE at once when start and goal lie in different components."""
    if query.graph.connected(query.start, query.goal):
        return None
    return make_result(query, name, None, Status.NO_ROUTE, iterations=0, history=[],
                       message="goal is not connected to start by steps within reach",
                       extra={"first_best_iteration": None, "converged_iteration": None,
                              "time_limit_reached": False})
