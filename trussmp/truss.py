"""The truss model: ball-head nodes, struts, obstacles, blocked nodes; JSON load/save.

File format ``trussmp.truss/1`` is documented in docs/truss-format.md. Inside, every
length is in metres; a file declares ``"units": "mm"`` or ``"m"`` and is converted at
the boundary. Saving writes the truss's own units and round-trips exactly.
"""

from __future__ import annotations

import json
import os
import sys
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from .errors import QueryError, TrussFileError
from .files import atomic_write_text, read_json
from .obstacles import MeshObstacle, Obstacle, obstacle_from_json
from .safe_input import real, short, short_path
from .units import UNITS, to_file_units

FORMAT = "trussmp.truss/1"
DEFAULT_NODE_RADIUS = 0.04
DEFAULT_STRUT_RADIUS = 0.015


def models_dir() -> Path:
    """Folder of shipped models: inside the installed package, else the checkout's models/."""
    here = Path(__file__).resolve().parent
    for cand in (here / "models", here.parent / "models"):
        if (cand / "paper_truss.json").is_file():
            return cand
    raise TrussFileError(f"cannot find the shipped models folder (looked in {here / 'models'} and "
                         f"{here.parent / 'models'})")


#: short names for shipped trusses, usable wherever a truss file is expected
SHIPPED = {"paper": "paper_truss.json"}


def resolve_truss_path(name_or_path: str | os.PathLike) -> Path:
    s = str(name_or_path)
    if s in SHIPPED:
        return models_dir() / SHIPPED[s]
    return Path(s)


