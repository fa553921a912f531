"""Assembly sequences on the paper truss: its 55 struts built from a depot by 1, 2 and 4 robots.

Starting structure: the 12 bottom ball heads (z = 0, nodes 1-12) fixed to a base plate, no
struts; the 12 top ball heads arrive at the free ends of members. Depot: a rack at node 6
(central on the bottom layer). Robots start on the ball heads nearest the depot. Each row:
makespan, the lower bound (max of work / robots, serial depot, install chain), their
ratio, and planning time (wall clock, median of the repeats; the plan itself is deterministic).

    nice python benchmarks/bench_assembly_sequence.py [--robots 1,2,4] [--repeats 1]
"""

from __future__ import annotations

import argparse
import statistics
import time
from importlib import metadata

import numpy as np
from _common import RESULTS, atomic_write, machine, versions

import trussmp as tm
from trussmp.assembly.sequence import AssemblyOptions, AssemblyProblem, plan_assembly
from trussmp.assembly.stock import Depot
from trussmp.truss import Truss

DEPOT = 6


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--robots", default="1,2,4")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    paper = tm.load_truss("paper")
    ids = [n for n in paper.node_ids.tolist() if n <= 12]
    start = Truss(np.array(ids), paper.xyz[paper.indices(ids)], name="paper_base")
    at = paper.xyz[paper.index(DEPOT)]
    near = sorted((i for i in ids if i != DEPOT),
                  key=lambda i: (round(float(np.linalg.norm(paper.xyz[paper.index(i)] - at)), 9), i))
    rows = []
    for k in (int(x) for x in args.robots.split(",")):
        times, plan = [], None
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            plan = plan_assembly(AssemblyProblem(start, paper, Depot(DEPOT), tuple(near[:k])), AssemblyOptions())
            times.append(time.perf_counter() - t0)
        assert plan is not None
        lb = plan.lower_bound
        row = {"robots": k, "starts": ",".join(map(str, near[:k])), "status": plan.status,
               "installed": len(plan.installs), "makespan_s": plan.makespan, "bound_s": lb["bound"],
               "work_s": lb["work"], "depot_s": lb["depot"], "chain_s": lb["chain"],
               "ratio": plan.makespan / lb["bound"] if lb["bound"] else float("nan"),
               "plan_s": statistics.median(times), "plan_s_min": min(times), "plan_s_max": max(times),
               "sipp_calls": plan.stats.get("sipp_calls", 0), "waits": plan.stats.get("waits", 0),
               "step_asides": plan.stats.get("step_asides", 0), "reason": plan.reason,
               "refused": "; ".join(f"{r['member'][0]}-{r['member'][1]}: {r['reason']}" for r in plan.refused)}
        rows.append(row)
        print({k: (round(v, 2) if isinstance(v, float) else v) for k, v in row.items()}, flush=True)
    lines = [
        "# Assembly sequences: the paper truss's 55 struts from a depot",
        "",
        "`nice python benchmarks/bench_assembly_sequence.py` "
        f"(repeats {args.repeats}; deterministic: no random seed is used).",
        "",
        f"Machine: {machine()} -- shared with other heavy jobs while measured (planning times inflated).",
        f"Versions: {versions('numpy', 'scipy')}, python-fcl {metadata.version('python-fcl')}.",
        "",
        "Start: the 12 bottom ball heads (nodes 1-12, z = 0) fixed to a base plate, no struts; all 55 struts",
        "go in, 12 of them bringing the top ball heads. Depot: a rack at node 6. Default robot, its reach",
        "(1.545 m) for the step graph and the stand distance; pick 4 s, install 4 s stroke + 2 s seat + 1 s release.",
        "",
        "| robots | starts | status | installed | makespan (s) | lower bound (s) | work / depot / chain bound (s) "
        "| makespan / bound | planning (s, median [min, max]) | SIPP calls | waits | step-asides |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['robots']} | {r['starts']} | {r['status']} | {r['installed']} | {r['makespan_s']:.1f} | "
                     f"{r['bound_s']:.1f} | {r['work_s']:.1f} / {r['depot_s']:.1f} / {r['chain_s']:.1f} | "
                     f"{r['ratio']:.3f} | {r['plan_s']:.1f} [{r['plan_s_min']:.1f}, {r['plan_s_max']:.1f}] | "
                     f"{r['sipp_calls']} | {r['waits']} | {r['step_asides']} |")
    for r in rows:
        if r["status"] != "FOUND":
            why = f" (refused: {r['refused']})" if r["refused"] else ""
            lines.append(f"\n{r['robots']} robots: {r['reason']}{why}")
    lines += ["", "The makespan is at route level (timed swings from the mission layer's duration model, fixed pick",
              "and seat times); see docs/assembly-planning.md for what the bound does and does not include."]
    atomic_write(RESULTS / "assembly_sequence.md", "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
