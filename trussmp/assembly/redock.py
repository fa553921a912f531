"""Re-docking: a robot that holds nothing changes its base orientation on its stand for the next member.

A docked gripper cannot turn on its ball head, and the default biped's working plane contains its
holding approach, so the base a robot got for its first member may leave the next member's life
(seat, handovers, pick) without a solution. Such a robot steps its free gripper onto a neighbouring
ball head and back: a walk ``s -> n -> s`` planned as every walk is
(:func:`trussmp.assembly.moves.plan_walk_from`), whose last landing docks on ``s`` with the approach
the life needs. A plane-bound robot (its landing approach in the plane of the holding approach and
the step) can land back on ``s`` only with an approach in the plane of its present approach and the
step ``s -> n``, so the life is solved first with the robot's base free (the approach it would like),
then the neighbours are ranked by how close their plane comes to that approach, and the approaches of
each plane (the refinement's landing candidates on ``s``, nearest the wanted one first) are tried:
the walk with that final landing, then the life solved again with the base the robot arrives with.
The first that passes is kept; the walk is a step of the executed run (an event ``redock``).

Robots are tried one at a time (the others keep their bases); when no single re-docking solves the
life (two idle robots whose fixed bases exclude each other's: the installer's seat needs the relay
re-docked and the relay's pick needs the installer re-docked), they are re-docked together: the
first with the later ones' bases left free in its solve, each next with the earlier ones fixed; after
each re-docking the life is tried with the later robots as they stand (no walk if it solves).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

import numpy as np

from ..motion.grips import landing_candidates
from .execute import Executor, Unsolvable, lives_of
from .schedule import Step
from .sites import Life, SiteSearch

log = logging.getLogger(__name__)

#: neighbouring ball heads tried per robot, and landing approaches per neighbour
NEIGHBOURS = 6
APPROACHES = 4
#: task index given to a re-docking walk's step (no task of a list: lists hold at most 10,000)
REDOCK_INDEX = 1_000_000


def _first(gen: Any) -> Life | None:
    try:
        return next(gen)
    except (Unsolvable, StopIteration):
        return None


def redock(ex: Executor, name: str, life: Any, rack_pose: np.ndarray, search: Callable[[], SiteSearch],
           reach: tuple[float, float]) -> tuple[Life, Any, list[dict[str, Any]]] | str:
    """Re-dock robots of ``life`` (robots holding nothing, the installer first) so that the life solves.

    One robot at a time first (the others keep their bases); when no single robot's re-docking
    solves it, all of them together: each re-docked in turn while the later ones' bases stay free in
    its solve, and after each the life tried with the later ones as they stand (done if it solves).
    ``search()`` makes a site search over the structure as it is now. Returns the solved life, its
    generator (for later candidates) and the event records, the walks already played by ``ex``; or
    the reason none was found."""
    order = [life.installer] + [g for g, _t in reversed(life.handovers)] + [life.picker]
    robots = [r for i, r in enumerate(order) if r not in order[:i] and ex.holding[r] is None]
    why: list[str] = []
    for r in robots:
        got = _redock_one(ex, r, (), name, life, rack_pose, search, reach, why)
        if got is not None:
            return got[0], got[1], [got[2]]
    if len(robots) >= 2:
        events: list[dict[str, Any]] = []
        alone = len(why)
        for i, r in enumerate(robots):
            got = _redock_one(ex, r, tuple(robots[i + 1:]), name, life, rack_pose, search, reach, why)
            if got is None:
                joint = "; ".join(why[alone:])  # the joint attempt's reasons first, then the first alone
                why[:] = [f"together: {r!r} after {len(events)} re-docking(s): {joint[:300]}", *why[:1]]
                ex.events.extend(events)  # the executor's record holds every walk it played
                break
            events.append(got[2])
            if i == len(robots) - 1:
                return got[0], got[1], events
            gen = lives_of(search(), life, ex.actors, rack_pose)  # the later robots as they stand may do
            now = _first(gen)
            if now is not None:
                return now, gen, events
    tail = "; ".join(w[:320] for w in why[:2])
    return f"no re-docking of {', '.join(map(repr, robots)) or 'a robot holding nothing'} solves it ({tail})"


def _redock_one(ex: Executor, r: str, free: tuple[str, ...], name: str, life: Any, rack_pose: np.ndarray,
                search: Callable[[], SiteSearch], reach: tuple[float, float], why: list[str]
                ) -> tuple[Life, Any, dict[str, Any]] | None:
    """Re-dock robot ``r`` so that the life solves with the robots ``free`` still free to choose their
    bases (their own re-docking comes next); the walk is played once it does. None (and the reason
    appended to ``why``) if no neighbour and approach gives a solution."""
    actors = ex.actors
    a = actors[r]
    keep = {n: b.base for n, b in actors.items()}

    def solve(base: Any) -> tuple[Life | None, Any]:
        a.base = base
        for f in free:
            actors[f].base = None
        try:
            gen = lives_of(search(), life, actors, rack_pose)
            got = _first(gen)
            wanted = None if got is None or a.base is None else np.asarray(a.base)[:3, 2].copy()
        finally:  # the trial bases never outlive the trial
            for n, b in keep.items():
                actors[n].base = b
        return (got, gen) if base is not None else (got, wanted)

    free_life, want = solve(None)  # the life with this robot's base free: the approach it wants on its stand
    if free_life is None or want is None:
        why.append(f"robot {r!r}: no solution with its base free either")
        return None
    assert a.base is not None
    s, a_s = a.node, np.asarray(a.base)[:3, 2]
    p_s = ex.truss.xyz[ex.truss.index(s)]
    taken = ex.taken(r)
    ranked = []
    for i, v in enumerate(ex.truss.node_ids.tolist()):
        d = ex.truss.xyz[i] - p_s
        if v == s or v in taken or not reach[0] < float(np.linalg.norm(d)) <= reach[1]:
            continue
        nrm = np.cross(a_s, d)
        if np.linalg.norm(nrm) < 1e-9:
            continue
        ranked.append((abs(float(want @ nrm)) / float(np.linalg.norm(nrm)), int(v)))
    for _off, v in sorted(ranked)[:NEIGHBOURS]:
        cands = landing_candidates(ex.truss, a_s, v, s)
        cands = sorted(cands, key=lambda c: -float(c @ want))[:APPROACHES]
        for c in cands:
            step = Step("walk", r, REDOCK_INDEX, "", nodes=(v, s), land=(float(c[0]), float(c[1]), float(c[2])))
            arr = ex.walker(ex, step)
            if isinstance(arr, str):
                log.info("re-docking %s on node %d via %d: %s", r, s, v, arr)
                why.append(arr)
                continue
            if arr.node != s or arr.stance != a.stance:
                continue
            got, gen = solve(arr.base)
            if got is None:
                why.append(f"robot {r!r} re-docked on node {s} via {v}: the life still has no solution")
                continue
            turn = float(np.degrees(np.arccos(np.clip(a_s @ c, -1.0, 1.0))))
            t0 = ex.clock
            ex.walk(step)  # the walk planned above (the walker's cache), its arrival base the one solved with
            ev = {"t": t0, "event": "redock", "robot": r, "node": s, "via": v, "member": name,
                  "approach_before": a_s.tolist(), "approach_after": np.asarray(arr.base)[:3, 2].tolist(),
                  "turn_deg": turn, "walk_s": [t0, ex.clock]}
            log.info("robot %s re-docks on node %d via node %d (approach turned %.1f deg) for member %s",
                     r, s, v, turn, name)
            return got, gen, ev
    return None


__all__ = ["REDOCK_INDEX", "redock"]
