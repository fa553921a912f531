"""Options of the refinement from a node route to a timed trajectory."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..errors import OptionError
from .grips import DEFAULT_TILTS
from .swing import SwingOptions
from .timing import DEFAULT_TIMING, check_timing


@dataclass(frozen=True)
class RefineOptions:
    """Options of the refinement.

    retreat: distance (m) the free gripper backs off along its approach before and
    after a swing. tilts: landing-approach tilts (deg) tried, in order. ik_solutions:
    IK branches tried per approach. margin: collision clearance (m). grip_time: dwell
    (s) at each grip. max_replans: route replans before giving up. stow: joint vector
    of the free gripper's stowed pose at the start (default: the first collision-free of
    :func:`stow_candidates`). max_tries: grip choices tried per visit of a swing;
    retry_budget: grip choices the search may try after it last reached a swing it had
    not reached before (a constant per swing: the cost of a step that cannot be made
    does not grow with the route; while backing up from a deeper swing, an approach
    without an IK solution counts as a choice too); max_backtrack: swings the search may back up behind
    the deepest swing reached before it reports that swing's failure. Both bound
    backtracking, which is otherwise exponential. learn: learn by local context
    (remove the twins of failed steps, replay swings on twins; see
    :mod:`trussmp.motion.context`). precheck: before a route is refined, test each of
    its steps' classes for a collision-free docked pose from any free approach
    (:mod:`trussmp.motion.feasibility`) and route around the classes that have none.
    lookahead: before a route is refined, search a sequence of grip approaches along it
    whose docked poses are free (:mod:`trussmp.motion.lookahead`), try those approaches
    first, and route around the step where no sequence goes on.
    timing: time law of the swings (:data:`trussmp.motion.timing.TIMING_LAWS`): "topp"
    (blended corners, TOPP-RA, rests at release, retreat/approach corners and grip),
    "quintic" or "step" (rest-to-rest at every waypoint).
    retreat_max_jump: largest joint change (rad) accepted for the retreat or the
    pre-dock pose next to a grip (a larger one means IK jumped to another branch);
    retreat_ik_restarts: IK restarts for those poses.
    """

    swing: SwingOptions = field(default_factory=SwingOptions)
    retreat: float = 0.08
    tilts: tuple[float, ...] = DEFAULT_TILTS
    ik_solutions: int = 2
    ik_restarts: int = 12
    margin: float = 0.005
    grip_time: float = 0.5
    max_replans: int = 25
    stow: tuple[float, ...] | None = None
    max_tries: int = 4
    retry_budget: int = 6
    max_backtrack: int = 2
    learn: bool = True
    precheck: bool = False
    lookahead: bool = False
    timing: str = DEFAULT_TIMING
    retreat_max_jump: float = 0.6
    retreat_ik_restarts: int = 3

    def __post_init__(self) -> None:
        check_timing(self.timing)
        if not (self.retreat >= 0 and math.isfinite(self.retreat)):
            raise OptionError(f"retreat: must be >= 0 m, got {self.retreat!r}")
        if min(self.ik_solutions, self.ik_restarts, self.max_tries, self.retreat_ik_restarts, self.retry_budget) < 1:
            raise OptionError("ik_solutions, ik_restarts, retreat_ik_restarts, max_tries and retry_budget "
                              "must be >= 1")
        if self.max_backtrack < 0:
            raise OptionError(f"max_backtrack: must be >= 0, got {self.max_backtrack!r}")
        if not self.retreat_max_jump > 0:
            raise OptionError(f"retreat_max_jump: must be > 0 rad, got {self.retreat_max_jump!r}")
        if self.margin < 0 or self.grip_time < 0 or self.max_replans < 0:
            raise OptionError("margin, grip_time and max_replans must be >= 0")
