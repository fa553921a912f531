"""Relay carrying: no robot steps while it holds a member; picks, handovers and installs from standing robots;
the plan exported as a mission file that the task executor reads and (for a relay without later walks) plans."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import trussmp as tm
from trussmp.assembly.export import task_lists
from trussmp.assembly.problem import _components
from trussmp.assembly.sequence import AssemblyProblem, plan_assembly
from trussmp.assembly.stock import Depot
from trussmp.assembly.tasks import check_task_lists, parse_tasks
from trussmp.truss import Truss, save_truss

MODELS = tm.load_truss("paper")  # the paper truss (target)


def _base() -> Truss:
    ids = [n for n in MODELS.node_ids.tolist() if n <= 12]
    return Truss(np.array(ids), MODELS.xyz[MODELS.indices(ids)], name="base")


def _xyz(n: int) -> np.ndarray:
    return MODELS.xyz[MODELS.index(n)]


def _near_depot(depot: int, k: int) -> tuple[int, ...]:
    ids = [n for n in range(1, 13) if n != depot]
    return tuple(sorted(ids, key=lambda i: (round(float(np.linalg.norm(_xyz(i) - _xyz(depot))), 9), i))[:k])


@pytest.fixture(scope="module", params=[2, 4])
def paper_relay(request):
    problem = AssemblyProblem(_base(), MODELS, Depot(6), _near_depot(6, request.param))
    return problem, plan_assembly(problem)


def _where(plan, problem, robot: str, t: float) -> int | None:
    """The node the robot stands on at time t from its task list (None while it walks)."""
    node = dict(zip(plan.robots, problem.robot_starts, strict=True))[robot]
    for task in plan.tasks[robot]:
        if task["task"] != "move":
            continue
        t0, t1 = task["t"]
        assert task["nodes"][0] == node, (robot, task)
        if t1 <= t + 1e-9:
            node = task["nodes"][-1]
        elif t0 < t - 1e-9:
            return None
        else:
            break
    return node


def _holding_spans(plan) -> dict[str, list[tuple[float, float]]]:
    """Per robot, the intervals it holds a member: from its pick's (or taken handover's) start to the end of
    the handover it gives, or of its install; walks the task lists in order, checking the vocabulary's rules."""
    out: dict[str, list[tuple[float, float]]] = {}
    for r, ts in plan.tasks.items():
        held_since = None
        for t in ts:
            k = t["task"]
            if k == "move":
                assert held_since is None, f"{r} walks while it holds a member: {t}"
            elif k == "pick" or (k == "handover" and t["role"] == "take"):
                assert held_since is None
                held_since = t["t"][0]
            elif k == "handover" or k == "install":
                assert held_since is not None
                out.setdefault(r, []).append((held_since, t["t"][1]))
                held_since = None
        assert held_since is None, f"{r} ends holding a member"
    return out


def test_no_robot_walks_while_it_holds_a_member(paper_relay):
    _problem, plan = paper_relay
    assert plan.found, plan.reason
    spans = _holding_spans(plan)
    assert sum(len(v) for v in spans.values()) >= 55
    for r, ts in plan.tasks.items():
        for t in ts:
            if t["task"] == "move":
                for lo, hi in spans.get(r, []):
                    assert t["t"][1] <= lo + 1e-9 or t["t"][0] >= hi - 1e-9, (r, t, lo, hi)


def test_handovers_and_picks_happen_between_standing_robots_in_range(paper_relay):
    problem, plan = paper_relay
    rg = plan.ranges
    rack = np.asarray(rg.rack)
    assert np.allclose(rack, _xyz(6) + np.array([0.0, 0.0, 0.3]))
    handovers = 0
    for r, ts in plan.tasks.items():
        for t in ts:
            if t["task"] == "pick":
                for when in t["t"]:
                    s = _where(plan, problem, r, when)
                    assert s == t["stand"] and s != 6
                    assert np.linalg.norm(_xyz(s) - rack) <= rg.pick_m + 1e-9
            if t["task"] == "handover" and t["role"] == "give":
                handovers += 1
                for when in t["t"]:
                    a, b = _where(plan, problem, r, when), _where(plan, problem, t["partner"], when)
                    assert a is not None and b is not None and a != b
                    assert np.linalg.norm(_xyz(a) - _xyz(b)) <= rg.handover_m + 1e-9
            if t["task"] == "install":
                s = _where(plan, problem, r, t["t"][0])
                assert s == t["stand"] and s not in t["between"]
                assert max(np.linalg.norm(_xyz(s) - _xyz(n)) for n in t["between"]) <= 1.545 + 1e-9
    assert handovers > 0 if len(plan.robots) > 1 else handovers == 0


