"""Robot module files: the chain of cells of a cellular climbing robot.

File format ``trussmp.robot/1`` (YAML or JSON, chosen by the file extension) is
documented in docs/robot-format.md. Inside, lengths are metres and angles radians;
a file declares ``units: m`` or ``units: mm`` for its lengths (speeds and limits are
always in degrees) and is converted at the boundary.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import RobotFileError
from ..safe_input import parse_json, parse_yaml, read_text, short, short_path
from ..truss import models_dir

FORMAT = "trussmp.robot/1"
#: file length units per metre
UNITS: dict[str, float] = {"m": 1.0, "mm": 1000.0}
#: module types and the joint range (deg) of the rotating cells
MODULE_TYPES = ("grab", "rot180", "rot360", "link")
JOINT_RANGE_DEG: dict[str, float] = {"rot180": 180.0, "rot360": 360.0}
#: joint axis names -> unit axis in the cell frame (z runs along the chain from gripper A to B)
AXES: dict[str, tuple[float, float, float]] = {
    "twist": (0.0, 0.0, 1.0),
    "pitch": (0.0, 1.0, 0.0),
    "yaw": (1.0, 0.0, 0.0),
}
DEFAULT_MAX_TORQUE_NM = 50.0
#: short names for shipped robots, usable wherever a robot file is expected
SHIPPED = {"default": "cellular_biped.yaml", "cellular_biped": "cellular_biped.yaml"}

_COMMON = {"type", "name", "length", "radius", "mass"}
_ALLOWED = {
    "grab": _COMMON | {"max_ball_radius", "max_member_length"},
    "link": _COMMON,
    "rot180": _COMMON | {"axis", "max_speed_deg_s", "max_accel_deg_s2", "max_torque_nm", "limits_deg"},
    "rot360": _COMMON | {"axis", "max_speed_deg_s", "max_accel_deg_s2", "max_torque_nm", "limits_deg"},
}
_REQUIRED = {
    "grab": ("name", "length", "radius", "mass", "max_ball_radius"),
    "link": ("name", "length", "radius", "mass"),
    "rot180": ("name", "length", "radius", "mass", "axis", "max_speed_deg_s", "max_accel_deg_s2"),
    "rot360": ("name", "length", "radius", "mass", "axis", "max_speed_deg_s", "max_accel_deg_s2"),
}
_TOP = {"format", "name", "units", "notes", "modules"}
_NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}")
#: a robot's name is also a file name (its URDF) and an XML attribute
_ROBOT_NAME_RE = re.compile(r"[^\x00-\x1f\x7f/\\.][^\x00-\x1f\x7f/\\]{0,63}")
#: largest robot module file read (bytes)
MAX_FILE_BYTES = 4 * 1024 * 1024
#: most cells in one chain
MAX_MODULES = 256
#: accepted ranges: lengths (m), masses (kg), speeds (deg/s), accelerations (deg/s^2), torques (N m)
LENGTH_RANGE = (1e-6, 100.0)
MASS_RANGE = (1e-6, 1e6)
SPEED_RANGE = (1e-6, 1e6)
ACCEL_RANGE = (1e-6, 1e9)
TORQUE_RANGE = (1e-6, 1e9)
_RESERVED = {"dock_a", "dock_b"}


@dataclass(frozen=True)
class ModuleSpec:
    """One cell of the chain, in SI units (m, kg, rad, rad/s, rad/s^2, N m).

    ``axis``/``lower``/``upper``/``max_speed``/``max_accel``/``max_torque`` are set for
    rotating cells only; ``max_ball_radius`` for grabbing cells only.
    """

    type: str
    name: str
    length: float
    radius: float
    mass: float
    axis: str | None = None
    lower: float | None = None
    upper: float | None = None
    max_speed: float | None = None
    max_accel: float | None = None
    max_torque: float | None = None
    max_ball_radius: float | None = None
    #: grab cells: longest truss member the jaws hold (None: trussmp.assembly's default)
    max_member_length: float | None = None

    @property
    def is_joint(self) -> bool:
        """True for rotating cells."""
        return self.type in JOINT_RANGE_DEG


@dataclass(frozen=True)
class RobotSpec:
    """A validated robot: its cells ordered from gripper A to gripper B."""

    name: str
    modules: tuple[ModuleSpec, ...]
    notes: str = ""
    units: str = "m"
    source: Path | None = field(default=None, compare=False)

    @property
    def joints(self) -> tuple[ModuleSpec, ...]:
        """Rotating cells, in q order (gripper A -> gripper B)."""
        return tuple(m for m in self.modules if m.is_joint)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(m.name for m in self.joints)

    @property
    def gripper_a(self) -> ModuleSpec:
        return self.modules[0]

    @property
    def gripper_b(self) -> ModuleSpec:
        return self.modules[-1]

    @property
    def total_length(self) -> float:
        """Dock-to-dock length of the straight chain (m)."""
        return float(sum(m.length for m in self.modules))


def _fail(where: str, msg: str) -> RobotFileError:
    return RobotFileError(f"{where}: {msg}")


def _number(value: Any, where: str, *, positive: bool = True, bounds: tuple[float, float] | None = None,
            per: float = 1.0) -> float:
    """A finite number; with ``bounds``, ``value / per`` must lie in them (SI units)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _fail(where, f"must be a number, got {short(value)}")
    if (isinstance(value, int) and abs(value) > 1e300) or not math.isfinite(value):
        raise _fail(where, f"must be finite, got {short(value)}")
    v = float(value)
    if positive and v <= 0:
        raise _fail(where, f"must be positive, got {short(value)}")
    if bounds is not None and not bounds[0] <= v / per <= bounds[1]:
        raise _fail(where, f"must lie in [{bounds[0] * per:g}, {bounds[1] * per:g}], got {short(value)}")
    return v


