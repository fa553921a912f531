"""Truss members as payloads: the member, where it is stored, and how a gripper holds it.

Frames (metres, radians):

* **Member frame**: origin at the member's centre, ``x`` from end 0 to end 1 along its
  axis. A member of ``length`` L seats with end 0 on the ball head centred at
  ``(-L/2, 0, 0)`` and end 1 on the one at ``(+L/2, 0, 0)``: ``length`` is the ball
  centre to ball centre distance of the strut position it fills.
* **Connector**: each end carries a socket ``connector_length`` long that seats on a
  ball head of radius ``seat_radius``: seated, its tip lies on the ball's surface. The
  connectors are the only part of a member that may touch a ball head (as a gripper's
  jaws may touch the ball they close on), so the member's collision body is the tube
  between them: a cylinder of ``radius`` over the axial span ``[-L/2 + c, L/2 - c]``,
  ``c = seat_radius + connector_length`` (:meth:`Member.body_half_length`).
* **Grasp**: gripper ``"A"`` or ``"B"`` closes on the tube at ``s`` metres from end 0.
  Its docking frame (see docs/robot-format.md) then has its origin on the member axis at
  that point, ``x`` along the member's ``x`` and ``z`` (the approach, out of the member
  towards the robot) at angle ``roll`` about the member axis from the member's ``z``:
  ``dock_in_member = Trans(s - L/2, 0, 0) @ Rot_x(roll) @ Rot_z(spin)`` (``spin`` turns the
  docking frame about the approach; 0 keeps its x along the member).

A held member is a rigid body attached to the holding gripper's cell
(:mod:`trussmp.assembly.payload`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import TrussmpError
from ..safe_input import short

#: a handover or seat is consistent when two member poses agree within these tolerances
POSE_TOL_M = 1e-3
POSE_TOL_DEG = 1.0
#: longest member a grabbing cell holds when its module file states no ``max_member_length``
DEFAULT_MAX_MEMBER_LENGTH = 1.5


class MemberError(TrussmpError):
    """A member, depot, grasp or handover is malformed or impossible; the message names it."""


def _pos(x: Any, what: str) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise MemberError(f"{what}: expected a number, got {short(x)}") from None
    if not (math.isfinite(v) and v > 0):
        raise MemberError(f"{what}: must be a positive number, got {short(x)}")
    return v


def rot_x(a: float) -> np.ndarray:
    """4x4 rotation about x by ``a`` rad."""
    c, s = math.cos(a), math.sin(a)
    T = np.eye(4)
    T[1:3, 1:3] = [[c, -s], [s, c]]
    return T


def rot_z(a: float) -> np.ndarray:
    """4x4 rotation about z by ``a`` rad."""
    c, s = math.cos(a), math.sin(a)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def translation(x: float, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def same_member_pose(T1: np.ndarray, T2: np.ndarray, tol_m: float = POSE_TOL_M,
                     tol_deg: float = POSE_TOL_DEG) -> bool:
    """One straight member in both poses, up to its symmetry (any turn about its axis, its two
    alike ends swapped): centres within ``tol_m``, axes parallel or antiparallel within ``tol_deg``."""
    c = abs(float(np.asarray(T1)[:3, 0] @ np.asarray(T2)[:3, 0]))
    return bool(np.linalg.norm(np.asarray(T1)[:3, 3] - np.asarray(T2)[:3, 3]) <= tol_m
                and c >= math.cos(math.radians(tol_deg)))


def pose_difference(T1: np.ndarray, T2: np.ndarray) -> tuple[float, float]:
    """(distance in m, angle in deg) between two 4x4 poses."""
    d = float(np.linalg.norm(np.asarray(T1)[:3, 3] - np.asarray(T2)[:3, 3]))
    R = np.asarray(T1)[:3, :3].T @ np.asarray(T2)[:3, :3]
    # atan2(sin, cos) of the rotation angle: accurate near 0, where acos of the trace loses half the digits
    v = (R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1])
    return d, math.degrees(math.atan2(0.5 * math.hypot(*v), 0.5 * (float(np.trace(R)) - 1.0)))


@dataclass(frozen=True)
class Member:
    """A truss member: ``length`` (ball centre to ball centre), tube ``radius``, ``mass``, two connectors."""

    name: str
    length: float
    radius: float = 0.015
    mass: float = 1.0
    connector_length: float = 0.02
    seat_radius: float = 0.04

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name or len(self.name) > 64 \
                or not all(c.isalnum() or c in "_-" for c in self.name):
            raise MemberError(f"member name: expected 1-64 letters, digits, '_' or '-', got {short(self.name)}")
        w = f"member {self.name}"
        for f in ("length", "radius", "mass", "connector_length", "seat_radius"):
            object.__setattr__(self, f, _pos(getattr(self, f), f"{w}: {f}"))
        if self.body_half_length() <= 0:
            raise MemberError(f"{w}: length {self.length} m leaves no tube between its connectors "
                              f"(needs more than {2 * (self.seat_radius + self.connector_length):.3f} m)")

    # ---- geometry -------------------------------------------------------------------------
    def body_half_length(self) -> float:
        """Half the length of the collision tube (between the connectors)."""
        return self.length / 2.0 - self.seat_radius - self.connector_length

    def ends(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World centres of the ball heads the two ends seat on, for member pose ``pose``."""
        T = np.asarray(pose, float)
        h = self.length / 2.0
        return T[:3, 3] - h * T[:3, 0], T[:3, 3] + h * T[:3, 0]

    def seated_pose(self, p0: np.ndarray, p1: np.ndarray, up: np.ndarray | None = None) -> np.ndarray:
        """The member pose seated between ball centres ``p0`` (end 0) and ``p1`` (end 1).

        The member's ``z`` is the component of ``up`` (default world z, or world y for a
        vertical member) normal to its axis. Raises if the nodes are not ``length`` apart.
        """
        p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
        d = p1 - p0
        dist = float(np.linalg.norm(d))
        if abs(dist - self.length) > POSE_TOL_M:
            raise MemberError(f"member {self.name}: nodes are {dist:.4f} m apart, member is {self.length:.4f} m")
        x = d / dist
        u = np.array([0.0, 0.0, 1.0]) if up is None else np.asarray(up, float)
        if abs(float(u @ x)) > 0.99:
            u = np.array([0.0, 1.0, 0.0])
        z = u - (u @ x) * x
        z /= np.linalg.norm(z)
        T = np.eye(4)
        T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        T[:3, 3] = (p0 + p1) / 2.0
        return T

    def seat_error(self, pose: np.ndarray, p0: np.ndarray, p1: np.ndarray) -> float:
        """Largest distance (m) of an end's seat centre from its ball centre."""
        e0, e1 = self.ends(pose)
        return float(max(np.linalg.norm(e0 - np.asarray(p0, float)), np.linalg.norm(e1 - np.asarray(p1, float))))

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "length": self.length, "radius": self.radius, "mass": self.mass,
                "connector_length": self.connector_length, "seat_radius": self.seat_radius}


