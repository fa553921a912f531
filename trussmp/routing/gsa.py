"""Gravitational search algorithm over random-key routes (the seed's Sec. 3.4, Eqs. 14-17).

Encoding: an agent's position x is one key per node (D = number of nodes). It is
decoded by a greedy walk from the start: at node w the walk moves to the unvisited
neighbour j with the smallest score ``(d_wj + d_jE) * exp(-key_weight * x_j)``
(a high key pulls the walk through j), and backtracks from a node with no unvisited
neighbour (the node stays excluded). Decoding therefore always yields a simple,
valid route when one exists, and any simple route is the decoding of some keys.

Search (Rashedi et al. 2009 as the seed cites it): fitness = route cost (smaller is
better); masses M_i = m_i / sum m, m_i = (fit_i - worst) / (best - worst) (Eq. 15 as
standard GSA; ``mass_rule="printed"`` uses the printed fit*worst/(best-worst));
G(t) = G0 exp(-a t / T); the Kbest heaviest agents, shrinking linearly from all to
one, attract: a_i = G(t) sum_j rand_j M_j (x_j - x_i) / (R_ij + eps) (Eq. 14 divided by
the passive mass; R_ij is the RMS key distance); v <- rand * v + a (Eq. 16); x <- x + v
(Eq. 17).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from ..errors import OptionError
from ._colony import (
    MAX_GSA_AGENTS,
    MAX_ITERATIONS,
    ColonyLog,
    Walk,
    check_choice,
    check_float,
    check_int,
    cost_function,
    unreachable,
    walk,
)
from .base import RouteQuery, RouteResult

log = logging.getLogger(__name__)

MASS_RULES = ("standard", "printed")
#: most keys (agents x nodes) one search may hold; each of its few arrays takes 8 bytes a key
MAX_KEYS = 20_000_000
#: random numbers drawn at once for the attraction step
_DRAW_BLOCK = 1_000_000


@dataclass(frozen=True)
class GSAOptions:
    """GSA parameters: ``agents``, ``iterations`` T, ``g0`` and ``decay`` a of G(t) (Eq. 14),
    ``key_weight`` of the decoder, ``mass_rule`` for Eq. 15, ``eps`` of Eq. 14."""

    agents: int = 10
    iterations: int = 10
    g0: float = 1.0
    decay: float = 10.0
    key_weight: float = 1.0
    mass_rule: str = "standard"
    eps: float = 1e-9

    def __post_init__(self) -> None:
        check_int("agents", self.agents, 1, MAX_GSA_AGENTS)
        check_int("iterations", self.iterations, 1, MAX_ITERATIONS)
        check_float("g0", self.g0)
        check_float("decay", self.decay)
        check_float("key_weight", self.key_weight)
        check_choice("mass_rule", self.mass_rule, MASS_RULES)
        check_float("eps", self.eps, lo_open=True)


def decode(start: int, goal: int, indptr: list[int], indices: list[int], weights: list[float],
           d_goal: list[float], pull: list[float], n_nodes: int, query: RouteQuery | None = None) -> Walk:
    """Greedy walk with backtracking; ``pull[j] = exp(-key_weight * x_j)``.

    Returns (route or None, CSR entries used, moves made); with ``query`` the walk gives
    up once its time limit has passed.
    """
    visited = bytearray(n_nodes)

    def choose(w: int) -> int:
        best_k = -1
        best_s = math.inf
        for k in range(indptr[w], indptr[w + 1]):
            j = indices[k]
            if not visited[j]:
                s = (weights[k] + d_goal[j]) * pull[j]
                if s < best_s:
                    best_s, best_k = s, k
        return best_k

    return walk(start, goal, indices, visited, choose, query=query)


def masses(fit: np.ndarray, rule: str) -> np.ndarray:
    """Normalised masses from costs (Eq. 15); equal masses when all costs tie."""
    best, worst = float(fit.min()), float(fit.max())
    if not math.isfinite(worst) or worst - best <= 1e-12 * max(1.0, abs(worst)):
        finite = np.isfinite(fit)
        if not finite.all() and finite.any():  # agents without a route weigh nothing
            m = finite.astype(float)
            return m / m.sum()
        return np.full(len(fit), 1.0 / len(fit))
    if rule == "standard":
        m = (fit - worst) / (best - worst)
    else:  # Eq. 15 as printed; normalising by the sum makes every mass positive again
        m = fit * worst / (best - worst)
    s = m.sum()
    return m / s if s != 0 else np.full(len(fit), 1.0 / len(fit))


def run_gsa(query: RouteQuery, options: GSAOptions, rng: np.random.Generator) -> tuple[ColonyLog, bool]:
    """Run the search; returns the log (best route, history) and whether time ran out."""
    g = query.graph
    n = g.n_nodes
    indptr, indices, weights = g.adjacency_lists
    start, goal = query.start, query.goal
    d_goal = np.linalg.norm(g.xyz - g.xyz[goal], axis=1).tolist()
    cost_of = cost_function(query)
    a_n, t_max = options.agents, options.iterations
    if a_n * n > MAX_KEYS:
        raise OptionError(f"agents: {a_n} agents x {n} nodes exceeds {MAX_KEYS} keys; use fewer agents")
    x = rng.random((a_n, n))
    v = np.zeros_like(x)
    book = ColonyLog()
    timed_out = False
    for t in range(t_max):
        pulls = np.exp(-options.key_weight * x)
        agents = (decode(start, goal, indptr, indices, weights, d_goal, pull.tolist(), n, query) for pull in pulls)
        _, costs, _, timed_out = book.iterate(query, a_n, agents, cost_of)
        if timed_out:
            break
        fit = np.asarray(costs)
        mass = masses(fit, options.mass_rule)
        gt = options.g0 * math.exp(-options.decay * t / t_max)
        k_best = max(1, round(a_n - (a_n - 1) * t / max(1, t_max - 1)))
        heavy = np.argsort(-mass, kind="stable")[:k_best]
        acc = np.zeros_like(x)
        # rows of the (agents, Kbest) random draw in blocks: the same numbers as one draw, bounded memory
        rows = max(1, _DRAW_BLOCK // k_best)
        for lo in range(0, a_n, rows):
            hi = min(a_n, lo + rows)
            r = rng.random((hi - lo, k_best))
            xs = x[lo:hi]
            for col, j in enumerate(heavy):
                if query.out_of_time():
                    return book, True
                diff = x[j] - xs
                dist = np.sqrt(np.einsum("ij,ij->i", diff, diff) / n)
                acc[lo:hi] += (r[:, col] * mass[j] / (dist + options.eps))[:, None] * diff
        v = rng.random((a_n, 1)) * v + gt * acc
        x = x + v
    return book, timed_out


def gsa(query: RouteQuery, options: GSAOptions, rng: np.random.Generator) -> RouteResult:
    """GSA as a planner on its own."""
    name = "gsa"
    early = unreachable(query, name)
    if early is not None:
        return early
    book, timed_out = run_gsa(query, options, rng)
    log.debug("gsa: best %.6g after %d iterations", book.best_cost, len(book.history))
    return book.result(query, name, timed_out)
