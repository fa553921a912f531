"""Independent checks of a trajectory: collisions by a second method, grips, joint limits.

Collisions are checked with :mod:`trussmp.verify` (Pinocchio + coal), not with the FCL
scene the planner used: the robot's shapes are read from its URDF text as written (the
file the plan writes next to the trajectory), at the same margin, on every sample and on
the straight joint-space segments between samples. ``trussmp.verify.check_files`` does
the same from the written files alone. Grips are checked against the truss's ball
centres and recorded approaches; limits against the robot's position and speed limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..collision import Stance
from ..robot import Robot
from ..truss import Truss
from .trajectory import Trajectory


def trajectory_stances(traj: Trajectory) -> list[Stance]:
    """One :class:`Stance` per sample; the free gripper may touch the nodes its swing leaves and reaches."""
    allowed_by_time = []
    for sw in traj.swings:
        nodes = {sw["to_node"]} | ({sw["from_node"]} if sw.get("from_node") is not None else set())
        allowed_by_time.append((sw["t_start"], nodes))
    out: list[Stance] = []
    cache: dict[tuple, Stance] = {}
    k = 0
    for i in range(len(traj)):
        t = traj.t[i]
        while k + 1 < len(allowed_by_time) and t > allowed_by_time[k + 1][0] + 1e-12:
            k += 1
        nodes = allowed_by_time[k][1] if allowed_by_time else set()
        g = traj.stance[i]
        key = (g, traj.stance_node[i], traj.base_pose[i].tobytes(), frozenset(nodes))
        if key not in cache:
            free = "B" if g == "A" else "A"
            cache[key] = Stance(g, traj.stance_node[i], traj.base_pose[i], {free: nodes})
        out.append(cache[key])
    return out


@dataclass
class TrajectoryCheck:
    collisions: list[str] = field(default_factory=list)
    grip_errors: list[str] = field(default_factory=list)
    limit_errors: list[str] = field(default_factory=list)
    max_grip_pos_err_m: float = 0.0
    max_grip_ang_err_deg: float = 0.0
    max_joint_step_deg: float = 0.0
    max_speed_ratio: float = 0.0

    @property
    def ok(self) -> bool:
        return not (self.collisions or self.grip_errors or self.limit_errors)

    def summary(self) -> str:
        if self.ok:
            return (f"verified: collision-free (Pinocchio/coal), grips within {self.max_grip_pos_err_m * 1e3:.3f} mm "
                    f"and {self.max_grip_ang_err_deg:.3f} deg, peak speed {100 * self.max_speed_ratio:.0f} % of limit")
        return "; ".join((self.collisions + self.grip_errors + self.limit_errors)[:5])


def check_trajectory(traj: Trajectory, truss: Truss, robot: Robot, margin: float | None = None,
                     resolution: float = 0.01, pos_tol: float = 1e-3, ang_tol_deg: float = 1.0) -> TrajectoryCheck:
    """Check ``traj`` against ``truss`` and ``robot`` by methods independent of the planner."""
    from ..verify import verify_configurations

    margin = float(traj.meta.get("margin_m", 0.005)) if margin is None else margin
    out = TrajectoryCheck()
    stances = trajectory_stances(traj)
    for f in verify_configurations(truss, robot, traj.q, stances, resolution=resolution, margin=margin):
        out.collisions.append(str(f))
    # the holding gripper sits on its node along the recorded approach
    for g in traj.grips:
        i = traj.sample_at(g["t"] + 1e-9)
        node_xyz = truss.xyz[truss.index(g["node"])]
        if g["gripper"] == traj.stance[i]:
            pose = traj.base_pose[i]
        else:
            pose = robot.dock_pose(traj.q[i], traj.stance[i], traj.base_pose[i])
        pe = float(np.linalg.norm(pose[:3, 3] - node_xyz))
        a = np.asarray(g["approach"], float)
        ae = math.degrees(math.acos(float(np.clip(pose[:3, 2] @ a / np.linalg.norm(a), -1, 1))))
        out.max_grip_pos_err_m = max(out.max_grip_pos_err_m, pe)
        out.max_grip_ang_err_deg = max(out.max_grip_ang_err_deg, ae)
        if pe > pos_tol or ae > ang_tol_deg:
            out.grip_errors.append(f"grip on node {g['node']} at t={g['t']:.2f} s off by {pe * 1e3:.2f} mm, "
                                   f"{ae:.2f} deg")
    for i in range(len(traj)):  # every base pose sits on its stance node
        d = float(np.linalg.norm(traj.base_pose[i][:3, 3] - truss.xyz[truss.index(traj.stance_node[i])]))
        if d > pos_tol:
            out.grip_errors.append(f"sample {i}: holding gripper {d * 1e3:.2f} mm off node {traj.stance_node[i]}")
            break
    lo, hi = robot.lower - 1e-9, robot.upper + 1e-9
    bad = np.flatnonzero(np.any((traj.q < lo) | (traj.q > hi), axis=1))
    if len(bad):
        out.limit_errors.append(f"sample {int(bad[0])}: joint position outside its limits")
    if len(traj) > 1:
        dt = np.diff(traj.t)
        dq = np.abs(np.diff(traj.q, axis=0))
        out.max_joint_step_deg = float(np.degrees(dq.max()))
        moving = dt > 0
        if np.any(~moving & np.any(dq > 1e-12, axis=1)):
            out.limit_errors.append("a joint jumps between two samples at the same time")
        speed = dq[moving] / dt[moving, None]
        ratio = float((speed / robot.max_velocity).max()) if moving.any() else 0.0
        out.max_speed_ratio = ratio
        # mean speed over a sample interval never exceeds the peak speed
        if ratio > 1.0 + 1e-6:
            out.limit_errors.append(f"joint speed reaches {100 * ratio:.1f} % of its limit")
    return out
