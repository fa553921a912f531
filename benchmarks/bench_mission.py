"""Multi-robot missions on generated prism trusses: CCBS against independent and prioritised planning.

Instances: triangular_prism(B, B, 2) (B = 10: 242 nodes, B = 20: 882 nodes), k robots
(2, 4, 8, 16) with random distinct starts and goals, seeded; starts (and goals) at least
2.5 m apart (``SPREADS``: 2.0, then 1.5 m where no such draw exists), so that robots rarely
overlap where they stand at t = 0 or at the end (an overlap there is a conflict no plan avoids).
Per row: success rate, makespan and sum of durations against the lower bound (each robot's
own optimum with no other robot), conflicts resolved, planning time split into route level
(SIPP) and motion level (refinement and FCL checks), and the baselines.

    python benchmarks/bench_mission.py [--sizes 10,20] [--robots 2,4,8,16] [--instances 20] [--out DIR]
                                       [--rows 20:8,10:2]   (rows in this order instead)

Rows already in results/mission_rows.jsonl are not run again (the script resumes).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

import trussmp as tm
from trussmp.mission import Mission, MissionOptions, RobotTask, plan_mission

#: starts (and goals) at least this far apart (m); when no such draw exists (16 robots on the
#: 242-node truss, mostly), the next, smaller spacing, drawing on from the same generator (so the
#: instances found at 2.5 m are those of earlier runs)
SPREADS = (2.5, 2.0, 1.5)


def instance(bays: int, k: int, seed: int) -> Mission | None:
    truss = tm.triangular_prism(bays, bays, 2)
    rng = np.random.default_rng([bays, k, seed])
    ids = truss.node_ids
    xyz = truss.xyz

    def pick(exclude: set[int], spread: float) -> list[int] | None:
        out: list[int] = []
        for i in rng.permutation(len(ids)).tolist():
            if i in exclude:
                continue
            if all(np.linalg.norm(xyz[i] - xyz[j]) >= spread for j in out):
                out.append(i)
                if len(out) == k:
                    return out
        return None

    for spread in SPREADS:
        starts = pick(set(), spread)
        goals = pick(set(starts or []), spread) if starts is not None else None
        if starts is not None and goals is not None:
            break
    else:
        return None
    robots = tuple(RobotTask(f"r{n + 1}", "default", int(ids[s]), int(ids[g])) for n, (s, g) in
                   enumerate(zip(starts, goals)))
    path = Path(f"/tmp/trussmp_bench_prism_{bays}.json")
    if not path.exists():
        tm.save_truss(truss, path)
    return Mission(str(path), robots, seed=seed, name=f"prism{bays}_k{k}_s{seed}")


def run(bays: int, k: int, seed: int, budget: int) -> dict:
    m = instance(bays, k, seed)
    if m is None:
        return {"bays": bays, "robots": k, "seed": seed, "status": "NO_INSTANCE"}
    load = os.getloadavg()[0]
    t0, c0 = time.perf_counter(), time.process_time()
    plan = plan_mission(m, MissionOptions(budget=budget))
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    d = plan.to_dict()
    row = {"bays": bays, "nodes": 2 * (bays + 1) ** 2, "robots": k, "seed": seed, "status": str(plan.status),
           "method": plan.method, "time_s": wall, "cpu_s": cpu, "route_s": plan.timings.get("route_level"),
           "motion_s": plan.timings.get("motion_level"), "ct_expansions": d["stats"].get("ct_expansions"),
           "refinements": d["stats"].get("refinements"), "independent": d["baselines"].get("independent"),
           "prioritised": d["baselines"].get("prioritised"), "message": plan.message,
           "load_1min_at_start": load}
    if plan.found:
        row |= {"makespan_s": plan.makespan, "sum_s": plan.sum_of_durations, "lower_bound_s": plan.lower_bound,
                "ratio": plan.sum_of_durations / plan.lower_bound, "conflicts": len(plan.conflicts)}
    return row


def _run(job: tuple[int, int, int, int]) -> dict:
    return run(*job)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="10,20")
    ap.add_argument("--robots", default="2,4,8,16")
    ap.add_argument("--instances", type=int, default=20)
    ap.add_argument("--budget", type=int, default=200)
    ap.add_argument("--rows", default=None, help="bays:robots pairs to run in this order, e.g. 20:8,10:2")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"))
    ap.add_argument("--workers", type=int, default=1,
                    help="instances planned at once in worker processes (each instance is planned alone and "
                         "deterministically, so the rows are the same as a serial run's, bar the times)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows_path = out / "mission_rows.jsonl"
    done = set()
    if rows_path.exists():
        for line in rows_path.read_text().splitlines():
            r = json.loads(line)
            done.add((r["bays"], r["robots"], r["seed"]))
    pairs = [(b, k) for b in map(int, args.sizes.split(",")) for k in map(int, args.robots.split(","))]
    if args.rows:
        pairs = [tuple(map(int, x.split(":"))) for x in args.rows.split(",")]
    todo = [(bays, k, seed, args.budget) for bays, k in pairs for seed in range(args.instances)
            if (bays, k, seed) not in done]
    with rows_path.open("a") as fh, ProcessPoolExecutor(max(1, args.workers)) as pool:
        for row in pool.map(_run, todo) if args.workers > 1 else map(_run, todo):
            fh.write(json.dumps(row, default=float) + "\n")
            fh.flush()
            print(json.dumps({x: row.get(x) for x in ("bays", "robots", "seed", "status", "method", "time_s",
                                                     "ratio", "conflicts")}, default=float), flush=True)
    table(rows_path, out / "mission.md")
    return 0


def _versions() -> str:
    from importlib.metadata import PackageNotFoundError, version

    out = []
    for name in ("python-fcl", "ompl", "pin", "toppra"):
        try:
            out.append(f"{name} {version(name)}")
        except PackageNotFoundError:
            pass
    return ", ".join(out)


def _med(xs: list[float]) -> str:
    if not xs:
        return "-"
    return f"{statistics.median(xs):.3g} ({min(xs):.3g}-{max(xs):.3g})"


def table(rows_path: Path, md_path: Path) -> None:
    rows = [json.loads(x) for x in rows_path.read_text().splitlines()]
    groups: dict[tuple[int, int], list[dict]] = {}
    for r in rows:
        groups.setdefault((r["bays"], r["robots"]), []).append(r)
    lines = [
        "# Multi-robot missions on generated prism trusses",
        "",
        f"Machine: {platform.machine()}, {platform.processor() or 'cpu'}; Python {sys.version.split()[0]}; "
        "shared 2-core VM (other jobs ran at the same time: wall times are inflated; plan CPU s is the CPU "
        "time the planning process itself used, closer to an idle machine's wall time; the 1-minute load "
        "average at each instance's start is in the last column, 2 = both cores busy).",
        f"Command: `nice python benchmarks/bench_mission.py --rows ... --instances N`; seeds per row as counted "
        f"below (0, 1, ...); rows in mission_rows.jsonl; trussmp {tm.__version__}, numpy {np.__version__}, "
        f"{_versions()}; {os.cpu_count()} cores.",
        "Cells: median (min-max) over the solved instances; ratio = sum of durations / lower bound (each",
        "robot's own optimum alone). Independent = every robot planned alone: instances where some pair",
        "collides or shares a ball head. Prioritised = baseline, longest solo plan first; when a robot",
        "finds no plan, again with it promoted ahead of the robot it met (up to 8 orders). Plan by = how",
        "many plans came from prioritised planning (within 1.05 x the lower bound, or CCBS found none",
        "better) / from CCBS.",
        "",
        "| nodes | robots | solved | plan by PP/CCBS | ratio | makespan s | conflicts | plan s | plan CPU s "
        "| route s | motion s | independent collides | prioritised solved | prioritised ratio | load | code |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (bays, k), rs in sorted(groups.items()):
        ok = [r for r in rs if r["status"] == "FOUND"]
        ind = [r for r in rs if r.get("independent")]
        pp = [r for r in rs if r.get("prioritised")]
        pok = [r for r in pp if r["prioritised"].get("status") == "FOUND"]
        lines.append(
            f"| {2 * (bays + 1) ** 2} | {k} | {len(ok)}/{len(rs)} "
            f"| {sum(r.get('method') == 'prioritised' for r in ok)}/{sum(r.get('method') == 'ccbs' for r in ok)} "
            f"| {_med([r['ratio'] for r in ok])} "
            f"| {_med([r['makespan_s'] for r in ok])} | {_med([r['conflicts'] for r in ok])} "
            f"| {_med([r['time_s'] for r in rs])} | {_med([r['cpu_s'] for r in rs if r.get('cpu_s') is not None])} "
            f"| {_med([r['route_s'] for r in rs if r.get('route_s') is not None])} "
            f"| {_med([r['motion_s'] for r in rs if r.get('motion_s') is not None])} "
            f"| {sum(1 for r in ind if not r['independent']['collision_free'])}/{len(ind)} "
            f"| {len(pok)}/{len(pp)} | {_med([r['prioritised']['sum_over_lower_bound'] for r in pok])} "
            f"| {_med([r['load_1min_at_start'] for r in rs if r.get('load_1min_at_start') is not None])} "
            f"| {' + '.join(sorted({str(r.get('code', '-')) for r in rs}))} |")
    md_path.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    sys.exit(main())
