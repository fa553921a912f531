"""Robots' ordered task lists in a mission file: parse and validate (one-line errors naming the field).

A robot of a ``trussmp.mission/1`` file may carry ``tasks:``, an ordered list of

* ``{move: NODE}``: go to a ball head (as a mission's goal), empty-handed: before the arm tasks or
  between them (after a release or a handover);
* ``{pick: MEMBER, depot: NODE}``: take a member (a kind name, or a length in m) from the depot rack at NODE;
* ``{handover: ROBOT}``: give the held member to ROBOT, which must list ``{handover: THIS}`` too (both
  hold it at one instant, then the giver opens);
* ``{install: [A, B]}``: seat the held member between ball heads A and B;
* ``{release: true}``: open the gripper on the installed member;

each optionally with ``after: [ROBOT, INDEX]`` (this task starts only once task INDEX of ROBOT is done).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .stock import LENGTH_TOL_M, AssemblyInputError

KINDS = ("move", "pick", "handover", "install", "release")
#: a task list longer than this is refused (bounded input)
MAX_TASKS = 10_000


@dataclass(frozen=True)
class Task:
    kind: str
    node: int | None = None
    member: str | float | None = None
    between: tuple[int, int] | None = None
    partner: str | None = None
    after: tuple[str, int] | None = None


def _short(v: Any) -> str:
    s = repr(v)
    return s if len(s) <= 40 else s[:37] + "..."


def _int(v: Any, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise AssemblyInputError(f"{where}: expected a node id (integer), got {_short(v)}")
    return int(v)


def parse_tasks(value: Any, where: str) -> tuple[Task, ...]:
    """One robot's ``tasks`` list, checked for shape and holding order (pick before install, ...)."""
    if not isinstance(value, list):
        raise AssemblyInputError(f"{where}: expected a list of tasks")
    if len(value) > MAX_TASKS:
        raise AssemblyInputError(f"{where}: {len(value)} tasks, at most {MAX_TASKS}")
    out = []
    holding = False
    for i, d in enumerate(value):
        w = f"{where}[{i}]"
        if not isinstance(d, dict):
            raise AssemblyInputError(f"{w}: expected an object such as {{move: 5}}")
        kinds = [k for k in KINDS if k in d]
        if len(kinds) != 1:
            raise AssemblyInputError(f"{w}: expected exactly one of {', '.join(KINDS)}")
        kind = kinds[0]
        allowed = {kind, "after"} | ({"depot"} if kind == "pick" else set())
        extra = sorted(str(k) for k in d if k not in allowed)
        if extra:
            raise AssemblyInputError(f"{w}: unknown field {extra[0][:30]!r} for a {kind} task")
        after = None
        if "after" in d:
            a = d["after"]
            if not (isinstance(a, list) and len(a) == 2 and isinstance(a[0], str) and isinstance(a[1], int)
                    and not isinstance(a[1], bool) and a[1] >= 0):
                raise AssemblyInputError(f"{w}.after: expected [robot name, task index], got {_short(a)}")
            after = (a[0], int(a[1]))
        v = d[kind]
        if kind == "move":
            out.append(Task(kind, node=_int(v, f"{w}.move"), after=after))
        elif kind == "pick":
            if holding:
                raise AssemblyInputError(f"{w}.pick: the robot already holds a member")
            if isinstance(v, bool) or not isinstance(v, (str, int, float)) or (isinstance(v, str) and not v) or (
                    not isinstance(v, str) and not (math.isfinite(v) and v > 0)):
                raise AssemblyInputError(f"{w}.pick: expected a member kind name or a length (m), got {_short(v)}")
            if "depot" not in d:
                raise AssemblyInputError(f"{w}.depot: missing field")
            out.append(Task(kind, node=_int(d["depot"], f"{w}.depot"), member=v, after=after))
            holding = True
        elif kind == "handover":
            if not isinstance(v, str) or not v:
                raise AssemblyInputError(f"{w}.handover: expected a robot name, got {_short(v)}")
            out.append(Task(kind, partner=v, after=after))
            holding = not holding
        elif kind == "install":
            if not holding:
                raise AssemblyInputError(f"{w}.install: the robot holds no member (pick or take one first)")
            if not isinstance(v, list) or len(v) != 2:
                raise AssemblyInputError(f"{w}.install: expected [A, B], got {_short(v)}")
            a, b = _int(v[0], f"{w}.install[0]"), _int(v[1], f"{w}.install[1]")
            if a == b:
                raise AssemblyInputError(f"{w}.install: both ends are node {a}")
            out.append(Task(kind, between=(a, b), after=after))
        else:
            if v is not True:
                raise AssemblyInputError(f"{w}.release: expected true")
            if not out or out[-1].kind != "install":
                raise AssemblyInputError(f"{w}.release: follows no install")
            out.append(Task(kind, after=after))
            holding = False
    return tuple(out)


