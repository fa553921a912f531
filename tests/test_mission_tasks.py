"""Mission task lists executed: the seed's Sec. 5 as pick -> handover -> install -> release on the paper truss."""

import itertools
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from trussmp.truss import load_truss, models_dir

MISSION = models_dir() / "sec5_mission.yaml"


@pytest.fixture(scope="module")
def sec5_run(tmp_path_factory):
    from trussmp.mission import plan_mission

    plan = plan_mission(MISSION)
    assert plan.found, plan.message
    out = tmp_path_factory.mktemp("tasks") / "sec5"
    plan.save(out)
    return plan, out


def _mission(tmp_path: Path, **changes) -> Path:
    d = yaml.safe_load(MISSION.read_text())
    for robot, tasks in changes.items():
        next(r for r in d["robots"] if r["name"] == robot)["tasks"] = tasks
    for f in ("sec5_truss.json", "transfer_robot.yaml", "assembly_robot.yaml", "transfer_robot.urdf",
              "assembly_robot.urdf"):
        shutil.copy(models_dir() / f, tmp_path / f)
    p = tmp_path / "m.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


def test_sec5_tasks_plan_and_pass_the_independent_check(sec5_run):
    from trussmp.mission.check import check_mission

    _plan, out = sec5_run
    check = check_mission(out)
    assert check.ok, check.summary()
    assert check.handovers and check.handovers[0][0] < 1e-3 and check.handovers[0][1] < 1.0
    assert check.seats and max(check.seats) < 1e-3
    doc = json.loads((out / "mission.json").read_text())
    kinds = [(e["event"], e.get("robot", e.get("giver"))) for e in doc["events"]]
    assert kinds == [("grasp", "transfer"), ("handover", "transfer"), ("release", "transfer"),
                     ("install", "assembly"), ("release", "assembly")]
    times = [e["t"] for e in doc["events"]]
    assert times == sorted(times) and times[0] > 0
    # the installed member is a strut of truss_after, not of the truss planned on
    after, before = load_truss(out / "truss_after.json"), load_truss(out / "truss.json")
    has = [any({int(a), int(b)} == {20, 13} for a, b in t.struts.tolist()) for t in (before, after)]
    assert has == [False, True]
    # payload windows: the transfer robot holds from the grasp to the handover, the assembly robot to its release
    for name, t0, t1 in (("transfer", times[0], times[1]), ("assembly", times[1], times[4])):
        tj = json.loads((out / name / "trajectory.json").read_text())
        (pl,) = tj["payloads"]
        assert pl["t_start"] == pytest.approx(t0) and pl["t_end"] == pytest.approx(t1)
        assert (out / name / pl["robot_urdf"]).is_file()
        # one clock for both robots, the robot still while the other moves
        assert len(tj["samples"]) == len(json.loads((out / "transfer" / "trajectory.json").read_text())["samples"])
    assert doc["lives"]["m1"]["stroke"] in ("straight", "pivot")
    # the transfer robot walked 7 -> 8 first, then stands on 8 with the gripper that landed there
    tj = json.loads((out / "transfer" / "trajectory.json").read_text())
    assert tj["route"] == [7, 8] and doc["robots"][0]["route"] == [7, 8]
    walk_end = tj["swings"][-1]["t_start"]
    assert tj["swings"][-1]["from_node"] == 7 and walk_end < times[0]
    after_walk = {(s["stance"], s["stance_node"]) for s in tj["samples"] if s["t"] > walk_end + 1e-9}
    assert len(after_walk) == 1 and next(iter(after_walk))[1] == 8


def test_the_check_fails_on_a_tampered_seat(sec5_run, tmp_path):
    from trussmp.mission.check import check_mission

    _, out = sec5_run
    bad = tmp_path / "bad"
    shutil.copytree(out, bad)
    doc = json.loads((bad / "mission.json").read_text())
    t_install = next(e["t"] for e in doc["events"] if e["event"] == "install")
    p = bad / "assembly" / "trajectory.json"
    tj = json.loads(p.read_text())
    for s in tj["samples"]:  # the arm 0.05 rad off from the install on: the member no longer on its ball heads
        if s["t"] >= t_install - 1e-9:
            s["q"][1] += 0.05
    p.write_text(json.dumps(tj))
    check = check_mission(bad)
    assert not check.ok
    assert "install at" in check.summary() and "mm off their ball heads" in check.summary()


