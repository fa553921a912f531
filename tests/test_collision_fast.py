"""The batched checker against the per-configuration reference scene: identical verdicts.

Configurations are drawn near contact (bisected between a free and a colliding
configuration) as well as uniformly, on the paper truss and on a generated truss with
one obstacle of every kind, in both stances, with docking permissions and self-collision.
"""

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

from trussmp.collision import Scene, Stance
from trussmp.collision.reference import ReferenceScene
from trussmp.generators import triangular_prism
from trussmp.geometry import rot_z_to
from trussmp.obstacles import Box, Cylinder, MeshObstacle, Sphere


def pose(p, approach):
    T = np.eye(4)
    T[:3, :3] = rot_z_to(np.asarray(approach, float))
    T[:3, 3] = p
    return T


@pytest.fixture(scope="module")
def obstacle_truss():
    tr = triangular_prism(3, 3, 2)
    p = tr.xyz[tr.index(int(tr.node_ids[5]))]
    m = trimesh.creation.icosphere(radius=0.12).apply_translation(p + np.array([0.3, 0.3, 0.5]))
    obs = [Box("box1", p + np.array([0.5, -0.2, 0.3]), np.array([0.2, 0.3, 0.2]), np.array([10.0, 20.0, 30.0])),
           Sphere("s1", p + np.array([-0.4, 0.3, 0.4]), 0.1),
           Cylinder("c1", p + np.array([-0.3, -0.5, 0.2]), p + np.array([0.2, -0.5, 0.6]), 0.04),
           MeshObstacle("mesh1", "ball.stl", np.asarray(m.vertices), np.asarray(m.faces))]
    return tr.with_obstacles(obs), int(tr.node_ids[5])


def _stances(truss, node, robot):
    p = truss.xyz[truss.index(node)]
    nbr = [int(b if a == node else a) for a, b in truss.struts.tolist() if node in (a, b)]
    T_out, T_in = pose(p, [0.3, -0.4, 1.0]), pose(p, truss.xyz[truss.index(nbr[0])] - p)
    return [Stance("A", node, T_out), Stance("B", node, T_out), Stance("A", node, T_in),
            Stance("A", node, T_out, allowed={"B": set(nbr[:2])}),
            Stance("B", node, T_out, allowed={"A": {nbr[0]}, "B": {nbr[-1]}})]


def _near_contact(ref, robot, rng, n):
    """Configurations within ~1e-6 rad of where the reference verdict flips, plus uniform ones."""
    Q = rng.uniform(robot.lower, robot.upper, (4 * n, robot.nq))
    ok = np.array([ref.is_valid(q) for q in Q])
    good, bad = Q[ok], Q[~ok]
    out = [Q[:n]]
    for i in range(min(n, len(good), len(bad))):
        a, b = good[i], bad[i]
        for _ in range(22):
            m = (a + b) / 2
            a, b = (m, b) if ref.is_valid(m) else (a, m)
        out.append(np.stack([a, b, a + rng.normal(0, 1e-7, robot.nq)]))
    return np.concatenate(out)


@pytest.mark.parametrize("where", ["paper", "obstacles"])
def test_fast_checker_equals_reference(where, paper, obstacle_truss, robot):
    truss, node = (paper, 9) if where == "paper" else obstacle_truss
    new, old = Scene(truss, robot), ReferenceScene(truss, robot)
    rng = np.random.default_rng(11)
    flips = 0
    for stance in _stances(truss, node, robot):
        a, b = new.checker(stance), old.checker(stance)
        Q = _near_contact(b, robot, rng, 40)
        got = np.array([a.is_valid(q) for q in Q])
        want = np.array([b.is_valid(q) for q in Q])
        assert np.array_equal(got, want), np.flatnonzero(got != want)
        assert np.array_equal(a.are_valid(Q), want)
        flips += int(want.sum()) * int((~want).sum()) > 0
        for q in Q[~want][:25]:
            assert sorted(map(str, a.report(q))) == sorted(map(str, b.report(q)))
        for q in Q[want][:10]:
            assert a.report(q) == []
        # segments: same verdicts and the same number of configurations visited
        h = min(30, len(Q) // 2)
        for q1, q2 in zip(Q[:h], Q[-h:], strict=True):
            q2 = q1 + 0.2 * (q2 - q1)
            c0, d0 = a.checks, b.checks
            assert a.is_motion_valid(q1, q2) == b.is_motion_valid(q1, q2)
            assert a.checks - c0 == b.checks - d0
    assert flips >= 4  # both verdicts occur in most stances


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), gripper=st.sampled_from("AB"), margin=st.sampled_from([0.0, 0.005, 0.02]))
def test_property_random_states_agree(seed, gripper, margin, paper, robot):
    rng = np.random.default_rng(seed)
    node = int(rng.choice(paper.node_ids))
    p = paper.xyz[paper.index(node)]
    st_ = Stance(gripper, node, pose(p, rng.normal(size=3)), allowed={"A": {node}, "B": {node}})
    new, old = _scenes(paper, robot, margin)
    a, b = new.checker(st_), old.checker(st_)
    Q = rng.uniform(robot.lower, robot.upper, (25, robot.nq)) * rng.uniform(0.2, 1.0)
    assert [a.is_valid(q) for q in Q] == [b.is_valid(q) for q in Q]


