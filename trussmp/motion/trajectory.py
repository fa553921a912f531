"""A time-stamped joint trajectory of the robot, and its files.

``trajectory.json`` (format ``trussmp.trajectory/1``)::

    {"format": "trussmp.trajectory/1",
     "truss": "truss.json",                # path, relative to this file's folder (or absolute)
     "robot": "cellular_biped.yaml",       # robot module file, relative or absolute
     "robot_urdf": "cellular_biped.urdf",  # the same robot as URDF, for other tools
     "joint_names": ["j1", ...],
     "route": [9, 16, 18, 19, 21], "route_planner": "astar", "swing_planner": "RRTConnect",
     "samples": [{"t": 0.0, "q": [...], "stance": "A", "stance_node": 9,
                  "base_pose": [[...4x4...]]}, ...],
     "swings": [{"index": 1, "stance": "A", "holding_node": 9, "from_node": null, "to_node": 16,
                 "t_start": ..., "t_end": ..., ...}],
     "grips": [{"node": 9, "gripper": "A", "approach": [0, 0, 1], "t": 0.0}, ...]}

``stance`` names the gripper that holds; ``base_pose`` is the world pose of its
docking frame. Angles are radians, times seconds, lengths metres.
``trajectory.csv`` holds ``t`` and one column per joint.
"""

from __future__ import annotations

import csv
import io
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import TrajectoryFileError
from ..files import atomic_write_text, dumps_strict, read_json
from ..safe_input import real, short, short_path

FORMAT = "trussmp.trajectory/1"


@dataclass
class Trajectory:
    """Samples ``t`` (n,), ``q`` (n, nq), ``stance`` (n,) of "A"/"B", ``stance_node`` (n,),
    ``base_pose`` (n, 4, 4); plus per-swing and per-grip records."""

    joint_names: list[str]
    t: np.ndarray
    q: np.ndarray
    stance: list[str]
    stance_node: list[int]
    base_pose: np.ndarray
    swings: list[dict[str, Any]] = field(default_factory=list)
    grips: list[dict[str, Any]] = field(default_factory=list)
    route: list[int] = field(default_factory=list)
    meta: dict[str, Any] = field(default_factory=dict)
    truss_path: Path | None = None
    robot_path: Path | None = None
    robot_urdf_path: Path | None = None

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0]) if len(self.t) else 0.0

    def __len__(self) -> int:
        return len(self.t)

    def sample_at(self, time: float) -> int:
        """Index of the last sample at or before ``time``."""
        return int(np.clip(np.searchsorted(self.t, time, side="right") - 1, 0, len(self.t) - 1))

    def velocities(self) -> np.ndarray:
        """Joint velocities by finite differences (rad/s), same shape as ``q``."""
        if len(self.t) < 2:
            return np.zeros_like(self.q)
        return np.gradient(self.q, self.t, axis=0)

    def accelerations(self) -> np.ndarray:
        if len(self.t) < 3:
            return np.zeros_like(self.q)
        return np.gradient(self.velocities(), self.t, axis=0)

    # ---- files ------------------------------------------------------------------------
    def to_dict(self, base_dir: Path | None = None) -> dict[str, Any]:
        def rel(p: Path | None) -> str | None:
            if p is None:
                return None
            p = Path(p).resolve()
            if base_dir is not None:  # files inside the folder by relative name, others absolute
                base = Path(base_dir).resolve()
                if p.is_relative_to(base):
                    return p.relative_to(base).as_posix()
            return str(p)

        samples = [
            {"t": float(t), "q": q.tolist(), "stance": s, "stance_node": int(n), "base_pose": bp.tolist()}
            for t, q, s, n, bp in zip(self.t, self.q, self.stance, self.stance_node, self.base_pose)
        ]
        return {"format": FORMAT, "truss": rel(self.truss_path), "robot": rel(self.robot_path),
                "robot_urdf": rel(self.robot_urdf_path), "joint_names": list(self.joint_names),
                "route": list(self.route), **self.meta, "samples": samples, "swings": self.swings,
                "grips": self.grips}

    def csv_text(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["t", *self.joint_names, "stance", "stance_node"])
        for t, q, s, n in zip(self.t, self.q, self.stance, self.stance_node):
            w.writerow([f"{t:.6f}", *(f"{v:.9f}" for v in q), s, n])
        return buf.getvalue()

    def save(self, json_path: str | os.PathLike, csv_path: str | os.PathLike | None = None) -> None:
        """Write the JSON (and CSV) atomically. Files inside the JSON's folder are named relative
        to it, others by absolute path; :func:`trussmp.save_plan` writes a self-contained folder."""
        json_path = Path(json_path)
        text = dumps_strict(self.to_dict(json_path.parent)) + "\n"
        csv_text = self.csv_text() if csv_path is not None else None
        atomic_write_text(json_path, text)
        if csv_path is not None and csv_text is not None:
            atomic_write_text(csv_path, csv_text)