def test_the_check_ties_the_pick_to_the_rack_and_truss_after_to_the_installs(sec5_run, tmp_path):
    """The member the picker's URDF holds at the grasp is the racked one (up to its symmetry); a rack
    moved 5 cm along the member, or a strut in truss_after that no install put there, is caught."""
    from trussmp.assembly.member import same_member_pose
    from trussmp.mission.check import check_mission
    from trussmp.truss import save_truss

    _, out = sec5_run
    doc = json.loads((out / "mission.json").read_text())
    rack = np.array(doc["lives"]["m1"]["rack_pose"])
    turned = rack.copy()
    turned[:3, :3] = rack[:3, :3] @ np.diag([-1.0, -1.0, 1.0])  # ends swapped: the same member
    shifted = rack.copy()
    shifted[:3, 3] += 0.05 * rack[:3, 0]
    assert same_member_pose(rack, turned) and not same_member_pose(rack, shifted)
    bad = tmp_path / "rack"
    shutil.copytree(out, bad)
    moved = json.loads((bad / "mission.json").read_text())
    moved["lives"]["m1"]["rack_pose"] = shifted.tolist()
    (bad / "mission.json").write_text(json.dumps(moved))
    check = check_mission(bad)
    assert not check.ok and "is not the racked one" in check.summary()
    extra = tmp_path / "extra"
    shutil.copytree(out, extra)
    after = load_truss(extra / "truss_after.json")
    from trussmp.assembly.scenes import with_strut

    have = {frozenset((int(a), int(b))) for a, b in after.struts.tolist()}
    a, b = next((int(a), int(b)) for a in after.node_ids for b in after.node_ids
                if a < b and frozenset((int(a), int(b))) not in have)
    save_truss(with_strut(after, a, b), extra / "truss_after.json")
    check = check_mission(extra)
    assert not check.ok and "which no install event put in" in check.summary()


def test_the_robot_robot_check_sees_held_members(sec5_run, tmp_path):
    """A giver that kept its member after the handover would carry it through the taker's gripper: caught."""
    from trussmp.mission.check import check_mission

    _, out = sec5_run
    bad = tmp_path / "bad"
    shutil.copytree(out, bad)
    doc = json.loads((bad / "mission.json").read_text())
    ho = next(e for e in doc["events"] if e["event"] == "handover")
    p = bad / "transfer" / "trajectory.json"
    tj = json.loads(p.read_text())
    tj["payloads"][0]["t_end"] = ho["giver_away_s"][1] + 1.0
    p.write_text(json.dumps(tj))
    check = check_mission(bad)
    assert not check.ok
    assert check.collisions and "transfer member_m1 <-> assembly grip_b" in check.collisions[0]


def test_unreachable_depot_is_a_status_and_nothing_is_written(tmp_path, capsys):
    from trussmp.cli import main

    m = _mission(tmp_path, transfer=[{"move": 8}, {"pick": 0.99144, "depot": 1}, {"handover": "assembly"}])
    out = tmp_path / "out"
    assert main(["mission", str(m), "--out", str(out)]) == 3
    msg = capsys.readouterr().out
    assert "depot at node 1" in msg and "beyond its reach" in msg
    assert not out.exists()


