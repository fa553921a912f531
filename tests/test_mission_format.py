"""Mission files and the route level (SIPP, occupancy, duration model): fast, no refinement."""

import json

import numpy as np
import pytest

import trussmp as tm
from trussmp.mission import MissionFileError, load_mission
from trussmp.mission.sipp import Constraints, Sipp
from trussmp.mission.timeline import INF, DurationModel, Heuristic, StateSpace


def write(tmp_path, d, name="m.json"):
    p = tmp_path / name
    p.write_text(json.dumps(d))
    return p


BASE = {"format": "trussmp.mission/1", "truss": "paper", "seed": 1,
        "robots": [{"name": "r1", "robot": "default", "start": 9, "holding": "A", "goal": 21},
                   {"name": "r2", "start": 21, "goal": 9}]}


def test_load_json_and_yaml(tmp_path):
    m = load_mission(write(tmp_path, BASE))
    assert [r.name for r in m.robots] == ["r1", "r2"] and m.robots[1].robot == "default" and m.seed == 1
    y = tmp_path / "m.yaml"
    y.write_text("format: trussmp.mission/1\ntruss: paper\nrobots:\n  - {name: a, start: 1, goal: 2}\n"
                 "obstacles:\n  - name: box\n    type: box\n    size: [0.2, 0.2, 0.2]\n    keyframes:\n"
                 "      - {t: 5, center: [0, 0, 1]}\n      - {t: 15, center: [2, 0, 1]}\n")
    m = load_mission(y)
    ob = m.moving_obstacles[0]
    assert ob.span == (5.0, 15.0)
    assert np.allclose(ob.pose_at(10.0)[:3, 3], [1, 0, 1]) and np.allclose(ob.pose_at(0.0)[:3, 3], [0, 0, 1])


@pytest.mark.parametrize("patch, field", [
    ({"format": "trussmp.mission/2"}, "format"),
    ({"robots": []}, "robots"),
    ({"robots": [{"name": "r1", "start": 9}]}, "robots[0].goal"),
    ({"robots": [{"name": "r1", "start": 9, "goal": 9}]}, "robots[0].goal"),
    ({"robots": [{"name": "r1", "start": 9, "goal": 21}, {"name": "r1", "start": 1, "goal": 2}]}, "robots[1].name"),
    ({"robots": [{"name": "r1", "start": 9, "goal": 21}, {"name": "r2", "start": 9, "goal": 2}]}, "robots[1].start"),
    ({"robots": [{"name": "a/b", "start": 9, "goal": 21}]}, "robots[0].name"),
    ({"robots": [{"name": "r1", "start": 9, "goal": 21, "holding": "C"}]}, "robots[0].holding"),
    ({"robots": [{"name": "r1", "start": 9, "goal": 21, "speed": 3}]}, "robots[0]"),
    ({"truss": "nope.json"}, "truss"),
    ({"obstacles": [{"name": "b", "type": "box", "size": [1, 1, 1],
                     "keyframes": [{"t": 5, "center": [0, 0, 0]}, {"t": 5, "center": [1, 0, 0]}]}]}, "keyframes[1].t"),
    ({"obstacles": [{"name": "b", "type": "cone", "keyframes": []}]}, "obstacles[0].type"),
    ({"colour": "red"}, "colour"),
    ({"options": {"budget": "many"}}, "options.budget"),
    ({"options": {"method": "fast"}}, "options.method"),
    ({"options": {"horizon_s": -1}}, "options.horizon_s"),
])
def test_bad_fields_name_the_field(tmp_path, patch, field):
    with pytest.raises(MissionFileError) as e:
        load_mission(write(tmp_path, BASE | patch))
    msg = str(e.value)
    assert field in msg and "\n" not in msg and len(msg) < 240


def test_cli_bad_input_exit_2(tmp_path, capsys):
    from trussmp.cli import main

    code = main(["mission", str(write(tmp_path, BASE | {"seed": -1})), "--out", str(tmp_path / "o")])
    assert code == 2 and "seed" in capsys.readouterr().err and not (tmp_path / "o").exists()


@pytest.fixture(scope="module")
def paper_sipp(paper_graph):
    sp = StateSpace(paper_graph)
    model = DurationModel(sp, np.radians(30.0))
    return sp, model, Sipp(sp, model, Heuristic(sp, model))


def test_sipp_alone_matches_dijkstra_over_states(paper, paper_sipp):
    sp, model, sipp = paper_sipp
    r = sipp.plan(paper.index(9), paper.index(21), Constraints()).route
    assert r.nodes[0] == paper.index(9) and r.nodes[-1] == paper.index(21)
    assert all(b.t0 == pytest.approx(a.t1) for a, b in zip(r.swings, r.swings[1:]))  # no wait when alone
    h = Heuristic(sp, model).to_goal(paper.index(21))
    assert r.finish == pytest.approx(h[sp.state(None, paper.index(9))])


