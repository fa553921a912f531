"""What every route planner shares: the query, the objective, the result, Eq. 20."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import OptionError
from ..safe_input import short
from ..status import Status
from ..steps import StepGraph

OBJECTIVES = ("length", "steps", "turns")


def _number(value: object) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


@dataclass(frozen=True)
class Objective:
    """What a route costs.

    ``length``: metres walked (the seed's objective). ``steps``: number of steps.
    ``turns``: length + ``turn_penalty`` (m) per turn, a turn being a change of step
    direction by more than ``turn_tol_deg``.
    """

    kind: str = "length"
    turn_penalty: float = 0.25
    turn_tol_deg: float = 1.0

    def __post_init__(self) -> None:
        if not isinstance(self.kind, str) or self.kind not in OBJECTIVES:
            raise OptionError(f"objective: unknown objective {short(self.kind)} (known: {', '.join(OBJECTIVES)})")
        if not _number(self.turn_penalty) or not 0 <= self.turn_penalty < 1e300:
            raise OptionError(f"turn_penalty: must be >= 0, got {short(self.turn_penalty)}")
        if not _number(self.turn_tol_deg) or not 0 <= self.turn_tol_deg < 180:
            raise OptionError(f"turn_tol_deg: must be in [0, 180), got {short(self.turn_tol_deg)}")

    @property
    def cos_tol(self) -> float:
        return math.cos(math.radians(self.turn_tol_deg))


@dataclass(frozen=True)
class IndexWeights:
    """Weights i, j, k of the seed's path evaluation index, Eq. 20 (default 0.1 each)."""

    i: float = 0.1
    j: float = 0.1
    k: float = 0.1


@dataclass(frozen=True)
class RouteMetrics:
    length: float
    steps: int
    turns: int
    height_sd: float
    index: float


def route_metrics(graph: StepGraph, route_idx: list[int] | np.ndarray, objective: Objective | None = None,
                  weights: IndexWeights = IndexWeights()) -> RouteMetrics:
    """Length (m), steps, turns and the Eq. 20 index of a route given as node indices.

    Eq. 20: I = i*L + j*h + k*T with L the length and h the standard deviation of the
    route's node heights, both in mm as in the seed's tables, T the number of turns.
    """
    objective = objective or Objective()
    pts = graph.xyz[np.asarray(route_idx, dtype=np.int64)].tolist()
    if len(pts) < 2:
        return RouteMetrics(0.0, 0, 0, 0.0, 0.0)
    # plain Python: routes are short, and this runs once per ant per iteration
    seg = [(b[0] - a[0], b[1] - a[1], b[2] - a[2]) for a, b in zip(pts, pts[1:])]
    seg_len = [math.sqrt(x * x + y * y + z * z) for x, y, z in seg]
    length = math.fsum(seg_len)
    cos_tol = objective.cos_tol - 1e-12
    turns = sum(
        1
        for (a, la), (b, lb) in zip(zip(seg, seg_len), zip(seg[1:], seg_len[1:]))
        if (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / (la * lb) < cos_tol
    )
    zs = [p[2] for p in pts]
    mean_z = math.fsum(zs) / len(zs)
    h = math.sqrt(math.fsum((z - mean_z) ** 2 for z in zs) / len(zs))
    index = weights.i * length * 1000 + weights.j * h * 1000 + weights.k * turns
    return RouteMetrics(length, len(seg), turns, h, index)


def route_cost(metrics: RouteMetrics, objective: Objective) -> float:
    if objective.kind == "length":
        return metrics.length
    if objective.kind == "steps":
        return float(metrics.steps)
    return metrics.length + objective.turn_penalty * metrics.turns


@dataclass
class RouteQuery:
    """A validated query handed to a planner: node *indices* and the objective."""

    graph: StepGraph
    start: int
    goal: int
    objective: Objective = field(default_factory=Objective)
    time_limit: float | None = None
    t0: float = field(default_factory=time.perf_counter)

    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def out_of_time(self) -> bool:
        return self.time_limit is not None and self.elapsed() > self.time_limit


@dataclass
class RouteResult:
    """The typed answer of every route planner."""

    planner: str
    status: Status
    nodes: list[int]
    length: float = math.inf
    cost: float = math.inf
    index: float = math.inf
    steps: int = 0
    turns: int = 0
    height_sd: float = 0.0
    objective: str = "length"
    expansions: int = 0
    iterations: int = 0
    time_s: float = 0.0
    history: list[dict[str, float]] | None = None
    message: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def found(self) -> bool:
        return self.status is Status.FOUND

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "planner": self.planner,
            "status": str(self.status),
            "nodes": list(self.nodes),
            "length_m": self.length if self.found else None,
            "length_mm": self.length * 1000 if self.found else None,
            "cost": self.cost if self.found else None,
            "index": self.index if self.found else None,
            "steps": self.steps,
            "turns": self.turns,
            "height_sd_m": self.height_sd,
            "objective": self.objective,
            "expansions": self.expansions,
            "iterations": self.iterations,
            "time_s": self.time_s,
            "message": self.message,
        }
        if self.history is not None:
            d["history"] = self.history
        d.update(self.extra)
        return d


def make_result(query: RouteQuery, planner: str, route_idx: list[int] | None, status: Status | None = None,
                **kw: Any) -> RouteResult:
    """Build a RouteResult from a route of node indices (or ``None`` for no route)."""
    t = query.elapsed()
    obj = query.objective
    if route_idx is None:
        return RouteResult(planner, status or Status.NO_ROUTE, [], objective=obj.kind, time_s=t, **kw)
    m = route_metrics(query.graph, route_idx, obj)
    nodes = query.graph.truss.node_ids[np.asarray(route_idx, dtype=np.int64)].tolist()
    return RouteResult(planner, status or Status.FOUND, nodes, m.length, route_cost(m, obj), m.index, m.steps,
                       m.turns, m.height_sd, obj.kind, time_s=t, **kw)
