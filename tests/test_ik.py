import math

import numpy as np
import pytest

from trussmp.geometry import rot_z_to
from trussmp.robot import grip_residual, reach_ok, solve_grip_ik, solve_grip_ik_detailed

UP = np.array([0.0, 0.0, 1.0])
TOL_ANG = math.radians(0.05)


def check(robot, sols, stance, base, p, a):
    for q in sols:
        assert robot.within_limits(q)
        pe, ae = grip_residual(robot, q, stance, base, p, a)
        assert pe <= 1e-4 and ae <= TOL_ANG, (pe, ae)


@pytest.mark.parametrize("stance", ["A", "B"])
def test_random_reachable_targets(robot, stance):
    rng = np.random.default_rng(11)
    ok = 0
    for _ in range(100):
        qt = robot.random_q(rng)
        T = robot.dock_pose(qt, stance)
        sols = solve_grip_ik(robot, stance, None, T[:3, 3], T[:3, 2], rng=rng)
        check(robot, sols, stance, None, T[:3, 3], T[:3, 2])
        ok += bool(sols)
    assert ok >= 95


def test_detailed_and_distinct(robot):
    p = np.array([0.99144, 0.0, 0.0])
    sols = solve_grip_ik_detailed(robot, "A", None, p, UP, rng=0)
    assert len(sols) >= 2
    for s in sols:
        assert s.pos_err <= 1e-4 and s.ang_err <= TOL_ANG and len(s.branch) == 3
    qs = [s.q for s in sols]
    for i in range(len(qs)):
        for j in range(i + 1, len(qs)):
            d = (qs[i] - qs[j] + np.pi) % (2 * np.pi) - np.pi
            assert np.abs(d).max() > 0.05


def test_q0_first_and_spin_kept(robot):
    qt = np.array([0.4, 0.5, 1.2, 0.6, 0.7])
    T = robot.dock_pose(qt, "A")
    sols = solve_grip_ik(robot, "A", None, T[:3, 3], T[:3, 2], q0=qt + 0.05, rng=1)
    assert sols
    # j5 spins gripper B about its approach: it keeps q0's value
    assert math.isclose(sols[0][4], qt[4] + 0.05)
    np.testing.assert_allclose(sols[0][:4], qt[:4], atol=1e-6)


def test_far_target_fails(robot):
    assert not reach_ok(robot, "A", None, np.array([3.0, 0, 0]), UP)
    assert solve_grip_ik(robot, "A", None, np.array([3.0, 0, 0]), UP, rng=0) == []
    assert solve_grip_ik(robot, "B", None, np.array([0, 3.0, 0.5]), UP, rng=0) == []


def test_unreachable_axis_fails(robot):
    # both docking points in the x-z plane, approach tilted out of it: not coplanar
    a = np.array([0.0, math.sin(0.5), math.cos(0.5)])
    assert solve_grip_ik(robot, "A", None, np.array([1.0, 0, 0]), a, rng=0) == []


# truss steps of the shipped truss (paper, Table 1): horizontal offset and height difference
STEPS = {
    "0.705 flat": (0.705, 0.0, 0.0),
    "0.991": (0.99144, 0.0, 0.0),
    "0.995": (0.0, 0.99521, 0.0),
    "1.2166 flat": (1.2166, 0.0, 0.0),
    "1.405": (0.99144, 0.99521, 0.0),
    "0.705 up 0.5": (0.0, 0.4976, 0.49961),
    "0.705 down 0.5": (0.0, 0.4976, -0.49961),
    "1.2166 up 0.5": (0.99144, 0.4976, 0.49961),
}


@pytest.mark.parametrize("name", list(STEPS))
@pytest.mark.parametrize("stance", ["A", "B"])
def test_reach_upright(robot, name, stance):
    p = np.array(STEPS[name])
    sols = solve_grip_ik(robot, stance, None, p, UP, rng=2)
    assert sols, name
    check(robot, sols, stance, None, p, UP)


def _frame(z):
    T = np.eye(4)
    T[:3, :3] = rot_z_to(z)
    return T


@pytest.mark.parametrize(
    "name, tilt_deg, reachable",
    [
        ("0.705 up 0.5", 15, True),
        ("0.705 up 0.5", 30, True),
        ("0.705 up 0.5", -15, True),
        ("0.705 up 0.5", -45, False),  # j2/j4 (rot180, +-90 deg) run out
        ("1.405", 45, True),
        ("1.405", -30, False),
    ],
)
@pytest.mark.parametrize("stance", ["A", "B"])
def test_reach_tilted_in_plane(robot, name, tilt_deg, reachable, stance):
    """Both approaches tilted by the same angle in the step's vertical plane (+ = towards the other node)."""
    p = np.array(STEPS[name])
    h = np.array([p[0], p[1], 0.0]) / np.hypot(p[0], p[1])
    t = math.radians(tilt_deg)
    a_a, a_b = math.cos(t) * UP + math.sin(t) * h, math.cos(t) * UP - math.sin(t) * h
    if stance == "A":
        base, target, a = _frame(a_a), p, a_b
    else:
        base, target, a = _frame(a_b), np.zeros(3), a_a
        base[:3, 3] = p
    sols = solve_grip_ik(robot, stance, base, target, a, rng=3)
    assert bool(sols) == reachable
    check(robot, sols, stance, base, target, a)


def test_a_hopeless_query_seeded_with_q0_stops_early(robot, monkeypatch):
    """Along an approach that cannot be docked, the query stops after a few seeds, not all restarts."""
    from trussmp.robot import ik as ik_mod

    calls: list[int] = []
    real = ik_mod._dls

    def counted(*a, **k):
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(ik_mod, "_dls", counted)
    q0 = np.zeros(robot.nq)
    # 1 m away along x, docked from the far side: within the chain's length, but it cannot bend so
    assert ik_mod.reach_ok(robot, "A", None, np.array([1.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]))
    sols = ik_mod.solve_grip_ik_detailed(robot, "A", None, np.array([1.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]),
                                         q0=q0, rng=np.random.default_rng(0), restarts=12)
    assert sols == [] and len(calls) == ik_mod.HOPELESS_SEEDS
    calls.clear()
    T = robot.dock_pose(np.array([0.3, 0.2, 0.9, -0.4, 0.1]), "A")  # reachable: found from the first seeds
    assert ik_mod.solve_grip_ik_detailed(robot, "A", None, T[:3, 3], T[:3, 2], q0=q0, rng=np.random.default_rng(0))
