"""The trussmp command: output, exit codes, one-line errors, no partial files."""

import json

import pytest

from trussmp.cli import main


def strict_json(text):
    """Parse ``text`` as strict JSON: one object per output, no NaN or Infinity."""
    def refuse(name):
        raise AssertionError(f"non-standard JSON constant {name} in output")

    assert text.endswith("\n") and text.count("\n") == 1, "--json prints one line"
    return json.loads(text, parse_constant=refuse)


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    if "--json" in argv:
        strict_json(out)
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


# ------------------------------------------------------------------ hostile input, strict JSON, Ctrl-C
ROUTE = ["route", "--truss", "paper", "--start", "9", "--goal", "21"]


def test_non_finite_numbers_are_null(capsys):
    code, out, _ = run(capsys, *ROUTE, "--planner", "fusion-aco", "--option", "gsa_iterations=0", "--seed", "1",
                       "--json")
    d = strict_json(out)
    assert code == 0 and d["gsa_cost"] is None and d["gsa_route"] is None and d["history"]


@pytest.mark.parametrize("argv, needle", [
    (["route", "--truss", "nope.json", "--start", "9", "--goal", "21"], "no such truss file"),
    ([*ROUTE, "--reach-max", "0"], "reach_max"),
    (["route", "--truss", "paper", "--start", "x", "--goal", "21"], "invalid int"),
    ([*ROUTE, "--planner", "aco", "--option", "alpha=" + "9" * 400], "alpha"),
    ([*ROUTE, "--planner", "fusion-aco", "--option", "gsa_agents=10000000"], "gsa_agents"),
    (["truss", "info", "nope.json"], "no such truss file"),
    (["plan", "--truss", "paper", "--start", "9", "--goal", "21", "--robot", "nope.yaml"], "no such robot file"),
])
def test_bad_input_with_json_prints_one_object(capsys, argv, needle):
    code, out, err = run(capsys, *argv, "--json")
    d = strict_json(out)
    assert code == 2 and d["status"] == "BAD_INPUT" and needle in d["error"]
    assert err.count("\n") == 1 and needle in err


@pytest.mark.parametrize("option, needle", [
    ("alpha=" + "9" * 400, "alpha: expected a finite number"),
    ("alpha=" + "9" * 5000, "alpha: expected a finite number"),
    ("beta=" + "[" * 100_000, "beta: expected a finite number"),
    ("ants=" + "9" * 400, "ants: expected an integer >= 1 and <= 100000"),
    ("ants=1e400", "ants: expected an integer"),
    ("iterations=10000001", "iterations: expected an integer >= 1 and <= 1000000"),
    ("x" * 10_000 + "=1", "has no such option"),
])
def test_hostile_options_exit_2_in_one_short_line(capsys, option, needle):
    code, _out, err = run(capsys, *ROUTE, "--planner", "aco", "--option", option)
    assert code == 2 and needle in err and err.count("\n") == 1 and len(err) < 300, err[:400]


@pytest.mark.parametrize("option", ["gsa_agents=10000000", "gsa_agents=10001", "gsa_iterations=10000000",
                                    "ants=100001", "nc_max=10000000"])
def test_size_options_are_bounded(capsys, option):
    code, _, err = run(capsys, *ROUTE, "--planner", "fusion-aco", "--option", option, "--time-limit", "1")
    assert code == 2 and option.split("=")[0] in err and "<=" in err


def test_hostile_flag_values_are_cut(capsys):
    code, _, err = run(capsys, *ROUTE, "--ants", "9" * 5000)
    assert code == 2 and err.count("\n") == 1 and len(err) < 260
    code, _, err = run(capsys, "route", "--truss", "paper", "--start", "9" * 400, "--goal", "21")
    assert code == 2 and "start node <integer of 400 digits>" in err


def test_time_limit_holds_in_the_gsa_seeding(capsys):
    """A GSA seeding far beyond the limit stops at it: no ant iteration starts."""
    code, out, _ = run(capsys, *ROUTE, "--planner", "fusion-aco", "--option", "gsa_agents=10000",
                       "--option", "gsa_iterations=1000000", "--time-limit", "0.3", "--seed", "1", "--json")
    d = strict_json(out)
    assert code in (0, 3) and "time limit 0.3 s reached" in d["message"] and d["iterations"] == 0


def _ctrl_c_reaches_child() -> None:
    """A shell that runs the suite in the background ignores SIGINT, and children inherit that."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_at_any_moment_is_one_line():
    """SIGINT while trussmp imports, parses or plans: exit 130 and one line, never a traceback."""
    import signal
    import subprocess
    import sys
    import time

    boot = ("import runpy, sys; sys.argv = ['trussmp', 'route', '--truss', 'paper', '--start', '9', '--goal', '21',"
            " '--planner', 'aco', '--ants', '1000', '--iterations', '100000']; sys.stderr.write('ready\\n');"
            " sys.stderr.flush(); runpy.run_module('trussmp', run_name='__main__', alter_sys=True)")
    for delay in (0.05, 0.2, 0.5, 1.0, 2.0):
        p = subprocess.Popen([sys.executable, "-c", boot], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             preexec_fn=_ctrl_c_reaches_child)
        assert p.stderr.readline() == "ready\n"
        time.sleep(delay)  # a point in the run, not a measurement
        p.send_signal(signal.SIGINT)
        _out, err = p.communicate(timeout=60)
        started = "trussmp/__main__.py" in err or "trussmp/cli.py" in err
        if p.returncode != 130 and not started:  # interrupted in this boot line or runpy, before trussmp's entry
            continue
        assert p.returncode == 130 and err == "trussmp: interrupted\n", (delay, err[-300:])


def test_an_interrupt_lost_inside_the_run_still_ends_the_command():
    """A KeyboardInterrupt swallowed where Python ignores exceptions (a finaliser, a compiled callback):
    the safety stop armed by the first SIGINT ends the process with exit 130 and one line."""
    import signal
    import subprocess
    import sys

    child = ("import sys, time; from trussmp import interrupt; interrupt.GRACE_S = 0.5; interrupt.install()\n"
             "first = True\n"
             "while True:\n"
             "    try:\n"
             "        if first:\n"
             "            first = False\n"
             "            sys.stderr.write('ready\\n')\n"
             "            sys.stderr.flush()\n"
             "        time.sleep(0.05)\n"
             "    except KeyboardInterrupt:\n"
             "        pass  # lost, as in a finaliser\n")
    p = subprocess.Popen([sys.executable, "-c", child], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=_ctrl_c_reaches_child)
    assert p.stderr.readline() == "ready\n"
    p.send_signal(signal.SIGINT)
    _out, err = p.communicate(timeout=60)
    assert p.returncode == 130 and err == "trussmp: interrupted\n", err[-300:]
