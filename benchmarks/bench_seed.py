"""Reproduce the seed paper's Tables 3-4 and Figs. 10, 12, and go beyond them on large trusses.

    python benchmarks/bench_seed.py [--quick] [--out benchmarks/results] [--workers N | --dask ADDRESS]

Writes seed_results.md and seed_table3.csv, seed_table4.csv, seed_fig10.csv,
seed_fig12.csv, seed_ablation.csv, seed_large.csv (atomically: temp file + rename).
The seeded runs (Tables 3-4, Figs. 10 and 12, the large trusses, the ablation) are
jobs mapped by ``trussmp.sweep.run_sweep``: serially, on ``--workers N`` processes or
on a Dask cluster (``--dask ADDRESS``); every job carries its seed, so the results are
the same whichever way they run (only the wall-clock columns differ).
"""

from __future__ import annotations

import argparse
import csv
import io
import logging
import math
import os
import platform
import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _common import atomic_write

from trussmp import (
    ACOOptions,
    FusionOptions,
    GSAOptions,
    build_step_graph,
    load_truss,
    plan_route,
    run_sweep,
    triangular_prism,
    worker_cache,
)

log = logging.getLogger("bench_seed")

START, GOAL = 9, 21
REACH = (0.0, 1.41)
#: a route within 0.01 mm of the optimum counts as optimal (4509.90 mm, as printed to 0.01 mm)
HIT_TOL_M = 1e-5

#: the seed's Table 3: Nc = N -> planner -> (mean, SD, min, max length mm, mean time s)
PAPER_TABLE3 = {
    5: {"aco": (4918.000, 44.324, 4830.000, 5006.000, 1.203),
        "fusion-aco": (4720.739, 8.865, 4705.235, 4735.523, 1.542)},
    10: {"aco": (4885.000, 34.214, 4805.000, 4965.000, 5.213),
         "fusion-aco": (4502.921, 0.527, 4502.546, 4503.297, 5.429)},
    15: {"aco": (4795.000, 0.000, 4795.000, 4795.000, 13.381),
         "fusion-aco": (4537.322, 0.660, 4536.218, 4538.426, 13.587)},
    20: {"aco": (4807.626, 2.216, 4785.210, 4830.041, 26.348),
         "fusion-aco": (4534.711, 0.357, 4534.249, 4535.172, 26.421)},
    25: {"aco": (4796.187, 0.000, 4795.163, 4797.210, 44.826),
         "fusion-aco": (4504.394, 1.076, 4503.845, 4504.943, 44.922)},
    30: {"aco": (4795.000, 0.000, 4795.000, 4795.000, 56.752),
         "fusion-aco": (4503.285, 0.527, 4502.284, 4503.286, 56.841)},
}
#: the seed's Table 4 (ACO at Nc = N = 15, N-ACO at 10, as the text compares them)
PAPER_TABLE4 = {"aco": {"nc": 15, "length": 4795.000, "time": 13.381, "first_best": 15, "converged": 30},
                "fusion-aco": {"nc": 10, "length": 4502.546, "time": 5.429, "first_best": 10, "converged": 30}}


@dataclass(frozen=True)
class Variant:
    label: str
    planner: str
    kind: str  # which options class

    def options(self, n: int, nc: int, **kw: Any) -> Any:
        if self.kind == "aco":
            return ACOOptions(ants=n, iterations=nc, **kw)
        if self.kind == "aco-goal":
            return ACOOptions(ants=n, iterations=nc, heuristic="goal", **kw)
        if self.kind == "gsa":
            return GSAOptions(agents=n, iterations=nc, **kw)
        return FusionOptions(ants=n, iterations=nc, **kw)


VARIANTS = [Variant("ACO (eta = 1/d_ij)", "aco", "aco"), Variant("ACO, goal-directed eta", "aco", "aco-goal"),
            Variant("GSA alone", "gsa", "gsa"), Variant("fusion-ACO (N-ACO)", "fusion-aco", "fusion")]


def machine() -> dict[str, str]:
    from _common import cpu_model

    return {"cpu": cpu_model(), "cores": str(os.cpu_count()), "python": platform.python_version(),
            "numpy": np.__version__, "platform": platform.platform()}