def test_sipp_waits_for_a_forbidden_ball_head_or_goes_around(paper, paper_sipp):
    _, _, sipp = paper_sipp
    free = sipp.plan(paper.index(9), paper.index(21), Constraints()).route
    v = free.nodes[2]
    a = free.swings[0].t1
    cons = Constraints()
    cons.forbid_node(v, 0.0, a + 30.0)
    r = sipp.plan(paper.index(9), paper.index(21), cons).route
    occ = r.occupancy()
    for lo, hi in occ.get(v, []):
        assert hi <= 0.0 + 1e-9 or lo >= a + 30.0 - 1e-9
    assert r.finish > free.finish
    cons.forbid_node(paper.index(21), 0.0, INF)
    assert sipp.plan(paper.index(9), paper.index(21), cons).route is None


def test_occupancy_follows_the_gait(paper, paper_sipp):
    _, _, sipp = paper_sipp
    r = sipp.plan(paper.index(9), paper.index(21), Constraints()).route
    occ = r.occupancy()
    n0, n1, n2 = r.nodes[:3]
    assert occ[n0] == [(0.0, pytest.approx(r.swings[1].t0))]  # let go when the second swing starts
    assert occ[n1][0][0] == pytest.approx(r.swings[0].t1)  # gripped when the first swing docks
    assert occ[r.nodes[-1]][-1][1] == INF and occ[r.nodes[-2]][-1][1] == INF  # docked for good at the end
    assert n2 in occ


def test_swing_start_constraint_delays_the_swing(paper, paper_sipp):
    _, _, sipp = paper_sipp
    free = sipp.plan(paper.index(9), paper.index(21), Constraints()).route
    sw = free.swings[1]
    cons = Constraints()
    cons.forbid_start(sw.state_from, sw.n, sw.t0, sw.t0 + 7.0)
    r = sipp.plan(paper.index(9), paper.index(21), cons).route
    same = [s for s in r.swings if s.state_from == sw.state_from and s.n == sw.n]
    assert all(not (sw.t0 - 1e-9 <= s.t0 < sw.t0 + 7.0) for s in same)
    assert r.finish >= free.finish


def test_duration_model_learns_by_class(paper_graph):
    sp = StateSpace(paper_graph)
    model = DurationModel(sp, np.radians(30.0))
    k = 0
    before = model.slot(k)
    assert model.learn(k, before + 5.0) and model.slot(k) == pytest.approx(before + 5.0)
    assert not model.learn(k, before)  # never shorter once measured
    n = model.ban(k)
    assert n >= 1 and model.slot(k) >= 1e11


def test_learnt_bans_spare_protected_swings(paper_graph):
    """A swing of a route refined whole is never removed by a failure of its class or of a twin step,
    only by its own failure; removing it through a class could cut a robot off from its goal."""
    sp = StateSpace(paper_graph)
    model = DurationModel(sp, np.radians(30.0))
    cls = next(c for c in range(len(model._members)) if len(model._members[c]) >= 3)
    k, keep, other = (int(m) for m in model._members[cls][:3])
    model.protect([keep])
    n = model.ban(k)
    assert model.slot(k) >= 1e11 and model.slot(other) >= 1e11 and model.slot(keep) < 1e11
    assert n == len(model._members[cls]) - 1
    c, nn = int(sp.c[keep]), int(sp.n[keep])
    model.ban_steps([(c, nn)])
    assert model.slot(keep) < 1e11
    model.ban_exact(keep)
    assert model.slot(keep) >= 1e11 and keep not in model.protected


def test_promoted_priority_order():
    from trussmp.mission.ccbs import _promoted

    assert _promoted([0, 1, 2, 3], 3, 1) == [0, 3, 1, 2]
    assert _promoted([0, 1, 2, 3], 2, None) == [2, 0, 1, 3]
    assert _promoted([0, 1, 2, 3], 0, 3) == [1, 2, 0, 3]


def test_generated_truss_state_space_is_small_enough():
    g = tm.build_step_graph(tm.triangular_prism(10, 10, 2), 0.0, 1.41)
    sp = StateSpace(g)
    assert sp.n_states == 2 * g.n_steps + g.n_nodes
    # every swing leaves from the state it names and never straight back
    k = np.arange(len(sp.src))
    entry = sp.src < sp.n_entries
    assert np.all(sp.p[k[entry]] != sp.n[k[entry]])
