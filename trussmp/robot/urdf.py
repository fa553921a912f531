"""URDF export of a robot spec (deterministic: the same spec gives the same bytes).

Every cell becomes one URDF link named after the cell, with its frame at the cell's
centre and z running along the chain from gripper A to gripper B. A rotating cell's
revolute joint sits at the cell's centre and turns the cell and everything after it
(towards gripper B). Cells are joined end to end; interstitial and grabbing cells use
fixed joints. The docking frames ``dock_a`` (the root link) and ``dock_b`` are massless
links: ``dock_a`` at gripper A's tip with z into the robot, ``dock_b`` at gripper B's
tip with z into the robot (a half turn about x from gripper B's cell frame).

Geometry: every cell's body is one primitive (:func:`cell_primitive`), the single source
of the shapes the planner checks (``Robot.collision_shapes``), the independent verifier
reads back from this URDF, and the viewer draws. A link or a twisting cell is a capsule
along the chain of overall length ``length``, a pitch/yaw cell a hinge barrel along its
joint axis (radius ``length/2``, overall length ``2*radius``), and a grabbing cell's
body a capsule from the surface of the largest ball it grips (``max_ball_radius`` from
the tip) to its end. A body shorter than its diameter is a flat cylinder, one exactly
as long as its diameter a sphere. urdfdom has no capsule, so a capsule is written as what
it is exactly: a ``<cylinder>`` over its segment plus a ``<sphere>`` at each end (three
``<collision>`` and three ``<visual>`` elements of one link), which Pinocchio, MoveIt and
any URDF reader understand without substitution.
Regenerate a shipped file with ``regenerate_urdf("models/cellular_biped.yaml")``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from ..files import atomic_write_text
from ..geometry import rpy_matrix
from .modules import AXES, ModuleSpec, RobotSpec, load_robot_spec


def _placement(xyz: tuple[float, float, float], rpy: tuple[float, float, float]) -> np.ndarray:
    """4x4 pose from a URDF origin (xyz, roll-pitch-yaw)."""
    T = np.eye(4)
    T[:3, :3] = rpy_matrix(np.array(rpy))
    T[:3, 3] = xyz
    return T


@dataclass(frozen=True)
class CellGeometry:
    """A cell's cylinder in its link frame: along local z of (xyz, rpy)."""

    radius: float
    height: float
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]

    def offset(self) -> np.ndarray:
        """4x4 placement of the cylinder in the link frame."""
        return _placement(self.xyz, self.rpy)


def cell_geometry(m: ModuleSpec, index: int, n: int) -> CellGeometry:
    """Envelope of cell ``m`` at chain position ``index`` of ``n`` cells: radius, overall length, pose."""
    if m.type == "grab":
        assert m.max_ball_radius is not None
        h = _clean(m.length - m.max_ball_radius)
        zc = _clean(m.max_ball_radius / 2.0 if index == 0 else -m.max_ball_radius / 2.0)
        return CellGeometry(m.radius, h, (0.0, 0.0, zc), (0.0, 0.0, 0.0))
    if m.is_joint and m.axis == "pitch":
        return CellGeometry(m.length / 2.0, 2.0 * m.radius, (0.0, 0.0, 0.0), (math.pi / 2.0, 0.0, 0.0))
    if m.is_joint and m.axis == "yaw":
        return CellGeometry(m.length / 2.0, 2.0 * m.radius, (0.0, 0.0, 0.0), (0.0, math.pi / 2.0, 0.0))
    return CellGeometry(m.radius, m.length, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


@dataclass(frozen=True)
class Primitive:
    """A cell's collision body in its link frame, placed like :class:`CellGeometry`.

    kind ``"capsule"`` (dims = radius, segment length), ``"cylinder"`` (radius, length)
    or ``"sphere"`` (radius,); capsules and cylinders run along local z of the placement.
    """

    kind: str
    dims: tuple[float, ...]
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]

    def offset(self) -> np.ndarray:
        """4x4 placement of the body in the link frame."""
        return _placement(self.xyz, self.rpy)

    def urdf_elements(self) -> list[tuple[tuple[float, ...], tuple[float, ...], str]]:
        """(xyz, rpy, URDF geometry) of the elements that make the body up, in the link frame.

        A capsule is the cylinder over its segment plus a sphere at each end of the segment.
        """
        if self.kind == "sphere":
            return [(self.xyz, self.rpy, f'<sphere radius="{_f(self.dims[0])}"/>')]
        r, h = self.dims
        out: list[tuple[tuple[float, ...], tuple[float, ...], str]] = [
            (self.xyz, self.rpy, f'<cylinder radius="{_f(r)}" length="{_f(h)}"/>')]
        if self.kind == "capsule":
            z = self.offset()[:3, 2]
            for s in (-1.0, 1.0):
                c = tuple(_clean(self.xyz[k] + s * z[k] * h / 2.0) for k in range(3))
                out.append((c, (0.0, 0.0, 0.0), f'<sphere radius="{_f(r)}"/>'))
        return out


