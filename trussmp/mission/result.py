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
import math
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
    #: executed task lists (trussmp.assembly.execute.TaskRun) when the robots carry tasks
    execution: Any = None
    #: a task mission that failed: the (robot, task index) whose motion or site was not found, if one is to blame
    failed_at: tuple[str, int] | None = None

    @property
    def found(self) -> bool:
        return self.status is MissionStatus.FOUND

    @property
    def makespan(self) -> float:
        return max((r.end_s for r in self.robots), default=0.0)

    @property
    def sum_of_durations(self) -> float:
        return math.fsum(r.end_s for r in self.robots)  # exactly rounded: the same in any listing order

    @property
    def lower_bound(self) -> float:
        return math.fsum(r.solo_duration_s for r in self.robots)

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
        if self.execution is not None:
            d |= self.execution.to_dict()
        if timings:
            d["timings_s"] = self.timings
        return d

    def save(self, out_dir: str | Path) -> Path:
        """Write the self-contained folder (see the module docstring) all at once; returns mission.json's path.

        Each robot's folder is a plan folder as ``trussmp plan`` writes it (:func:`trussmp.save_plan`);
        the whole mission folder is staged and put in place in one step, replacing a previous
        mission folder (one holding ``mission.json``) and nothing else.
        """
        from ..errors import OutputError
        from ..files import AtomicDirectory
        from ..planfolder import save_plan
        from ..truss import save_truss

        if not self.found:
            raise ValueError("only a found plan can be saved")
        if self.execution is not None:  # task lists: members, events, truss_after, held URDFs
            from ..assembly.taskfolder import save_task_folder

            return save_task_folder(self, out_dir)
        target = Path(out_dir).absolute()
        if target.exists() and (not target.is_dir() or (any(target.iterdir())
                                                        and not (target / "mission.json").is_file())):
            raise OutputError(f"output folder {out_dir}: exists and is not a mission folder (no mission.json)")
        with AtomicDirectory(target) as tmp:
            save_truss(self.truss, tmp / "truss.json")
            files: dict[str, dict[str, str]] = {}
            for r in self.robots:
                assert r.trajectory is not None
                folder = save_plan(r.trajectory, tmp / r.name, self.truss, r.robot)
                files[r.name] = {k: f"{r.name}/{Path(v).name}" for k, v in
                                 (("trajectory", folder.trajectory), ("csv", folder.csv), ("truss", folder.truss),
                                  ("urdf", folder.robot_urdf), ("robot", folder.robot)) if v is not None}
            d = self.to_dict(timings=False)
            d["truss"] = "truss.json"
            d["margin_m"] = float(self.mission.margin) if self.mission is not None else 0.005
            d["moving_obstacles"] = self._save_obstacles(tmp)
            for rd in d["robots"]:
                rd["files"] = files[rd["name"]]
            atomic_write_text(tmp / "mission.json", json.dumps(d, indent=1, default=float) + "\n")
        for r in self.robots:  # the trajectories now name the files in the final folder
            assert r.trajectory is not None
            for attr in ("truss_path", "robot_path", "robot_urdf_path"):
                p = getattr(r.trajectory, attr)
                if p is not None:
                    setattr(r.trajectory, attr, target / r.name / Path(p).name)
        return target / "mission.json"

    def _save_obstacles(self, out: Path) -> list[dict[str, Any]]:
        """Keyframed obstacles inline; another robot's trajectory as a plan folder under obstacles/<name>/."""
        from ..motion import load_trajectory
        from ..planfolder import save_plan
        from ..robot import load_robot
        from ..truss import load_truss

        rows: list[dict[str, Any]] = []
        for ob in getattr(self.mission, "moving_obstacles", ()):
            if ob.trajectory is None:
                rows.append({"name": ob.name, "type": ob.shape, "dims": list(ob.dims),
                             "keyframes": [{"t": k.t, "center": list(k.center), "rpy_deg": list(k.rpy_deg)}
                                           for k in ob.keyframes]})
                continue
            tr = load_trajectory(ob.trajectory)
            robot = load_robot(tr.robot_path) if tr.robot_path is not None else load_robot("default")
            truss = load_truss(tr.truss_path) if tr.truss_path is not None else self.truss
            tr.t = tr.t + ob.t_offset
            tr.swings = [sw | {"t_start": sw["t_start"] + ob.t_offset, "t_end": sw["t_end"] + ob.t_offset}
                         for sw in tr.swings]
            tr.grips = [g | {"t": g["t"] + ob.t_offset} for g in tr.grips]
            (out / "obstacles").mkdir(exist_ok=True)
            save_plan(tr, out / "obstacles" / ob.name, truss, robot)
            rows.append({"name": ob.name, "trajectory": f"obstacles/{ob.name}/trajectory.json"})
        return rows