def check_task_lists(tasks: dict[str, tuple[Task, ...]], xyz: dict[int, Any], kinds: dict[str, float],
                     where: str = "robots") -> None:
    """Cross-checks: nodes known, dependencies and handover partners exist, each install spans its member.

    ``xyz``: node id -> position (m) of the target (new ball heads included); ``kinds``: member kind -> length.
    """
    import numpy as np

    for r, ts in tasks.items():
        held: float | None = None
        for i, t in enumerate(ts):
            w = f"{where}.{r}.tasks[{i}]"
            for n in ([t.node] if t.node is not None else []) + list(t.between or ()):
                if n not in xyz:
                    raise AssemblyInputError(f"{w}: unknown node {n}")
            if t.after is not None:
                rob, k = t.after
                if rob not in tasks or k >= len(tasks[rob]):
                    raise AssemblyInputError(f"{w}.after: no task {k} of robot {rob[:30]!r}")
            if t.kind == "pick":
                if isinstance(t.member, str):
                    if t.member not in kinds:
                        raise AssemblyInputError(f"{w}.pick: unknown member kind {t.member[:30]!r}")
                    held = kinds[t.member]
                else:
                    held = float(t.member)  # type: ignore[arg-type]
            elif t.kind == "handover":
                if t.partner not in tasks or t.partner == r:
                    raise AssemblyInputError(f"{w}.handover: no other robot named {str(t.partner)[:30]!r}")
                if not any(u.kind == "handover" and u.partner == r for u in tasks[t.partner]):
                    raise AssemblyInputError(f"{w}.handover: robot {t.partner[:30]!r} lists no handover "
                                             f"with {r[:30]!r}")
                held = None  # given away, or taken from the partner (whose pick this list does not follow)
            elif t.kind == "install" and t.between is not None:
                a, b = t.between
                d = float(np.linalg.norm(np.asarray(xyz[a]) - np.asarray(xyz[b])))
                if held is not None and abs(d - held) > LENGTH_TOL_M:
                    raise AssemblyInputError(f"{w}.install: nodes {a} and {b} are {d:.4f} m apart, the member is "
                                             f"{held:.4f} m long")


def plan_tasks_as_lists(tasks: dict[str, list[dict[str, Any]]]) -> dict[str, list[dict[str, Any]]]:
    """An assembly plan's timed tasks (``AssemblyPlan.tasks``) in the mission file's task vocabulary."""
    out: dict[str, list[dict[str, Any]]] = {}
    for r, ts in tasks.items():
        lst: list[dict[str, Any]] = []
        for t in ts:
            if t["task"] == "move":
                lst.append({"move": t["nodes"][-1]})
            elif t["task"] == "pick":
                lst.append({"pick": t["member"], "depot": t["depot"]})
            elif t["task"] == "install":
                lst.append({"install": list(t["between"])})
            elif t["task"] == "release":
                lst.append({"release": True})
        out[r] = lst
    return out
