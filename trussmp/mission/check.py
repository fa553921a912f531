"""An independent check of a saved mission plan, from its files alone.

Nothing here comes from the planner: each robot's URDF is loaded into Pinocchio, its
collision geometry (from the URDF) is placed by Pinocchio's forward kinematics and
tested with coal. Checked:

* each robot's trajectory on its own, as ``trussmp plan`` checks it
  (:func:`trussmp.check_trajectory`: truss, obstacles, self, grips, joint limits);
* every pair of robots and every moving obstacle at every sample time of the common
  clock and between samples (times added until no joint moves more than ``resolution``
  rad, and no obstacle more than ``resolution`` m, from one checked time to the next);
  a robot holds its last sample after its trajectory ends;
* ball-head exclusivity: the nodes each robot grips at each sample (the holding
  gripper's node, plus any node the other gripper's docking frame sits on within
  1 mm, found by forward kinematics) are never gripped by another robot at that time.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from ..errors import TrajectoryFileError
from ..files import read_json
from ..motion import check_trajectory, load_trajectory
from ..robot import load_robot
from ..truss import Truss, load_truss
from .format import Keyframe, MissionFileError, MovingObstacle
from .result import PLAN_FORMAT

_SLACK = 0.1


@dataclass
class MissionCheck:
    robots: dict[str, str] = field(default_factory=dict)  # name -> check_trajectory summary
    robot_errors: list[str] = field(default_factory=list)
    collisions: list[str] = field(default_factory=list)
    ball_heads: list[str] = field(default_factory=list)
    checked_times: int = 0

    @property
    def ok(self) -> bool:
        return not (self.robot_errors or self.collisions or self.ball_heads)

    def summary(self) -> str:
        if self.ok:
            return (f"verified: {len(self.robots)} robots each collision-free (Pinocchio/coal), no two robots or "
                    f"moving obstacles meet at {self.checked_times} common times, ball heads exclusive")
        return "; ".join((self.robot_errors + self.collisions + self.ball_heads)[:5])


class _PinRobot:
    """A robot from its URDF: coal geometry placed by Pinocchio, for one trajectory."""

    def __init__(self, name: str, traj, robot, margin: float) -> None:
        self.name, self.traj = name, traj
        urdf = robot.urdf
        self.model = pin.buildModelFromXML(urdf)
        self.data = self.model.createData()
        gm = pin.buildGeomFromUrdfString(self.model, urdf, pin.GeometryType.COLLISION)
        self.geoms, self.frames, self.place = [], [], []
        for go in gm.geometryObjects:
            g = go.geometry
            if isinstance(g, coal.Capsule):
                geom = coal.Capsule(float(g.radius) + margin, 2.0 * float(g.halfLength))
            elif isinstance(g, coal.Cylinder):
                geom = coal.Cylinder(float(g.radius) + margin, 2.0 * float(g.halfLength) + 2 * margin)
            elif isinstance(g, coal.Sphere):
                geom = coal.Sphere(float(g.radius) + margin)
            elif isinstance(g, coal.Box):
                geom = coal.Box(*(2.0 * np.asarray(g.halfSide, float) + 2 * margin))
            else:
                raise TrajectoryFileError(f"robot {name!r}: unsupported URDF geometry {type(g).__name__}")
            geom.computeLocalAABB()
            self.geoms.append(geom)
            self.frames.append(go.parentJoint)  # a geometry's placement is relative to its parent joint
            self.place.append(go.placement.homogeneous)
        self.radius = np.array([float(g.aabb_radius) for g in self.geoms])
        names = list(robot.joint_names)
        self.qi = np.array([self.model.idx_qs[self.model.getJointId(n)] for n in names], dtype=np.intp)
        docks = tuple(getattr(robot, "dock_frames", ("dock_a", "dock_b")))
        self.dock = {g: self.model.getFrameId(f) for g, f in zip("AB", docks)}
        self.objs = [coal.CollisionObject(g) for g in self.geoms]

    def _fk(self, q: np.ndarray) -> None:
        qp = np.zeros(self.model.nq)
        qp[self.qi] = q
        pin.framesForwardKinematics(self.model, self.data, qp)

    def _root(self, stance: str, base: np.ndarray) -> np.ndarray:
        return base @ np.linalg.inv(self.data.oMf[self.dock[stance]].homogeneous)

    def poses(self, q: np.ndarray, stance: str, base: np.ndarray) -> np.ndarray:
        self._fk(q)
        root = self._root(stance, base)
        return np.array([root @ self.data.oMi[j].homogeneous @ P for j, P in zip(self.frames, self.place)])

    def free_dock(self, q: np.ndarray, stance: str, base: np.ndarray) -> np.ndarray:
        self._fk(q)
        other = "B" if stance == "A" else "A"
        return self._root(stance, base) @ self.data.oMf[self.dock[other]].homogeneous

    def state_at(self, ts: np.ndarray):
        """(q, stance, base) at times ``ts``: linear in q between samples, in the later sample's stance."""
        tr = self.traj
        n = len(tr.t)
        i = np.clip(np.searchsorted(tr.t, ts, side="right") - 1, 0, n - 1)
        j = np.minimum(i + 1, n - 1)
        dt = tr.t[j] - tr.t[i]
        f = np.where(dt > 0, (ts - tr.t[i]) / np.where(dt > 0, dt, 1.0), 0.0)
        f = np.clip(f, 0.0, 1.0)
        q = tr.q[i] + f[:, None] * (tr.q[j] - tr.q[i])
        k = np.where(f > 0, j, i)
        return q, k


