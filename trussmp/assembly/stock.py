"""What a depot holds and which members the team can carry: the few member facts the sequence planner needs.

A member seats with its two connectors on two ball heads, so its ``length`` is the
centre-to-centre distance of the ball heads it joins (within ``LENGTH_TOL_M``). A depot
is a rack at a ball head of the structure: a robot docked there picks members from it.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import TrussmpError

#: a member fits between two ball heads whose centres are this close to its length (m)
LENGTH_TOL_M = 1e-3


class AssemblyInputError(TrussmpError):
    """An assembly problem is malformed (target, depot, team, task list); the message names the field."""


@dataclass(frozen=True)
class MemberKind:
    """A kind of member the depot stocks: ``count`` members of this length (m), radius (m) and mass (kg);
    ``count`` None = as many as needed."""

    name: str
    length: float
    radius: float = 0.015
    mass: float = 1.0
    count: int | None = None


@dataclass(frozen=True)
class Depot:
    """A rack at ball head ``node``; ``kinds`` empty = members cut to the length of every target strut."""

    node: int
    kinds: tuple[MemberKind, ...] = ()

    def kind_for(self, length: float) -> MemberKind | None:
        """The stocked kind whose length matches ``length`` (shortest difference, then name)."""
        fits = [k for k in self.kinds if abs(k.length - length) <= LENGTH_TOL_M]
        return min(fits, key=lambda k: (abs(k.length - length), k.name)) if fits else None
