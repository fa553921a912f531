"""Timed routes on the step graph: the robot's states, step durations, and the ball heads it occupies.

In the flipping gait the robot, after each swing, is docked on two nodes: the one it
held and the one it just reached. A *state* is that ordered pair ``(p, c)`` (``c`` the
newer node), or ``(None, start)`` before the first swing (gripper A on the start node,
B stowed). A *swing* ``(p, c, n)`` holds ``c``, releases ``p`` when it starts and docks on
``n`` when its slot ends, leading to state ``(c, n)``. So a ball head is occupied
(gripped) by a robot while the robot waits in a state naming it, and during a swing
by the node held.

Step durations come from the motion model: the free gripper turns about the held node
through the angle between ``p - c`` and ``n - c``, and the swings are timed by TOPP-RA
(trussmp.motion.timing, the default law) close to the joint speed limit, so a swing
lasts about ``angle / v_max`` plus a fixed part for the retreat, the approach, the
blends and the dwell. The fixed part and the first swing from the stowed pose are
calibrated on refined swings (``plan_motion`` on the paper truss and a 6 x 6 prism,
slot = motion + dwell: 8.0-8.5 s at 150-180 deg, median 6.6 s at 90-150 deg, first swings
3.7-6.0 s), on the long side; once a route is refined, the measured slot of each of its
swings replaces the estimate (:meth:`DurationModel.learn`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from ..steps import StepGraph

#: seconds added to every swing for retreat, approach and dwell (calibrated, see module docstring)
FIXED_S = 2.5
#: factor on the turning time; estimates err on the long side, so that the search prefers swings
#: it has already refined (and measured) over ones it has not
PESSIMISM = 1.0
#: slot of the first swing, from the stowed pose (calibrated: refined first swings take 3.7-6.0 s)
FIRST_SWING_S = 6.5
#: added to the estimate of a swing whose class has not been refined yet: many swing geometries
#: cannot be made at all (and finding out costs a refinement), so known ones are preferred
UNKNOWN_S = 3.0
INF = math.inf
#: slot of a swing the robot cannot make (kept finite for scipy's Dijkstra)
BANNED = 1e12


class StateSpace:
    """States ``(p, c)`` of one robot on a step graph and the swings between them.

    CSR entry ``e`` of the graph is the state (row, column); ``E + c`` is the start state
    ``(None, c)``. Transition ``k`` is the swing ``(p, c, n)`` from state ``src[k]`` to ``dst[k]``
    (never straight back to ``p``). Indices are the truss's node indices.
    """

    def __init__(self, graph: StepGraph) -> None:
        self.graph = graph
        indptr, indices = graph.indptr, graph.indices.astype(np.int64)
        nn = graph.n_nodes
        self.n_entries = E = len(indices)
        rows = np.repeat(np.arange(nn), np.diff(indptr))
        self.rows, self.cols = rows.tolist(), indices.tolist()
        # swings from entry states: e = (p, c) -> every entry f of row c whose column is not p
        deg = np.diff(indptr)
        src = np.repeat(np.arange(E), deg[indices])
        first = np.repeat(indptr[indices], deg[indices])
        offs = np.arange(len(src)) - np.repeat(np.cumsum(deg[indices]) - deg[indices], deg[indices])
        dst = first + offs
        keep = indices[dst] != rows[src]
        src, dst = src[keep], dst[keep]
        # swings from start states (None, c): every entry of row c
        s0 = E + rows
        self.src = np.concatenate([src, s0])
        self.dst = np.concatenate([dst, np.arange(E)])
        self.p = np.concatenate([rows[src], np.full(E, -1)])
        self.c = np.concatenate([indices[src], rows])
        self.n = np.concatenate([indices[dst], indices])
        order = np.argsort(self.src, kind="stable")
        for name in ("src", "dst", "p", "c", "n"):
            setattr(self, name, getattr(self, name)[order])
        self.out_ptr = np.searchsorted(self.src, np.arange(self.n_states + 1)).tolist()
        self._dst_l, self._n_l = self.dst.tolist(), self.n.tolist()
        self._entry = {(a, b): e for e, (a, b) in enumerate(zip(self.rows, self.cols))}

    @property
    def n_states(self) -> int:
        return self.n_entries + self.graph.n_nodes

    def state(self, p: int | None, c: int) -> int:
        return self.n_entries + c if p is None else self._entry[(p, c)]

    def nodes(self, s: int) -> tuple[int | None, int]:
        if s >= self.n_entries:
            return None, s - self.n_entries
        return self.rows[s], self.cols[s]

    def successors(self, s: int) -> list[tuple[int, int, int]]:
        """(transition, next node n, next state) of every swing from state ``s``."""
        a, b = self.out_ptr[s], self.out_ptr[s + 1]
        return [(k, self._n_l[k], self._dst_l[k]) for k in range(a, b)]

    def transition(self, s: int, n: int) -> int:
        for k, n2, _ in self.successors(s):
            if n2 == n:
                return k
        raise KeyError((s, n))


class DurationModel:
    """Slot (s) of each swing: estimate from the motion model, or the refined value once known."""

    def __init__(self, space: StateSpace, vmax: float, grip_time: float = 0.5, fixed_s: float = FIXED_S,
                 first_s: float = FIRST_SWING_S) -> None:
        self.space, self.vmax, self.grip_time = space, float(vmax), grip_time
        self.fixed_s, self.first_s = fixed_s, first_s
        xyz = space.graph.xyz
        sp = space
        first = sp.p < 0
        u = xyz[np.where(first, sp.c, sp.p)] - xyz[sp.c]
        v = xyz[sp.n] - xyz[sp.c]
        with np.errstate(invalid="ignore", divide="ignore"):
            cos = np.einsum("ij,ij->i", u, v) / np.sqrt(np.einsum("ij,ij->i", u, u) * np.einsum("ij,ij->i", v, v))
        angle = np.arccos(np.clip(np.nan_to_num(cos), -1.0, 1.0))
        self.estimates = np.where(first, first_s, fixed_s + PESSIMISM * angle / self.vmax) + UNKNOWN_S
        self.slots = self.estimates.copy()
        self._slots_l = self.slots.tolist()
        self.overrides: dict[int, float] = {}
        self.version = 0
        # geometric class of each swing: the two step vectors (mm), the held node's height and the
        # number of struts at the held and the reached node (edges of the truss differ from its
        # inside); on a regular truss the same swing recurs, so what is learnt of one holds for its class
        deg = np.bincount(space.graph.truss.strut_indices.ravel(), minlength=space.graph.n_nodes)
        vec = np.column_stack([np.where(first[:, None], 0.0, u), v, xyz[sp.c][:, 2:3]])
        key = np.column_stack([np.round(vec * 1000).astype(np.int64), deg[sp.c], deg[sp.n]])
        _, self.cls = np.unique(key, axis=0, return_inverse=True)
        self.cls = self.cls.ravel()
        order = np.argsort(self.cls, kind="stable")
        bounds = np.searchsorted(self.cls[order], np.arange(self.cls.max() + 2))
        self._members = [order[bounds[i]:bounds[i + 1]] for i in range(len(bounds) - 1)]
        self.class_slot: dict[int, float] = {}
        self.banned_classes: set[int] = set()
        #: swings of routes refined whole (each robot's own plan): proof that they can be made, so a
        #: failure learnt elsewhere (a twin, a class) never removes them; only their own failure does
        self.protected: set[int] = set()

    def slot(self, k: int) -> float:
        """Slot of transition ``k`` (seconds)."""
        return self._slots_l[k]

    def learn(self, k: int, seconds: float) -> bool:
        """Record a refined swing's slot: the first one replaces the estimate, later ones only
        lengthen it (the same swing refined in another route's context). Swings of the same
        class not refined yet take the longest slot measured in the class. True if the slot changed."""
        old = self._slots_l[k]
        new = max(float(seconds), self.overrides.get(k, 0.0))
        if k in self.overrides and new <= old + 1e-9:
            return False
        self.overrides[k] = new
        self._set(k, new)
        c = int(self.cls[k])
        if c not in self.banned_classes and new > self.class_slot.get(c, 0.0):
            self.class_slot[c] = new
            for m in self._members[c].tolist():
                if m not in self.overrides:
                    self._set(m, new)
        if abs(new - old) <= 1e-9:
            return False
        self.version += 1
        return True

    def _set(self, k: int, value: float) -> None:
        self.slots[k] = value
        self._slots_l[k] = value

    def protect(self, ks: list[int]) -> None:
        """Swings ``ks`` were made in a refined route: learnt bans of twins and classes spare them."""
        self.protected.update(int(k) for k in ks)

    def ban_step(self, c: int, n: int) -> None:
        """Step c -> n removed (as ``plan_motion`` removes a step it cannot refine): every swing along it."""
        sp = self.space
        for m in np.flatnonzero((sp.c == c) & (sp.n == n)).tolist():
            if m not in self.protected:
                self.overrides[m] = BANNED
                self._set(m, BANNED)
        self.version += 1

    def ban_steps(self, pairs: list[tuple[int, int]]) -> int:
        """:meth:`ban_step` for many steps ``(c, n)`` at once; returns how many swings were banned."""
        if not pairs:
            return 0
        sp = self.space
        nn = sp.graph.n_nodes
        codes = np.array([c * nn + n for c, n in pairs], dtype=np.int64)
        hit = [m for m in np.flatnonzero(np.isin(sp.c.astype(np.int64) * nn + sp.n, codes)).tolist()
               if m not in self.protected]
        for m in hit:
            self.overrides[m] = BANNED
            self._set(m, BANNED)
        self.version += 1
        return len(hit)

    def ban_exact(self, k: int) -> None:
        """Swing ``k`` alone removed (its class untouched)."""
        self.protected.discard(k)
        self.overrides[k] = BANNED
        self._set(k, BANNED)
        self.version += 1

    def ban(self, k: int) -> int:
        """The robot could not make swing ``k``: it, and every swing of its class but the protected
        ones, is not tried again (returns how many were banned)."""
        c = int(self.cls[k])
        self.banned_classes.add(c)
        members = [m for m in self._members[c].tolist() if m == k or m not in self.protected]
        self.protected.discard(k)
        for m in members:
            self.overrides[m] = BANNED
            self._set(m, BANNED)
        self.version += 1
        return len(members)


class Heuristic:
    """Exact time-to-goal of every state when no other robot exists (Dijkstra on the reversed
    state graph, scipy), cached per goal and duration-model version: SIPP's admissible heuristic."""

    def __init__(self, space: StateSpace, model: DurationModel) -> None:
        self.space, self.model = space, model
        self._cache: dict[tuple[int, int], list[float]] = {}

    def to_goal(self, goal: int) -> list[float]:
        key = (goal, self.model.version)
        if key not in self._cache:
            if len(self._cache) > 64:
                self._cache.clear()
            sp = self.space
            n = sp.n_states
            rev = csr_matrix((np.maximum(self.model.slots, 1e-9), (sp.dst, sp.src)), shape=(n, n))
            targets = [e for e in range(sp.n_entries) if sp.cols[e] == goal]
            h = dijkstra(rev, directed=True, indices=targets, min_only=True) if targets else np.full(n, INF)
            self._cache[key] = np.asarray(h, dtype=float).tolist()
        return self._cache[key]


@dataclass(frozen=True)
class Swing:
    """Swing ``k`` (1-based) of a timed route: from state (p, c) to (c, n) during [t0, t1)."""

    k: int
    p: int | None
    c: int
    n: int
    t0: float
    t1: float
    state_from: int
    state_to: int
    transition: int


@dataclass
class TimedRoute:
    """A robot's plan at route level: node indices ``nodes`` and its swings with start/end times."""

    nodes: list[int]
    swings: list[Swing]
    start_state: int

    @property
    def finish(self) -> float:
        """When the robot is docked at its goal for good."""
        return self.swings[-1].t1 if self.swings else 0.0

    def states(self) -> list[tuple[int, int | None, int, float, float]]:
        """(state, p, c, from, until) of every wait in a state, the last until infinity."""
        out: list[tuple[int, int | None, int, float, float]] = []
        t = 0.0
        p: int | None = None
        s, c = self.start_state, self.nodes[0]
        for sw in self.swings:
            out.append((s, p, c, t, sw.t0))
            s, p, c, t = sw.state_to, sw.c, sw.n, sw.t1
        out.append((s, p, c, t, INF))
        return out

    def occupancy(self) -> dict[int, list[tuple[float, float]]]:
        """Node index -> merged [from, until) intervals in which the robot grips that ball head."""
        raw: dict[int, list[tuple[float, float]]] = {}
        for _, p, c, a, b in self.states():
            for v in (p, c):
                if v is not None and b > a:
                    raw.setdefault(v, []).append((a, b))
        for sw in self.swings:
            raw.setdefault(sw.c, []).append((sw.t0, sw.t1))
        return {v: merge(iv) for v, iv in raw.items()}


def merge(intervals: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Sorted union of [a, b) intervals (touching ones joined)."""
    out: list[tuple[float, float]] = []
    for a, b in sorted(intervals):
        if out and a <= out[-1][1] + 1e-9:
            if b > out[-1][1]:
                out[-1] = (out[-1][0], b)
        else:
            out.append((a, b))
    return out


def complement(forbidden: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Safe intervals in [0, inf) outside the merged ``forbidden`` intervals."""
    out = []
    t = 0.0
    for a, b in forbidden:
        if a > t + 1e-9:
            out.append((t, a))
        t = max(t, b)
    if t < INF:
        out.append((t, INF))
    return out