def member_from_json(d: Any, where: str = "member") -> Member:
    """A :class:`Member` from its JSON/YAML mapping (fields as :meth:`Member.to_json`)."""
    if not isinstance(d, dict):
        raise MemberError(f"{where}: expected a mapping, got {short(d)}")
    known = {"name", "length", "radius", "mass", "connector_length", "seat_radius"}
    extra = sorted(set(d) - known)
    if extra:
        raise MemberError(f"{where}: unknown field {short(extra[0])}")
    if "name" not in d or "length" not in d:
        raise MemberError(f"{where}: needs name and length")
    return Member(**{k: d[k] for k in known if k in d})


@dataclass(frozen=True)
class Grasp:
    """Which gripper holds the member where: ``s`` m from end 0, approach at ``roll`` about its axis.

    ``spin`` turns the docking frame about the approach (0: its x along the member's x).
    """

    gripper: str
    s: float
    roll: float = 0.0
    closed: bool = True
    spin: float = 0.0

    def __post_init__(self) -> None:
        if self.gripper not in ("A", "B"):
            raise MemberError(f"grasp gripper: expected 'A' or 'B', got {short(self.gripper)}")
        if not all(math.isfinite(float(v)) for v in (self.s, self.roll, self.spin)):
            raise MemberError("grasp: s, roll and spin must be finite")

    def check(self, member: Member, jaw_width: float | None = None) -> None:
        """The grasp point must lie on the tube, clear of the connectors by the jaw half-width."""
        half = member.body_half_length()
        x = float(self.s) - member.length / 2.0
        pad = 0.0 if jaw_width is None else jaw_width / 2.0
        if abs(x) > half - pad + 1e-12:
            raise MemberError(f"grasp on member {member.name}: s = {float(self.s):.3f} m is not on its tube "
                              f"({member.length / 2 - half + pad:.3f} to {member.length / 2 + half - pad:.3f} m)")

    def dock_in_member(self, member: Member) -> np.ndarray:
        """Pose of the gripper's docking frame in the member frame."""
        return translation(float(self.s) - member.length / 2.0) @ rot_x(float(self.roll)) @ rot_z(float(self.spin))

    @staticmethod
    def from_poses(member: Member, gripper: str, dock_pose: np.ndarray, member_pose: np.ndarray,
                   tol_m: float = POSE_TOL_M, tol_deg: float = POSE_TOL_DEG) -> Grasp:
        """The grasp that puts ``gripper``'s docking frame at ``dock_pose`` on a member at ``member_pose``.

        The docking point must lie on the member's axis (within ``tol_m``) and the approach
        be normal to it (within ``tol_deg``), else :class:`MemberError`.
        """
        M = np.asarray(member_pose, float)
        X = np.linalg.solve(M, np.asarray(dock_pose, float))
        off = float(np.linalg.norm(X[1:3, 3]))
        if off > tol_m:
            raise MemberError(f"grasp on member {member.name}: the docking point is {1000 * off:.2f} mm off its axis")
        z = X[:3, 2]
        tilt = math.degrees(math.asin(min(1.0, abs(float(z[0])))))
        if tilt > tol_deg:
            raise MemberError(f"grasp on member {member.name}: the approach is {tilt:.2f} deg off the member's normal")
        roll = math.atan2(-float(z[1]), float(z[2]))
        R = rot_x(roll)[:3, :3].T @ X[:3, :3]
        spin = math.atan2(float(R[1, 0]), float(R[0, 0]))
        g = Grasp(gripper, float(X[0, 3]) + member.length / 2.0, roll, True, spin)
        g.check(member)
        return g

    def member_in_dock(self, member: Member) -> np.ndarray:
        """Pose of the member frame in the gripper's docking frame (the attachment)."""
        D = self.dock_in_member(member)
        out = np.eye(4)
        out[:3, :3] = D[:3, :3].T
        out[:3, 3] = -D[:3, :3].T @ D[:3, 3]
        return out

    def opened(self) -> Grasp:
        return Grasp(self.gripper, self.s, self.roll, False, self.spin)

    def to_json(self) -> dict[str, Any]:
        return {"gripper": self.gripper, "s": float(self.s), "roll": float(self.roll), "closed": bool(self.closed),
                "spin": float(self.spin)}


