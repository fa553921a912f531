"""An assembly run's output folder, written all at once, and its independent check from the files.

Layout (a mission output folder, format ``trussmp.assembly-plan/1``)::

    sec5/
        mission.json        # robots and their files, members, drives, events (times), truss files
        truss.json          # the truss while the member is being installed (without it)
        truss_after.json    # the truss with the member installed (``trussmp truss info`` reads it)
        transfer/ assembly/ # one plan folder per robot (trajectory.json/.csv, module file, URDF)
            <robot>__<member>.urdf   # the robot holding the member (payloads in trajectory.json)

The check (:func:`check_assembly_folder`) reads only these files: each robot's samples
and segments against the truss with :func:`trussmp.verify.check_files` (payload URDFs
while a member is held), the robots against each other (their URDF collision elements,
placed by Pinocchio, coal at every common sample and between them at 0.01 rad), the
handover (the member's pose from the giver's and the taker's URDF within 1 mm / 1 deg),
and the seat (the member link's ends on the installed strut's ball centres within 1 mm).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..files import AtomicDirectory, atomic_write_text, dumps_strict
from ..motion.trajectory import Trajectory, load_trajectory
from ..planfolder import save_plan
from ..truss import load_truss, save_truss
from .member import POSE_TOL_DEG, POSE_TOL_M, pose_difference
from .payload import HeldMember, held_urdf

FORMAT = "trussmp.assembly-plan/1"


def _trajectory(scene: Any, name: str, t: np.ndarray, q: np.ndarray, payload: dict[str, Any]) -> Trajectory:
    n = len(t)
    base = scene.bases[name]
    node = scene.nodes[name]
    return Trajectory(list(scene.robots[name].joint_names), t, q, ["A"] * n, [node] * n, np.repeat(base[None], n, 0),
                      grips=[{"node": node, "gripper": "A", "approach": base[:3, 2].tolist(), "t": 0.0}],
                      route=[node], meta={"timing": "drive script (STEP)", "payloads": [payload],
                                          "drives": [d.to_json() for d in scene.drives if d.robot == name]})


def write_sec5_folder(scene: Any, out_dir: str | os.PathLike, dt: float = 0.01) -> Path:
    """Write the Sec. 5 run as an assembly output folder (atomically); returns its path."""
    from .sec5 import sec5_joints

    t, Q = sec5_joints(scene, dt)
    m = scene.member
    windows = {"transfer": (0.0, 0.0), "assembly": (0.0, float(t[-1]))}
    target = Path(out_dir).absolute()
    events = [
        {"t": 0.0, "event": "handover", "member": m.name, "giver": "transfer", "taker": "assembly",
         "pose_difference_mm": 1000 * scene.handover[0], "pose_difference_deg": scene.handover[1]},
        {"t": 0.0, "event": "release", "robot": "transfer", "member": m.name},
        {"t": float(t[-1]), "event": "install", "robot": "assembly", "member": m.name, "nodes": list(scene.strut)},
        {"t": float(t[-1]), "event": "release", "robot": "assembly", "member": m.name},
    ]
    with AtomicDirectory(target) as tmp:
        save_truss(scene.truss_before, tmp / "truss.json")
        save_truss(scene.truss_after, tmp / "truss_after.json")
        robots = []
        for name, robot in scene.robots.items():
            urdf_name = f"{robot.name}__{m.name}.urdf"
            t0, t1 = windows[name]
            payload = {"member": m.name, "gripper": scene.grasps[name].gripper, "t_start": t0, "t_end": t1,
                       "grasp": scene.grasps[name].to_json(), "robot_urdf": urdf_name}
            traj = _trajectory(scene, name, t, Q[name], payload)
            folder = save_plan(traj, tmp / name, scene.truss_before, robot)
            atomic_write_text(tmp / name / urdf_name, held_urdf(robot, HeldMember(m, scene.grasps[name])))
            files = {"trajectory": folder.trajectory.name, "csv": folder.csv.name, "urdf": folder.robot_urdf.name,
                     "holding_urdf": urdf_name}
            robots.append({"name": name, "robot": robot.name, "node": scene.nodes[name],
                           "files": {k: f"{name}/{v}" for k, v in files.items()}})
        doc = {"format": FORMAT, "truss": "truss.json", "truss_after": "truss_after.json", "margin_m": 0.0,
               "members": [m.to_json()], "robots": robots, "drives": [d.to_json() for d in scene.drives],
               "events": events, "duration_s": float(t[-1])}
        atomic_write_text(tmp / "mission.json", dumps_strict(doc, indent=1) + "\n")
    return target


# ---- the check, from the files alone -----------------------------------------------------
@dataclass
class AssemblyCheck:
    truss_failures: dict[str, list[str]] = field(default_factory=dict)
    robot_contacts: list[str] = field(default_factory=list)
    handover: tuple[float, float] | None = None
    seat_error_m: float | None = None
    checked_times: int = 0
    errors: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return (not any(self.truss_failures.values()) and not self.robot_contacts and not self.errors
                and self.handover is not None and self.seat_error_m is not None)

    def summary(self) -> str:
        if self.ok:
            assert self.handover is not None and self.seat_error_m is not None
            return (f"verified from the files: {len(self.truss_failures)} robots collision-free against the truss "
                    f"(Pinocchio/coal, payload URDFs), no two robots meet at {self.checked_times} times, handover "
                    f"poses agree within {1000 * self.handover[0]:.3f} mm / {self.handover[1]:.3f} deg, member "
                    f"seated within {1000 * self.seat_error_m:.3f} mm")
        bad = [f"{n}: {f[0]}" for n, fs in self.truss_failures.items() if fs for f in fs[:1]]
        return "; ".join((self.errors + bad + self.robot_contacts)[:5])


class _Placed:
    """A robot's URDF (maybe holding a member) placed along its trajectory, from the files."""

    def __init__(self, folder: Path, traj: Trajectory, urdf: Path) -> None:
        from ..verify.urdf_robot import UrdfRobot

        self.traj = traj
        self.u = UrdfRobot(urdf, 0.0, joint_names=traj.joint_names)

    def objects(self, q: np.ndarray, base: np.ndarray, stance: str = "A") -> list[Any]:
        import coal

        from ..verify.urdf_robot import frame

        self.u.place(q, frame(base[:3, :3], base[:3, 3]), stance, range(len(self.u.objs)))
        return [coal.CollisionObject(o.collisionGeometry(), o.getTransform()) for o in self.u.objs]

    def link_pose(self, q: np.ndarray, base: np.ndarray, link: str, stance: str = "A") -> np.ndarray:
        import pinocchio as pin

        from ..verify.urdf_robot import frame

        u = self.u
        qp = u.q0.copy()
        qp[u.q_index] = q
        pin.forwardKinematics(u.model, u.data, qp)
        dock = pin.updateFramePlacement(u.model, u.data, u.dock[stance])
        qp[:7] = pin.SE3ToXYZQUAT(frame(base[:3, :3], base[:3, 3]) * dock.inverse())
        pin.framesForwardKinematics(u.model, u.data, qp)
        return u.data.oMf[u.model.getFrameId(link)].homogeneous.copy()


