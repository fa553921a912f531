"""Route -> collision-checked trajectory, verified by an independent method."""

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from trussmp import Box, build_step_graph, triangular_prism
from trussmp.motion import (
    MotionStatus,
    RefineOptions,
    SwingOptions,
    check_trajectory,
    load_trajectory,
    plan_motion,
    refine_route,
    time_parameterise,
)


@pytest.fixture(scope="module")
def paper_plan(paper, robot):
    return plan_motion(paper, 9, 21, robot, rng=1)


def test_paper_route_refined_end_to_end(paper_plan, paper, robot):
    mp = paper_plan
    assert mp.status is MotionStatus.FOUND, mp.message
    assert mp.route.nodes == [9, 16, 18, 19, 21] and mp.failures == []
    tr = mp.trajectory
    assert [s["to_node"] for s in tr.swings] == [16, 18, 19, 21]
    assert [s["holding_node"] for s in tr.swings] == [9, 16, 18, 19]
    assert [s["stance"] for s in tr.swings] == ["A", "B", "A", "B"]  # flipping gait
    assert [g["node"] for g in tr.grips] == [9, 16, 18, 19, 21]
    check = check_trajectory(tr, paper, robot)
    assert check.ok, check.summary()
    assert check.max_grip_pos_err_m < 1e-3 and check.max_grip_ang_err_deg < 1.0
    assert check.max_joint_step_deg <= 1.0
    assert check.max_speed_ratio <= 1.0 + 1e-6


def test_last_sample_docked_on_goal(paper_plan, paper, robot):
    tr = paper_plan.trajectory
    dock = robot.dock_pose(tr.q[-1], tr.stance[-1], tr.base_pose[-1])
    assert np.linalg.norm(dock[:3, 3] - paper.xyz[paper.index(21)]) < 1e-4


def test_checker_catches_a_bad_trajectory(paper_plan, paper, robot):
    """The independent check must fail when the trajectory is broken."""
    tr = paper_plan.trajectory
    bad = type(tr)(tr.joint_names, tr.t.copy(), tr.q.copy(), list(tr.stance), list(tr.stance_node),
                   tr.base_pose.copy(), tr.swings, tr.grips, tr.route, tr.meta)
    mid = len(bad) // 3
    bad.q[mid] = bad.q[mid] + np.array([0.0, 1.2, -2.0, 1.0, 0.0])  # a jump, and likely a collision
    c = check_trajectory(bad, paper, robot)
    assert not c.ok


