"""Timing laws on the paper route: trajectory duration, fallbacks, added planning time.

For each seed, ``plan_motion(paper, 9, 21)`` runs once per timing law ("quintic", "step",
"topp"); the seed fixes OMPL and IK, so the three laws time the same joint paths. A
second scenario adds the crate obstacle near node 18 (tests/test_motion.py), where
swings run closer to geometry. Every trajectory is checked by ``check_trajectory``.
The time spent in the trajectory assembly (``_trajectory``: smoothing, re-validation,
TOPP-RA, sampling) is measured by wrapping it; the import of toppra is measured in a
fresh interpreter. Writes benchmarks/results/timing.md and timing.csv.

    nice python benchmarks/bench_timing.py [--seeds 5]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

import numpy as np
from _common import RESULTS, atomic_write, machine, spread, versions, write_csv

from trussmp import Box, RefineOptions, check_trajectory, load_robot, load_truss, plan_motion
from trussmp.motion import refine as refine_mod  # profiling only: wraps a private step to time it

LAWS = ("quintic", "step", "topp")


def _fmt(s: dict[str, float], unit: str = "", nd: int = 2) -> tuple[str, str, str]:
    return (f"{s['median']:.{nd}f}{unit}", f"{s['q1']:.{nd}f}-{s['q3']:.{nd}f}", f"{s['min']:.{nd}f}-{s['max']:.{nd}f}")


def _import_time() -> float:
    code = "import time; t = time.perf_counter(); import toppra.algorithm; print(time.perf_counter() - t)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.strip())


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=5)
    args = ap.parse_args()
    seeds = list(range(1, args.seeds + 1))
    robot = load_robot("default")
    paper = load_truss("paper")
    crate = paper.with_obstacles([Box("crate", center=paper.xyz[paper.index(18)] + np.array([0.0, 0.0, 0.15]),
                                      size=np.array([0.5, 0.5, 0.4]))])
    scenarios = {"paper 9->21": paper, "paper + crate 9->21": crate}

    assembly: list[float] = []
    orig = refine_mod._trajectory

    def timed(*a, **k):
        t0 = time.perf_counter()
        try:
            return orig(*a, **k)
        finally:
            assembly.append(time.perf_counter() - t0)

    refine_mod._trajectory = timed
    import_s = [_import_time() for _ in range(3)]
    t_cold = time.perf_counter()
    plan_motion(paper, 9, 21, robot, rng=1, options=RefineOptions(timing="topp"))  # warm-up (imports)
    cold_s = time.perf_counter() - t_cold
    rows = []
    for name, truss in scenarios.items():
        for seed in seeds:
            for law in LAWS:
                assembly.clear()
                mp = plan_motion(truss, 9, 21, robot, rng=seed, options=RefineOptions(timing=law))
                tr = mp.trajectory
                ok = bool(tr is not None and check_trajectory(tr, truss, robot).ok)
                rows.append({"scenario": name, "seed": seed, "law": law, "found": mp.found,
                             "route": "-".join(map(str, mp.route.nodes)) if mp.route else "",
                             "duration_s": tr.duration if tr else float("nan"), "samples": len(tr) if tr else 0,
                             "verified": ok, "plan_time_s": mp.time_s, "assembly_s": sum(assembly),
                             "pieces": sum(s["timing"]["pieces"] for s in tr.swings) if tr else 0,
                             "blends_shrunk": sum(s["timing"]["blends_shrunk"] for s in tr.swings) if tr else 0,
                             "rests_added": sum(s["timing"]["rests_added"] for s in tr.swings) if tr else 0})
    refine_mod._trajectory = orig
    write_csv(RESULTS / "timing.csv", rows)

    lines = ["# Timing laws: trajectory duration and cost", "",
             f"Machine: {machine()}. {versions('numpy', 'scipy', 'toppra', 'ompl', 'python-fcl', 'pin')}.",
             f"Command: `nice python benchmarks/bench_timing.py --seeds {args.seeds}`. Seeds {seeds} "
             "(`plan_motion(..., rng=seed)`; the seed fixes OMPL and IK, so the laws time the same paths).",
             "The machine is shared with other work and noisy: times are medians with q1-q3 and min-max; "
             "durations are properties of the output and do not depend on the machine.",
             "Laws: `quintic` and `step` (the seed's ADAMS STEP) rest at every waypoint; `topp` blends the "
             "swing's corners (re-validated at 0.01 rad against the stance's FCL checker, shrunk or replaced "
             "by a rest where they collide) and times each piece with TOPP-RA at 0.99 x the joint limits "
             "(30 deg/s, 60 deg/s^2), resting at release, at the retreat and approach corners and at the grip.",
             "Durations include the 0.5 s dwell per grip. `verified` = `check_trajectory` (Pinocchio/coal at "
             "every sample and on the segments between samples, joint limits and speeds).", ""]
    for name in scenarios:
        sub = [r for r in rows if r["scenario"] == name]
        lines += [f"## {name}", "", "Routes: " + ", ".join(sorted({r['route'] for r in sub})) + "; found "
                  f"{sum(r['found'] for r in sub)}/{len(sub)}, verified {sum(r['verified'] for r in sub)}/{len(sub)}.",
                  "", "| law | duration median (s) | q1-q3 | min-max | vs quintic (median of per-seed ratios) | "
                  "samples (median) | blends shrunk (total) | rests added (total) | plan time median (ms) | "
                  "q1-q3 | trajectory assembly median (ms) | q1-q3 |", "|" + "---|" * 12]
        for law in LAWS:
            rs = [r for r in sub if r["law"] == law and r["found"]]
            if not rs:
                continue
            q = {r["seed"]: r["duration_s"] for r in sub if r["law"] == "quintic" and r["found"]}
            ratio = statistics.median(r["duration_s"] / q[r["seed"]] for r in rs if r["seed"] in q)
            d = _fmt(spread([r["duration_s"] for r in rs]))
            p = _fmt(spread([1e3 * r["plan_time_s"] for r in rs]), nd=0)
            a = _fmt(spread([1e3 * r["assembly_s"] for r in rs]), nd=0)
            lines.append(f"| {law} | {d[0]} | {d[1]} | {d[2]} | {ratio:.3f} ({100 * (1 - ratio):.1f} % shorter) | "
                         f"{statistics.median(r['samples'] for r in rs):.0f} | {sum(r['blends_shrunk'] for r in rs)} | "
                         f"{sum(r['rests_added'] for r in rs)} | {p[0]} | {p[1]} | {a[0]} | {a[1]} |")
        added = [1e3 * (r["plan_time_s"] - next(x["plan_time_s"] for x in sub if x["seed"] == r["seed"]
                                                  and x["law"] == "quintic"))
                 for r in sub if r["law"] == "topp" and r["found"]]
        extra = [1e3 * (r["assembly_s"] - next(x["assembly_s"] for x in sub if x["seed"] == r["seed"]
                                                 and x["law"] == "quintic"))
                 for r in sub if r["law"] == "topp" and r["found"]]
        if added:
            s, e = _fmt(spread(added), nd=0), _fmt(spread(extra), nd=0)
            lines += ["", f"Added planning time of `topp` over `quintic`, per-seed difference of the same seed: "
                      f"trajectory assembly median {e[0]} ms (q1-q3 {e[1]}, min-max {e[2]}); whole `plan_motion` "
                      f"median {s[0]} ms (q1-q3 {s[1]}, min-max {s[2]}; dominated by load noise on the swings)."]
        lines.append("")
    im = _fmt(spread(import_s), nd=2)
    lines += ["## One-time cost", "",
              f"`import toppra.algorithm` in a fresh interpreter (it imports matplotlib.pyplot): median {im[0]} s, "
              f"min-max {im[2]} s over 3 runs. First `plan_motion` with `topp` in this process (imports, first "
              f"FCL objects): {cold_s:.2f} s. The import is paid once per process, only by the `topp` law.", ""]
    atomic_write(RESULTS / "timing.md", "\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
