"""The seed's Sec. 5: Table 5 STEP drives, drive scripts, the run's files and their independent check."""

import json
import math

import numpy as np
import pytest

from trussmp.assembly.drives import Drive, DriveError, RobotJoints, drive_joints, drive_times, validate_drives
from trussmp.assembly.folder import check_assembly_folder, write_sec5_folder
from trussmp.assembly.sec5 import build_sec5, member_curves, sec5_joints
from trussmp.motion.timing import step_accel, step_rate


@pytest.fixture(scope="module")
def scene():
    return build_sec5()


@pytest.fixture(scope="module")
def folder(scene, tmp_path_factory):
    return write_sec5_folder(scene, tmp_path_factory.mktemp("sec5") / "sec5")


def _formula(t, t0, t1, h):
    d = min(max((t - t0) / (t1 - t0), 0.0), 1.0)
    return h * d * d * (3 - 2 * d)


def test_step_profile_matches_the_formula_at_the_table5_times(scene):
    times = np.array([0.0, 1.5, 3.0, 4.5, 6.0, 9.0, 12.0])
    J = scene.joints()
    q = drive_joints(scene.drives, J, times)
    a0 = np.degrees(J["assembly"].q0)
    t0 = np.degrees(J["transfer"].q0)
    got_m1 = np.degrees(q["transfer"][:, 2]) - t0[2]
    got_m2 = np.degrees(q["assembly"][:, 1]) - a0[1]
    got_m3 = np.degrees(q["assembly"][:, 0]) - a0[0]
    for k, t in enumerate(times):
        assert got_m1[k] == pytest.approx(_formula(t, 0, 3, -90.0), abs=1e-9)
        assert got_m2[k] == pytest.approx(_formula(t, 3, 6, 90.0), abs=1e-9)
        assert got_m3[k] == pytest.approx(_formula(t, 6, 12, -180.0), abs=1e-9)
    assert list(np.round(got_m1, 9)) == [0, -45, -90, -90, -90, -90, -90]
    assert list(np.round(got_m3, 9)) == [0, 0, 0, 0, 0, -90, -180]
    # the other joints hold
    held = [0, 1, 3, 4]
    assert np.allclose(q["transfer"][:, held], J["transfer"].q0[held])


def test_step_rate_and_acceleration_are_the_derivatives():
    t = np.linspace(-1, 7, 8001)
    from trussmp.motion.timing import step

    h = step(t, 3.0, 0.0, 6.0, 90.0)
    # central differences: O(dt^2) inside, O(dt) at 3 s and 6 s where the STEP acceleration jumps
    assert np.allclose(np.gradient(h, t), step_rate(t, 3.0, 0.0, 6.0, 90.0), atol=0.02)
    inside = (np.abs(t - 3.0) > 0.01) & (np.abs(t - 6.0) > 0.01)
    assert np.allclose(np.gradient(h, t)[inside], step_rate(t, 3.0, 0.0, 6.0, 90.0)[inside], atol=1e-4)
    assert step_rate(np.array([4.5]), 3, 0.0, 6, 90.0)[0] == pytest.approx(45.0)  # 1.5 x 90 / 3
    assert abs(step_accel(np.array([3.0]), 3, 0.0, 6, 90.0)[0]) == pytest.approx(60.0)
    assert step_accel(np.array([2.9, 6.1]), 3, 0.0, 6, 90.0).tolist() == [0.0, 0.0]


def test_bad_drive_scripts_are_one_line_errors():
    robots = {"r": RobotJoints(("j1", "j2"), np.zeros(2), -np.full(2, math.pi), np.full(2, math.pi))}
    bad = [
        ([Drive("x", "j1", 0, 1, 0.1)], "unknown robot"),
        ([Drive("r", "j9", 0, 1, 0.1)], "no joint"),
        ([Drive("r", "j1", 1, 1, 0.1)], "must be later"),
        ([Drive("r", "j1", 2, 1, 0.1)], "must be later"),
        ([Drive("r", "j1", 0, 2, 0.1), Drive("r", "j1", 1, 3, 0.1)], "already driven"),
        ([Drive("r", "j1", 0, 1, float("nan"))], "finite"),
        ([Drive("r", "j1", 0, 1, 2.0), Drive("r", "j1", 1, 2, 2.0)], "outside"),
    ]
    for drives, msg in bad:
        with pytest.raises(DriveError, match=msg) as e:
            validate_drives(drives, robots)
        assert "\n" not in str(e.value)
    # back to back on one joint, and two joints at once, are fine
    ok = [Drive("r", "j1", 0, 1, 0.5), Drive("r", "j1", 1, 2, -0.5), Drive("r", "j2", 0.5, 1.5, 1.0)]
    validate_drives(ok, robots)
    t = drive_times(ok, dt=0.1)
    q = drive_joints(ok, robots, t)["r"]
    assert q[-1, 0] == pytest.approx(0.0) and q[-1, 1] == pytest.approx(1.0)
    assert 0.5 in t.tolist() and 1.5 in t.tolist()