def test_files_round_trip(paper_plan, tmp_path):
    tr = paper_plan.trajectory
    tr.save(tmp_path / "trajectory.json", tmp_path / "trajectory.csv")
    back = load_trajectory(tmp_path / "trajectory.json")
    assert np.allclose(back.q, tr.q) and back.stance == tr.stance
    assert back.truss_path.samefile(tr.truss_path)
    d = json.loads((tmp_path / "trajectory.json").read_text())
    for key in ("format", "robot_urdf", "truss", "joint_names", "samples", "swings"):
        assert key in d
    s = d["samples"][0]
    assert set(s) >= {"t", "q", "stance", "stance_node", "base_pose"}
    header = (tmp_path / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert header[:6] == ["t", *tr.joint_names]


def test_obstacle_across_the_route_is_avoided(paper, robot):
    box = Box("crate", center=paper.xyz[paper.index(18)] + np.array([0.0, 0.0, 0.15]),
              size=np.array([0.5, 0.5, 0.4]))
    truss = paper.with_obstacles([box])
    mp = plan_motion(truss, 9, 21, robot, rng=2)
    assert mp.found, mp.message
    assert 18 not in mp.route.nodes
    check = check_trajectory(mp.trajectory, truss, robot)
    assert check.ok, check.summary()


def test_infeasible_steps_are_replanned(paper, robot):
    """With a 1.6 m reach the route planner proposes steps this robot cannot make."""
    g = build_step_graph(paper, 0, 1.6)
    opts = RefineOptions(swing=SwingOptions(max_checks=2500, attempts=1))
    mp = plan_motion(paper, 9, 21, robot, graph=g, rng=3, options=opts)
    assert mp.found, mp.message
    assert mp.failures and len(mp.routes_tried) == len(mp.failures) + 1
    for f in mp.failures:  # every removed step is named with its reason
        assert f.reason in {"IK unreachable", "grip blocked", "swing not found"}
        assert f"step {f.holding} -> {f.target}" in mp.message
    route = mp.route.nodes
    assert all((a, b) != (f.holding, f.target) for f in mp.failures for a, b in zip(route, route[1:]))
    check = check_trajectory(mp.trajectory, paper, robot)
    assert check.ok, check.summary()


def test_unreachable_goal_is_a_status(paper, robot):
    # only steps longer than the robot's reach: A* proposes, refinement refuses every one
    g = build_step_graph(paper, 1.7, 2.5)
    mp = plan_motion(paper, 9, 21, robot, graph=g, rng=4, options=RefineOptions(max_replans=40))
    assert mp.status is MotionStatus.NO_MOTION
    reasons = {f.reason for f in mp.failures}
    assert "IK unreachable" in reasons and reasons <= {"IK unreachable", "grip blocked", "swing not found"}
    assert "IK unreachable" in mp.message and mp.trajectory is None


def test_refine_reports_failing_step(paper, robot):
    traj, fail = refine_route(paper, [9, 13], robot)  # 9 -> 13 is 3.5 m apart
    assert traj is None and fail is not None
    assert (fail.holding, fail.target, fail.reason) == (9, 13, "IK unreachable")


def test_ompl_swing_planner_by_name(paper, robot):
    opts = RefineOptions(swing=SwingOptions(planner="RRT", direct_first=False))
    traj, fail = refine_route(paper, [9, 16, 18], robot, options=opts, rng=5)
    assert fail is None
    assert {s["method"] for s in traj.swings} == {"RRT"}
    assert check_trajectory(traj, paper, robot).ok


def test_time_parameterisation_limits():
    path = np.array([[0.0, 0.0], [1.0, -0.5], [1.0, 0.5]])
    vmax, amax = np.array([0.5, 0.5]), np.array([1.0, 1.0])
    t, q = time_parameterise(path, vmax, amax)
    v = np.gradient(q, t, axis=0)
    a = np.gradient(v, t, axis=0)
    assert np.all(np.abs(v).max(axis=0) <= vmax * 1.01)
    assert np.all(np.abs(a).max(axis=0) <= amax * 1.05)
    # rests at the middle waypoint
    k = int(np.argmin(np.abs(q - path[1]).sum(axis=1)))
    assert np.allclose(q[k], path[1]) and np.allclose(v[k], 0, atol=1e-2)
    assert np.degrees(np.abs(np.diff(q, axis=0)).max()) <= 1.0


def test_same_seed_same_trajectory(paper, robot):
    opts = RefineOptions(swing=SwingOptions(direct_first=False))  # every swing through OMPL
    a = plan_motion(paper, 9, 21, robot, rng=5, options=opts).trajectory
    b = plan_motion(paper, 9, 21, robot, rng=5, options=opts).trajectory
    assert a.q.shape == b.q.shape and np.array_equal(a.q, b.q) and np.array_equal(a.t, b.t)


def test_blocked_start_grip_stops_at_once(paper, robot):
    folded = (0.0, 0.0, 3.1, 0.0, 0.0)  # the knee folded onto itself: never collision-free
    mp = plan_motion(paper, 9, 21, robot, options=RefineOptions(stow=folded))
    assert mp.status is MotionStatus.NO_MOTION
    assert len(mp.routes_tried) == 1 and [f.reason for f in mp.failures] == ["start grip blocked"]
    assert mp.message.startswith("start node 9:")


@st.composite
def motion_query(draw):
    t = triangular_prism(draw(st.integers(1, 3)), draw(st.integers(1, 3)), draw(st.integers(2, 3)))
    ids = t.node_ids.tolist()
    s = draw(st.sampled_from(ids))
    g = draw(st.sampled_from([i for i in ids if i != s]))
    blocked = draw(st.sets(st.sampled_from([i for i in ids if i not in (s, g)]), max_size=3))
    return t.with_blocked(blocked), s, g


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(motion_query(), st.integers(0, 1000))
def test_random_trusses_plan_or_say_why(robot, q, seed):
    """On random trusses a plan is either verified by the independent check, or a status with reasons."""
    truss, s, g = q
    opts = RefineOptions(swing=SwingOptions(max_checks=2000, attempts=1), max_replans=6)
    mp = plan_motion(truss, s, g, robot, rng=seed, options=opts)
    if mp.found:
        tr = mp.trajectory
        assert tr.route[0] == s and tr.route[-1] == g and not set(tr.route) & truss.blocked_nodes
        check = check_trajectory(tr, truss, robot)
        assert check.ok, check.summary()
    else:
        assert mp.status in (MotionStatus.NO_ROUTE, MotionStatus.NO_MOTION) and mp.trajectory is None
        assert mp.message
        if mp.status is MotionStatus.NO_MOTION:
            assert mp.failures


def test_paper_plan_states_the_robots_reach(paper_plan):
    r = paper_plan.reach
    assert r["source"] == "robot" and r["min"] == 0.0
    assert 1.405 <= r["max"] < 1.574  # every paper step, not the 1.574 m diagonals: the paper's route
    assert paper_plan.to_dict()["reach"] == r


def test_wall_clock_safety_stop_is_a_status_not_another_plan(paper, robot):
    opts = RefineOptions(swing=SwingOptions(direct_first=False, time_limit=1e-9))
    mp = plan_motion(paper, 9, 21, robot, options=opts)
    assert mp.status is MotionStatus.TIME_LIMIT and mp.trajectory is None
    assert len(mp.routes_tried) == 1 and [f.reason for f in mp.failures] == ["time limit"]
    assert "safety stop" in mp.message


def test_swing_budget_counts_validity_checks(paper, robot):
    """An impossible swing stops after max_checks validity checks per attempt, not after some seconds."""
    from trussmp.motion.swing import plan_swing

    class Wall:  # joint 3 may not cross 0: start and goal lie on either side
        def is_valid(self, q):
            return abs(q[2]) > 0.3

        def is_motion_valid(self, a, b, resolution=None):
            return bool(np.all([self.is_valid(a + t * (b - a)) for t in np.linspace(0, 1, 50)]))

    start, goal = np.array([0, 0, -1.0, 0, 0]), np.array([0, 0, 1.0, 0, 0])
    opts = SwingOptions(max_checks=700, attempts=2)
    a = plan_swing(Wall(), start, goal, robot.lower, robot.upper, opts)
    assert not a.ok and not a.timed_out and "700 checks" in a.message
    assert 2 * 700 <= a.checks < 2 * 700 + 400  # stopped by the count, within one planner iteration


def test_refinement_puts_back_the_callers_ompl_seed(paper, robot):
    from ompl import util as ou

    from trussmp.motion.swing import seed_ompl

    seed_ompl(4242)
    first = ou.RNG().uniform01()
    refine_route(paper, [9, 16, 18], robot, options=RefineOptions(swing=SwingOptions(direct_first=False)), rng=2)
    assert ou.RNG().uniform01() == first  # the caller's sequence starts again, not trussmp's


def test_removed_steps_one_per_line(tmp_path, capsys):
    from trussmp.cli import main

    code = main(["plan", "--truss", "paper", "--start", "9", "--goal", "21", "--reach-max", "1.6",
                 "--swing-checks", "1500", "--seed", "3", "--no-verify", "--out", str(tmp_path / "p")])
    out = capsys.readouterr().out
    lines = [ln for ln in out.splitlines() if ln.startswith("  step ")]
    assert code == 0 and "removed step(s):" in out
    assert len(lines) >= 2 and all(ln.count("step ") == 1 for ln in lines)
