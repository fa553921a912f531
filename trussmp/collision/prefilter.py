"""A conservative C++ broad phase: coal managers over padded shapes, rules already applied.

Each group of moving robot shapes (the body, and each gripper with allowed contacts)
gets its own coal ``DynamicAABBTreeCollisionManager`` of the static rows it may hit:
the stance's candidate rows, less the balls the group may touch, with the struts
it may touch at their ends replaced by their parts past the end zones. Robot shapes are
padded by ``BROAD_SLACK`` and obstacles enclosed in spheres, so when coal reports no
collision (one call per group, callback in C++) FCL would report none either; any
reported collision only sends the state to the exact FCL path.
"""

from __future__ import annotations

from typing import Any

import coal
import numpy as np

from ..robot.shapes import LinkShape
from .rules import SKIP, ContactRules
from .table import BROAD_SLACK, StaticTable


def _robot_geometry(shape: LinkShape, pad: float) -> Any:
    d = shape.dims
    if shape.kind == "capsule":
        return coal.Capsule(d[0] + pad, d[1])
    if shape.kind == "cylinder":
        return coal.Cylinder(d[0] + pad, d[1] + 2 * pad)
    if shape.kind == "sphere":
        return coal.Sphere(d[0] + pad)
    return coal.Box(d[0] + 2 * pad, d[1] + 2 * pad, d[2] + 2 * pad)


def _static_object(table: StaticTable, row: int, part: tuple[float, float] | None = None) -> Any:
    e = table.entries[row]
    if e.kind == "strut":
        k = e.index
        s0, s1 = table.span[k] if part is None else part
        R = np.asarray(table.objects[k].getRotation(), dtype=float)
        p0 = table.truss.xyz[table.truss.strut_indices[k, 0]]
        t = p0 + table.axis_dir[k] * (s0 + s1) / 2
        obj = coal.CollisionObject(coal.Cylinder(table.truss.strut_radius, s1 - s0), R, np.asarray(t, dtype=float))
    else:  # a ball head, or an obstacle's enclosing sphere
        obj = coal.CollisionObject(coal.Sphere(float(table.radius[row])), np.eye(3), np.asarray(table.seg_a[row]))
    obj.computeAABB()
    return obj


class CoalPrefilter:
    """``clear(W)``: True when no moving shape can touch a static row it is not allowed to touch."""

    def __init__(self, table: StaticTable, shapes: list[LinkShape], margin: float, rules: ContactRules,
                 candidates: np.ndarray, moving: np.ndarray, end_zone: float) -> None:
        pad = margin + BROAD_SLACK
        self._objs = {int(n): coal.CollisionObject(_robot_geometry(shapes[n], pad)) for n in moving.tolist()}
        self._turn = {n: shapes[n].kind not in ("sphere",) for n in self._objs}
        groups: dict[str | None, list[int]] = {}
        for n in self._objs:
            g = shapes[n].gripper
            key = g if g is not None and any(r[0] == n for r in rules.pairs) else None
            groups.setdefault(key, []).append(n)
        cache: dict[int, Any] = table.derived.setdefault("coal", {})
        for r in candidates.tolist():
            if r not in cache:
                cache[r] = _static_object(table, int(r))
        base = {int(r): cache[int(r)] for r in candidates.tolist()}
        self._pairs: list[tuple[Any, Any, Any]] = []
        idx = table.truss.strut_indices
        for key, members in sorted(groups.items(), key=lambda kv: (kv[0] is not None, kv[0] or "")):
            statics = []
            n0 = members[0]
            for r, obj in base.items():
                rule = rules.rule(n0, r) if key is not None else None
                if rule is SKIP:
                    continue
                if rule is None or key is None:
                    statics.append(obj)
                    continue
                # the strut's part past its end zone(s) at the allowed node(s)
                k = table.entries[r].index
                s0, s1 = table.span[k]
                length = s1 + s0
                allowed = {table.truss.index(v, "allowed") for v in rules.stance.allowed_nodes(key)}
                if int(idx[k, 0]) in allowed:
                    s0 = max(s0, end_zone)
                if int(idx[k, 1]) in allowed:
                    s1 = min(s1, length - end_zone)
                statics.append(_static_object(table, r, (s0, s1)))
            robot = coal.DynamicAABBTreeCollisionManager()
            for n in members:
                robot.registerObject(self._objs[n])
            robot.setup()
            world = coal.DynamicAABBTreeCollisionManager()
            for obj in statics:
                world.registerObject(obj)
            world.setup()
            self._pairs.append((robot, world, coal.CollisionCallBackDefault()))
        self._place = [(n, self._objs[n], self._turn[n]) for n in sorted(self._objs)]

    def clear(self, W: np.ndarray) -> bool:
        """True if, with the moving shapes at poses ``W`` (k, 4, 4), no group touches its statics."""
        for n, obj, turn in self._place:
            T = W[n]
            if turn:
                obj.setRotation(T[:3, :3])
            obj.setTranslation(T[:3, 3])
            obj.computeAABB()
        for robot, world, cb in self._pairs:
            robot.update()
            cb.init()
            robot.collide(world, cb)
            if cb.data.result.isCollision():
                return False
        return True
