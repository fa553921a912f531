"""The order in which a mission's task lists run, and each member's life, worked out before any motion.

Robots run their tasks in list order on one clock; a task waits for its ``after`` dependency, a
handover for its partner to reach the matching handover (the robot holding the member gives it).
Leading ``move`` tasks are walked first (:mod:`trussmp.assembly.moves`); moves after an arm task are
walks among the steps (a run of consecutive moves is one walk). Motions are planned one at a time
(the other robots docked and still), so the order is a sequence of steps: the runnable task of the
first robot in canonical order (start node, then name) goes next, except that a member's pick waits
for every walk its life's robots make before their part in it (each robot has one stand per life,
known when the life is solved). A set of lists in which no task can run is bad input (they wait on
each other).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from .member import Member, check_holdable
from .stock import AssemblyInputError
from .tasks import Task


@dataclass
class Step:
    kind: str  # walk | pick | handover | install | release
    robot: str  # the robot acting (the giver of a handover)
    index: int  # its task index (a walk: of its first move)
    member: str
    other: str | None = None  # the taker of a handover
    other_index: int | None = None
    nodes: tuple[int, ...] = ()  # a walk: the nodes of its moves, in order
    #: a re-docking walk (trussmp.assembly.redock): the approach (world, unit) its last landing docks with
    land: tuple[float, float, float] | None = None


@dataclass
class MemberLife:
    member: Member
    depot: int
    picker: str
    handovers: list[tuple[str, str]] = field(default_factory=list)  # (giver, taker)
    installer: str | None = None
    ends: tuple[int, int] | None = None
    #: (robot, task index) of every task of this life: the pick, both sides of each handover, the install
    roles: list[tuple[str, int]] = field(default_factory=list)
    #: robot -> the node it stands on for its tasks of this life (its latest move before them, or its start)
    stands: dict[str, int] = field(default_factory=dict)
    #: some robot of this life walks after an arm task before its part in it: the life is solved when
    #: it is picked, from where the robots then stand (trussmp.assembly.taskplan)
    after_walk: bool = False


def leading_moves(ts: tuple[Task, ...]) -> list[int]:
    """The nodes of the ``move`` tasks a list starts with, up to the first that waits for another task
    (that one and the moves after it are walks among the steps)."""
    out = []
    for t in ts:
        if t.kind != "move" or t.after is not None:
            break
        assert t.node is not None
        out.append(t.node)
    return out


def _where(r: str, i: int) -> str:
    return f"robots.{r[:30]}.tasks[{i}]"


def stands_of(ts: tuple[Task, ...], start: int) -> list[int]:
    """The node the robot stands on for each of its tasks: its latest move's node before it, or its start
    (a move's own entry: the node it walks to)."""
    out, at = [], start
    for t in ts:
        if t.kind == "move":
            assert t.node is not None
            at = t.node
        out.append(at)
    return out


def _walk_runs(ts: tuple[Task, ...], lead: int) -> dict[int, list[int]]:
    """Moves after the leading ones, grouped into walks: first index -> the indices of its moves (a run of
    consecutive moves; a move that waits for another task starts a walk of its own)."""
    runs: dict[int, list[int]] = {}
    cur: list[int] | None = None
    for i, t in enumerate(ts):
        if i < lead or t.kind != "move":
            cur = None
            continue
        if cur is None or t.after is not None:
            cur = runs.setdefault(i, [])
        cur.append(i)
    return runs


def schedule(tasks: dict[str, tuple[Task, ...]], order: list[str], truss: Any, specs: dict[str, Any],
             free: dict[str, str], starts: dict[str, int]) -> tuple[list[Step], dict[str, MemberLife]]:
    """Steps in execution order and the members' lives; raises :class:`AssemblyInputError` on bad input.

    ``order``: robot names in canonical order; ``specs``: robot name -> RobotSpec (for what its free
    gripper ``free[name]`` can hold); ``starts``: the node each robot starts on.

    A walk (moves after an arm task) is a step among the arm tasks. The steps of a member's life
    start (its pick) only once every walk its robots make before their part in it is done, so that
    where each robot stands for the life is known when the life is solved.
    """
    for r, ts in tasks.items():
        held = False
        for i, t in enumerate(ts):
            if t.kind == "move" and held:
                raise AssemblyInputError(f"{_where(r, i)}.move: the robot holds a member, and a biped steps with "
                                         "both grippers")
            held = {"pick": True, "handover": not held, "release": False}.get(t.kind, held)
    stands = {r: stands_of(ts, starts[r]) for r, ts in tasks.items()}
    _, lives = _run(tasks, order, truss, specs, free, stands, None)
    roles = {(lf.picker, lf.roles[0][1]): lf for lf in lives.values()}
    walks = {r: _walk_runs(ts, len(leading_moves(ts))) for r, ts in tasks.items()}

    def gate(r: str, i: int, done: set[tuple[str, int]], soft: bool = True) -> tuple[str, int] | None:
        """A walk that must come before the pick (r, i): one of its life's robots walks before its part.
        ``soft``: also any earlier task of those robots (each holds nothing and stands still when the life
        is solved, so that it may re-dock for it; motions are played one at a time, so this order costs no
        time), given up when no task could run otherwise."""
        for x, k in roles[(r, i)].roles:
            for j in walks[x]:
                if j < k and (x, j) not in done:
                    return x, j
        if soft:
            for x, k in roles[(r, i)].roles:
                for j in range(k):
                    if (x, j) not in done:
                        return x, -1 - j
        return None

    steps, lives = _run(tasks, order, truss, specs, free, stands, gate)
    for life in lives.values():
        life.after_walk = any(j < k for x, k in life.roles for j in walks[x])
    return steps, lives


def _run(tasks: dict[str, tuple[Task, ...]], order: list[str], truss: Any, specs: dict[str, Any],
         free: dict[str, str], stands: dict[str, list[int]], gate: Any) -> tuple[list[Step], dict[str, MemberLife]]:
    ptr = {r: 0 for r in tasks}
    done: set[tuple[str, int]] = set()  # tasks carried out
    holding: dict[str, str | None] = {r: None for r in tasks}
    lives: dict[str, MemberLife] = {}
    steps: list[Step] = []
    runs = {}
    for r, ts in tasks.items():
        lead = leading_moves(ts)
        runs[r] = _walk_runs(ts, len(lead))
        for i in range(len(lead)):  # walked before the arm tasks (trussmp.assembly.moves)
            done.add((r, i))
        ptr[r] = len(lead)

    def ready(r: str) -> bool:
        t = tasks[r][ptr[r]]
        return t.after is None or t.after in done

    def role(mname: str, r: str, i: int) -> None:
        life = lives[mname]
        life.roles.append((r, i))
        at = stands[r][i]
        if life.stands.setdefault(r, at) != at:
            raise AssemblyInputError(f"{_where(r, i)}: robot {r[:30]!r} takes part in the life of member {mname} "
                                     f"from two nodes ({life.stands[r]} and {at}); one stand per robot and member")

    blocked: tuple[str, int, tuple[str, int]] | None = None
    total = sum(len(ts) for ts in tasks.values())
    hard = False  # the soft gate given up for one step (no task could run with it)
    while len(done) < total:
        progressed = False
        soft_blocked = False
        for r in order:
            if ptr[r] >= len(tasks[r]) or not ready(r):
                continue
            i = ptr[r]
            t = tasks[r][i]
            if t.kind == "move":
                idx = runs[r][i]
                steps.append(Step("walk", r, i, "", nodes=tuple(int(tasks[r][j].node) for j in idx)))  # type: ignore
                for j in idx:
                    done.add((r, j))
                ptr[r] = idx[-1] + 1
                progressed = True
                break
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
                role(mname, giver, gi)
                role(mname, taker, ti)
                steps.append(Step("handover", giver, gi, mname, taker, ti))
                holding[taker], holding[giver] = mname, None
                for x, k in ((giver, gi), (taker, ti)):
                    done.add((x, k))
                    ptr[x] += 1
                progressed = True
                break
            if t.kind == "pick":
                assert t.node is not None
                if gate is not None:
                    w = gate(r, i, done, not hard)
                    if w is not None:
                        if w[1] >= 0:
                            blocked = blocked or (r, i, w)
                        else:
                            soft_blocked = True
                        continue
                if isinstance(t.member, str):
                    raise AssemblyInputError(f"{_where(r, i)}.pick: member kinds are named by the assembly planner "
                                             "only; give the member's length in m")
                mname = f"m{len(lives) + 1}"
                m = Member(mname, float(t.member), radius=truss.strut_radius,  # type: ignore[arg-type]
                           seat_radius=truss.node_radius)
                check_holdable(m, specs[r], free[r])
                lives[mname] = MemberLife(m, t.node, r)
                role(mname, r, i)
                holding[r] = mname
            elif t.kind == "install":
                mname = holding[r]
                assert mname is not None and t.between is not None
                life = lives[mname]
                for n in t.between:
                    if n == stands[r][i]:
                        raise AssemblyInputError(f"{_where(r, i)}.install: the robot stands on node {n}")
                life.installer, life.ends = r, t.between
                role(mname, r, i)
            else:  # release
                mname = holding[r]
                assert mname is not None
                holding[r] = None
            steps.append(Step(t.kind, r, i, mname))
            done.add((r, i))
            ptr[r] += 1
            progressed = True
            break
        if not progressed and soft_blocked and not hard:
            hard = True
            blocked = None
            continue
        hard = False
        if not progressed:
            if blocked is not None:
                r, i, (x, j) = blocked
                raise AssemblyInputError(f"{_where(x, j)}.move: robot {x[:30]!r} walks before its part in the "
                                         f"member picked by {_where(r, i)}, and that walk cannot run before the pick")
            r = next(x for x in order if ptr[x] < len(tasks[x]))
            raise AssemblyInputError(f"{_where(r, ptr[r])}: no task can run (the task lists wait on each other)")
        blocked = None
    for name, life in lives.items():
        if life.installer is None:
            raise AssemblyInputError(f"robots.{life.picker[:30]}: member {name} (picked at node {life.depot}) is "
                                     "never installed")
    return steps, lives


__all__ = ["MemberLife", "Step", "leading_moves", "schedule", "stands_of"]
