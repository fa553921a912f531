"""The independent Pinocchio + coal verifier."""

import subprocess
import sys

import numpy as np
import pytest
from test_collision import OUT9, StandInRobot, _thin_strut_truss, pose

from trussmp.collision import Stance
from trussmp.errors import TrussmpError
from trussmp.verify import Verifier, verify_configurations


@pytest.fixture(scope="module")
def truss(paper):
    return paper


def test_does_not_import_the_fcl_scene():
    code = "import sys, trussmp.verify; assert 'trussmp.collision' not in sys.modules; assert 'fcl' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_clean_trajectory_has_no_failures(truss, robot):
    st = Stance("A", 9, pose(truss.xyz[truss.index(9)], OUT9))
    qs = np.linspace(np.zeros(5), [0.5, 0.2, -0.3, 0.2, 0.4], 6)
    assert verify_configurations(truss, robot, qs, st) == []


def test_segment_through_a_thin_strut_fails_between_samples(robot):
    base = pose([0, 0, 0], [0, 0, 1])
    tr = _thin_strut_truss(base)
    st = Stance("A", 1, base)
    qs = np.array([[0.0, -0.5, 0, 0, 0], [0.0, 0.5, 0, 0, 0]])
    assert verify_configurations(tr, robot, qs, st, resolution=None) == []  # samples alone are clean
    fails = verify_configurations(tr, robot, qs, st, resolution=0.01)
    assert len(fails) == 1 and fails[0].index == 0 and 0.0 < fails[0].t < 1.0
    assert any("strut 0 (nodes 2-3)" in c for c in fails[0].contacts)
    assert "segment 0->1" in str(fails[0])


def test_failing_sample_names_what_collides(truss, robot):
    k = next(k for k, (a, b) in enumerate(truss.struts.tolist()) if 9 in (a, b))
    a, b = truss.struts[k]
    p9 = truss.xyz[truss.index(9)]
    st = Stance("A", 9, pose(p9, truss.xyz[truss.index(b if a == 9 else a)] - p9))
    fails = verify_configurations(truss, robot, np.zeros((1, 5)), [st])
    assert len(fails) == 1 and fails[0].t == 0.0
    assert any(f"strut {k} (nodes {a}-{b})" in c for c in fails[0].contacts)


def test_stance_changes_are_not_segments(truss, robot):
    """A re-grip switches stance between two samples: no straight segment is checked across it."""
    q = np.array([0.3, 0.4, -0.8, 0.4, 0.0])
    base = pose(truss.xyz[truss.index(9)], OUT9)
    st_a = Stance("A", 9, base)
    st_b = Stance("B", 9, base)
    v = Verifier(truss, robot)
    assert v.is_valid(q, st_a) and v.is_valid(q, st_b)
    fails = verify_configurations(truss, robot, [q, q], [st_a, st_b], verifier=v)
    assert fails == []


def test_allowed_contacts_match_the_rule(robot):
    q = np.array([0.3, 0.6, -1.2, 0.6, 0.2])
    base = pose([0.0, 0.0, 0.0], [0, 0, 1])
    D = robot.dock_pose(q, "A", base)
    from trussmp.truss import Truss

    away = Truss([1, 2, 3], [base[:3, 3], D[:3, 3], D[:3, 3] - 0.9 * D[:3, 2]], [[2, 3]])
    into = Truss([1, 2, 3], [base[:3, 3], D[:3, 3], D[:3, 3] + 0.9 * D[:3, 2]], [[2, 3]])
    allowed = Stance("A", 1, base, allowed={"B": {2}})
    assert not Verifier(away, robot, 0.01).is_valid(q, Stance("A", 1, base))
    assert Verifier(away, robot, 0.01).is_valid(q, allowed)
    assert not Verifier(into, robot, 0.01).is_valid(q, allowed)


def test_urdf_must_match_the_collision_shapes(truss):
    with pytest.raises(TrussmpError, match="does not match"):
        Verifier(truss, StandInRobot(radius_error=0.002))
    Verifier(truss, StandInRobot())


def test_stances_length_checked(truss, robot):
    st = Stance("A", 9, pose(truss.xyz[truss.index(9)], OUT9))
    with pytest.raises(TrussmpError, match="stances"):
        verify_configurations(truss, robot, np.zeros((3, 5)), [st, st])
