"""Builds whose task lists execute (trussmp.assembly.build): a failure's task names the stand to ban, the
relay planner honours the bans, the loop replans without the stand that failed, and `trussmp assemble
--execute` writes the executed motions, checked from the files."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import trussmp as tm
from trussmp.assembly.build import blame, plan_build
from trussmp.assembly.sequence import AssemblyOptions, AssemblyProblem, plan_assembly
from trussmp.assembly.stock import AssemblyInputError, Depot
from trussmp.mission.result import MissionPlan, MissionStatus
from trussmp.truss import Truss, save_truss

PAPER = tm.load_truss("paper")


def _less(*missing: tuple[int, int]) -> Truss:
    gone = {tuple(sorted(m)) for m in missing}
    keep = [e for e in PAPER.struts.tolist() if (min(e), max(e)) not in gone]
    return Truss(PAPER.node_ids, PAPER.xyz, np.array(keep), node_radius=PAPER.node_radius,
                 strut_radius=PAPER.strut_radius, name="paper_less")


def _problem(missing, depot, robots) -> AssemblyProblem:
    return AssemblyProblem(_less(*missing), PAPER, Depot(depot, ()), tuple(robots), "default", None)


ONE = ((13, 20),), 4, (7, 12)  # picker on 7 (rack at 4), installer on 12


def test_a_failed_task_names_the_stand_of_its_role():
    plan = plan_assembly(_problem(*ONE), AssemblyOptions())
    assert plan.found
    r1, r2 = plan.tasks["r1"], plan.tasks["r2"]
    assert [t["task"] for t in r1] == ["pick", "handover"] and [t["task"] for t in r2][:2] == ["handover", "install"]
    assert blame(plan, "r1", 0) == (13, 20, "pick", 7, 7)
    assert blame(plan, "r1", 1) == blame(plan, "r2", 0) == (13, 20, "handover", 7, 12)  # giver's, taker's stands
    assert blame(plan, "r2", 1) == (13, 20, "install", 12, 12)
    assert blame(plan, "r2", 2) == (13, 20, "install", 12, 12)  # the release backs off the member installed
    assert blame(plan, "r2", 9) is None and blame(plan, "nobody", 0) is None


def test_banned_stands_are_never_used_and_a_member_without_any_is_refused_with_that_reason():
    base = plan_assembly(_problem(*ONE), AssemblyOptions())
    assert base.installs[0].stand == 12
    other = plan_assembly(_problem(*ONE), AssemblyOptions(avoid=((20, 13, "install", 12, 12),)))
    assert other.found and other.installs[0].stand not in (12,)
    edge = plan_assembly(_problem(*ONE), AssemblyOptions(avoid=((13, 20, "handover", 7, 12),)))
    assert edge.found and [s for _r, s in edge.installs[0].relay] != [7, 12]
    pick = plan_assembly(_problem(*ONE), AssemblyOptions(avoid=((13, 20, "pick", 7, 7),)))
    assert pick.found and pick.installs[0].relay[0][1] != 7
    picks = tuple((13, 20, "pick", s, s) for s in PAPER.node_ids.tolist())
    none = plan_assembly(_problem(*ONE), AssemblyOptions(avoid=picks))
    assert not none.installs and "pick or handover unworkable at joint level" in none.refused[0]["reason"]
    every = tuple((13, 20, "install", s, s) for s in PAPER.node_ids.tolist())
    none = plan_assembly(_problem(*ONE), AssemblyOptions(avoid=every))
    assert not none.installs
    assert "unworkable at joint level" in none.refused[0]["reason"]


@pytest.mark.parametrize("bad", [((13, 20, "weld", 1, 1),), ((13, 20, "pick", 1),), ((13, 20, "pick", True, 1),),
                                 "13-20"])
def test_bad_bans_are_refused_with_the_field(bad):
    with pytest.raises(AssemblyInputError, match=r"options\.avoid"):
        AssemblyOptions(avoid=bad)


def test_the_loop_bans_the_stand_that_failed_and_replans(monkeypatch):
    """An executor that fails the install at the first round's stand: the second round installs elsewhere."""
    import trussmp.assembly.taskplan as taskplan

    calls = []

    def fake(mission, seed, options=None):
        lists = {r.name: r.tasks for r in mission.robots}
        calls.append(lists)
        if len(calls) == 1:
            i = next(k for k, t in enumerate(lists["r2"]) if t.kind == "install")
            return MissionPlan(MissionStatus.NO_MOTION, message="no collision-free swing", failed_at=("r2", i))
        return MissionPlan(MissionStatus.FOUND)

    monkeypatch.setattr(taskplan, "plan_task_mission", fake)
    b = plan_build(_problem(*ONE), rounds=3)
    assert b.found and len(calls) == 2
    assert b.avoid == ((13, 20, "install", 12, 12),)
    assert b.plan.installs[0].stand != 12
    assert [r["executed"] for r in b.rounds] == [False, True] and b.rounds[0]["ban"] == [13, 20, "install", 12, 12]

    def never(mission, seed, options=None):
        lists = {r.name: r.tasks for r in mission.robots}
        name = next(n for n, ts in lists.items() if any(t.kind == "install" for t in ts))
        i = next(k for k, t in enumerate(lists[name]) if t.kind == "install")
        return MissionPlan(MissionStatus.NO_MOTION, message="no collision-free swing", failed_at=(name, i))

    monkeypatch.setattr(taskplan, "plan_task_mission", never)
    b = plan_build(_problem(*ONE), rounds=2)
    assert b.status == "NO_MOTION" and len(b.rounds) == 2 and "2 rounds spent" in b.reason
    b = plan_build(_problem(*ONE), rounds=50)  # every install stand banned in turn: the route level gives up
    assert b.status == "NO_PLAN" and "unworkable at joint level" in b.reason
    with pytest.raises(ValueError, match="rounds"):
        plan_build(_problem(*ONE), rounds=0)
    with pytest.raises(AssemblyInputError, match="relay"):
        plan_build(_problem(*ONE), AssemblyOptions(carry="stowed"))


