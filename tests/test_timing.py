"""Timing laws: TOPP-RA over blended, re-validated paths; the quintic and the seed's STEP law."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from trussmp.errors import OptionError
from trussmp.motion import RefineOptions, check_trajectory, plan_motion
from trussmp.motion.smoothing import smooth_polyline
from trussmp.motion.timing import (
    segment_duration,
    step,
    step_law,
    time_parameterise,
    time_swing,
    topp_piece,
    trapezoid,
)

V2 = np.array([0.5, 0.5])
A2 = np.array([1.0, 1.0])
L_CORNER = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])


@pytest.fixture(scope="module")
def plans(paper, robot):
    return {law: plan_motion(paper, 9, 21, robot, rng=1, options=RefineOptions(timing=law))
            for law in ("topp", "quintic")}


def _speeds_and_accels(t: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    dt = np.diff(t)
    v = np.diff(q, axis=0) / dt[:, None]
    a = 2 * np.diff(v, axis=0) / (dt[1:] + dt[:-1])[:, None]
    return v, a


def test_paper_plan_topp_verified_and_shorter(plans, paper, robot):
    fast, slow = plans["topp"], plans["quintic"]
    assert fast.found and slow.found
    ft, st = fast.trajectory, slow.trajectory
    assert fast.route.nodes == slow.route.nodes == [9, 16, 18, 19, 21]
    # the same swings and grips, timed differently
    assert [s["waypoints"] for s in ft.swings] == [s["waypoints"] for s in st.swings]
    np.testing.assert_array_equal(ft.q[-1], st.q[-1])
    check = check_trajectory(ft, paper, robot)  # every sample and the segments between them
    assert check.ok, check.summary()
    assert check.max_joint_step_deg <= 0.9 + 1e-9
    assert ft.duration <= 0.75 * st.duration, (ft.duration, st.duration)
    assert ft.meta["timing"] == "topp" and all(s["timing"]["law"] == "topp" for s in ft.swings)


def test_paper_plan_topp_within_speed_and_acceleration_limits(plans, robot):
    tr = plans["topp"].trajectory
    v, a = _speeds_and_accels(tr.t, tr.q)
    assert (np.abs(v) / robot.max_velocity).max() <= 1.0
    assert (np.abs(a) / robot.max_acceleration).max() <= 1.0
    # and it is near the limits somewhere: the parameterisation is not just slow
    assert (np.abs(v) / robot.max_velocity).max() > 0.95


def test_rests_at_release_retreat_approach_and_grip(plans):
    """The swing's straight retreat and approach are kept: the robot stops at their corners."""
    tr = plans["topp"].trajectory
    v, _ = _speeds_and_accels(tr.t, tr.q)
    speed = np.abs(v).max(axis=1)
    for sw in tr.swings:
        i0, i1 = tr.sample_at(sw["t_start"] + 1e-9), tr.sample_at(sw["t_end"] - 1e-9)
        inner = speed[i0 + 1: i1 - 1]
        # the motion of a swing (k >= 2: retreat, swing, approach) has pieces-many bumps
        stops = int(np.sum((inner[1:-1] < inner[:-2]) & (inner[1:-1] <= inner[2:]) & (inner[1:-1] < 0.02)))
        assert stops == sw["timing"]["pieces"] - 1, (sw["index"], stops, sw["timing"])


def test_topp_straight_segment_is_the_trapezoid():
    """A straight rest-to-rest move: TOPP-RA and the closed-form trapezoid agree, and both are L/v + v/a."""
    v, a = 0.99 * V2, 0.99 * A2
    line = np.array([[0.0, 0.0], [1.2, 0.3]])
    t, q = trapezoid(line[0], line[1], V2, A2)
    assert t[-1] == pytest.approx(1.2 / v[0] + v[0] / a[0], rel=1e-12)
    np.testing.assert_array_equal(q[-1], line[1])
    piece = smooth_polyline(line, lambda q: True).pieces[0]
    tt, qq = topp_piece(piece, V2, A2)
    assert tt[-1] == pytest.approx(t[-1], rel=2e-3)
    np.testing.assert_allclose(np.interp(t, tt, qq[:, 0]), q[:, 0], atol=5e-3)
    # a short move never reaches the speed limit: the triangle 2 sqrt(L / a)
    t, _ = trapezoid(np.zeros(2), np.array([0.1, 0.0]), V2, A2)
    assert t[-1] == pytest.approx(2 * math.sqrt(0.1 / a[0]), rel=1e-12)
    vel, acc = _speeds_and_accels(*trapezoid(line[0], line[1], V2, A2))
    assert (np.abs(vel) / V2).max() <= 0.99 + 1e-9 and (np.abs(acc) / A2).max() <= 0.99 + 1e-9


