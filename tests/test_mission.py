"""Missions end to end: two robots crossing on the paper truss, a corridor, a moving box, order, checks."""

import json
import shutil

import numpy as np
import pytest

from trussmp.cli import main
from trussmp.mission import MissionOptions, MissionStatus, load_mission, plan_mission
from trussmp.mission.check import check_mission

CROSS = """format: trussmp.mission/1
truss: paper
seed: 1
robots:
  - {name: r1, robot: default, start: 9, holding: A, goal: 21}
  - {name: r2, robot: default, start: 21, holding: A, goal: 9}
"""
# the crossing with a third robot standing in the way: r3 climbs 7 -> 18, across the routes
# that r1 and r2 take when alone, so the robots' own plans conflict and the search must resolve it
CROSS3 = CROSS + "  - {name: r3, robot: default, start: 7, holding: A, goal: 18}\n"
SWAPPED = """format: trussmp.mission/1
truss: paper
seed: 1
robots:
  - {name: third, robot: default, start: 7, holding: A, goal: 18}
  - {name: first, robot: default, start: 21, holding: A, goal: 9}
  - {name: second, robot: default, start: 9, holding: A, goal: 21}
"""


AUTO = MissionOptions()  # prioritised first try, then CCBS: whichever finds the better plan
CCBS = MissionOptions(method="ccbs", baselines=False)


@pytest.fixture(scope="module")
def crossing(tmp_path_factory):
    d = tmp_path_factory.mktemp("cross")
    (d / "cross.yaml").write_text(CROSS3)
    plan = plan_mission(d / "cross.yaml", CCBS)
    if plan.found:
        plan.save(d / "out")
    return d, plan


def test_crossing_robots_plan_is_found_and_verified(crossing):
    d, plan = crossing
    assert plan.status is MissionStatus.FOUND and plan.method == "ccbs", plan.message
    assert 0 < plan.stats["ct_expansions"] <= CCBS.budget and plan.conflicts  # CCBS resolved real conflicts
    r1, r2, _ = plan.robots
    assert (r1.route[0], r1.route[-1], r2.route[0], r2.route[-1]) == (9, 21, 21, 9)
    # they cannot all follow their own optimum: one waits or detours
    assert {r.resolved_by for r in plan.robots} - {"none"}
    assert plan.sum_of_durations > plan.lower_bound
    assert plan.baselines["independent"]["colliding_pairs"] >= 1
    check = check_mission(d / "out")
    assert check.ok, check.summary()
    # one clock: every trajectory starts at 0 and runs to the makespan
    for r in plan.robots:
        assert r.trajectory.t[0] == 0.0 and r.trajectory.t[-1] == pytest.approx(plan.makespan)


def test_two_robots_crossing_alone_are_planned_and_verified(tmp_path):
    """r1 9 -> 21 and r2 21 -> 9 alone: their fastest routes under the learnt durations go round each
    other (r1 along the bottom chord, r2 over the top), so the plan is conflict-free as it is."""
    (tmp_path / "cross.yaml").write_text(CROSS)
    plan = plan_mission(tmp_path / "cross.yaml", AUTO)
    assert plan.found, plan.message
    assert [(r.route[0], r.route[-1]) for r in plan.robots] == [(9, 21), (21, 9)]
    assert plan.sum_of_durations >= plan.lower_bound - 1e-9
    plan.save(tmp_path / "out")
    assert check_mission(tmp_path / "out").ok


def test_saved_folder_is_self_contained_and_names_the_conflicts(crossing, tmp_path):
    d, _ = crossing
    moved = tmp_path / "moved"
    shutil.copytree(d / "out", moved)
    m = json.loads((moved / "mission.json").read_text())
    assert m["status"] == "FOUND" and m["conflicts"] and "timings_s" not in m
    for c in m["conflicts"]:
        assert c["kind"] in ("ball head", "robots") and c["constrained"] in ("r1", "r2", "r3")
    for r in m["robots"]:
        tj = json.loads((moved / r["files"]["trajectory"]).read_text())
        assert not tj["truss"].startswith("/") and not tj["robot_urdf"].startswith("/")
    assert check_mission(moved).ok


def test_check_finds_a_collision_when_one_robot_is_moved_in_time(crossing, tmp_path):
    """The independent check can fail: replay r2 without its waits (its solo timing)."""
    d, _ = crossing
    bad = tmp_path / "bad"
    shutil.copytree(d / "out", bad)
    m = json.loads((bad / "mission.json").read_text())
    # put both robots' trajectories on top of each other: r2 plays r1's file
    (bad / "r2" / "trajectory.json").write_text((bad / "r1" / "trajectory.json").read_text())
    check = check_mission(bad)
    assert not check.ok and (check.collisions or check.ball_heads)
    assert m["robots"][0]["name"] == "r1"


