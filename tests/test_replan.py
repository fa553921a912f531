"""Replanning that learns: local-context keys, twin removal, swing replay, constant retry budgets."""

from __future__ import annotations

import numpy as np
import pytest

from trussmp import build_step_graph
from trussmp.errors import OptionError
from trussmp.generators import triangular_prism
from trussmp.motion import refine as refine_mod
from trussmp.motion.context import StepMemory, node_signatures
from trussmp.motion.refine import RefineOptions, plan_motion, refine_route, stow_candidates
from trussmp.motion.swing import SwingResult
from trussmp.obstacles import Sphere


@pytest.fixture(scope="module")
def chord_truss():
    return triangular_prism(8, 1, 2)


def _key(mem: StepMemory, a: int, b: int) -> int:
    return mem.key(a, b)


def test_translated_twins_share_a_key_and_ends_do_not(chord_truss):
    g = build_step_graph(chord_truss, 0.0, 1.41)
    mem = StepMemory(g)
    # bottom chord: nodes 1..9 along x; interior steps 4->5 and 5->6 are translated twins
    assert _key(mem, 4, 5) == _key(mem, 5, 6)
    assert _key(mem, 4, 5) != _key(mem, 5, 4)  # the opposite displacement
    assert _key(mem, 1, 2) != _key(mem, 4, 5)  # the end of the truss is a different neighbourhood
    sig = mem.signatures
    assert sig[chord_truss.index(4)] == sig[chord_truss.index(5)] != sig[chord_truss.index(1)]


def test_an_obstacle_makes_its_neighbourhood_unique(chord_truss):
    t = chord_truss.with_obstacles([Sphere(name="ball", center=chord_truss.xyz[chord_truss.index(5)] + [0, 0.5, 0.3],
                                           radius=0.05)])
    sig = node_signatures(t, 1.66)
    assert sig[t.index(5)] != sig[t.index(4)]
    assert sig[t.index(5)] != node_signatures(chord_truss, 1.66)[chord_truss.index(5)]


def test_a_failure_removes_every_twin_and_the_step_itself(chord_truss):
    g = build_step_graph(chord_truss, 0.0, 1.41)
    mem = StepMemory(g, coarse=False)
    mem.learn_failure(4, 5)
    pairs = {tuple(sorted(p)) for p in mem.failed_pairs()}
    assert (4, 5) in pairs and (5, 6) in pairs
    assert (1, 2) not in pairs
    twins = {tuple(sorted(p)) for p in g.step_pairs_ids().tolist() if mem.key(*p) == mem.key(4, 5)
             or mem.key(p[1], p[0]) == mem.key(4, 5)}
    assert pairs == twins
    assert g.without_steps(mem.failed_pairs()).n_steps == g.n_steps - len(pairs)


def test_stow_candidates_come_from_the_robot(robot):
    d = np.radians
    classic = [[0, 0, 0, 0, 0], [0, 0, d(90), 0, 0], [0, 0, d(-90), 0, 0], [0, d(45), d(90), d(45), 0],
               [0, d(-45), d(-90), d(-45), 0], [d(90), 0, d(90), 0, 0], [d(90), 0, d(-90), 0, 0]]
    got = stow_candidates(robot)
    assert np.allclose(got[:7], classic)

    from trussmp import models_dir
    from trussmp.robot import load_robot

    seven = load_robot(models_dir() / "cellular_7dof.yaml")
    cands = stow_candidates(seven)
    knee = [j.name for j in seven.spec.joints].index("j4")
    assert all(len(q) == 7 and np.all(q >= seven.lower) and np.all(q <= seven.upper) for q in cands)
    assert len({q.tobytes() for q in cands}) == len(cands) > 7
    assert np.isclose(cands[1][knee], d(90)) and np.count_nonzero(cands[1]) == 1  # the knee folds first