def test_member_longer_than_the_gripper_holds_is_bad_input(tmp_path, capsys):
    from trussmp.cli import main

    m = _mission(tmp_path, transfer=[{"pick": 1.3, "depot": 4}, {"handover": "assembly"}])
    out = tmp_path / "out"
    assert main(["mission", str(m), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "robots.transfer.tasks[0].pick" in err and "longer than gripper B" in err and "\n" not in err
    assert not out.exists()


def test_a_move_while_holding_is_refused(tmp_path, capsys):
    from trussmp.cli import main

    m = _mission(tmp_path, transfer=[{"pick": 0.99144, "depot": 4}, {"move": 7}, {"handover": "assembly"}])
    assert main(["mission", str(m), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "tasks[1].move: the robot holds a member, and a biped steps with both grippers" in err


def test_handover_search_budget_counts_samples(tmp_path):
    """With no sample to spend the handover search finds nothing: a status naming the budget."""
    from trussmp.mission import load_mission, plan_mission

    d = yaml.safe_load(MISSION.read_text())
    d["options"]["handover_samples"] = 1
    m = _mission(tmp_path)
    m.write_text(yaml.safe_dump(d))
    plan = plan_mission(load_mission(m))
    assert not plan.found
    assert plan.message == "handover of m1: no pose both robots reach without collision in 1 samples"


def test_straight_stroke_tracks_the_member_along_a_line():
    """For a chain that can translate the member (the 5-joint transfer robot), the insertion stroke keeps the
    member's axis and moves its centre along one straight line, 0.2 m long."""
    from trussmp.assembly.member import Member
    from trussmp.assembly.payload import HeldMember, HoldingRobot
    from trussmp.assembly.sites import Actor, SiteSearch
    from trussmp.robot import load_robot

    truss = load_truss(models_dir() / "sec5_truss.json")
    rt = load_robot(models_dir() / "transfer_robot.yaml")
    actors = {"t": Actor("t", rt, "A", 8)}
    s = SiteSearch(truss, actors, {"t": truss.xyz[truss.index(8)]}, 0.005, np.random.default_rng(3))
    m = Member("m", 0.99144, radius=truss.strut_radius, seat_radius=truss.node_radius)
    cand = next((c for c in s.installs(m, "t", (20, 13)) if c[4] == "straight"), None)
    assert cand is not None
    base, _q_seat, g, path, _kind, _ = cand
    held = HoldingRobot(rt, HeldMember(m, g))
    P = np.array([held.member_pose(q, "A", base) for q in path])
    c = P[:, :3, 3]
    d = c[-1] - c[0]
    assert np.linalg.norm(d) == pytest.approx(0.2, abs=1e-3)
    off = c - c[0] - np.outer((c - c[0]) @ d / (d @ d), d)
    assert np.abs(off).max() < 1e-3
    assert np.abs(np.cross(P[:, :3, 0], P[-1, :3, 0])).max() < 1e-3
    assert m.seat_error(P[-1], truss.xyz[truss.index(20)], truss.xyz[truss.index(13)]) < 1e-3


def test_a_member_still_racked_is_an_obstacle_to_the_seat_pose():
    """The members picked after this one are still in their rack slots while it is carried (seat, stroke
    and handover poses are checked against them): a seat pose through one of them is refused (it was
    taken without it), and every pose given instead clears it."""
    from trussmp.assembly.member import Member
    from trussmp.assembly.scenes import member_obstacle, scene_for
    from trussmp.assembly.sites import Actor, SiteSearch
    from trussmp.collision import Stance
    from trussmp.robot import load_robot

    truss = load_truss(models_dir() / "sec5_truss.json")
    rt = load_robot(models_dir() / "transfer_robot.yaml")
    actors = {"t": Actor("t", rt, "A", 8)}
    stands = {"t": truss.xyz[truss.index(8)]}
    m = Member("m", 0.99144, radius=truss.strut_radius, seat_radius=truss.node_radius)
    first = next(SiteSearch(truss, actors, stands, 0.005, np.random.default_rng(3)).installs(m, "t", (20, 13)))
    base, q_seat = first[0], first[1]
    # a member racked through the arm's middle link at that seat pose
    L = rt.link_placements(q_seat, "A", base)
    P = np.eye(4)
    P[:3, 3] = L[len(L) // 2][:3, 3]
    rack = member_obstacle(Member("m2", 0.6, radius=0.02, seat_radius=truss.node_radius), P, "rack:m2")
    assert not scene_for(truss, rt, [rack], 0.005).checker(Stance("A", 8, base)).is_valid(q_seat)
    s = SiteSearch(truss, actors, stands, 0.005, np.random.default_rng(3), racked=[("m", None), ("m2", rack)])
    given = list(itertools.islice(s.installs(m, "t", (20, 13)), 3))
    assert given and not any(np.allclose(g[1], q_seat) for g in given)
    for got in given:
        ch = scene_for(truss, rt, [rack], 0.005).checker(Stance("A", 8, got[0]))
        assert ch.is_valid(got[1]) and ch.is_valid(got[5])
    # a member picked before this one is gone from the rack: no obstacle then
    s = SiteSearch(truss, actors, stands, 0.005, np.random.default_rng(3), racked=[("m2", rack), ("m", None)])
    again = next(s.installs(m, "t", (20, 13)))
    assert np.allclose(again[1], q_seat)


def test_a_first_move_that_waits_for_a_task_that_waits_for_it_is_refused(tmp_path, capsys):
    """A move that waits starts a walk among the steps; the transfer robot's walk waiting for the handover
    that needs it there leaves no task that can run: bad input, one line."""
    from trussmp.cli import main

    m = _mission(tmp_path, transfer=[{"move": 8, "after": ["assembly", 0]}, {"pick": 0.99144, "depot": 4},
                                     {"handover": "assembly"}])
    assert main(["mission", str(m), "--out", str(tmp_path / "out")]) == 2
    assert "no task can run (the task lists wait on each other)" in capsys.readouterr().err


def test_a_seat_taken_by_a_strut_blocks_the_insertion(tmp_path, capsys):
    """On the full paper truss strut 20-13 is in place: every seat pose of the member meets it -> exit 3."""
    from trussmp.cli import main

    m = _mission(tmp_path)
    d = yaml.safe_load(m.read_text())
    d["truss"] = "paper"
    m.write_text(yaml.safe_dump(d))
    out = tmp_path / "out"
    assert main(["mission", str(m), "--out", str(out)]) == 3
    said = capsys.readouterr().out
    assert ("install of m1 between nodes 20 and 13: robot 'assembly' on node 12 finds no collision-free seat pose "
            "with a clear insertion stroke (") in said
    # why the seat poses solved were dropped: the strut in the seat is in place
    assert re.search(r"stroke \(\d+ seat poses solved: \d+ collide seated \(strut \d+ \(nodes 13-20\) \d+", said), said
    assert not out.exists()


def test_two_robots_walk_one_after_the_other(tmp_path):
    """A third robot (the default biped) only walks 1 -> 2; it walks first (canonical order), the transfer
    robot waits in the pose its own walk then starts from; the folder passes the check, ball heads included."""
    from trussmp.mission import load_mission, plan_mission
    from trussmp.mission.check import check_mission

    m = _mission(tmp_path)
    d = yaml.safe_load(m.read_text())
    d["robots"].append({"name": "helper", "robot": "default", "start": 1, "tasks": [{"move": 2}]})
    m.write_text(yaml.safe_dump(d))
    plan = plan_mission(load_mission(m))
    assert plan.found, plan.message
    out = tmp_path / "out"
    plan.save(out)
    check = check_mission(out)
    assert check.ok, check.summary()
    doc = json.loads((out / "mission.json").read_text())
    by = {r["name"]: r for r in doc["robots"]}
    assert by["helper"]["route"] == [1, 2] and by["transfer"]["route"] == [7, 8]
    assert by["transfer"]["start_s"] == pytest.approx(by["helper"]["end_s"])  # it waited for the helper's walk


def test_mission_viewer_shows_the_member_carried_and_seated(sec5_run):
    """``trussmp view`` / ``mission --html`` of a task folder draw the member: it moves while held
    and ends with its connectors on the two ball heads of its install event."""
    import umsgpack

    from trussmp.assembly.member import member_from_json
    from trussmp.assembly.view import _Z_TO_X
    from trussmp.viz.cli import folder_viewers

    _, out = sec5_run
    doc = json.loads((out / "mission.json").read_text())
    save, _ = folder_viewers(bool(doc.get("members")))
    from trussmp.assembly.view import assembly_scene, save_assembly_html

    assert save is save_assembly_html
    vis = assembly_scene(out, fps=5.0)
    msgs = [umsgpack.unpackb(m) for m in vis.window.messages()]
    anim = next(m for m in msgs if m["type"] == "set_animation")["animations"]
    clips = {a["path"]: a["clip"] for a in anim}
    name = doc["members"][0]["name"]
    clip = clips[f"/meshcat/trussmp/members/{name}"]
    tracks = {tr["name"]: tr["keys"] for tr in clip["tracks"]}
    pos = np.array([k["value"] for k in tracks[".position"]])
    assert np.ptp(pos, axis=0).max() > 0.1  # carried: it moves
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(tracks[".quaternion"][-1]["value"]).as_matrix()
    T[:3, 3] = pos[-1]
    member = member_from_json(doc["members"][0])
    ev = next(e for e in doc["events"] if e["event"] == "install")
    after = load_truss(out / "truss_after.json")
    balls = after.xyz[after.indices(ev["nodes"])]
    ends = member.ends(T @ np.linalg.inv(_Z_TO_X))
    assert max(np.linalg.norm(e - b) for e, b in zip(ends, balls, strict=True)) < 1e-3


def test_a_wall_clock_safety_stop_ends_the_plan_and_says_so(monkeypatch):
    """A timed-out OMPL attempt (the safety limit, not the work budget) is not retried at another
    site, which would make the plan depend on the machine's load: the mission ends with that reason."""
    import trussmp.assembly.scenes as scenes
    from trussmp.mission import plan_mission

    orig = scenes.plan_swing

    def timed_out(*a, **k):
        r = orig(*a, **k)
        r.timed_out = True
        return r

    monkeypatch.setattr(scenes, "plan_swing", timed_out)
    plan = plan_mission(MISSION)
    assert not plan.found and "wall-clock safety limit" in plan.message
