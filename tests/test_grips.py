"""Approach candidates from a node's free cone, and the reasons given when there is none."""

import numpy as np
import pytest

from trussmp import Box, Truss, cubic_lattice, octet_lattice
from trussmp.motion import MotionStatus, plan_motion
from trussmp.motion.grips import (
    MIN_STRUT_ANGLE,
    approaches_plane_bound,
    fibonacci_sphere,
    free_directions,
    landing_candidates,
    start_candidates,
    strut_directions,
)


def _min_angle(truss, node, dirs):
    d = strut_directions(truss, node)
    return float(np.degrees(np.arccos(np.clip(np.asarray(dirs) @ d.T, -1, 1))).min())


@pytest.mark.parametrize("plane_bound", [True, False])
def test_candidates_never_within_min_angle_of_a_strut(plane_bound):
    for truss in (cubic_lattice(3, 3, 3), octet_lattice(2, 2, 2)):
        rng = np.random.default_rng(0)
        for _ in range(30):
            h, t = (int(v) for v in rng.choice(truss.node_ids, 2, replace=False))
            approach = rng.normal(size=3)
            cands = landing_candidates(truss, approach / np.linalg.norm(approach), h, t, plane_bound=plane_bound)
            if cands:
                assert _min_angle(truss, t, cands) >= MIN_STRUT_ANGLE - 1e-9
            assert _min_angle(truss, h, start_candidates(truss, h) or [[0, 0, 1]]) >= MIN_STRUT_ANGLE - 1e-9 \
                or not start_candidates(truss, h)


def test_interior_cubic_node_has_a_free_cone_beyond_the_axes():
    t = cubic_lattice(3, 3, 3)
    centre = 14  # (1, 1, 1): a strut along every axis direction
    dirs, clr = free_directions(t, centre)
    assert len(dirs) > 0 and np.all(clr >= MIN_STRUT_ANGLE)
    assert np.isclose(clr[0], np.degrees(np.arccos(1 / np.sqrt(3))), atol=0.5)  # a cube diagonal is the clearest
    assert all(np.abs(a).max() < 0.99 for a in start_candidates(t, centre))  # no axis survives


def test_plane_bound_candidates_lie_in_the_plane():
    t = cubic_lattice(3, 3, 3)
    h = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    step = t.xyz[t.index(23)] - t.xyz[t.index(14)]
    n = np.cross(h, step)
    for a in landing_candidates(t, h, 14, 23, plane_bound=True):
        assert abs(a @ n) < 1e-9


def test_obstacles_remove_approaches():
    t = cubic_lattice(2, 2, 1)
    free_up = [a for a in free_directions(t, 1)[0] if a[2] > 0.9]
    assert free_up
    boxed = t.with_obstacles([Box("lid", center=np.array([0.0, 0.0, 0.35]), size=np.array([0.3, 0.3, 0.2]))])
    assert not [a for a in free_directions(boxed, 1)[0] if a[2] > 0.9]


def test_which_robots_are_plane_bound(robot):
    from trussmp.robot import load_robot
    from trussmp.truss import models_dir

    assert approaches_plane_bound(robot)
    assert not approaches_plane_bound(load_robot(models_dir() / "cellular_7dof.yaml"))


def _hedgehog(n_spokes=150):
    """A ball head boxed in by struts: spokes in every direction, less than 2 x 20 deg apart."""
    dirs = fibonacci_sphere(n_spokes)
    xyz = np.vstack([[0.0, 0.0, 0.0], 1.0 * dirs])
    struts = np.column_stack([np.ones(n_spokes, int), np.arange(2, n_spokes + 2)])
    return Truss(np.arange(1, n_spokes + 2), xyz, struts, name="hedgehog")


def test_boxed_in_node_has_an_empty_free_cone():
    t = _hedgehog()
    assert len(free_directions(t, 1)[0]) == 0 and start_candidates(t, 1) == []
    assert len(free_directions(t, 2)[0]) > 0


