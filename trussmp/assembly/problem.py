"""An assembly problem: the structure in place, the target, depot and team; its validation."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..truss import Truss
from .stock import LENGTH_TOL_M, AssemblyInputError, Depot


@dataclass(frozen=True)
class NewMember:
    """A member of the target not in place: ball heads ``a``, ``b`` (ids), its length and depot kind."""

    a: int
    b: int
    length: float
    kind: str
    radius: float

    @property
    def key(self) -> tuple[int, int]:
        return (self.a, self.b)


@dataclass
class AssemblyProblem:
    """What to build: ``start`` (in place) -> ``target``; ``base``: ball heads fixed to the ground."""

    start: Truss
    target: Truss
    depot: Depot
    robot_starts: tuple[int, ...]
    robot: str = "default"
    base: frozenset[int] | None = None  # default: every ball head of ``start``
    names: tuple[str, ...] = ()


def check_problem(p: AssemblyProblem, max_member: float) -> tuple[list[NewMember], frozenset[int]]:
    """Validate the problem (bad input raises); the new members, in a canonical order, and the base."""
    s, t = p.start, p.target
    tpos = {int(i): t.xyz[k] for k, i in enumerate(t.node_ids)}
    for k, i in enumerate(s.node_ids.tolist()):
        if i not in tpos:
            raise AssemblyInputError(f"target: lacks ball head {i} of the starting structure")
        if float(np.linalg.norm(tpos[i] - s.xyz[k])) > 1e-6:
            raise AssemblyInputError(f"target: ball head {i} is not where the starting structure has it")
    have = {_pair(e) for e in s.struts.tolist()}
    want = {_pair(e) for e in t.struts.tolist()}
    missing = sorted(have - want)
    if missing:
        raise AssemblyInputError(f"target: lacks strut {missing[0][0]}-{missing[0][1]} of the starting structure")
    present = set(s.node_ids.tolist())
    base = frozenset(present) if p.base is None else frozenset(int(b) for b in p.base)
    for b in sorted(base):
        if b not in present:
            raise AssemblyInputError(f"base: node {b} is not a ball head of the starting structure")
    # the starting structure must be connected to the ground (base nodes joined through it)
    comp = _components(present, have, base)
    loose = sorted(n for n in present if comp[n] != comp[-1])
    if loose:
        raise AssemblyInputError(f"truss: ball head {loose[0]} of the starting structure is not connected to the base")
    new = sorted(want - have)
    touched = {n for e in new for n in e}
    for n in sorted(set(tpos) - present):
        if n not in touched:
            raise AssemblyInputError(f"target: new ball head {n} is joined by no new member")
    depot = p.depot
    if depot.node not in tpos:
        raise AssemblyInputError(f"depot: unknown node {depot.node}")
    if depot.node not in present:
        raise AssemblyInputError(f"depot: node {depot.node} is not a ball head of the starting structure")
    members = []
    for a, b in new:
        d = float(np.linalg.norm(tpos[a] - tpos[b]))
        if depot.kinds:
            kind = depot.kind_for(d)
            if kind is None:
                longest = max(k.length for k in depot.kinds)
                raise AssemblyInputError(
                    f"target strut {a}-{b}: ball heads {d:.4f} m apart, no depot member of that length "
                    f"(longest {longest:.4f} m)")
            name, radius, length = kind.name, kind.radius, kind.length
        else:
            name, radius, length = f"L{round(d * 1000)}", t.strut_radius, d
        if length > max_member + 1e-12:
            raise AssemblyInputError(f"target strut {a}-{b}: member {length:.3f} m long, longer than any gripper "
                                     f"of the team holds ({max_member:.3f} m)")
        if abs(length - d) > LENGTH_TOL_M:  # unreachable with kind_for, kept as the invariant
            raise AssemblyInputError(f"target strut {a}-{b}: member {length:.4f} m does not span {d:.4f} m")
        members.append(NewMember(a, b, d, name, radius))
    counts: dict[str, int] = {}
    for m in members:
        counts[m.kind] = counts.get(m.kind, 0) + 1
    for kd in depot.kinds:
        if kd.count is not None and counts.get(kd.name, 0) > kd.count:
            raise AssemblyInputError(f"depot: kind {kd.name[:30]!r}: {counts[kd.name]} needed, {kd.count} stocked")
    starts = p.robot_starts
    if not starts:
        raise AssemblyInputError("robots: expected at least one robot")
    for i, n in enumerate(starts):
        if n not in present:
            raise AssemblyInputError(f"robots[{i}]: start node {n} is not a ball head of the starting structure")
        if n in starts[:i]:
            raise AssemblyInputError(f"robots[{i}]: start node {n} is also robots[{starts.index(n)}]'s start")
    return members, base


def _pair(e: Any) -> tuple[int, int]:
    a, b = int(e[0]), int(e[1])
    return (a, b) if a <= b else (b, a)


def _components(nodes: set[int], struts: set[tuple[int, int]], base: frozenset[int]) -> dict[int, int]:
    """Union-find labels; label of the ground is stored at key -1 (base nodes join it)."""
    parent = {n: n for n in nodes} | {-1: -1}

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for a, b in struts:
        parent[find(a)] = find(b)
    for b in base:
        parent[find(b)] = find(-1)
    return {n: find(n) for n in parent}
