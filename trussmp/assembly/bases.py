"""Base orientations of the robots for the lives solved before any motion (docs/assembly.md, "Re-basing").

A docked gripper does not turn on its ball head, so the base a robot's first life there chooses is
fixed for every later life it works from that stand. :func:`rebase` solves a life the earlier bases
leave unsolved with that robot's base free and the earlier lives again with the base it wants;
:func:`first_sites` is the first solve that predicts the bases of the robots that stay while others
make their leading walks, re-basing the same way.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from ..truss import Truss
from .execute import TaskOptions, Unsolvable, lives_of
from .scenes import member_obstacle, with_strut
from .sites import Actor, Life, SiteSearch

log = logging.getLogger(__name__)


def first_sites(lives: dict[str, Any], truss: Truss, actors: dict[str, Actor], stands: dict[str, np.ndarray],
                margin: float, rng: np.random.Generator, o: TaskOptions, racked: dict[str, np.ndarray]) -> None:
    """Solve every life once (first candidates): the bases of the robots that stay where they start. A life
    that the bases of the earlier ones leave unsolved (and that solves with them free) is re-based
    (:func:`rebase`) or, failing that, left out of this prediction: the lives are solved for good later,
    with re-basing and re-docking. A life that does not solve even so ends the round with its reason."""
    current = truss
    up = list(upfront(lives))
    gens: dict[str, Any] = {}
    pre: dict[str, tuple[Truss, dict[str, Any]]] = {}
    for j, name in enumerate(up):
        life = lives[name]
        search = SiteSearch(current, actors, stands, margin, rng, o.handover_samples, rack_list(lives, racked))
        pre[name] = (current, {n: a.base for n, a in actors.items()})
        gens[name] = lives_of(search, life, actors, racked[name])
        try:
            next(gens[name])
        except (StopIteration, Unsolvable) as exc:
            who = exc.where[0] if isinstance(exc, Unsolvable) and exc.where else None
            if j == 0 or not bases_to_blame(search, life, actors, racked[name]):
                raise
            if rebase(up, name, who, lives, gens, actors, pre, current, stands, margin, rng, o, racked) is None:
                log.info("member %s: left out of the first solve that predicts the bases (%s)", name, exc)
        current = with_strut(current, *life.ends)


def bases_to_blame(search: SiteSearch, life: Any, actors: dict[str, Actor], rack: np.ndarray) -> bool:
    """Whether ``life``, unsolved with its robots' bases as they are, solves with them free (every base
    restored after): if not, the failure is the life's own (an unreachable depot, a blocked seat)."""
    keep = {n: a.base for n, a in actors.items()}
    try:
        for r in life.stands:
            actors[r].base = None
        next(lives_of(search, life, actors, rack))
        return True
    except (StopIteration, Unsolvable):
        return False
    finally:
        for n, b in keep.items():
            actors[n].base = b


def rack_list(lives: dict[str, Any], slots: dict[str, np.ndarray]) -> list[tuple[str, Any]]:
    """The racked members as obstacles, in the order they are picked (SiteSearch checks a pick against the
    members still racked then)."""
    return [(n, member_obstacle(lf.member, slots[n], f"rack:{n}")) for n, lf in lives.items()]


def upfront(lives: dict[str, Any]) -> dict[str, Any]:
    """The lives solved before any motion: those before the first whose robots walk after an arm task
    ahead of their part in it (that one and every later life is solved when it is picked)."""
    out = {}
    for n, lf in lives.items():
        if lf.after_walk:
            break
        out[n] = lf
    return out


#: distinct bases of a robot, from the failing life's first solutions, that re-basing tries in turn
REBASE_BASES = 4


def rebase(up: list[str], name: str, who: str | None, lives: dict[str, Any], gens: dict[str, Any],
           actors: dict[str, Actor], pre: dict[str, tuple[Truss, dict[str, Any]]], current: Truss,
           stands: dict[str, np.ndarray], margin: float, rng: np.random.Generator, o: TaskOptions,
           slots: dict[str, np.ndarray]) -> dict[str, tuple[Life, dict[str, Any]]] | None:
    """Life ``name`` (of the lives solved before any motion, ``up``, in order) does not solve with the
    base an earlier life chose for a robot that has stood on one stand since (``who``, the robot of the
    failing role, first): ``name`` is solved with that robot's base free, then the lives from the one
    that chose the base up to ``name`` again in order, the robot's base fixed to one ``name`` chose
    (the first :data:`REBASE_BASES` distinct ones its solutions choose, in turn; ``pre``: the structure
    and bases before each life). A fixed base couples the lives of one stand:
    the first seat pose found for one member can leave none for the next (the corner builds of
    ``benchmarks/bench_assembly_build.py``). Returns each re-solved life's (solution, bases after it)
    (their candidates replace theirs in ``gens``, the structure and bases they started from theirs in
    ``pre``), or None with the bases as they were."""
    k = up.index(name)
    keep = {n: a.base for n, a in actors.items()}
    robots = sorted(lives[name].stands, key=lambda r: (r != who, r))

    def restore(bases: dict[str, Any]) -> None:
        for n, b in bases.items():
            actors[n].base = b

    def search(t: Truss) -> SiteSearch:
        return SiteSearch(t, actors, stands, margin, rng, o.handover_samples, rack_list(lives, slots))

    if any(m not in pre for m in up[:k + 1]):
        return None
    for r in robots:
        # the life that chose r's base (r had none before it, every later one found it set); every life
        # since has r on the same stand
        first = next((i for i in range(k) if pre[up[i + 1]][1].get(r) is not None), None)
        if first is None or pre[up[first]][1].get(r) is not None or actors[r].base is None or any(
                lives[up[i]].stands.get(r, lives[name].stands[r]) != lives[name].stands[r] for i in range(first, k)):
            continue
        actors[r].base = None
        wanted: list[Any] = []  # the distinct bases of r the life's first solutions choose
        tries = lives_of(search(current), lives[name], actors, slots[name])
        try:
            for _life in tries:
                b = actors[r].base
                if b is not None and not any(np.array_equal(b, w) for w in wanted):
                    wanted.append(b)
                    if len(wanted) >= REBASE_BASES:
                        break
        except Unsolvable as exc:
            log.debug("member %s: not solved with %s's base free (%s)", name, r, exc)
        finally:
            tries.close()
        restore(keep)
        for w in wanted:
            got: dict[str, tuple[Life, dict[str, Any]]] = {}
            new_gens: dict[str, Any] = {}
            new_pre: dict[str, tuple[Truss, dict[str, Any]]] = {}
            try:
                restore(pre[up[first]][1])
                actors[r].base = w
                for i in range(first, k + 1):
                    m = up[i]
                    truss_m = current if i == k else pre[m][0]
                    # r's base counts as free before the life that chose it: a later re-basing may choose again
                    new_pre[m] = (truss_m, {n: (None if i == first and n == r else a.base)
                                            for n, a in actors.items()})
                    new_gens[m] = lives_of(search(truss_m), lives[m], actors, slots[m])
                    got[m] = (next(new_gens[m]), {n: a.base for n, a in actors.items()})
            except (StopIteration, Unsolvable) as exc:
                log.debug("member %s: not solved with a base of %s it wants (%s)", name, r, exc)
                restore(keep)
                continue
            log.info("member %s: solved once %s took the base of robot %r it wants", name,
                     ", ".join(up[first:k]), r)
            gens.update(new_gens)
            pre.update(new_pre)  # a later re-basing starts from the bases these solves started from
            return got
    return None


__all__ = ["REBASE_BASES", "bases_to_blame", "first_sites", "rack_list", "rebase", "upfront"]
