"""Approach lookahead: a sequence of grip approaches along a whole route, before it is refined.

The landing approach on a node decides which steps can leave it: for a plane-bound
robot (the default biped) the next landing approach must lie in the plane of the
holding approach and the next step, so walking along one axis keeps the approach's
component across that axis, and an approach chosen ten steps earlier can make a
later step impossible (on the edge of a cubic lattice, an upright approach leaves
the chain in the plane of a face when the route turns down it). The depth-first grip
search backs up only a few swings, so it cannot repair such a choice.

:class:`ApproachLookahead` searches forwards over grips, not swings: per route node a
beam of approaches (at most :data:`BEAM`, :data:`MIN_SEPARATION` deg apart), each
reached from an approach of the node before by a docked pose that is collision-free,
whose pre-dock pose (``retreat`` m out along the landing approach) is collision-free
and from which the holding gripper can back off its node (:func:`release.can_retreat`).
Landing approaches come from :func:`grips.landing_candidates`, as in the refinement.
Each docking test is memoised by the step's translation-invariant context key
(:mod:`trussmp.motion.context`) and the two approaches, so on a periodic truss most
steps are tested once. The result, one approach per route node, is handed to the
refinement as a hint: that approach is tried first (start grip and every landing).
If no sequence reaches the goal, the step where the beam died is reported (with its
reason) and removed from the step graph before the route is planned again (only that
step). Its message tells a geometric impossibility (no first-grip approach at the
holding node docks on the target: whatever came before, the step cannot be made)
from a route at fault (some approach there docks, but none this route arrives with);
after :data:`MAX_HISTORY_BANS` removals of the second kind, a route whose beam dies is
refined with the approaches planned up to that step instead.

Budgets count docking tests (:data:`MAX_TESTS` per route), never seconds; IK seeds
derive from the memo key, so the same inputs give the same approaches.
Swings are not planned here: a found sequence can still fail in the refinement.
"""

from __future__ import annotations

import hashlib
import logging
import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ..collision import Scene, Stance
from ..robot import Robot
from ..robot.ik import reach_ok, solve_grip_ik_detailed
from ..truss import Truss
from .context import StepMemory, grip_query_key, holder_spins, round_bytes
from .failures import GRIP_BLOCKED, IK_UNREACHABLE, StepFailure
from .grips import approaches_plane_bound, free_directions, grip_pose, landing_candidates, start_candidates
from .release import can_retreat

if TYPE_CHECKING:
    from .feasibility import StepScreen
    from .options import RefineOptions

log = logging.getLogger(__name__)

#: approaches kept per route node
BEAM = 10
#: landing approaches tried per approach of the node before
LANDINGS = 10
#: approaches of one node closer than this (deg) count as one
MIN_SEPARATION = 10.0
#: first-grip approaches are first picked at least this far apart (deg), so the beam starts spread out
START_SPREAD = 30.0
#: IK restarts per docking test (the pre-dock and release checks take 2)
RESTARTS = 6
#: docking tests per route before the lookahead gives up (then the refinement searches alone)
MAX_TESTS = 4000
#: steps a plan may remove for the route before them (see ``ApproachLookahead.max_history_bans``)
MAX_HISTORY_BANS = 12