def test_boxed_in_start_and_goal_give_a_clear_reason(robot):
    t = _hedgehog()
    mp = plan_motion(t, 1, 2, robot)
    assert mp.status is MotionStatus.NO_MOTION
    assert "no free approach at node 1" in mp.message and len(mp.routes_tried) == 1
    mp = plan_motion(t, 2, 1, robot)
    assert mp.status is MotionStatus.NO_MOTION
    assert "goal node 1: no free approach" in mp.message and len(mp.routes_tried) == 1


@pytest.mark.parametrize("family", ["cubic", "octet", "mast", "ring"])
def test_corner_to_corner_plan_on_each_family(family, robot):
    from trussmp import mast, ring_segment
    from trussmp.motion import check_trajectory

    truss = {"cubic": lambda: cubic_lattice(4, 4, 4), "octet": lambda: octet_lattice(1, 1, 1),
             "mast": lambda: mast(4, sides=3), "ring": lambda: ring_segment(4, radius=5.0, angle_deg=45.0)}[family]()
    goal = int(truss.node_ids[-1])
    # every family at the robot's own reach (cubic: the 1.414 m face diagonals are steps too;
    # most cannot be refined, and learning their failures by step class routes around them)
    mp = plan_motion(truss, 1, goal, robot, rng=1)
    assert mp.reach["source"] == "robot"
    assert mp.found, mp.message
    assert mp.route.nodes[0] == 1 and mp.route.nodes[-1] == goal
    check = check_trajectory(mp.trajectory, truss, robot)
    assert check.ok, check.summary()
    # every landing approach in the plan keeps clear of the struts at its node
    for g in mp.trajectory.grips:
        assert _min_angle(truss, g["node"], [g["approach"]]) >= MIN_STRUT_ANGLE - 1e-6


def test_out_of_reach_step_says_so(paper, robot):
    from trussmp.motion import refine_route

    traj, fail = refine_route(paper, [9, 13], robot)  # 3.5 m apart, the chain reaches 1.68 m
    assert traj is None and fail.detail.startswith("out of reach") and "1.68 m" in fail.detail


def test_nodes_whose_every_step_failed_are_named(paper):
    from trussmp import build_step_graph
    from trussmp.motion.failures import IK_UNREACHABLE, SWING_NOT_FOUND, StepFailure, cut_off_nodes

    g = build_step_graph(paper)
    nbrs = [int(paper.node_ids[j]) for j in g.neighbors(paper.index(9))]
    fails = [StepFailure(9, n, IK_UNREACHABLE, "out of reach: far") for n in nbrs[:-1]]
    assert 9 not in cut_off_nodes(g, fails)  # one step out of 9 is still untried
    fails.append(StepFailure(nbrs[-1], 9, SWING_NOT_FOUND, "RRTConnect: no solution"))
    assert cut_off_nodes(g, fails)[9] == ["out of reach", SWING_NOT_FOUND]


def test_shipped_7dof_robot_and_urdf():
    from trussmp.robot import load_robot, load_robot_spec, spec_to_urdf
    from trussmp.truss import models_dir

    spec = load_robot_spec(models_dir() / "cellular_7dof.yaml")
    assert (models_dir() / "cellular_7dof.urdf").read_bytes() == spec_to_urdf(spec).encode()
    r = load_robot(models_dir() / "cellular_7dof.yaml")
    assert r.nq == 7 and np.isclose(r.max_reach, 1.68)
    # a grip out of the step's plane, which the biped cannot make, docks with the 7-DOF chain
    from trussmp.robot import solve_grip_ik

    base = np.eye(4)
    target, approach = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.5, 1.0]) / np.hypot(0.5, 1.0)
    sols = solve_grip_ik(r, "A", base, target, approach, rng=np.random.default_rng(0))
    assert sols
    T = r.dock_pose(sols[0], "A", base)
    assert np.linalg.norm(T[:3, 3] - target) < 1e-3 and T[:3, 2] @ approach > np.cos(np.radians(0.1))
    from trussmp.robot import load_robot as load_default

    assert not solve_grip_ik(load_default(), "A", base, target, approach, rng=np.random.default_rng(0))
