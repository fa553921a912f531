"""Checks of a trajectory by the verifier: configurations and segments, and a written plan from its files."""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import TrajectoryFileError, TrussmpError
from ..truss import Truss, load_truss
from .verifier import Verifier


@dataclass(frozen=True)
class Failure:
    """A sample (``t`` = 0) or a point ``t`` in (0, 1] along the segment from sample ``index``."""

    index: int
    t: float
    q: np.ndarray = field(repr=False)
    gripper: str
    node: int
    contacts: tuple[str, ...]

    def __str__(self) -> str:
        where = f"sample {self.index}" if self.t == 0.0 else f"segment {self.index}->{self.index + 1} at t={self.t:.3f}"
        return f"{where} (stance {self.gripper} on node {self.node}): " + "; ".join(self.contacts)


@dataclass(frozen=True, eq=False)
class FileStance:
    """A stance read from a trajectory file (what :func:`check_files` builds)."""

    gripper: str
    node: int
    base_pose: np.ndarray
    allowed: dict[str, frozenset[int]] = field(default_factory=dict)


def _same_stance(s1: Any, s2: Any) -> bool:
    if s1 is s2:
        return True
    a1 = {g: frozenset(v) for g, v in dict(getattr(s1, "allowed", {}) or {}).items()}
    a2 = {g: frozenset(v) for g, v in dict(getattr(s2, "allowed", {}) or {}).items()}
    return (s1.gripper == s2.gripper and int(s1.node) == int(s2.node) and a1 == a2
            and np.allclose(np.asarray(s1.base_pose, float), np.asarray(s2.base_pose, float), atol=1e-12))


def verify_configurations(truss: Truss, robot: Any, qs: np.ndarray | Sequence[np.ndarray],
                          stances: Any | Sequence[Any], *, resolution: float | None = 0.01,
                          margin: float = 0.005, end_zone: float | None = None,
                          verifier: Verifier | None = None) -> list[Failure]:
    """Check every sample and, with ``resolution`` (rad), the straight segment to the next sample.

    ``stances`` is one stance for all samples or one per sample. A segment is checked only
    between samples of the same stance (a change of stance is a re-grip, not a motion), at
    ``ceil(max |dq| / resolution)`` evenly spaced interior points. Returns the failures,
    empty if the trajectory is collision-free.
    """
    Q = np.atleast_2d(np.asarray(qs, dtype=float))
    if hasattr(stances, "gripper"):
        stances = [stances] * len(Q)
    stances = list(stances)
    if len(stances) != len(Q):
        raise TrussmpError(f"stances: expected 1 or {len(Q)} stances, got {len(stances)}")
    v = verifier if verifier is not None else Verifier(truss, robot, margin, end_zone=end_zone)
    failures: list[Failure] = []
    current = None
    for i, (q, st) in enumerate(zip(Q, stances, strict=True)):
        if current is None or not _same_stance(current, st):
            v.activate(st)
            current = st
        if not v.is_valid(q, st, activate=False):
            hits = tuple(v.collisions(q, st, activate=False))
            failures.append(Failure(i, 0.0, q.copy(), st.gripper, int(st.node), hits))
        if resolution is None or i + 1 == len(Q) or not _same_stance(st, stances[i + 1]):
            continue
        dq = Q[i + 1] - q
        n = int(np.ceil(np.abs(dq).max() / resolution))
        for k in range(1, n):
            qk = q + (k / n) * dq
            if not v.is_valid(qk, st, activate=False):
                failures.append(Failure(i, k / n, qk, st.gripper, int(st.node),
                                        tuple(v.collisions(qk, st, activate=False))))
                break
    return failures


# ---- a written plan, from its files alone ----
def file_stances(doc: dict[str, Any], where: str = "trajectory.json") -> list[FileStance]:
    """One stance per sample of a parsed trajectory file.

    The holding gripper may touch its stance node; the free gripper the nodes the current
    swing leaves and reaches (the swing whose ``t_start`` was passed last).
    """
    try:
        swings = sorted(((float(sw["t_start"]), {int(sw["to_node"])} | (
            {int(sw["from_node"])} if sw.get("from_node") is not None else set())) for sw in doc.get("swings", [])),
            key=lambda x: x[0])
        out: list[FileStance] = []
        cache: dict[tuple, FileStance] = {}
        k = 0
        for i, s in enumerate(doc["samples"]):
            t = float(s["t"])
            while k + 1 < len(swings) and t > swings[k + 1][0] + 1e-12:
                k += 1
            nodes = frozenset(swings[k][1]) if swings else frozenset()
            g = s["stance"]
            if g not in ("A", "B"):
                raise TrajectoryFileError(f"{where}: samples[{i}].stance: expected 'A' or 'B'")
            bp = np.asarray(s["base_pose"], dtype=float)
            if bp.shape != (4, 4):
                raise TrajectoryFileError(f"{where}: samples[{i}].base_pose: expected a 4x4 matrix")
            key = (g, int(s["stance_node"]), bp.tobytes(), nodes)
            if key not in cache:
                cache[key] = FileStance(g, int(s["stance_node"]), bp, {"B" if g == "A" else "A": nodes})
            out.append(cache[key])
        return out
    except (KeyError, TypeError, ValueError) as exc:
        raise TrajectoryFileError(f"{where}: malformed samples or swings ({str(exc)[:40]})") from None


