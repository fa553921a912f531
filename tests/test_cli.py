"""The trussmp command: output, exit codes, one-line errors, no partial files."""

import json

import pytest

from trussmp.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_route_text_and_json(capsys):
    code, out, _ = run(capsys, "route", "--truss", "paper", "--start", "9", "--goal", "21")
    assert code == 0 and "9 -> 16 -> 18 -> 19 -> 21" in out and "4509.90 mm" in out
    code, out, _ = run(capsys, "route", "--truss", "paper", "--start", "9", "--goal", "21", "--json")
    d = json.loads(out)
    assert code == 0 and d["nodes"] == [9, 16, 18, 19, 21]
    for key in ("planner", "status", "nodes", "length_m", "cost", "time_s"):
        assert key in d


def test_route_metaheuristic_json_has_history(capsys):
    code, out, _ = run(capsys, "route", "--truss", "paper", "--start", "9", "--goal", "21", "--planner",
                       "fusion-aco", "--seed", "4", "--ants", "10", "--iterations", "10", "--json")
    d = json.loads(out)
    assert code == 0 and len(d["history"]) == 10 and d["status"] == "FOUND"
    code, out, _ = run(capsys, "route", "--truss", "paper", "--start", "9", "--goal", "21", "--planner", "aco",
                       "--seed", "4")
    assert code == 0 and "convergence over" in out


def test_route_seed_is_deterministic(capsys):
    args = ("route", "--truss", "paper", "--start", "9", "--goal", "21", "--planner", "aco", "--seed", "7", "--json")
    a = json.loads(run(capsys, *args)[1])
    b = json.loads(run(capsys, *args)[1])
    assert a["nodes"] == b["nodes"] and a["history"] == b["history"]


def test_list_planners(capsys):
    code, out, _ = run(capsys, "route", "--list-planners")
    assert code == 0
    for name in ("astar", "dijkstra", "aco", "gsa", "fusion-aco"):
        assert name in out


def test_truss_info(capsys):
    code, out, _ = run(capsys, "truss", "info", "paper", "--json")
    d = json.loads(out)
    assert code == 0 and (d["nodes"], d["struts"], d["steps"]) == (24, 55, 107)


def test_no_route_exit_3(capsys):
    code, out, _ = run(capsys, "route", "--truss", "paper", "--start", "9", "--goal", "21", "--reach-max", "0.6")
    assert code == 3 and "NO_ROUTE" in out


@pytest.mark.parametrize("argv,needle", [
    (["route", "--truss", "paper", "--start", "9", "--goal", "99"], "goal node 99"),
    (["route", "--truss", "paper", "--start", "9", "--goal", "9"], "same node"),
    (["route", "--truss", "nope.json", "--start", "9", "--goal", "21"], "no such truss file"),
    (["route", "--truss", "paper", "--start", "9", "--goal", "21", "--reach-min", "2", "--reach-max", "1"],
     "greater than reach_max"),
    (["route", "--truss", "paper", "--start", "9", "--goal", "21", "--reach-max", "0"], "reach_max"),
    (["route", "--truss", "paper", "--start", "9", "--goal", "21", "--planner", "bogus"], "unknown planner"),
    (["route", "--truss", "paper", "--start", "9", "--goal", "21", "--planner", "aco", "--ants", "0"], "ants"),
    (["route", "--truss", "paper", "--start", "9", "--goal", "21", "--planner", "aco", "--option", "rho=2"], "rho"),
    (["route", "--truss", "paper", "--start", "9", "--goal", "21", "--objective", "fast"], "objective"),
    (["route", "--truss", "paper", "--start", "x", "--goal", "21"], "invalid int"),
    (["plan", "--truss", "paper", "--start", "9", "--goal", "21", "--swing-planner", "Nope"], "Nope"),
])
def test_bad_input_exit_2(capsys, argv, needle):
    code = None
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse errors
        code = exc.code
    _, err = capsys.readouterr()
    assert code == 2
    assert needle in err and err.count("\n") == 1, err


def test_plan_writes_files(tmp_path, capsys):
    out = tmp_path / "plan"
    code, text, _ = run(capsys, "plan", "--truss", "paper", "--start", "9", "--goal", "21", "--out", str(out))
    assert code == 0, text
    assert "verified: collision-free" in text
    assert {p.name for p in out.iterdir()} == {"trajectory.json", "trajectory.csv", "truss.json",
                                               "cellular_biped.yaml", "cellular_biped.urdf"}
    d = json.loads((out / "trajectory.json").read_text())
    assert d["route"] == [9, 16, 18, 19, 21] and (out / d["robot_urdf"]).is_file() and (out / d["truss"]).is_file()


def test_plan_bad_module_file_no_output(tmp_path, capsys):
    bad = tmp_path / "robot.yaml"
    bad.write_text("format: trussmp.robot/1\nname: x\nunits: m\nmodules:\n  - {type: warp, name: a}\n")
    out = tmp_path / "plan"
    code, _, err = run(capsys, "plan", "--truss", "paper", "--start", "9", "--goal", "21", "--robot", str(bad),
                       "--out", str(out))
    assert code == 2 and "robot.yaml" in err and err.count("\n") == 1
    assert not out.exists()


def test_plan_goal_enclosed_by_obstacle(tmp_path, capsys):
    import numpy as np

    from trussmp import Box, load_truss, save_truss

    t = load_truss("paper")
    t = t.with_obstacles([Box("cage", t.xyz[t.index(21)], size=np.full(3, 0.3))])
    path = save_truss(t, tmp_path / "caged.json")
    out = tmp_path / "plan"
    code, _, err = run(capsys, "plan", "--truss", str(path), "--start", "9", "--goal", "21", "--out", str(out))
    assert code == 2 and "goal node 21 is covered by an obstacle" in err
    assert not out.exists()


def test_plan_unreachable_exit_3_no_output(tmp_path, capsys):
    out = tmp_path / "plan"
    code, text, _ = run(capsys, "plan", "--truss", "paper", "--start", "9", "--goal", "21", "--reach-min", "1.7",
                        "--reach-max", "2.5", "--out", str(out), "--json")
    d = json.loads(text)
    assert code == 3 and d["status"] in ("NO_MOTION", "NO_ROUTE") and d["failures"]
    assert not out.exists()


def test_plan_with_static_preview(tmp_path, capsys):
    out, html = tmp_path / "plan", tmp_path / "plan.html"
    code, text, _ = run(capsys, "plan", "--truss", "paper", "--start", "9", "--goal", "16", "--out", str(out),
                        "--html", str(html), "--no-verify")
    assert code == 0 and html.is_file(), text
    page = html.read_text()
    assert "animation" in page.lower() and "https://" not in page
    code, _, _ = run(capsys, "view", str(out / "trajectory.json"), "--html", str(tmp_path / "again.html"))
    assert code == 0 and (tmp_path / "again.html").is_file()


def test_view_malformed_trajectory_exit_2(tmp_path, capsys):
    bad = tmp_path / "trajectory.json"
    bad.write_text('{"format": "trussmp.trajectory/1", "truss": "missing.json"}')
    code, _, err = run(capsys, "view", str(bad), "--html", str(tmp_path / "x.html"))
    assert code == 2 and "missing.json" in err and not (tmp_path / "x.html").exists()
