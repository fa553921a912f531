"""The typed result of :func:`trussmp.plan_mission` and its output folder.

Folder layout (self-contained, every path inside relative)::

    DIR/mission.json                      format trussmp.mission-plan/1 (below)
    DIR/<truss file>.json                 the truss the plan was made on (with static obstacles)
    DIR/<robot name>/trajectory.json      trussmp.trajectory/1 on the mission clock (t = 0 for every robot)
    DIR/<robot name>/trajectory.csv
    DIR/<robot name>/<robot>.yaml, .urdf  the robot's module file and URDF

``mission.json``: ``status``, ``method``, ``makespan_s``, ``sum_of_durations_s``,
``lower_bound_s`` (sum of each robot's own optimum with no other robot), per robot
``route``, ``start_s`` (first motion), ``end_s`` (docked at the goal for good),
``duration_s``, ``wait_s``, ``solo_route``, ``solo_duration_s``, ``resolved_by``
(``none``, ``wait`` or ``reroute``) and its files; ``conflicts``: every conflict the
search resolved on the way to this plan, with the robot constrained and the constraint;
``baselines`` (independent and prioritised planning) and ``stats`` (work counts and times).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any

from ..files import atomic_write_text
from ..motion import Trajectory

PLAN_FORMAT = "trussmp.mission-plan/1"


class MissionStatus(StrEnum):
    FOUND = "FOUND"
    #: every branch of the search was infeasible: no conflict-free plan under its model and horizon
    NO_PLAN = "NO_PLAN"
    #: the search spent its expansion budget without a conflict-free plan
    BUDGET = "BUDGET"
    #: some robot cannot reach its goal even alone
    NO_MOTION = "NO_MOTION"


@dataclass
class RobotPlan:
    name: str
    start: int
    goal: int
    route: list[int]
    start_s: float
    end_s: float
    wait_s: float
    solo_route: list[int]
    solo_duration_s: float
    trajectory: Trajectory | None = None
    robot: Any = None  # trussmp.Robot

    @property
    def duration_s(self) -> float:
        return self.end_s

    @property
    def resolved_by(self) -> str:
        if self.route != self.solo_route:
            return "reroute"
        return "wait" if self.end_s > self.solo_duration_s + 1e-6 else "none"

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "start": self.start, "goal": self.goal, "route": self.route,
                "start_s": self.start_s, "end_s": self.end_s, "duration_s": self.duration_s,
                "wait_s": self.wait_s, "solo_route": self.solo_route, "solo_duration_s": self.solo_duration_s,
                "resolved_by": self.resolved_by}


@dataclass
class MissionPlan:
    status: MissionStatus
    message: str = ""
    method: str = ""
    robots: list[RobotPlan] = field(default_factory=list)
    conflicts: list[dict[str, Any]] = field(default_factory=list)
    baselines: dict[str, Any] = field(default_factory=dict)
    stats: dict[str, Any] = field(default_factory=dict)
    #: wall-clock seconds (route level, motion level, each method); not written to mission.json
    timings: dict[str, float] = field(default_factory=dict)
    mission: Any = None
    truss: Any = None
    time_s: float = 0.0

    @property
    def found(self) -> bool:
        return self.status is MissionStatus.FOUND

    @property
    def makespan(self) -> float:
        return max((r.end_s for r in self.robots), default=0.0)

    @property
    def sum_of_durations(self) -> float:
        return float(sum(r.end_s for r in self.robots))

    @property
    def lower_bound(self) -> float:
        return float(sum(r.solo_duration_s for r in self.robots))

    def to_dict(self, timings: bool = True) -> dict[str, Any]:
        """The plan as JSON data; ``timings=False`` leaves wall-clock times out (mission.json)."""
        d: dict[str, Any] = {"format": PLAN_FORMAT, "status": str(self.status), "message": self.message,
                             "method": self.method}
        if self.found:
            d |= {"makespan_s": self.makespan, "sum_of_durations_s": self.sum_of_durations,
                  "lower_bound_s": self.lower_bound,
                  "sum_over_lower_bound": self.sum_of_durations / self.lower_bound if self.lower_bound else None,
                  "robots": [r.to_dict() for r in self.robots]}
        d |= {"conflicts": self.conflicts, "baselines": self.baselines, "stats": self.stats}
        if timings:
            d["timings_s"] = self.timings
        return d

    def save(self, out_dir: str | Path) -> Path:
        """Write the self-contained folder (see the module docstring); returns mission.json's path."""
        from ..truss import save_truss

        if not self.found:
            raise ValueError("only a found plan can be saved")
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        truss_name = f"{self.truss.name or 'truss'}.json"
        truss_path = save_truss(self.truss, out / truss_name)
        files: dict[str, dict[str, str]] = {}
        for r in self.robots:
            assert r.trajectory is not None
            rdir = out / r.name
            rdir.mkdir(parents=True, exist_ok=True)
            tr = r.trajectory
            urdf = r.robot.write_urdf(rdir / f"{r.robot.spec.name}.urdf")
            src = getattr(r.robot.spec, "source", None)
            module = None
            if src is not None and Path(src).is_file():
                module = rdir / Path(src).name
                text = Path(src).read_text(encoding="utf-8")
                atomic_write_text(module, text)
            tr.truss_path, tr.robot_urdf_path, tr.robot_path = truss_path, urdf, module
            tr.save(rdir / "trajectory.json", rdir / "trajectory.csv")
            files[r.name] = {"trajectory": f"{r.name}/trajectory.json", "csv": f"{r.name}/trajectory.csv",
                             "urdf": f"{r.name}/{urdf.name}"} | ({"robot": f"{r.name}/{module.name}"} if module else {})
        d = self.to_dict(timings=False)
        d["truss"] = truss_name
        d["margin_m"] = float(self.mission.margin) if self.mission is not None else 0.005
        d["moving_obstacles"] = self._save_obstacles(out, truss_path)
        for rd in d["robots"]:
            rd["files"] = files[rd["name"]]
        path = out / "mission.json"
        atomic_write_text(path, json.dumps(d, indent=1, default=float) + "\n")
        return path

    def _save_obstacles(self, out: Path, truss_path: Path) -> list[dict[str, Any]]:
        """Keyframed obstacles inline; another robot's trajectory copied under obstacles/<name>/."""
        from ..motion import load_trajectory
        from ..robot import load_robot

        rows: list[dict[str, Any]] = []
        for ob in getattr(self.mission, "moving_obstacles", ()):
            if ob.trajectory is None:
                rows.append({"name": ob.name, "type": ob.shape, "dims": list(ob.dims),
                             "keyframes": [{"t": k.t, "center": list(k.center), "rpy_deg": list(k.rpy_deg)}
                                           for k in ob.keyframes]})
                continue
            tr = load_trajectory(ob.trajectory)
            robot = load_robot(tr.robot_path) if tr.robot_path is not None else load_robot("default")
            odir = out / "obstacles" / ob.name
            odir.mkdir(parents=True, exist_ok=True)
            tr.t = tr.t + ob.t_offset
            tr.swings = [sw | {"t_start": sw["t_start"] + ob.t_offset, "t_end": sw["t_end"] + ob.t_offset}
                         for sw in tr.swings]
            tr.grips = [g | {"t": g["t"] + ob.t_offset} for g in tr.grips]
            tr.robot_urdf_path = robot.write_urdf(odir / f"{robot.spec.name}.urdf")
            if tr.robot_path is not None:
                tr.robot_path = atomic_write_text(odir / Path(tr.robot_path).name,
                                                  Path(tr.robot_path).read_text(encoding="utf-8"))
            tr.truss_path = truss_path
            tr.save(odir / "trajectory.json")
            rows.append({"name": ob.name, "trajectory": f"obstacles/{ob.name}/trajectory.json"})
        return rows
