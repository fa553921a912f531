"""The truss and its obstacles as coal shapes, with the allowed-contact rule of the verifier.

Every strut is cut at its end zones into up to three coal cylinders (zone of the first
node, middle, zone of the second node); a gripper may touch the ball of a node it is
allowed and the strut pieces in that node's end zone.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import coal
import numpy as np

from ..errors import TrussmpError
from ..truss import Truss


def z_to(d: np.ndarray) -> np.ndarray:
    """A rotation taking local z to ``d`` (Gram-Schmidt on the least-aligned world axis)."""
    z = np.asarray(d, float) / np.linalg.norm(d)
    a = np.eye(3)[int(np.argmin(np.abs(z)))]
    x = a - (a @ z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _z_to_many(U: np.ndarray) -> np.ndarray:
    """:func:`z_to` for each row of ``U`` (unit vectors), vectorised."""
    k = np.argmin(np.abs(U), axis=1)
    A = np.eye(3)[k]
    X = A - np.sum(A * U, axis=1)[:, None] * U
    X /= np.linalg.norm(X, axis=1)[:, None]
    Y = np.cross(U, X)
    return np.stack([X, Y, U], axis=2)


@dataclass
class _Piece:
    nodes: tuple[int, int]
    in_first: bool
    in_second: bool


def obstacle_shape(ob: Any) -> tuple[Any, np.ndarray, np.ndarray]:
    """coal geometry, rotation and translation of an obstacle (duck-typed on ``ob.kind``)."""
    kind = ob.kind
    if kind == "box":
        return coal.Box(*np.asarray(ob.size, float)), np.asarray(ob.rotation, float), np.asarray(ob.center, float)
    if kind == "sphere":
        return coal.Sphere(float(ob.radius)), np.eye(3), np.asarray(ob.center, float)
    if kind == "cylinder":
        d = np.asarray(ob.end, float) - np.asarray(ob.start, float)
        mid = (np.asarray(ob.start, float) + np.asarray(ob.end, float)) / 2
        return coal.Cylinder(float(ob.radius), float(np.linalg.norm(d))), z_to(d), mid
    if kind == "mesh":
        bvh = coal.BVHModelOBBRSS()
        bvh.beginModel(len(ob.faces), len(ob.vertices))
        bvh.addVertices(np.asarray(ob.vertices, float))
        bvh.addTriangles(np.asarray(ob.faces, dtype=np.int64))
        bvh.endModel()
        return bvh, np.eye(3), np.zeros(3)
    raise TrussmpError(f"obstacle {ob.name!r}: unknown kind {kind!r}")


class StaticShapes:
    """Struts (cut at ``end_zone``), node balls and obstacles of a truss as placed coal objects.

    ``objs[s]`` and ``labels[s]`` are static shape ``s`` and its name in reports
    (``"strut 12 (nodes 3-7)"``, ``"node 9"``, ``"obstacle 'wall'"``).
    """

    def __init__(self, truss: Truss, end_zone: float) -> None:
        self.end_zone = float(end_zone)
        self.objs: list[Any] = []
        self.labels: list[str] = []
        centre: list[np.ndarray] = []
        srad: list[float] = []
        self._ball: dict[int, int] = {}  # node id -> static index
        self._pieces: dict[int, _Piece] = {}
        self._at_node: dict[int, list[int]] = {}  # node id -> strut pieces touching it

        def add(geom: Any, R: np.ndarray, t: np.ndarray, label: str) -> int:
            R = np.ascontiguousarray(R, dtype=float)
            t = np.ascontiguousarray(t, dtype=float)
            obj = coal.CollisionObject(geom, R, t)
            obj.computeAABB()
            self.objs.append(obj)
            self.labels.append(label)
            geom.computeLocalAABB()
            centre.append(R @ np.asarray(geom.aabb_center, float) + t)
            srad.append(float(geom.aabb_radius))
            return len(self.objs) - 1

        rn, rs = truss.node_radius, truss.strut_radius
        c0 = float(np.sqrt(rn * rn - rs * rs)) if rs < rn else rn
        idx = truss.strut_indices
        D = truss.xyz[idx[:, 1]] - truss.xyz[idx[:, 0]]
        L = np.linalg.norm(D, axis=1)
        Rs = _z_to_many(D / L[:, None]) if len(D) else np.zeros((0, 3, 3))
        zone = self.end_zone
        for k, (i, _j) in enumerate(idx.tolist()):
            a, b = (int(v) for v in truss.struts[k])
            p = truss.xyz[i]
            length = float(L[k])
            u = D[k] / length
            R = Rs[k]
            lo, hi = c0, length - c0
            cuts = sorted({lo, hi, min(max(zone, lo), hi), min(max(length - zone, lo), hi)})
            for s0, s1 in zip(cuts[:-1], cuts[1:], strict=True):
                if s1 - s0 <= 1e-9:
                    continue
                sid = add(coal.Cylinder(rs, s1 - s0), R, p + u * (s0 + s1) / 2, f"strut {k} (nodes {a}-{b})")
                self._pieces[sid] = _Piece((a, b), s1 <= zone + 1e-9, s0 >= length - zone - 1e-9)
                self._at_node.setdefault(a, []).append(sid)
                self._at_node.setdefault(b, []).append(sid)
        for i, nid in enumerate(truss.node_ids.tolist()):
            self._ball[nid] = add(coal.Sphere(rn), np.eye(3), truss.xyz[i], f"node {nid}")
        for ob in truss.obstacles:
            geom, R, t = obstacle_shape(ob)
            add(geom, R, t, f"obstacle {ob.name!r}")
        self._centre = np.array(centre).reshape(-1, 3)
        self._srad = np.array(srad)

    def touchable(self, nodes: set[int]) -> set[int]:
        """Static indices a gripper allowed on ``nodes`` may touch: their balls and end-zone pieces."""
        out = {self._ball[n] for n in nodes if n in self._ball}
        for n in nodes:
            for sid in self._at_node.get(n, ()):
                pc = self._pieces[sid]
                if (pc.in_first and pc.nodes[0] == n) or (pc.in_second and pc.nodes[1] == n):
                    out.add(sid)
        return out

    def near(self, point: np.ndarray, reach: float) -> list[int]:
        """Static indices whose bounding sphere comes within ``reach`` of ``point``."""
        d = np.linalg.norm(self._centre - np.asarray(point, float), axis=1)
        return [int(s) for s in np.flatnonzero(d <= reach + self._srad)]


__all__ = ["StaticShapes", "obstacle_shape", "z_to"]
