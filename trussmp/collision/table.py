"""Explicit identities of everything the scene collides: one row per object.

Static objects (:class:`StaticTable`) are numbered struts first, then ball heads, then
obstacles; row ``i`` holds the FCL object, what it is (:class:`StaticEntry`: kind, strut
index, node ids, obstacle name) and a bounding capsule (segment + radius) for the broad
phase. Robot shapes (:class:`RobotTable`) are numbered as ``Robot.collision_shapes()``;
each has an inflated FCL geometry and a few bounding spheres along its axis.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import fcl
import numpy as np

from ..errors import TrussmpError
from ..geometry import rot_z_to
from ..robot.shapes import LinkShape
from ..truss import Truss

#: slack (m) added to every broad-phase radius: pairs closer than this go to FCL
BROAD_SLACK = 1e-5


class RobotLike(Protocol):
    """What the scene needs from a robot model (``link_placements_batch`` is optional)."""

    def collision_shapes(self) -> list[LinkShape]: ...

    def link_placements(self, q: np.ndarray, stance: str, base_pose: np.ndarray) -> np.ndarray: ...


def strut_span(truss: Truss) -> np.ndarray:
    """Axial interval (m, 2) of each strut's cylinder, measured from its first node.

    The cylinder starts where its rim meets the ball head: ``sqrt(rn^2 - rs^2)`` from the
    centre (at the surface ``rn`` when the strut is thicker than the ball).
    """
    rn, rs = truss.node_radius, truss.strut_radius
    c0 = np.sqrt(rn**2 - rs**2) if rs < rn else rn
    length = truss.strut_lengths()
    return np.column_stack([np.full(len(length), c0), length - c0])


@dataclass(frozen=True)
class StaticEntry:
    """What static object ``i`` is: ``kind`` strut | node | obstacle, and which one."""

    kind: str
    label: str
    index: int  # strut index, node index or obstacle index
    nodes: tuple[int, ...] = ()
    obstacle: str | None = None


class StaticTable:
    """The truss's struts, ball heads and obstacles as numbered FCL objects."""

    def __init__(self, truss: Truss) -> None:
        self.truss = truss
        xyz, idx = truss.xyz, truss.strut_indices
        self.n_struts = int(truss.n_struts)
        self.span = strut_span(truss)
        self.axis_dir = np.zeros((len(idx), 3))
        entries: list[StaticEntry] = []
        objects: list[Any] = []
        a, u, length, radius = [], [], [], []
        for k, (i, j) in enumerate(idx):
            na, nb = (int(v) for v in truss.struts[k])
            axis = xyz[j] - xyz[i]
            self.axis_dir[k] = axis / np.linalg.norm(axis)
            s0, s1 = self.span[k]
            objects.append(self.cylinder(k, s0, s1))
            entries.append(StaticEntry("strut", f"strut {k} (nodes {na}-{nb})", k, (na, nb)))
            a.append(xyz[i] + self.axis_dir[k] * s0)
            u.append(self.axis_dir[k])
            length.append(max(0.0, s1 - s0))
            radius.append(truss.strut_radius)
        for i, nid in enumerate(truss.node_ids.tolist()):
            objects.append(fcl.CollisionObject(fcl.Sphere(truss.node_radius), fcl.Transform(xyz[i])))
            entries.append(StaticEntry("node", f"node {nid}", i, (nid,)))
            a.append(xyz[i])
            u.append(np.array([0.0, 0.0, 1.0]))
            length.append(0.0)
            radius.append(truss.node_radius)
        for k, ob in enumerate(truss.obstacles):
            objects.append(ob.fcl_object())
            entries.append(StaticEntry("obstacle", f"obstacle {ob.name!r}", k, (), ob.name))
            lo, hi = (np.asarray(v, dtype=float) for v in ob.aabb())
            a.append((lo + hi) / 2)
            u.append(np.array([0.0, 0.0, 1.0]))
            length.append(0.0)
            radius.append(float(np.linalg.norm(hi - lo)) / 2)
        self.entries = entries
        self.objects = objects
        self.seg_a = np.array(a, dtype=float).reshape(-1, 3)
        self.seg_u = np.array(u, dtype=float).reshape(-1, 3)
        self.seg_len = np.array(length, dtype=float)
        self.radius = np.array(radius, dtype=float)
        self.incident: list[list[int]] = [[] for _ in range(truss.n_nodes)]
        for k, (i, j) in enumerate(idx):
            self.incident[int(i)].append(k)
            self.incident[int(j)].append(k)
        self._far: dict[tuple[int, bool, bool, float], Any] = {}
        #: objects derived from the rows by other modules (e.g. coal copies), built once per scene
        self.derived: dict[str, Any] = {}

    def __len__(self) -> int:
        return len(self.entries)

    def node_row(self, node_index: int) -> int:
        """Row of the ball head with node index ``node_index``."""
        return self.n_struts + int(node_index)

    def cylinder(self, k: int, s0: float, s1: float) -> Any:
        """Strut ``k``'s cylinder over the axial interval [s0, s1] from its first node."""
        p0 = self.truss.xyz[self.truss.strut_indices[k, 0]]
        u = self.axis_dir[k]
        geom = fcl.Cylinder(self.truss.strut_radius, s1 - s0)
        return fcl.CollisionObject(geom, fcl.Transform(rot_z_to(u), p0 + u * (s0 + s1) / 2))

    def far_part(self, k: int, cut_first: bool, cut_second: bool, end_zone: float) -> Any | None:
        """Strut ``k`` without its end zone(s) at the first/second node; None if nothing is left."""
        key = (k, cut_first, cut_second, end_zone)
        if key not in self._far:
            s0, s1 = self.span[k]
            length = s1 + s0
            if cut_first:
                s0 = max(s0, end_zone)
            if cut_second:
                s1 = min(s1, length - end_zone)
            self._far[key] = self.cylinder(k, s0, s1) if s1 - s0 > 1e-9 else None
        return self._far[key]

    def near(self, point: np.ndarray, reach: float) -> np.ndarray:
        """Rows whose bounding capsule comes within ``reach`` of ``point`` (sorted)."""
        d = np.asarray(point, dtype=float) - self.seg_a
        t = np.clip(np.einsum("ij,ij->i", d, self.seg_u), 0.0, self.seg_len)
        gap = np.linalg.norm(d - t[:, None] * self.seg_u, axis=1) - self.radius
        return np.flatnonzero(gap <= reach)