def run(graph, s, e, v: Variant, opts, seed: int) -> tuple[Any, float]:
    t0 = time.perf_counter()
    r = plan_route(graph, s, e, v.planner, options=opts, rng=seed)
    return r, time.perf_counter() - t0


PAPER = ("paper",)
#: how the seeded jobs run: set by main (--workers, --dask)
SWEEP: dict[str, Any] = {"workers": 1, "dask": None}


@dataclass(frozen=True)
class Job:
    """One seeded planner run: which graph (a spec every worker rebuilds and caches), query, variant, options."""

    graph: tuple
    start: int
    goal: int
    variant: Variant
    n: int
    nc: int
    kw: tuple = ()
    seed: int = 0


def graph_of(spec: tuple):
    """The step graph of a spec, built once per process: ("paper",) or ("large", bx, by, lv, seed)."""
    if spec[0] == "paper":
        return worker_cache(spec, lambda: build_step_graph(load_truss("paper"), *REACH))
    return worker_cache(spec, lambda: large_case(*spec[1:4], 0, spec[4])[1])


def solve_job(job: Job) -> tuple[Any, float]:
    """Run one job: (RouteResult, seconds)."""
    opts = job.variant.options(job.n, job.nc, **dict(job.kw))
    return run(graph_of(job.graph), job.start, job.goal, job.variant, opts, job.seed)


def sweep(jobs: list[Job]) -> list[tuple[Any, float]]:
    return run_sweep(solve_job, jobs, workers=SWEEP["workers"], dask=SWEEP["dask"])


def stats(xs: list[float]) -> tuple[float, float, float, float, float]:
    """mean, SD (sample), min, max, median."""
    sd = statistics.stdev(xs) if len(xs) > 1 else 0.0
    return statistics.fmean(xs), sd, min(xs), max(xs), statistics.median(xs)


def to_csv(rows: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def md_table(rows: list[dict[str, Any]], cols: list[str] | None = None) -> str:
    cols = cols or list(rows[0])

    def fmt(x: Any) -> str:
        if isinstance(x, float):
            return "-" if math.isnan(x) else f"{x:.4g}" if abs(x) < 1 else f"{x:.3f}" if abs(x) < 1e4 else f"{x:.0f}"
        return "-" if x is None else str(x)

    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(fmt(r[c]) for c in cols) + " |" for r in rows]
    return "\n".join(lines)


# --- Table 3 and 4 -----------------------------------------------------------------------------------------------

def table3(graph, seeds: list[int]) -> tuple[list[dict[str, Any]], dict[tuple[str, int], list[Any]]]:
    plan_route(graph, START, GOAL, "astar")  # the first call fills the graph's caches
    opt = plan_route(graph, START, GOAL, "astar")
    rows = [{"nc_n": "-", "method": "A* (exact)", "mean_mm": opt.length * 1000, "sd_mm": 0.0,
             "min_mm": opt.length * 1000, "max_mm": opt.length * 1000, "hit_optimum": "1/1",
             "t_mean_s": opt.time_s, "t_sd_s": 0.0, "t_min_s": opt.time_s, "t_max_s": opt.time_s,
             "t_median_s": opt.time_s, "paper_mean_mm": None, "paper_sd_mm": None, "paper_min_mm": None,
             "paper_max_mm": None, "paper_t_mean_s": None}]
    runs: dict[tuple[str, int], list[Any]] = {}
    for v in VARIANTS:  # warm up imports and caches
        run(graph, START, GOAL, v, v.options(2, 2), 0)
    ncs = (5, 10, 15, 20, 25, 30)
    jobs = [Job(PAPER, START, GOAL, v, nc, nc, (), s) for nc in ncs for v in VARIANTS for s in seeds]
    done = iter(sweep(jobs))
    for nc in ncs:
        for v in VARIANTS:
            res = [next(done) for _ in seeds]
            runs[(v.kind, nc)] = res
            ls = [r.length * 1000 for r, _ in res]
            ts = [t for _, t in res]
            lm, lsd, lmin, lmax, _ = stats(ls)
            tm, tsd, tmin, tmax, tmed = stats(ts)
            paper = PAPER_TABLE3[nc].get(v.planner) if v.kind in ("aco", "fusion") else None
            hits = sum(x / 1000 - opt.length < HIT_TOL_M for x in ls)
            rows.append({"nc_n": nc, "method": v.label, "mean_mm": lm, "sd_mm": lsd, "min_mm": lmin, "max_mm": lmax,
                         "hit_optimum": f"{hits}/{len(ls)}", "t_mean_s": tm, "t_sd_s": tsd, "t_min_s": tmin,
                         "t_max_s": tmax, "t_median_s": tmed,
                         "paper_mean_mm": paper[0] if paper else None, "paper_sd_mm": paper[1] if paper else None,
                         "paper_min_mm": paper[2] if paper else None, "paper_max_mm": paper[3] if paper else None,
                         "paper_t_mean_s": paper[4] if paper else None})
            log.info("table 3: Nc=N=%d %-24s mean %.2f mm, median %.2f ms", nc, v.label, lm, tmed * 1000)
    return rows, runs


