"""Step feasibility classes: can the robot dock on the target from the holding node at all?

Before a route is refined, each of its steps is tested once per *class*
(:func:`trussmp.motion.context.step_class_keys`: the displacement and the struts at
both nodes, up to the cube's symmetries), independently of the route's history:
holding the node with one of its best free-cone approaches, is there a landing
approach whose grip IK converges and whose docked pose (and the pose backed off
along the approach) is collision-free? A step whose every combination fails cannot
be made whatever came before it, so its whole class leaves the step graph before the
route is refined; the reason is geometric (out of reach, no IK solution for any
approach, or every docked pose collides). On a periodic truss there are few classes
(21 on a cubic lattice of any size at the default robot's reach), so the test costs
a few IK solves per class and saves the refinements that would fail on them.
A passed test proves nothing about the route (the swing and the history still have
to work); a failed one is optimistic only in its candidate sets, and the planner
falls back to removing the tested step alone when no route avoids the class.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..collision import Scene, Stance
from ..robot import Robot
from ..robot.ik import reach_ok, solve_grip_ik_detailed
from ..truss import Truss
from .context import StepMemory
from .failures import GRIP_BLOCKED, IK_UNREACHABLE, StepFailure
from .grips import (
    MIN_SEPARATION,
    _pick,
    approaches_plane_bound,
    free_directions,
    grip_pose,
    landing_candidates,
    start_candidates,
)

if TYPE_CHECKING:
    from .options import RefineOptions

#: holding approaches tried (best clearance first), landing approaches per holding approach
HOLDS = 4
LANDINGS = 8
#: IK restarts per (holding, landing) pair
RESTARTS = 6


@dataclass(frozen=True)
class Feasibility:
    ok: bool
    failure: StepFailure | None = None
    #: the holding approach that docked (a hint for the landing approach of the step before)
    hold: np.ndarray | None = None


def step_feasible(scene: Scene, robot: Robot, truss: Truss, holding: int, target: int, retreat: float,
                  seed: int) -> Feasibility:
    """Whether some holding approach at ``holding`` and landing approach at ``target`` give a
    collision-free docked pose (and pre-dock pose ``retreat`` m out along the landing approach).
    Deterministic for a given ``seed``."""
    rng = np.random.default_rng(seed)
    plane = approaches_plane_bound(robot)
    p_h = truss.xyz[truss.index(holding)]
    step = truss.xyz[truss.index(target)] - p_h
    dirs, clr = free_directions(truss, holding)
    # holding approaches across the step first (the chain then arches over it), then the first-grip ones
    across = dirs[np.argsort(np.abs(dirs @ step) / np.linalg.norm(step) - clr / 180.0, kind="stable")]
    holds = _pick(across, [], HOLDS, MIN_SEPARATION)
    holds = _pick(np.array(start_candidates(truss, holding)).reshape(-1, 3), holds, HOLDS + 2, MIN_SEPARATION)
    if not holds:  # a boxed-in node: the refinement reports it (and stops at a boxed-in start)
        return Feasibility(True)
    p_t = truss.xyz[truss.index(target)]
    any_cand = any_reach = any_ik = False
    for a_h in holds:
        base = grip_pose(truss, holding, a_h)
        cands = landing_candidates(truss, a_h, holding, target, plane_bound=plane, limit=LANDINGS)
        any_cand |= bool(cands)
        stance = Stance("A", holding, base, {"B": {target}})
        for a in cands:
            if not reach_ok(robot, "A", base, p_t, a):
                continue
            any_reach = True
            sols = solve_grip_ik_detailed(robot, "A", base, p_t, a, rng=rng, max_solutions=2, restarts=RESTARTS)
            any_ik |= bool(sols)
            for s in sols:
                if not scene.is_valid(s.q, stance):
                    continue
                if retreat > 0:
                    pre = solve_grip_ik_detailed(robot, "A", base, p_t + retreat * a, a, q0=s.q, rng=rng,
                                                 max_solutions=1, restarts=2)
                    if not pre or not scene.is_valid(pre[0].q, stance):
                        continue
                return Feasibility(True, hold=np.asarray(a_h, dtype=float))
    dist = float(np.linalg.norm(p_t - truss.xyz[truss.index(holding)]))
    if not any_cand:  # a boxed-in target: the refinement drops every step into it (and stops at the goal)
        return Feasibility(True)
    if not any_reach:
        why = StepFailure(holding, target, IK_UNREACHABLE, f"out of reach: node {target} is {dist:.3f} m from node "
                          f"{holding} and no free approach brings it within the chain's {robot.max_reach:.2f} m")
    elif not any_ik:
        why = StepFailure(holding, target, IK_UNREACHABLE, f"no IK solution docks on node {target} from node "
                          f"{holding} for any free approach (step class)")
    else:
        why = StepFailure(holding, target, GRIP_BLOCKED, f"every docked pose on node {target} from node {holding} "
                          "collides (step class)")
    return Feasibility(False, why)


class StepScreen:
    """Step feasibility by class (:mod:`trussmp.motion.feasibility`), each class tested once per plan."""

    def __init__(self, scene: Scene, robot: Robot, truss: Truss, memory: StepMemory | None,
                 options: RefineOptions) -> None:
        self.scene, self.robot, self.truss, self.memory, self.opt = scene, robot, truss, memory, options
        self.by_class: dict[int, Feasibility] = {}
        self.by_step: dict[tuple[int, int], Feasibility] = {}
        #: routes screened out before one is refined (a safety bound: each screen removes a step)
        self.max_screens = 10 * truss.n_nodes + 100

    def test(self, h: int, t: int, key: int) -> Feasibility:
        f = self.by_step.get((h, t))
        if f is None:
            f = step_feasible(self.scene, self.robot, self.truss, h, t, self.opt.retreat, seed=key & 0x7FFFFFFF)
            self.by_step[(h, t)] = f
        return f

    def hint(self, h: int, t: int) -> np.ndarray | None:
        """A holding approach at ``h`` from which the robot docks on ``t`` (tested for this very step)."""
        key = self.memory.class_key(h, t) if self.memory is not None else _pair_seed(h, t)
        return self.test(h, t, key).hold

    def screen(self, route: list[int], by_class: bool) -> list[StepFailure]:
        """Failures of the route's steps that cannot be made (their classes are learnt as failed)."""
        out = []
        for h, t in zip(route[:-1], route[1:]):
            key = self.memory.class_key(h, t) if self.memory is not None else _pair_seed(h, t)
            if by_class and self.memory is not None:
                f = self.by_class.get(key)
                if f is None:
                    f = self.by_class[key] = self.test(h, t, key)
                if not f.ok:
                    self.memory.learn_class(key)
                    f = self.test(h, t, key)  # this very step: its own reason, or it passes
            else:
                f = self.test(h, t, key)
            if not f.ok:
                assert f.failure is not None
                out.append(StepFailure(h, t, f.failure.reason, f.failure.detail))
        return out


def _pair_seed(h: int, t: int) -> int:
    return (h * 1_000_003 + t) & 0x7FFFFFFF