def _key(key: Any) -> str:
    return key if isinstance(key, str) and len(key) <= 40 else short(key)


def _module_from_dict(d: Any, where: str, per_m: float) -> ModuleSpec:
    if not isinstance(d, dict):
        raise _fail(where, f"must be a mapping, got {type(d).__name__}")
    if "type" not in d:
        raise _fail(f"{where}.type", "missing field")
    kind = d["type"]
    if not isinstance(kind, str) or kind not in MODULE_TYPES:
        raise _fail(f"{where}.type",
                    f"unknown module type {short(kind)} (expected one of {', '.join(MODULE_TYPES)})")
    for key in d:
        if key not in _ALLOWED[kind]:
            allowed = ", ".join(sorted(_ALLOWED[kind]))
            raise _fail(f"{where}.{_key(key)}", f"unknown field for a {kind} cell (allowed: {allowed})")
    for key in _REQUIRED[kind]:
        if key not in d:
            raise _fail(f"{where}.{key}", f"missing field (required for a {kind} cell)")
    name = d["name"]
    if not isinstance(name, str) or not _NAME_RE.fullmatch(name):
        raise _fail(f"{where}.name", f"must be an identifier ([A-Za-z_][A-Za-z0-9_]*, at most 64 characters), "
                                     f"got {short(name)}")
    if name in _RESERVED:
        raise _fail(f"{where}.name", f"{name!r} is reserved for the docking frames")
    length = _number(d["length"], f"{where}.length", bounds=LENGTH_RANGE, per=per_m) / per_m
    radius = _number(d["radius"], f"{where}.radius", bounds=LENGTH_RANGE, per=per_m) / per_m
    mass = _number(d["mass"], f"{where}.mass", bounds=MASS_RANGE)
    if kind == "grab":
        ball = _number(d["max_ball_radius"], f"{where}.max_ball_radius", bounds=LENGTH_RANGE, per=per_m) / per_m
        if length < ball + 2.0 * radius - 1e-12:
            raise _fail(
                f"{where}.length",
                f"must be at least max_ball_radius + 2*radius = {(ball + 2 * radius) * per_m:g}, "
                f"got {short(d['length'])}",
            )
        held = None
        if "max_member_length" in d:
            held = _number(d["max_member_length"], f"{where}.max_member_length", bounds=LENGTH_RANGE,
                           per=per_m) / per_m
        return ModuleSpec(kind, name, length, radius, mass, max_ball_radius=ball, max_member_length=held)
    if kind == "link":
        return ModuleSpec(kind, name, length, radius, mass)
    axis = d["axis"]
    if not isinstance(axis, str) or axis not in AXES:
        raise _fail(f"{where}.axis", f"must be one of {', '.join(AXES)}, got {short(axis)}")
    speed = math.radians(_number(d["max_speed_deg_s"], f"{where}.max_speed_deg_s", bounds=SPEED_RANGE))
    accel = math.radians(_number(d["max_accel_deg_s2"], f"{where}.max_accel_deg_s2", bounds=ACCEL_RANGE))
    torque = _number(d.get("max_torque_nm", DEFAULT_MAX_TORQUE_NM), f"{where}.max_torque_nm", bounds=TORQUE_RANGE)
    half = JOINT_RANGE_DEG[kind] / 2.0
    lo, hi = -half, half
    if "limits_deg" in d:
        lim = d["limits_deg"]
        if not isinstance(lim, (list, tuple)) or len(lim) != 2:
            raise _fail(f"{where}.limits_deg", f"must be [lower, upper], got {short(lim)}")
        lo = _number(lim[0], f"{where}.limits_deg[0]", positive=False)
        hi = _number(lim[1], f"{where}.limits_deg[1]", positive=False)
        if not -half <= lo < hi <= half:
            raise _fail(
                f"{where}.limits_deg",
                f"must satisfy -{half:g} <= lower < upper <= {half:g} for a {kind} cell, got {short(lim)}",
            )
    return ModuleSpec(
        kind,
        name,
        length,
        radius,
        mass,
        axis=axis,
        lower=math.radians(lo),
        upper=math.radians(hi),
        max_speed=speed,
        max_accel=accel,
        max_torque=torque,
    )