def check_assembly_folder(path: str | os.PathLike, resolution: float = 0.01) -> AssemblyCheck:
    """Check an assembly output folder from its files alone (see the module docstring)."""
    import coal

    from ..verify.files import check_files

    base = Path(path)
    doc = json.loads((base / "mission.json").read_text(encoding="utf-8"))
    out = AssemblyCheck()
    after = load_truss(base / doc["truss_after"])
    member = doc["members"][0]
    trajs: dict[str, Trajectory] = {}
    holding: dict[str, _Placed] = {}
    windows: dict[str, tuple[float, float]] = {}
    for rd in doc["robots"]:
        name = rd["name"]
        tj = base / rd["files"]["trajectory"]
        out.truss_failures[name] = [str(f) for f in check_files(tj, margin=float(doc.get("margin_m", 0.0)),
                                                                resolution=resolution)]
        traj = load_trajectory(tj)
        trajs[name] = traj
        pl = traj.meta["payloads"][0]
        windows[name] = (float(pl["t_start"]), float(pl["t_end"]))
        holding[name] = _Placed(tj.parent, traj, tj.parent / pl["robot_urdf"])
    empty = {n: _Placed(base, trajs[n], trajs[n].robot_urdf_path) for n in trajs}  # type: ignore[arg-type]
    names = list(trajs)
    t = trajs[names[0]].t
    if any(not np.array_equal(trajs[n].t, t) for n in names):
        out.errors.append("robots are not sampled on one clock")
        return out
    # robot against robot at every sample and between samples (<= resolution rad per joint)
    req = coal.CollisionRequest()
    steps = np.max([np.abs(np.diff(trajs[n].q, axis=0)).max(axis=1) for n in names], axis=0) / resolution
    times: list[tuple[int, float]] = [(0, 0.0)]
    for k, s in enumerate(steps):
        m = max(1, math.ceil(s))
        times += [(k, j / m) for j in range(1, m + 1)]
    out.checked_times = len(times)
    link_name = f"member_{member['name']}"
    for k, f in times:
        tt = float(t[k] + f * (t[min(k + 1, len(t) - 1)] - t[k]))
        objs = {}
        for n in names:
            tr = trajs[n]
            q = tr.q[k] if f == 0.0 else tr.q[k] + f * (tr.q[k + 1] - tr.q[k])
            held = windows[n][0] - 1e-9 <= tt <= windows[n][1] + 1e-9
            pl = holding[n] if held else empty[n]
            objs[n] = (pl, pl.objects(q, tr.base_pose[k]))
        a, b = names[0], names[1]
        for i, oi in enumerate(objs[a][1]):
            for j, oj in enumerate(objs[b][1]):
                la, lb = objs[a][0].u.link[i], objs[b][0].u.link[j]
                if la == lb == link_name:  # one member held by both at the handover
                    continue
                if coal.collide(oi, oj, req, coal.CollisionResult()):
                    out.robot_contacts.append(f"t = {tt:.3f} s: {a} {la} <-> {b} {lb}")
                    break
            if out.robot_contacts:
                break
        if out.robot_contacts:
            break
    # the handover: the member's pose from both robots' holding URDFs at the handover time
    ev = next(e for e in doc["events"] if e["event"] == "handover")
    k = int(np.searchsorted(t, float(ev["t"])))
    giver, taker = ev["giver"], ev["taker"]
    Pg = holding[giver].link_pose(trajs[giver].q[k], trajs[giver].base_pose[k], link_name)
    Pt = holding[taker].link_pose(trajs[taker].q[k], trajs[taker].base_pose[k], link_name)
    d, ang = pose_difference(Pg, Pt)
    out.handover = (d, ang)
    if d > POSE_TOL_M or ang > POSE_TOL_DEG:
        out.errors.append(f"handover: member poses differ by {1000 * d:.2f} mm, {ang:.2f} deg")
    # the seat: both ends on the installed strut's ball centres
    ins = next(e for e in doc["events"] if e["event"] == "install")
    k = int(np.searchsorted(t, float(ins["t"]) - 1e-9))
    P = holding[ins["robot"]].link_pose(trajs[ins["robot"]].q[k], trajs[ins["robot"]].base_pose[k], link_name)
    h = float(member["length"]) / 2.0
    ends = [P[:3, 3] - h * P[:3, 0], P[:3, 3] + h * P[:3, 0]]
    nodes = [after.xyz[after.index(int(nid), "install")] for nid in ins["nodes"]]
    out.seat_error_m = float(max(np.linalg.norm(e - c) for e, c in zip(ends, nodes, strict=True)))
    if out.seat_error_m > POSE_TOL_M:
        out.errors.append(f"install: member ends {1000 * out.seat_error_m:.2f} mm from their ball centres")
    a_, b_ = (int(x) for x in ins["nodes"])
    if not any({int(u), int(w)} == {a_, b_} for u, w in after.struts.tolist()):
        out.errors.append(f"truss_after has no strut {a_}-{b_}")
    return out


__all__ = ["FORMAT", "AssemblyCheck", "check_assembly_folder", "write_sec5_folder"]