def _field(d: dict, key: str, where: str) -> Any:
    if key not in d:
        raise TrajectoryFileError(f"{where}: {key}: missing field")
    return d[key]


def _resolve(value: Any, base: Path, where: str, key: str, required: bool = True,
             must_exist: bool = True) -> Path | None:
    """A file named in the trajectory, relative to its folder ``base``."""
    if value is None and not required:
        return None
    if not isinstance(value, str) or not value or "\0" in value:
        raise TrajectoryFileError(f"{where}: {key}: expected a file path, got {short(value)}")
    p = Path(value)
    if not p.is_absolute():
        p = base / p
    try:
        found = p.is_file()
    except (OSError, ValueError):  # e.g. a name too long for the file system
        found = False
    if must_exist and not found:
        raise TrajectoryFileError(f"{where}: {key}: no such file {short(str(p), 80)}")
    return p


def trajectory_from_dict(d: Any, where: str = "<trajectory>", base_dir: Path | None = None,
                         require_files: bool = True) -> Trajectory:
    """Validate a parsed trajectory file; referenced files (relative to ``base_dir``) must
    exist unless ``require_files`` is false (a caller that overrides them)."""
    base = Path(base_dir) if base_dir is not None else Path.cwd()
    if not isinstance(d, dict):
        raise TrajectoryFileError(f"{where}: expected a JSON object at top level")
    fmt = _field(d, "format", where)
    if fmt != FORMAT:
        raise TrajectoryFileError(f"{where}: format: unknown format {short(fmt)} (expected {FORMAT!r})")
    must = require_files
    truss_path = _resolve(_field(d, "truss", where), base, where, "truss", must_exist=must)
    robot_path = _resolve(d.get("robot"), base, where, "robot", required=False, must_exist=must)
    urdf_path = _resolve(d.get("robot_urdf"), base, where, "robot_urdf", required=robot_path is None,
                         must_exist=must)
    names = _field(d, "joint_names", where)
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise TrajectoryFileError(f"{where}: joint_names: expected a non-empty list of strings")
    samples = _field(d, "samples", where)
    if not isinstance(samples, list) or not samples:
        raise TrajectoryFileError(f"{where}: samples: expected a non-empty list")
    n, nq = len(samples), len(names)
    t = np.empty(n)
    q = np.empty((n, nq))
    bp = np.empty((n, 4, 4))
    stance: list[str] = []
    nodes: list[int] = []
    for k, s in enumerate(samples):
        w = f"{where}: samples[{k}]"
        if not isinstance(s, dict):
            raise TrajectoryFileError(f"{w}: expected an object")
        t[k] = real(_field(s, "t", w), f"{w}.t", TrajectoryFileError)
        try:
            qk = np.asarray(_field(s, "q", w), dtype=float)
            pose = np.asarray(_field(s, "base_pose", w), dtype=float)
        except (TypeError, ValueError, OverflowError):
            raise TrajectoryFileError(f"{w}: q and base_pose must be numbers") from None
        if qk.shape != (nq,):
            raise TrajectoryFileError(f"{w}.q: expected {nq} joint values, got shape {qk.shape}")
        if pose.shape != (4, 4):
            raise TrajectoryFileError(f"{w}.base_pose: expected a 4x4 matrix, got shape {pose.shape}")
        if not (np.isfinite(t[k]) and np.all(np.isfinite(qk)) and np.all(np.isfinite(pose))):
            raise TrajectoryFileError(f"{w}: values must be finite")
        st = _field(s, "stance", w)
        if st not in ("A", "B"):
            raise TrajectoryFileError(f"{w}.stance: expected 'A' or 'B', got {short(st)}")
        node = _field(s, "stance_node", w)
        if isinstance(node, bool) or not isinstance(node, int) or not -(2**63) <= node < 2**63:
            raise TrajectoryFileError(f"{w}.stance_node: expected a node id, got {short(node)}")
        q[k], bp[k] = qk, pose
        stance.append(st)
        nodes.append(node)
    if np.any(np.diff(t) < 0):
        k = int(np.flatnonzero(np.diff(t) < 0)[0]) + 1
        raise TrajectoryFileError(f"{where}: samples[{k}].t: times must not decrease")
    route = _id_list(d.get("route", []), f"{where}: route")
    swings = _records(d.get("swings", []), f"{where}: swings", ("index", "stance", "holding_node", "to_node",
                                                              "t_start", "t_end"))
    grips = _records(d.get("grips", []), f"{where}: grips", ("node", "gripper", "approach", "t"))
    for k, g in enumerate(grips):
        a = g["approach"]
        if not (isinstance(a, list) and len(a) == 3):
            raise TrajectoryFileError(f"{where}: grips[{k}].approach: expected [x, y, z], got {short(a)}")
        for v in a:
            real(v, f"{where}: grips[{k}].approach", TrajectoryFileError)
        real(g["t"], f"{where}: grips[{k}].t", TrajectoryFileError)
        _id_list([g["node"]], f"{where}: grips[{k}].node")
    for k, sw in enumerate(swings):
        for key in ("t_start", "t_end"):
            real(sw[key], f"{where}: swings[{k}].{key}", TrajectoryFileError)
    meta = {k: v for k, v in d.items() if k not in {"format", "truss", "robot", "robot_urdf", "joint_names",
                                                     "route", "samples", "swings", "grips"}}
    return Trajectory(list(names), t, q, stance, nodes, bp, swings, grips, route, meta, truss_path, robot_path,
                      urdf_path)


