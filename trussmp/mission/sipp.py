"""Safe-interval path planning (SIPP) of one robot over its states in continuous time.

Phillips and Likhachev's SIPP, as the low level of CCBS (Andreychuk et al., "Multi-agent
pathfinding with continuous time"): a search node is a state and one of its *safe
intervals* (maximal periods in which the robot may wait there), reached at the
earliest possible time; a successor is a swing started as early as the constraints
allow after waiting. Constraints (:class:`Constraints`) forbid

* a ball head (node) in an interval: no state naming it, no swing holding it;
* a state in an interval (the robot may not be docked there then);
* starting a given swing in an interval (CCBS's action constraint).

The robot stays docked at its goal for good, so the goal is a goal state whose safe
interval never ends. Work is bounded by ``max_expansions`` and the plan by ``horizon``
(s); both make an unsolvable query end with a status.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field

from .timeline import BANNED, INF, DurationModel, Heuristic, StateSpace, Swing, TimedRoute, complement, merge

_EPS = 1e-9


@dataclass
class Constraints:
    """Forbidden intervals [a, b) of one robot (node indices, state ids, (state, next node) swings)."""

    nodes: dict[int, list[tuple[float, float]]] = field(default_factory=dict)
    states: dict[int, list[tuple[float, float]]] = field(default_factory=dict)
    starts: dict[tuple[int, int], list[tuple[float, float]]] = field(default_factory=dict)

    def copy(self) -> Constraints:
        return Constraints(dict(self.nodes), dict(self.states), dict(self.starts))

    def forbid_node(self, v: int, a: float, b: float) -> None:
        self.nodes[v] = merge([*self.nodes.get(v, []), (a, b)])

    def forbid_state(self, s: int, a: float, b: float) -> None:
        self.states[s] = merge([*self.states.get(s, []), (a, b)])

    def forbid_start(self, s: int, n: int, a: float, b: float) -> None:
        self.starts[(s, n)] = merge([*self.starts.get((s, n), []), (a, b)])

    def count(self) -> int:
        return sum(len(v) for d in (self.nodes, self.states, self.starts) for v in d.values())


@dataclass
class SippResult:
    route: TimedRoute | None
    expansions: int
    reason: str = ""


def _push_past(t: float, d: float, intervals: list[tuple[float, float]]) -> float:
    """Earliest t' >= t such that [t', t' + d) misses every interval (sorted, merged)."""
    for a, b in intervals:
        if b <= t + _EPS:
            continue
        if a >= t + d - _EPS:
            break
        t = b
    return t


def _start_ok(t: float, intervals: list[tuple[float, float]]) -> float:
    """Earliest t' >= t not inside a forbidden start interval."""
    for a, b in intervals:
        if a - _EPS <= t < b:
            t = b
    return t


class Sipp:
    """SIPP for one robot; ``shared`` holds constraints that apply to every robot (moving obstacles)."""

    def __init__(self, space: StateSpace, model: DurationModel, heuristic: Heuristic,
                 shared: Constraints | None = None) -> None:
        self.space, self.model, self.h = space, model, heuristic
        self.shared = shared or Constraints()

    def _node_forbidden(self, cons: Constraints, v: int) -> list[tuple[float, float]]:
        a, b = cons.nodes.get(v), self.shared.nodes.get(v)
        if a and b:
            return merge(a + b)
        return a or b or []

    def safe_intervals(self, cons: Constraints, s: int) -> list[tuple[float, float]]:
        p, c = self.space.nodes(s)
        bad = list(self._node_forbidden(cons, c))
        if p is not None:
            bad += self._node_forbidden(cons, p)
        bad += cons.states.get(s, []) + self.shared.states.get(s, [])
        return complement(merge(bad))

    def plan(self, start: int, goal: int, cons: Constraints, horizon: float = INF,
             max_expansions: int = 200_000) -> SippResult:
        """Earliest-arrival timed route from ``(None, start)`` at t = 0 to a goal state held for good."""
        sp, model = self.space, self.model
        h = self.h.to_goal(goal)
        s0 = sp.state(None, start)
        if h[s0] >= BANNED:
            return SippResult(None, 0, f"no route from node index {start} to {goal} on the step graph")
        iv0 = self.safe_intervals(cons, s0)
        if not iv0 or iv0[0][0] > _EPS:
            return SippResult(None, 0, "the start node is not free at t = 0")
        intervals: dict[int, list[tuple[float, float]]] = {s0: iv0}
        best: dict[tuple[int, int], float] = {(s0, 0): 0.0}
        parent: dict[tuple[int, int], tuple[tuple[int, int], int, float, float, int]] = {}
        heap = [(h[s0], 0.0, s0, 0)]
        expansions = 0
        while heap:
            _, t, s, k = heapq.heappop(heap)
            if t > best.get((s, k), INF) + _EPS:
                continue
            end = intervals[s][k][1]
            c = sp.nodes(s)[1]
            if c == goal and end == INF:
                return SippResult(self._route(start, s0, (s, k), parent), expansions)
            expansions += 1
            if expansions > max_expansions:
                return SippResult(None, expansions, f"search budget of {max_expansions} expansions spent")
            c_bad = self._node_forbidden(cons, c)
            for tr, n, s2 in sp.successors(s):
                if h[s2] >= BANNED:
                    continue
                d = model.slot(tr)
                if d >= BANNED:
                    continue
                iv2 = intervals.get(s2)
                if iv2 is None:
                    iv2 = intervals[s2] = self.safe_intervals(cons, s2)
                starts = cons.starts.get((s, n), [])
                for k2, (a2, b2) in enumerate(iv2):
                    if a2 - d > end + _EPS:
                        break
                    if b2 <= t + d + _EPS:
                        continue
                    ts = max(t, a2 - d)
                    for _ in range(64):  # alternate the two kinds of push until both hold
                        t1 = _start_ok(_push_past(ts, d, c_bad), starts) if (c_bad or starts) else ts
                        if t1 <= ts + _EPS:
                            break
                        ts = t1
                    if ts > end + _EPS or ts + d >= b2 - _EPS or ts + d < a2 - _EPS or ts + d > horizon:
                        continue
                    arr = ts + d
                    key = (s2, k2)
                    if arr < best.get(key, INF) - _EPS:
                        best[key] = arr
                        parent[key] = ((s, k), n, ts, arr, tr)
                        heapq.heappush(heap, (arr + h[s2], arr, s2, k2))
        return SippResult(None, expansions, "no conflict-free timed route under the constraints"
                          + (f" within {horizon:.0f} s" if horizon < INF else ""))

    def _route(self, start: int, s0: int, key: tuple[int, int], parent) -> TimedRoute:
        sp = self.space
        rev = []
        while key in parent:
            pkey, n, ts, arr, tr = parent[key]
            rev.append((pkey[0], key[0], n, ts, arr, tr))
            key = pkey
        nodes = [start]
        swings = []
        for i, (sa, sb, n, ts, arr, tr) in enumerate(reversed(rev)):
            p, c = sp.nodes(sa)
            swings.append(Swing(i + 1, p, c, n, ts, arr, sa, sb, tr))
            nodes.append(n)
        return TimedRoute(nodes, swings, s0)
