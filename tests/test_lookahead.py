"""Approach lookahead along a route, and the compact biped for dense lattices."""

from __future__ import annotations

import numpy as np
import pytest

from trussmp.collision import Scene
from trussmp.generators import cubic_lattice
from trussmp.motion import check_trajectory
from trussmp.motion.failures import IK_UNREACHABLE
from trussmp.motion.grips import MIN_STRUT_ANGLE, hinted_first, strut_clearance
from trussmp.motion.lookahead import ApproachLookahead
from trussmp.motion.refine import RefineOptions, plan_motion
from trussmp.truss import models_dir


@pytest.fixture(scope="module")
def compact():
    from trussmp.robot import load_robot

    return load_robot(models_dir() / "cellular_compact.yaml")


def _node(x: int, y: int, z: int, nx: int = 4, ny: int = 4) -> int:
    return 1 + x + nx * y + nx * ny * z


def test_hinted_first_moves_only_a_matching_candidate():
    c = [np.array([0.0, 0, 1]), np.array([1.0, 0, 0]), np.array([0.0, 1, 0])]
    out = hinted_first(c, np.array([0.0, 1, 0.001]))
    assert [tuple(v) for v in out] == [(0, 1, 0), (0, 0, 1), (1, 0, 0)]
    assert hinted_first(c, np.array([1.0, 1, 0])) is c  # 45 deg from every candidate: order kept
    assert hinted_first(c, None) is c


def test_lookahead_plans_coplanar_free_approaches_along_an_edge_and_down_a_face(robot):
    # along the top edge of a 4 x 4 x 3 lattice, round its corner, then down the side face: with
    # the biped the approach across the first edge must already lean out of the side face
    t = cubic_lattice(4, 4, 3)
    route = [_node(0, 2, 2), _node(0, 1, 2), _node(0, 0, 2), _node(1, 0, 2), _node(2, 0, 2), _node(2, 0, 1)]
    la = ApproachLookahead(Scene(t, robot, 0.005), robot, t, None, 0.08)
    assert la.screen(route) == []
    assert la.start(route[0], route[1]) is not None
    plan = [la(h, n) for h, n in zip(route[:-1], route[1:])]
    assert all(a is not None for a in plan)
    for k, a in enumerate(plan):
        assert strut_clearance(t, route[k], a[None])[0] >= MIN_STRUT_ANGLE - 1e-9
    xyz = t.xyz
    for k in range(len(plan) - 1):  # the biped's landing approach lies in the plane of the holding one and the step
        step = xyz[t.index(route[k + 1])] - xyz[t.index(route[k])]
        n = np.cross(plan[k], step)
        if np.linalg.norm(n) > 1e-6:
            assert abs(plan[k + 1] @ n / np.linalg.norm(n)) < 1e-6
        holder = "A" if k % 2 == 0 else "B"
        assert la.docks_ok(holder, route[k], plan[k], route[k + 1], plan[k + 1])[0]
    again = ApproachLookahead(Scene(t, robot, 0.005), robot, t, None, 0.08)
    assert again.screen(route) == []
    assert all(np.array_equal(la(h, n), again(h, n)) for h, n in zip(route[:-1], route[1:]))  # deterministic


def test_lookahead_names_the_step_no_sequence_makes(compact):
    t = cubic_lattice(4, 4, 3)
    route = [_node(0, 0, 2), _node(1, 0, 2), _node(3, 0, 2)]  # 2 m: beyond the chain's 1.82 m
    la = ApproachLookahead(Scene(t, compact, 0.005), compact, t, None, 0.08)
    bad = la.screen(route)
    assert len(bad) == 1 and (bad[0].holding, bad[0].target) == (route[1], route[2])
    assert bad[0].reason == IK_UNREACHABLE and "lookahead" in bad[0].detail
    assert la(route[0], route[1]) is None  # no hint from a failed search


def test_shipped_compact_robot_and_urdf(compact):
    from trussmp.motion.grips import approaches_plane_bound
    from trussmp.robot import load_robot_spec, spec_to_urdf
    from trussmp.robot.reach import robot_reach

    spec = load_robot_spec(models_dir() / "cellular_compact.yaml")
    assert (models_dir() / "cellular_compact.urdf").read_bytes() == spec_to_urdf(spec).encode()
    assert compact.nq == 5 and approaches_plane_bound(compact) and np.isclose(compact.max_reach, 1.2)
    r = robot_reach(compact).max
    assert 1.0 < r < 2**0.5  # a 1 m cubic lattice's edges are steps at its own reach, its face diagonals not


def test_compact_robot_with_lookahead_walks_inside_a_cubic_lattice(compact):
    t = cubic_lattice(4, 4, 4)
    a, b = _node(1, 1, 1), _node(2, 2, 2)  # interior nodes: six struts each
    mp = plan_motion(t, a, b, compact, rng=0, options=RefineOptions(lookahead=True))
    assert mp.found, mp.message
    deg = np.bincount(t.strut_indices.ravel(), minlength=t.n_nodes)
    assert all(deg[t.index(n)] == 6 for n in mp.route.nodes)  # every grip between six struts
    assert np.isclose(mp.route.length, 3.0)  # edge steps only at the robot's own reach
    assert check_trajectory(mp.trajectory, t, compact).ok
