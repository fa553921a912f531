"""The robot's reach: bisection with the grip IK, checked against the analytic bound and the IK itself."""

import numpy as np
import pytest

from trussmp.robot import load_robot, robot_spec_from_dict
from trussmp.robot.reach import REACH_TOL, docks, longest_docked_step, robot_reach


def short_links(robot, length=0.45):
    """The default biped with both 0.72 m links cut to ``length``."""
    import yaml

    d = yaml.safe_load(robot.spec.source.read_text())
    for m in d["modules"]:
        if m["type"] == "link":
            m["length"] = length
    d["name"] = "short_biped"
    return load_robot(robot_spec_from_dict(d))


@pytest.fixture(scope="module")
def short(robot):
    return short_links(robot)


def test_default_reach_covers_the_paper_steps_only(robot, paper):
    r = robot_reach(robot)
    steps = np.linalg.norm(paper.xyz[:, None] - paper.xyz[None], axis=2)
    longest_used, next_longer = 1.4048, 1.5742  # the paper's longest step and the next node distance
    assert np.any(np.isclose(steps, longest_used, atol=1e-4)) and np.any(np.isclose(steps, next_longer, atol=1e-4))
    assert longest_used < r.max < next_longer
    assert r.min == 0.0 and r.slack_deg == 15.0


@pytest.mark.parametrize("which", ["default", "short"])
def test_upright_reach_matches_the_analytic_bound(robot, short, which):
    """Upright grips at equal height: the bending joints are exactly d apart, so d_max = max_reach."""
    rb = robot if which == "default" else short
    r = robot_reach(rb)
    assert r.upright == pytest.approx(rb.max_reach, abs=3 * REACH_TOL)
    assert r.max <= r.upright  # the slack only takes reach away


def test_short_links_get_a_smaller_reach(robot, short):
    d, s = robot_reach(robot), robot_reach(short)
    assert s.max < d.max - 0.4
    assert 0.9914 < s.max < 1.2166  # the paper's 0.99 m steps stay, its 1.22 m and 1.40 m ones go


def test_reach_is_where_the_ik_stops_docking(robot):
    """Inside the reach every slack tilt docks; 1 cm beyond, the binding tilt fails even with many restarts."""
    r = robot_reach(robot)
    for tilt in (-15.0, 0.0, 15.0):
        assert docks(robot, r.max, tilt) is not None
    assert docks(robot, r.max + 0.01, 15.0, restarts=60) is None
    assert longest_docked_step(robot, 15.0) == pytest.approx(r.max, abs=REACH_TOL)


def test_reach_computed_once_per_robot(robot):
    assert robot_reach(robot) is robot_reach(load_robot("default"))


def test_plan_takes_the_robots_reach(paper, short):
    """With 0.45 m links the step graph holds no step the robot cannot reach at all."""
    from trussmp.motion import RefineOptions, plan_motion

    mp = plan_motion(paper, 9, 21, short, options=RefineOptions(max_replans=0))
    assert mp.reach["source"] == "robot" and mp.reach["max"] == robot_reach(short).max
    assert all(f.reason != "IK unreachable" for f in mp.failures)


def test_cli_robot_info_states_dimensions_limits_and_reach(capsys, tmp_path, robot):
    import json

    from trussmp.cli import main

    assert main(["robot", "info", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["name"] == "cellular_biped" and d["dof"] == 5 and len(d["joints"]) == 5
    assert d["joints"][1]["lower_deg"] == pytest.approx(-90.0) and d["joints"][1]["upper_deg"] == pytest.approx(90.0)
    assert d["reach"]["max"] == robot_reach(robot).max and d["length_m"] == pytest.approx(2.30)
    assert main(["robot", "info", "default"]) == 0
    assert f"reach (0, {robot_reach(robot).max:.3f}] m" in capsys.readouterr().out
    assert main(["robot", "info", str(tmp_path / "missing.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "missing.yaml" in err


def test_cli_plan_json_states_reach_and_its_source(capsys, tmp_path, robot):
    import json

    from trussmp.cli import main

    args = ["plan", "--truss", "paper", "--start", "9", "--goal", "16", "--no-verify", "--json"]
    assert main([*args, "--out", str(tmp_path / "a")]) == 0
    assert json.loads(capsys.readouterr().out)["reach"] == {"min": 0.0, "max": robot_reach(robot).max,
                                                            "source": "robot"}
    assert main([*args, "--out", str(tmp_path / "b"), "--reach-max", "1.3"]) == 0
    assert json.loads(capsys.readouterr().out)["reach"] == {"min": 0.0, "max": 1.3, "source": "option"}