class ApproachLookahead:
    """Approach sequences along routes (see the module docstring); one per :func:`plan_motion` call."""

    #: the refinement tries this approach exactly first (not a band around it)
    exact = True

    def __init__(self, scene: Scene, robot: Robot, truss: Truss, memory: StepMemory | None, retreat: float,
                 retreat_max_jump: float = 0.6) -> None:
        self.scene, self.robot, self.truss, self.memory = scene, robot, truss, memory
        self.retreat, self.max_jump = retreat, retreat_max_jump
        self.plane_bound = approaches_plane_bound(robot)
        self.spins = {g: holder_spins(robot, g) for g in ("A", "B")}
        self.docks: dict[tuple, tuple[bool, str]] = {}
        self.ik_failed: set[tuple] = set()
        self.plan: dict[tuple[int, int], np.ndarray] = {}
        self.tests = 0
        #: routes screened out before one is refined (a safety bound: each screen removes a step)
        self.max_screens = 2 * truss.n_nodes + 100
        #: steps removed because no sequence along the route made them although some approach at the
        #: holding node docks (the route before them was at fault): after this many, such a route is
        #: refined with the approaches planned up to that step instead
        self.max_history_bans = MAX_HISTORY_BANS
        self.history_bans = 0

    @classmethod
    def for_options(cls, scene: Scene, robot: Robot, truss: Truss, memory: StepMemory | None,
                    options: RefineOptions) -> ApproachLookahead | None:
        """The lookahead of a plan with ``options`` (None unless ``options.lookahead``)."""
        return cls(scene, robot, truss, memory, options.retreat, options.retreat_max_jump) if options.lookahead \
            else None

    # -- the hint the refinement reads ---------------------------------------------------------
    def __call__(self, node: int, nxt: int) -> np.ndarray | None:
        """The planned approach at ``node`` when the route goes on to ``nxt`` (None if not planned)."""
        return self.plan.get((node, nxt))

    def start(self, node: int, nxt: int) -> np.ndarray | None:
        return self.plan.get((node, nxt))

    # -- the search --------------------------------------------------------------------------
    def _ctx(self, h: int, t: int) -> object:
        return self.memory.key(h, t) if self.memory is not None else (h, t)

    def docks_ok(self, holder: str, h: int, a: np.ndarray, t: int, b: np.ndarray) -> tuple[bool, str]:
        """Holding ``h`` with approach ``a``, does the free gripper dock on ``t`` along ``b``?
        Returns (ok, why not: IK_UNREACHABLE or GRIP_BLOCKED)."""
        key = (self._ctx(h, t), holder, round_bytes(a, 4), round_bytes(b, 4))
        hit = self.docks.get(key)
        if hit is not None:
            return hit
        self.tests += 1
        seed = int.from_bytes(hashlib.blake2b(repr(key).encode(), digest_size=4).digest(), "little")
        self.docks[key] = self._test(holder, h, a, t, b, np.random.default_rng(seed))
        return self.docks[key]

    def _test(self, holder: str, h: int, a: np.ndarray, t: int, b: np.ndarray,
              rng: np.random.Generator) -> tuple[bool, str]:
        base = grip_pose(self.truss, h, a)
        p_t = self.truss.xyz[self.truss.index(t)]
        if not reach_ok(self.robot, holder, base, p_t, b):
            return False, IK_UNREACHABLE
        key = grip_query_key(holder, base, p_t, b, RESTARTS, self.spins[holder])
        if key in self.ik_failed:
            return False, IK_UNREACHABLE
        sols = solve_grip_ik_detailed(self.robot, holder, base, p_t, b, rng=rng, max_solutions=2, restarts=RESTARTS)
        if not sols:
            self.ik_failed.add(key)
            return False, IK_UNREACHABLE
        free = "B" if holder == "A" else "A"
        stance = Stance(holder, h, base, {free: {t}})
        p_h = self.truss.xyz[self.truss.index(h)]
        for s in sols:
            if not self.scene.is_valid(s.q, stance):
                continue
            if self.retreat > 0:
                pre = solve_grip_ik_detailed(self.robot, holder, base, p_t + self.retreat * b, b, q0=s.q, rng=rng,
                                             max_solutions=1, restarts=2)
                if (not pre or np.abs(pre[0].q - s.q).max() > self.max_jump
                        or not self.scene.is_valid(pre[0].q, stance)):
                    continue
                dock = self.robot.dock_pose(s.q, holder, base)
                if not can_retreat(self.robot, free, dock, s.q, p_h, np.asarray(a, float), self.retreat,
                                   self.max_jump, 2, rng, self.ik_failed, self.spins[free]):
                    continue
            return True, ""
        return False, GRIP_BLOCKED

    def _starts(self, node: int) -> list[np.ndarray]:
        """First-grip approaches: spread out first (the lattice's bisectors of strut gaps, at least
        :data:`START_SPREAD` deg apart, best clearance first), then the usual candidates."""
        dirs, _ = free_directions(self.truss, node)
        out: list[np.ndarray] = []
        for sep, pool in ((START_SPREAD, dirs), (MIN_SEPARATION, [*start_candidates(self.truss, node), *dirs])):
            cos_sep = math.cos(math.radians(sep))
            for a in pool:
                if len(out) >= BEAM:
                    return out
                if all(float(a @ b) < cos_sep for b in out):
                    out.append(np.asarray(a, float))
        return out

    def screen(self, route: list[int]) -> list[StepFailure]:
        """Plan approaches along ``route``; [] if a sequence reaches its end (or the budget ran out:
        then no hint), else the failure of the step where every sequence stopped."""
        self.plan = {}
        self.tests = 0
        if len(route) < 2:
            return []
        beam: list[tuple[np.ndarray, int]] = [(a, -1) for a in self._starts(route[0])]
        if not beam:  # a boxed-in start: the refinement reports it
            return []
        layers = [beam]
        cos_sep = math.cos(math.radians(MIN_SEPARATION))
        for k in range(1, len(route)):
            h, t = route[k - 1], route[k]
            holder = "A" if k % 2 == 1 else "B"
            nxt = route[k + 1] if k + 1 < len(route) else None
            new: list[tuple[np.ndarray, int]] = []
            reasons: set[str] = set()
            cands = [landing_candidates(self.truss, a, h, t, plane_bound=self.plane_bound, limit=LANDINGS,
                                        next_node=nxt) for a, _ in layers[-1]]
            any_cand = any(cands)
            # round robin over the approaches of the node before (their best landings first), so
            # that the beam keeps sequences of every kind rather than the first approach's tilts
            for rank in range(LANDINGS):
                for pi, (a, _) in enumerate(layers[-1]):
                    if len(new) >= BEAM or rank >= len(cands[pi]):
                        continue
                    b = cands[pi][rank]
                    if any(float(b @ c) >= cos_sep for c, _ in new):
                        continue
                    ok, why = self.docks_ok(holder, h, a, t, b)
                    if self.tests > MAX_TESTS:
                        log.info("approach lookahead: budget of %d docking tests spent at step %d", MAX_TESTS, k)
                        return []
                    if ok:
                        new.append((np.asarray(b, float), pi))
                    else:
                        reasons.add(why)
            if not any_cand:  # a boxed-in target: the refinement reports it
                return []
            if not new:
                reason = GRIP_BLOCKED if GRIP_BLOCKED in reasons else IK_UNREACHABLE
                local = not self._docks_from_any(holder, h, t, nxt)
                if not local:
                    if self.history_bans >= self.max_history_bans:  # refine with the approaches up to here
                        self._keep(route, layers)
                        return []
                    self.history_bans += 1
                what = ("every docked pose collides or cannot be left" if reason == GRIP_BLOCKED
                        else "no IK solution docks")
                where = ("for every free approach at the holding node" if local
                         else "for every approach sequence along the route")
                return [StepFailure(h, t, reason, f"{what} on node {t} from node {h} {where} (lookahead)")]
            layers.append(new)
        self._keep(route, layers)
        return []

    def _docks_from_any(self, holder: str, h: int, t: int, nxt: int | None) -> bool:
        """Whether the step docks from some first-grip approach at ``h`` (whatever the route before it)."""
        for a in self._starts(h):
            for b in landing_candidates(self.truss, a, h, t, plane_bound=self.plane_bound, limit=LANDINGS,
                                        next_node=nxt):
                if self.docks_ok(holder, h, a, t, b)[0]:
                    return True
        return False

    def _keep(self, route: list[int], layers: list[list[tuple[np.ndarray, int]]]) -> None:
        """The plan: from the first approach of the last layer back along the parents."""
        idx = 0
        for k in range(len(layers) - 1, -1, -1):
            a, parent = layers[k][idx]
            if k + 1 < len(route):
                self.plan[(route[k], route[k + 1])] = a
            idx = parent


def screen_route(route: list[int], feasible: StepScreen | None, ahead: ApproachLookahead | None,
                 by_class: bool) -> tuple[list[StepFailure], int]:
    """Steps of ``route`` to drop before it is refined: the class pre-check's first, then the lookahead's;
    with the number of such screens a plan may make."""
    if feasible is not None:
        bad = feasible.screen(route, by_class)
        if bad or ahead is None:
            return bad, feasible.max_screens
    assert ahead is not None
    return ahead.screen(route), ahead.max_screens


def with_start_hint(starts: list[np.ndarray], hint: Any, route: list[int]) -> list[np.ndarray]:
    """First-grip candidates with the planned start approach of ``hint`` (if it plans one) in front."""
    fn = getattr(hint, "start", None)
    a = fn(route[0], route[1]) if fn is not None and len(route) > 1 else None
    if a is None:
        return starts
    return [np.asarray(a, float), *(s for s in starts if float(np.asarray(s) @ a) < math.cos(math.radians(1.0)))]
