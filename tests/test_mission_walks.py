"""Walks between arm tasks: a robot that holds nothing walks on after installing, over the structure as built."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from trussmp.truss import load_truss, models_dir

WALK = models_dir() / "walk_mission.yaml"
SEC5 = models_dir() / "sec5_mission.yaml"
FILES = ("walk_truss.json", "sec5_truss.json", "transfer_robot.yaml", "transfer_robot.urdf", "assembly_robot.yaml",
         "assembly_robot.urdf")


def _struts(t) -> set[frozenset[int]]:
    return {frozenset((int(a), int(b))) for a, b in t.struts.tolist()}


def _copy(tmp_path: Path, src: Path, edit) -> Path:
    d = yaml.safe_load(src.read_text())
    edit(d)
    for f in FILES:
        shutil.copy(models_dir() / f, tmp_path / f)
    p = tmp_path / "m.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


def _planned_and_checked(mission: Path, out: Path):
    """Plan a mission file, save it to ``out`` and check it from the files: (plan, out, check), both asserted."""
    from trussmp.mission import load_mission, plan_mission
    from trussmp.mission.check import check_mission

    plan = plan_mission(load_mission(mission))
    assert plan.found, plan.message
    plan.save(out)
    check = check_mission(out)
    assert check.ok, check.summary()
    return plan, out, check


@pytest.fixture(scope="module")
def walk_run(tmp_path_factory):
    from trussmp.mission import plan_mission

    plan = plan_mission(WALK)
    assert plan.found, plan.message
    out = tmp_path_factory.mktemp("walks") / "two"
    plan.save(out)
    return plan, out


def test_the_truss_lacks_both_strut_positions():
    t = load_truss(models_dir() / "walk_truss.json")
    assert not {frozenset((20, 13)), frozenset((3, 7))} & _struts(t)
    assert len(_struts(load_truss("paper")) - _struts(t)) == 2


def test_install_walk_install_plans_and_passes_the_check(walk_run):
    from trussmp.mission.check import check_mission

    _, out = walk_run
    check = check_mission(out)
    assert check.ok, check.summary()
    assert len(check.seats) == 2 and max(check.seats) < 1e-3
    doc = json.loads((out / "mission.json").read_text())
    kinds = [e["event"] for e in doc["events"]]
    # the robot may re-dock on node 4 (walk out and back) for the base the second member needs
    assert [k for k in kinds if k != "redock"] == ["grasp", "install", "release", "grasp", "install", "release"]
    assert kinds.count("redock") <= 1 and kinds[:3] == ["grasp", "install", "release"]
    after, before = load_truss(out / "truss_after.json"), load_truss(out / "truss.json")
    assert _struts(after) - _struts(before) == {frozenset((20, 13)), frozenset((3, 7))}
    tj = json.loads((out / "transfer" / "trajectory.json").read_text())
    assert tj["route"][0] == 8 and tj["route"][-1] == 4
    t = np.array([s["t"] for s in tj["samples"]])
    q = np.array([s["q"] for s in tj["samples"]])
    assert np.all(np.diff(t) > 0)  # one clock: walk and arm motions back to back
    assert np.abs(np.diff(q, axis=0)).max() < np.radians(1.0)  # continuous across walk and arm motions
    # the walk lies between the first release and the second grasp, the arm motions around it
    swings = [s for s in tj["swings"] if not s.get("let_go")]
    rel1 = next(e["t"] for e in doc["events"] if e["event"] == "release")
    grasp2 = [e["t"] for e in doc["events"] if e["event"] == "grasp"][1]
    assert rel1 < swings[0]["t_start"] and swings[-1]["t_end"] < grasp2
    assert not any("plan_time_s" in s for s in tj["swings"])  # no wall-clock figure in the files
    # it stands on node 8 before the walk and on node 4 after it, with the gripper that landed there
    before_walk = {(s["stance"], s["stance_node"]) for s in tj["samples"] if s["t"] < swings[0]["t_start"]}
    after_walk = {(s["stance"], s["stance_node"]) for s in tj["samples"] if s["t"] > swings[-1]["t_end"] + 1}
    assert before_walk == {("A", 8)} and len(after_walk) == 1 and next(iter(after_walk))[1] == 4
    motions = [m["task"] for m in tj["arm_motions"]]
    assert motions[0].startswith("task 0") and motions[-1].startswith("task 6")


def test_the_same_inputs_give_the_same_bytes(walk_run, tmp_path):
    from trussmp.mission import plan_mission

    _, out = walk_run
    again = tmp_path / "again"
    plan_mission(WALK).save(again)
    for f in sorted(p.relative_to(out) for p in out.rglob("*") if p.is_file()):
        assert (out / f).read_bytes() == (again / f).read_bytes(), f


def test_a_robot_that_did_not_walk_fails_the_check(walk_run, tmp_path):
    """The trajectory tampered so that the robot never left node 8 (stance and base of the first sample
    throughout): the second member is then not on its ball heads, and the check says so."""
    from trussmp.mission.check import check_mission

    _, out = walk_run
    bad = tmp_path / "bad"
    shutil.copytree(out, bad)
    p = bad / "transfer" / "trajectory.json"
    tj = json.loads(p.read_text())
    s0 = tj["samples"][0]
    for s in tj["samples"]:
        s["stance"], s["stance_node"], s["base_pose"] = s0["stance"], s0["stance_node"], s0["base_pose"]
    p.write_text(json.dumps(tj))
    check = check_mission(bad)
    assert not check.ok
    summary = check.summary()
    assert "is not the racked one" in summary and "install at" in summary and "mm off their ball heads" in summary


def test_a_move_while_holding_is_still_refused(tmp_path, capsys):
    from trussmp.cli import main

    def edit(d):
        d["robots"][0]["tasks"].insert(1, {"move": 4})

    m = _copy(tmp_path, WALK, edit)
    out = tmp_path / "out"
    assert main(["mission", str(m), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith("robots.transfer.tasks[1].move: the robot holds a member, and a biped steps with both "
                        "grippers") and "\n" not in err
    assert not out.exists()


def test_a_walk_to_a_node_another_robot_grips_is_a_status(tmp_path, capsys):
    """After the handover the transfer robot is sent onto node 12, where the assembly robot stands: exit 3."""
    from trussmp.cli import main

    def edit(d):
        d["robots"][0]["tasks"].append({"move": 12})

    m = _copy(tmp_path, SEC5, edit)
    out = tmp_path / "out"
    assert main(["mission", str(m), "--out", str(out)]) == 3
    assert "robot 'transfer': no walk to node 12 (another robot grips that ball head)" in capsys.readouterr().out
    assert not out.exists()


def test_install_walk_handover_walk_away_and_the_taker_installs(tmp_path):
    """The lists an assembly plan exports: the transfer robot installs 3-7 from node 4, walks to node 8,
    picks a second member and hands it over to the assembly robot, then walks away to node 7; the
    assembly robot (its only life solved when the member is picked, its base from a first solve) installs
    20-13 once the giver has gone (``after``). Checked from the files: both robots, both seats, the handover."""
    m = models_dir() / "walk_handover_mission.yaml"
    _plan, out, check = _planned_and_checked(m, tmp_path / "out")
    assert len(check.seats) == 2 and len(check.handovers) == 1
    doc = json.loads((out / "mission.json").read_text())
    assert [(e["event"], e.get("robot", e.get("giver"))) for e in doc["events"]] == [
        ("grasp", "transfer"), ("install", "transfer"), ("release", "transfer"), ("grasp", "transfer"),
        ("handover", "transfer"), ("release", "transfer"), ("install", "assembly"), ("release", "assembly")]
    tj = json.loads((out / "transfer" / "trajectory.json").read_text())
    assert tj["route"][0] == 4 and 8 in tj["route"] and tj["route"][-1] == 7
    ho = next(e["t"] for e in doc["events"] if e["event"] == "handover")
    inst = next(e["t"] for e in doc["events"] if e["event"] == "install" and e["robot"] == "assembly")
    away = [s for s in tj["swings"] if not s.get("let_go") and s["t_start"] > ho]
    assert away and away[-1]["to_node"] == 7 and away[-1]["t_end"] < inst
    # while the assembly robot installs, the transfer robot stands on node 7 with the gripper that landed there
    waiting = {(s["stance"], s["stance_node"]) for s in tj["samples"] if s["t"] > away[-1]["t_end"] + 0.6}
    assert len(waiting) == 1 and next(iter(waiting))[1] == 7
    after = load_truss(out / "truss_after.json")
    assert {frozenset((20, 13)), frozenset((3, 7))} <= _struts(after)


def test_a_walk_that_waits_for_the_pick_it_must_precede_is_bad_input():
    """Robot b walks before taking member 2 from a, but only after a has picked it: the life's stands
    cannot be known when it is picked, so the lists are refused with a line naming the move."""
    from trussmp.assembly.schedule import schedule
    from trussmp.assembly.stock import AssemblyInputError
    from trussmp.assembly.tasks import parse_tasks
    from trussmp.robot import load_robot

    truss = load_truss(models_dir() / "walk_truss.json")
    tasks = {"a": parse_tasks([{"pick": 0.99144, "depot": 12}, {"install": [20, 13]}, {"release": True},
                               {"pick": 0.99144, "depot": 3}, {"handover": "b"}], "robots.a.tasks"),
             "b": parse_tasks([{"pick": 0.99144, "depot": 11}, {"install": [3, 7]}, {"release": True},
                               {"move": 2, "after": ["a", 3]}, {"handover": "a"}, {"install": [20, 21]},
                               {"release": True}], "robots.b.tasks")}
    spec = load_robot(models_dir() / "transfer_robot.yaml").spec
    with pytest.raises(AssemblyInputError, match=r"robots\.b\.tasks\[3\]\.move: robot 'b' walks before its part"):
        schedule(tasks, ["a", "b"], truss, {"a": spec, "b": spec}, {"a": "B", "b": "B"}, {"a": 8, "b": 6})
    # without the wait the walk simply goes first, and the steps keep each list's order
    tasks["b"] = parse_tasks([{"pick": 0.99144, "depot": 11}, {"install": [3, 7]}, {"release": True},
                              {"move": 2}, {"handover": "a"}, {"install": [20, 21]}, {"release": True}],
                             "robots.b.tasks")
    steps, lives = schedule(tasks, ["a", "b"], truss, {"a": spec, "b": spec}, {"a": "B", "b": "B"},
                            {"a": 8, "b": 6})
    order = [(s.kind, s.robot, s.index) for s in steps]
    assert order.index(("walk", "b", 3)) < order.index(("pick", "a", 3))
    for r in ("a", "b"):  # each robot's steps in its list's order
        mine = [s.index if s.robot == r else s.other_index for s in steps if r in (s.robot, s.other)]
        assert mine == sorted(mine) and len(mine) == len(set(mine))
    life = next(lf for lf in lives.values() if lf.handovers)
    assert life.stands == {"a": 8, "b": 2} and life.after_walk


def test_a_first_move_with_after_walks_when_its_task_is_done(tmp_path):
    """A third robot (the default biped) walks from node 1 to 2 only after the assembly robot has let go: its walk is a
    step after the release (it waited docked on node 1 till then); the folder passes the check."""

    def edit(d):
        d["robots"].append({"name": "helper", "robot": "default", "start": 1,
                            "tasks": [{"move": 2, "after": ["assembly", 2]}]})

    m = _copy(tmp_path, SEC5, edit)
    _plan, out, _check = _planned_and_checked(m, tmp_path / "out")
    doc = json.loads((out / "mission.json").read_text())
    tj = json.loads((out / "helper" / "trajectory.json").read_text())
    assert tj["route"][0] == 1 and tj["route"][-1] == 2
    released = max(e["t"] for e in doc["events"] if e["event"] == "release")
    assert min(s["t_start"] for s in tj["swings"]) >= released


def test_consecutive_moves_are_one_walk_and_a_waiting_move_starts_another():
    from trussmp.assembly.schedule import schedule
    from trussmp.assembly.tasks import parse_tasks
    from trussmp.robot import load_robot

    truss = load_truss(models_dir() / "walk_truss.json")
    spec = load_robot(models_dir() / "transfer_robot.yaml").spec
    head = [{"pick": 0.99144, "depot": 12}, {"install": [20, 13]}, {"release": True}]
    tail = [{"pick": 0.99144, "depot": 3}, {"install": [3, 7]}, {"release": True}]

    def walks(moves):
        ts = parse_tasks(head + moves + tail, "robots.t.tasks")
        steps, lives = schedule({"t": ts}, ["t"], truss, {"t": spec}, {"t": "B"}, {"t": 8})
        return [(s.index, s.nodes) for s in steps if s.kind == "walk"], lives

    got, lives = walks([{"move": 21}, {"move": 4}])
    assert got == [(3, (21, 4))]
    assert lives["m1"].stands == {"t": 8} and lives["m2"].stands == {"t": 4}
    assert not lives["m1"].after_walk and lives["m2"].after_walk
    got, _ = walks([{"move": 21}, {"move": 4, "after": ["t", 2]}])
    assert got == [(3, (21,)), (4, (4,))]


def test_a_robot_walks_again_before_any_arm_motion(tmp_path):
    """Two walks back to back (the second waits for the first: a walk of its own): the second starts with
    the free gripper still on the node the first left, backs off it and walks on; checked from the files."""

    def edit(d):
        d["robots"][0]["tasks"][3:4] = [{"move": 21}, {"move": 4, "after": ["transfer", 3]}]

    m = _copy(tmp_path, WALK, edit)
    _plan, out, _check = _planned_and_checked(m, tmp_path / "out")
    tj = json.loads((out / "transfer" / "trajectory.json").read_text())
    doc = json.loads((out / "mission.json").read_text())
    redocks = [e for e in doc["events"] if e["event"] == "redock"]  # out to a neighbour and back onto node 4
    assert len(redocks) <= 1
    assert tj["route"] == [8, 21, 4] + [x for e in redocks for x in (e["via"], 4)]
    moved = [s for s in tj["swings"] if not s.get("let_go")]
    assert [(s["holding_node"], s["from_node"], s["to_node"]) for s in moved][:2] == [(8, None, 21), (21, 8, 4)]
    assert len(moved) == 2 + 2 * len(redocks)
    let_go = len([s for s in tj["swings"] if s.get("let_go")])  # a re-docking lets go of node 4 at least once
    assert let_go == 2 if not redocks else 3 <= let_go <= 4
