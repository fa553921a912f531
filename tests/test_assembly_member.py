"""Members as payloads: member, grasps, handovers, the held member in the FCL scene, its URDF link, the file check."""

import math

import numpy as np
import pytest

from trussmp.assembly import (
    Depot,
    Grasp,
    HeldMember,
    HoldingRobot,
    Member,
    MemberError,
    check_handover,
    check_holdable,
    held_urdf,
    member_from_json,
)
from trussmp.assembly.member import rot_x, translation
from trussmp.collision import Scene, Stance
from trussmp.errors import TrussmpError
from trussmp.motion.swing import SwingOptions, ompl_seeded, plan_swing
from trussmp.verify import Verifier, verify_configurations


@pytest.fixture(scope="module")
def sec5():
    from trussmp.assembly.sec5 import build_sec5

    return build_sec5()


def test_seated_pose_puts_the_ends_on_the_ball_centres(paper):
    p0, p1 = paper.xyz[paper.index(20)], paper.xyz[paper.index(13)]
    m = Member("m", float(np.linalg.norm(p1 - p0)))
    P = m.seated_pose(p0, p1)
    e0, e1 = m.ends(P)
    assert np.allclose(e0, p0) and np.allclose(e1, p1)
    assert m.seat_error(P, p0, p1) < 1e-12
    with pytest.raises(MemberError, match="apart"):
        Member("short", 0.9).seated_pose(p0, p1)


def test_grasp_round_trip_and_from_poses():
    m = Member("m", 0.99)
    g = Grasp("B", 0.3, 0.7, True, -0.4)
    D = g.dock_in_member(m)
    assert np.allclose(D @ g.member_in_dock(m), np.eye(4))
    M = translation(1.0, 2.0, 3.0) @ rot_x(0.3)
    back = Grasp.from_poses(m, "B", M @ D, M)
    assert back.s == pytest.approx(0.3) and back.roll == pytest.approx(0.7) and back.spin == pytest.approx(-0.4)
    with pytest.raises(MemberError, match="off its axis"):
        Grasp.from_poses(m, "B", M @ D @ translation(0, 0, 0.01), M)


def test_bad_members_and_grasps_are_one_line_errors():
    for kwargs, msg in (({"length": -1.0}, "length"), ({"length": 0.1}, "no tube"), ({"length": 1.0, "radius": 0},
                                                                                       "radius")):
        with pytest.raises(MemberError, match=msg) as e:
            Member("m", **kwargs)
        assert "\n" not in str(e.value)
    with pytest.raises(MemberError, match="not on its tube"):
        Grasp("A", 0.01).check(Member("m", 1.0))
    with pytest.raises(MemberError, match="unknown field"):
        member_from_json({"name": "m", "length": 1.0, "colour": 1})
    with pytest.raises(MemberError, match="gripper"):
        Grasp("C", 0.5)
    assert issubclass(MemberError, TrussmpError)


def test_a_member_longer_than_any_gripper_holds_is_refused(sec5):
    spec = sec5.robots["assembly"].spec
    long = Member("long", 1.5)
    for g in ("A", "B"):
        with pytest.raises(MemberError, match=r"longer than gripper .* can hold \(1\.200 m\)") as e:
            check_holdable(long, spec, g)
        assert "\n" not in str(e.value)
    with pytest.raises(MemberError, match="longer"):
        HoldingRobot(sec5.robots["transfer"], HeldMember(long, Grasp("B", 0.75)))
    with pytest.raises(MemberError, match="wider"):
        check_holdable(Member("fat", 1.0, radius=0.05), spec, "B")
    check_holdable(sec5.member, spec, "B")  # the paper truss's member fits


def test_default_limit_applies_without_the_module_field(robot):
    check_holdable(Member("ok", 1.4), robot.spec, "A")
    with pytest.raises(MemberError, match=r"1\.500 m"):
        check_holdable(Member("m", 1.6), robot.spec, "A")