@dataclass(frozen=True)
class Depot:
    """Where members wait: a fixed ``pose`` in space, or a rack at ``node`` (``offset`` from its centre).

    A rack holds its member at ``node``'s centre + ``offset`` with the orientation of
    ``pose`` (default: member x along world x).
    """

    name: str
    pose: np.ndarray | None = None
    node: int | None = None
    offset: tuple[float, float, float] = (0.0, 0.0, 0.3)

    def __post_init__(self) -> None:
        if (self.pose is None) == (self.node is None) and self.node is None:
            raise MemberError(f"depot {short(self.name)}: give a pose or a node")
        if self.pose is not None:
            P = np.asarray(self.pose, float)
            if P.shape != (4, 4) or not np.all(np.isfinite(P)):
                raise MemberError(f"depot {short(self.name)}: pose must be a finite 4x4 matrix")
            object.__setattr__(self, "pose", P)

    def member_pose(self, truss: Any = None) -> np.ndarray:
        """World pose of a member waiting at this depot."""
        R = np.eye(4) if self.pose is None else np.array(self.pose)
        if self.node is None:
            return R
        if truss is None:
            raise MemberError(f"depot {self.name}: a rack at node {self.node} needs the truss")
        if self.node not in set(truss.node_ids.tolist()):
            raise MemberError(f"depot {self.name}: node {self.node} is not in the truss")
        T = R.copy()
        T[:3, 3] = truss.xyz[truss.index(self.node, "depot")] + np.asarray(self.offset, float)
        return T

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "pose": None if self.pose is None else np.asarray(self.pose).tolist(),
                "node": self.node, "offset": list(self.offset)}


def check_holdable(member: Member, spec: Any, gripper: str) -> None:
    """Raise :class:`MemberError` unless ``gripper`` of robot ``spec`` can hold ``member``.

    The jaws close on tubes up to the cell's ``max_ball_radius``; a cell holds members up
    to its ``max_member_length`` (module file field, default
    :data:`DEFAULT_MAX_MEMBER_LENGTH`).
    """
    cell = spec.modules[0] if gripper == "A" else spec.modules[-1]
    limit = getattr(cell, "max_member_length", None) or DEFAULT_MAX_MEMBER_LENGTH
    if member.length > limit:
        raise MemberError(f"member {member.name}: {member.length:.3f} m is longer than gripper {gripper} "
                          f"({cell.name}) of robot {spec.name} can hold ({limit:.3f} m)")
    if cell.max_ball_radius is not None and member.radius > cell.max_ball_radius:
        raise MemberError(f"member {member.name}: tube radius {member.radius:.3f} m is wider than gripper "
                          f"{gripper} ({cell.name}) closes on ({cell.max_ball_radius:.3f} m)")


def check_handover(member: Member, pose_giver: np.ndarray, pose_taker: np.ndarray,
                   tol_m: float = POSE_TOL_M, tol_deg: float = POSE_TOL_DEG) -> tuple[float, float]:
    """The member's pose as the giver's and the taker's grasp place it must agree; returns (m, deg).

    Raises :class:`MemberError` when they differ by more than ``tol_m`` or ``tol_deg``.
    """
    d, a = pose_difference(pose_giver, pose_taker)
    if d > tol_m or a > tol_deg:
        raise MemberError(f"handover of member {member.name}: the two grasps place it {1000 * d:.2f} mm and "
                          f"{a:.2f} deg apart (at most {1000 * tol_m:.1f} mm, {tol_deg:.1f} deg)")
    return d, a


__all__ = ["DEFAULT_MAX_MEMBER_LENGTH", "POSE_TOL_DEG", "POSE_TOL_M", "Depot", "Grasp", "Member", "MemberError",
           "check_handover", "check_holdable", "member_from_json", "pose_difference"]
