"""The short 7-DOF climber sized to the octet lattice (models/cellular_octet.yaml)."""

from __future__ import annotations

import numpy as np
import pytest

from trussmp.generators import octet_lattice
from trussmp.motion import check_trajectory
from trussmp.motion.grips import strut_directions
from trussmp.motion.refine import plan_motion
from trussmp.robot import load_robot, load_robot_spec
from trussmp.robot.reach import robot_reach
from trussmp.robot.urdf import spec_to_urdf
from trussmp.truss import models_dir

MODEL = models_dir() / "cellular_octet.yaml"


@pytest.fixture(scope="module")
def octet_robot():
    return load_robot(MODEL)


def _node(truss, p) -> int:
    return int(truss.node_ids[int(np.argmin(np.linalg.norm(truss.xyz - np.asarray(p, float), axis=1)))])


def test_octet_robot_loads_and_its_urdf_is_regenerated_byte_for_byte(octet_robot):
    spec = load_robot_spec(MODEL)
    assert (models_dir() / "cellular_octet.urdf").read_bytes() == spec_to_urdf(spec).encode()
    assert octet_robot.nq == 7
    assert max(m.radius for m in spec.modules) <= 0.05  # every body passes a 0.189 m window with room


def test_octet_robot_reach_holds_the_nearest_neighbour_steps_only(octet_robot):
    r = robot_reach(octet_robot).max
    assert 0.5**0.5 < r < 1.0  # the 0.707 m struts, not the 1 m axis distances of a 1 m octet lattice


def test_octet_robot_plans_a_step_between_interior_nodes_verified(octet_robot):
    t = octet_lattice(2, 2, 2)
    a, b = _node(t, (1, 1, 1)), _node(t, (1.5, 1.5, 1))
    assert len(strut_directions(t, a)) == 12 and len(strut_directions(t, b)) == 12
    plan = plan_motion(t, a, b, octet_robot, rng=0)
    assert plan.found, plan.message
    assert plan.route.nodes == [a, b]
    rep = check_trajectory(plan.trajectory, t, octet_robot)
    assert rep.ok, rep.summary()

