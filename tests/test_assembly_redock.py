"""Rack slots (members of one depot side by side), the pick order that lets robots re-dock, and the
re-docking walk out and back that lands with the approach asked for."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import trussmp as tm
from trussmp.assembly.member import Member
from trussmp.assembly.rack import RACK_SLOT_AXIS, _depot_pose, rack_poses, rack_spacing, slot_clear, slot_offset
from trussmp.assembly.schedule import MemberLife, schedule
from trussmp.assembly.tasks import parse_tasks

PAPER = tm.load_truss("paper")


def test_rack_slots_lie_side_by_side_centre_out():
    assert [slot_offset(k) for k in range(5)] == [0, 1, -1, 2, -2]
    sp = rack_spacing(0.015, 0.045, 0.005)
    assert sp == pytest.approx(0.13)
    m = Member("m", 0.99144, radius=0.015, seat_radius=0.04)
    lives = {f"m{k}": MemberLife(m, 4, "r1") for k in range(3)} | {"x": MemberLife(m, 6, "r1")}
    P = rack_poses(lives, PAPER, (0.0, 0.0, 0.3), sp)
    base = _depot_pose(PAPER, 4, (0.0, 0.0, 0.3))
    ax = np.asarray(RACK_SLOT_AXIS)
    assert abs(ax @ base[:3, 0]) < 1e-12  # across the racked member's axis
    for k, j in ((0, 0), (1, 1), (2, -1)):
        assert np.allclose(P[f"m{k}"][:3, :3], base[:3, :3])
        assert np.allclose(P[f"m{k}"][:3, 3], base[:3, 3] + j * sp * ax)
    assert np.allclose(P["x"], _depot_pose(PAPER, 6, (0.0, 0.0, 0.3)))  # another depot: its own slot 0
    # two neighbouring tubes leave a gripper's jaws room between them
    assert np.linalg.norm(P["m1"][:3, 3] - P["m0"][:3, 3]) - 2 * 0.015 >= 2 * (0.045 + 0.005) - 1e-12


def test_rack_places_that_would_cross_a_strut_are_skipped():
    """At the paper truss's node 6 the places +-2 spacings out lie 28 mm from the axes of struts 6-17 and 6-18
    (less than a member's and a strut's radii together): six racked members take places 0, +1, -1 and then
    the next clear ones, and every racked tube is clear of every strut and ball head by an FCL test of its
    own (not the layout's distance code)."""
    import fcl

    sp = rack_spacing(PAPER.strut_radius, 0.045, 0.005)
    m = Member("m", 0.99144, radius=PAPER.strut_radius, seat_radius=PAPER.node_radius)
    lives = {f"m{k}": MemberLife(m, 6, "r1") for k in range(6)}
    P = rack_poses(lives, PAPER, (0.0, 0.0, 0.3), sp)
    blocked = [_depot_pose(PAPER, 6, (0.0, 0.0, 0.3), k, sp) for k in (3, 4)]  # places +2, -2
    assert not any(slot_clear(PAPER, B, m.body_half_length(), sp) for B in blocked)
    for k in range(3):
        assert np.allclose(P[f"m{k}"], _depot_pose(PAPER, 6, (0.0, 0.0, 0.3), k, sp))
    centres = [P[f"m{k}"][:3, 3] for k in range(6)]
    assert len({tuple(np.round(c, 9)) for c in centres}) == 6
    assert all(not np.allclose(c, B[:3, 3]) for c in centres for B in blocked)

    def tube(T, half, r):
        R = np.column_stack([T[:3, 1], T[:3, 2], T[:3, 0]])  # fcl cylinders run along their z
        return fcl.CollisionObject(fcl.Cylinder(r, 2 * half), fcl.Transform(R, T[:3, 3]))

    def strut(a, b, r):
        d = b - a
        z = d / np.linalg.norm(d)
        x = np.cross(z, [1.0, 0, 0] if abs(z[0]) < 0.9 else [0, 1.0, 0])
        x /= np.linalg.norm(x)
        return fcl.CollisionObject(fcl.Cylinder(r, float(np.linalg.norm(d))),
                                   fcl.Transform(np.column_stack([x, np.cross(z, x), z]), 0.5 * (a + b)))

    xyz = {int(n): PAPER.xyz[i] for i, n in enumerate(PAPER.node_ids.tolist())}
    scene = [strut(xyz[u], xyz[v], PAPER.strut_radius) for u, v in PAPER.struts.tolist()]
    scene += [fcl.CollisionObject(fcl.Sphere(PAPER.node_radius), fcl.Transform(p)) for p in xyz.values()]
    for k in range(6):
        o = tube(P[f"m{k}"], m.body_half_length(), m.radius)
        for s in scene:
            res = fcl.DistanceResult()
            assert fcl.distance(o, s, fcl.DistanceRequest(), res) > 0.0, f"m{k} touches the truss"
    # a blocked place's tube does meet strut 6-17 or 6-18: the test above can fail
    o = tube(blocked[0], m.body_half_length(), m.radius)
    assert min(fcl.distance(o, s, fcl.DistanceRequest(), fcl.DistanceResult()) for s in scene) <= 0.0


def test_a_rack_of_a_whole_build_stacks_rows_within_reach_of_the_depot():
    """The paper truss's 55 struts racked at node 6 with every one of them planned: a row of 17 places
    has too few clear of them, so further rows stack along z; every member gets a place of its own, clear
    of the truss and the planned struts, within 1.3 m of the depot's ball head; the first row's places
    are the single row's (small builds rack as before)."""
    from trussmp.assembly.rack import RACK_LAYER_AXIS, ROW_PLACES, rack_layout

    sp = rack_spacing(PAPER.strut_radius, 0.045, 0.005)
    m = Member("m", 0.99144, radius=PAPER.strut_radius, seat_radius=PAPER.node_radius)
    planned = tuple((int(u), int(v)) for u, v in PAPER.struts.tolist())
    got = rack_layout(PAPER, 6, (0.0, 0.0, 0.3), sp, [m] * 55, planned)
    centres = np.array([P[:3, 3] for _k, P in got])
    assert len({tuple(np.round(c, 9)) for c in centres}) == 55
    assert all(slot_clear(PAPER, P, m.body_half_length(), sp, planned) for _k, P in got)
    assert float(np.linalg.norm(centres - PAPER.xyz[PAPER.index(6)], axis=1).max()) <= 1.3
    assert max(k for k, _P in got) >= ROW_PLACES  # more than one row was needed
    base = _depot_pose(PAPER, 6, (0.0, 0.0, 0.3))
    for k in range(ROW_PLACES):
        assert np.allclose(_depot_pose(PAPER, 6, (0.0, 0.0, 0.3), k, sp)[:3, 3],
                           base[:3, 3] + slot_offset(k) * sp * np.asarray(RACK_SLOT_AXIS))
    for k in (ROW_PLACES, 2 * ROW_PLACES + 1):  # rows +1 and -1, places 0 and +1
        i, j = slot_offset(k // ROW_PLACES), slot_offset(k % ROW_PLACES)
        assert np.allclose(_depot_pose(PAPER, 6, (0.0, 0.0, 0.3), k, sp)[:3, 3],
                           base[:3, 3] + sp * (j * np.asarray(RACK_SLOT_AXIS) + i * np.asarray(RACK_LAYER_AXIS)))


def test_segment_distances_agree_with_dense_sampling():
    """General, parallel and point-like segments: the closed form against 2001 x 2001 samples."""
    from trussmp.assembly.rack import _segment_distances

    rng = np.random.default_rng(7)
    for case in range(200):
        p, q = rng.normal(size=3), rng.normal(size=3)
        A, B = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
        B[1] = A[1] + (q - p) * rng.uniform(-2, 2)  # parallel to p-q
        B[2] = A[2]  # a point
        if case % 10 == 0:
            q = p.copy()  # the first segment a point too
        d = _segment_distances(p, q, A, B)
        s = np.linspace(0.0, 1.0, 2001)[:, None]
        P = p + s * (q - p)
        for i in range(3):
            Q = A[i] + s * (B[i] - A[i])
            ref = float(np.min(np.linalg.norm(P[:, None] - Q[None], axis=2)))
            assert ref - 1e-3 <= d[i] <= ref + 1e-9, (case, i, d[i], ref)


def test_a_rack_place_a_planned_strut_will_cross_is_skipped():
    """Without strut 6-17 the place +2 of the rack at node 6 is clear of the truss, but 6-17 is to be installed
    through it: a life installing 6-17 keeps its rack's members out of that place."""
    from trussmp.truss import Truss

    keep = [e for e in PAPER.struts.tolist() if sorted(e) != [6, 17]]
    start = Truss(PAPER.node_ids, PAPER.xyz, np.array(keep), node_radius=PAPER.node_radius,
                  strut_radius=PAPER.strut_radius)
    sp = rack_spacing(PAPER.strut_radius, 0.045, 0.005)
    m = Member("m", 0.99144, radius=PAPER.strut_radius, seat_radius=PAPER.node_radius)
    plus2 = _depot_pose(start, 6, (0.0, 0.0, 0.3), 3, sp)
    assert slot_clear(start, plus2, m.body_half_length(), sp)
    assert not slot_clear(start, plus2, m.body_half_length(), sp, ((6, 17),))
    lives = {f"m{k}": MemberLife(m, 6, "r1") for k in range(4)}
    assert np.allclose(rack_poses(lives, start, (0.0, 0.0, 0.3), sp)["m3"], plus2)
    lives["m0"].ends = (17, 6)
    assert not np.allclose(rack_poses(lives, start, (0.0, 0.0, 0.3), sp)["m3"], plus2)


def _lists(raw: dict[str, list[dict]]) -> dict[str, tuple]:
    return {r: parse_tasks(ts, f"robots.{r}") for r, ts in raw.items()}


TWO = {"r1": [{"pick": 0.99144, "depot": 4}, {"handover": "r2"}, {"pick": 0.99144, "depot": 4}, {"handover": "r2"}],
       "r2": [{"handover": "r1"}, {"install": [13, 20], "after": ["r1", 0]}, {"release": True}, {"handover": "r1"},
              {"install": [14, 19]}, {"release": True}]}


def _steps(raw):
    spec = tm.load_robot("default").spec
    steps, _ = schedule(_lists(raw), ["r1", "r2"], PAPER, {"r1": spec, "r2": spec}, {"r1": "B", "r2": "B"},
                        {"r1": 7, "r2": 12})
    return [(s.kind, s.member) for s in steps]


def test_a_pick_waits_until_the_robots_of_its_life_are_idle_unless_nothing_could_run():
    got = _steps(TWO)
    assert got == [("pick", "m1"), ("handover", "m1"), ("install", "m1"), ("release", "m1"), ("pick", "m2"),
                   ("handover", "m2"), ("install", "m2"), ("release", "m2")]
    # the first install waits for the second pick: the wait for idle robots is given up, no dead lock
    raw = {k: [dict(t) for t in v] for k, v in TWO.items()}
    raw["r2"][1]["after"] = ["r1", 2]
    got = _steps(raw)
    assert got.index(("pick", "m2")) < got.index(("install", "m1"))


def test_a_walk_out_and_back_lands_with_the_approach_asked_for():
    from trussmp.assembly.moves import LAND_TOL_DEG, plan_walk_from
    from trussmp.assembly.sites import Actor
    from trussmp.assembly.taskplan import _start_pose
    from trussmp.motion.grips import landing_candidates

    robot = tm.load_robot("default")
    a = Actor("r", robot, "A", 8)
    base, q = _start_pose(PAPER, a, PAPER)
    a.base = base
    a_s = base[:3, 2]
    via = 21
    wanted = [c for c in landing_candidates(PAPER, a_s, via, 8) if np.degrees(np.arccos(np.clip(c @ a_s, -1, 1))) > 20]
    assert wanted
    arr = None
    for c in wanted[:4]:
        arr = plan_walk_from(PAPER, a, q, [via, 8], [], set(), (0.0, 1.545), 0.005, 10000, 1, land=c)
        if not isinstance(arr, str):
            break
    assert not isinstance(arr, str), arr
    assert arr.node == 8 and arr.stance == "A" and arr.leaving == via
    assert float(arr.base[:3, 2] @ c) >= np.cos(np.radians(LAND_TOL_DEG))
    assert np.degrees(np.arccos(np.clip(arr.base[:3, 2] @ a_s, -1, 1))) > 20  # its base did change
    assert list(arr.traj.route) == [8, via, 8]
    # an approach out of the plane of the present one and the step: no landing takes it
    off = np.cross(a_s, PAPER.xyz[PAPER.index(via)] - PAPER.xyz[PAPER.index(8)])
    off /= np.linalg.norm(off)
    bad = plan_walk_from(PAPER, a, q, [via, 8], [], set(), (0.0, 1.545), 0.005, 2000, 1, land=off)
    assert isinstance(bad, str)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "trussmp", *args], capture_output=True, text=True)


