"""The order in which a mission's task lists run, and each member's life, worked out before any motion.

Robots run their tasks in list order on one clock; a task waits for its ``after`` dependency, a
handover for its partner to reach the matching handover (the robot holding the member gives it).
Leading ``move`` tasks are walked first (:mod:`trussmp.assembly.moves`); a move after an arm task
is refused. Arm motions are planned one at a time (the other robots docked and still), so the order is a
sequence of steps: the runnable task of the first robot in canonical order (start node, then
name) goes next. A set of lists in which no task can run is bad input (they wait on each other).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from .member import Member, check_holdable
from .stock import AssemblyInputError
from .tasks import Task


@dataclass
class Step:
    kind: str  # pick | handover | install | release
    robot: str  # the robot acting (the giver of a handover)
    index: int  # its task index
    member: str
    other: str | None = None  # the taker of a handover
    other_index: int | None = None


@dataclass
class MemberLife:
    member: Member
    depot: int
    picker: str
    handovers: list[tuple[str, str]] = field(default_factory=list)  # (giver, taker)
    installer: str | None = None
    ends: tuple[int, int] | None = None


def leading_moves(ts: tuple[Task, ...]) -> list[int]:
    """The nodes of the ``move`` tasks a list starts with."""
    out = []
    for t in ts:
        if t.kind != "move":
            break
        assert t.node is not None
        out.append(t.node)
    return out


def _where(r: str, i: int) -> str:
    return f"robots.{r[:30]}.tasks[{i}]"


def schedule(tasks: dict[str, tuple[Task, ...]], order: list[str], truss: Any, specs: dict[str, Any],
             free: dict[str, str], stands: dict[str, int]) -> tuple[list[Step], dict[str, MemberLife]]:
    """Steps in execution order and the members' lives; raises :class:`AssemblyInputError` on bad input.

    ``order``: robot names in canonical order; ``specs``: robot name -> RobotSpec (for what its free
    gripper ``free[name]`` can hold); ``stands``: the node each robot stands on.
    """
    ptr = {r: 0 for r in tasks}
    done: set[tuple[str, int]] = set()  # tasks carried out
    holding: dict[str, str | None] = {r: None for r in tasks}
    lives: dict[str, MemberLife] = {}
    steps: list[Step] = []
    for r, ts in tasks.items():
        held = False
        lead = leading_moves(ts)
        for i, t in enumerate(ts):
            if t.kind == "move" and held:
                raise AssemblyInputError(f"{_where(r, i)}.move: the robot holds a member, and a biped steps with "
                                         "both grippers")
            if t.kind == "move" and i >= len(lead):
                raise AssemblyInputError(f"{_where(r, i)}.move: route moves are executed only before a robot's "
                                         "arm tasks")
            if t.kind == "move" and t.after is not None:
                raise AssemblyInputError(f"{_where(r, i)}.after: moves run before every arm task and wait for none")
            held = {"pick": True, "handover": not held, "release": False}.get(t.kind, held)
        for i in range(len(lead)):  # walked before the arm tasks (trussmp.assembly.moves)
            done.add((r, i))
        ptr[r] = len(lead)

    def ready(r: str) -> bool:
        t = tasks[r][ptr[r]]
        return t.after is None or t.after in done

    total = sum(len(ts) for ts in tasks.values())
    while len(done) < total:
        progressed = False
        for r in order:
            if ptr[r] >= len(tasks[r]) or not ready(r):
                continue
            i = ptr[r]
            t = tasks[r][i]
            if t.kind == "handover":
                p = t.partner
                assert p is not None
                if ptr[p] >= len(tasks[p]) or not ready(p):
                    continue
                u = tasks[p][ptr[p]]
                if u.kind != "handover" or u.partner != r:
                    continue
                giver, taker = (r, p) if holding[r] is not None else (p, r)
                gi, ti = (i, ptr[p]) if giver == r else (ptr[p], i)
                if holding[giver] is None or holding[taker] is not None:
                    raise AssemblyInputError(f"{_where(r, i)}.handover: exactly one of {r[:30]!r} and {p[:30]!r} "
                                             "must hold a member")
                mname = holding[giver]
                assert mname is not None
                life = lives[mname]
                check_holdable(life.member, specs[taker], free[taker])
                life.handovers.append((giver, taker))
                steps.append(Step("handover", giver, gi, mname, taker, ti))
                holding[taker], holding[giver] = mname, None
                for x, k in ((giver, gi), (taker, ti)):
                    done.add((x, k))
                    ptr[x] += 1
                progressed = True
                break
            if t.kind == "pick":
                assert t.node is not None
                if isinstance(t.member, str):
                    raise AssemblyInputError(f"{_where(r, i)}.pick: member kinds are named by the assembly planner "
                                             "only; give the member's length in m")
                mname = f"m{len(lives) + 1}"
                m = Member(mname, float(t.member), radius=truss.strut_radius,  # type: ignore[arg-type]
                           seat_radius=truss.node_radius)
                check_holdable(m, specs[r], free[r])
                lives[mname] = MemberLife(m, t.node, r)
                holding[r] = mname
            elif t.kind == "install":
                mname = holding[r]
                assert mname is not None and t.between is not None
                life = lives[mname]
                for n in t.between:
                    if n == stands[r]:
                        raise AssemblyInputError(f"{_where(r, i)}.install: the robot stands on node {n}")
                life.installer, life.ends = r, t.between
            else:  # release
                mname = holding[r]
                assert mname is not None
                holding[r] = None
            steps.append(Step(t.kind, r, i, mname))
            done.add((r, i))
            ptr[r] += 1
            progressed = True
            break
        if not progressed:
            r = next(x for x in order if ptr[x] < len(tasks[x]))
            raise AssemblyInputError(f"{_where(r, ptr[r])}: no task can run (the task lists wait on each other)")
    for name, life in lives.items():
        if life.installer is None:
            raise AssemblyInputError(f"robots.{life.picker[:30]}: member {name} (picked at node {life.depot}) is "
                                     "never installed")
    return steps, lives


__all__ = ["MemberLife", "Step", "schedule"]
