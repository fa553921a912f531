"""Calibrate the assembly planner's route-level relay ranges against the joint-level site search.

The sequence planner (`trussmp assemble`, relay carrying) decides at route level which stands may
pick from the rack (``pick_range_m``: stand node to the racked member's centre) and which two stands
may hand a member over (``handover_range_m``: node to node). This script asks the executor's own
site search (:class:`trussmp.assembly.sites.SiteSearch`) on the paper truss (all 55 struts in place:
the most cluttered structure of the build) how often a pose exists at each distance:

* **pick**: every ball head of the truss but the depot's, the rack as `trussmp mission` places it
  (the depot node's centre + ``TaskOptions.depot_offset``, member along world x), a 0.9952 m member;
  the picker's grasp and base orientation free (as when the picker installs it itself);
* **handover**: stand pairs drawn in distance bins (every pair of a bin when few, else evenly spaced
  in sorted order); the taker docked along its node's first free start approach, holding the
  member's middle (as after an install solve); the giver's grasp and base free; the executor's
  default budget of 60 taker joint samples per pair.

    nice python benchmarks/calibrate_relay_ranges.py [--pairs 8] [--samples 60]

Deterministic (seeded generators); writes benchmarks/results/relay_ranges.md.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _common import RESULTS, atomic_write, machine, versions

import trussmp as tm
from trussmp.assembly.execute import TaskOptions
from trussmp.assembly.member import Grasp, Member
from trussmp.assembly.rack import _depot_pose
from trussmp.assembly.sites import Actor, SiteSearch
from trussmp.geometry import rot_z_to
from trussmp.motion.grips import start_candidates

DEPOTS = (6, 4)
LENGTH = 0.99521
PICK_BINS = (0.0, 0.6, 0.9, 1.2, 1.5, 1.8, 2.1, 2.6, 4.0)
HANDOVER_BINS = (0.6, 1.0, 1.3, 1.6, 1.9, 2.2, 2.5, 2.8, 3.2)


def _base(truss, node: int) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rot_z_to(np.asarray(start_candidates(truss, node)[0], float))
    T[:3, 3] = truss.xyz[truss.index(node)]
    return T


def _member(truss) -> Member:
    return Member("m", LENGTH, radius=truss.strut_radius, seat_radius=truss.node_radius)


def pick_rows(truss, robot, seed: int) -> list[tuple[float, float, int, int]]:
    """(rack distance, seconds, depot, node) of every stand that reaches a grasp, and of every one that does not."""
    xyz = {int(n): truss.xyz[i] for i, n in enumerate(truss.node_ids.tolist())}
    out = []
    m = _member(truss)
    for depot in DEPOTS:
        P = _depot_pose(truss, depot, TaskOptions().depot_offset)
        for n in sorted(xyz):
            if n == depot:
                continue
            d = float(np.linalg.norm(xyz[n] - P[:3, 3]))
            actors = {"p": Actor("p", robot, "A", n)}
            search = SiteSearch(truss, actors, {"p": xyz[n]}, 0.005, np.random.default_rng(seed + n))
            t0 = time.perf_counter()
            ok = next(search.picks(m, "p", P, None, None), None) is not None
            out.append((d, time.perf_counter() - t0, depot, n, ok))
    return out


def handover_rows(truss, robot, pairs: int, samples: int, seed: int) -> list[tuple]:
    xyz = {int(n): truss.xyz[i] for i, n in enumerate(truss.node_ids.tolist())}
    ids = sorted(xyz)
    allp = sorted((float(np.linalg.norm(xyz[a] - xyz[b])), a, b) for a in ids for b in ids if a < b)
    m = _member(truss)
    out = []
    for lo, hi in zip(HANDOVER_BINS[:-1], HANDOVER_BINS[1:], strict=True):
        inbin = [p for p in allp if lo <= p[0] < hi]
        if len(inbin) > pairs:
            inbin = [inbin[round(k * (len(inbin) - 1) / (pairs - 1))] for k in range(pairs)]
        for d, a, b in inbin:
            actors = {"g": Actor("g", robot, "A", a), "t": Actor("t", robot, "A", b)}
            tb = _base(truss, b)
            actors["t"].base = tb
            search = SiteSearch(truss, actors, {"g": xyz[a], "t": xyz[b]}, 0.005,
                                np.random.default_rng(seed + 100 * a + b), handover_samples=samples)
            t0 = time.perf_counter()
            ok = next(search.handovers(m, "g", "t", tb, Grasp("B", s=LENGTH / 2)), None) is not None
            out.append((d, time.perf_counter() - t0, a, b, ok, search.samples))
    return out


def _without(truss, a: int, b: int):
    from trussmp.truss import Truss

    keep = [e for e in truss.struts.tolist() if {int(e[0]), int(e[1])} != {a, b}]
    return Truss(truss.node_ids, truss.xyz, np.array(keep, dtype=np.int64).reshape(-1, 2), truss.node_radius,
                 truss.strut_radius, truss.obstacles, truss.blocked_nodes, name=truss.name)


def _spread(rows: list, per_bin: int, bins) -> list:
    out = []
    for lo, hi in zip(bins[:-1], bins[1:], strict=True):
        sel = [r for r in rows if lo <= r[0] < hi]
        if len(sel) > per_bin:
            sel = [sel[round(k * (len(sel) - 1) / max(1, per_bin - 1))] for k in range(per_bin)]
        out += sel
    return out


def life_rows(truss, robot, per_bin: int, samples: int, seed: int, relay: bool) -> list[tuple]:
    """Whole lives as the executor solves them (install -> handover -> pick, one grasp per robot kept):
    one robot picking and installing from one stand (binned by its distance to the rack), or a picker on a
    stand within the reach of the rack handing to an installer (binned by the two stands' distance)."""
    from trussmp.assembly.execute import Unsolvable, lives_of
    from trussmp.assembly.schedule import MemberLife
    from trussmp.robot.reach import robot_reach

    reach = robot_reach(robot).max
    xyz = {int(n): truss.xyz[i] for i, n in enumerate(truss.node_ids.tolist())}
    depot = DEPOTS[0]
    P = _depot_pose(truss, depot, TaskOptions().depot_offset)
    cands = []
    for a, b in sorted(tuple(sorted(map(int, e))) for e in truss.struts.tolist()):
        stands = [s for s in sorted(xyz) if s not in (a, b, depot)
                  and max(np.linalg.norm(xyz[s] - xyz[a]), np.linalg.norm(xyz[s] - xyz[b])) <= reach]
        for s in stands:
            if not relay:
                cands.append((float(np.linalg.norm(xyz[s] - P[:3, 3])), a, b, s, None))
            else:
                for g in sorted(xyz):
                    if g not in (a, b, depot, s) and np.linalg.norm(xyz[g] - P[:3, 3]) <= reach:
                        cands.append((float(np.linalg.norm(xyz[g] - xyz[s])), a, b, s, g))
    cands.sort()
    rows = []
    for d, a, b, s, g in _spread(cands, per_bin, HANDOVER_BINS if relay else PICK_BINS):
        t = _without(truss, a, b)
        m = Member("m", float(np.linalg.norm(xyz[a] - xyz[b])), radius=truss.strut_radius,
                   seat_radius=truss.node_radius)
        actors = {"i": Actor("i", robot, "A", s)}
        stand_xyz = {"i": xyz[s]}
        if g is not None:
            actors["p"] = Actor("p", robot, "A", g)
            stand_xyz["p"] = xyz[g]
        life = MemberLife(m, depot, "p" if g is not None else "i", [("p", "i")] if g is not None else [], "i", (a, b))
        search = SiteSearch(t, actors, stand_xyz, 0.005, np.random.default_rng(seed + 1000 * a + 10 * b + s),
                            handover_samples=samples)
        t0 = time.perf_counter()
        try:
            ok = next(lives_of(search, life, actors, P), None) is not None
            why = ""
        except Unsolvable as exc:
            ok, why = False, str(exc).split(":")[0]
        rows.append((d, time.perf_counter() - t0, f"{a}-{b}", s, ok, g, why))
    return rows


def _table(rows, bins, label: str) -> list[str]:
    lines = [f"| {label} (m) | stands tried | poses found | share |", "|---|---|---|---|"]
    for lo, hi in zip(bins[:-1], bins[1:], strict=True):
        sel = [r for r in rows if lo <= r[0] < hi]
        if sel:
            k = sum(1 for r in sel if r[4])
            lines.append(f"| {lo:.1f}-{hi:.1f} | {len(sel)} | {k} | {k / len(sel):.2f} |")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--pairs", type=int, default=8, help="stand pairs per handover distance bin")
    ap.add_argument("--samples", type=int, default=60, help="taker joint samples per pair (executor default)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--lives", type=int, default=4, help="whole lives per distance bin")
    args = ap.parse_args()
    truss = tm.load_truss("paper")
    robot = tm.load_robot("default")
    t0 = time.perf_counter()
    picks = pick_rows(truss, robot, args.seed)
    t1 = time.perf_counter()
    hos = handover_rows(truss, robot, args.pairs, args.samples, args.seed)
    t2 = time.perf_counter()
    solo = life_rows(truss, robot, args.lives, args.samples, args.seed, relay=False)
    t3 = time.perf_counter()
    duo = life_rows(truss, robot, args.lives, args.samples, args.seed, relay=True)
    t4 = time.perf_counter()
    far_pick = max((r[0] for r in picks if r[4]), default=0.0)
    near_miss = min((r[0] for r in picks if not r[4]), default=float("inf"))
    far_ho = max((r[0] for r in hos if r[4]), default=0.0)
    lines = [
        "# Relay ranges calibrated against the joint-level site search",
        "",
        f"`nice python benchmarks/calibrate_relay_ranges.py --pairs {args.pairs} --samples {args.samples} "
        f"--lives {args.lives} --seed {args.seed}` (deterministic).",
        "",
        f"Machine: {machine()} -- shared with other jobs while measured.",
        f"Versions: {versions('numpy', 'scipy')}.",
        "",
        "Paper truss with all 55 struts in place, default robot (`models/cellular_biped.yaml`), a 0.9952 m member,",
        "racks at nodes " + ", ".join(map(str, DEPOTS))
        + " as `trussmp mission` places them (node centre + (0, 0, 0.3) m, member along world x).",
        "",
        "## Pick: stand node to the racked member's centre",
        "",
        *_table(picks, PICK_BINS, "distance"),
        "",
        f"Farthest stand that picks: {far_pick:.3f} m; nearest that does not: {near_miss:.3f} m "
        f"({len(picks)} stands, {t1 - t0:.0f} s).",
        "Stands that do not pick: " + ", ".join(f"{n} (rack {dp}, {d:.2f} m)" for d, _, dp, n, ok in picks if not ok)
        + ".",
        "",
        "## Handover: giver's node to taker's node",
        "",
        *_table(hos, HANDOVER_BINS, "distance"),
        "",
        f"Farthest pair with a handover pose: {far_ho:.3f} m ({len(hos)} pairs, {t2 - t1:.0f} s).",
        "Pairs without one: " + ", ".join(f"{a}-{b} ({d:.2f} m)" for d, _, a, b, ok, _s in hos if not ok) + ".",
        "",
        "## Whole lives, solved as the executor solves them (install, then handover, then pick; grasps kept)",
        "",
        "One robot picks from the rack at node 6 and installs from the same stand (every stand within reach of",
        "both ends of a strut of the paper truss, that strut left out of the truss), binned by the stand's",
        "distance to the racked member's centre:",
        "",
        *_table(solo, PICK_BINS, "stand to rack"),
        "",
        f"({len(solo)} lives, {t3 - t2:.0f} s.) Failed: " + ", ".join(
            f"{m} from {s} ({d:.2f} m: {why})" for d, _, m, s, ok, _g, why in solo if not ok) + ".",
        "",
        "A picker on a stand within the robot's reach of the rack hands over to the installer, binned by the",
        "two stands' distance:",
        "",
        *_table(duo, HANDOVER_BINS, "picker to installer"),
        "",
        f"({len(duo)} lives, {t4 - t3:.0f} s.) Failed: " + ", ".join(
            f"{m} from {s} via {g} ({d:.2f} m: {why})" for d, _, m, s, ok, g, why in duo if not ok) + ".",
    ]
    atomic_write(RESULTS / "relay_ranges.md", "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
