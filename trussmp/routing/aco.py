"""Traditional ant colony optimisation (Ant System) on the step graph.

The seed's baseline ("ACO", Sec. 4, Table 3): pheromone on steps (edges), heuristic
eta = 1/d_ij, ants pick the next node by roulette wheel over the unvisited
neighbours with weight tau^alpha * eta^beta, every ant deposits Q/L on its steps
after the evaporation tau <- (1 - rho) tau. Ants that reach a node with no unvisited
neighbour backtrack (the dead node stays excluded) unless ``dead_end="discard"``, so
every ant reaches the goal whenever the goal is reachable.

This module also holds what the seed's planners share: option checks, the route
cost and the per-iteration log (history, first iteration reaching the final best,
iteration at which all ants agree).
"""

from __future__ import annotations

import logging
import math
import random
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import OptionError
from .base import RouteQuery, RouteResult, Status, make_result, route_cost, route_metrics

log = logging.getLogger(__name__)

_COST_RTOL = 1e-9
#: a walk checks the time limit every this many moves
_CHECK_EVERY = 1024

DEAD_END_RULES = ("backtrack", "discard")


# --- option checks ---------------------------------------------------------------------------------------------

def check_int(name: str, value: object, minimum: int = 1) -> None:
    """Raise OptionError naming ``name`` unless ``value`` is an integer >= ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise OptionError(f"{name}: expected an integer >= {minimum}, got {value!r}")


def check_float(name: str, value: object, lo: float = 0.0, hi: float = math.inf, lo_open: bool = False,
                hi_open: bool = False) -> None:
    """Raise OptionError naming ``name`` unless ``value`` is a finite number in the interval."""
    ok = not isinstance(value, bool) and isinstance(value, (int, float, np.integer, np.floating))
    if ok:
        v = float(value)  # type: ignore[arg-type]
        ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        lb, rb = "(" if lo_open else "[", ")" if hi_open or hi == math.inf else "]"
        raise OptionError(f"{name}: expected a finite number in {lb}{lo}, {hi}{rb}, got {value!r}")


def check_choice(name: str, value: object, choices: Sequence[str]) -> None:
    if value not in choices:
        raise OptionError(f"{name}: expected one of {', '.join(choices)}, got {value!r}")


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


class ColonyLog:
    """Per-iteration history and the convergence indices of Table 4."""

    def __init__(self) -> None:
        self.history: list[dict[str, float]] = []
        self.best_route: list[int] | None = None
        self.best_cost = math.inf
        self.converged_iteration: int | None = None
        self.moves = 0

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
        return next((h["iteration"] for h in self.history if h["best_cost"] <= self.best_cost + tol), None)

    def result(self, query: RouteQuery, name: str, timed_out: bool, **extra: object) -> RouteResult:
        ext = {"first_best_iteration": self.first_best_iteration(),
               "converged_iteration": self.converged_iteration, **extra}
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
                       extra={"first_best_iteration": None, "converged_iteration": None})


# --- Ant System ------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class ACOOptions:
    """Ant System parameters (the seed's Table 2 values where it gives them).

    ``ants`` N and ``iterations`` Nc; ``alpha``, ``beta`` exponents of pheromone and
    heuristic; ``rho`` evaporation; ``q`` deposit constant (Q/L, L in metres);
    ``tau0`` initial pheromone; ``heuristic``: ``"step"`` eta = 1/d_ij (classic) or
    ``"goal"`` eta = 1/(d_ij + d_jE) (goal-directed variant, for large trusses);
    ``dead_end``: ``"backtrack"`` or ``"discard"`` an ant with no unvisited neighbour.
    """

    ants: int = 10
    iterations: int = 10
    alpha: float = 1.0
    beta: float = 5.0
    rho: float = 0.3
    q: float = 1.0
    tau0: float = 0.55
    heuristic: str = "step"
    dead_end: str = "backtrack"

    def __post_init__(self) -> None:
        check_int("ants", self.ants)
        check_int("iterations", self.iterations)
        check_float("alpha", self.alpha)
        check_float("beta", self.beta)
        check_float("rho", self.rho, 0.0, 1.0)
        check_float("q", self.q, lo_open=True)
        check_float("tau0", self.tau0, lo_open=True)
        check_choice("heuristic", self.heuristic, ("step", "goal"))
        check_choice("dead_end", self.dead_end, DEAD_END_RULES)


def ant_walk(start: int, goal: int, indptr: list[int], indices: list[int], weight: list[float],
             visited: bytearray, rand: Callable[[], float], backtrack: bool,
             query: RouteQuery | None = None) -> tuple[list[int] | None, list[int], int]:
    """One ant's roulette-wheel walk; ``weight[k]`` is the selection weight of CSR entry k.

    Returns (route or None, CSR entries used, moves made). ``visited`` must be all zero
    and is left dirty.
    """
    path = [start]
    used: list[int] = []
    visited[start] = 1
    moves = 0
    while path[-1] != goal:
        w = path[-1]
        total = 0.0
        cand: list[tuple[int, float]] = []
        for k in range(indptr[w], indptr[w + 1]):
            if not visited[indices[k]]:
                p = weight[k]
                total += p
                cand.append((k, p))
        moves += 1
        if moves % _CHECK_EVERY == 0 and query is not None and query.out_of_time():
            return None, used, moves
        if not cand:
            if not backtrack or len(path) == 1:
                return None, used, moves
            path.pop()
            used.pop()
            continue
        k = cand[-1][0]
        if total > 0.0:
            r = rand() * total
            for kk, p in cand:
                r -= p
                if r <= 0.0:
                    k = kk
                    break
        else:  # every weight underflowed: choose uniformly
            k = cand[int(rand() * len(cand))][0]
        j = indices[k]
        visited[j] = 1
        path.append(j)
        used.append(k)
    return path, used, moves


def aco(query: RouteQuery, options: ACOOptions, rng: np.random.Generator) -> RouteResult:
    """Ant System with edge pheromone (the seed's traditional ACO)."""
    name = "aco"
    early = unreachable(query, name)
    if early is not None:
        return early
    g = query.graph
    rand = python_rng(rng).random
    indptr, indices, weights = g.adjacency_lists
    start, goal = query.start, query.goal
    eta = 1.0 / g.weights
    if options.heuristic == "goal":
        d_goal = np.linalg.norm(g.xyz - g.xyz[goal], axis=1)
        eta = 1.0 / (g.weights + d_goal[g.indices])
    eta_beta = eta ** options.beta
    edge_of = g.edge_of
    tau = np.full(g.n_steps, float(options.tau0))
    cost_of = cost_function(query)
    backtrack = options.dead_end == "backtrack"
    book = ColonyLog()
    timed_out = False
    for _ in range(options.iterations):
        weight = (tau[edge_of] ** options.alpha * eta_beta).tolist()
        routes: list[list[int] | None] = []
        costs: list[float] = []
        used_all: list[list[int]] = []
        for _ant in range(options.ants):
            route, used, moves = ant_walk(start, goal, indptr, indices, weight, bytearray(g.n_nodes), rand,
                                          backtrack, query)
            book.moves += moves
            routes.append(route)
            used_all.append(used)
            costs.append(cost_of(route, math.fsum(weights[k] for k in used)) if route is not None else math.inf)
            if query.out_of_time():
                timed_out = True
                break
        book.record(routes, costs, options.ants)
        tau *= 1.0 - options.rho
        for route, used, c in zip(routes, used_all, costs):
            if route is not None and used:
                np.add.at(tau, edge_of[np.asarray(used)], options.q / max(c, 1e-12))
        if timed_out:
            break
    log.debug("aco: best %.6g after %d iterations", book.best_cost, len(book.history))
    return book.result(query, name, timed_out)


def _register() -> None:
    from . import register

    register("aco", aco, ACOOptions, "traditional ant colony (Ant System, edge pheromone; the seed's ACO)")


_register()
