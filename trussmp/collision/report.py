"""What a collision report says: one :class:`Contact` per colliding pair."""

from __future__ import annotations

from dataclasses import dataclass

from ..robot.shapes import LinkShape
from .table import StaticEntry


@dataclass(frozen=True)
class Contact:
    """One colliding pair: a robot shape and what it hits.

    ``kind`` is ``"strut"``, ``"node"``, ``"obstacle"`` or ``"self"``; ``other`` names the
    other side (``"strut 12 (nodes 3-7)"``, ``"node 9"``, ``"obstacle 'box1'"``, or a link
    name for ``"self"``). ``depth`` is the penetration depth FCL reports (inflated shapes).
    """

    link: str
    shape: str
    kind: str
    other: str
    strut: int | None = None
    nodes: tuple[int, ...] = ()
    obstacle: str | None = None
    depth: float = 0.0

    def __str__(self) -> str:
        if self.kind == "self":
            return f"self: link {self.link} <-> link {self.other}"
        return f"link {self.link} <-> {self.other}"


def static_contact(shape: LinkShape, entry: StaticEntry, depth: float) -> Contact:
    """A robot shape touching a static object of the scene."""
    return Contact(shape.link, shape.name, entry.kind, entry.label,
                   entry.index if entry.kind == "strut" else None, entry.nodes, entry.obstacle, depth)


def self_contact(a: LinkShape, b: LinkShape, depth: float = 0.0) -> Contact:
    """Two robot shapes touching each other."""
    return Contact(a.link, a.name, "self", b.link, depth=depth)
