"""Assembly sequences on the paper truss: its 55 struts built from a depot by 1, 2, 3, 4 and 6 robots.

Starting structure: the 12 bottom ball heads (z = 0, nodes 1-12) fixed to a base plate, no
struts; the 12 top ball heads arrive at the free ends of members. Depot: a rack at node 6
(central on the bottom layer). Robots start on the ball heads nearest the depot. Each row:
makespan, the lower bound (max of work / robots, serial depot, install chain), their
ratio, and planning time (wall clock, median of the repeats; the plan itself is deterministic).
Relay carrying (the default: no robot steps holding a member) for every team; the stowed model
(a robot walking with the member on its body) for the teams of ``--stowed``, labelled.

    nice python benchmarks/bench_assembly_sequence.py [--robots 1,2,3,4,6] [--stowed 1,2,4] [--repeats 3]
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
CORNER = 1


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--robots", default="1,2,3,4,6")
    ap.add_argument("--stowed", default="1,2,4", help="teams also planned with the stowed model ('' for none)")
    ap.add_argument("--solo", default="2,4", help="teams also planned as relays with solo installs allowed")
    ap.add_argument("--corner", default="1", help="teams also planned as relays from a rack at corner node 1")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    paper = tm.load_truss("paper")
    ids = [n for n in paper.node_ids.tolist() if n <= 12]
    start = Truss(np.array(ids), paper.xyz[paper.indices(ids)], name="paper_base")
    rows = []
    runs = [(int(x), "relay", DEPOT) for x in args.robots.split(",") if x]
    runs += [(int(x), "relay, solo allowed", DEPOT) for x in args.solo.split(",") if x]
    runs += [(int(x), "relay", CORNER) for x in args.corner.split(",") if x]
    runs += [(int(x), "stowed", DEPOT) for x in args.stowed.split(",") if x]
    for k, carry, dep in runs:
        times, plan = [], None
        opts = AssemblyOptions(carry=carry.split(",")[0], solo="allowed" if "solo" in carry else "alone")
        at = paper.xyz[paper.index(dep)]
        near = sorted((i for i in ids if i != dep),
                      key=lambda i: (round(float(np.linalg.norm(paper.xyz[paper.index(i)] - at)), 9), i))
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            plan = plan_assembly(AssemblyProblem(start, paper, Depot(dep), tuple(near[:k])), opts)
            times.append(time.perf_counter() - t0)
        assert plan is not None
        lb = plan.lower_bound
        chains = [len(i.relay) for i in plan.installs]
        row = {"robots": k, "carry": carry, "depot": dep, "starts": ",".join(map(str, near[:k])), "status": plan.status,
               "handovers": sum(max(0, c - 1) for c in chains), "longest_relay": max(chains, default=0),
               "ranges": None if plan.ranges is None else (plan.ranges.pick_m, plan.ranges.handover_m),
               "installed": len(plan.installs), "makespan_s": plan.makespan, "bound_s": lb["bound"],
               "work_s": lb["work"], "depot_s": lb["depot"], "chain_s": lb["chain"],
               "ratio": plan.makespan / lb["bound"] if lb["bound"] else float("nan"),
               "plan_s": statistics.median(times), "plan_s_min": min(times), "plan_s_max": max(times),
               "sipp_calls": plan.stats.get("sipp_calls", 0), "waits": plan.stats.get("waits", 0),
               "step_asides": plan.stats.get("step_asides", 0), "reason": plan.reason,
               "refused": "; ".join(f"{r['member'][0]}-{r['member'][1]}: {r['reason']}" for r in plan.refused)}
        rows.append(row)
        print({k: (round(v, 2) if isinstance(v, float) else v) for k, v in row.items()}, flush=True)
    ranges = next((r["ranges"] for r in rows if r["ranges"] is not None), (0.0, 0.0))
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
        "go in, 12 of them bringing the top ball heads. Depot: a rack at node 6 (the racked member 0.3 m above its",
        "centre). Default robot, its reach (1.545 m) for the step graph and the stand distance; pick 4 s, handover",
        "4 s, install 4 s stroke + 2 s seat + 1 s release. Relay: no robot steps while it holds a member (pick range",
        f"{ranges[0]:.3f} m stand to racked member, handover range {ranges[1]:.3f} m stand to stand, the calibrated",
        "defaults: docs/assembly-planning.md); a robot picks and installs a member alone only when it is the whole",
        "team (the site search solves a quarter of such lives, most relays of two), \"solo allowed\" lifts that.",
        "Stowed: the earlier model, a robot walking with the member stowed on its body; not executable by the",
        "shipped bipeds, kept for comparison. \"handovers (longest relay)\": handovers in the plan, most robots",
        "in one member's chain.",
        "",
        "| robots | carry | depot | starts | status | installed | handovers (longest relay) | makespan (s) "
        "| lower bound (s) "
        "| work / depot / chain bound (s) | makespan / bound | planning (s, median [min, max]) | SIPP calls | waits "
        "| step-asides |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        ho = f"{r['handovers']} ({r['longest_relay']})" if r["carry"].startswith("relay") else "-"
        lines.append(f"| {r['robots']} | {r['carry']} | {r['depot']} | {r['starts']} | {r['status']} | "
                     f"{r['installed']} | {ho} | "
                     f"{r['makespan_s']:.1f} | "
                     f"{r['bound_s']:.1f} | {r['work_s']:.1f} / {r['depot_s']:.1f} / {r['chain_s']:.1f} | "
                     f"{r['ratio']:.3f} | {r['plan_s']:.2f} [{r['plan_s_min']:.2f}, {r['plan_s_max']:.2f}] | "
                     f"{r['sipp_calls']} | {r['waits']} | {r['step_asides']} |")
    for r in rows:
        if r["status"] != "FOUND":
            lines.append(f"\n{r['robots']} robot(s), {r['carry']}, depot {r['depot']}: {r['status']}: {r['reason']}")
            if r["refused"]:
                lines.append(f"\nRefused ({len(r['refused'].split('; '))}): {r['refused']}")
    lines += ["", "The makespan is at route level (timed swings from the mission layer's duration model, fixed pick",
              "and seat times); see docs/assembly-planning.md for what the bound does and does not include."]
    atomic_write(RESULTS / "assembly_sequence.md", "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
