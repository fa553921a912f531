"""Mission files (format ``trussmp.mission/1``, JSON or YAML): robots, starts, goals, moving obstacles.

A mission names a truss (``paper`` or a path relative to the mission file), a seed, a
list of robots (name, robot module file or ``default``, start node, the gripper that
holds it, goal node) and optional obstacles: static ones (the truss format's box,
sphere, cylinder, mesh) and moving ones, which carry timed keyframes (linear between
them) or name another robot's trajectory file. See docs/mission-format.md.
Every problem raises :class:`MissionFileError` with one line naming the file and field.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import TrussmpError

FORMAT = "trussmp.mission/1"
UNITS = {"m": 1.0, "mm": 1000.0}
_TOP_KEYS = {"format", "truss", "seed", "robots", "obstacles", "units", "reach", "margin", "options", "name"}
_ROBOT_KEYS = {"name", "robot", "start", "holding", "goal", "tasks"}  # tasks: trussmp.assembly.tasks
_SHAPES = {"box": {"size"}, "sphere": {"radius"}, "cylinder": {"radius", "length"}}
_OPTION_KEYS = {"method", "budget", "horizon_s", "swing_checks", "max_rounds", "suboptimality", "restarts",
                "handover_samples", "rack_offset"}


class MissionFileError(TrussmpError):
    """A mission file (or mission data) is malformed; the message names file and field."""


def _short(value: Any) -> str:
    s = repr(value)
    return s if len(s) <= 40 else s[:37] + "..."


@dataclass(frozen=True)
class RobotTask:
    """One robot of a mission: ``robot`` is ``"default"`` or a module file path (resolved)."""

    name: str
    robot: str
    start: int
    goal: int
    holding: str = "A"
    n_tasks: int = 0  # length of the robot's validated ``tasks:`` list (executed by trussmp.assembly.execute)
    tasks: tuple[Any, ...] = ()  # the parsed list (trussmp.assembly.tasks.Task)


@dataclass(frozen=True)
class Keyframe:
    t: float
    center: tuple[float, float, float]
    rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class MovingObstacle:
    """A rigid shape that follows ``keyframes`` (linear in position and roll-pitch-yaw between them),
    or another robot's trajectory file (``trajectory``, shifted by ``t_offset`` seconds).

    Before the first keyframe it rests at the first pose, after the last at the last pose.
    ``shape`` is ``box`` (``size``), ``sphere`` (``radius``) or ``cylinder`` (``radius``, ``length``, axis
    along local z); dimensions in metres.
    """

    name: str
    shape: str = ""
    dims: tuple[float, ...] = ()
    keyframes: tuple[Keyframe, ...] = ()
    trajectory: Path | None = None
    t_offset: float = 0.0

    def pose_at(self, t: float) -> np.ndarray:
        """4x4 world pose of the shape at time ``t`` (keyframe obstacles)."""
        from ..geometry import rpy_matrix

        ks = self.keyframes
        times = [k.t for k in ks]
        if t <= times[0]:
            c, r = np.asarray(ks[0].center), np.asarray(ks[0].rpy_deg)
        elif t >= times[-1]:
            c, r = np.asarray(ks[-1].center), np.asarray(ks[-1].rpy_deg)
        else:
            i = int(np.searchsorted(times, t, side="right") - 1)
            a, b = ks[i], ks[i + 1]
            f = (t - a.t) / (b.t - a.t)
            c = (1 - f) * np.asarray(a.center) + f * np.asarray(b.center)
            r = (1 - f) * np.asarray(a.rpy_deg) + f * np.asarray(b.rpy_deg)
        T = np.eye(4)
        T[:3, :3] = rpy_matrix(np.radians(r))
        T[:3, 3] = c
        return T

    @property
    def span(self) -> tuple[float, float]:
        """Times between which the obstacle moves."""
        return (self.keyframes[0].t, self.keyframes[-1].t) if self.keyframes else (0.0, 0.0)


@dataclass(frozen=True)
class Mission:
    """A parsed mission; paths are resolved against the mission file's folder."""

    truss: str
    robots: tuple[RobotTask, ...]
    seed: int = 1
    static_obstacles: tuple[Any, ...] = ()
    moving_obstacles: tuple[MovingObstacle, ...] = ()
    reach: tuple[float, float] = (0.0, 1.41)
    margin: float = 0.005
    options: dict[str, Any] = field(default_factory=dict)
    source: Path | None = None
    name: str = "mission"


