"""The seed's improved algorithm ("N-ACO"): GSA-seeded node-pheromone ant colony (Sec. 3).

Per query, once:

* layers (Sec. 3.2.1): nodes are projected on the unit vector u from start to goal
  and binned by ``layer_thickness``; lateral axis e1 = u x z (or x when u is vertical),
  vertical axis e2 = e1 x u.
* searchable window (Sec. 3.2.2): from node w the candidates are the unvisited
  neighbours j in a layer nearer the goal's layer with |lateral offset| <= x_max and
  |vertical offset| <= z_max (in ``grid`` units). With none, the window widens to any
  nearer layer, then to the same layer, then to every unvisited neighbour; a node with
  no unvisited neighbour makes the ant backtrack. So the planner finds a route
  whenever one exists.
* obstacle-avoidance factor G (Eqs. 4-6): over the truss nodes within reach of j and
  inside j's window, G_j = (1 + free) / (1 + all) (free: not blocked, clear of obstacles).
* gravitational factor Q (Eq. 7): ``q_reading="target"`` (the text: attraction to the
  goal) Q_j = 1 / (1 + |P_j - P_E| / grid); ``"step"`` (as printed) Q_wj = 1 / (1 + d_wj / grid).
* target angle (Eqs. 8-9): theta_j = angle between P_s P_E and P_j P_E (dot product),
  phi_j = theta_j + epsilon.

Per iteration Nc: xi = xi0 + (1 - xi0) Nc / Nc_max (Eq. 11 read as a schedule;
``xi_schedule="printed"`` uses Nc_max / Nc), R_j = 1 / (phi_j + xi) (Eq. 10),
H = G Q R (Eq. 12), transition weight tau_j^alpha H^beta over the candidates (Eq. 13),
rho = rho0 + (1 - rho0) Nc / Nc_max capped at 1 (Eq. 19), then Eq. 18.

Pheromone lives on nodes (Sec. 3.3): tau = tau0 everywhere plus tau_G on the nodes of
GSA's best route (Sec. 3.4 Step 6). Eq. 18 (``pheromone_rule="deposit"``): tau <- (1 - rho)
tau everywhere, plus q / L on the nodes of the iteration-best route; ``"printed"``:
tau <- tau_G + (1 - rho) tau on the iteration-best route's nodes only.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..errors import OptionError
from ..safe_input import short
from ._colony import (
    MAX_ANTS,
    MAX_GSA_AGENTS,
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
from .gsa import GSAOptions, run_gsa

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class FusionOptions:
    """Parameters of the fusion algorithm; defaults from the seed's Table 2 where given.

    ``ants`` N, ``iterations`` Nc; ``alpha``, ``beta`` (Eq. 13); ``tau0``, ``tau_g`` initial
    pheromone and GSA bonus; ``rho0`` (Eq. 19); ``xi0`` (Eq. 11); ``nc_max`` Nc_max of
    Eqs. 11, 19 (None: ``iterations``); ``epsilon`` (Eq. 9, rad); ``q`` deposit (Q/L, L in
    metres); ``x_max``, ``z_max`` window half-sizes and ``grid`` (m, None: shortest step);
    ``layer_thickness`` (m, None: half the shortest step); ``layered=False`` drops the
    window (every unvisited neighbour is a candidate); ``gsa_agents``, ``gsa_iterations``
    (0: no GSA seeding); the readings ``q_reading``, ``xi_schedule``, ``pheromone_rule``,
    ``mass_rule``.
    """

    ants: int = 10
    iterations: int = 10
    alpha: float = 1.0
    beta: float = 5.0
    tau0: float = 0.55
    rho0: float = 0.3
    xi0: float = 0.75
    tau_g: float = 0.5
    nc_max: int | None = 50
    epsilon: float = 0.01
    q: float = 1.0
    x_max: float = 1.0
    z_max: float = 1.0
    grid: float | None = None
    layer_thickness: float | None = None
    layered: bool = True
    gsa_agents: int = 10
    gsa_iterations: int = 10
    q_reading: str = "target"
    xi_schedule: str = "increasing"
    pheromone_rule: str = "deposit"
    mass_rule: str = "standard"

    def __post_init__(self) -> None:
        check_int("ants", self.ants, 1, MAX_ANTS)
        check_int("iterations", self.iterations, 1, MAX_ITERATIONS)
        check_float("alpha", self.alpha)
        check_float("beta", self.beta)
        check_float("tau0", self.tau0, lo_open=True)
        check_float("rho0", self.rho0, 0.0, 1.0)
        check_float("xi0", self.xi0, 0.0, 1.0)
        check_float("tau_g", self.tau_g)
        if self.nc_max is not None:
            check_int("nc_max", self.nc_max, 1, MAX_ITERATIONS)
        check_float("epsilon", self.epsilon, lo_open=True)
        check_float("q", self.q)
        check_float("x_max", self.x_max, 1.0)
        check_float("z_max", self.z_max, 1.0)
        if self.grid is not None:
            check_float("grid", self.grid, lo_open=True)
        if self.layer_thickness is not None:
            check_float("layer_thickness", self.layer_thickness, lo_open=True)
        if not isinstance(self.layered, bool):
            raise OptionError(f"layered: expected True or False, got {short(self.layered)}")
        check_int("gsa_agents", self.gsa_agents, 1, MAX_GSA_AGENTS)
        check_int("gsa_iterations", self.gsa_iterations, 0, MAX_ITERATIONS)
        check_choice("q_reading", self.q_reading, ("target", "step"))
        check_choice("xi_schedule", self.xi_schedule, ("increasing", "printed"))
        check_choice("pheromone_rule", self.pheromone_rule, ("deposit", "printed"))
        check_choice("mass_rule", self.mass_rule, ("standard", "printed"))


@dataclass
class FusionPrep:
    """Per-query data, computed once: candidate tier per CSR entry and static factors."""

    tier: list[int]
    node_static: np.ndarray
    edge_factor: list[float]
    phi: np.ndarray
    layer: np.ndarray
    g_factor: np.ndarray


def prepare(query: RouteQuery, options: FusionOptions) -> FusionPrep:
    """Layers, windows, G (Eqs. 4-6), Q (Eq. 7) and phi (Eqs. 8-9) for one query."""
    g = query.graph
    xyz = g.xyz
    ps, pe = xyz[query.start], xyz[query.goal]
    shortest = float(g.weights.min()) if len(g.weights) else 1.0
    grid = options.grid or shortest
    thick = options.layer_thickness or 0.5 * shortest
    u = (pe - ps) / np.linalg.norm(pe - ps)
    e1 = np.cross(u, (0.0, 0.0, 1.0))
    if np.linalg.norm(e1) < 1e-9:
        e1 = np.cross(u, (1.0, 0.0, 0.0))
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(e1, u)
    rel = xyz - ps
    layer = np.floor(rel @ u / thick).astype(np.int64)
    lat, vert = rel @ e1, rel @ e2
    xw, zw = options.x_max * grid * (1 + 1e-9), options.z_max * grid * (1 + 1e-9)

    to_go = np.abs(layer - layer[query.goal])  # layers left to the goal's layer

    def in_window(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ahead = to_go[b] < to_go[a]
        return ahead, ahead & (np.abs(lat[b] - lat[a]) <= xw) & (np.abs(vert[b] - vert[a]) <= zw)

    rows = np.repeat(np.arange(g.n_nodes), np.diff(g.indptr))
    ahead, win = in_window(rows, g.indices)
    if options.layered:
        same = to_go[g.indices] == to_go[rows]
        tier = np.where(win, 0, np.where(ahead, 1, np.where(same, 2, 3)))
    else:
        tier = np.zeros(len(rows), dtype=np.int64)
    # Eqs. 4-6 over all truss nodes (blocked and obstacle-covered ones included)
    pairs = cKDTree(xyz).query_pairs(g.reach_max, output_type="ndarray")
    a = np.concatenate([pairs[:, 0], pairs[:, 1]]) if len(pairs) else np.zeros(0, dtype=np.int64)
    b = np.concatenate([pairs[:, 1], pairs[:, 0]]) if len(pairs) else np.zeros(0, dtype=np.int64)
    _, w_ab = in_window(a, b)
    mu = np.bincount(a[w_ab], minlength=g.n_nodes)
    mu1 = np.bincount(a[w_ab & g.usable[b]], minlength=g.n_nodes)
    g_factor = (1.0 + mu1) / (1.0 + mu)
    g_factor[query.goal] = 1.0
    to_goal = pe - xyz
    d_goal = np.linalg.norm(to_goal, axis=1)
    se = pe - ps
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = to_goal @ se / (d_goal * np.linalg.norm(se))
    theta = np.arccos(np.clip(np.nan_to_num(cos, nan=1.0), -1.0, 1.0))
    phi = theta + options.epsilon
    if options.q_reading == "target":
        node_static = g_factor / (1.0 + d_goal / grid)
        edge_factor = np.ones(len(rows))
    else:
        node_static = g_factor
        edge_factor = (1.0 / (1.0 + g.weights / grid)) ** options.beta
    return FusionPrep(tier.tolist(), node_static ** options.beta, edge_factor.tolist(), phi, layer, g_factor)


def schedule(nc: int, nc_max: int, x0: float, printed: bool = False) -> float:
    """x0 + (1 - x0) Nc / Nc_max, capped at 1 (Eqs. 11, 19); ``printed``: Nc_max / Nc (Eq. 11)."""
    if printed:
        return x0 + (1.0 - x0) * nc_max / nc
    return min(1.0, x0 + (1.0 - x0) * nc / nc_max)


def fusion_walk(start: int, goal: int, indptr: list[int], indices: list[int], tier: list[int],
                node_w: list[float], edge_w: list[float], n_nodes: int, rand: Callable[[], float],
                query: RouteQuery) -> Walk:
    """One ant: Eq. 13 over the narrowest non-empty candidate tier, backtracking at dead ends."""
    visited = bytearray(n_nodes)

    def choose(w: int) -> int:
        tiers: list[list[int]] = [[], [], [], []]
        for k in range(indptr[w], indptr[w + 1]):
            if not visited[indices[k]]:
                tiers[tier[k]].append(k)
        cand = tiers[0] or tiers[1] or tiers[2] or tiers[3]
        if not cand:
            return -1
        if len(cand) == 1:
            return cand[0]
        weighted = [(k, node_w[indices[k]] * edge_w[k]) for k in cand]
        return roulette(weighted, math.fsum(p for _, p in weighted), rand)

    return walk(start, goal, indices, visited, choose, query=query)


def fusion_aco(query: RouteQuery, options: FusionOptions, rng: np.random.Generator) -> RouteResult:
    """GSA-seeded, layered, multi-heuristic ant colony with node pheromone (the seed's N-ACO)."""
    name = "fusion-aco"
    early = unreachable(query, name)
    if early is not None:
        return early
    g = query.graph
    n = g.n_nodes
    indptr, indices, _ = g.adjacency_lists
    start, goal = query.start, query.goal
    rand = python_rng(rng).random
    tau = np.full(n, float(options.tau0))
    gsa_route: list[int] | None = None
    gsa_cost = math.inf
    timed_out = False
    if options.gsa_iterations > 0:
        gopt = GSAOptions(agents=options.gsa_agents, iterations=options.gsa_iterations, mass_rule=options.mass_rule)
        gbook, timed_out = run_gsa(query, gopt, rng)
        gsa_route, gsa_cost = gbook.best_route, gbook.best_cost
        if gsa_route is not None:
            tau[np.asarray(gsa_route)] += options.tau_g
    prep = prepare(query, options)
    nc_max = options.nc_max or options.iterations
    printed_xi = options.xi_schedule == "printed"
    cost_of = cost_function(query)
    book = ColonyLog()
    for nc in range(1, options.iterations + 1):
        if timed_out:
            break
        xi = schedule(nc, nc_max, options.xi0, printed_xi)
        node_w = (tau ** options.alpha * prep.node_static * (1.0 / (prep.phi + xi)) ** options.beta).tolist()
        ants = (fusion_walk(start, goal, indptr, indices, prep.tier, node_w, prep.edge_factor, n, rand, query)
                for _ant in range(options.ants))
        routes, costs, _, timed_out = book.iterate(query, options.ants, ants, cost_of)
        rho = schedule(nc, nc_max, options.rho0)
        done = [(c, r) for c, r in zip(costs, routes) if r is not None]
        if done:
            c_best, r_best = min(done, key=lambda cr: cr[0])
            idx = np.asarray(r_best)
            if options.pheromone_rule == "deposit":
                tau *= 1.0 - rho
                tau[idx] += options.q / max(c_best, 1e-12)
            else:
                tau[idx] = options.tau_g + (1.0 - rho) * tau[idx]
    log.debug("fusion-aco: best %.6g after %d iterations (GSA seed %.6g)", book.best_cost, len(book.history),
              gsa_cost)
    if timed_out and book.best_route is None and gsa_route is not None:  # time ran out before any ant finished
        book.best_route, book.best_cost = gsa_route, gsa_cost
    gsa_nodes = g.truss.node_ids[np.asarray(gsa_route)].tolist() if gsa_route is not None else None
    return book.result(query, name, timed_out, gsa_route=gsa_nodes, gsa_cost=gsa_cost)
