"""Swings inside an octet lattice, searched over every pair of docked poses at the free cones' centres.

Run: python benchmarks/octet_swings.py [--robot models/cellular_octet.yaml] [--checks 10000]
                                       [--per-hold 4] [--tag NAME]
Writes benchmarks/results/octet_swings_TAG.md.

A swing holds node H and moves the free gripper from its dock on F to a dock on T, both nearest
neighbours of H. In ``octet_lattice(4, 4, 4)`` with H the centre node (2, 2, 2), 2 m deep, so
that everything within the chain's reach is the infinite lattice, F = H + (0.5, 0.5, 0) and T one
of the four classes of the angle F-H-T (60, 90, 120, 180 deg; every other pair of neighbours is
one of them under the cube's symmetries). Approaches: the 14 centres of the free cones at an
interior node (6 axis directions into the octahedra, 8 body diagonals into the tetrahedra). For
each holding approach at H, every IK branch (up to 8, 24 restarts) docking on F and on T along each
of the 14 is kept if it is collision-free and its pre-dock pose 0.08 m back along the approach is
reached without a jump and without collision (the planner's own tests); then a swing (OMPL
RRTConnect, ``--checks`` validity checks, 2 attempts) is planned between the pre-dock poses of
docks on F and on T, for ``--per-hold`` pairs of them per holding approach, drawn at random (seeded).
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import RESULTS, atomic_write, machine, versions

import trussmp as tm
from trussmp.collision import Scene, Stance
from trussmp.motion.grips import grip_pose
from trussmp.motion.swing import SwingOptions, plan_swing
from trussmp.robot import load_robot
from trussmp.robot.ik import solve_grip_ik_detailed

CENTRES = [np.array(v, float) for v in ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1))] + [
    np.array(v, float) / 3**0.5 for v in itertools.product((1, -1), repeat=3)]
TARGETS = {60: (0.5, 0.0, 0.5), 90: (0.5, -0.5, 0.0), 120: (0.0, -0.5, 0.5), 180: (-0.5, -0.5, 0.0)}
RETREAT = 0.08


def name(a: np.ndarray) -> str:
    s = "".join("+" if v > 1e-9 else "-" if v < -1e-9 else "0" for v in a)
    return ("axis " if np.count_nonzero(np.abs(a) > 1e-9) == 1 else "diag ") + s


def docks(robot, chk, base, p, a, rng):
    """Collision-free docks on the ball at p along a, with a clear pre-dock pose: [(q_dock, q_pre)]."""
    out = []
    for s in solve_grip_ik_detailed(robot, "A", base, p, a, rng=rng, max_solutions=8, restarts=24):
        if not chk.is_valid(s.q):
            continue
        pre = solve_grip_ik_detailed(robot, "A", base, p + RETREAT * a, a, q0=s.q, rng=rng, max_solutions=1,
                                     restarts=3)
        if pre and np.abs(pre[0].q - s.q).max() <= 0.6 and chk.is_motion_valid(pre[0].q, s.q):
            out.append((s.q, pre[0].q))
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--robot", default="models/cellular_octet.yaml")
    ap.add_argument("--checks", type=int, default=10000)
    ap.add_argument("--per-hold", type=int, default=4)
    ap.add_argument("--tag", default="octet")
    args = ap.parse_args()
    robot = load_robot(args.robot)
    truss = tm.octet_lattice(4, 4, 4)
    ids, xyz = truss.node_ids, truss.xyz

    def node(p) -> int:
        return int(ids[int(np.argmin(np.linalg.norm(xyz - np.asarray(p, float), axis=1)))])

    scene = Scene(truss, robot, 0.005)
    h = node((2, 2, 2))
    f = node((2.5, 2.5, 2))
    rows = []
    for angle, d in TARGETS.items():
        t = node(np.array((2, 2, 2)) + d)
        t0 = time.perf_counter()
        n_hold = n_f = n_t = tried = found = 0
        pairs_ok: list[str] = []
        rng = np.random.default_rng(0)
        for a_h in CENTRES:
            base = grip_pose(truss, h, a_h)
            chk = scene.checker(Stance("A", h, base, {"B": {f, t}}), 0.01)
            df = [(a, q) for a in CENTRES for q in docks(robot, chk, base, xyz[truss.index(f)], a, rng)]
            dt = [(a, q) for a in CENTRES for q in docks(robot, chk, base, xyz[truss.index(t)], a, rng)]
            n_f += len(df)
            n_t += len(dt)
            n_hold += bool(df and dt)
            pairs = list(itertools.product(df, dt))
            rng_pick = np.random.default_rng(len(pairs))
            pick = rng_pick.permutation(len(pairs))[:args.per_hold]  # spread over the dock pairs of this hold
            for (af, (_, pf)), (at, (_, pt)) in (pairs[i] for i in pick):
                tried += 1
                r = plan_swing(chk, pf, pt, robot.lower, robot.upper, SwingOptions(max_checks=args.checks, attempts=2))
                if r.ok:
                    found += 1
                    pairs_ok.append(f"H {name(a_h)}: F {name(af)} -> T {name(at)} ({r.method})")
        rows.append((angle, h, f, t, n_hold, n_f, n_t, tried, found, time.perf_counter() - t0, pairs_ok))
        print(rows[-1][:10], flush=True)
    lines = [f"# Swings between interior octet nodes ({args.tag})", "",
             f"Machine: {machine()} (shared; times are loaded wall-clock). "
             f"Versions: {versions('numpy', 'pin', 'ompl')}.",
             f"Command: `python benchmarks/octet_swings.py --robot {args.robot}"
             f" --checks {args.checks} --per-hold {args.per_hold} --tag {args.tag}` (robot {robot.name}); "
             "see the script's docstring for what is searched.", "",
             "| angle F-H-T | H, F, T (node ids in octet_4x4x4) | holding approaches with docks on both | docks on F | "
             "docks on T | swings tried | swings found | time s |", "|---|---|---|---|---|---|---|---|"]
    for angle, hh, ff, tt, nh, nf, nt, tr, fo, sec, _ in rows:
        lines.append(f"| {angle} deg | {hh}, {ff}, {tt} | {nh} / 14 | {nf} | {nt} | {tr} | {fo} | {sec:.0f} |")
    found_rows = [p for r in rows for p in r[10]]
    lines += ["", "Swings found (holding approach at H; approaches at F and T):", ""]
    lines += [f"- {p}" for p in found_rows] or ["- none"]
    atomic_write(RESULTS / f"octet_swings_{args.tag}.md", "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
