"""Obstacles in the truss's workspace: box, sphere, capped cylinder and triangle mesh.

Each obstacle knows its axis-aligned bounds, whether points lie inside it, how to
become an FCL collision object, and how to write itself back to a truss file.
Coordinates are metres inside; ``per_m`` is the number of file units per metre.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from .errors import TrussFileError
from .geometry import rot_z_to, rpy_matrix
from .safe_input import real, short
from .units import UNITS, to_file_units


def _vec3(value: Any, where: str) -> np.ndarray:
    if (
        not isinstance(value, (list, tuple))
        or len(value) != 3
        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
    ):
        raise TrussFileError(f"{where}: expected a list of 3 numbers, got {short(value)}")
    return np.array([real(v, where, TrussFileError) for v in value])


def _positive(value: Any, where: str) -> float:
    v = real(value, where, TrussFileError)
    if v <= 0:
        raise TrussFileError(f"{where}: expected a positive finite number, got {short(value)}")
    return v


def _num_out(values: np.ndarray | float, per_m: float) -> list[float]:
    """Metres -> file units, exact under the inverse of the loader's conversion."""
    return [float(v) for v in to_file_units(np.atleast_1d(values), per_m)]


@dataclass(frozen=True, eq=False)
class Obstacle:
    """Base of all obstacles; ``name`` identifies it in collision reports."""

    name: str
    kind: ClassVar[str] = ""

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Boolean mask of the (k, 3) points that lie inside the obstacle."""
        raise NotImplementedError

    def fcl_object(self):  # -> fcl.CollisionObject
        raise NotImplementedError

    def to_json(self, per_m: float) -> dict[str, Any]:
        raise NotImplementedError


@dataclass(frozen=True, eq=False)
class Box(Obstacle):
    center: np.ndarray = field(default_factory=lambda: np.zeros(3))
    size: np.ndarray = field(default_factory=lambda: np.ones(3))
    rpy_deg: np.ndarray = field(default_factory=lambda: np.zeros(3))
    kind: ClassVar[str] = "box"

    @property
    def rotation(self) -> np.ndarray:
        return rpy_matrix(np.radians(self.rpy_deg))

    def aabb(self):
        half = np.abs(self.rotation) @ (self.size / 2)
        return self.center - half, self.center + half

    def contains(self, points):
        local = (np.asarray(points, float) - self.center) @ self.rotation
        return np.all(np.abs(local) <= self.size / 2, axis=1)

    def fcl_object(self):
        import fcl

        return fcl.CollisionObject(fcl.Box(*self.size), fcl.Transform(self.rotation, self.center))

    def to_json(self, per_m):
        d: dict[str, Any] = {"name": self.name, "type": "box", "center": _num_out(self.center, per_m),
                             "size": _num_out(self.size, per_m)}
        if np.any(self.rpy_deg):
            d["rpy_deg"] = [float(v) for v in self.rpy_deg]
        return d


@dataclass(frozen=True, eq=False)
class Sphere(Obstacle):
    center: np.ndarray = field(default_factory=lambda: np.zeros(3))
    radius: float = 1.0
    kind: ClassVar[str] = "sphere"

    def aabb(self):
        return self.center - self.radius, self.center + self.radius

    def contains(self, points):
        return np.linalg.norm(np.asarray(points, float) - self.center, axis=1) <= self.radius

    def fcl_object(self):
        import fcl

        return fcl.CollisionObject(fcl.Sphere(self.radius), fcl.Transform(self.center))

    def to_json(self, per_m):
        return {"name": self.name, "type": "sphere", "center": _num_out(self.center, per_m),
                "radius": _num_out(self.radius, per_m)[0]}


@dataclass(frozen=True, eq=False)
class Cylinder(Obstacle):
    """Capped cylinder between ``start`` and ``end``."""

    start: np.ndarray = field(default_factory=lambda: np.zeros(3))
    end: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    radius: float = 1.0
    kind: ClassVar[str] = "cylinder"

    def aabb(self):
        axis = self.end - self.start
        axis = axis / np.linalg.norm(axis)
        ext = self.radius * np.sqrt(np.clip(1.0 - axis**2, 0.0, 1.0))
        lo = np.minimum(self.start, self.end) - ext
        hi = np.maximum(self.start, self.end) + ext
        return lo, hi

    def contains(self, points):
        p = np.asarray(points, float) - self.start
        axis = self.end - self.start
        length = np.linalg.norm(axis)
        u = axis / length
        t = p @ u
        radial = np.linalg.norm(p - t[:, None] * u, axis=1)
        return (t >= 0) & (t <= length) & (radial <= self.radius)

    def fcl_object(self):
        import fcl

        axis = self.end - self.start
        length = float(np.linalg.norm(axis))
        return fcl.CollisionObject(
            fcl.Cylinder(self.radius, length), fcl.Transform(rot_z_to(axis), (self.start + self.end) / 2)
        )

    def to_json(self, per_m):
        return {"name": self.name, "type": "cylinder", "start": _num_out(self.start, per_m),
                "end": _num_out(self.end, per_m), "radius": _num_out(self.radius, per_m)[0]}


@dataclass(frozen=True, eq=False)
class MeshObstacle(Obstacle):
    """A triangle mesh read by trimesh.

    ``file`` is the name as written in the truss file; ``path`` the file it resolved
    to; ``units`` the units of the mesh's vertices (``None``: the truss file's units).
    """

    file: str = ""
    vertices: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    faces: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), dtype=np.int64))
    path: Path | None = None
    units: str | None = None
    kind: ClassVar[str] = "mesh"

    def trimesh(self):
        import trimesh

        return trimesh.Trimesh(self.vertices, self.faces, process=False)

    def aabb(self):
        return self.vertices.min(axis=0), self.vertices.max(axis=0)

    def contains(self, points):
        mesh = self.trimesh()
        if not mesh.is_watertight:
            return np.zeros(len(points), dtype=bool)
        return np.asarray(mesh.contains(np.asarray(points, float)), dtype=bool)

    def fcl_object(self):
        import fcl

        model = fcl.BVHModel()
        model.beginModel(len(self.vertices), len(self.faces))
        model.addSubModel(self.vertices, self.faces)
        model.endModel()
        return fcl.CollisionObject(model, fcl.Transform())

    def to_json(self, per_m, base_dir: Path | None = None, file_units: str | None = None):
        """The file is named relative to ``base_dir`` (where the truss is written), and its
        vertex units are stated whenever they differ from the truss file's."""
        import os

        name = self.file
        if self.path is not None and base_dir is not None:
            name = os.path.relpath(self.path, Path(base_dir).resolve())
        d: dict[str, Any] = {"name": self.name, "type": "mesh", "file": name}
        if self.units is not None and self.units != file_units:
            d["units"] = self.units
        return d