def test_retry_budget_is_constant_in_the_route_length(chord_truss, robot, monkeypatch):
    """The last step cannot be made: its failure costs the same number of grip tries on any route length."""
    calls: list[int] = []
    real = refine_mod.plan_swing

    def counted(*a, **k):
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(refine_mod, "plan_swing", counted)
    opts = RefineOptions(retry_budget=3, max_backtrack=1, learn=False)
    cost = []
    for n in (4, 8):
        route = list(range(1, n + 1))
        bad = route[-1]
        real_lc = refine_mod.landing_candidates

        def lc(truss, ha, h, t, tilts, *args, _bad=bad, _real=real_lc, **kw):
            out = _real(truss, ha, h, t, tilts, *args, **kw)
            return out if t != _bad else [np.array([0.0, 0.0, -1.0])] * 4  # docks from below: never clear

        monkeypatch.setattr(refine_mod, "landing_candidates", lc)
        calls.clear()
        traj, fail = refine_route(chord_truss, route, robot, options=opts, rng=1)
        monkeypatch.setattr(refine_mod, "landing_candidates", real_lc)
        assert traj is None and fail is not None and fail.target == bad
        cost.append(len(calls) - (n - 2))  # swings beyond the n-2 good ones
    assert cost[0] == cost[1] <= 3 + 1


def test_options_are_checked():
    with pytest.raises(OptionError):
        RefineOptions(retry_budget=0)
    with pytest.raises(OptionError):
        RefineOptions(max_backtrack=-1)


def test_learning_removes_twins_before_the_next_route(robot, monkeypatch):
    """Steps along +x cannot be made (a stand-in refinement says so): learning needs far fewer routes."""
    from trussmp.motion.refine import StepFailure

    t = triangular_prism(20, 1, 2)
    bay = float(t.xyz[t.index(2)][0] - t.xyz[t.index(1)][0])

    def fake_refine(truss, nodes, *a, **k):
        xyz = truss.xyz[truss.indices(nodes)]
        for i in range(len(nodes) - 1):
            if np.allclose(xyz[i + 1] - xyz[i], [bay, 0, 0]):
                return None, StepFailure(nodes[i], nodes[i + 1], refine_mod.IK_UNREACHABLE)
        return "trajectory", None

    monkeypatch.setattr(refine_mod, "refine_route", fake_refine)
    tried = {}
    for learn in (True, False):
        mp = plan_motion(t, 1, 21, robot, rng=1, options=RefineOptions(learn=learn, max_replans=100))
        assert mp.found, mp.message
        xyz = t.xyz[t.indices(mp.route.nodes)]
        assert not any(np.allclose(b - a, [bay, 0, 0]) for a, b in zip(xyz[:-1], xyz[1:], strict=False))
        tried[learn] = len(mp.routes_tried)
    assert tried[True] <= 16 and tried[True] * 2 < tried[False]


def test_learning_falls_back_to_the_failed_steps_alone(robot, monkeypatch):
    """A ladder: the middle steps of both rails fail; their twins cut every route, so only the
    steps that failed stay removed, and the plan is found through twins of them."""
    from trussmp.motion.refine import StepFailure

    t = triangular_prism(20, 1, 1)  # two parallel chords joined by rungs
    g = build_step_graph(t, 0.0, 1.0)  # chord and rung steps only
    failed: list[tuple[int, int]] = []

    def fake_refine(truss, nodes, *a, **k):
        if len(failed) < 2:
            i = len(nodes) // 2 - 4 * len(failed)  # the second in another bay, so the ladder stays connected
            failed.append((nodes[i], nodes[i + 1]))
            return None, StepFailure(nodes[i], nodes[i + 1], refine_mod.IK_UNREACHABLE)
        return "trajectory", None

    monkeypatch.setattr(refine_mod, "refine_route", fake_refine)
    mp = plan_motion(t, 1, 21, robot, rng=1, graph=g)
    assert mp.found and len(mp.routes_tried) == 3
    steps = list(zip(mp.route.nodes[:-1], mp.route.nodes[1:], strict=False))
    assert not any(s in failed or s[::-1] in failed for s in steps)
    mem = StepMemory(g)
    twin_keys = {mem.key(*f) for f in failed}
    assert any(mem.key(*s) in twin_keys for s in steps)  # a twin of a failed step is used: the fallback