def test_the_export_records_the_rack_slots_the_executor_uses(tmp_path):
    import json

    from trussmp.truss import Truss, save_truss

    keep = [e for e in PAPER.struts.tolist() if tuple(sorted(e)) not in {(13, 20), (14, 19)}]
    start = Truss(PAPER.node_ids, PAPER.xyz, np.array(keep), node_radius=PAPER.node_radius,
                  strut_radius=PAPER.strut_radius, name="start")
    save_truss(start, tmp_path / "start.json")
    r = _cli("assemble", "--truss", str(tmp_path / "start.json"), "--target", "paper", "--depot", "4",
             "--robots", "7,12", "--out", str(tmp_path / "o"))
    assert r.returncode == 0, r.stderr
    slots = json.loads((tmp_path / "o" / "assembly.json").read_text())["export"]["rack_slots"]
    assert [(s["robot"], s["task"], s["slot"]) for s in slots] == [("r1", 0, 0), ("r1", 2, 1)]
    sp = rack_spacing(PAPER.strut_radius, 0.045, 0.005)
    for s in slots:
        c = _depot_pose(PAPER, 4, (0.0, 0.0, 0.3), s["slot"], sp)[:3, 3]
        assert np.allclose(s["centre_m"], c, atol=1e-6)
        assert s["from_stand_m"] == pytest.approx(np.linalg.norm(c - PAPER.xyz[PAPER.index(7)]), abs=1e-6)
    assert np.linalg.norm(np.subtract(slots[1]["centre_m"], slots[0]["centre_m"])) == pytest.approx(sp, abs=1e-6)


