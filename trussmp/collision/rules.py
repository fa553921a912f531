"""Every allowed-contact rule of the scene, in one place.

Clearance margin: the *robot* shapes are inflated by ``margin`` (radii grow by
``margin``, cylinder lengths and box sides by ``2 * margin``); truss and obstacles keep
their true size. A robot-vs-truss pair is in collision when the true shapes are closer
than ``margin``; a self-collision pair (both sides inflated) when closer than ``2 * margin``.

Allowed contact. A gripper may touch the ball heads of its *allowed nodes* and the ends
of the struts incident to them: for gripper ``g`` and allowed node ``n``, contact between a
shape with ``shape.gripper == g`` and ball ``n`` is ignored, and contact with a strut incident
to ``n`` is ignored only inside the *end zone* of that strut, the part whose axial distance
from ``n``'s centre is at most ``end_zone`` (default ``node_radius`` + the longest gripper
shape). Past the end zone the strut counts as an obstacle for every link, so a gripper
docked on a ball is valid while a link swinging through the middle of a strut is not.
The holding gripper's allowed nodes are the stance node plus ``Stance.allowed[g]``; the
free gripper's are ``Stance.allowed[free]`` (e.g. the node it is leaving or docking on).
Shapes that are not gripper shapes never get allowed contact.

Self-collision is checked between shapes whose chain indices differ by at least
``min_index_gap`` (2: neighbouring links, which touch at their joint, are skipped).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import QueryError
from ..robot.shapes import LinkShape
from .table import StaticTable

GRIPPERS = ("A", "B")


@dataclass(frozen=True, eq=False)
class Stance:
    """Which gripper holds which node, where its docking frame is, and extra allowed contacts.

    ``base_pose``: 4x4 world pose of the holding gripper's docking frame.
    ``allowed``: per gripper, extra node ids whose ball and strut end zones that gripper
    may touch, e.g. ``{"B": {source, target}}`` for the free gripper B leaving ``source``
    and docking on ``target``. The holding gripper always may touch ``node``.
    """

    gripper: str
    node: int
    base_pose: np.ndarray = field(default_factory=lambda: np.eye(4))
    allowed: Mapping[str, Iterable[int]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.gripper not in GRIPPERS:
            raise QueryError(f"stance gripper: expected 'A' or 'B', got {self.gripper!r}")
        pose = np.asarray(self.base_pose, dtype=float)
        if pose.shape != (4, 4):
            raise QueryError(f"stance base_pose: expected a 4x4 matrix, got shape {pose.shape}")
        object.__setattr__(self, "base_pose", pose)
        allowed: dict[str, frozenset[int]] = {}
        for g, nodes in dict(self.allowed).items():
            if g not in GRIPPERS:
                raise QueryError(f"stance allowed: unknown gripper {g!r} (expected 'A' or 'B')")
            allowed[g] = frozenset(int(n) for n in nodes)
        object.__setattr__(self, "allowed", allowed)

    @property
    def free(self) -> str:
        """The gripper that does not hold."""
        return "B" if self.gripper == "A" else "A"

    def allowed_nodes(self, gripper: str) -> frozenset[int]:
        """Node ids whose ball and strut end zones ``gripper`` may touch."""
        extra = frozenset(self.allowed.get(gripper, frozenset()))
        return extra | {int(self.node)} if gripper == self.gripper else extra


def shape_length(shape: LinkShape) -> float:
    """Largest extent of a shape (used for the default strut end zone)."""
    d = shape.dims
    if shape.kind == "capsule":
        return float(d[1] + 2 * d[0])
    if shape.kind == "cylinder":
        return float(max(d[1], 2 * d[0]))
    if shape.kind == "sphere":
        return float(2 * d[0])
    return float(max(d))


def default_end_zone(node_radius: float, shapes: list[LinkShape]) -> float:
    """Node radius + the longest gripper shape."""
    return node_radius + max((shape_length(s) for s in shapes if s.gripper is not None), default=0.0)


def self_pairs(shapes: list[LinkShape], min_index_gap: int, enabled: bool = True) -> np.ndarray:
    """(p, 2) shape index pairs checked for self-collision: chain indices ``min_index_gap`` apart."""
    pairs = [(a, b) for a in range(len(shapes)) for b in range(a + 1, len(shapes))
             if abs(shapes[a].index - shapes[b].index) >= min_index_gap] if enabled else []
    return np.array(pairs, dtype=np.intp).reshape(-1, 2)


#: a pair that may touch anywhere
SKIP = "skip"


class ContactRules:
    """The allowed contacts of one stance: (shape, static row) -> ``SKIP`` or the strut part that counts.

    A pair without a rule collides wherever the two touch. A pair whose rule is an FCL
    object (a strut without its end zone) collides only if the shape touches that object.
    """

    def __init__(self, table: StaticTable, shapes: list[LinkShape], stance: Stance, end_zone: float) -> None:
        self.stance = stance
        self.end_zone = end_zone
        rules: dict[tuple[int, int], Any] = {}
        truss = table.truss
        idx = truss.strut_indices
        for g in GRIPPERS:
            nodes = stance.allowed_nodes(g)
            if not nodes:
                continue
            node_idx = {truss.index(n, "allowed") for n in nodes}
            struts = sorted({k for i in node_idx for k in table.incident[i]})
            for si, s in enumerate(shapes):
                if s.gripper != g:
                    continue
                for i in node_idx:
                    rules[(si, table.node_row(i))] = SKIP
                for k in struts:
                    far = table.far_part(k, int(idx[k, 0]) in node_idx, int(idx[k, 1]) in node_idx, end_zone)
                    rules[(si, k)] = SKIP if far is None else far
        self.pairs = rules

    def rule(self, shape: int, static: int) -> Any:
        """``None`` (collides anywhere), ``SKIP`` or the FCL object that still counts."""
        return self.pairs.get((shape, static))

    def skipped(self, shapes: np.ndarray, statics: np.ndarray) -> np.ndarray:
        """Boolean (len(shapes), len(statics)): pairs that may touch anywhere."""
        out = np.zeros((len(shapes), len(statics)), dtype=bool)
        col = {int(s): c for c, s in enumerate(statics.tolist())}
        row: dict[int, list[int]] = {}
        for r, n in enumerate(shapes.tolist()):
            row.setdefault(int(n), []).append(r)
        for (n, s), rule in self.pairs.items():
            if rule is SKIP and s in col:
                for r in row.get(n, []):
                    out[r, col[s]] = True
        return out
