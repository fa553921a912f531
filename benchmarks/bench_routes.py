"""Exact route planning speed: the paper truss, generated trusses up to 10^6 nodes, a seeded sweep.

Run: python benchmarks/bench_routes.py [--quick]
Writes benchmarks/results/routes.md, routes_paper.csv and routes_large.csv. Each
large-truss case runs in its own subprocess so that its peak memory (ru_maxrss) is
its own; the plain KD-tree + CSR reference build runs in another, alternated with it.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
import timeit
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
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


def reference_build(truss) -> None:
    """The plain reference: cKDTree.query_pairs, pair lengths, a symmetric scipy CSR of the same entries."""
    from scipy.sparse import csr_matrix
    from scipy.spatial import cKDTree

    xyz = truss.xyz
    n = len(xyz)
    p = cKDTree(xyz).query_pairs(1.41, output_type="ndarray")
    d = xyz[p[:, 1]] - xyz[p[:, 0]]
    w = np.sqrt(np.einsum("ij,ij->i", d, d))
    m = csr_matrix((np.concatenate([w, w]), (np.concatenate([p[:, 0], p[:, 1]]), np.concatenate([p[:, 1], p[:, 0]]))),
                   shape=(n, n))
    m.sort_indices()


def timed(fn, repeats: int) -> list[float]:
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def large_case(bays: int, levels: int, reference: bool) -> dict:
    """One generated truss in its own process: the reference build alone, or the step graph and its queries."""
    from scipy.sparse.csgraph import dijkstra as scipy_dijkstra

    from trussmp.routing import make_query
    from trussmp.routing.exact import _astar_nodes

    t0 = time.perf_counter()
    truss = tm.triangular_prism(bays, bays, levels)
    gen = time.perf_counter() - t0
    cpu = time.process_time
    if reference:
        t1, c1 = time.perf_counter(), cpu()
        reference_build(truss)
        return {"ref_s": time.perf_counter() - t1, "ref_cpu_s": cpu() - c1,
                "peak_rss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20}
    t1, c1 = time.perf_counter(), cpu()
    g = tm.build_step_graph(truss, 0, 1.41)
    t2, c2 = time.perf_counter(), cpu()
    first = tm.plan_route(g, 1, truss.n_nodes, "astar")  # includes the connected components, computed on first use
    t3, c3 = time.perf_counter(), cpu()
    n = truss.n_nodes
    reps = 3
    astar = timed(lambda: tm.plan_route(g, 1, n, "astar"), reps)
    # what ranking costs: the same query with and without it, alternated, CPU time of each call
    tie_reps = 31 if n < 500_000 else 11
    query = make_query(g, 1, n)
    ranked, unranked, ranked_cpu, unranked_cpu = [], [], [], []
    for _ in range(tie_reps):
        for rank, walls, cpus in ((True, ranked, ranked_cpu), (False, unranked, unranked_cpu)):
            w0, k0 = time.perf_counter(), cpu()
            _astar_nodes(query, "astar", True, rank_ties=rank)
            cpus.append(cpu() - k0)
            walls.append(time.perf_counter() - w0)
    tie_ratio = spread([a / b - 1 for a, b in zip(ranked_cpu, unranked_cpu)])
    dij = timed(lambda: tm.plan_route(g, 1, n, "dijkstra"), reps)
    ref_dij = timed(lambda: scipy_dijkstra(g.csr, directed=True, indices=0), reps)
    d = tm.plan_route(g, 1, n, "dijkstra")
    assert d.nodes == first.nodes, "A* and Dijkstra disagree"
    med = statistics.median
    return {"nodes": n, "struts": truss.n_struts, "steps": g.n_steps, "gen_s": gen, "graph_s": t2 - t1,
            "graph_cpu_s": c2 - c1, "astar_first_s": t3 - t2, "astar_first_cpu_s": c3 - c2,
            "astar_median_s": med(astar), "astar_ranked_s": med(ranked),
            "astar_unranked_s": med(unranked), "astar_ranked_cpu_s": med(ranked_cpu),
            "astar_unranked_cpu_s": med(unranked_cpu), "tie_reps": tie_reps,
            "tie_overhead_cpu": med(ranked_cpu) / med(unranked_cpu) - 1,
            "tie_pair_q1": tie_ratio["q1"], "tie_pair_q3": tie_ratio["q3"],
            "dijkstra_s": med(dij), "scipy_dijkstra_s": med(ref_dij),
            "route_steps": first.steps, "tied_routes": first.extra.get("tied_routes", 1),
            "route_length_m": first.length, "expansions": first.expansions,
            "peak_rss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20}


def tie_cap(row: dict) -> int:
    """The tie count above which the exact planners stop ranking (see trussmp.routing.ties)."""
    from trussmp.routing.ties import TIE_BREAK_MAX_WORK

    return TIE_BREAK_MAX_WORK // (row["route_steps"] + 1) + 1


def subprocess_case(bays: int, levels: int, reference: bool) -> dict:
    cmd = [sys.executable, __file__, "--case", str(bays), str(levels)] + (["--reference"] if reference else [])
    out = subprocess.run(cmd, check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def sweep_speed(repeats: int, seeds: int) -> dict:
    """A seeded sweep (bench_seed's jobs) serially and on 2 worker processes, alternated in one run."""
    from bench_seed import PAPER, VARIANTS, Job, solve_job

    from trussmp.sweep import run_sweep

    jobs = [Job(PAPER, 9, 21, v, nc, nc, (), s) for nc in (10, 20, 30) for v in VARIANTS for s in range(seeds)]
    walls: dict[int, list[float]] = {1: [], 2: []}
    rows: dict[int, list] = {}
    for _ in range(repeats):
        for w in (1, 2):
            t0 = time.perf_counter()
            res = run_sweep(solve_job, jobs, workers=w)
            walls[w].append(time.perf_counter() - t0)
            rows[w] = [(tuple(r.nodes), r.length, r.index, r.extra.get("first_best_iteration")) for r, _ in res]
    s1, s2 = spread(walls[1]), spread(walls[2])
    ratios = [a / b for a, b in zip(walls[2], walls[1])]
    return {"jobs": len(jobs), "repeats": repeats, "w1": s1, "w2": s2, "ratio": spread(ratios),
            "identical": rows[1] == rows[2]}


def sweep_lines(sw: dict) -> list[str]:
    """The sweep section of a report: what ran, the two walls and their ratio."""
    return [f"{sw['jobs']} seeded runs (Table 3's four planner variants at Nc = N = 10, 20, 30, paper truss "
            f"9 -> 21, seeds 0..{sw['jobs'] // 12 - 1}) through `trussmp.sweep.run_sweep`, `workers=1` and "
            "`workers=2` "
            f"alternated {sw['repeats']} times in one run (the 2-worker time includes starting the pool). "
            f"Rows (route, length, Eq. 20 index, first-best iteration) identical: "
            f"**{'yes' if sw['identical'] else 'NO'}**.", "",
            "| workers | wall median (s) | min-max (s) |", "|---|---|---|",
            f"| 1 | {sw['w1']['median']:.2f} | {sw['w1']['min']:.2f}-{sw['w1']['max']:.2f} |",
            f"| 2 | {sw['w2']['median']:.2f} | {sw['w2']['min']:.2f}-{sw['w2']['max']:.2f} |", "",
            f"2 workers / 1 worker: median {sw['ratio']['median']:.2f} "
            f"(min-max {sw['ratio']['min']:.2f}-{sw['ratio']['max']:.2f}) on {os.cpu_count()} cores."]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--sizes", help="prisms to run as BAYSxLEVELS,... (default: all four)")
    ap.add_argument("--case", nargs=2, type=int, help=argparse.SUPPRESS)
    ap.add_argument("--reference", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--sweep-only", action="store_true",
                    help="run only the 1- against 2-worker sweep and write benchmarks/results/sweep_workers.md")
    ap.add_argument("--sweep-seeds", type=int, default=40,
                    help="seeds per sweep variant (12 jobs each; default 40: 480 jobs, ~4 s serially)")
    ap.add_argument("--sweep-repeats", type=int, default=5, help="alternated 1-/2-worker repeats (default 5)")
    args = ap.parse_args()
    if args.case:
        print(json.dumps(large_case(*args.case, args.reference)))
        return
    if args.sweep_only:
        load0 = os.getloadavg()[0]
        sw = sweep_speed(args.sweep_repeats, args.sweep_seeds)
        lines = ["# Seeded sweeps on 1 and 2 worker processes", "",
                 f"Machine: {machine()}. {versions('numpy', 'scipy')}. 1-minute load average {load0:.1f} at the "
                 f"start, {os.getloadavg()[0]:.1f} at the end.",
                 f"Command: `python benchmarks/bench_routes.py --sweep-only --sweep-seeds {args.sweep_seeds} "
                 f"--sweep-repeats {args.sweep_repeats}`.", "", *sweep_lines(sw)]
        atomic_write(RESULTS / "sweep_workers.md", "\n".join(lines) + "\n")
        print("\n".join(lines))
        return
    rows = paper_queries(5 if args.quick else 15)
    sizes = [(100, 2), (300, 2)] if args.quick else [(100, 2), (300, 2), (707, 2), (224, 20)]
    if args.sizes:
        sizes = [tuple(map(int, s.split("x"))) for s in args.sizes.split(",")]
    load_start = os.getloadavg()[0]
    big = []
    for bays, levels in sizes:
        runs, refs = [], []
        for _ in range(1 if args.quick else 3):  # alternated, so that load drifts hit both alike
            runs.append(subprocess_case(bays, levels, False))
            refs.append(subprocess_case(bays, levels, True))
        row = runs[0] | {"runs": len(runs), "case": f"prism {bays}x{bays}x{levels}"}
        for key in ("gen_s", "graph_s", "graph_cpu_s", "astar_first_s", "astar_first_cpu_s", "astar_median_s",
                    "astar_ranked_s", "astar_unranked_s", "astar_ranked_cpu_s", "astar_unranked_cpu_s",
                    "tie_overhead_cpu", "tie_pair_q1", "tie_pair_q3",
                    "dijkstra_s", "scipy_dijkstra_s", "peak_rss_gb"):
            row[key] = statistics.median(x[key] for x in runs)
        row["ref_s"] = statistics.median(x["ref_s"] for x in refs)
        row["ref_cpu_s"] = statistics.median(x["ref_cpu_s"] for x in refs)
        row["build_cpu_ratio"] = statistics.median(r["graph_cpu_s"] / f["ref_cpu_s"] for r, f in zip(runs, refs))
        row["ref_peak_rss_gb"] = statistics.median(x["peak_rss_gb"] for x in refs)
        build_ratio = [r["graph_s"] / f["ref_s"] for r, f in zip(runs, refs)]
        row["build_ratio"] = statistics.median(build_ratio)
        row["build_ratio_min"], row["build_ratio_max"] = min(build_ratio), max(build_ratio)
        row["graph_s_min"], row["graph_s_max"] = min(x["graph_s"] for x in runs), max(x["graph_s"] for x in runs)
        row["ref_s_min"], row["ref_s_max"] = min(x["ref_s"] for x in refs), max(x["ref_s"] for x in refs)
        row["dijkstra_ratio"] = statistics.median(x["dijkstra_s"] / x["scipy_dijkstra_s"] for x in runs)
        row["tie_overhead"] = statistics.median(x["astar_ranked_s"] / x["astar_unranked_s"] - 1 for x in runs)
        row["tie_overhead_cpu_min"] = min(x["tie_overhead_cpu"] for x in runs)
        row["tie_overhead_cpu_max"] = max(x["tie_overhead_cpu"] for x in runs)
        big.append(row)
    sw = sweep_speed(3 if args.quick else args.sweep_repeats, 2 if args.quick else args.sweep_seeds)
    write_csv(RESULTS / "routes_paper.csv", rows)
    write_csv(RESULTS / "routes_large.csv", big)
    lines = ["# Exact route planning speed", "",
             f"Machine: {machine()}. {versions('numpy', 'scipy')}. The machine was shared with other work "
             f"while this ran (1-minute load average {load_start:.1f} at the start, "
             f"{os.getloadavg()[0]:.1f} at the end), so absolute times are "
             "inflated and noisy; compare the ratios, each measured against its reference in the same run.",
             f"Command: `python benchmarks/bench_routes.py{' --quick' if args.quick else ''}"
             f"{' --sizes ' + args.sizes if args.sizes else ''}`. "
             "Deterministic inputs (no seeds involved, except the sweep's seeds 0..n-1).", "",
             "## Paper truss, 9 -> 21, reach (0, 1.41] m: time per query in-process (us)", "",
             "Each repeat times 200 queries; the table gives median [q1, q3] and min-max over repeats.", "",
             "| planner | objective | route | length (mm) | median | q1-q3 | min-max |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['planner']} | {r['objective']} | {r['route']} | {r['length_mm']:.2f} | "
                     f"{r['median_us']:.1f} | {r['q1_us']:.1f}-{r['q3_us']:.1f} | "
                     f"{r['min_us']:.1f}-{r['max_us']:.1f} |")
    lines += ["", "## Generated triangular-prism trusses, reach (0, 1.41] m, corner to corner (node 1 -> last)", "",
              "Each truss runs in fresh subprocesses, alternately the trussmp one and the reference one, "
              f"{big[0]['runs']} time(s) each; the table gives medians (min-max where it matters).",
              "step graph = `build_step_graph` (KD-tree pairs, lengths, CSR, edge map). reference = plain "
              "`cKDTree.query_pairs` + pair lengths + a symmetric scipy CSR of the same entries, in its own "
              "process. A* first = the first `plan_route` after the build (includes the connected components, "
              "computed on first use); A* = median of 3 later queries. Peak memory: the trussmp subprocess's "
              "maximum resident set size (it builds nothing planner-side beyond arrays of the node count).", "",
              "CPU = the process's CPU time (`time.process_time`) for the same span: less sensitive than wall "
              "time to the other work on the machine.", "",
              "| truss | nodes | steps | step graph (s) | reference (s) | build / reference | "
              "build / reference, CPU | A* first (s) | A* first, CPU (s) | A* (s) | route steps | expansions | "
              "peak memory (GB) |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for b in big:
        lines.append(f"| {b['case']} | {b['nodes']:,} | {b['steps']:,} | {b['graph_s']:.2f} "
                     f"({b['graph_s_min']:.2f}-{b['graph_s_max']:.2f}) | {b['ref_s']:.2f} "
                     f"({b['ref_s_min']:.2f}-{b['ref_s_max']:.2f}) | {b['build_ratio']:.2f} "
                     f"({b['build_ratio_min']:.2f}-{b['build_ratio_max']:.2f}) | {b['build_cpu_ratio']:.2f} | "
                     f"{b['astar_first_s']:.3f} | {b['astar_first_cpu_s']:.3f} | "
                     f"{b['astar_median_s']:.3f} | {b['route_steps']} | {b['expansions']:,} | "
                     f"{b['peak_rss_gb']:.2f} |")
    lines += ["", "### Dijkstra against scipy, and what ranking equal-cost routes costs", "",
              "Dijkstra = `plan_route(..., \"dijkstra\")` (scipy's single-source distance field, then the exact "
              "tie pass on the shortest-path DAG, validation and result); scipy = "
              "`scipy.sparse.csgraph.dijkstra(graph.csr, indices=start)` alone, same process. A* ranked / "
              "unranked: the same search with the Eq. 20 tie ranking (plateau drained, no parents kept, tie "
              "DAG read from the closed nodes' rows in array passes, ranked), and stopping at the goal with "
              "whichever tied route it "
              f"met first; the two alternate on one query object in each process ({big[0]['tie_reps']} pairs "
              "at up to 181k nodes, 11 at 1M). Overhead = median ranked CPU time / median unranked CPU time - 1 "
              "(median over the processes, min-max over them); q1-q3 = quartiles of the per-pair ratio in the "
              "first process; wall = the same from wall-clock medians.", "",
              "| truss | Dijkstra (s) | scipy (s) | Dijkstra / scipy | A* ranked, CPU (s) | A* unranked, CPU (s) | "
              "ranking overhead, CPU | min-max | per-pair q1-q3 | overhead, wall | tied routes |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for b in big:
        lines.append(f"| {b['case']} | {b['dijkstra_s']:.3f} | {b['scipy_dijkstra_s']:.3f} | "
                     f"{b['dijkstra_ratio']:.2f} | {b['astar_ranked_cpu_s']:.4f} | {b['astar_unranked_cpu_s']:.4f} | "
                     f"{b['tie_overhead_cpu'] * 100:+.1f} % | {b['tie_overhead_cpu_min'] * 100:+.1f} to "
                     f"{b['tie_overhead_cpu_max'] * 100:+.1f} % | {b['tie_pair_q1'] * 100:+.0f} to "
                     f"{b['tie_pair_q3'] * 100:+.0f} % | {b['tie_overhead'] * 100:+.0f} % | {b['tied_routes']}"
                     f"{' (cap)' if b['tied_routes'] >= tie_cap(b) else ''} |")
    lines += ["", "tied routes = the count the tie pass saw, capped at TIE_BREAK_MAX_WORK / route nodes + 1; at the "
              "cap (too many ties to rank by Eq. 20) the route is the one through the smallest-id tied "
              "predecessors, so that row's overhead is the plateau drain, the tie DAG and the counting alone."]
    if args.sizes:
        lines += ["", f"Prisms run: {args.sizes} (BAYSxLEVELS); the others of the full list were left out of this run."]
    lines += ["", "## A seeded sweep on 1 and 2 worker processes", "", *sweep_lines(sw)]
    atomic_write(RESULTS / "routes.md", "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