def test_stands_are_exclusive_and_the_build_ends_as_the_target(paper_relay):
    problem, plan = paper_relay
    # every robot's stands over time (between its walks); no two robots on one ball head at a common time
    spans = []
    for r in plan.robots:
        node = dict(zip(plan.robots, problem.robot_starts, strict=True))[r]
        t_here = 0.0
        for t in plan.tasks[r]:
            if t["task"] == "move":
                assert t["nodes"][0] == node and t["t"][0] >= t_here - 1e-9, (r, t)
                spans.append((node, t_here, t["t"][0], r))
                node, t_here = t["nodes"][-1], t["t"][1]
        spans.append((node, t_here, float("inf"), r))
    for i, (n, a, b, r) in enumerate(spans):
        for n2, a2, b2, r2 in spans[i + 1:]:
            assert not (n == n2 and r != r2 and a < b2 - 1e-9 and a2 < b - 1e-9), (n, a, b, r, a2, b2, r2)
    # every new strut exactly once, each joining the structure in place, connected; final truss = target
    nodes = {int(n): 0.0 for n in problem.start.node_ids.tolist()}
    struts: set[tuple[int, int]] = set()
    for i in sorted(plan.installs, key=lambda i: i.install_t[1]):
        assert any(n in nodes and nodes[n] <= i.install_t[0] + 1e-9 for n in (i.a, i.b))
        if i.new_node is not None:
            nodes[i.new_node] = i.install_t[1]
        struts.add((min(i.a, i.b), max(i.a, i.b)))
        comp = _components(set(nodes), struts, frozenset(problem.start.node_ids.tolist()))
        assert all(comp[n] == comp[-1] for n in nodes)
    after = plan.truss_after
    assert {tuple(sorted(map(int, e))) for e in after.struts.tolist()} == \
        {tuple(sorted(map(int, e))) for e in MODELS.struts.tolist()}
    assert sorted(after.node_ids.tolist()) == sorted(MODELS.node_ids.tolist())
    assert plan.makespan >= plan.lower_bound["bound"] - 1e-9


def test_one_robot_builds_what_it_picks_and_installs_from_one_stand_and_refuses_the_rest():
    problem = AssemblyProblem(_base(), MODELS, Depot(1), (2,))
    plan = plan_assembly(problem)
    assert plan.status == "PARTIAL" and plan.refused
    rg = plan.ranges
    rack = _xyz(1) + np.array([0.0, 0.0, 0.3])
    ids = MODELS.node_ids.tolist()

    def solo(a: int, b: int) -> bool:  # a stand within the pick range of the rack and the reach of both ends
        return any(s not in (a, b, 1) and np.linalg.norm(_xyz(s) - rack) <= rg.pick_m + 1e-9
                   and max(np.linalg.norm(_xyz(s) - _xyz(a)), np.linalg.norm(_xyz(s) - _xyz(b))) <= 1.545 + 1e-9
                   for s in ids)

    installed = {(i.a, i.b) for i in plan.installs}
    assert all(solo(a, b) for a, b in installed)
    assert all(i.relay == (("r1", i.stand),) and not i.handover_t for i in plan.installs)
    for r in plan.refused:
        a, b = r["member"]
        assert (a, b) not in installed and r["reason"]
        if not solo(a, b):
            assert "pick range" in r["reason"] or "neither of its ball heads" in r["reason"], r
    assert not any(t["task"] == "handover" for t in plan.tasks["r1"])
    assert len(installed) + len(plan.refused) == 55


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "trussmp", *args], capture_output=True, text=True)


def _simulate_order(lists: dict[str, list[dict]], rank=None) -> list[tuple[str, int]]:
    """The executor's ordering rules (list order, ``after``, handovers in pairs), moves allowed anywhere:
    the order the tasks can run in; fails if the lists wait on each other."""
    ptr = dict.fromkeys(lists, 0)
    done: set[tuple[str, int]] = set()
    order = []
    total = sum(len(v) for v in lists.values())
    while len(done) < total:
        for r in sorted(lists, key=rank):
            i = ptr[r]
            if i >= len(lists[r]):
                continue
            t = lists[r][i]
            if "after" in t and tuple(t["after"]) not in done:
                continue
            if "handover" in t:
                p = t["handover"]
                j = ptr[p]
                if j >= len(lists[p]) or lists[p][j].get("handover") != r:
                    continue
                if "after" in lists[p][j] and tuple(lists[p][j]["after"]) not in done:
                    continue
                done |= {(r, i), (p, j)}
                order += [(r, i), (p, j)]
                ptr[r] += 1
                ptr[p] += 1
                break
            done.add((r, i))
            order.append((r, i))
            ptr[r] += 1
            break
        else:
            raise AssertionError(f"task lists wait on each other at {ptr}")
    return order