def test_listing_order_changes_nothing_but_names(crossing, tmp_path):
    _, plan = crossing
    (tmp_path / "swapped.yaml").write_text(SWAPPED)
    other = plan_mission(tmp_path / "swapped.yaml", CCBS)
    assert other.found
    by_start = {r.start: r for r in other.robots}
    for r in plan.robots:
        o = by_start[r.start]
        assert o.route == r.route and o.end_s == pytest.approx(r.end_s)
        assert np.array_equal(o.trajectory.q, r.trajectory.q) and np.array_equal(o.trajectory.t, r.trajectory.t)
    assert other.sum_of_durations == plan.sum_of_durations and len(other.conflicts) == len(plan.conflicts)


CORRIDOR = {"format": "trussmp.truss/1", "name": "corridor", "units": "m",
            "nodes": [{"id": i + 1, "xyz": [float(i), 0.0, 0.0]} for i in range(6)],
            "struts": [[i, i + 1] for i in range(1, 6)]}


def test_corridor_where_robots_cannot_pass_exits_3_with_the_reason(tmp_path, capsys):
    (tmp_path / "corridor.json").write_text(json.dumps(CORRIDOR))
    (tmp_path / "m.yaml").write_text("format: trussmp.mission/1\ntruss: corridor.json\nrobots:\n"
                                     "  - {name: east, start: 1, goal: 6}\n  - {name: west, start: 6, goal: 1}\n"
                                     "options: {budget: 40}\n")
    code = main(["mission", str(tmp_path / "m.yaml"), "--out", str(tmp_path / "out")])
    out = capsys.readouterr().out
    assert code == 3 and not (tmp_path / "out").exists()
    assert ("NO_PLAN" in out or "BUDGET" in out) and "ball head" in out


BOX = """format: trussmp.mission/1
truss: paper
seed: 1
robots:
  - {name: r1, start: 16, goal: 19}
obstacles:
  - name: sweeper
    type: box
    size: [0.3, 0.3, 0.3]
    keyframes:
      - {t: 5.0, center: [0.99, -0.5, 0.5]}
      - {t: 15.0, center: [0.99, 4.5, 0.5]}
"""


def test_moving_box_across_node_18_is_avoided(tmp_path):
    (tmp_path / "box.yaml").write_text(BOX)
    m = load_mission(tmp_path / "box.yaml")
    ob = m.moving_obstacles[0]
    assert np.allclose(ob.pose_at(8.98)[:3, 3], [0.99, 1.49, 0.5], atol=0.01)  # over node 18 mid-sweep
    alone = plan_mission(m.__class__(**{**m.__dict__, "moving_obstacles": ()}))
    assert alone.found and 18 in alone.robots[0].route  # without the box the robot uses node 18 ...
    plan = plan_mission(m)
    assert plan.found, plan.message
    plan.save(tmp_path / "out")
    assert check_mission(tmp_path / "out").ok
    traj = plan.robots[0].trajectory
    n18 = np.array([0.99, 1.49, 0.5])
    passing = [t for t, n in zip(traj.t, traj.stance_node)
               if n == 18 and np.linalg.norm(ob.pose_at(float(t))[:3, 3] - n18) < 0.3]
    assert not passing  # ... and with it never holds 18 while the box is over it
    # the check sees the box: the obstacle-blind plan collides with it
    alone.mission = m
    alone.save(tmp_path / "blind")
    assert not check_mission(tmp_path / "blind").ok


def test_same_mission_same_bytes(tmp_path):
    (tmp_path / "box.yaml").write_text(BOX)
    a = plan_mission(tmp_path / "box.yaml")
    b = plan_mission(tmp_path / "box.yaml")
    a.save(tmp_path / "a")
    b.save(tmp_path / "b")
    for f in ("mission.json", "r1/trajectory.csv", "r1/truss.json"):
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes(), f
    ja, jb = (json.loads((tmp_path / x / "r1" / "trajectory.json").read_text()) for x in "ab")
    for j in (ja, jb):  # planning wall time is the one field allowed to differ
        for sw in j["swings"]:
            sw.pop("plan_time_s")
    assert ja == jb