def _keyframe_obstacle(d: dict) -> MovingObstacle:
    kfs = tuple(Keyframe(float(k["t"]), tuple(k["center"]), tuple(k.get("rpy_deg", (0, 0, 0))))
                for k in d["keyframes"])
    return MovingObstacle(d["name"], d["type"], tuple(d["dims"]), kfs)


def _obstacle_geom(ob: MovingObstacle):
    if ob.shape == "box":
        return coal.Box(*ob.dims)
    if ob.shape == "sphere":
        return coal.Sphere(ob.dims[0])
    return coal.Cylinder(ob.dims[0], ob.dims[1])


def read_plan_folder(path: str | os.PathLike) -> tuple[Path, Path, dict[str, Any], Truss]:
    """``mission.json`` of a plan folder (or the file itself): its path, folder, content and truss."""
    p = Path(path)
    mj = p / "mission.json" if p.is_dir() else p
    base = mj.resolve().parent
    d = read_json(mj, MissionFileError, "mission plan")
    if not isinstance(d, dict) or d.get("format") != PLAN_FORMAT:
        raise MissionFileError(f"{mj}: format: expected {PLAN_FORMAT!r}")
    return mj, base, d, load_truss(base / d["truss"])


def check_mission(path: str | Path, resolution: float = 0.01, grip_tol: float = 1e-3) -> MissionCheck:
    """Check the plan in folder ``path`` (or its ``mission.json``) independently; see the module docstring."""
    _mj, base, d, truss = read_plan_folder(path)
    if "events" in d and "truss_after" in d:  # executed task lists: members held, handed over, installed
        from ..assembly.taskfolder import check_task_folder

        return check_task_folder(base)  # type: ignore[return-value]
    margin = float(d.get("margin_m", 0.005))
    out = MissionCheck()
    robots: list[_PinRobot] = []
    for rd in d["robots"]:
        traj = load_trajectory(base / rd["files"]["trajectory"])
        robot = load_robot(traj.robot_path) if traj.robot_path is not None else load_robot("default")
        c = check_trajectory(traj, truss, robot)
        out.robots[rd["name"]] = c.summary()
        if not c.ok:
            out.robot_errors.append(f"{rd['name']}: {c.summary()}")
        robots.append(_PinRobot(rd["name"], traj, robot, margin))
    obstacles = [_keyframe_obstacle(o) for o in d.get("moving_obstacles", []) if "keyframes" in o]
    extra_trajs = []
    for o in d.get("moving_obstacles", []):
        if "trajectory" in o:
            traj = load_trajectory(base / o["trajectory"])
            robot = load_robot(traj.robot_path) if traj.robot_path is not None else load_robot("default")
            extra_trajs.append(_PinRobot(o["name"], traj, robot, 0.0))
    everyone = robots + extra_trajs
    # the common clock: every sample of every robot, every keyframe, then subdivided
    ts = np.unique(np.concatenate([r.traj.t for r in everyone] + [[k.t for k in o.keyframes] for o in obstacles]))
    if len(ts) > 1:
        step = np.zeros(len(ts) - 1)
        for r in everyone:
            q, _ = r.state_at(ts)
            step = np.maximum(step, np.abs(np.diff(q, axis=0)).max(axis=1) / resolution)
        for o in obstacles:
            P = np.array([o.pose_at(float(t))[:3, 3] for t in ts])
            step = np.maximum(step, np.linalg.norm(np.diff(P, axis=0), axis=1) / resolution)
        m = np.maximum(1, np.ceil(step)).astype(int)
        parts = [ts[:1]] + [ts[k] + (ts[k + 1] - ts[k]) * np.arange(1, m[k] + 1) / m[k] for k in range(len(ts) - 1)]
        ts = np.concatenate(parts)
    out.checked_times = len(ts)
    # where every robot is at every checked time: shape centres first (cheap pruning), poses on demand
    states = [r.state_at(ts) for r in everyone]
    centre = []
    for r, (_, k) in zip(everyone, states):
        tr = r.traj
        P = np.array([r.poses(tr.q[i], tr.stance[i], tr.base_pose[i])[:, :3, 3] for i in range(len(tr.t))])
        mid = P.mean(axis=1)
        ext = np.linalg.norm(P - mid[:, None, :], axis=2).max(axis=1) + float(r.radius.max()) + _SLACK
        centre.append((mid[k], ext[k]))
    req = coal.CollisionRequest()

    def collide(ga, Ta, gb, Tb) -> bool:
        res = coal.CollisionResult()
        return coal.collide(ga, coal.Transform3s(Ta[:3, :3].copy(), Ta[:3, 3].copy()),
                            gb, coal.Transform3s(Tb[:3, :3].copy(), Tb[:3, 3].copy()), req, res) > 0

    def poses_at(x: int, r: _PinRobot, idx: int) -> np.ndarray:
        q, k = states[x]
        tr = r.traj
        return r.poses(q[idx], tr.stance[k[idx]], tr.base_pose[k[idx]])

    n = len(everyone)
    for a in range(n):
        for b in range(a + 1, n):
            if a >= len(robots) and b >= len(robots):
                continue
            ca, ra = centre[a]
            cb, rb = centre[b]
            near = np.flatnonzero(np.linalg.norm(ca - cb, axis=1) <= ra + rb)
            for idx in near.tolist():
                Pa, Pb = poses_at(a, everyone[a], idx), poses_at(b, everyone[b], idx)
                ra_, rb_ = everyone[a].radius, everyone[b].radius
                hit = next(((x, y) for x in range(len(Pa)) for y in range(len(Pb))
                            if np.linalg.norm(Pa[x, :3, 3] - Pb[y, :3, 3]) <= ra_[x] + rb_[y]
                            and collide(everyone[a].geoms[x], Pa[x], everyone[b].geoms[y], Pb[y])), None)
                if hit is not None:
                    out.collisions.append(f"{everyone[a].name} and {everyone[b].name} collide at t = {ts[idx]:.3f} s")
                    break
    for o in obstacles:
        g = _obstacle_geom(o)
        for x, r in enumerate(robots):
            for idx in range(len(ts)):
                T = o.pose_at(float(ts[idx]))
                c, rr = centre[x]
                if np.linalg.norm(c[idx] - T[:3, 3]) > rr[idx] + float(np.linalg.norm(o.dims)):
                    continue
                P = poses_at(x, r, idx)
                if any(collide(r.geoms[y], P[y], g, T) for y in range(len(P))):
                    out.collisions.append(f"{r.name} hits moving obstacle {o.name!r} at t = {ts[idx]:.3f} s")
                    break
    # ball heads: which nodes each robot grips, by forward kinematics, at every sample time
    xyz = truss.xyz
    grips: list[list[set[int]]] = []
    sample_ts = np.unique(np.concatenate([r.traj.t for r in everyone]))
    for r in everyone:
        tr = r.traj
        i = np.clip(np.searchsorted(tr.t, sample_ts, side="right") - 1, 0, len(tr.t) - 1)
        held = []
        for k in i.tolist():
            s = {int(tr.stance_node[k])}
            dock = r.free_dock(tr.q[k], tr.stance[k], tr.base_pose[k])[:3, 3]
            dist = np.linalg.norm(xyz - dock, axis=1)
            j = int(np.argmin(dist))
            if dist[j] <= grip_tol:
                s.add(int(truss.node_ids[j]))
            held.append(s)
        grips.append(held)
    for a in range(n):
        for b in range(a + 1, n):
            for k in range(len(sample_ts)):
                both = grips[a][k] & grips[b][k]
                if both:
                    out.ball_heads.append(f"{everyone[a].name} and {everyone[b].name} both grip ball head "
                                          f"{min(both)} at t = {sample_ts[k]:.3f} s")
                    break
    return out
