"""The assembly preview's member track against the folder's own URDF files, and the folder commands."""

from __future__ import annotations

import numpy as np
import pytest
import umsgpack

from trussmp.cli import main


@pytest.fixture(scope="module")
def sec5_folder(tmp_path_factory):
    from trussmp.assembly.folder import write_sec5_folder
    from trussmp.assembly.sec5 import build_sec5

    return write_sec5_folder(build_sec5(), tmp_path_factory.mktemp("sec5") / "sec5")


def _tracks(vis):
    msgs = [umsgpack.unpackb(m) for m in vis.window.messages()]
    anim = next(m for m in msgs if m["type"] == "set_animation")["animations"]
    return {a["path"]: a["clip"] for a in anim}


def _pose_at(clip, t):
    """The animated pose at time ``t`` (the frame nearest it) as a 4x4 matrix."""
    from scipy.spatial.transform import Rotation

    tracks = {tr["name"]: tr["keys"] for tr in clip["tracks"]}
    k = int(np.argmin([abs(key["time"] / clip["fps"] - t) for key in tracks[".position"]]))
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(tracks[".quaternion"][k]["value"]).as_matrix()
    T[:3, 3] = tracks[".position"][k]["value"]
    return T, tracks[".position"][k]["time"] / clip["fps"]


def test_member_track_matches_the_holding_urdf_and_the_seat(sec5_folder):
    """Held: the member's animated pose is the URDF member link's (Pinocchio, from the files); installed:
    its ends on the strut's ball centres."""
    import json

    from trussmp.assembly.folder import _Placed
    from trussmp.assembly.member import member_from_json
    from trussmp.assembly.view import _Z_TO_X, assembly_scene
    from trussmp.motion import load_trajectory
    from trussmp.truss import load_truss

    clips = _tracks(assembly_scene(sec5_folder, fps=10.0))
    clip = clips["/meshcat/trussmp/members/m20_13"]
    doc = json.loads((sec5_folder / "mission.json").read_text())
    member = member_from_json(doc["members"][0])
    tj = sec5_folder / "assembly" / "trajectory.json"
    traj = load_trajectory(tj)
    placed = _Placed(tj.parent, traj, tj.parent / traj.meta["payloads"][0]["robot_urdf"])
    moved = []
    for t in (4.0, 10.0):
        T, tf = _pose_at(clip, t)
        k = int(np.argmin(np.abs(traj.t - tf)))
        assert abs(traj.t[k] - tf) < 1e-6
        ref = placed.link_pose(traj.q[k], traj.base_pose[k], "member_m20_13") @ _Z_TO_X
        assert np.abs(T[:3, 3] - ref[:3, 3]).max() < 1e-4 and np.abs(T[:3, :3] - ref[:3, :3]).max() < 1e-4
        moved.append(T[:3, 3])
    assert np.linalg.norm(moved[0] - moved[1]) > 0.1
    T, _ = _pose_at(clip, 12.0)
    after = load_truss(sec5_folder / "truss_after.json")
    ends = member.ends(T @ np.linalg.inv(_Z_TO_X))
    balls = after.xyz[after.indices([20, 13])]
    assert max(np.linalg.norm(e - b) for e, b in zip(ends, balls)) < 1e-3
    # the new strut appears at the install event, not before
    new = [p for p in clips if p.startswith("/meshcat/trussmp/new_struts/")]
    assert new == ["/meshcat/trussmp/new_struts/13-20"]
    clip = clips[new[0]]
    (vis,) = [tr for tr in clip["tracks"] if tr["name"] == ".visible"]
    assert [(k["time"] / clip["fps"], k["value"]) for k in vis["keys"]] == [(0.0, False), (12.0, True)]


def test_truss_info_reads_truss_after(sec5_folder, capsys):
    """``trussmp truss info`` reads the run's truss_after.json: one strut more than truss.json, 20-13."""
    from trussmp.truss import load_truss

    assert main(["truss", "info", str(sec5_folder / "truss.json")]) == 0
    before = capsys.readouterr().out
    assert main(["truss", "info", str(sec5_folder / "truss_after.json")]) == 0
    out = capsys.readouterr().out
    n_before = load_truss(sec5_folder / "truss.json").n_struts
    assert f"struts {n_before}," in before and f"struts {n_before + 1}," in out
    after = load_truss(sec5_folder / "truss_after.json")
    assert {20, 13} in [set(map(int, s)) for s in after.struts.tolist()]


def test_view_folder_bad_input(tmp_path, capsys):
    (tmp_path / "mission.json").write_text('{"format": "nonsense"}')
    assert main(["view", str(tmp_path), "--html", str(tmp_path / "x.html")]) == 2
    assert "mission.json" in capsys.readouterr().err
    assert not (tmp_path / "x.html").exists()
    (tmp_path / "mission.json").write_text("not json")
    assert main(["view", str(tmp_path), "--html", str(tmp_path / "x.html")]) == 2


def test_live_assembly_viewer_serves_the_member_and_stops(sec5_folder):
    """The live viewer (127.0.0.1) holds the same member animation as the HTML file; its server ends."""
    import base64
    import re

    from trussmp.assembly.view import show_assembly

    with show_assembly(sec5_folder) as viewer:
        assert viewer.url.startswith("http://127.0.0.1:")
        html = viewer.vis.static_html()
    assert viewer.process.poll() is not None
    msgs = [umsgpack.unpackb(base64.b64decode(b))
            for b in re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)]
    anim = next(m for m in msgs if m["type"] == "set_animation")["animations"]
    assert "/meshcat/trussmp/members/m20_13" in {a["path"] for a in anim}