def _clean(x: float) -> float:
    """A derived length rounded to 1e-12 m: no floating-point dust in the files, and the
    planner and the URDF hold the very same numbers."""
    x = round(float(x), 12)
    return 0.0 if x == 0.0 else x


def cell_primitive(m: ModuleSpec, index: int, n: int) -> Primitive:
    """The collision body of cell ``m`` (see the module docstring): capsule, flat cylinder or sphere."""
    g = cell_geometry(m, index, n)
    seg = _clean(g.height - 2.0 * g.radius)
    if seg > 0.0:
        return Primitive("capsule", (g.radius, seg), g.xyz, g.rpy)
    if seg == 0.0:
        return Primitive("sphere", (g.radius,), g.xyz, g.rpy)
    return Primitive("cylinder", (g.radius, g.height), g.xyz, g.rpy)


def _f(x: float) -> str:
    x = float(x)
    if x == 0.0:
        return "0"
    if x == int(x) and abs(x) < 1e15:
        return str(int(x))
    return repr(x)


def _v(v) -> str:
    return " ".join(_f(x) for x in v)


def _inertia(mass: float, g: CellGeometry) -> str:
    r, h = g.radius, g.height
    ixx = mass * (3.0 * r * r + h * h) / 12.0
    izz = mass * r * r / 2.0
    return (
        f'      <origin xyz="{_v(g.xyz)}" rpy="{_v(g.rpy)}"/>\n'
        f'      <mass value="{_f(mass)}"/>\n'
        f'      <inertia ixx="{_f(ixx)}" ixy="0" ixz="0" iyy="{_f(ixx)}" iyz="0" izz="{_f(izz)}"/>\n'
    )


def spec_to_urdf(spec: RobotSpec) -> str:
    """Standard URDF text for ``spec`` (see the module docstring for the frames)."""
    n = len(spec.modules)
    src = spec.source.name if spec.source is not None else spec.name
    out = [
        '<?xml version="1.0"?>\n',
        f"<!-- Generated by trussmp.robot.urdf from {src}; do not edit by hand. -->\n",
        f"<robot name={quoteattr(spec.name)}>\n",
        '  <link name="dock_a"/>\n',
    ]
    parent, parent_half = "dock_a", 0.0
    for i, m in enumerate(spec.modules):
        g = cell_geometry(m, i, n)
        elems = []
        for xyz, rpy, body in cell_primitive(m, i, n).urdf_elements():
            elems.append(f'      <origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>\n      <geometry>{body}</geometry>\n')
        out.append(
            f'  <link name="{m.name}">\n'
            f"    <inertial>\n{_inertia(m.mass, g)}    </inertial>\n"
            + "".join(f"    <visual>\n{e}    </visual>\n" for e in elems)
            + "".join(f"    <collision>\n{e}    </collision>\n" for e in elems)
            + "  </link>\n"
        )
        z = parent_half + m.length / 2.0
        if m.is_joint:
            assert m.axis is not None and m.lower is not None and m.upper is not None
            out.append(
                f'  <joint name="{m.name}" type="revolute">\n'
                f'    <parent link="{parent}"/>\n    <child link="{m.name}"/>\n'
                f'    <origin xyz="0 0 {_f(z)}" rpy="0 0 0"/>\n'
                f'    <axis xyz="{_v(AXES[m.axis])}"/>\n'
                f'    <limit lower="{_f(m.lower)}" upper="{_f(m.upper)}" effort="{_f(m.max_torque or 0.0)}"'
                f' velocity="{_f(m.max_speed or 0.0)}"/>\n'
                "  </joint>\n"
            )
        else:
            out.append(
                f'  <joint name="{parent}_to_{m.name}" type="fixed">\n'
                f'    <parent link="{parent}"/>\n    <child link="{m.name}"/>\n'
                f'    <origin xyz="0 0 {_f(z)}" rpy="0 0 0"/>\n'
                "  </joint>\n"
            )
        parent, parent_half = m.name, m.length / 2.0
    out.append(
        '  <link name="dock_b"/>\n'
        f'  <joint name="{parent}_to_dock_b" type="fixed">\n'
        f'    <parent link="{parent}"/>\n    <child link="dock_b"/>\n'
        f'    <origin xyz="0 0 {_f(parent_half)}" rpy="{_f(math.pi)} 0 0"/>\n'
        "  </joint>\n"
        "</robot>\n"
    )
    return "".join(out)


def write_urdf(spec_or_text: RobotSpec | str, path: str | os.PathLike) -> Path:
    """Write a URDF (from a spec or URDF text) atomically: temporary file + ``os.replace``."""
    text = spec_to_urdf(spec_or_text) if isinstance(spec_or_text, RobotSpec) else spec_or_text
    return atomic_write_text(path, text)


def regenerate_urdf(spec_path: str | os.PathLike = "default", out: str | os.PathLike | None = None) -> Path:
    """Regenerate the URDF of a module file (default: next to it, same stem, ``.urdf``)."""
    spec = load_robot_spec(spec_path)
    assert spec.source is not None
    return write_urdf(spec, Path(out) if out is not None else spec.source.with_suffix(".urdf"))