def test_exported_mission_parses_validates_and_keeps_the_install_order(tmp_path):
    from trussmp.mission import load_mission

    base = tmp_path / "base.json"
    save_truss(_base(), base)
    outs = []
    for k in (1, 2):
        out = tmp_path / f"o{k}"
        r = _cli("assemble", "--truss", str(base), "--target", "paper", "--depot", "6", "--robots", "4",
                 "--out", str(out))
        assert r.returncode == 0, r.stderr
        outs.append(out)
    for name in ("assembly.json", "mission.yaml", "mission_truss.json", "truss_after.json"):
        assert (outs[0] / name).read_bytes() == (outs[1] / name).read_bytes(), name  # same inputs, same bytes
    mission = load_mission(outs[0] / "mission.yaml")
    truss = tm.load_truss(outs[0] / "mission_truss.json")
    assert set(truss.node_ids.tolist()) == set(MODELS.node_ids.tolist())  # new ball heads written in advance
    xyz = {int(n): truss.xyz[i] for i, n in enumerate(truss.node_ids.tolist())}
    check_task_lists({r.name: r.tasks for r in mission.robots}, xyz, {})
    lists = {r.name: [dict(t) for t in ts] for r in mission.robots for ts in [_raw(outs[0], r.name)]}
    order = _simulate_order(lists)
    installs = [tuple(lists[r][i]["install"]) for r, i in order if "install" in lists[r][i]]
    import json

    plan = json.loads((outs[0] / "assembly.json").read_text())
    planned = [tuple(i["member"]) for i in sorted(plan["installs"], key=lambda i: i["install_s"][0])]
    assert [tuple(sorted(x)) for x in installs] == [tuple(sorted(x)) for x in planned]
    assert plan["export"]["ball_heads_in_advance"] == list(range(13, 25))


def _raw(folder, robot: str) -> list[dict]:
    import yaml

    doc = yaml.safe_load((folder / "mission.yaml").read_text())
    return next(r["tasks"] for r in doc["robots"] if r["name"] == robot)


def test_task_lists_of_the_plan_follow_the_vocabulary(paper_relay):
    _problem, plan = paper_relay
    lists = task_lists(plan)
    parsed = {r: parse_tasks(ts, f"robots.{r}") for r, ts in lists.items() if ts}
    xyz = {int(n): p for n, p in zip(MODELS.node_ids.tolist(), MODELS.xyz, strict=True)}
    check_task_lists(parsed, xyz, {})
    assert sum(1 for ts in lists.values() for t in ts if "install" in t) == 55
    _simulate_order(lists)


def test_a_one_member_relay_exported_is_planned_and_checked_at_joint_level(tmp_path):
    """Picker on node 7 (the rack at node 4 within its pick range, the seat out of its reach), installer on
    node 12: the export is a pick, a handover and an install with no walk, which `trussmp mission` plans
    as joint motions and its check from the files passes."""
    from trussmp.assembly.schedule import schedule
    from trussmp.mission import load_mission

    out = tmp_path / "o"
    r = _cli("assemble", "--truss", "models/sec5_truss.json", "--target", "paper", "--depot", "4", "--robots", "7,12",
             "--out", str(out))
    assert r.returncode == 0, r.stderr
    lists = {n: _raw(out, n) for n in ("r1", "r2")}
    assert lists == {"r1": [{"pick": 0.99144, "depot": 4}, {"handover": "r2"}],
                     "r2": [{"handover": "r1"}, {"install": [13, 20], "after": ["r1", 0]}, {"release": True}]}
    mission = load_mission(out / "mission.yaml")
    truss = tm.load_truss(out / "mission_truss.json")
    robot = tm.load_robot("default")
    tasks = {t.name: t.tasks for t in mission.robots}
    steps, _lives = schedule(tasks, ["r1", "r2"], truss, {"r1": robot.spec, "r2": robot.spec},
                            {"r1": "B", "r2": "B"}, {"r1": 7, "r2": 12})
    assert [s.kind for s in steps] == ["pick", "handover", "install", "release"]
    m = _cli("mission", str(out / "mission.yaml"), "--out", str(tmp_path / "run"))
    assert m.returncode == 0, m.stdout + m.stderr
    assert "verified from the files" in m.stdout
    after = tm.load_truss(tmp_path / "run" / "truss_after.json")
    assert {tuple(sorted(map(int, e))) for e in after.struts.tolist()} == \
        {tuple(sorted(map(int, e))) for e in MODELS.struts.tolist()}