def robot_spec_from_dict(d: Any, source: str | Path | None = None) -> RobotSpec:
    """Validate a parsed module file; errors name ``source`` and the field."""
    where = short_path(source) if source is not None else "<robot>"
    if not isinstance(d, dict):
        raise _fail(where, f"top level must be a mapping, got {type(d).__name__}")
    for key in d:
        if key not in _TOP:
            raise _fail(f"{where}: {_key(key)}", f"unknown top-level field (allowed: {', '.join(sorted(_TOP))})")
    for key in ("format", "name", "modules"):
        if key not in d:
            raise _fail(f"{where}: {key}", "missing field")
    if d["format"] != FORMAT:
        raise _fail(f"{where}: format", f"must be {FORMAT!r}, got {short(d['format'])}")
    name = d["name"]
    if not isinstance(name, str) or not _ROBOT_NAME_RE.fullmatch(name) or not name.isprintable():
        raise _fail(f"{where}: name", "must be 1 to 64 printable characters without '/' or '\\', "
                                      f"not starting with '.', got {short(name)}")
    units = d.get("units", "m")
    if not isinstance(units, str) or units not in UNITS:
        raise _fail(f"{where}: units", f"must be one of {', '.join(UNITS)}, got {short(units)}")
    notes = d.get("notes", "")
    if not isinstance(notes, str):
        raise _fail(f"{where}: notes", f"must be a string, got {type(notes).__name__}")
    mods = d["modules"]
    if not isinstance(mods, list) or not mods:
        raise _fail(f"{where}: modules", "must be a non-empty list")
    if len(mods) > MAX_MODULES:
        raise _fail(f"{where}: modules", f"at most {MAX_MODULES} cells, got {len(mods)}")
    cells = tuple(_module_from_dict(m, f"{where}: modules[{i}]", UNITS[units]) for i, m in enumerate(mods))
    if cells[0].type != "grab":
        raise _fail(
            f"{where}: modules[0].type", f"the chain must start with a grabbing cell (grab), got {cells[0].type!r}"
        )
    if cells[-1].type != "grab" or len(cells) < 2:
        raise _fail(
            f"{where}: modules[{len(cells) - 1}].type",
            f"the chain must end with a grabbing cell (grab), got {cells[-1].type!r}"
            + (" (a single cell cannot be both grippers)" if len(cells) < 2 else ""),
        )
    for i, c in enumerate(cells[1:-1], start=1):
        if c.type == "grab":
            raise _fail(f"{where}: modules[{i}].type", "grabbing cells are allowed only at the two ends")
    seen: dict[str, int] = {}
    for i, c in enumerate(cells):
        if c.name in seen:
            raise _fail(f"{where}: modules[{i}].name", f"duplicate name {c.name!r} (also modules[{seen[c.name]}])")
        seen[c.name] = i
    if not any(c.is_joint for c in cells):
        raise _fail(f"{where}: modules", "the chain has no rotating cell (rot180 or rot360)")
    src = Path(source) if source is not None else None
    return RobotSpec(name=name, modules=cells, notes=notes.strip(), units=units, source=src)


def resolve_robot_path(name_or_path: str | os.PathLike) -> Path:
    """``"default"`` (and other shipped names) -> the shipped file; else the path itself."""
    s = str(name_or_path)
    if s in SHIPPED:
        return models_dir() / SHIPPED[s]
    return Path(name_or_path)


def load_robot_spec(path: str | os.PathLike = "default") -> RobotSpec:
    """Read and validate a module file (``.yaml``/``.yml`` or ``.json``); ``"default"`` is the shipped biped."""
    p = resolve_robot_path(path)
    ext = p.suffix.lower()
    if ext not in (".yaml", ".yml", ".json"):
        raise RobotFileError(f"{short_path(p)}: unknown file extension {short(p.suffix)} "
                             "(expected .yaml, .yml or .json)")
    text = read_text(p, RobotFileError, "robot", MAX_FILE_BYTES)
    parse = parse_json if ext == ".json" else parse_yaml  # YAML: safe loader, no aliases, bounded depth
    return robot_spec_from_dict(parse(text, short_path(p), RobotFileError), p)


def reversed_spec(spec: RobotSpec) -> RobotSpec:
    """The same robot described from gripper B to gripper A.

    Cell frames flip by a half turn about their x axis, so ``twist`` and ``pitch`` joints
    keep their sign and ``yaw`` joints change sign (limits mirrored accordingly).
    """
    out = []
    for m in reversed(spec.modules):
        if m.is_joint and m.axis == "yaw":
            assert m.lower is not None and m.upper is not None
            m = ModuleSpec(**{**m.__dict__, "lower": -m.upper, "upper": -m.lower})
        out.append(m)
    return RobotSpec(name=f"{spec.name}_reversed", modules=tuple(out), notes=spec.notes, units=spec.units)