def test_step_law_matches_its_formula():
    h0, h1 = np.array([0.2, -1.0]), np.array([1.0, 0.6])
    for d in (0.0, 0.25, 0.5, 0.75, 1.0):
        assert step(2.0 + 4.0 * d, 2.0, h0, 6.0, h1) == pytest.approx(h0 + (h1 - h0) * d * d * (3 - 2 * d))
    assert step_law(np.array([0.0, 0.25, 0.5, 0.75, 1.0])) == pytest.approx([0, 0.15625, 0.5, 0.84375, 1])
    # the timed segment follows it, with T from peak speed 1.5 x mean and peak acceleration 6 |dq| / T^2
    dq = h1 - h0
    T = segment_duration(dq, V2, A2, "step")
    assert T == pytest.approx(max(np.max(1.5 * np.abs(dq) / V2), np.max(np.sqrt(6 * np.abs(dq) / A2))))
    t, q = time_parameterise(np.stack([h0, h1]), V2, A2, t0=2.0, law="step")
    d = (t - 2.0) / T
    np.testing.assert_allclose(q, h0 + np.outer(d * d * (3 - 2 * d), dq), atol=1e-12)
    vel, acc = _speeds_and_accels(t, q)
    assert (np.abs(vel) / V2).max() <= 1.0 and (np.abs(vel) / V2).max() > 0.98
    assert (np.abs(acc) / A2).max() <= 1.0 + 1e-9


def test_deterministic(plans, paper, robot):
    again = plan_motion(paper, 9, 21, robot, rng=1, options=RefineOptions(timing="topp")).trajectory
    np.testing.assert_array_equal(again.t, plans["topp"].trajectory.t)
    np.testing.assert_array_equal(again.q, plans["topp"].trajectory.q)
    a = time_swing(L_CORNER, V2, A2, law="topp", valid=lambda q: True)
    b = time_swing(L_CORNER, V2, A2, law="topp", valid=lambda q: True)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])


def _forbid_disc(centre, radius):
    c = np.asarray(centre, float)
    return lambda q: float(np.linalg.norm(np.asarray(q)[:2] - c)) > radius


def _dense_valid(q: np.ndarray, valid, res: float = 0.002) -> bool:
    for a, b in zip(q[:-1], q[1:]):
        n = max(1, math.ceil(np.abs(b - a).max() / res))
        if not all(valid(a + (k / n) * (b - a)) for k in range(n + 1)):
            return False
    return True


def test_blend_that_collides_shrinks():
    """A disc 0.2 from the corner's polyline catches the full blend (0.106 from its apex) only."""
    valid = _forbid_disc([0.8, 0.2], 0.15)
    assert _dense_valid(L_CORNER, valid)
    free = smooth_polyline(L_CORNER, lambda q: True)
    assert free.shrunk == 0 and len(free.pieces) == 1
    assert not _dense_valid(free.pieces[0].dense(0.01), valid)  # the full blend would collide
    res = smooth_polyline(L_CORNER, valid)
    assert res.shrunk == 1 and res.rests == [] and len(res.pieces) == 1
    _t, q, info = time_swing(L_CORNER, V2, A2, law="topp", valid=valid)
    assert info.shrunk == 1 and info.pieces == 1
    assert _dense_valid(q, valid)