def obstacle_from_json(d: Any, where: str, per_m: float, base_dir: Path | None) -> Obstacle:
    """Parse one entry of a truss file's ``obstacles`` list (``where`` names it in errors)."""
    if not isinstance(d, dict):
        raise TrussFileError(f"{where}: expected an object, got {type(d).__name__}")
    name = d.get("name")
    if not isinstance(name, str) or not name:
        raise TrussFileError(f"{where}.name: expected a non-empty string, got {short(name)}")
    kind = d.get("type")
    if not isinstance(kind, str):
        raise TrussFileError(f"{where}.type: expected box, sphere, cylinder or mesh, got {short(kind)}")
    fields = {"box": {"center", "size", "rpy_deg"}, "sphere": {"center", "radius"},
              "cylinder": {"start", "end", "radius"}, "mesh": {"file", "units"}}
    if kind in fields:
        extra = sorted(set(d) - fields[kind] - {"name", "type"})
        if extra:
            known = ", ".join(sorted(fields[kind] | {"name", "type"}))
            raise TrussFileError(f"{where}: unknown field {short(extra[0])} for a {kind} obstacle (known: {known})")

    def need(key: str) -> Any:
        if key not in d:
            raise TrussFileError(f"{where}.{key}: missing field for a {kind} obstacle")
        return d[key]

    if kind == "box":
        size = _vec3(need("size"), f"{where}.size") / per_m
        if np.any(size <= 0):
            raise TrussFileError(f"{where}.size: every side must be positive, got {short(d['size'])}")
        rpy = _vec3(d.get("rpy_deg", [0, 0, 0]), f"{where}.rpy_deg")
        return Box(name, _vec3(need("center"), f"{where}.center") / per_m, size, rpy)
    if kind == "sphere":
        return Sphere(name, _vec3(need("center"), f"{where}.center") / per_m,
                      _positive(need("radius"), f"{where}.radius") / per_m)
    if kind == "cylinder":
        start = _vec3(need("start"), f"{where}.start") / per_m
        end = _vec3(need("end"), f"{where}.end") / per_m
        if np.allclose(start, end):
            raise TrussFileError(f"{where}: cylinder start and end coincide")
        return Cylinder(name, start, end, _positive(need("radius"), f"{where}.radius") / per_m)
    if kind == "mesh":
        mesh_units = d.get("units")
        if mesh_units is not None and (not isinstance(mesh_units, str) or mesh_units not in UNITS):
            raise TrussFileError(f"{where}.units: unknown units {short(mesh_units)} (known: {', '.join(UNITS)})")
        mesh_per_m = UNITS[mesh_units] if mesh_units is not None else per_m
        file_units = next(u for u, v in UNITS.items() if v == per_m)
        rel = need("file")
        if not isinstance(rel, str) or not rel or "\0" in rel:
            raise TrussFileError(f"{where}.file: expected a file name, got {short(rel)}")
        path = Path(rel) if base_dir is None or Path(rel).is_absolute() else base_dir / rel
        try:
            is_file = path.is_file()
        except (OSError, ValueError):  # e.g. a name too long for the file system
            is_file = False
        if not is_file:
            raise TrussFileError(f"{where}.file: no such mesh file {short(str(path), 80)}")
        import trimesh

        mesh: Any  # a trimesh.Trimesh with force="mesh"
        try:
            mesh = trimesh.load(path, force="mesh")
        except Exception as exc:  # trimesh raises many kinds
            raise TrussFileError(f"{where}.file: trimesh cannot read {short(str(path), 80)}: "
                                 f"{short(str(exc).splitlines()[0] if str(exc) else type(exc).__name__, 80)[1:-1]}"
                                 ) from None
        if len(mesh.faces) == 0:
            raise TrussFileError(f"{where}.file: mesh {short(str(path), 80)} has no triangles")
        return MeshObstacle(name, rel, np.asarray(mesh.vertices, float) / mesh_per_m,
                            np.asarray(mesh.faces, dtype=np.int64), path.resolve(), mesh_units or file_units)
    raise TrussFileError(f"{where}.type: unknown obstacle type {short(kind)} (known: box, sphere, cylinder, mesh)")
