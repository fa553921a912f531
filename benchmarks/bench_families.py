"""Truss families x shipped robots: how often a plan is found, and what it costs.

Run: python benchmarks/bench_families.py [--pairs N] [--sizes small,large] [--robots biped,7dof,compact,octet]
                                        [--families cubic,octet,mast,ring,prism] [--tag NAME]
                                        [--max-replans N] [--precheck] [--lookahead] [--swing-checks N]
                                        [--max-tries N] [--retry-budget N] [--reach-max M]
                                        [--only 0,3,7]
                                        [--merge TAG,TAG]
Writes benchmarks/results/families_TAG.csv (one row per query) and families_TAG.md.

For each family at each size and each robot: the far-corner pair (node 1 -> the last
node) and ``--pairs`` seeded random start/goal pairs (numpy seed 0 per truss, the same
pairs for every robot), each planned by ``plan_motion`` with default options and
``rng = pair index`` (``--max-replans`` lowers the replanning limit to bound a run).
Every found plan is checked by ``check_trajectory`` (Pinocchio/coal).
A failure is recorded with its status and the planner's message (cut), which names
the geometric reason (no free approach, out of reach, blocked swing).
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import RESULTS, atomic_write, machine, spread, versions, write_csv

import trussmp as tm
from trussmp.motion import RefineOptions, check_trajectory, plan_motion
from trussmp.motion.swing import SwingOptions
from trussmp.robot import load_robot

#: (small ~100 nodes, large ~1000 nodes) per family
SIZES = {
    "cubic": (lambda: tm.cubic_lattice(5, 5, 4), lambda: tm.cubic_lattice(10, 10, 10)),
    "octet": (lambda: tm.octet_lattice(3, 3, 2), lambda: tm.octet_lattice(6, 6, 6)),
    "mast": (lambda: tm.mast(25, sides=4), lambda: tm.mast(250, sides=4)),
    "ring": (lambda: tm.ring_segment(33, radius=20.0, angle_deg=95.0),
             lambda: tm.ring_segment(333, radius=100.0, angle_deg=191.0)),
    "prism": (lambda: tm.triangular_prism(9, 4, 2), lambda: tm.triangular_prism(24, 19, 2)),
}
ROBOTS = {"biped": "default", "7dof": str(tm.models_dir() / "cellular_7dof.yaml"),
          "compact": str(tm.models_dir() / "cellular_compact.yaml"),
          "octet": str(tm.models_dir() / "cellular_octet.yaml")}


def pairs(truss: tm.Truss, n: int) -> list[tuple[int, int]]:
    ids = truss.node_ids
    graph = tm.build_step_graph(truss)
    out = [(int(ids[0]), int(ids[-1]))]
    rng = np.random.default_rng(0)
    while len(out) < n + 1:
        a, b = (int(v) for v in rng.choice(ids, 2, replace=False))
        if graph.connected(truss.index(a), truss.index(b)):
            out.append((a, b))
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--pairs", type=int, default=20)
    ap.add_argument("--sizes", default="small,large")
    ap.add_argument("--robots", default="biped,7dof")
    ap.add_argument("--families", default="cubic,octet,mast,ring,prism")
    ap.add_argument("--tag", default="all")
    ap.add_argument("--max-replans", type=int, default=RefineOptions().max_replans,
                    help="route replans per query before giving up (default: the planner's)")
    ap.add_argument("--precheck", action="store_true",
                    help="RefineOptions(precheck=True): screen each route step's class for a docked pose first")
    ap.add_argument("--lookahead", action="store_true",
                    help="RefineOptions(lookahead=True): plan the grip approaches along each route first")
    ap.add_argument("--swing-checks", type=int, default=SwingOptions().max_checks,
                    help="validity checks per OMPL attempt, the swing budget (default: the planner's)")
    ap.add_argument("--max-tries", type=int, default=RefineOptions().max_tries,
                    help="grip choices tried per visit of a swing (default: the planner's)")
    ap.add_argument("--retry-budget", type=int, default=RefineOptions().retry_budget,
                    help="grip choices tried after the deepest swing last grew (default: the planner's)")
    ap.add_argument("--only", default="",
                    help="comma-separated pair indices to run (0 = corner), e.g. to split a row over invocations")
    ap.add_argument("--reach-max", type=float, default=None,
                    help="longest step (m) of the step graph (default: the robot's own reach), e.g. 1.1 on a "
                         "1 m cubic lattice for edge steps only")
    ap.add_argument("--merge", default="",
                    help="comma-separated tags: join their CSVs into families_TAG.csv/.md (no planning)")
    args = ap.parse_args()
    rows = []
    csv_path, md_path = RESULTS / f"families_{args.tag}.csv", RESULTS / f"families_{args.tag}.md"
    if args.merge:
        rows = [r for t in args.merge.split(",") for r in read_rows(RESULTS / f"families_{t}.csv")]
        write_csv(csv_path, rows)
        atomic_write(md_path, report(rows, args))
        return
    for fam in args.families.split(","):
        for size in args.sizes.split(","):
            truss = SIZES[fam][0 if size == "small" else 1]()
            qs = pairs(truss, args.pairs)
            for rname in args.robots.split(","):
                robot = load_robot(ROBOTS[rname])
                for i, (a, b) in enumerate(qs):
                    if args.only and str(i) not in args.only.split(","):
                        continue
                    t0 = time.perf_counter()
                    reach = None if args.reach_max is None else (0.0, args.reach_max)
                    opts = RefineOptions(max_replans=args.max_replans, precheck=args.precheck,
                                         lookahead=args.lookahead,
                                         swing=SwingOptions(max_checks=args.swing_checks),
                                         max_tries=args.max_tries, retry_budget=args.retry_budget)
                    mp = plan_motion(truss, a, b, robot, rng=i, reach=reach, options=opts)
                    wall = time.perf_counter() - t0
                    ok = None
                    if mp.found:
                        ok = check_trajectory(mp.trajectory, truss, robot).ok
                    row = {"family": fam, "precheck": args.precheck, "lookahead": args.lookahead,
                           "swing_checks": args.swing_checks, "max_tries": args.max_tries,
                           "retry_budget": args.retry_budget,
                           "reach_max": args.reach_max or "", "size": size,
                           "truss": truss.name, "nodes": truss.n_nodes, "robot": rname,
                           "pair": "corner" if i == 0 else f"random{i}", "start": a, "goal": b,
                           "status": str(mp.status), "verified": ok, "routes_tried": len(mp.routes_tried),
                           "swings": len(mp.route.nodes) - 1 if mp.found else "",
                           "plan_time_s": round(wall, 2),
                           "duration_s": round(mp.trajectory.duration, 1) if mp.found else "",
                           "step_failures": "; ".join(f"{k} {v}" for k, v in sorted(reason_counts(mp).items())),
                           "reason": "" if mp.found else mp.message[:160].replace("\n", " ")}
                    rows.append(row)
                    print(", ".join(f"{k}={v}" for k, v in row.items()), flush=True)
                    write_csv(csv_path, rows)  # after every query, so a stopped run keeps what it did
                    atomic_write(md_path, report(rows, args))


def read_rows(path: Path) -> list[dict]:
    """Rows of a results CSV with the numbers and flags the report reads turned back into values."""
    with path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    for r in rows:
        r["plan_time_s"] = float(r["plan_time_s"])
        r["routes_tried"] = int(r["routes_tried"])
        r["duration_s"] = float(r["duration_s"]) if r["duration_s"] else ""
        r["verified"] = {"True": True, "False": False}.get(r["verified"])
        r.setdefault("precheck", "False")
        r.setdefault("lookahead", "False")
        r.setdefault("reach_max", "")
        r.setdefault("swing_checks", str(SwingOptions().max_checks))
        r.setdefault("max_tries", str(RefineOptions().max_tries))
        r.setdefault("retry_budget", str(RefineOptions().retry_budget))
    return rows


def reason_counts(mp) -> dict[str, int]:
    """How many steps failed for each reason (out of reach split from the other IK failures)."""
    out: dict[str, int] = {}
    for f in mp.failures:
        why = "out of reach" if f.detail.startswith("out of reach") else f.reason
        out[why] = out.get(why, 0) + 1
    return out


def report(rows: list[dict], args: argparse.Namespace) -> str:
    lines = [f"# Truss families x robots ({args.tag})", "",
             f"Machine: {machine()} (shared with other jobs; times are loaded wall-clock).",
             f"Versions: {versions('numpy', 'pin', 'ompl')}.",
             (f"Joined by `python benchmarks/bench_families.py --merge {args.merge} --tag {args.tag}` from "
              f"{', '.join(f'families_{t}.csv' for t in args.merge.split(','))} (each `.md` beside it names the "
              "command that made it)" if args.merge else
              f"Command: `python benchmarks/bench_families.py --pairs {args.pairs} --sizes {args.sizes} "
             f"--robots {args.robots} --families {args.families} --max-replans {args.max_replans}"
             f"{' --precheck' if args.precheck else ''}{' --lookahead' if args.lookahead else ''}"
             f"{f' --swing-checks {args.swing_checks}' if args.swing_checks != SwingOptions().max_checks else ''}"
             f"{f' --max-tries {args.max_tries}' if args.max_tries != RefineOptions().max_tries else ''}"
             f"{f' --retry-budget {args.retry_budget}' if args.retry_budget != RefineOptions().retry_budget else ''}"
             f"{f' --only {args.only}' if args.only else ''}"
             f"{f' --reach-max {args.reach_max:g}' if args.reach_max is not None else ''}"
             f" --tag {args.tag}`") + "; random pairs from numpy seed 0 "
             "per truss, plan seed = pair index; every found plan checked by check_trajectory.", "",
             "| family | truss (nodes) | robot | pairs | found | verified | routes tried (median) | "
             "plan time s (median [q1, q3]) | trajectory s (median) | corner pair |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        pre = str(r.get("precheck", False)) == "True"
        look = " +lookahead" if str(r.get("lookahead", False)) == "True" else ""
        checks = str(r.get("swing_checks", SwingOptions().max_checks))
        look += f" {checks} checks" if checks != str(SwingOptions().max_checks) else ""
        dflt = RefineOptions()
        tries = (str(r.get("max_tries", dflt.max_tries)), str(r.get("retry_budget", dflt.retry_budget)))
        look += f" tries {tries[0]}/{tries[1]}" if tries != (str(dflt.max_tries), str(dflt.retry_budget)) else ""
        reach = f" reach {r['reach_max']} m" if r.get("reach_max") else ""
        label = r["robot"] + (" +precheck" if pre else "") + look + reach
        groups.setdefault((r["family"], r["truss"], r["nodes"], label), []).append(r)
    for (fam, name, n, robot), rs in groups.items():
        found = [r for r in rs if r["status"] == "FOUND"]
        ver = sum(1 for r in found if r["verified"])
        t = spread([r["plan_time_s"] for r in rs])
        dur = statistics.median([r["duration_s"] for r in found]) if found else float("nan")
        corner = next((r for r in rs if r["pair"] == "corner"), None)
        cs = "-" if corner is None else (f"{corner['status']} in {corner['plan_time_s']} s")
        lines.append(f"| {fam} | {name} ({n}) | {robot} | {len(rs)} | {len(found)} ({100 * len(found) / len(rs):.0f} %)"
                     f" | {ver}/{len(found)} | {statistics.median(r['routes_tried'] for r in rs):g} | "
                     f"{t['median']:.1f} [{t['q1']:.1f}, {t['q3']:.1f}] | {dur:.1f} | {cs} |")
    fails = [r for r in rows if r["status"] != "FOUND"]
    if fails:
        lines += ["", "Failures (status and the planner's reason, cut):", ""]
        lines += [f"- {r['truss']} {r['robot']} {r['start']} -> {r['goal']}: {r['status']} (failed steps by reason: "
                  f"{r['step_failures'] or 'none'}): {r['reason']}" for r in fails]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
