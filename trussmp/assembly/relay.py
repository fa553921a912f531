"""Relay chains at route level: which stands pick from the rack, which hand a member over, which install it.

A biped steps by docking one gripper and swinging the other, so a gripper that holds a member
cannot step. A member therefore travels from the rack to its seat along a chain of robots
standing still: the *picker* stands docked on a ball head within ``pick_m`` of the racked member's
centre (the depot node's centre + the rack offset, as :func:`trussmp.assembly.rack._depot_pose`
places it), each later robot stands within ``handover_m`` of the one before it (node centre to
node centre), and the last one, the *installer*, stands within the reach of both ends of the
member (the stand rule of every install). A chain of one robot picks and installs from one stand.
No stand of a chain is the depot's ball head or one the member seats on, and no two are alike.

The ranges are route-level stand-ins for the joint-level site search
(:class:`trussmp.assembly.sites.SiteSearch`); their defaults are calibrated against it on the paper
truss (``benchmarks/calibrate_relay_ranges.py``, docs/assembly-planning.md).
"""

from __future__ import annotations

import heapq
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

#: default rack offset from the depot node's centre (m), as the task executor's ``TaskOptions.depot_offset``
RACK_OFFSET = (0.0, 0.0, 0.3)
#: calibrated defaults as fractions of the robot's step reach (1.545 m for the default robot: 2.01 m and
#: 2.47 m): the site search finds a pick pose from every stand up to 2.24 m off the racked member and a
#: handover pose for every stand pair up to 2.8 m, and no relay life failed at its handover below 2.7 m
#: (benchmarks/results/relay_ranges.md)
PICK_RANGE_OF_REACH = 1.3
HANDOVER_RANGE_OF_REACH = 1.6


#: the roles of a relay a joint-level ban names (AssemblyOptions.avoid)
ROLES = ("pick", "handover", "install")


@dataclass(frozen=True)
class Avoid:
    """One member's stands the joint level found unworkable: pick stands, handovers (giver's stand,
    taker's stand) and install stands (from ``AssemblyOptions.avoid``)."""

    picks: frozenset[int] = frozenset()
    edges: frozenset[tuple[int, int]] = frozenset()
    installs: frozenset[int] = frozenset()

    @staticmethod
    def of(entries: Iterable[tuple[int, int, str, int, int]]) -> dict[tuple[int, int], Avoid]:
        """Per member (ends sorted): its bans, from entries (a, b, role, stand, stand2)."""
        acc: dict[tuple[int, int], tuple[set, set, set]] = {}
        for a, b, role, s1, s2 in entries:
            p, e, i = acc.setdefault((min(a, b), max(a, b)), (set(), set(), set()))
            if role == "pick":
                p.add(s1)
            elif role == "handover":
                e.add((s1, s2))
            else:
                i.add(s1)
        return {k: Avoid(frozenset(p), frozenset(e), frozenset(i)) for k, (p, e, i) in acc.items()}


@dataclass(frozen=True)
class RelayRanges:
    """``pick_m``: stand node to racked member centre; ``handover_m``: giver's node to taker's node (m)."""

    pick_m: float
    handover_m: float
    rack: tuple[float, float, float]


class RelayGeometry:
    """Pick stands and the handover graph over the target's ball heads (positions fixed, sets filtered later)."""

    def __init__(self, pos: dict[int, np.ndarray], depot: int, ranges: RelayRanges) -> None:
        self.pos, self.depot, self.ranges = pos, depot, ranges
        rack = np.asarray(ranges.rack, float)
        ids = sorted(pos)
        self.pick = frozenset(n for n in ids if n != depot
                              and float(np.linalg.norm(pos[n] - rack)) <= ranges.pick_m + 1e-9)
        # handover neighbours by a KD-tree (ascending ids, as the chain search expects): O(n log n), not n^2
        from scipy.spatial import cKDTree

        xyz = np.array([pos[n] for n in ids], dtype=float).reshape(-1, 3)
        near = cKDTree(xyz).query_ball_point(xyz, ranges.handover_m + 1e-9) if ids else []
        self.adj: dict[int, list[int]] = {
            n: sorted(ids[j] for j in near[k] if ids[j] != n and ids[j] != depot
                      and float(np.linalg.norm(pos[n] - pos[ids[j]])) <= ranges.handover_m + 1e-9)
            for k, n in enumerate(ids)}

    def chains(self, nodes: Iterable[int], exclude: set[int], installs: set[int], max_len: int,
               prefer: set[int] | frozenset[int] = frozenset(), min_len: int = 1,
               avoid: Avoid | None = None) -> dict[int, tuple[int, ...]]:
        """For every install stand reachable by a chain of ``min_len`` to ``max_len`` stands: the chain (picker
        first), fewest stands first, then most stands in ``prefer`` (where robots stand now), then node ids.
        ``nodes``: ball heads in place; ``exclude``: never a stand (the depot, the member's ends); ``avoid``:
        pick stands and handovers (giver's stand, taker's stand) the joint level found unworkable."""
        ok = set(nodes) - exclude - {self.depot}
        no_pick, no_edge = (avoid.picks, avoid.edges) if avoid is not None else (frozenset(), frozenset())
        best: set[tuple[int, int]] = set()  # (node, stands so far capped at min_len) settled
        heap: list[tuple[int, int, tuple[int, ...]]] = []
        for s in sorted((self.pick & ok) - no_pick):
            heapq.heappush(heap, (1, 0 if s in prefer else 1, (s,)))
        out: dict[int, tuple[int, ...]] = {}
        while heap:
            hops, miss, path = heapq.heappop(heap)
            v = path[-1]
            key = (v, min(hops, min_len))
            if key in best:
                continue
            best.add(key)
            if v in installs and hops >= min_len and v not in out:
                out[v] = path
            if hops >= max_len:
                continue
            for w in self.adj[v]:
                if w in ok and (w, min(hops + 1, min_len)) not in best and w not in path and (v, w) not in no_edge:
                    heapq.heappush(heap, (hops + 1, miss + (0 if w in prefer else 1), (*path, w)))
        return out

    def hops_needed(self, nodes: Iterable[int], exclude: set[int], installs: set[int], min_len: int = 1,
                    avoid: Avoid | None = None) -> int | None:
        """Fewest stands of any chain to an install stand (no limit on the team), or None."""
        got = self.chains(nodes, exclude, installs, max_len=len(self.pos), min_len=min_len, avoid=avoid)
        return min((len(c) for c in got.values()), default=None)


__all__ = ["HANDOVER_RANGE_OF_REACH", "PICK_RANGE_OF_REACH", "RACK_OFFSET", "ROLES", "Avoid", "RelayGeometry",
           "RelayRanges"]