def _id_list(value: Any, where: str) -> list[int]:
    if not isinstance(value, list) or not all(isinstance(v, int) and not isinstance(v, bool)
                                              and -(2**63) <= v < 2**63 for v in value):
        raise TrajectoryFileError(f"{where}: expected a list of node ids, got {short(value)}")
    return list(value)


def _records(value: Any, where: str, keys: tuple[str, ...]) -> list[dict[str, Any]]:
    if not isinstance(value, list):
        raise TrajectoryFileError(f"{where}: expected a list of objects, got {type(value).__name__}")
    for k, rec in enumerate(value):
        if not isinstance(rec, dict):
            raise TrajectoryFileError(f"{where}[{k}]: expected an object, got {short(rec)}")
        for key in keys:
            if key not in rec:
                raise TrajectoryFileError(f"{where}[{k}].{key}: missing field")
    return list(value)


def check_nodes(traj: Trajectory, truss: Any, where: str = "trajectory") -> None:
    """Every node the trajectory names must be in ``truss`` (raises TrajectoryFileError)."""
    known = set(truss.node_ids.tolist())
    named = [("route", n) for n in traj.route] + [("samples stance_node", n) for n in set(traj.stance_node)]
    named += [("grips node", g["node"]) for g in traj.grips]
    for what, n in named:
        if n not in known:
            raise TrajectoryFileError(f"{where}: {what} {n} is not a node of truss {short(truss.name)}")


def load_trajectory(path: str | os.PathLike, require_files: bool = True) -> Trajectory:
    """Read ``trajectory.json``; raises :class:`TrajectoryFileError` naming the file and field.

    The files it names are found relative to its own folder, from any current directory;
    ``require_files=False`` accepts missing ones (for a caller that supplies its own)."""
    p = Path(path)
    return trajectory_from_dict(read_json(p, TrajectoryFileError, "trajectory"), short_path(p), p.resolve().parent,
                                require_files)