_SCENES: dict = {}


def _scenes(truss, robot, margin):
    if margin not in _SCENES:
        _SCENES[margin] = (Scene(truss, robot, margin), ReferenceScene(truss, robot, margin))
    return _SCENES[margin]


def test_batched_fk_equals_pinocchio(robot):
    rng = np.random.default_rng(2)
    Q = rng.uniform(robot.lower, robot.upper, (50, robot.nq))
    B = pose([0.3, -1.0, 2.0], rng.normal(size=3))
    for stance in "AB":
        got = robot.link_placements_batch(Q, stance, B)
        want = np.stack([robot.link_placements(q, stance, B) for q in Q])
        assert np.abs(got - want).max() < 1e-12
    assert robot.link_placements_batch(Q[0], "A").shape == (1, len(robot.collision_shapes()), 4, 4)


def test_candidates_do_not_grow_with_the_truss(robot):
    """The per-stance static set is the robot's neighbourhood: the same on a small and a large truss."""
    small, large = triangular_prism(8, 8, 3), triangular_prism(16, 16, 3)
    counts = []
    for tr in (small, large):
        node = int(tr.node_ids[0])
        ch = Scene(tr, robot).checker(Stance("A", node, pose(tr.xyz[tr.index(node)], [0, 0, 1])))
        counts.append((len(ch.candidates), len(ch.scene.table)))
    assert counts[0][0] == counts[1][0] and counts[1][0] < counts[1][1] / 10


def test_reversed_chain_places_every_body_as_the_robot_does(robot):
    """The dock-B-rooted Pinocchio chain puts each shape where ``link_placements`` does (stance B)."""
    import pinocchio as pin

    from trussmp.collision.kinematic import chain_from, robot_bodies

    scene = Scene(triangular_prism(2, 2, 2), robot)
    bodies = robot_bodies(robot, scene.shapes, scene.placement.apply_offset)
    assert bodies is not None
    rng = np.random.default_rng(5)
    B = pose([0.2, -0.7, 1.1], rng.normal(size=3))
    for gripper in "AB":
        chain = chain_from(robot.model, gripper)
        assert chain is not None
        root = np.linalg.inv(chain.root_placement(B))  # the model's root frame in the world
        for q in rng.uniform(robot.lower, robot.upper, (20, robot.nq)):
            pin.forwardKinematics(chain.model, chain.data, q if chain.perm is None else q[chain.perm])
            want = scene.placement.poses(q, Stance(gripper, 1, B))
            for b in bodies:
                joint, pre = chain.frame_of[b.joint]
                got = root @ chain.data.oMi[joint].homogeneous @ pre @ b.placement
                assert np.abs(got - want[b.shape]).max() < 1e-12


def test_one_call_pass_serves_the_paper_truss(paper, robot):
    """Past its first checks a stance on the paper truss is judged by the one-call pass, with the same verdicts."""
    from trussmp.collision.checker import KINEMATIC_AFTER

    p = paper.xyz[paper.index(16)]
    stance = Stance("B", 16, pose(p, [0.2, 0.1, 1.0]), allowed={"A": {9, 18}})
    a = Scene(paper, robot).checker(stance)
    slow = Scene(paper, robot)
    slow.fast_pass = False
    b = slow.checker(stance)
    rng = np.random.default_rng(8)
    Q = rng.uniform(robot.lower, robot.upper, (KINEMATIC_AFTER + 200, robot.nq))
    assert [a.is_valid(q) for q in Q] == [b.is_valid(q) for q in Q]
    assert a._fast is not None and b._fast is None
    for q1, q2 in zip(Q[:40], Q[40:80], strict=True):
        q2 = q1 + 0.1 * (q2 - q1)
        assert a.is_motion_valid(q1, q2) == b.is_motion_valid(q1, q2)


def test_built_passes_are_bounded_and_rebuilt_with_the_same_verdicts(paper, robot):
    """A scene keeps at most ``keep`` one-call passes (memory); a dropped stance is rebuilt when checked again."""
    from trussmp.collision.checker import KINEMATIC_AFTER, PassPool

    fast, slow = Scene(paper, robot), Scene(paper, robot)
    fast.passes = PassPool(keep=2)
    slow.fast_pass = False
    rng = np.random.default_rng(3)
    stances = [Stance("A", n, pose(paper.xyz[paper.index(n)], [0.2, 0.1, 1.0])) for n in (9, 16, 18)]
    checkers = [fast.checker(s) for s in stances]
    refs = [slow.checker(s) for s in stances]
    Q = rng.uniform(robot.lower, robot.upper, (KINEMATIC_AFTER + 20, robot.nq))
    for a, b in zip(checkers, refs, strict=True):
        assert [a.is_valid(q) for q in Q] == [b.is_valid(q) for q in Q]
    assert len(fast.passes) == 2
    assert checkers[0]._fast is None and checkers[1]._fast is not None and checkers[2]._fast is not None
    assert [checkers[0].is_valid(q) for q in Q] == [refs[0].is_valid(q) for q in Q]
    assert checkers[0]._fast is not None and checkers[1]._fast is None and len(fast.passes) == 2