def test_blend_that_always_collides_rests_at_the_corner():
    def valid(q):  # the inside of the corner is forbidden up to 1 mrad from the polyline: every blend cuts it
        return not (q[1] > 1e-3 and q[0] < 1 - 1e-3)

    assert _dense_valid(L_CORNER, valid)
    t, q, info = time_swing(L_CORNER, V2, A2, law="topp", valid=valid)
    assert info.rests == [1] and info.pieces == 2
    assert _dense_valid(q, valid)
    k = int(np.flatnonzero(np.all(q == L_CORNER[1], axis=1))[0])  # the corner is a sample, at rest
    vel, _ = _speeds_and_accels(t, q)
    assert np.abs(vel[k - 1]).max() < 0.05 and np.abs(vel[k]).max() < 0.05
    t_free, _, _ = time_swing(L_CORNER, V2, A2, law="topp", valid=lambda q: True)
    assert t_free[-1] < t[-1]


@settings(max_examples=60, deadline=None)
@given(st.lists(st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3), min_size=2, max_size=6),
       st.sampled_from(["topp", "quintic", "step"]), st.sampled_from([(), (1,)]))
def test_any_polyline_within_limits_and_ends_exact(points, law, rests):
    path = np.array(points)
    v, a = np.array([0.5, 0.3, 0.8]), np.array([1.0, 0.6, 2.0])
    t, q, _ = time_swing(path, v, a, law=law, valid=lambda q: True, rest_at=rests)
    np.testing.assert_array_equal(q[0], path[0])
    assert np.abs(q[-1] - path[-1]).max() <= 1e-12 * (1 + np.abs(path).max())
    assert np.all(np.diff(t) > 0)
    assert np.abs(np.diff(q, axis=0)).max(initial=0) <= math.radians(0.9) + 1e-12
    if len(t) > 2:
        vel, acc = _speeds_and_accels(t, q)
        assert (np.abs(vel) / v).max() <= 1.0 + 1e-9
        assert (np.abs(acc) / a).max() <= 1.0 + 1e-6


def test_unknown_law_is_an_option_error():
    with pytest.raises(OptionError, match="timing"):
        RefineOptions(timing="fast")
    with pytest.raises(OptionError, match="validity"):
        time_swing(L_CORNER, V2, A2, law="topp")


def test_cli_timing_option(tmp_path, capsys):
    import json

    from trussmp.cli import main

    out = tmp_path / "p"
    code = main(["plan", "--truss", "paper", "--start", "9", "--goal", "21", "--timing", "step", "--no-verify",
                 "--json", "--out", str(out)])
    d = json.loads(capsys.readouterr().out)
    assert code == 0 and d["status"] == "FOUND"
    saved = json.loads((out / "trajectory.json").read_text())
    assert saved["timing"] == "step" and all(s["timing"]["law"] == "step" for s in saved["swings"])
    # the STEP law rests at every waypoint, like the quintic, but its peaks are lower: between topp and quintic
    assert 30.0 < d["duration_s"] < 45.0
    code = main(["plan", "--truss", "paper", "--start", "9", "--goal", "21", "--timing", "fast"])
    assert code == 2 and "--timing" in capsys.readouterr().err


def test_blend_whose_sampled_segments_fail_is_timed_on_the_polyline():
    """A segment test that rejects the blended corner's samples: that piece is timed rest-to-rest along the
    polyline itself (every sample on one of its two legs), counted apart from TOPP-RA failures."""
    corner = L_CORNER[1]

    def on_polyline(q):
        return any(abs((b - a)[0] * (q - a)[1] - (b - a)[1] * (q - a)[0]) < 1e-9
                   for a, b in zip(L_CORNER[:-1], L_CORNER[1:]))

    def segment(q1, q2):  # off the polyline near the corner: the blend cuts it
        return on_polyline(q1) and on_polyline(q2)

    _t, q, info = time_swing(L_CORNER, V2, A2, law="topp", valid=lambda q: True, segment=segment)
    assert info.segment_fallbacks >= 1 and info.topp_failures == 0
    assert all(on_polyline(p) for p in q) and any(np.allclose(p, corner) for p in q)
    _t, q_free, free = time_swing(L_CORNER, V2, A2, law="topp", valid=lambda q: True, segment=lambda a, b: True)
    assert free.segment_fallbacks == 0 and not all(on_polyline(p) for p in q_free)  # the blend is kept
