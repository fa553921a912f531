"""Step feasibility by class: a docked pose from some free approach, tested once per step class."""

from __future__ import annotations

import numpy as np

from trussmp import build_step_graph
from trussmp.collision import Scene
from trussmp.generators import cubic_lattice
from trussmp.motion.failures import IK_UNREACHABLE
from trussmp.motion.feasibility import step_feasible
from trussmp.motion.grips import MIN_STRUT_ANGLE, strut_clearance
from trussmp.motion.refine import RefineOptions, plan_motion


def test_an_edge_step_is_feasible_and_a_far_one_is_out_of_reach(robot):
    t = cubic_lattice(4, 4, 4)
    scene = Scene(t, robot, 0.005)
    f = step_feasible(scene, robot, t, 1, 2, 0.08, seed=0)
    assert f.ok and f.hold is not None
    assert strut_clearance(t, 1, f.hold[None])[0] >= MIN_STRUT_ANGLE - 1e-9
    far = step_feasible(scene, robot, t, 1, 4, 0.08, seed=0)  # 3 m along an edge: beyond the 1.68 m chain
    assert not far.ok and far.failure.reason == IK_UNREACHABLE and far.failure.detail.startswith("out of reach")
    again = step_feasible(scene, robot, t, 1, 2, 0.08, seed=0)
    assert again.ok and np.array_equal(again.hold, f.hold)  # deterministic


def test_screening_keeps_the_paper_route(paper, robot):
    g = build_step_graph(paper, 0.0, 1.41)
    mp = plan_motion(paper, 9, 21, robot, graph=g, rng=0, options=RefineOptions(precheck=True))
    assert mp.found and mp.route.nodes == [9, 16, 18, 19, 21]