def _cli(*args):
    return subprocess.run([sys.executable, "-W", "ignore", "-m", "trussmp", *args], capture_output=True, text=True)


def test_assemble_execute_writes_the_executed_motions_checked_from_the_files(tmp_path):
    """The two-member corner build (17-24, 23-24; rack at node 6; robots on 2 and 5) in one command."""
    save_truss(_less((17, 24), (23, 24)), tmp_path / "start.json")
    out = tmp_path / "o"
    r = _cli("assemble", "--truss", str(tmp_path / "start.json"), "--target", "paper", "--depot", "6",
             "--robots", "2,5", "--execute", "--out", str(out))
    assert r.returncode == 0, r.stdout[-400:] + r.stderr[-400:]
    assert "executed as joint motions in round" in r.stdout
    doc = json.loads((out / "assembly.json").read_text())
    ex = doc["execution"]
    assert ex["status"] == "FOUND" and ex["verified"] is True and ex["folder"] == "motion"
    assert ex["rounds"][-1]["executed"] and len(ex["rounds"]) == len(ex["avoid"]) + 1
    mission = json.loads((out / "motion" / "mission.json").read_text())
    installs = {tuple(sorted(e["nodes"])) for e in mission["events"] if e["event"] == "install"}
    assert installs == {(17, 24), (23, 24)}
    after = tm.load_truss(out / "motion" / "truss_after.json")
    assert {(min(a, b), max(a, b)) for a, b in after.struts.tolist()} == \
        {(min(a, b), max(a, b)) for a, b in PAPER.struts.tolist()}


def test_assemble_execute_refuses_stowed_plans_and_bad_rounds(tmp_path):
    save_truss(_less((17, 24)), tmp_path / "start.json")
    for extra, what in ((["--carry", "stowed"], "--execute"), (["--rounds", "0"], "--rounds")):
        r = _cli("assemble", "--truss", str(tmp_path / "start.json"), "--target", "paper", "--depot", "6",
                 "--robots", "2,5", "--execute", *extra, "--out", str(tmp_path / "o"))
        assert r.returncode == 2 and what in r.stderr and r.stderr.count("\n") == 1, r.stderr
        assert not (tmp_path / "o").exists()


