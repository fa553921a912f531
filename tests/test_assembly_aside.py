"""An idle robot steps aside: a goal pose that lands on a still robot's body moves that robot to another stowed
pose first (the lives are solved without knowing where idle robots rest), never one that holds a member."""

from __future__ import annotations

import numpy as np
import pytest

import trussmp as tm
from trussmp.assembly.execute import Executor, MotionFailed
from trussmp.assembly.scenes import Pose, scene_for, shape_obstacles
from trussmp.assembly.sites import Actor, SiteSearch
from trussmp.collision import Stance
from trussmp.motion.grips import grip_pose, start_candidates
from trussmp.motion.stow import stow_candidates
from trussmp.motion.swing import SwingOptions

TRUSS = tm.load_truss("paper")
ROBOT = tm.load_robot("default")
MARGIN = 0.005


def _actor(name: str, node: int) -> Actor:
    for ap in start_candidates(TRUSS, node):
        a = Actor(name, ROBOT, "A", node, grip_pose(TRUSS, node, ap))
        a.q_stow = SiteSearch(TRUSS, {name: a}, {}, MARGIN, np.random.default_rng(0))._stow(a, a.base)
        if a.q_stow is not None:
            return a
    raise AssertionError(f"no stowed pose on node {node}")


def _checker(a: Actor, others: list):
    return scene_for(TRUSS, ROBOT, others, MARGIN).checker(Stance(a.stance, a.node, a.base))


@pytest.fixture(scope="module")
def blocked_goals():
    """Robots on nodes 2 and 6, stowed; joint vectors of the one on 2 clear of the truss, not of the other."""
    a, b = _actor("a", 2), _actor("b", 6)
    bare, with_b = _checker(a, []), _checker(a, shape_obstacles(Pose("b", ROBOT, "A", 6, b.base, b.q_stow)))
    rng = np.random.default_rng(3)
    qs = [q for q in rng.uniform(ROBOT.lower, ROBOT.upper, (3000, ROBOT.nq)) if bare.is_valid(q)
          and not with_b.is_valid(q)]
    assert len(qs) >= 3
    return a, b, qs[:3]


def test_an_idle_robot_in_the_way_of_a_goal_steps_aside_first(blocked_goals):
    a, b, qs = blocked_goals
    for q in qs:
        ex = Executor(TRUSS, {"a": a, "b": b}, {}, {}, MARGIN, SwingOptions(), 1)
        ex.move("a", q, "swing", "test")
        assert [s.robot for s in ex.segments] == ["b", "a"]
        assert ex.segments[0].label == "stepping aside for robot 'a''s swing"
        assert any(np.allclose(ex.q["b"], c) for c in stow_candidates(ROBOT))  # another stowed pose
        assert np.allclose(ex.q["a"], q)
        # both at rest, each clear of the other and of the truss
        assert _checker(a, shape_obstacles(Pose("b", ROBOT, "A", 6, b.base, ex.q["b"]))).is_valid(q)
        assert _checker(b, shape_obstacles(Pose("a", ROBOT, "A", 2, a.base, q))).is_valid(ex.q["b"])
        # the step aside itself passes the stowed 'a' (the moving robot was still then)
        cb = _checker(b, shape_obstacles(Pose("a", ROBOT, "A", 2, a.base, a.q_stow)))
        path = ex.segments[0].q
        assert all(cb.is_motion_valid(x, y, 0.01) for x, y in zip(path[:-1], path[1:]))


def test_a_robot_that_just_walked_steps_aside_off_the_ball_head_it_came_from(blocked_goals):
    a, b, qs = blocked_goals
    ex = Executor(TRUSS, {"a": a, "b": b}, {}, {}, MARGIN, SwingOptions(), 1)
    ex.leaving["b"] = 5  # its free gripper still on a ball head after a walk
    assert 5 in ex.taken("a")
    ex.move("a", qs[0], "swing", "test")
    assert [s.robot for s in ex.segments] == ["b", "a"]
    assert "b" not in ex.leaving and 5 not in ex.taken("a")  # it let go of that ball head


