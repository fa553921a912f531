"""Traditional ant colony optimisation (Ant System) on the step graph.

The seed's baseline ("ACO", Sec. 4, Table 3): pheromone on steps (edges), heuristic
eta = 1/d_ij, ants pick the next node by roulette wheel over the unvisited
neighbours with weight tau^alpha * eta^beta, every ant deposits Q/L on its steps
after the evaporation tau <- (1 - rho) tau. Ants that reach a node with no unvisited
neighbour backtrack (the dead node stays excluded) unless ``dead_end="discard"``, so
every ant reaches the goal whenever the goal is reachable.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ._colony import (
    MAX_ANTS,
    MAX_ITERATIONS,
    ColonyLog,
    Walk,
    check_choice,
    check_float,
    check_int,
    cost_function,
    python_rng,
    roulette,
    unreachable,
    walk,
)
from .base import RouteQuery, RouteResult

log = logging.getLogger(__name__)

DEAD_END_RULES = ("backtrack", "discard")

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
        check_int("ants", self.ants, 1, MAX_ANTS)
        check_int("iterations", self.iterations, 1, MAX_ITERATIONS)
        check_float("alpha", self.alpha)
        check_float("beta", self.beta)
        check_float("rho", self.rho, 0.0, 1.0)
        check_float("q", self.q, lo_open=True)
        check_float("tau0", self.tau0, lo_open=True)
        check_choice("heuristic", self.heuristic, ("step", "goal"))
        check_choice("dead_end", self.dead_end, DEAD_END_RULES)


def ant_walk(start: int, goal: int, indptr: list[int], indices: list[int], weight: list[float],
             visited: bytearray, rand: Callable[[], float], backtrack: bool,
             query: RouteQuery | None = None) -> Walk:
    """One ant's roulette-wheel walk; ``weight[k]`` is the selection weight of CSR entry k.

    Returns (route or None, CSR entries used, moves made). ``visited`` must be all zero
    and is left dirty.
    """
    def choose(w: int) -> int:
        total = 0.0
        cand: list[tuple[int, float]] = []
        for k in range(indptr[w], indptr[w + 1]):
            if not visited[indices[k]]:
                p = weight[k]
                total += p
                cand.append((k, p))
        return roulette(cand, total, rand) if cand else -1

    return walk(start, goal, indices, visited, choose, backtrack, query)


def aco(query: RouteQuery, options: ACOOptions, rng: np.random.Generator) -> RouteResult:
    """Ant System with edge pheromone (the seed's traditional ACO)."""
    name = "aco"
    early = unreachable(query, name)
    if early is not None:
        return early
    g = query.graph
    rand = python_rng(rng).random
    indptr, indices, _ = g.adjacency_lists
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
        ants = (ant_walk(start, goal, indptr, indices, weight, bytearray(g.n_nodes), rand, backtrack, query)
                for _ant in range(options.ants))
        routes, costs, used_all, timed_out = book.iterate(query, options.ants, ants, cost_of)
        tau *= 1.0 - options.rho
        for route, used, c in zip(routes, used_all, costs):
            if route is not None and used:
                np.add.at(tau, edge_of[np.asarray(used)], options.q / max(c, 1e-12))
        if timed_out:
            break
    log.debug("aco: best %.6g after %d iterations", book.best_cost, len(book.history))
    return book.result(query, name, timed_out)