def table4(runs: dict[tuple[str, int], list[Any]]) -> list[dict[str, Any]]:
    rows = []
    for v in VARIANTS:
        for nc in (10, 15, 30):
            res = runs[(v.kind, nc)]
            fb = [r.extra["first_best_iteration"] for r, _ in res]
            cv = [r.extra["converged_iteration"] for r, _ in res]
            cvv = [c for c in cv if c is not None]
            paper = PAPER_TABLE4.get(v.planner) if v.kind in ("aco", "fusion") else None
            paper = paper if paper and paper["nc"] == nc else None
            rows.append({
                "method": v.label, "nc_n": nc,
                "shortest_mm": min(r.length for r, _ in res) * 1000,
                "mean_mm": statistics.fmean(r.length for r, _ in res) * 1000,
                "first_best_iter_mean": statistics.fmean(fb), "first_best_iter_median": statistics.median(fb),
                "all_agree_runs": f"{len(cvv)}/{len(cv)}",
                "all_agree_iter_median": statistics.median(cvv) if cvv else None,
                "t_median_s": statistics.median(t for _, t in res),
                "paper_shortest_mm": paper["length"] if paper else None,
                "paper_first_best": paper["first_best"] if paper else None,
                "paper_all_agree": paper["converged"] if paper else None,
                "paper_time_s": paper["time"] if paper else None,
            })
    return rows


# --- Fig. 10, Fig. 12, ablation --------------------------------------------------------------------------------------

def fig10(graph, seeds: list[int], step: float) -> list[dict[str, Any]]:
    grid = np.round(np.arange(1.0, 6.0 + 1e-9, step), 3)
    rows = []
    cells = [(v, float(a), float(b)) for v in (VARIANTS[0], VARIANTS[3]) for a in grid for b in grid]
    jobs = [Job(PAPER, START, GOAL, v, 10, 10, (("alpha", a), ("beta", b)), s) for v, a, b in cells for s in seeds]
    done = iter(sweep(jobs))
    for v, a, b in cells:
        res = [next(done)[0] for _ in seeds]
        rows.append({"planner": v.planner, "alpha": a, "beta": b, "beta_over_alpha": b / a,
                     "mean_index": statistics.fmean(r.index for r in res),
                     "mean_length_mm": statistics.fmean(r.length for r in res) * 1000, "seeds": len(seeds)})
    log.info("fig 10: %d cells done", len(cells))
    return rows