def check_files(path: str | os.PathLike, margin: float = 0.0, resolution: float | None = 0.01) -> list[Failure]:
    """Collisions of a written plan, read from ``trajectory.json`` (or its folder) alone.

    Reads the trajectory, the truss file and the URDF it names (``truss``, ``robot_urdf``,
    relative to the trajectory file), and checks every sample and the segments between
    samples at ``margin`` (default 0: true contact). Samples inside a ``payloads`` interval
    (a held member, :func:`payload_runs`) are checked with the URDF that record names.
    Returns the failures, empty if none.
    """
    p = Path(path)
    if p.is_dir():
        p = p / "trajectory.json"
    where = str(p)[-60:]
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise TrajectoryFileError(f"{where}: cannot read ({str(exc)[:40]})") from None
    if not isinstance(doc, dict):
        raise TrajectoryFileError(f"{where}: expected a JSON object at top level")
    files = {}
    for key in ("truss", "robot_urdf"):
        v = doc.get(key)
        if not isinstance(v, str) or not v:
            raise TrajectoryFileError(f"{where}: {key}: expected a file path")
        f = Path(v) if Path(v).is_absolute() else p.parent / v
        if not f.is_file():
            raise TrajectoryFileError(f"{where}: {key}: no such file {str(f)[-60:]!r}")
        files[key] = f
    truss = load_truss(files["truss"])
    names = doc.get("joint_names")
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise TrajectoryFileError(f"{where}: joint_names: expected a list of names")
    try:
        Q = np.array([s["q"] for s in doc["samples"]], dtype=float).reshape(-1, len(names))
    except (KeyError, TypeError, ValueError):
        raise TrajectoryFileError(f"{where}: samples: each needs a q of {len(names)} numbers") from None
    stances = file_stances(doc, where)
    runs = payload_runs(doc, p.parent, len(Q), where)
    if len(runs) == 1 and runs[0][2] is None:
        v = Verifier(truss, files["robot_urdf"], margin, joint_names=names)
        return verify_configurations(truss, None, Q, stances, resolution=resolution, verifier=v)
    out: list[Failure] = []
    for i0, i1, urdf in runs:  # samples i0..i1-1 with this URDF, and the segment on to sample i1
        j1 = min(i1 + 1, len(Q))
        v = Verifier(truss, files["robot_urdf"] if urdf is None else urdf, margin, joint_names=names)
        found = verify_configurations(truss, None, Q[i0:j1], stances[i0:j1], resolution=resolution, verifier=v)
        out += [dataclasses.replace(f, index=f.index + i0) for f in found if f.index + i0 < i1 or j1 == i1]
    return out


def payload_runs(doc: dict[str, Any], folder: Path, n: int, where: str = "trajectory.json"
                 ) -> list[tuple[int, int, Path | None]]:
    """Runs of samples (start, end exclusive, URDF or None for ``robot_urdf``) by what the robot holds.

    ``payloads`` (optional) lists ``{"member": name, "gripper": "A"|"B", "t_start": s, "t_end": s,
    "robot_urdf": file}``: from ``t_start`` to ``t_end`` (both inclusive) the robot holds that
    member, and ``robot_urdf`` names the robot's URDF with the member as one more fixed link
    (what any URDF tool reads). Intervals must not overlap.
    """
    recs = doc.get("payloads", [])
    if not isinstance(recs, list):
        raise TrajectoryFileError(f"{where}: payloads: expected a list")
    spans: list[tuple[float, float, Path]] = []
    for k, r in enumerate(recs):
        try:
            t0, t1, name = float(r["t_start"]), float(r["t_end"]), r["robot_urdf"]
        except (KeyError, TypeError, ValueError):
            raise TrajectoryFileError(f"{where}: payloads[{k}]: needs t_start, t_end and robot_urdf") from None
        if not isinstance(name, str) or not name or not t1 >= t0:
            raise TrajectoryFileError(f"{where}: payloads[{k}]: bad robot_urdf or t_end < t_start")
        f = Path(name) if Path(name).is_absolute() else folder / name
        if not f.is_file():
            raise TrajectoryFileError(f"{where}: payloads[{k}].robot_urdf: no such file {str(f)[-60:]!r}")
        spans.append((t0, t1, f))
    spans.sort(key=lambda x: x[0])
    for a, b in zip(spans[:-1], spans[1:], strict=False):
        if b[0] <= a[1]:
            raise TrajectoryFileError(f"{where}: payloads: intervals overlap at t = {b[0]:.3f} s")
    times = [float(s["t"]) for s in doc["samples"]]
    which: list[Path | None] = []
    for t in times[:n]:
        which.append(next((f for t0, t1, f in spans if t0 - 1e-9 <= t <= t1 + 1e-9), None))
    runs: list[tuple[int, int, Path | None]] = []
    start = 0
    for i in range(1, len(which) + 1):
        if i == len(which) or which[i] != which[start]:
            runs.append((start, i, which[start]))
            start = i
    return runs


__all__ = ["Failure", "FileStance", "check_files", "file_stances", "payload_runs", "verify_configurations"]
