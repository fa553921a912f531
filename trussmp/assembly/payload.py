"""A held member as a collision body rigidly attached to the holding gripper's cell.

Planning: :class:`HoldingRobot` wraps a :class:`~trussmp.robot.Robot` and adds the
member's tube as one more collision shape (``LinkShape`` ``member:<name>``) carried by
the holding gripper's link, so the existing scene (:class:`trussmp.collision.Scene`)
checks it like any robot body: against the truss, obstacles and every own link except
the holding gripper (its chain index sits next to that gripper's, and neighbours are
not checked), with no allowed contact (it is no gripper shape).

Files: :func:`held_urdf` writes the same robot's URDF with the member as an extra link
``member_<name>`` on a fixed joint from the gripper's link. The independent verifier
(and any URDF tool) reads that file for the samples while the member is held (see the
``payloads`` record of ``trajectory.json`` in :mod:`trussmp.verify.files`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import pinocchio as pin

from ..robot.shapes import LinkShape
from .member import Grasp, Member, check_holdable


def _f(x: float) -> str:
    x = round(float(x), 12)
    if x == 0.0:
        return "0"
    return repr(x)


def _v(v: Any) -> str:
    return " ".join(_f(x) for x in v)


def cell_to_dock(robot: Any, gripper: str) -> np.ndarray:
    """Pose of gripper ``gripper``'s docking frame in its cell's link frame (from the Pinocchio model)."""
    model = robot.model
    cell = robot.cell_names[0] if gripper == "A" else robot.cell_names[-1]
    fc = model.frames[model.getFrameId(cell, pin.BODY)]
    fd = model.frames[model.getFrameId("dock_a" if gripper == "A" else "dock_b", pin.BODY)]
    if fc.parentJoint != fd.parentJoint:  # both are rigid on the same joint in every trussmp chain
        raise ValueError("docking frame and gripper cell on different joints")
    return (fc.placement.inverse() * fd.placement).homogeneous


@dataclass(frozen=True)
class HeldMember:
    """``member`` held by ``grasp`` (which gripper, where along the member)."""

    member: Member
    grasp: Grasp

    def link_name(self) -> str:
        return f"member_{self.member.name}"

    def cell_to_member(self, robot: Any) -> np.ndarray:
        """The member frame in the holding gripper's cell frame."""
        return cell_to_dock(robot, self.grasp.gripper) @ self.grasp.member_in_dock(self.member)

    def shape(self, robot: Any) -> LinkShape:
        """The member's tube as a shape placed with the holding gripper's link (a cylinder along member x).

        Its ``link`` is the URDF link name of :func:`held_urdf`, so contacts read alike in both checks.
        """
        T = self.cell_to_member(robot) @ np.array([[0.0, 0, 1, 0], [0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1]])
        n = len(robot.cell_names)
        return LinkShape(name=f"member:{self.member.name}", link=self.link_name(), kind="cylinder",
                         dims=(self.member.radius, 2.0 * self.member.body_half_length()), offset=T,
                         gripper=None, index=-1 if self.grasp.gripper == "A" else n)

    def world_pose(self, robot: Any, q: np.ndarray, stance: str, base_pose: np.ndarray | None) -> np.ndarray:
        """World pose of the member frame at ``q``."""
        P = robot.link_placements(q, stance, base_pose)
        k = 0 if self.grasp.gripper == "A" else len(robot.cell_names) - 1
        return P[k] @ self.cell_to_member(robot)

    def to_json(self) -> dict[str, Any]:
        return {"member": self.member.to_json(), "grasp": self.grasp.to_json()}


