"""Assembly sequences: insertion checks, order, connectivity, the final truss, bad input, task lists."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import trussmp as tm
from trussmp.assembly.insertion import InstalledScene, member_sweep
from trussmp.assembly.problem import _components
from trussmp.assembly.sequence import AssemblyOptions, AssemblyProblem, plan_assembly
from trussmp.assembly.stock import AssemblyInputError, Depot
from trussmp.assembly.tasks import check_task_lists, parse_tasks, plan_tasks_as_lists
from trussmp.truss import Truss, save_truss

SQUARE = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], dtype=float)


def _truss(xyz, struts=(), ids=None, name="t"):
    ids = np.arange(1, len(xyz) + 1) if ids is None else np.asarray(ids)
    return Truss(ids, np.asarray(xyz, dtype=float), np.asarray(struts, dtype=np.int64).reshape(-1, 2), name=name)


def test_axial_sweep_meets_a_strut_across_its_path_and_not_one_beyond():
    pos = {1: np.zeros(3), 2: np.array([0.5, -0.3, 0.0]), 3: np.array([0.5, 0.3, 0.0])}
    scene = InstalledScene(pos, 0.04, 0.015)
    scene.add_strut(2, 3)
    through = member_sweep(pos[1], np.array([0.4, 0, 0]), 0.015, 0.04, True, np.array([0, 1.0, 0]))
    short = member_sweep(pos[1], np.array([0.2, 0, 0]), 0.015, 0.04, True, np.array([0, 1.0, 0]))
    assert scene.first_hit(through, (1, 9), True) == "strut 2-3"
    assert scene.first_hit(short, (1, 9), True) is None


def _square_problem(new_xyz, start_struts=(), extra=()):
    start = _truss(SQUARE, start_struts, name="square")
    target = _truss(np.vstack([SQUARE, new_xyz]), [*start_struts, (1, 5), *extra], name="target")
    return AssemblyProblem(start, target, Depot(2), (3,))


def test_an_insertion_through_an_installed_strut_is_refused():
    blocked = plan_assembly(_square_problem([0.4, 0.4, 0.0], [(2, 3)]))
    assert not blocked.found and "strut 2-3" in blocked.reason
    clear = plan_assembly(_square_problem([0.3, 0.3, 0.0], [(2, 3)]))
    assert clear.found, clear.reason


def test_a_member_whose_seat_would_block_another_goes_in_after_it():
    plan = plan_assembly(_square_problem([0.4, 0.4, 0.0], extra=[(2, 3)]))
    assert plan.found, plan.reason
    order = {(i.a, i.b): k for k, i in enumerate(plan.installs)}
    assert order[(1, 5)] < order[(2, 3)]


def _check_sequence(problem, plan):
    """Every member of target - start exactly once; each install joins the structure in place; the
    structure connected to the base after each install; the final truss is the target."""
    new = {tuple(sorted(map(int, e))) for e in problem.target.struts.tolist()} - \
        {tuple(sorted(map(int, e))) for e in problem.start.struts.tolist()}
    done = [tuple(sorted((i.a, i.b))) for i in plan.installs]
    assert sorted(done) == sorted(new) and len(set(done)) == len(done)
    nodes = {int(n): 0.0 for n in problem.start.node_ids.tolist()}
    struts = {tuple(sorted(map(int, e))) for e in problem.start.struts.tolist()}
    base = frozenset(nodes) if problem.base is None else problem.base
    for i in sorted(plan.installs, key=lambda i: i.install_t[1]):
        t0 = i.install_t[0]
        present = [n for n in (i.a, i.b) if n in nodes and nodes[n] <= t0 + 1e-9]
        assert present, f"member {i.a}-{i.b} joins nothing in place at {t0}"
        assert (i.new_node is None) == (len(present) == 2)
        if i.new_node is not None:
            nodes[i.new_node] = i.install_t[1]
        struts.add((min(i.a, i.b), max(i.a, i.b)))
        comp = _components(set(nodes), struts, base)
        assert all(comp[n] == comp[-1] for n in nodes)
    after = plan.truss_after
    assert {tuple(sorted(map(int, e))) for e in after.struts.tolist()} == \
        {tuple(sorted(map(int, e))) for e in problem.target.struts.tolist()}
    assert sorted(after.node_ids.tolist()) == sorted(problem.target.node_ids.tolist())
    assert np.allclose(after.xyz, problem.target.xyz[problem.target.indices(after.node_ids)])


def _ball_heads_exclusive(plan):
    """No two robots hold one ball head at a common time (picks at the depot, installs at the stand)."""
    spans = []
    for i in plan.installs:
        spans.append((i.stand, i.install_t[0], i.install_t[1], i.robot))
        spans.append(("depot", i.pick_t[0], i.pick_t[1], i.robot))
    for k, (n, a, b, r) in enumerate(spans):
        for n2, a2, b2, r2 in spans[k + 1:]:
            assert not (n == n2 and r != r2 and a < b2 - 1e-9 and a2 < b - 1e-9), (n, a, b, r, a2, b2, r2)


@pytest.fixture(scope="module")
def paper_two():
    paper = tm.load_truss("paper")
    ids = [n for n in paper.node_ids.tolist() if n <= 12]
    start = Truss(np.array(ids), paper.xyz[paper.indices(ids)], name="base")
    problem = AssemblyProblem(start, paper, Depot(6), (2, 5))
    return problem, plan_assembly(problem, AssemblyOptions(carry="stowed"))


def test_paper_truss_from_its_bottom_ball_heads_stowed(paper_two):
    problem, plan = paper_two
    assert plan.found, plan.reason
    _check_sequence(problem, plan)
    _ball_heads_exclusive(plan)
    assert plan.makespan >= plan.lower_bound["bound"] - 1e-9
    assert {e["event"] for e in plan.events} == {"grasp", "install", "release"}
    # the plan's tasks, read back as mission task lists, pass the task-list checks (lengths included)
    lists = plan_tasks_as_lists(plan.tasks)
    assert sum(1 for ts in lists.values() for t in ts if "install" in t) == 55
    xyz = {int(n): p for n, p in zip(problem.target.node_ids.tolist(), problem.target.xyz)}
    kinds = {i.kind: float(np.linalg.norm(xyz[i.a] - xyz[i.b])) for i in plan.installs}
    check_task_lists({r: parse_tasks(ts, r) for r, ts in lists.items()}, xyz, kinds)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(1, 3), st.lists(st.tuples(st.floats(0.1, 0.9), st.floats(0.1, 0.9), st.floats(0.45, 0.8)),
                                   min_size=3, max_size=3), st.lists(st.integers(0, 10), min_size=4, max_size=4),
       st.booleans())
def test_random_targets_keep_connectivity_and_install_each_member_once(k, spots, picks, side):
    # new ball heads apart from each other and from the square's (a zero-length strut is bad input)
    pts = [*SQUARE.tolist(), *[list(p) for p in spots[:k]]]
    assume(all(np.linalg.norm(np.subtract(p, q)) >= 0.2 for i, p in enumerate(pts) for q in pts[:i]))
    xyz = [SQUARE]
    struts = [(1, 2)] if side else []
    for j in range(k):
        n = 5 + j
        xyz.append(np.array([spots[j]]))
        anchors = list(range(1, n))
        a = anchors[picks[j] % len(anchors)]
        struts.append((a, n))
        b = anchors[(picks[j] + 1 + picks[3]) % len(anchors)]
        if b != a:
            struts.append((b, n))
    target = _truss(np.vstack(xyz), struts, name="target")
    problem = AssemblyProblem(_truss(SQUARE, name="square"), target, Depot(2), (3,))
    plan = plan_assembly(problem)
    if plan.found:
        _check_sequence(problem, plan)
    else:
        assert plan.reason and plan.refused


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "trussmp", "assemble", *args], capture_output=True, text=True)


@pytest.mark.parametrize("extra, code, words", [
    (["--max-member", "0.8"], 2, "longer than any gripper"),
    (["--depot", "6:short=0.7051"], 2, "no depot member of that length"),
])
def test_bad_input_exits_2_and_writes_nothing(tmp_path, extra, code, words):
    base = tmp_path / "base.json"
    paper = tm.load_truss("paper")
    ids = [n for n in paper.node_ids.tolist() if n <= 12]
    save_truss(Truss(np.array(ids), paper.xyz[paper.indices(ids)], name="base"), base)
    args = ["--truss", str(base), "--target", "paper", "--depot", "6", "--robots", "1", "--out", str(tmp_path / "o")]
    for i in range(0, len(extra), 2):
        if extra[i] in args:
            args[args.index(extra[i]) + 1] = extra[i + 1]
        else:
            args += extra[i:i + 2]
    r = _cli(*args)
    assert r.returncode == code, r.stderr
    assert words in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_unreachable_depot_exits_3_with_the_reason(tmp_path):
    far = np.vstack([SQUARE, [[6.0, 0, 0]]])
    start, target = tmp_path / "s.json", tmp_path / "t.json"
    save_truss(_truss(far, name="s"), start)
    save_truss(_truss(np.vstack([far, [[0.3, 0.3, 0.5]]]), [(1, 6)], name="t"), target)
    r = _cli("--truss", str(start), "--target", str(target), "--depot", "5", "--robots", "1", "--out",
             str(tmp_path / "o"))
    assert r.returncode == 3 and "not reachable" in r.stdout
    assert not (tmp_path / "o").exists()


def test_cli_writes_the_folder_and_truss_after_reads_back(tmp_path):
    start, target = tmp_path / "s.json", tmp_path / "t.json"
    save_truss(_truss(SQUARE, name="s"), start)
    save_truss(_truss(np.vstack([SQUARE, [[0.3, 0.3, 0.5]]]), [(1, 5), (4, 5), (1, 2)], name="t"), target)
    r = _cli("--truss", str(start), "--target", str(target), "--depot", "2", "--robots", "1", "--out",
             str(tmp_path / "o"), "--json")
    assert r.returncode == 0, r.stderr
    after = tm.load_truss(tmp_path / "o" / "truss_after.json")
    assert sorted(map(tuple, after.struts.tolist())) == [(1, 2), (1, 5), (4, 5)]


def test_task_lists_validate_order_fields_and_member_length():
    ok = parse_tasks([{"move": 5}, {"pick": "L705", "depot": 6}, {"install": [6, 18]}, {"release": True}], "r1")
    xyz = {n: p for n, p in zip(tm.load_truss("paper").node_ids.tolist(), tm.load_truss("paper").xyz)}
    check_task_lists({"r1": ok}, xyz, {"L705": 0.7051})
    with pytest.raises(AssemblyInputError, match=r"tasks\[0\].install: the robot holds no member"):
        parse_tasks([{"install": [1, 2]}], "tasks")
    with pytest.raises(AssemblyInputError, match="unknown field 'nodes'"):
        parse_tasks([{"move": 1, "nodes": 2}], "tasks")
    far = parse_tasks([{"pick": "L705", "depot": 6}, {"install": [1, 2]}], "r1")
    with pytest.raises(AssemblyInputError, match=r"0\.9952 m apart, the member is 0\.7051 m long"):
        check_task_lists({"r1": far}, xyz, {"L705": 0.7051})


def test_mission_file_robots_may_carry_task_lists():
    from trussmp.mission import MissionFileError, mission_from_dict

    d = {"format": "trussmp.mission/1", "truss": "paper",
         "robots": [{"name": "r1", "start": 9, "goal": 21, "tasks": [{"pick": 0.7, "depot": 9}, {"install": [9, 16]},
                                                                    {"release": True}]}]}
    mission_from_dict(d)
    d["robots"][0]["tasks"] = [{"release": True}]
    with pytest.raises(MissionFileError, match=r"robots\[0\].tasks\[0\].release: follows no install"):
        mission_from_dict(d)


def test_mission_planning_refuses_a_goal_next_to_a_task_list():
    from trussmp.errors import TrussmpError
    from trussmp.mission import mission_from_dict, plan_mission

    d = {"format": "trussmp.mission/1", "truss": "paper",
         "robots": [{"name": "r1", "start": 9, "goal": 21, "tasks": [{"pick": 0.7, "depot": 9}, {"install": [9, 16]},
                                                                    {"release": True}]}]}
    with pytest.raises(TrussmpError, match=r"robots.r1.goal: a robot with a task list stays on its start node 9"):
        plan_mission(mission_from_dict(d))