def test_a_partial_plan_is_written_only_when_asked(tmp_path):
    base = tmp_path / "base.json"
    save_truss(_base(), base)
    args = ["assemble", "--truss", str(base), "--target", "paper", "--depot", "1", "--robots", "1"]
    r = _cli(*args, "--out", str(tmp_path / "no"))
    assert r.returncode == 3 and "--partial" in r.stdout and not (tmp_path / "no").exists()
    r = _cli(*args, "--out", str(tmp_path / "yes"), "--partial", "--json")
    assert r.returncode == 0, r.stderr
    import json

    doc = json.loads((tmp_path / "yes" / "assembly.json").read_text())
    assert doc["status"] == "PARTIAL" and doc["carry"] == "relay"
    assert len(doc["installs"]) + len(doc["refused"]) == 55 and all(x["reason"] for x in doc["refused"])
    after = tm.load_truss(tmp_path / "yes" / "truss_after.json")
    assert len(after.struts) == len(doc["installs"])


def test_exported_moves_never_land_on_a_ball_head_still_gripped_in_any_robot_order():
    """Six robots: the executor plays the lists in its own order; a move waits for the robot that leaves
    its node first, so that no order the rules allow walks a robot onto an occupied ball head."""
    problem = AssemblyProblem(_base(), MODELS, Depot(6), _near_depot(6, 6))
    plan = plan_assembly(problem)
    assert plan.found, plan.reason
    lists = task_lists(plan)
    starts = dict(zip(plan.robots, problem.robot_starts, strict=True))
    ranks = [None, lambda r: (-starts[r], r), lambda r: (starts[r], r), lambda r: tuple(-ord(c) for c in r)]
    for rank in ranks:
        at = dict(starts)
        for r, i in _simulate_order(lists, rank):
            t = lists[r][i]
            if "move" in t:
                others = {n for q, n in at.items() if q != r}
                assert t["move"] not in others, f"{r} task {i} walks onto node {t['move']}, occupied"
                at[r] = t["move"]


@pytest.mark.parametrize("kw, field", [
    ({"rack_offset": (0.0, 0.0)}, "options.rack_offset"),
    ({"rack_offset": (float("nan"), 0.0, 0.0)}, "options.rack_offset"),
    ({"pick_range_m": "1"}, "options.pick_range_m"),
    ({"handover_s": True}, "options.handover_s"),
    ({"handover_range_m": -1.0}, "options.handover_range_m"),
])
def test_bad_relay_options_are_one_line_errors_naming_the_field(kw, field):
    from trussmp.assembly.sequence import AssemblyOptions
    from trussmp.assembly.stock import AssemblyInputError

    with pytest.raises(AssemblyInputError, match=field.replace(".", r"\.")) as e:
        AssemblyOptions(**kw)
    assert "\n" not in str(e.value) and len(str(e.value)) <= 120


def test_exported_names_that_yaml_reads_as_booleans_stay_names():
    import yaml

    from trussmp.assembly.export import mission_yaml

    names = ["On", "Y", "NULL", "off", "r1"]
    doc = {"format": "trussmp.mission/1", "robots": [{"name": n, "robot": "default", "start": 1, "holding": "A",
                                                      "tasks": [{"handover": n}]} for n in names]}
    back = yaml.safe_load(mission_yaml(doc))
    assert [r["name"] for r in back["robots"]] == names
    assert [r["tasks"][0]["handover"] for r in back["robots"]] == names


def _task(kind: str, t0: float, t1: float, **kw) -> dict:
    return {"task": kind, "t": [t0, t1], **kw}


