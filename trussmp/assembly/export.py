"""An assembly plan as a mission file (``trussmp.mission/1`` with task lists) that ``trussmp mission`` executes.

The relay plan's timed tasks become each robot's ordered ``tasks:`` list in the task vocabulary of
:mod:`trussmp.assembly.tasks`:

* a walk -> ``{move: NODE}`` (the executor plans its own route to the node);
* a pick -> ``{pick: LENGTH, depot: NODE}`` (the member's length in m: the executor names members by length);
* a handover -> ``{handover: PARTNER}`` on both robots' lists;
* an install -> ``{install: [A, B]}``, then ``{release: true}``.

Order: every robot's list is in the plan's time order; a pick or an install gets ``after: [ROBOT, INDEX]``,
the pick or install of another robot that starts last before it in the plan (so the executor, which
plays one arm task at a time, keeps the plan's order of picks at the one rack and of installs, which a
member bringing a ball head needs). A pick whose member's robots walk after an arm task before their
part in it counts as starting when the last such walk ends: the executor starts a member's life only
then (where each robot stands must be known), so an ``after`` on such a pick from a task the walking
robot must do before its walk would wait forever; a move to a node another robot leaves earlier in the plan gets
``after`` that robot's move away (the latest such), so that the executor, which plays the lists in its own
order, never walks a robot onto a ball head still gripped; handovers synchronise by themselves.

The mission's truss is the starting structure. A member that brings a new ball head has no task in
this vocabulary (an install is between two ball heads in place): those ball heads are written into
the mission's truss from the start (``ball_heads_in_advance`` in the plan's ``export`` record), which
the executor then sees as ball heads without struts before their member arrives. A plan whose members
all join ball heads in place is exported exactly.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..truss import Truss

MISSION_FILE = "mission.yaml"
TRUSS_FILE = "mission_truss.json"


def mission_truss(start: Truss, target: Truss, installs: list[Any]) -> tuple[Truss, list[int]]:
    """The truss the exported mission plans on: the start plus every ball head the installs bring (no struts)."""
    have = set(start.node_ids.tolist())
    brought = sorted({int(i.new_node) for i in installs if i.new_node is not None} - have)
    ids = np.array(sorted(have | set(brought)), dtype=np.int64)
    t = Truss(ids, target.xyz[target.indices(ids)], start.struts.copy(), target.node_radius, target.strut_radius,
              target.obstacles, frozenset(b for b in target.blocked_nodes if b in set(ids.tolist())),
              name=f"{start.name}_mission", units=target.units, note=target.note)
    return t, brought


def _pick_time(tasks: dict[str, list[dict[str, Any]]], picker: str, pick: dict[str, Any]) -> float:
    """When the executor can play ``pick``: its start in the plan, or the end of the latest walk after an arm
    task that one of its member's robots makes before its part in the member, if later (the executor starts a
    member's life only once those walks are done: :func:`trussmp.assembly.schedule.schedule`)."""
    ends = sorted(int(x) for x in pick["between"])
    at = float(pick["t"][0])
    for r, ts in tasks.items():
        part = next((i for i, t in enumerate(ts) if t["task"] in ("handover", "install") and
                     sorted(int(x) for x in t["between"]) == ends), None)
        if r == picker or part is None:
            continue
        armed = False  # moves before the robot's first arm task are walked first, before every step
        for t in ts[:part]:
            armed = armed or t["task"] != "move"
            if armed and t["task"] == "move":
                at = max(at, float(t["t"][1]))
    return at