class HoldingRobot:
    """A robot holding a member: the robot's shapes plus the member's, the same kinematics.

    Everything but ``collision_shapes`` and the placements is the wrapped robot's, so a
    :class:`trussmp.collision.Scene` built on it plans and checks with the member attached.
    """

    def __init__(self, robot: Any, held: HeldMember) -> None:
        check_holdable(held.member, robot.spec, held.grasp.gripper)
        held.grasp.check(held.member, 2.0 * (robot.spec.modules[0] if held.grasp.gripper == "A"
                                             else robot.spec.modules[-1]).radius)
        self.robot = robot
        self.held = held
        self._k = 0 if held.grasp.gripper == "A" else len(robot.cell_names) - 1

    def __getattr__(self, name: str) -> Any:
        if name in ("robot", "held", "_k"):
            raise AttributeError(name)
        return getattr(self.robot, name)

    @cached_property
    def _shapes(self) -> list[LinkShape]:
        return [*self.robot.collision_shapes(), self.held.shape(self.robot)]

    def collision_shapes(self) -> list[LinkShape]:
        return list(self._shapes)

    def link_placements(self, q: np.ndarray, stance: str = "A", base_pose: np.ndarray | None = None) -> np.ndarray:
        P = self.robot.link_placements(q, stance, base_pose)
        return np.concatenate([P, P[self._k][None]], axis=0)

    def link_placements_batch(self, Q: np.ndarray, stance: str = "A",
                              base_pose: np.ndarray | None = None) -> np.ndarray:
        P = self.robot.link_placements_batch(Q, stance, base_pose)
        return np.concatenate([P, P[:, self._k][:, None]], axis=1)

    def member_pose(self, q: np.ndarray, stance: str = "A", base_pose: np.ndarray | None = None) -> np.ndarray:
        return self.held.world_pose(self.robot, q, stance, base_pose)

    @cached_property
    def urdf(self) -> str:
        return held_urdf(self.robot, self.held)


def held_urdf(robot: Any, held: HeldMember) -> str:
    """The robot's URDF plus the member as link ``member_<name>`` fixed to the holding gripper's link.

    Collision: the tube (one ``<cylinder>``), exactly the planner's shape. Visual: the tube
    and the two connectors. Mass and inertia: a uniform tube.
    """
    m = held.member
    T = held.cell_to_member(robot)
    rpy = pin.rpy.matrixToRpy(T[:3, :3])
    cell = robot.cell_names[0] if held.grasp.gripper == "A" else robot.cell_names[-1]
    h = 2.0 * m.body_half_length()
    ixx = m.mass * m.radius ** 2 / 2.0
    iyy = m.mass * (3.0 * m.radius ** 2 + m.length ** 2) / 12.0
    cyl = '<origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>'
    conn = []
    for s in (-1.0, 1.0):
        x = s * (m.length / 2.0 - m.seat_radius - m.connector_length / 2.0)
        conn.append(f'    <visual>\n      <origin xyz="{_f(x)} 0 0" rpy="0 1.5707963267948966 0"/>\n'
                    f'      <geometry><cylinder radius="{_f(m.radius)}" length="{_f(m.connector_length)}"/>'
                    '</geometry>\n    </visual>\n')
    link = (f'  <link name="{held.link_name()}">\n'
            f'    <inertial>\n      <origin xyz="0 0 0" rpy="0 0 0"/>\n      <mass value="{_f(m.mass)}"/>\n'
            f'      <inertia ixx="{_f(ixx)}" ixy="0" ixz="0" iyy="{_f(iyy)}" iyz="0" izz="{_f(iyy)}"/>\n'
            '    </inertial>\n'
            f'    <visual>\n      {cyl}\n      <geometry><cylinder radius="{_f(m.radius)}" length="{_f(h)}"/>'
            '</geometry>\n    </visual>\n' + "".join(conn) +
            f'    <collision>\n      {cyl}\n      <geometry><cylinder radius="{_f(m.radius)}" length="{_f(h)}"/>'
            '</geometry>\n    </collision>\n  </link>\n'
            f'  <joint name="{cell}_to_{held.link_name()}" type="fixed">\n'
            f'    <parent link="{cell}"/>\n    <child link="{held.link_name()}"/>\n'
            f'    <origin xyz="{_v(T[:3, 3])}" rpy="{_v(rpy)}"/>\n  </joint>\n')
    text = robot.urdf
    end = text.rindex("</robot>")
    return text[:end] + f"  <!-- held member {m.name}: grasp {held.grasp.gripper} at s = {_f(held.grasp.s)} m -->\n" \
        + link + text[end:]


__all__ = ["HeldMember", "HoldingRobot", "cell_to_dock", "held_urdf"]
