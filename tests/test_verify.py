"""The independent Pinocchio + coal verifier."""

import json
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


def test_radii_come_from_the_urdf(truss):
    """The verifier sees what the URDF says, not the planner's shapes: a fatter URDF collides more."""
    st = Stance("B", 16, pose(truss.xyz[truss.index(16)], [0.0, 0.0, 1.0]))
    Q = np.random.default_rng(3).uniform(-3.1, 3.1, (200, 5))
    thin = Verifier(truss, StandInRobot(), 0.0)
    fat = Verifier(truss, StandInRobot(radius_error=0.02), 0.0)
    ok_thin = np.array([thin.is_valid(q, st) for q in Q])
    ok_fat = np.array([fat.is_valid(q, st) for q in Q])
    assert not np.any(ok_fat & ~ok_thin) and np.sum(ok_thin & ~ok_fat) >= 5


def _flat_urdf(robot):
    """The robot's URDF with every capsule (cylinder + two end spheres) replaced by one flat cylinder."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(robot.urdf)
    shapes = {s.link: s for s in robot.collision_shapes()}
    for link in root.findall("link"):
        s = shapes.get(link.get("name"))
        if s is None or s.kind != "capsule":
            continue
        for tag in ("collision", "visual"):
            for el in link.findall(tag):
                if el.find("geometry/sphere") is not None:
                    link.remove(el)
                else:
                    el.find("geometry/cylinder").set("length", repr(s.dims[1] + 2 * s.dims[0]))
    return ET.tostring(root, encoding="unicode")


def test_no_shape_substitution_a_flat_rim_is_seen(robot):
    """A small ball just past the rim of l1's knee end: it hits a flat cylinder, not the capsule."""
    from trussmp.truss import Truss

    q = np.zeros(5)
    end = robot.shape_placements(q, "A")[3] @ np.array([0.0, 0.0, 0.36, 1.0])  # l1's flat end centre
    probe = end[:3] + np.array([0.043, 0.0, 0.003])
    tr = Truss([1, 2, 3], [[3.0, 0.0, 0.0], probe, probe + np.array([1.0, 0.0, 0.0])], [[2, 3]], node_radius=0.005,
               strut_radius=0.002)
    st = Stance("A", 1, np.eye(4))
    assert Verifier(tr, robot, 0.0).is_valid(q, st)
    flat = Verifier(tr, _flat_urdf(robot), 0.0, joint_names=robot.joint_names)
    assert flat.collisions(q, st) == ["link l1 <-> node 2"]


def test_self_collision_two_joints_apart(truss, robot):
    """l1 and l2 (one cell, the knee, between them) meet past 137.3 deg; neighbours never count."""
    v = Verifier(truss, robot, 0.0)
    far = Stance("A", 9, pose([50.0, 50.0, 50.0], [0.0, 0.0, 1.0]))
    assert v.is_valid(np.radians([0, 0, 135, 0, 0]), far)
    assert v.collisions(np.radians([0, 0, 139, 0, 0]), far) == ["self: link l1 <-> link l2"]


def test_cost_follows_the_neighbourhood(robot):
    """Per stance only the static shapes within reach are in the coal trees."""
    from trussmp.generators import triangular_prism

    big = triangular_prism(8, 8, 2)
    v = Verifier(big, robot)
    n0 = int(big.node_ids[0])
    st = Stance("A", n0, pose(big.xyz[0], [0.0, 0.0, 1.0]))
    v.activate(st)
    near = len(v.near("body"))
    assert 0 < near < len(v.statics.objs) / 3
    # nothing outside the reach bound can be touched: the bound covers the robot at any q
    rng = np.random.default_rng(1)
    for q in rng.uniform(robot.lower, robot.upper, (200, 5)):
        P = robot.shape_placements(q, "A", st.base_pose)[:, :3, 3]
        assert np.linalg.norm(P - st.base_pose[:3, 3], axis=1).max() < v.urdf.reach["A"]


def test_check_files_paper_plan_at_margin_0(tmp_path, paper, robot):
    """The written plan, read back from trajectory.json + truss + URDF alone, is collision-free at margin 0."""
    from trussmp.motion import plan_motion
    from trussmp.verify import check_files

    mp = plan_motion(paper, 9, 21, robot, rng=1)
    assert mp.found and mp.route.nodes == [9, 16, 18, 19, 21]
    tr = mp.trajectory
    tr.robot_urdf_path = robot.write_urdf(tmp_path / "robot.urdf")
    tr.save(tmp_path / "trajectory.json")
    assert check_files(tmp_path) == []
    # the check reads the URDF file: a robot 3 cm fatter there fails the same trajectory
    text = (tmp_path / "robot.urdf").read_text()
    import re

    fat = re.sub(r'radius="([0-9.]+)"', lambda m: f'radius="{float(m.group(1)) + 0.03!r}"', text)
    (tmp_path / "robot.urdf").write_text(fat)
    fails = check_files(tmp_path / "trajectory.json", resolution=None)
    assert fails and all(f.t == 0.0 for f in fails)


def test_check_files_names_a_missing_urdf(tmp_path, paper, robot):
    from trussmp.errors import TrajectoryFileError
    from trussmp.verify import check_files

    (tmp_path / "trajectory.json").write_text(json.dumps({"truss": str(paper.source), "robot_urdf": "gone.urdf"}))
    with pytest.raises(TrajectoryFileError, match="robot_urdf"):
        check_files(tmp_path)


def test_stances_length_checked(truss, robot):
    st = Stance("A", 9, pose(truss.xyz[truss.index(9)], OUT9))
    with pytest.raises(TrussmpError, match="stances"):
        verify_configurations(truss, robot, np.zeros((3, 5)), [st, st])