def test_a_goal_in_the_truss_moves_no_robot(blocked_goals):
    a, b, _qs = blocked_goals
    bare = _checker(a, [])
    rng = np.random.default_rng(5)
    q = next(q for q in rng.uniform(ROBOT.lower, ROBOT.upper, (3000, ROBOT.nq)) if not bare.is_valid(q))
    ex = Executor(TRUSS, {"a": a, "b": b}, {}, {}, MARGIN, SwingOptions(), 1)
    with pytest.raises(MotionFailed):
        ex.move("a", q, "swing", "test")
    assert ex.segments == []


def test_a_robot_letting_go_rests_in_another_stowed_pose_when_its_own_is_taken():
    """After a handover the giver swings to rest; where the taker (or its member) now is in the way of its
    stowed pose, it rests in the first other stowed pose clear of everything."""
    a, b = _actor("a", 2), _actor("b", 6)
    bare_b = _checker(b, [])
    rng = np.random.default_rng(7)
    q_b = None
    for q in rng.uniform(ROBOT.lower, ROBOT.upper, (5000, ROBOT.nq)):
        if bare_b.is_valid(q) and not _checker(a, shape_obstacles(Pose("b", ROBOT, "A", 6, b.base, q))).is_valid(
                a.q_stow):
            q_b = q
            break
    assert q_b is not None
    ex = Executor(TRUSS, {"a": a, "b": b}, {}, {}, MARGIN, SwingOptions(), 1)
    assert np.allclose(ex._stow("a"), a.q_stow)  # nothing in the way: its own
    ex.q["b"] = q_b
    rest = ex._stow("a")
    around = _checker(a, shape_obstacles(Pose("b", ROBOT, "A", 6, b.base, q_b)))
    assert not np.allclose(rest, a.q_stow) and around.is_valid(rest)
    assert any(np.allclose(rest, c) for c in stow_candidates(ROBOT))


def test_the_install_search_widens_once_its_first_seat_poses_are_used_up(monkeypatch):
    """23-24 seated from node 2 of the paper truss (the rest in place): the first pass (few IK solutions per
    grasp) leaves 2 seat poses with a clear stroke; the next ones come from the wider pass, each distinct."""
    from trussmp.assembly import sites
    from trussmp.assembly.member import Member
    from trussmp.truss import Truss

    keep = [e for e in TRUSS.struts.tolist() if sorted(e) != [23, 24]]
    truss = Truss(TRUSS.node_ids, TRUSS.xyz, np.array(keep), node_radius=TRUSS.node_radius,
                  strut_radius=TRUSS.strut_radius)
    m = Member("m", 0.9952, radius=truss.strut_radius, seat_radius=truss.node_radius)
    used: list[int] = []
    solve = sites.solve_pose

    def recording(*a, **k):
        if k.get("starts", 1) > 1:  # a seat solve (a stroke's tracking solves from one start)
            used.append(k["starts"])
        return solve(*a, **k)

    monkeypatch.setattr(sites, "solve_pose", recording)
    a = Actor("r", ROBOT, "A", 2)
    s = SiteSearch(truss, {"r": a}, {"r": truss.xyz[truss.index(2)]}, MARGIN, np.random.default_rng(1))
    got, at = [], []
    for x in s.installs(m, "r", (23, 24)):
        got.append(x)
        at.append(used[-1])
        if len(got) == 4:
            break
    assert at[:2] == [6, 6] and at[2:] == [24, 24]  # the first pass's two, then the wider pass
    assert all(kind == "straight" for *_x, kind, _q in got)
    qs = [x[1] for x in got]
    assert all(np.abs(qs[i] - qs[j]).max() > 1e-3 for i in range(4) for j in range(i))