def fig10_summary(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    out = []
    bins = [(0, 0.5), (0.5, 1), (1, 2), (2, 3), (3, 4), (4, 5), (5, 6.01)]
    for lo, hi in bins:
        row: dict[str, Any] = {"beta/alpha": f"[{lo}, {hi if hi < 6 else 6}]"}
        for p in ("aco", "fusion-aco"):
            sel = [r["mean_index"] for r in rows if r["planner"] == p and lo <= r["beta_over_alpha"] < hi]
            row[f"{p} mean index"] = statistics.fmean(sel) if sel else float("nan")
        out.append(row)
    return out


def fig12(graph, seeds: list[int], nc: int) -> list[dict[str, Any]]:
    rows = []
    variants = (VARIANTS[0], VARIANTS[3])
    done = iter(sweep([Job(PAPER, START, GOAL, v, nc, nc, (), s) for v in variants for s in seeds]))
    for v in variants:
        res = [next(done)[0] for _ in seeds]
        for it in range(nc):
            hs = [r.history[it] for r in res]
            rows.append({"planner": v.planner, "iteration": it + 1,
                         "seed0_best_mm": hs[0]["best_cost"] * 1000, "seed0_mean_mm": hs[0]["mean_cost"] * 1000,
                         "mean_best_mm": statistics.fmean(h["best_cost"] for h in hs) * 1000,
                         "mean_mean_mm": statistics.fmean(h["mean_cost"] for h in hs) * 1000,
                         "mean_best_so_far_mm": statistics.fmean(h["best_so_far"] for h in hs) * 1000,
                         "seeds": len(seeds)})
    return rows


ABLATIONS: list[tuple[str, dict[str, Any]]] = [
    ("defaults (Q target, xi Nc/Ncmax, deposit Eq. 18, GSA seed, layered)", {}),
    ("Eq. 7 as printed (Q step term)", {"q_reading": "step"}),
    ("Eq. 11 as printed (xi0 + (1-xi0) Ncmax/Nc)", {"xi_schedule": "printed"}),
    ("Eq. 18 as printed (tau_G + (1-rho) tau on best route)", {"pheromone_rule": "printed"}),
    ("Eq. 15 as printed (GSA masses)", {"mass_rule": "printed"}),
    ("no GSA seeding", {"gsa_iterations": 0}),
    ("no layered window", {"layered": False}),
    ("no GSA, no window", {"gsa_iterations": 0, "layered": False}),
    ("Nc_max = Nc (schedules reach 1)", {"nc_max": None}),
]


def ablation(cases: list[tuple[str, tuple, int, int, float]], seeds: list[int]) -> list[dict[str, Any]]:
    """``cases``: (label, graph spec, start, goal, optimal length)."""
    rows = []
    v = VARIANTS[3]
    jobs = [Job(spec, s, e, v, 10, 10, tuple(kw.items()), sd)
            for _, spec, s, e, _ in cases for _, kw in ABLATIONS for sd in seeds]
    done = iter(sweep(jobs))
    for case, _, _, _, opt_len in cases:
        for label, _ in ABLATIONS:
            res = [next(done) for _ in seeds]
            gaps = [(r.length / opt_len - 1) * 100 for r, _ in res]
            hits = sum(r.length - opt_len < HIT_TOL_M for r, _ in res)
            rows.append({"case": case, "variant": label, "mean_gap_pct": statistics.fmean(gaps),
                         "max_gap_pct": max(gaps), "hit_optimum": f"{hits}/{len(gaps)}",
                         "t_median_ms": statistics.median(t for _, t in res) * 1000})
        log.info("ablation: %s done", case)
    return rows


# --- beyond the paper ----------------------------------------------------------------------------------------------

def large_case(bx: int, by: int, lv: int, n_pairs: int, seed: int):
    t = triangular_prism(bx, by, lv)
    rng = np.random.default_rng(seed)
    blocked = set(rng.choice(t.node_ids, t.n_nodes // 10, replace=False).tolist())
    g = build_step_graph(t.with_blocked(blocked), *REACH)
    comp = g.components
    free = np.flatnonzero(g.usable)
    main = np.bincount(comp[free]).argmax()
    cand = free[comp[free] == main]
    pairs = []
    span = float(np.linalg.norm(g.xyz.max(axis=0) - g.xyz.min(axis=0)))
    while len(pairs) < n_pairs:  # far-apart pairs in the main component
        a, b = rng.choice(cand, 2, replace=False)
        if np.linalg.norm(g.xyz[a] - g.xyz[b]) > 0.5 * span:
            pairs.append((int(t.node_ids[a]), int(t.node_ids[b])))
    return t, g, pairs, len(blocked)


def large(sizes: list[tuple[int, int, int]], n_pairs: int, seeds: list[int]) -> tuple[list[dict[str, Any]], list]:
    rows = []
    cases = []
    for bx, by, lv in sizes:
        spec = ("large", bx, by, lv, 2024 + bx)
        t, g, pairs, nb = large_case(bx, by, lv, n_pairs, seed=spec[4])
        worker_cache(spec, lambda g=g: g)  # this process has it already
        exact = {p: plan_route(g, *p, "astar") for p in pairs}
        cases.append((f"prism {bx}x{by}x{lv}, pair {pairs[0]}", spec, *pairs[0], exact[pairs[0]].length))
        t_exact = [r.time_s for r in exact.values()]
        rows.append({"truss": f"prism_{bx}x{by}x{lv}", "nodes": t.n_nodes, "blocked": nb, "steps": g.n_steps,
                     "planner": "A* (exact)", "runs": len(pairs), "found": f"{len(pairs)}/{len(pairs)}",
                     "gap_mean_pct": 0.0, "gap_median_pct": 0.0, "gap_max_pct": 0.0, "hit_optimum": "-",
                     "t_median_s": statistics.median(t_exact), "t_max_s": max(t_exact)})
        done = iter(sweep([Job(spec, *p, v, 10, 10, (), sd) for v in VARIANTS for p in pairs for sd in seeds]))
        for v in VARIANTS:
            gaps, ts, found, hits = [], [], 0, 0
            for p in pairs:
                for _ in seeds:
                    r, dt = next(done)
                    ts.append(dt)
                    if r.found:
                        found += 1
                        gaps.append((r.length / exact[p].length - 1) * 100)
                        hits += r.length - exact[p].length < HIT_TOL_M
            rows.append({"truss": f"prism_{bx}x{by}x{lv}", "nodes": t.n_nodes, "blocked": nb, "steps": g.n_steps,
                         "planner": v.label, "runs": len(ts), "found": f"{found}/{len(ts)}",
                         "gap_mean_pct": statistics.fmean(gaps), "gap_median_pct": statistics.median(gaps),
                         "gap_max_pct": max(gaps), "hit_optimum": f"{hits}/{len(gaps)}",
                         "t_median_s": statistics.median(ts), "t_max_s": max(ts)})
            log.info("large: %s %s gap %.2f %%", t.name, v.label, statistics.fmean(gaps))
    return rows, cases


def speed(graph, repeats: int) -> list[dict[str, Any]]:
    rows = []
    for v in VARIANTS:
        ts = [run(graph, START, GOAL, v, v.options(10, 10), s)[1] for s in range(repeats)]
        rows.append({"planner": v.label, "runs": repeats, "median_ms": statistics.median(ts) * 1000,
                     "mean_ms": statistics.fmean(ts) * 1000, "max_ms": max(ts) * 1000})
    return rows


def figures(out: Path, graph, f12: list[dict[str, Any]]) -> None:
    """Figs. 10, 11 and 12 next to the tables (needs the ``plot`` extra)."""
    try:
        from trussmp import plot_convergence, plot_routes, plot_sweep, read_sweep_csv
    except ImportError as exc:  # matplotlib missing
        logging.warning("no figures: %s", exc)
        return
    plot_sweep(read_sweep_csv(out / "seed_fig10.csv"), out / "seed_fig10.png")
    hist: dict[str, list[dict[str, float]]] = {}
    for r in f12:
        hist.setdefault(r["planner"], []).append(
            {"iteration": r["iteration"], "best_cost": r["mean_best_mm"] / 1000,
             "mean_cost": r["mean_mean_mm"] / 1000, "best_so_far": r["mean_best_so_far_mm"] / 1000})
    plot_convergence(hist, out / "seed_fig12.png", title="Fig. 12: mean over seeds, paper truss 9 -> 21")
    routes = {name: plan_route(graph, START, GOAL, name, rng=1).nodes for name in ("astar", "aco", "fusion-aco")}
    plot_routes(graph.truss, routes, out / "seed_fig11.png")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="few seeds and a coarse Fig. 10 grid (about a minute)")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results")
    ap.add_argument("--workers", type=int, default=1, help="worker processes for the seeded runs (default 1)")
    ap.add_argument("--dask", metavar="ADDRESS", help="run the seeded runs on this Dask scheduler instead")
    args = ap.parse_args(argv)
    if args.workers < 1:
        ap.error("--workers: must be a positive integer")
    SWEEP.update(workers=args.workers, dask=args.dask)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    t_start = time.perf_counter()
    seeds = list(range(5 if args.quick else 30))
    fig10_seeds = list(range(2 if args.quick else 8))
    large_seeds = list(range(2 if args.quick else 5))
    graph = graph_of(PAPER)

    t3, runs = table3(graph, seeds)
    t4 = table4(runs)
    sp = speed(graph, 30 if args.quick else 200)
    f10 = fig10(graph, fig10_seeds, 1.0 if args.quick else 0.2)
    f12 = fig12(graph, seeds, 30)
    sizes = [(10, 12, 4), (20, 24, 10)]
    lg, cases = large(sizes, 3 if args.quick else 5, large_seeds)
    opt_paper = plan_route(graph, START, GOAL, "astar").length
    ab = ablation([("paper truss 9 -> 21", PAPER, START, GOAL, opt_paper), *cases], seeds)

    out = args.out
    for name, rows in (("table3", t3), ("table4", t4), ("fig10", f10), ("fig12", f12), ("large", lg),
                       ("ablation", ab), ("speed", sp)):
        atomic_write(out / f"seed_{name}.csv", to_csv(rows))
    figures(out, graph, f12)
    m = machine()
    best10 = {p: min((r for r in f10 if r["planner"] == p), key=lambda r: r["mean_index"])
              for p in ("aco", "fusion-aco")}
    md = [
        "# The seed paper's experiments, re-run",
        "",
        f"Generated by `python benchmarks/bench_seed.py{' --quick' if args.quick else ''}` in "
        f"{time.perf_counter() - t_start:.0f} s. Machine: {m['cpu']}, {m['cores']} cores; Python {m['python']}, "
        f"numpy {m['numpy']}; {m['platform']}.",
        f"Seeds: Tables 3-4 and Fig. 12 use seeds {seeds[0]}..{seeds[-1]} ({len(seeds)} runs per cell); "
        f"Fig. 10 uses {len(fig10_seeds)} seeds per (alpha, beta) cell; the large trusses {len(large_seeds)} seeds "
        "per start/goal pair. Route 9 -> 21 on the paper truss, every node pair within 1.41 m is a step.",
        "Times are wall-clock per `plan_route` call (validation included), one core per run; seeded runs "
        f"{'on Dask at ' + args.dask if args.dask else f'on {args.workers} worker process(es)'}.",
        "",
        "## Table 3: path length (mm) and planning time (s), Nc = N",
        "",
        md_table(t3, ["nc_n", "method", "mean_mm", "sd_mm", "min_mm", "max_mm", "hit_optimum", "t_mean_s", "t_sd_s",
                      "t_min_s", "t_max_s", "t_median_s", "paper_mean_mm", "paper_sd_mm", "paper_min_mm",
                      "paper_max_mm", "paper_t_mean_s"]),
        "",
        "`paper_*`: the seed's printed Table 3 (MATLAB 2018b, i5-9300H). `hit_optimum`: runs ending within "
        "0.01 mm of the optimum (4509.90 mm).",
        "",
        "## Table 4: convergence indices",
        "",
        md_table(t4),
        "",
        "`first_best_iter`: first iteration whose iteration-best equals the run's final best. `all_agree`: runs in "
        "which, at some iteration, every ant walked the same route, and the median such iteration.",
        "",
        "## Speed at Nc = N = 10 (paper truss)",
        "",
        md_table(sp),
        "",
        "## Fig. 10: mean Eq. 20 index over the (alpha, beta) grid, binned by beta/alpha",
        "",
        md_table(fig10_summary(f10)),
        "",
        f"Best cells: ACO alpha={best10['aco']['alpha']}, beta={best10['aco']['beta']} "
        f"(index {best10['aco']['mean_index']:.2f}); fusion-ACO alpha={best10['fusion-aco']['alpha']}, "
        f"beta={best10['fusion-aco']['beta']} (index {best10['fusion-aco']['mean_index']:.2f}). "
        "Full grid: seed_fig10.csv.",
        "",
        "## Fig. 12: convergence curves (Nc = N = 30), see seed_fig12.csv",
        "",
        md_table([r for r in f12 if r["iteration"] in (1, 2, 3, 5, 10, 20, 30)],
                 ["planner", "iteration", "mean_best_mm", "mean_mean_mm", "mean_best_so_far_mm"]),
        "",
        "## Beyond the paper: generated trusses, 10 % of nodes blocked, Nc = N = 10",
        "",
        md_table(lg),
        "",
        "Gap: (length / A* length - 1) in %. Start/goal pairs are random far-apart free nodes (seeded).",
        "",
        "## Ablation of fusion-ACO (Nc = N = 10): the readings of the ambiguous equations",
        "",
        md_table(ab),
        "",
    ]
    atomic_write(out / "seed_results.md", "\n".join(md))
    log.info("done in %.0f s; results in %s", time.perf_counter() - t_start, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