def test_a_wrong_key_never_gives_a_colliding_plan(tmp_path, paper, robot, monkeypatch):
    """Every step made a 'twin' of every other: replays are attempted everywhere, and must be re-validated."""
    from trussmp.verify import check_files

    monkeypatch.setattr(StepMemory, "key", lambda self, a, b: 7)
    mp = plan_motion(paper, 9, 21, robot, rng=1)
    assert mp.found
    tr = mp.trajectory
    from trussmp.robot import load_robot

    tr.robot_urdf_path = load_robot("default").write_urdf(tmp_path / "robot.urdf")  # not the shared fixture
    tr.save(tmp_path / "trajectory.json")
    assert check_files(tmp_path) == []


def test_replay_reuses_swings_on_a_periodic_chord(robot):
    chord_truss = triangular_prism(12, 1, 2)
    g = build_step_graph(chord_truss, 0.0, 1.41)
    mem = StepMemory(g)
    traj, fail = refine_route(chord_truss, list(range(1, 14)), robot, rng=1, memory=mem)
    assert traj is not None and fail is None
    assert mem.hits >= 3  # interior steps repeat: some swings are replays
    again = StepMemory(g)
    traj2, _ = refine_route(chord_truss, list(range(1, 14)), robot, rng=1, memory=again)
    assert traj2 is not None and np.array_equal(traj.q, traj2.q)  # same seed, same plan


def test_memory_keeps_few_checkers_and_plans_the_same(robot):
    """Exact swings are replayed whether or not their stance checker was kept (the checkers hold
    the collision objects, so a mission's memory keeps only the most recent ones)."""
    from trussmp.collision import Scene

    chord_truss = triangular_prism(12, 1, 2)
    g = build_step_graph(chord_truss, 0.0, 1.41)
    scene = Scene(chord_truss, robot)
    route = list(range(1, 14))
    plans = []
    for keep in (64, 1):
        mem = StepMemory(g, keep_checkers=keep)
        traj, _ = refine_route(chord_truss, route, robot, scene, rng=1, memory=mem)
        hits = mem.hits
        again, _ = refine_route(chord_truss, route, robot, scene, rng=1, memory=mem)  # exact replays
        assert len(mem.checkers) <= keep and mem.hits > hits
        assert traj is not None and again is not None and np.array_equal(traj.q, again.q)
        plans.append(again.q)
    assert np.array_equal(plans[0], plans[1])


def test_class_keys_are_invariant_under_the_lattice_symmetries():
    from trussmp.generators import cubic_lattice

    t = cubic_lattice(4, 4, 4)
    g = build_step_graph(t, 0.0, 1.545)
    mem = StepMemory(g)

    def nid(x, y, z):
        return 1 + x + 4 * y + 16 * z

    # a face diagonal from an edge node into the interior, and its rotated and mirrored twins
    k = mem.class_key(nid(0, 0, 1), nid(1, 1, 1))
    assert k == mem.class_key(nid(0, 0, 2), nid(1, 1, 2))  # translated
    assert k == mem.class_key(nid(3, 0, 1), nid(2, 1, 1))  # mirrored in x
    assert k == mem.class_key(nid(1, 0, 0), nid(1, 1, 1))  # rotated: the edge along x
    assert k != mem.class_key(nid(1, 1, 1), nid(0, 0, 1))  # the opposite step
    assert k != mem.class_key(nid(1, 0, 1), nid(2, 1, 1))  # from a face node
    # the translation-only context key tells the rotated twin apart
    assert mem.key(nid(0, 0, 1), nid(1, 1, 1)) != mem.key(nid(1, 0, 0), nid(1, 1, 1))
    fw, bw = mem.class_keys
    assert len(set(fw.tolist()) | set(bw.tolist())) == 21  # any cubic lattice at this reach
    big = StepMemory(build_step_graph(cubic_lattice(6, 6, 6), 0.0, 1.545))
    assert set(big.class_keys[0].tolist()) | set(big.class_keys[1].tolist()) == set(fw.tolist()) | set(bw.tolist())
    # a learnt class removes all its twins; forgetting it brings them back
    mem.learn_failure(nid(0, 0, 1), nid(1, 1, 1))
    pairs = {tuple(sorted(p)) for p in mem.failed_pairs()}
    assert (nid(0, 0, 1), nid(1, 1, 1)) in pairs and tuple(sorted((nid(1, 0, 0), nid(1, 1, 1)))) in pairs
    assert (1, 2) not in pairs
    assert mem.forget_last_class() and mem.failed_pairs() == []