def test_idle_robots_are_re_docked_together_when_no_single_re_docking_solves_the_life(monkeypatch):
    """Installer and relay whose fixed bases exclude each other's solution: each alone fails, so the first is
    re-docked with the second's base left free, then the second with the first's new base fixed; every
    walk played is on the record, also when the joint attempt fails half-way."""
    from types import SimpleNamespace

    from trussmp.assembly import redock as rd

    def run(ok_second: bool, solves_as_they_stand: bool = False):
        calls: list[tuple[str, tuple[str, ...]]] = []
        done: list[str] = []
        # after a joint re-docking the life is tried with the later robots as they stand
        monkeypatch.setattr(rd, "lives_of", lambda search, life, actors, rack: "as they stand")
        monkeypatch.setattr(rd, "_first", lambda gen: "life as they stand" if solves_as_they_stand else None)

        def one(ex, r, free, name, life, rack_pose, search, reach, why):
            calls.append((r, free))
            if (not free and not done) or (done and not ok_second):
                why.append(f"robot {r!r}: nothing")
                return None
            done.append(r)
            return f"life after {r}", "gen", {"event": "redock", "robot": r}

        monkeypatch.setattr(rd, "_redock_one", one)
        ex = SimpleNamespace(actors={}, holding={"r1": None, "r2": None, "r3": "m9"}, events=[])
        life = SimpleNamespace(installer="r1", handovers=[("r2", "r1"), ("r3", "r2")], picker="r3")
        return rd.redock(ex, "m1", life, np.eye(4), lambda: None, (0.5, 1.5)), calls, ex.events

    got, calls, events = run(True)
    # r3 holds a member: never re-docked; r1 and r2 alone, then together
    assert calls == [("r1", ()), ("r2", ()), ("r1", ("r2",)), ("r2", ())]
    assert got == ("life after r2", "gen", [{"event": "redock", "robot": "r1"}, {"event": "redock", "robot": "r2"}])
    assert events == []  # the caller records the events of a success
    got, calls, events = run(False)
    assert isinstance(got, str)
    assert got == ("no re-docking of 'r1', 'r2' solves it (together: 'r2' after 1 re-docking(s): robot 'r2': "
                   "nothing; robot 'r1': nothing)")  # the joint attempt's reason, then the first alone
    assert events == [{"event": "redock", "robot": "r1"}]  # the walk r1 played stays in the executor's record
    got, calls, events = run(True, solves_as_they_stand=True)
    assert calls == [("r1", ()), ("r2", ()), ("r1", ("r2",))]  # r2 need not walk
    assert got == ("life as they stand", "as they stand", [{"event": "redock", "robot": "r1"}])


def test_a_rack_without_a_clear_place_left_is_refused_by_name(monkeypatch):
    from trussmp.assembly import rack
    from trussmp.assembly.stock import AssemblyInputError

    monkeypatch.setattr(rack, "MAX_PLACES", 4)  # places 0, +1, -1 clear, +2 crosses strut 6-17
    m = Member("m", 0.99144, radius=PAPER.strut_radius, seat_radius=PAPER.node_radius)
    lives = {f"m{k}": MemberLife(m, 6, "r1") for k in range(4)}
    with pytest.raises(AssemblyInputError, match=r"^rack at node 6: no place clear of the truss for member m "
                                                 r"within 4 places$"):
        rack_poses(lives, PAPER, (0.0, 0.0, 0.3), rack_spacing(PAPER.strut_radius, 0.045, 0.005))