def inflated_geometry(shape: LinkShape, margin: float) -> Any:
    """FCL geometry of ``shape`` grown by ``margin`` (capsule dims: radius, cylinder-part length)."""
    d = shape.dims
    if shape.kind == "capsule":
        return fcl.Capsule(d[0] + margin, d[1])
    if shape.kind == "cylinder":
        return fcl.Cylinder(d[0] + margin, d[1] + 2 * margin)
    if shape.kind == "sphere":
        return fcl.Sphere(d[0] + margin)
    if shape.kind == "box":
        return fcl.Box(d[0] + 2 * margin, d[1] + 2 * margin, d[2] + 2 * margin)
    raise TrussmpError(f"collision shape {shape.name!r}: unknown kind {shape.kind!r}")


def bounding_spheres(shape: LinkShape, margin: float) -> list[tuple[float, float]]:
    """Spheres (z along the shape's axis, radius) that together contain the inflated shape."""
    d = shape.dims
    if shape.kind in ("capsule", "cylinder"):
        r = d[0] + margin
        half = d[1] / 2 if shape.kind == "capsule" else d[1] / 2 + margin
        n = max(1, min(8, int(np.ceil(2 * half / max(2 * r, 1e-9)))))
        h = half / n
        rho = r + h if shape.kind == "capsule" else float(np.hypot(r, h))
        return [(-half + (2 * i + 1) * h, rho) for i in range(n)]
    if shape.kind == "sphere":
        return [(0.0, d[0] + margin)]
    return [(0.0, float(np.linalg.norm(np.asarray(d) / 2 + margin)))]


class RobotTable:
    """The robot's collision shapes (inflated by ``margin``) and their broad-phase spheres."""

    def __init__(self, shapes: list[LinkShape], margin: float) -> None:
        self.shapes = shapes
        self.margin = margin
        owner, z, rho = [], [], []
        for n, s in enumerate(shapes):
            for zi, ri in bounding_spheres(s, margin):
                owner.append(n)
                z.append(zi)
                rho.append(ri)
        self.sphere_shape = np.array(owner, dtype=np.intp)
        self.sphere_z = np.array(z, dtype=float)
        self.sphere_radius = np.array(rho, dtype=float)

    def __len__(self) -> int:
        return len(self.shapes)

    def make_objects(self) -> list[Any]:
        """One fresh FCL object per shape (a checker owns its own, placed per query)."""
        return [fcl.CollisionObject(inflated_geometry(s, self.margin), fcl.Transform()) for s in self.shapes]