def test_a_rack_offset_other_than_the_default_is_carried_into_the_exported_mission(tmp_path):
    from trussmp.assembly.execute import TaskOptions
    from trussmp.assembly.export import write_mission
    from trussmp.mission import load_mission

    problem = _problem(*ONE)
    for offset, written in (((0.0, 0.0, 0.3), False), ((0.1, 0.0, 0.35), True)):
        plan = plan_assembly(problem, AssemblyOptions(rack_offset=offset))
        out = tmp_path / str(offset[0])
        out.mkdir()
        rec = write_mission(out, plan, problem)
        mission = load_mission(out / "mission.yaml")
        assert ("rack_offset" in mission.options) is written
        assert np.allclose(TaskOptions.of(mission).depot_offset, offset)
        rack = np.asarray(rec["rack_slots"][0]["centre_m"])
        assert np.allclose(rack, PAPER.xyz[PAPER.index(4)] + np.asarray(offset), atol=1e-6)  # slot 0: the rack pose


@pytest.mark.parametrize("bad", [[0.1, 0.2], "up", [0, 0, "x"]])
def test_a_bad_rack_offset_in_a_mission_names_the_field(bad):
    from trussmp.mission.format import MissionFileError, mission_from_dict

    doc = {"format": "trussmp.mission/1", "truss": "paper", "options": {"rack_offset": bad},
           "robots": [{"name": "r", "start": 9, "goal": 21}]}
    with pytest.raises(MissionFileError, match=r"options\.rack_offset"):
        mission_from_dict(doc)


def test_an_executed_build_whose_check_fails_writes_nothing(tmp_path, monkeypatch, capsys):
    """Exit 1 and one line; no folder (a previous assembly folder would stay as it was)."""
    import trussmp.mission.check as check
    from trussmp.cli import main

    class Failed:
        ok = False

        def summary(self):
            return "robot r1 collides with strut 2-6 at t = 3.0 s"

    monkeypatch.setattr(check, "check_mission", lambda folder: Failed())
    save_truss(_less((17, 24), (23, 24)), tmp_path / "start.json")
    out = tmp_path / "o"
    code = main(["assemble", "--truss", str(tmp_path / "start.json"), "--target", "paper", "--depot", "6",
                 "--robots", "2,5", "--execute", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 1 and "independent check of the executed build failed" in err and err.count("\n") == 1
    assert not out.exists()


def test_a_stand_without_a_stowed_pose_blames_the_robots_first_arm_task():
    """A robot that walks to its stand before any arm task and finds no collision-free stowed pose there:
    the failure names its first arm task (the taker's side of a handover counts), whose stand the build
    then bans, instead of ending the build with no task to blame."""
    from trussmp.assembly.schedule import Step
    from trussmp.assembly.taskplan import _first_task

    steps = [Step("walk", "r3", 0, "", nodes=(17,)), Step("pick", "r1", 0, "m1"),
             Step("handover", "r1", 1, "m1", other="r3", other_index=1), Step("install", "r3", 2, "m1")]
    assert _first_task(steps, "r3") == ("r3", 1)
    assert _first_task(steps, "r1") == ("r1", 0)
    assert _first_task(steps, "r9") is None
    plan = plan_assembly(_problem(*ONE), AssemblyOptions())
    # the installer's first arm task is its take of the handover: the ban is that handover's stands
    first = next(i for i, t in enumerate(plan.tasks["r2"]) if t["task"] != "move")
    assert blame(plan, "r2", first) == (13, 20, "handover", 7, 12)


def test_task_lists_the_executor_refuses_end_the_build_with_a_status(monkeypatch):
    """The plan's own exported task lists refused by the executor (an inconsistency between the route level
    and the executor, not the user's input): NO_MOTION naming the refusal and the round, no error exit."""
    import trussmp.assembly.taskplan as taskplan

    def refuse(mission, seed, options=None):
        raise AssemblyInputError("robots.r2: takes part in member m1's life from two nodes")

    monkeypatch.setattr(taskplan, "plan_task_mission", refuse)
    b = plan_build(_problem(*ONE), rounds=3)
    assert b.status == "NO_MOTION" and b.motion is None
    assert b.reason == ("round 1: the executor refuses the exported task lists: robots.r2: takes part in member "
                        "m1's life from two nodes")
    assert [r["executed"] for r in b.rounds] == [False] and b.rounds[0]["message"] == b.reason