@dataclass(eq=False)
class Truss:
    """A space truss. ``node_ids`` are stable integer ids; ``xyz`` is (n, 3) in metres.

    ``struts`` is an (m, 2) array of node *ids*. Radii are metres.
    """

    node_ids: np.ndarray
    xyz: np.ndarray
    struts: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    node_radius: float = DEFAULT_NODE_RADIUS
    strut_radius: float = DEFAULT_STRUT_RADIUS
    obstacles: tuple[Obstacle, ...] = ()
    blocked_nodes: frozenset[int] = frozenset()
    name: str = "truss"
    units: str = "m"
    note: str | None = None
    source: Path | None = None

    def __post_init__(self) -> None:
        where = short_path(self.source) if self.source else f"truss {short(self.name)}"
        self.node_ids = np.asarray(self.node_ids, dtype=np.int64).reshape(-1)
        self.xyz = np.asarray(self.xyz, dtype=float)
        if self.xyz.shape != (len(self.node_ids), 3):
            raise TrussFileError(f"{where}: xyz must be ({len(self.node_ids)}, 3), got {self.xyz.shape}")
        if len(self.node_ids) == 0:
            raise TrussFileError(f"{where}: nodes: a truss needs at least one node")
        if not np.all(np.isfinite(self.xyz)):
            bad = int(self.node_ids[np.flatnonzero(~np.all(np.isfinite(self.xyz), axis=1))[0]])
            raise TrussFileError(f"{where}: node {bad}: coordinates must be finite")
        order = np.argsort(self.node_ids, kind="stable")
        sorted_ids = self.node_ids[order]
        dup = np.flatnonzero(sorted_ids[1:] == sorted_ids[:-1])
        if len(dup):
            raise TrussFileError(f"{where}: nodes: duplicate node id {int(sorted_ids[dup[0]])}")
        self._order = order
        self._sorted_ids = sorted_ids
        self.struts = np.asarray(self.struts, dtype=np.int64).reshape(-1, 2)
        if not isinstance(self.units, str) or self.units not in UNITS:
            raise TrussFileError(f"{where}: units: unknown units {short(self.units)} (known: {', '.join(UNITS)})")
        for key in ("node_radius", "strut_radius"):
            v = real(getattr(self, key), f"{where}: {key}", TrussFileError, MAX_COORD_M)
            if v <= 0:
                raise TrussFileError(f"{where}: {key}: expected a positive finite number, got {v!r}")
            setattr(self, key, v)
        if len(self.struts):
            idx = self._lookup(self.struts.reshape(-1))
            if np.any(idx < 0):
                k = int(np.flatnonzero(idx < 0)[0])
                raise TrussFileError(
                    f"{where}: struts[{k // 2}]: unknown node {int(self.struts.reshape(-1)[k])}"
                )
            idx = idx.reshape(-1, 2)
            length = np.linalg.norm(self.xyz[idx[:, 0]] - self.xyz[idx[:, 1]], axis=1)
            if np.any(length <= 0):
                k = int(np.flatnonzero(length <= 0)[0])
                a, b = self.struts[k]
                raise TrussFileError(f"{where}: struts[{k}]: zero-length strut between nodes {a} and {b}")
            self._strut_idx = idx
        else:
            self._strut_idx = np.zeros((0, 2), dtype=np.int64)
        self.blocked_nodes = frozenset(int(b) for b in self.blocked_nodes)
        if self.blocked_nodes:
            b = np.fromiter(self.blocked_nodes, dtype=np.int64)
            missing = b[self._lookup(b) < 0]
            if len(missing):
                raise TrussFileError(f"{where}: blocked_nodes: unknown node {int(missing[0])}")
        names = [o.name for o in self.obstacles]
        if len(set(names)) != len(names):
            dupe = next(n for n in names if names.count(n) > 1)
            raise TrussFileError(f"{where}: obstacles: duplicate obstacle name {short(dupe)}")
        self.obstacles = tuple(self.obstacles)

    # ---- look-ups ------------------------------------------------------------------
    def _lookup(self, ids: np.ndarray) -> np.ndarray:
        """Indices of ``ids`` into the node arrays, -1 where unknown."""
        ids = np.asarray(ids, dtype=np.int64)
        pos = np.searchsorted(self._sorted_ids, ids)
        pos_c = np.minimum(pos, len(self._sorted_ids) - 1)
        found = self._sorted_ids[pos_c] == ids
        return np.where(found, self._order[pos_c], -1)

    def index(self, node_id: int, role: str = "node") -> int:
        """Array index of a node id; raises :class:`QueryError` naming the node if unknown."""
        if isinstance(node_id, bool) or not isinstance(node_id, (int, np.integer)):
            raise QueryError(f"{role} {short(node_id)}: node ids are integers")
        if not -(2**63) <= node_id < 2**63:
            raise QueryError(f"{role} node {short(node_id)} is not in truss {short(self.name)}")
        i = self._id_map.get(int(node_id), -1) if self.n_nodes <= 200_000 else int(self._lookup(np.array([node_id]))[0])
        if i < 0:
            raise QueryError(f"{role} node {node_id} is not in truss {short(self.name)}")
        return i

    @cached_property
    def _id_map(self) -> dict[int, int]:
        return {nid: k for k, nid in enumerate(self.node_ids.tolist())}

    def indices(self, node_ids) -> np.ndarray:
        idx = self._lookup(np.asarray(node_ids, dtype=np.int64))
        if np.any(idx < 0):
            bad = np.asarray(node_ids)[idx < 0][0]
            raise QueryError(f"node {int(bad)} is not in truss {short(self.name)}")
        return idx

    @property
    def n_nodes(self) -> int:
        return len(self.node_ids)

    @property
    def n_struts(self) -> int:
        return len(self.struts)

    @property
    def strut_indices(self) -> np.ndarray:
        """(m, 2) strut end indices into ``xyz``."""
        return self._strut_idx

    @cached_property
    def blocked_mask(self) -> np.ndarray:
        mask = np.zeros(self.n_nodes, dtype=bool)
        if self.blocked_nodes:
            mask[self.indices(np.fromiter(self.blocked_nodes, dtype=np.int64))] = True
        return mask

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.xyz.min(axis=0), self.xyz.max(axis=0)

    def strut_lengths(self) -> np.ndarray:
        i = self._strut_idx
        return np.linalg.norm(self.xyz[i[:, 0]] - self.xyz[i[:, 1]], axis=1)

    def with_blocked(self, extra: set[int] | frozenset[int]) -> Truss:
        """A copy with more blocked nodes."""
        return Truss(self.node_ids, self.xyz, self.struts, self.node_radius, self.strut_radius,
                     self.obstacles, self.blocked_nodes | frozenset(extra), self.name, self.units,
                     self.note, self.source)

    def with_obstacles(self, obstacles: tuple[Obstacle, ...] | list[Obstacle]) -> Truss:
        """A copy with these obstacles added."""
        return Truss(self.node_ids, self.xyz, self.struts, self.node_radius, self.strut_radius,
                     self.obstacles + tuple(obstacles), self.blocked_nodes, self.name, self.units,
                     self.note, self.source)

    def info(self) -> dict[str, Any]:
        lo, hi = self.bounds()
        return {"name": self.name, "nodes": self.n_nodes, "struts": self.n_struts,
                "blocked_nodes": len(self.blocked_nodes), "obstacles": len(self.obstacles),
                "bounds_m": [lo.tolist(), hi.tolist()], "node_radius_m": self.node_radius,
                "strut_radius_m": self.strut_radius}