def test_handover_with_disagreeing_grasps_is_refused(sec5):
    m = sec5.member
    P = m.seated_pose(*(sec5.truss_after.xyz[sec5.truss_after.index(n)] for n in (20, 13)))
    d, a = check_handover(m, P, P @ translation(0.0009))
    assert d == pytest.approx(0.0009) and a == pytest.approx(0.0)
    with pytest.raises(MemberError, match=r"1\.50 mm"):
        check_handover(m, P, P @ translation(0.0, 0.0015))
    with pytest.raises(MemberError, match="deg apart"):
        check_handover(m, P, P @ rot_x(math.radians(1.2)))
    # the Sec. 5 scene's two grasps agree (from both robots' kinematics)
    assert sec5.handover[0] < 1e-9 and sec5.handover[1] < 1e-6


def test_depot_pose_and_rack(paper):
    d = Depot("rack", node=9, offset=(0.0, 0.0, 0.5))
    assert np.allclose(d.member_pose(paper)[:3, 3], paper.xyz[paper.index(9)] + [0, 0, 0.5])
    with pytest.raises(MemberError, match="not in the truss"):
        Depot("rack", node=999).member_pose(paper)
    with pytest.raises(MemberError, match="pose or a node"):
        Depot("nowhere")


def test_held_member_shape_matches_its_urdf_link(sec5):
    from trussmp.verify.urdf_robot import UrdfRobot

    r = sec5.robots["assembly"]
    hr = sec5.holding("assembly")
    shapes = hr.collision_shapes()
    assert len(shapes) == len(r.collision_shapes()) + 1
    ms = shapes[-1]
    assert ms.kind == "cylinder" and ms.gripper is None and ms.index == len(r.cell_names)
    u = UrdfRobot(hr.urdf, 0.0, joint_names=r.joint_names)
    i = u.link.index("member_m20_13")
    assert u.group[i] == "body"
    q = np.radians([30.0, -50.0])
    import pinocchio as pin

    from trussmp.verify.urdf_robot import frame

    B = sec5.bases["assembly"]
    u.place(q, frame(B[:3, :3], B[:3, 3]), "A", range(len(u.objs)))
    M_urdf = u.gdata.oMg[i].homogeneous
    M_plan = hr.link_placements(q, "A", B)[-1] @ ms.offset
    assert np.allclose(M_urdf, M_plan, atol=1e-9)
    # the member is checked against the cell next to the holding gripper, not against the gripper
    pairs = {tuple(p) for p in Scene(sec5.truss_before, hr).self_pairs.tolist()}
    n = len(shapes) - 1
    assert (n - 2, n) in pairs and (n - 1, n) not in pairs
    assert held_urdf(r, hr.held).count("<collision>") == r.urdf.count("<collision>") + 1
    assert pin is not None


def test_carried_member_collides_with_a_strut_and_the_planner_avoids_it(sec5):
    """The straight joint path sweeps the held member through strut 8-20; RRTConnect goes round."""
    r, hr = sec5.robots["assembly"], sec5.holding("assembly")
    st = Stance("A", 12, sec5.bases["assembly"])
    loaded = Scene(sec5.truss_before, hr).checker(st)
    empty = Scene(sec5.truss_before, r).checker(st)
    a, b = np.radians([-90.0, 0.0]), np.radians([-90.0, 45.0])
    assert empty.is_motion_valid(a, b)  # without the member the straight swing is free
    assert not loaded.is_motion_valid(a, b)
    mid = np.radians([-90.0, 21.0])
    assert any("member_m20_13" in str(c) and "nodes 8-20" in str(c) for c in loaded.report(mid))
    with ompl_seeded(1):
        res = plan_swing(loaded, a, b, r.lower, r.upper, SwingOptions())
    assert res.ok and res.method != "direct"
    # the independent check (coal, the URDF with the member link) agrees on both paths
    v = Verifier(sec5.truss_before, hr.urdf, 0.0, joint_names=r.joint_names)
    straight = np.linspace(a, b, 46)
    assert verify_configurations(sec5.truss_before, None, straight, st, verifier=v)
    assert not verify_configurations(sec5.truss_before, None, res.path, st, verifier=v)


def test_pose_difference_keeps_small_angles():
    """acos of the trace would round an angle of 1e-9 deg to about 1e-6 deg; the atan2 form keeps it."""
    from trussmp.assembly.member import pose_difference, rot_x

    for deg in (1e-9, 1e-4, 1.0, 90.0, 179.5):
        assert pose_difference(np.eye(4), rot_x(math.radians(deg)))[1] == pytest.approx(deg, rel=1e-9)