def _num(value: Any, where: str, *, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise MissionFileError(f"{where}: expected a finite number, got {_short(value)}")
    if positive and value <= 0:
        raise MissionFileError(f"{where}: expected a positive number, got {_short(value)}")
    if nonneg and value < 0:
        raise MissionFileError(f"{where}: expected a number >= 0, got {_short(value)}")
    return float(value)


def _int(value: Any, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise MissionFileError(f"{where}: expected an integer, got {_short(value)}")
    return int(value)


def _vec3(value: Any, where: str, per_m: float = 1.0) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise MissionFileError(f"{where}: expected a list of 3 numbers, got {_short(value)}")
    x, y, z = (_num(v, f"{where}[{i}]") / per_m for i, v in enumerate(value))
    return (x, y, z)


def _no_unknown(d: dict, allowed: set[str], where: str) -> None:
    extra = sorted(str(k) for k in set(d) - allowed)
    if extra:
        raise MissionFileError(f"{where}: unknown field {extra[0][:30]!r} (known: {', '.join(sorted(allowed))})")


def _resolve(value: Any, base: Path, where: str) -> Path:
    if not isinstance(value, str) or not value:
        raise MissionFileError(f"{where}: expected a file path, got {_short(value)}")
    p = Path(value)
    if not p.is_absolute():
        p = base / p
    if not p.is_file():
        raise MissionFileError(f"{where}: no such file {str(p)[:60]!r}")
    return p


def _robot(d: Any, where: str, base: Path) -> RobotTask:
    if not isinstance(d, dict):
        raise MissionFileError(f"{where}: expected an object, got {type(d).__name__}")
    _no_unknown(d, _ROBOT_KEYS, where)
    for key in ("name", "start") + (() if "tasks" in d else ("goal",)):
        if key not in d:
            raise MissionFileError(f"{where}.{key}: missing field")
    name = d["name"]
    if not isinstance(name, str) or not name or len(name) > 64 or any(c in name for c in "/\\\0") \
            or name in (".", ".."):
        raise MissionFileError(f"{where}.name: expected a short name usable as a folder, got {_short(name)}")
    robot = d.get("robot", "default")
    if robot != "default":
        robot = str(_resolve(robot, base, f"{where}.robot"))
    holding = d.get("holding", "A")
    if holding not in ("A", "B"):
        raise MissionFileError(f"{where}.holding: expected 'A' or 'B', got {_short(holding)}")
    n_tasks = 0
    parsed: tuple[Any, ...] = ()
    if "tasks" in d:  # ordered task lists (pick, handover, install, ...): validated by the assembly layer
        from ..assembly.tasks import parse_tasks

        try:
            parsed = parse_tasks(d["tasks"], f"{where}.tasks")
        except TrussmpError as exc:
            raise MissionFileError(str(exc)) from None
        n_tasks = len(parsed)
    start = _int(d["start"], f"{where}.start")
    # with a task list the robot ends where its tasks leave it: goal, if given, must say the same
    goal = _int(d["goal"], f"{where}.goal") if "goal" in d else start
    return RobotTask(name, robot, start, goal, holding, n_tasks, parsed)


def _moving(d: dict, where: str, base: Path, per_m: float) -> MovingObstacle:
    name = d.get("name")
    if not isinstance(name, str) or not name:
        raise MissionFileError(f"{where}.name: expected a non-empty string, got {_short(name)}")
    if "trajectory" in d:
        _no_unknown(d, {"name", "trajectory", "t_offset"}, where)
        path = _resolve(d["trajectory"], base, f"{where}.trajectory")
        return MovingObstacle(name, trajectory=path, t_offset=_num(d.get("t_offset", 0.0), f"{where}.t_offset"))
    kind = d.get("type")
    if kind not in _SHAPES:
        raise MissionFileError(f"{where}.type: a moving obstacle is a box, sphere or cylinder, got {_short(kind)}")
    _no_unknown(d, {"name", "type", "keyframes"} | _SHAPES[kind], where)
    for key in _SHAPES[kind]:
        if key not in d:
            raise MissionFileError(f"{where}.{key}: missing field for a {kind}")
    dims: tuple[float, ...]
    if kind == "box":
        dims = _vec3(d["size"], f"{where}.size", per_m)
        if min(dims) <= 0:
            raise MissionFileError(f"{where}.size: every side must be positive")
    elif kind == "sphere":
        dims = (_num(d["radius"], f"{where}.radius", positive=True) / per_m,)
    else:
        dims = (_num(d["radius"], f"{where}.radius", positive=True) / per_m,
                _num(d["length"], f"{where}.length", positive=True) / per_m)
    kfs = d["keyframes"]
    if not isinstance(kfs, list) or not kfs:
        raise MissionFileError(f"{where}.keyframes: expected a non-empty list of {{t, center}}")
    out: list[Any] = []
    for i, k in enumerate(kfs):
        w = f"{where}.keyframes[{i}]"
        if not isinstance(k, dict):
            raise MissionFileError(f"{w}: expected an object {{t, center, rpy_deg}}")
        _no_unknown(k, {"t", "center", "rpy_deg"}, w)
        if "t" not in k or "center" not in k:
            raise MissionFileError(f"{w}: needs t (s) and center")
        t = _num(k["t"], f"{w}.t", nonneg=True)
        if out and t <= out[-1].t:
            raise MissionFileError(f"{w}.t: keyframe times must increase")
        out.append(Keyframe(t, _vec3(k["center"], f"{w}.center", per_m),
                            _vec3(k.get("rpy_deg", [0, 0, 0]), f"{w}.rpy_deg")))
    return MovingObstacle(name, kind, dims, tuple(out))


def mission_from_dict(d: Any, where: str = "<mission>", base_dir: Path | None = None) -> Mission:
    """Validate parsed mission data; ``base_dir`` resolves relative paths."""
    from ..obstacles import obstacle_from_json

    base = Path(base_dir) if base_dir is not None else Path.cwd()
    if not isinstance(d, dict):
        raise MissionFileError(f"{where}: expected an object at top level")
    _no_unknown(d, _TOP_KEYS, where)
    if d.get("format") != FORMAT:
        raise MissionFileError(f"{where}: format: expected {FORMAT!r}, got {_short(d.get('format'))}")
    if "truss" not in d:
        raise MissionFileError(f"{where}: truss: missing field")
    truss = d["truss"]
    if truss != "paper":
        truss = str(_resolve(truss, base, f"{where}: truss"))
    seed = _int(d.get("seed", 1), f"{where}: seed")
    if seed < 0:
        raise MissionFileError(f"{where}: seed: expected a non-negative integer")
    units = d.get("units", "m")
    if units not in UNITS:
        raise MissionFileError(f"{where}: units: expected 'm' or 'mm', got {_short(units)}")
    per_m = UNITS[units]
    robots = d.get("robots")
    if not isinstance(robots, list) or not robots:
        raise MissionFileError(f"{where}: robots: expected a non-empty list")
    tasks = tuple(_robot(r, f"{where}: robots[{i}]", base) for i, r in enumerate(robots))
    seen: dict[str, str] = {}
    for i, r in enumerate(tasks):
        for key, value in (("name", r.name), ("start", r.start), ("goal", r.goal)):
            tag = f"{key}:{value}" if key == "name" else f"node:{value}:{key}"
            if tag in seen:
                raise MissionFileError(f"{where}: robots[{i}].{key}: {_short(value)} is also {seen[tag]}")
            seen[tag] = f"robots[{i}].{key}"
        if r.start == r.goal and not r.n_tasks:
            raise MissionFileError(f"{where}: robots[{i}].goal: equals its start node {r.start}")
    static, moving = [], []
    obstacles = d.get("obstacles", [])
    if not isinstance(obstacles, list):
        raise MissionFileError(f"{where}: obstacles: expected a list")
    names: set[str] = set()
    for i, ob in enumerate(obstacles):
        w = f"{where}: obstacles[{i}]"
        if not isinstance(ob, dict):
            raise MissionFileError(f"{w}: expected an object")
        nm = ob.get("name")
        if nm in names:
            raise MissionFileError(f"{w}.name: duplicate obstacle name {_short(nm)}")
        names.add(str(nm))
        if "keyframes" in ob or "trajectory" in ob:
            moving.append(_moving(ob, w, base, per_m))
        else:
            try:
                static.append(obstacle_from_json(ob, w, per_m, base))
            except TrussmpError as exc:
                raise MissionFileError(str(exc)) from None
    reach = d.get("reach", [0.0, 1.41])
    if not isinstance(reach, list) or len(reach) != 2:
        raise MissionFileError(f"{where}: reach: expected [min, max] in metres")
    rmin, rmax = _num(reach[0], f"{where}: reach[0]", nonneg=True), _num(reach[1], f"{where}: reach[1]", positive=True)
    margin = _num(d.get("margin", 0.005), f"{where}: margin", nonneg=True)
    options = d.get("options", {})
    if not isinstance(options, dict):
        raise MissionFileError(f"{where}: options: expected an object")
    _no_unknown(options, _OPTION_KEYS, f"{where}: options")
    if "method" in options and options["method"] not in ("auto", "ccbs", "prioritised"):
        raise MissionFileError(f"{where}: options.method: expected auto, ccbs or prioritised, "
                               f"got {_short(options['method'])}")
    for key in ("budget", "swing_checks", "max_rounds", "handover_samples"):
        if key in options and (_int(options[key], f"{where}: options.{key}") < 1):
            raise MissionFileError(f"{where}: options.{key}: expected an integer >= 1")
    if "restarts" in options and _int(options["restarts"], f"{where}: options.restarts") < 0:
        raise MissionFileError(f"{where}: options.restarts: expected an integer >= 0")
    if "suboptimality" in options and _num(options["suboptimality"], f"{where}: options.suboptimality") < 1:
        raise MissionFileError(f"{where}: options.suboptimality: expected a number >= 1")
    if options.get("horizon_s") is not None:
        _num(options["horizon_s"], f"{where}: options.horizon_s", positive=True)
    options = dict(options)
    if "rack_offset" in options:  # where a rack holds its member from the depot node's centre, in metres from here
        options["rack_offset"] = _vec3(options["rack_offset"], f"{where}: options.rack_offset", per_m)
    name = d.get("name", Path(where).stem if where != "<mission>" else "mission")
    if not isinstance(name, str):
        raise MissionFileError(f"{where}: name: expected a string")
    return Mission(truss, tasks, seed, tuple(static), tuple(moving), (rmin, rmax), margin, dict(options),
                   None, name)


def load_mission(path: str | os.PathLike) -> Mission:
    """Read a mission file (``.json``, ``.yaml`` or ``.yml``); raises :class:`MissionFileError`."""
    from ..safe_input import parse_json, parse_yaml, read_text

    p = Path(path)
    ext = p.suffix.lower()
    if ext not in (".json", ".yaml", ".yml"):
        raise MissionFileError(f"{p}: unknown file extension {p.suffix[:10]!r} (expected .json, .yaml or .yml)")
    text = read_text(p, MissionFileError, "mission")  # size-capped, one-line errors
    data = parse_yaml(text, str(p), MissionFileError) if ext != ".json" else parse_json(text, str(p),
                                                                                        MissionFileError)
    m = mission_from_dict(data, str(p), p.resolve().parent)
    return Mission(m.truss, m.robots, m.seed, m.static_obstacles, m.moving_obstacles, m.reach, m.margin,
                   m.options, p.resolve(), m.name)