def test_member_curves_match_finite_differences_of_its_pose(scene):
    """Second method: angular velocity from the rotation's finite differences, speed from the centre's."""
    t = np.linspace(0, 12, 2401)
    c = member_curves(scene, t)
    _, Q = sec5_joints(scene, dt=0.005)
    hr = scene.holding("assembly")
    B = scene.bases["assembly"]
    R = np.array([B[:3, :3].T @ hr.member_pose(q, "A", B)[:3, :3] for q in Q["assembly"]])
    W = np.einsum("nij,nkj->nik", np.gradient(R, t, axis=0), R)  # dR/dt R^T = [omega]x
    om = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], axis=1)
    assert np.abs(om - c["omega"]).max() < 2e-3
    assert np.abs(np.gradient(c["pos"], t, axis=0) - c["vel"]).max() < 2e-3
    smooth = np.min(np.abs(t[:, None] - np.array([3.0, 6.0, 12.0])[None]), axis=1) > 0.011  # alpha jumps there
    assert np.abs(np.gradient(c["omega"], t, axis=0) - c["alpha"])[smooth].max() < 1e-3
    wn = np.linalg.norm(c["omega"], axis=1)
    assert wn[t <= 3.0].max() == 0.0  # standby
    assert t[np.argmax(wn * (t < 6))] == pytest.approx(4.5) and t[np.argmax(wn * (t > 6))] == pytest.approx(9.0)
    assert wn.max() == pytest.approx(math.radians(45.0), rel=1e-6)
    assert np.linalg.norm(c["vel"][-1]) == 0.0 and wn[-1] == 0.0


def test_sec5_files_pass_the_independent_check(folder):
    c = check_assembly_folder(folder)
    assert c.ok, c.summary()
    assert c.seat_error_m < 1e-3 and c.handover[0] < 1e-6
    doc = json.loads((folder / "mission.json").read_text())
    assert [e["event"] for e in doc["events"]] == ["handover", "release", "install", "release"]
    assert {(d["robot"], d["joint"]) for d in doc["drives"]} == {("transfer", "j3"), ("assembly", "j2"),
                                                                  ("assembly", "j1")}
    tj = json.loads((folder / "assembly" / "trajectory.json").read_text())
    assert tj["payloads"][0]["robot_urdf"] == "assembly_robot__m20_13.urdf"
    from trussmp.truss import load_truss

    before, after = load_truss(folder / "truss.json"), load_truss(folder / "truss_after.json")
    assert len(after.struts) == len(before.struts) + 1 == 55


def test_the_check_fails_when_the_member_is_installed_into_an_existing_strut(scene, tmp_path):
    """Written against the full truss (strut 20-13 already there), the seated member collides with it."""
    import dataclasses

    bad = dataclasses.replace(scene, truss_before=scene.truss_after)
    c = check_assembly_folder(write_sec5_folder(bad, tmp_path / "bad"))
    assert not c.ok
    assert any("member_m20_13" in f and "nodes 13-20" in f for f in c.truss_failures["assembly"])


def test_a_payload_naming_a_missing_urdf_is_a_one_line_error(folder, tmp_path):
    import shutil

    from trussmp.verify import check_files

    dst = tmp_path / "copy"
    shutil.copytree(folder, dst)
    tj = dst / "assembly" / "trajectory.json"
    d = json.loads(tj.read_text())
    d["payloads"][0]["robot_urdf"] = "missing.urdf"
    tj.write_text(json.dumps(d))
    from trussmp.errors import TrajectoryFileError

    with pytest.raises(TrajectoryFileError, match="payloads"):
        check_files(tj)
