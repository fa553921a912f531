"""Assembly plans whose task lists execute as joint motions: plan, execute, ban what failed, plan again.

The sequence planner (:func:`trussmp.assembly.sequence.plan_assembly`) chooses a relay's stands by
route-level ranges calibrated against the joint level; a stand in range can still be unworkable (a
strut beside it in the way of the swing to the pre-insertion pose, a grasp the rack slot denies).
:func:`plan_build` closes the loop with the task executor (:func:`trussmp.assembly.taskplan.plan_task_mission`):

1. plan the build with the bans so far (``AssemblyOptions.avoid``);
2. export its task lists (:mod:`trussmp.assembly.export`) and execute them;
3. ``FOUND``: done. ``NO_MOTION`` with the (robot, task index) whose motion or site was not found: the
   plan's task there names the member and the stand to ban -- a pick: the picker's stand; a handover:
   the giver's and taker's stands; an install or the release after it: the installer's stand; a walk:
   the stand of the robot's next arm task -- and the next round plans again.

The budget is a count of executions (``rounds``), so the same inputs give the same rounds, bans and
bytes on a busy machine as on an idle one. A build with no ban left to try, or whose route level
refuses members once stands are banned, ends with that status and every round's record.
"""

from __future__ import annotations

import logging
import tempfile
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from .sequence import FOUND, PARTIAL, AssemblyOptions, AssemblyPlan, plan_assembly
from .stock import AssemblyInputError

logger = logging.getLogger(__name__)

#: executions of the exported task lists a build may spend (the default of ``plan_build``)
DEFAULT_ROUNDS = 8
#: solved sites the executor tries per life in a round (``TaskOptions.site_attempts``): fewer than a lone
#: mission's 8, the rounds themselves trying other stands
SITE_ATTEMPTS = 3


@dataclass
class Build:
    """``status``: FOUND (every planned member installed by the executed motions), PARTIAL (the route
    level installs a subset, executed), NO_MOTION (no round's task lists executed), NO_PLAN (the route
    level found nothing); ``plan``: the last round's assembly plan; ``motion``: its executed mission
    (:class:`~trussmp.mission.result.MissionPlan`, found or not); ``rounds``: one record per execution."""

    status: str
    reason: str
    plan: AssemblyPlan
    motion: Any = None
    rounds: list[dict[str, Any]] = field(default_factory=list)
    avoid: tuple[tuple[int, int, str, int, int], ...] = ()
    #: the executed round's mission folder (removed when the build is): its robot files are read on saving
    folder: Any = None

    @property
    def found(self) -> bool:
        return self.status == FOUND

    def record(self) -> dict[str, Any]:
        """The ``execution`` record of assembly.json."""
        return {"status": self.status, "reason": self.reason, "rounds": self.rounds,
                "avoid": [[a, b, role, s1, s2] for a, b, role, s1, s2 in self.avoid]}


def blame(plan: AssemblyPlan, robot: str, index: int) -> tuple[int, int, str, int, int] | None:
    """The ban for a failure at ``plan.tasks[robot][index]`` (module docstring), or None."""
    ts = plan.tasks.get(robot, [])
    if not 0 <= index < len(ts):
        return None
    t = ts[index]
    if t["task"] == "move":  # the walk to the stand of its next arm task
        t = next((u for u in ts[index + 1:] if u["task"] != "move"), t)
    if t["task"] == "release":  # backing off the member it installed
        t = next((u for u in reversed(ts[:index]) if u["task"] == "install"), t)
    if t["task"] not in ("pick", "handover", "install"):
        return None
    a, b = sorted(int(x) for x in t["between"])
    s = int(t["stand"])
    if t["task"] != "handover":
        return a, b, t["task"], s, s
    mate = next((u for u in plan.tasks.get(t["partner"], []) if u["task"] == "handover"
                 and u["partner"] == robot and sorted(u["between"]) == [a, b]), None)
    if mate is None:
        return None
    giver, taker = (s, int(mate["stand"])) if t["role"] == "give" else (int(mate["stand"]), s)
    return a, b, "handover", giver, taker


def plan_build(problem: Any, options: AssemblyOptions | None = None, rounds: int = DEFAULT_ROUNDS,
               seed: int = 1, task_options: Any = None) -> Build:
    """Plan an assembly whose exported task lists the executor carries out (module docstring)."""
    from ..mission.format import load_mission
    from .execute import TaskOptions
    from .export import write_mission
    from .taskplan import plan_task_mission

    o = options or AssemblyOptions()
    if o.carry != "relay":
        raise AssemblyInputError("plan_build: only relay plans have task lists to execute (carry relay)")
    if isinstance(rounds, bool) or not isinstance(rounds, int) or not 1 <= rounds <= 1000:
        raise ValueError(f"rounds: expected 1 to 1000 executions, got {rounds!r}"[:100])
    avoid = tuple(o.avoid)
    log: list[dict[str, Any]] = []
    plan = plan_assembly(problem, replace(o, avoid=avoid))
    for k in range(rounds):
        if k:
            plan = plan_assembly(problem, replace(o, avoid=avoid))
        if plan.status not in (FOUND, PARTIAL) or not plan.installs:
            why = "the route level plans nothing" + (" once the stands above are banned" if avoid else "")
            return Build("NO_PLAN", f"{why}: {plan.reason}", plan, None, log, avoid)
        # the round's mission folder: kept with an executed build (its robot files are read when it is saved)
        folder = tempfile.TemporaryDirectory(prefix="trussmp-build-")
        motion: Any = None
        try:
            write_mission(Path(folder.name), plan, problem, seed)
            mission = load_mission(Path(folder.name) / "mission.yaml")
            topts = TaskOptions.of(mission, site_attempts=SITE_ATTEMPTS) if task_options is None else \
                replace(task_options, depot_offset=TaskOptions.of(mission).depot_offset)  # the plan's rack
            motion = plan_task_mission(mission, seed, topts)
        except AssemblyInputError as exc:  # the plan's own task lists refused: a status, not the user's input
            why = f"round {k + 1}: the executor refuses the exported task lists: {str(exc)[:300]}"
            log.append({"round": k + 1, "installs": len(plan.installs), "makespan_s": round(plan.makespan, 6),
                        "executed": False, "message": why[:300]})
            return Build("NO_MOTION", why, plan, None, log, avoid)
        finally:
            if motion is None or not motion.found:
                folder.cleanup()
        entry: dict[str, Any] = {"round": k + 1, "installs": len(plan.installs), "makespan_s": round(plan.makespan, 6),
                                 "executed": motion.found}
        log.append(entry)
        logger.info("round %d: %d installs, %s", k + 1, len(plan.installs), "executed" if motion.found
                    else motion.message[:200])
        if motion.found:
            entry["motion_makespan_s"] = round(motion.makespan, 6)
            return Build(plan.status, plan.reason, plan, motion, log, avoid, folder)
        entry["message"] = motion.message[:300]
        ban = None if motion.failed_at is None else blame(plan, *motion.failed_at)
        if ban is None or ban in avoid:  # a repeated ban would be a ban the route level did not honour
            why = "no task of the plan to blame" if ban is None else f"the ban {list(ban)} did not take effect"
            return Build("NO_MOTION", f"round {k + 1}: {motion.message[:300]} ({why})", plan, motion, log, avoid)
        entry["ban"] = list(ban)
        avoid = (*avoid, ban)
    return Build("NO_MOTION", f"{rounds} rounds spent; the last: {log[-1].get('message', '')}", plan, motion, log,
                 avoid)


__all__ = ["DEFAULT_ROUNDS", "Build", "blame", "plan_build"]