def task_lists(plan: Any) -> dict[str, list[dict[str, Any]]]:
    """Each robot's tasks in the mission file's vocabulary, with ``after`` dependencies (module docstring)."""
    out: dict[str, list[dict[str, Any]]] = {r: [] for r in plan.tasks}
    arm: list[tuple[float, int, str, int]] = []  # (start, order, robot, index) of picks and installs
    moves: list[tuple[float, float, int, int, str, int]] = []  # (start, end, from, to, robot, index)
    seq = 0
    for r, ts in plan.tasks.items():
        for t in ts:
            k = t["task"]
            if k == "move":
                out[r].append({"move": int(t["nodes"][-1])})
            elif k == "pick":
                out[r].append({"pick": round(float(t["length"]), 6), "depot": int(t["depot"])})
            elif k == "handover":
                out[r].append({"handover": t["partner"]})
            elif k == "install":
                out[r].append({"install": [int(x) for x in t["between"]]})
            elif k == "release":
                out[r].append({"release": True})
            else:  # pragma: no cover - the planner writes no other kind
                raise ValueError(f"unknown task kind {k!r}")
            if k == "pick":
                arm.append((_pick_time(plan.tasks, r, t), seq, r, len(out[r]) - 1))
            elif k == "install":
                arm.append((float(t["t"][0]), seq, r, len(out[r]) - 1))
            if k == "move":
                moves.append((float(t["t"][0]), float(t["t"][1]), int(t["nodes"][0]), int(t["nodes"][-1]), r,
                              len(out[r]) - 1))
            seq += 1
    for _t0, t1, _a, b, r, i in moves:  # wait for the robot that leaves the node first (module docstring)
        away = [(u0, u1, r2, i2) for u0, u1, a2, _b2, r2, i2 in moves
                if a2 == b and r2 != r and u1 <= t1 + 1e-9 and u0 < t1 - 1e-9]
        if away:
            _u0, _u1, r2, i2 = max(away, key=lambda m: (m[0], m[1], m[2], m[3]))
            out[r][i]["after"] = [r2, i2]
    arm.sort()
    for j, (t0, _s, r, i) in enumerate(arm):
        for t1, _s1, r1, i1 in reversed(arm[:j]):
            if t1 < t0 - 1e-9 and r1 != r:
                out[r][i]["after"] = [r1, i1]
                break
            if t1 < t0 - 1e-9:  # its own earlier task comes first anyway (list order)
                break
    return out


def mission_document(plan: Any, starts: dict[str, int], robot: str, seed: int = 1,
                     rack_offset: tuple[float, float, float] | None = None) -> dict[str, Any]:
    """The ``trussmp.mission/1`` document (``robot``: ``default`` or the module file's name in the folder;
    ``rack_offset``: written when it is not the executor's default)."""
    from .execute import TaskOptions

    lists = task_lists(plan)
    options: dict[str, Any] = {"handover_samples": 60}
    if rack_offset is not None and not np.allclose(rack_offset, TaskOptions().depot_offset, atol=1e-12):
        options["rack_offset"] = [round(float(x), 9) for x in rack_offset]
    return {"format": "trussmp.mission/1", "name": "assembly", "truss": TRUSS_FILE, "seed": seed,
            "robots": [{"name": r, "robot": robot, "start": int(starts[r]), "holding": "A", "tasks": lists[r]}
                       for r in plan.robots if lists.get(r)],
            "options": options}


def rack_offset_of(plan: Any, truss: Truss, depot: int) -> tuple[float, float, float] | None:
    """The rack's offset from the depot node's centre that the relay plan assumed (None: not a relay plan)."""
    if plan.ranges is None:
        return None
    x, y, z = np.asarray(plan.ranges.rack, float) - truss.xyz[truss.index(depot)]
    return float(x), float(y), float(z)


def mission_yaml(doc: dict[str, Any]) -> str:
    """The mission document as YAML, one task per line (``- {pick: 0.99144, depot: 6, after: [r2, 3]}``)."""
    import json
    import re

    def flow(v: Any) -> str:
        if isinstance(v, dict):
            return "{" + ", ".join(f"{k}: {flow(x)}" for k, x in v.items()) + "}"
        if isinstance(v, list):
            return "[" + ", ".join(flow(x) for x in v) + "]"
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str) and re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.-]*", v) and v.lower() not in _YAML_WORDS:
            return v
        return json.dumps(v)

    lines = ["# The assembly plan's task lists as a mission: trussmp mission mission.yaml --out DIR",
             "# (written by trussmp assemble; docs/assembly-planning.md, \"Executable task lists\")"]
    for k, v in doc.items():
        if k != "robots":
            lines.append(f"{k}: {flow(v)}")
    lines.append("robots:")
    for r in doc["robots"]:
        lines.append(f"  - name: {flow(r['name'])}")
        for k in ("robot", "start", "holding"):
            lines.append(f"    {k}: {flow(r[k])}")
        lines.append("    tasks:")
        lines += [f"      - {flow(t)}" for t in r["tasks"]]
    return "\n".join(lines) + "\n"


def write_mission(folder: Path, plan: Any, problem: Any, seed: int = 1) -> dict[str, Any]:
    """Write ``mission.yaml``, its truss and (for a robot module file) a copy of it into ``folder``;
    returns the ``export`` record for assembly.json."""
    import shutil

    from ..files import atomic_write_text
    from ..truss import save_truss

    truss, brought = mission_truss(problem.start, problem.target, plan.installs)
    save_truss(truss, folder / TRUSS_FILE)
    robot = "default"
    if problem.robot != "default":
        robot = Path(problem.robot).name
        shutil.copyfile(problem.robot, folder / robot)
    starts = dict(zip(plan.robots, problem.robot_starts, strict=True))
    offset = rack_offset_of(plan, truss, problem.depot.node)
    doc = mission_document(plan, starts, robot, seed, offset)
    atomic_write_text(folder / MISSION_FILE, mission_yaml(doc))
    lists = {r["name"]: r["tasks"] for r in doc["robots"]}
    late = sorted(r for r, ts in lists.items() if any("move" in t and any("move" not in u for u in ts[:i])
                                                      for i, t in enumerate(ts)))
    return {"mission": MISSION_FILE, "truss": TRUSS_FILE, "ball_heads_in_advance": brought,
            "rack_slots": rack_slots(doc, truss, problem, offset),
            "robots_moving_after_arm_tasks": late,
            "robots_without_tasks": sorted(r for r in plan.robots if r not in lists)}


