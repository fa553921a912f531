"""Exact route planning speed: A* on the paper truss, and a 10^6-node generated truss.

Run: python benchmarks/bench_routes.py [--quick]
Writes benchmarks/results/routes.md and routes.csv. Each large-truss case runs in
its own subprocess so that its peak memory (ru_maxrss) is its own.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
import timeit
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import RESULTS, atomic_write, machine, spread, versions, write_csv

import trussmp as tm


def paper_queries(repeats: int) -> list[dict]:
    g = tm.build_step_graph(tm.load_truss("paper"), 0, 1.41)
    rows = []
    for planner in ("astar", "dijkstra"):
        for objective in ("length", "steps", "turns"):
            tm.plan_route(g, 9, 21, planner, objective=objective)
            number = 200
            runs = [timeit.timeit(lambda p=planner, o=objective: tm.plan_route(g, 9, 21, p, objective=o), number=number)
                    / number * 1e6 for _ in range(repeats)]
            r = tm.plan_route(g, 9, 21, planner, objective=objective)
            s = spread(runs)
            rows.append({"case": "paper 9->21", "planner": planner, "objective": objective,
                         "route": "-".join(map(str, r.nodes)), "length_mm": round(r.length * 1000, 2),
                         "median_us": round(s["median"], 1), "q1_us": round(s["q1"], 1), "q3_us": round(s["q3"], 1),
                         "min_us": round(s["min"], 1), "max_us": round(s["max"], 1), "repeats": repeats})
    return rows


def large_case(bays: int, levels: int) -> dict:
    """One generated truss: generation, step graph, one corner-to-corner A* query (run in a subprocess)."""
    t0 = time.perf_counter()
    truss = tm.triangular_prism(bays, bays, levels)
    t1 = time.perf_counter()
    g = tm.build_step_graph(truss, 0, 1.41)
    g.adjacency_lists  # noqa: B018  (planner-side lists, built once per graph)
    g.components  # noqa: B018
    t2 = time.perf_counter()
    q = []
    r = None
    for _ in range(3):
        t3 = time.perf_counter()
        r = tm.plan_route(g, 1, truss.n_nodes, "astar")
        q.append(time.perf_counter() - t3)
    return {"nodes": truss.n_nodes, "struts": truss.n_struts, "steps": g.n_steps, "gen_s": t1 - t0,
            "graph_s": t2 - t1, "astar_first_s": q[0], "astar_median_s": sorted(q)[1], "route_steps": r.steps,
            "route_length_m": r.length, "expansions": r.expansions,
            "peak_rss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--case", nargs=2, type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.case:
        print(json.dumps(large_case(*args.case)))
        return
    rows = paper_queries(5 if args.quick else 15)
    sizes = [(100, 2), (300, 2)] if args.quick else [(100, 2), (300, 2), (707, 2), (224, 20)]
    big = []
    for bays, levels in sizes:
        runs = []
        for _ in range(1 if args.quick or bays * bays * levels > 400_000 else 3):
            out = subprocess.run([sys.executable, __file__, "--case", str(bays), str(levels)],
                                 check=True, capture_output=True, text=True)
            runs.append(json.loads(out.stdout))
        row = runs[0] | {"runs": len(runs), "case": f"prism {bays}x{bays}x{levels}"}
        if len(runs) > 1:
            for key in ("gen_s", "graph_s", "astar_median_s"):
                row[key] = sorted(x[key] for x in runs)[len(runs) // 2]
        big.append(row)
    write_csv(RESULTS / "routes_paper.csv", rows)
    write_csv(RESULTS / "routes_large.csv", big)
    lines = ["# Exact route planning speed", "",
             f"Machine: {machine()}. {versions('numpy', 'scipy')}.",
             "Command: `python benchmarks/bench_routes.py`. Deterministic inputs (no seeds involved).", "",
             "## Paper truss, 9 -> 21, reach (0, 1.41] m: time per query in-process (us)", "",
             "Each repeat times 200 queries; the table gives median [q1, q3] and min-max over repeats.", "",
             "| planner | objective | route | length (mm) | median | q1-q3 | min-max |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['planner']} | {r['objective']} | {r['route']} | {r['length_mm']:.2f} | "
                     f"{r['median_us']:.1f} | {r['q1_us']:.1f}-{r['q3_us']:.1f} | "
                     f"{r['min_us']:.1f}-{r['max_us']:.1f} |")
    lines += ["", "## Generated triangular-prism trusses, reach (0, 1.41] m, A* corner to corner (node 1 -> last)", "",
              "generation = building the Truss (nodes, struts, validation); step graph = KD-tree pairs, CSR,",
              "planner-side adjacency lists and connected components. A* time: median of 3 queries in one",
              "process (the first query includes building the heuristic's coordinate list). Peak memory is the",
              "subprocess's maximum resident set size.", "",
              "| truss | nodes | struts | steps | generation (s) | step graph (s) | A* first (s) | A* median (s) | "
              "route steps | expansions | peak memory (GB) |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for b in big:
        lines.append(f"| {b['case']} | {b['nodes']:,} | {b['struts']:,} | {b['steps']:,} | {b['gen_s']:.2f} | "
                     f"{b['graph_s']:.2f} | {b['astar_first_s']:.2f} | {b['astar_median_s']:.2f} | "
                     f"{b['route_steps']} | {b['expansions']:,} | {b['peak_rss_gb']:.2f} |")
    atomic_write(RESULTS / "routes.md", "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