def test_failed_grip_queries_are_not_solved_again(chord_truss, robot, monkeypatch):
    """A grip IK query without a solution is remembered by its holder-relative geometry."""
    calls: list[int] = []
    real = refine_mod.solve_grip_ik_detailed

    def counted(*a, **k):
        out = real(*a, **k)
        if not out:
            calls.append(1)
        return out

    monkeypatch.setattr(refine_mod, "solve_grip_ik_detailed", counted)
    g = build_step_graph(chord_truss, 0.0, 1.41)
    mem = StepMemory(g)
    refine_route(chord_truss, [4, 13], robot, rng=1, memory=mem)  # 4.7 m: never reachable
    first = len(calls)
    assert mem.ik_failed
    refine_route(chord_truss, [4, 13], robot, rng=2, memory=mem)
    assert len(calls) == first  # every failed query was answered from memory


def test_a_step_whose_swing_failed_in_full_gets_one_attempt_per_further_try(chord_truss, robot, monkeypatch):
    """After one swing of a step spent every OMPL attempt, its other approaches and visits get one each."""
    real = refine_mod.plan_swing
    bad = 5
    attempts: list[int] = []

    def failing(checker, q0, q1, lo, hi, options):
        if any(bad in set(nodes) for nodes in checker.stance.allowed.values()):
            attempts.append(options.attempts)
            return SwingResult(False, np.zeros((0, len(q0))), "failed", 0.0, message="forced")
        return real(checker, q0, q1, lo, hi, options)

    monkeypatch.setattr(refine_mod, "plan_swing", failing)
    traj, fail = refine_route(chord_truss, [1, 2, 3, 4, 5], robot, rng=1)
    assert traj is None and fail is not None and fail.target == bad
    default = RefineOptions().swing.attempts
    assert default > 1 and len(attempts) >= 2
    assert attempts[0] == default and set(attempts[1:]) == {1}


def test_backing_up_counts_approaches_that_cannot_dock(chord_truss, robot, monkeypatch):
    """Once a deeper swing failed, approaches without an IK solution cost retry budget like grip tries,
    so backing up over many undockable approaches stays bounded."""
    bogus = np.array([0.0, 0.6, 0.8])
    real_lc, real_ik, real_sw = refine_mod.landing_candidates, refine_mod._Refiner.ik, refine_mod.plan_swing
    tried: list[int] = []

    def lc(truss, ha, h, t, tilts, *a, **kw):
        out = real_lc(truss, ha, h, t, tilts, *a, **kw)
        return out[:1] + [bogus.copy() for _ in range(20)] + out[1:] if t in (3, 4) else out

    def ik(self, holder, base, target, approach, q0, n, restarts):
        if np.array_equal(approach, bogus):
            k = next(i for i, node in enumerate(self.route) if np.allclose(self.p(node), target))
            tried.append(k < self.reached)  # backing up, or a first visit whose first approach failed
            return []
        return real_ik(self, holder, base, target, approach, q0, n, restarts)

    def sw(checker, q0, q1, lo, hi, options):
        if any(5 in set(nodes) for nodes in checker.stance.allowed.values()):
            return SwingResult(False, np.zeros((0, len(q0))), "failed", 0.0, message="forced")
        return real_sw(checker, q0, q1, lo, hi, options)

    monkeypatch.setattr(refine_mod, "landing_candidates", lc)
    monkeypatch.setattr(refine_mod._Refiner, "ik", ik)
    monkeypatch.setattr(refine_mod, "plan_swing", sw)
    opts = RefineOptions(learn=False, retry_budget=10, max_tries=2)  # budget left for backing up
    traj, fail = refine_route(chord_truss, [1, 2, 3, 4, 5], robot, options=opts, rng=1)
    assert traj is None and fail is not None and fail.target == 5
    assert 0 < sum(tried) <= opts.retry_budget
