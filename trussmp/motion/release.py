"""Can a gripper let go? The retreat along its approach checked when it docks, not a swing later.

After the free gripper docks on node n_(k+1), the next swing starts by backing the other
gripper off n_k along its approach. Whether that retreat exists depends only on the
docked pose, not on where the next swing goes: near a pitch joint's limit the chain
cannot pull the gripper straight back. Testing it right after the dock (before the
swing into it is planned) lets the grip search drop such a docked pose and try another
IK branch or landing approach, instead of planning a swing into a dead end and
spending its retry budget backing out of it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..robot import Robot
from ..robot.ik import solve_grip_ik_detailed
from .context import grip_query_key


def can_retreat(robot: Robot, holder: str, base: np.ndarray, q: np.ndarray, node_pos: np.ndarray,
                approach: np.ndarray, retreat: float, max_jump: float, restarts: int,
                rng: np.random.Generator, failed: set[tuple], spins: bool) -> bool:
    """Whether, holding with ``holder`` docked at ``base`` in pose ``q``, the other gripper (docked on the
    ball at ``node_pos`` along ``approach``) can back off ``retreat`` m along it within ``max_jump`` rad
    of ``q``: the same query as the retreat of the next swing (a query in ``failed`` fails at once; a
    new failure is added to it)."""
    if retreat <= 0:
        return True
    a = np.asarray(approach, dtype=float)
    target = np.asarray(node_pos, dtype=float) + retreat * a
    key = grip_query_key(holder, base, target, a, restarts, spins)
    if key in failed:
        return False
    sols = solve_grip_ik_detailed(robot, holder, base, target, a, q0=q, rng=rng, max_solutions=1,
                                  restarts=restarts)
    if not sols:
        failed.add(key)
        return False
    return bool(np.abs(sols[0].q - q).max() <= max_jump)


def releasable(ref: Any, holder: str, base: np.ndarray, q_dock: np.ndarray, node: int) -> bool:
    """For the grip search ``ref`` (holding with ``holder`` at ``base`` on ``node``, just docked the other
    gripper with ``q_dock``): can the holder then back off ``node`` along its approach?"""
    new = "B" if holder == "A" else "A"
    return can_retreat(ref.robot, new, ref.robot.dock_pose(q_dock, holder, base), q_dock, ref.p(node), base[:3, 2],
                       ref.opt.retreat, ref.opt.retreat_max_jump, ref.opt.retreat_ik_restarts, ref.release_rng,
                       ref.ik_failed, ref.holder_spins[new])