# ---- JSON ------------------------------------------------------------------------------
def _num(value: Any, where: str) -> float:
    """A finite number (file units; the caller bounds magnitudes); anything else names ``where``."""
    return real(value, where, TrussFileError, sys.float_info.max)


def _int(value: Any, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise TrussFileError(f"{where}: expected an integer node id, got {short(value)}")
    if not -(2**63) <= value < 2**63:
        raise TrussFileError(f"{where}: node id {short(value)} is out of the 64-bit range")
    return value


#: coordinates beyond this many metres are taken for a units mistake
MAX_COORD_M = 1e7
TOP_FIELDS = {"format", "name", "note", "units", "nodes", "struts", "node_radius", "strut_radius", "obstacles",
              "blocked_nodes"}


def _no_unknown(d: dict, allowed: set[str], where: str) -> None:
    extra = sorted(set(d) - allowed)
    if extra:
        raise TrussFileError(f"{where}: unknown field {short(extra[0])} (known: {', '.join(sorted(allowed))})")


def truss_from_dict(d: Any, source: str | Path | None = None) -> Truss:
    """Build a :class:`Truss` from parsed JSON, validating every field."""
    src = short_path(source) if source is not None else "<truss data>"
    base_dir = Path(source).resolve().parent if source is not None else None
    if not isinstance(d, dict):
        raise TrussFileError(f"{src}: expected a JSON object at top level")
    _no_unknown(d, TOP_FIELDS, src)
    fmt = d.get("format")
    if fmt is None:
        raise TrussFileError(f"{src}: format: missing field (expected {FORMAT!r})")
    if fmt != FORMAT:
        raise TrussFileError(f"{src}: format: unknown format {short(fmt)} (expected {FORMAT!r})")
    units = d.get("units")
    if units is None:
        raise TrussFileError(f"{src}: units: missing field (expected one of {', '.join(UNITS)})")
    if not isinstance(units, str) or units not in UNITS:
        raise TrussFileError(f"{src}: units: unknown units {short(units)} (expected one of {', '.join(UNITS)})")
    per_m = UNITS[units]
    nodes = d.get("nodes")
    if nodes is None:
        raise TrussFileError(f"{src}: nodes: missing field")
    if not isinstance(nodes, list) or not nodes:
        raise TrussFileError(f"{src}: nodes: expected a non-empty list")
    ids = np.empty(len(nodes), dtype=np.int64)
    xyz = np.empty((len(nodes), 3), dtype=float)
    for k, nd in enumerate(nodes):
        if not isinstance(nd, dict):
            raise TrussFileError(f"{src}: nodes[{k}]: expected an object with 'id' and 'xyz'")
        if "id" not in nd:
            raise TrussFileError(f"{src}: nodes[{k}].id: missing field")
        if len(nd) > 2:
            _no_unknown(nd, {"id", "xyz"}, f"{src}: nodes[{k}]")
        if "xyz" not in nd:
            raise TrussFileError(f"{src}: nodes[{k}].xyz: missing field")
        ids[k] = _int(nd["id"], f"{src}: nodes[{k}].id")
        p = nd["xyz"]
        if not isinstance(p, list) or len(p) != 3:
            raise TrussFileError(f"{src}: nodes[{k}].xyz (node {ids[k]}): expected [x, y, z], got {short(p)}")
        for c in range(3):
            xyz[k, c] = _num(p[c], f"{src}: nodes[{k}].xyz (node {ids[k]})")
    struts_in = d.get("struts", [])
    if not isinstance(struts_in, list):
        raise TrussFileError(f"{src}: struts: expected a list of [a, b] node id pairs")
    struts = np.empty((len(struts_in), 2), dtype=np.int64)
    for k, s in enumerate(struts_in):
        if not isinstance(s, list) or len(s) != 2:
            raise TrussFileError(f"{src}: struts[{k}]: expected [a, b], got {short(s)}")
        struts[k] = (_int(s[0], f"{src}: struts[{k}]"), _int(s[1], f"{src}: struts[{k}]"))
    radii = {}
    for key, default in (("node_radius", DEFAULT_NODE_RADIUS * per_m), ("strut_radius", DEFAULT_STRUT_RADIUS * per_m)):
        v = _num(d.get(key, default), f"{src}: {key}")
        if v <= 0:
            raise TrussFileError(f"{src}: {key}: expected a positive number, got {v!r}")
        if v / per_m > MAX_COORD_M:
            raise TrussFileError(f"{src}: {key}: beyond {MAX_COORD_M:g} m (check the units)")
        radii[key] = v / per_m
    obstacles_in = d.get("obstacles", [])
    if not isinstance(obstacles_in, list):
        raise TrussFileError(f"{src}: obstacles: expected a list")
    obstacles = tuple(
        obstacle_from_json(o, f"{src}: obstacles[{k}]", per_m, base_dir) for k, o in enumerate(obstacles_in)
    )
    blocked_in = d.get("blocked_nodes", [])
    if not isinstance(blocked_in, list):
        raise TrussFileError(f"{src}: blocked_nodes: expected a list of node ids")
    blocked = frozenset(_int(b, f"{src}: blocked_nodes[{k}]") for k, b in enumerate(blocked_in))
    name = d.get("name", Path(src).stem if source is not None else "truss")
    if not isinstance(name, str):
        raise TrussFileError(f"{src}: name: expected a string, got {short(name)}")
    note = d.get("note")
    if note is not None and not isinstance(note, str):
        raise TrussFileError(f"{src}: note: expected a string")
    big = np.abs(xyz / per_m) > MAX_COORD_M
    if big.any():
        k = int(np.flatnonzero(big.any(axis=1))[0])
        raise TrussFileError(f"{src}: nodes[{k}].xyz (node {ids[k]}): coordinates beyond {MAX_COORD_M:g} m "
                             f"(check the units)")
    return Truss(ids, xyz / per_m, struts, radii["node_radius"], radii["strut_radius"], obstacles,
                 blocked, name, units, note, Path(source) if source is not None else None)


def truss_to_dict(truss: Truss, units: str | None = None, base_dir: str | os.PathLike | None = None) -> dict[str, Any]:
    """The JSON object of ``truss`` in ``units``; mesh files are named relative to ``base_dir``."""
    units = units or truss.units
    if not isinstance(units, str) or units not in UNITS:
        raise TrussFileError(f"units: unknown units {short(units)} (known: {', '.join(UNITS)})")
    per_m = UNITS[units]
    xyz = to_file_units(truss.xyz, per_m).tolist()
    d: dict[str, Any] = {"format": FORMAT, "name": truss.name, "units": units}
    if truss.note:
        d["note"] = truss.note
    d["node_radius"] = float(to_file_units(np.array([truss.node_radius]), per_m)[0])
    d["strut_radius"] = float(to_file_units(np.array([truss.strut_radius]), per_m)[0])
    d["nodes"] = [{"id": int(i), "xyz": p} for i, p in zip(truss.node_ids.tolist(), xyz)]
    d["struts"] = truss.struts.tolist()
    d["obstacles"] = [o.to_json(per_m, Path(base_dir) if base_dir is not None else None, units)
                      if isinstance(o, MeshObstacle) else o.to_json(per_m) for o in truss.obstacles]
    d["blocked_nodes"] = sorted(truss.blocked_nodes)
    return d


def load_truss(path: str | os.PathLike) -> Truss:
    """Read a truss file (or a shipped name such as ``"paper"``)."""
    p = resolve_truss_path(path)
    return truss_from_dict(read_json(p, TrussFileError, "truss"), p)


def save_truss(truss: Truss, path: str | os.PathLike, units: str | None = None) -> Path:
    """Write ``truss`` as ``trussmp.truss/1`` JSON (atomically). Mesh obstacles keep their file names."""
    text = json.dumps(truss_to_dict(truss, units, Path(path).parent), indent=1)
    atomic_write_text(path, text + "\n")
    return Path(path)