#: a three-robot plan whose r2 picks member 18-23 (t 19) long before r3, its taker, walks to its stand (t 34-43.5)
#: after installing 23-24 (t 27): the route level's timing, as a corner build planned it
_WALK_AFTER = {
    "r1": [_task("handover", 4, 8, partner="r2", role="take", between=[17, 24], stand=2),
           _task("install", 8, 15, between=[17, 24], stand=2), _task("release", 15, 15),
           _task("pick", 15, 19, depot=6, length=0.99521, between=[23, 24], stand=2),
           _task("handover", 23, 27, partner="r3", role="give", between=[23, 24], stand=2)],
    "r2": [_task("pick", 0, 4, depot=6, length=0.99144, between=[17, 24], stand=5),
           _task("handover", 4, 8, partner="r1", role="give", between=[17, 24], stand=5),
           _task("pick", 8, 12, depot=6, length=0.9952, between=[22, 23], stand=5),
           _task("handover", 12, 16, partner="r3", role="give", between=[22, 23], stand=5),
           _task("pick", 19, 23, depot=6, length=0.99144, between=[18, 23], stand=5),
           _task("handover", 43.5, 47.5, partner="r3", role="give", between=[18, 23], stand=5)],
    "r3": [_task("move", 0, 9.5, nodes=[10, 18]),
           _task("handover", 12, 16, partner="r2", role="take", between=[22, 23], stand=18),
           _task("install", 16, 23, between=[22, 23], stand=18), _task("release", 23, 23),
           _task("handover", 23, 27, partner="r1", role="take", between=[23, 24], stand=18),
           _task("install", 27, 34, between=[23, 24], stand=18), _task("release", 34, 34),
           _task("move", 34, 43.5, nodes=[18, 3]),
           _task("handover", 43.5, 47.5, partner="r2", role="take", between=[18, 23], stand=3),
           _task("install", 47.5, 54.5, between=[18, 23], stand=3), _task("release", 54.5, 54.5)],
}


def test_a_pick_waits_in_the_export_for_the_walks_of_its_members_robots():
    """The executor starts a member's life only once its robots' walks before their parts are done, so the
    exported order must not put the walker's earlier install after that pick (the lists would wait on each
    other: the refusal "walks before its part ... cannot run before the pick")."""
    from types import SimpleNamespace

    from trussmp.assembly.schedule import schedule

    lists = task_lists(SimpleNamespace(tasks=_WALK_AFTER))
    assert lists["r3"][5] == {"install": [23, 24]}  # not after r2's pick of 18-23 (its own install goes first)
    assert lists["r2"][4]["after"] == ["r3", 5]  # the pick waits for the install before r3's walk
    robot = tm.load_robot("default")
    truss = tm.load_truss("paper")
    tasks = {r: parse_tasks(ts, f"robots.{r}") for r, ts in lists.items()}
    starts = {"r1": 2, "r2": 5, "r3": 10}
    steps, lives = schedule(tasks, ["r1", "r2", "r3"], truss, dict.fromkeys(tasks, robot.spec),
                            dict.fromkeys(tasks, "B"), starts)
    at = {(s.kind, s.robot, s.index): k for k, s in enumerate(steps)}
    assert at[("walk", "r3", 7)] < at[("pick", "r2", 4)]
    assert sum(1 for s in steps if s.kind == "install") == 4
    assert [lf.after_walk for lf in lives.values()] == [False, False, False, True]


def test_a_corner_build_with_three_robots_exports_lists_the_executor_schedules(tmp_path):
    """The round of the three-robot corner build that the executor refused: the route level with its bans."""
    from trussmp.assembly.export import write_mission
    from trussmp.mission import load_mission

    gone = {(17, 24), (23, 24), (22, 23), (18, 23)}
    keep = [e for e in MODELS.struts.tolist() if (min(e), max(e)) not in gone]
    start = Truss(MODELS.node_ids, MODELS.xyz, np.array(keep), node_radius=MODELS.node_radius,
                  strut_radius=MODELS.strut_radius, name="corner")
    bans = ((18, 23, "install", 2, 2), (18, 23, "pick", 2, 2), (23, 24, "install", 2, 2), (22, 23, "pick", 2, 2),
            (18, 23, "handover", 5, 7), (18, 23, "handover", 5, 17), (22, 23, "install", 7, 7))
    from trussmp.assembly.sequence import AssemblyOptions

    problem = AssemblyProblem(start, MODELS, Depot(6), (2, 5, 10))
    plan = plan_assembly(problem, AssemblyOptions(avoid=bans))
    assert plan.found and any(t["task"] == "move" for t in plan.tasks["r3"][1:])
    write_mission(tmp_path, plan, problem, 1)  # schedules the lists (the rack slots follow the executor's order)
    mission = load_mission(tmp_path / "mission.yaml")
    assert sum(1 for r in mission.robots for t in r.tasks if t.kind == "install") == 4