def test_mission_scene_animates_every_robot_and_the_moving_box(crossing, tmp_path):
    """The scene's own messages: every robot's shapes and the box are animated on the mission clock."""
    import umsgpack

    from trussmp.mission.view import mission_scene

    d, plan = crossing
    anim = [umsgpack.unpackb(m) for m in mission_scene(d / "out").window.messages()]
    anim = next(m for m in anim if m["type"] == "set_animation")["animations"]
    paths = {a["path"] for a in anim}
    for r in plan.robots:
        n = len(r.robot.collision_shapes())
        assert {f"/meshcat/trussmp/robots/{r.name}/{i:02d}" for i in range(n)} <= paths
    clip = anim[0]["clip"]
    last = clip["tracks"][0]["keys"][-1]["time"]
    assert last / clip["fps"] == pytest.approx(plan.makespan, rel=1e-6)  # the clock is the mission's
    (tmp_path / "box.yaml").write_text(BOX)
    box = plan_mission(tmp_path / "box.yaml")
    box.save(tmp_path / "box")
    anim = [umsgpack.unpackb(m) for m in mission_scene(tmp_path / "box").window.messages()]
    anim = next(m for m in anim if m["type"] == "set_animation")["animations"]
    track = next(a for a in anim if a["path"] == "/meshcat/trussmp/moving/sweeper")["clip"]
    keys = next(t for t in track["tracks"] if t["name"] == ".position")["keys"]
    ys = [k["value"][1] for k in keys]
    assert ys[0] == pytest.approx(-0.5) and ys[-1] == pytest.approx(4.5)  # it sweeps across


def test_mission_html_animates_every_robot(crossing, tmp_path):
    """Headless Chromium renders the mission preview; both robots are drawn and move between two times."""
    from test_browser import _differs, find_chromium, screenshots

    from trussmp.mission.view import save_mission_html

    browser = find_chromium()
    if browser is None:
        import os

        if os.environ.get("CI"):
            pytest.fail("chromium is required under CI")
        pytest.skip("chromium not installed")
    d, plan = crossing
    r2 = plan.robots[1].trajectory
    t_mid = 0.5 * (r2.swings[1]["t_start"] + r2.swings[1]["t_end"])
    pages = {"a": save_mission_html(tmp_path / "a.html", d / "out", paused_at=0.0),
             "b": save_mission_html(tmp_path / "b.html", d / "out", paused_at=t_mid)}
    shots = screenshots(browser, pages, tmp_path)
    npx = shots["a"].shape[0] * shots["a"].shape[1]
    # each robot in its own colour: orange (r1) and teal (r2) pixels are both on screen
    for shot in shots.values():
        px = shot.reshape(-1, 3)
        orange = (px[:, 0] > 150) & (px[:, 1] > 60) & (px[:, 1] < 170) & (px[:, 2] < 90)
        teal = (px[:, 0] < 90) & (px[:, 1] > 100) & (px[:, 2] > 90) & (px[:, 1] - px[:, 0] > 50)
        assert orange.sum() > 0.001 * npx and teal.sum() > 0.001 * npx
    assert _differs(shots["a"], shots["b"]).sum() > 0.003 * npx  # the robots moved


def test_ccbs_alone_solves_the_crossing_within_its_budget(tmp_path):
    (tmp_path / "cross.yaml").write_text(CROSS)
    plan = plan_mission(tmp_path / "cross.yaml", MissionOptions(method="ccbs", baselines=False, budget=200))
    assert plan.status is MissionStatus.FOUND and plan.method == "ccbs", plan.message
    assert plan.stats["ct_expansions"] <= 200
    plan.save(tmp_path / "out")
    assert check_mission(tmp_path / "out").ok


SOLO = """format: trussmp.mission/1
truss: paper
seed: 1
robots:
  - {{name: r1, robot: default, start: 9, holding: {g}, goal: 21}}
"""


def test_holding_b_starts_on_gripper_b_with_the_same_motion(tmp_path):
    from trussmp.mission.motion import mirror_signs
    from trussmp.robot import load_robot

    assert mirror_signs(load_robot("default")) is not None  # the default robot's two ends are alike
    plans = {}
    for g in "AB":
        (tmp_path / f"{g}.yaml").write_text(SOLO.format(g=g))
        plans[g] = plan_mission(tmp_path / f"{g}.yaml")
        assert plans[g].found, plans[g].message
        plans[g].save(tmp_path / g)
        assert check_mission(tmp_path / g).ok
    a, b = plans["A"].robots[0].trajectory, plans["B"].robots[0].trajectory
    assert b.stance[0] == "B" and b.grips[0]["gripper"] == "B" and b.grips[0]["node"] == 9
    assert [s == "A" for s in a.stance] == [s == "B" for s in b.stance]
    assert not np.array_equal(a.q, b.q)
    robot = load_robot("default")
    for k in range(0, len(a.t), 25):  # every shape in the same place, only the grippers' names swapped
        pa = robot.shape_placements(a.q[k], a.stance[k], a.base_pose[k])[:, :3, 3]
        pb = robot.shape_placements(b.q[k], b.stance[k], b.base_pose[k])[:, :3, 3]
        assert np.allclose(np.sort(pa, axis=0), np.sort(pb, axis=0), atol=1e-9)