#: plain words a YAML 1.1 reader takes for a boolean or null, in any case: quoted when they are names
_YAML_WORDS = frozenset({"true", "false", "yes", "no", "on", "off", "y", "n", "null"})

#: the collision margin of the exported mission (the mission format's default; the rack slots are spaced for it)
MISSION_MARGIN = 0.005


def rack_slots(doc: dict[str, Any], truss: Any, problem: Any,
               rack_offset: tuple[float, float, float] | None = None) -> list[dict[str, Any]]:
    """Where the executor racks each member the file's picks take (docs/assembly.md, "Rack slots"): per pick in
    the executor's order of lives at each depot, its slot, the slot's centre and its distance from the picker's
    stand (the route level's pick range is measured to slot 0, the rack pose)."""
    import numpy as np

    from ..robot import load_robot
    from .execute import TaskOptions
    from .member import Member
    from .rack import rack_layout, rack_spacing

    robot = load_robot(problem.robot)
    jaw = max(float(c.radius) for c in (robot.spec.modules[0], robot.spec.modules[-1]))
    spacing = rack_spacing(truss.strut_radius, jaw, MISSION_MARGIN)
    picks = [(r["name"], i, t) for r in doc["robots"] for i, t in enumerate(r["tasks"]) if "pick" in t]
    order = list(_pick_order(doc, picks, truss, robot.spec))
    off = TaskOptions().depot_offset if rack_offset is None else rack_offset
    places: dict[tuple[str, int], tuple[int, Any]] = {}
    planned = tuple(sorted({(min(int(x) for x in t["install"]), max(int(x) for x in t["install"]))
                            for r in doc["robots"] for t in r["tasks"] if "install" in t}))
    for d in sorted({int(t["depot"]) for _n, _i, t in order}):
        mine = [(n, i, t) for n, i, t in order if int(t["depot"]) == d]
        members = [Member("m", float(t["pick"]), radius=truss.strut_radius, seat_radius=truss.node_radius)
                   for _n, _i, t in mine]
        got = rack_layout(truss, d, off, spacing, members, planned)
        places |= {(n, i): jp for (n, i, _t), jp in zip(mine, got)}  # as the executor racks them
    out = []
    for name, i, t in order:
        k, P = places[(name, i)]
        c = P[:3, 3]
        stand = truss.xyz[truss.index(_stand(doc, name, i))]
        out.append({"robot": name, "task": i, "depot": t["depot"], "slot": k,
                    "centre_m": [round(float(x), 6) for x in c],
                    "from_stand_m": round(float(np.linalg.norm(c - stand)), 6)})
    return out


def _stand(doc: dict[str, Any], name: str, i: int) -> int:
    r = next(x for x in doc["robots"] if x["name"] == name)
    at = int(r["start"])
    for t in r["tasks"][:i]:
        at = int(t["move"]) if "move" in t else at
    return at


def _pick_order(doc: dict[str, Any], picks: list, truss: Any, spec: Any) -> list:
    """The picks in the order the executor plays them (trussmp.assembly.schedule over the file's lists)."""
    from .schedule import schedule
    from .tasks import parse_tasks

    lists = {r["name"]: parse_tasks(r["tasks"], f"robots.{r['name']}") for r in doc["robots"]}
    robots = [r["name"] for r in sorted(doc["robots"], key=lambda r: (r["start"], r["name"]))]
    free = {r["name"]: "B" if r.get("holding", "A") == "A" else "A" for r in doc["robots"]}
    steps, _ = schedule(lists, robots, truss, dict.fromkeys(lists, spec), free,
                        {r["name"]: int(r["start"]) for r in doc["robots"]})
    by = {(name, i): (name, i, t) for name, i, t in picks}
    return [by[(s.robot, s.index)] for s in steps if s.kind == "pick"]


__all__ = ["MISSION_FILE", "MISSION_MARGIN", "TRUSS_FILE", "mission_document", "mission_truss", "mission_yaml",
           "rack_slots", "task_lists", "write_mission"]
