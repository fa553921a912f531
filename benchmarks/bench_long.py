"""Long routes: plan time per route step with replanning that learns, against the code before it.

Cases (``plan_motion(truss, 1, goal, robot, rng=seed)``, default options, A*):

- ``prism X``: ``triangular_prism(X, 3, 2)`` from node 1 to the far corner (the last node),
  for X in --xs; the diagonal climbs near the far end cannot all be made, so routes are replanned;
- ``chord N``: ``triangular_prism(N, 1, 2)`` from node 1 to node N + 1, the far end of the same
  bottom chord (an N-step route along one chord: no step fails).

Each case runs in a fresh interpreter (so a case can be capped by a wall-clock stop that says
it fired, and the old code can be imported instead): "new" is this worktree; "old" is the
package at --old-rev (git archive), run only for X <= --old-cap and chords <= --old-chord-cap
(it ran past 10 minutes at X = 25). Validity checks are counted as the
configurations every ``StanceChecker`` judged (its ``checks``: single checks and the states of
segments). Writes benchmarks/results/long_routes.md and .csv.

    nice python benchmarks/bench_long.py [--seeds 3] [--xs 10 25 50 100 300] [--chord 100 1000]
        [--one-seed-from 300] [--keep rows.jsonl]   (--keep: include the rows of an earlier run)
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import RESULTS, atomic_write, machine, spread, versions, write_csv

ROOT = Path(__file__).resolve().parent.parent

CHILD = r"""
import json, sys, time
import trussmp.collision as col
from trussmp.generators import triangular_prism
from trussmp.motion import plan_motion
from trussmp.robot import load_robot
try:
    import toppra.algorithm  # noqa: F401  (imported by the first timed swing: keep it out of the time)
except ImportError:
    pass
kind, n, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
made = []
orig = col.StanceChecker.__init__
def counted(self, *a, **k):
    orig(self, *a, **k)
    made.append(self)
col.StanceChecker.__init__ = counted
class _Total:
    def __getitem__(self, i):
        return sum(getattr(c, "checks", 0) for c in made)
checks = _Total()
truss = triangular_prism(n, 3, 2) if kind == "prism" else triangular_prism(n, 1, 2)
goal = int(truss.node_ids[-1]) if kind == "prism" else n + 1
robot = load_robot("default")
t0, c0 = time.perf_counter(), time.process_time()
mp = plan_motion(truss, 1, goal, robot, rng=seed)
dt, dc = time.perf_counter() - t0, time.process_time() - c0
print(json.dumps({"status": str(mp.status), "steps": len(mp.route.nodes) - 1 if mp.found else None,
                  "routes_tried": len(mp.routes_tried), "checks": checks[0], "time_s": dt, "cpu_s": dc,
                  "failures": [str(f) for f in mp.failures][:6]}))
"""


def old_tree(rev: str) -> Path:
    d = Path(tempfile.mkdtemp(prefix="trussmp_old_"))
    tar = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "trussmp"], capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(d)], input=tar, check=True)
    (d / "models").symlink_to(ROOT / "models")
    return d


def run_case(path: Path, kind: str, n: int, seed: int, timeout: float) -> dict:
    env = dict(os.environ, PYTHONPATH=str(path))
    t0 = time.perf_counter()
    try:
        p = subprocess.run([sys.executable, "-c", CHILD, kind, str(n), str(seed)], capture_output=True, text=True,
                           env=env, timeout=timeout, cwd=path)
    except subprocess.TimeoutExpired:
        return {"status": f"STOPPED after {timeout:.0f} s (wall-clock stop fired)", "steps": None,
                "routes_tried": None, "checks": None, "time_s": time.perf_counter() - t0, "cpu_s": None,
                "failures": []}
    if p.returncode != 0:
        return {"status": "ERROR " + p.stderr.strip().splitlines()[-1][:80], "steps": None, "routes_tried": None,
                "checks": None, "time_s": None, "cpu_s": None, "failures": []}
    return json.loads(p.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--xs", type=int, nargs="*", default=[10, 25, 50, 100, 300])
    ap.add_argument("--one-seed-from", type=int, default=300, help="cases this large run seed 1 only")
    ap.add_argument("--chord", type=int, nargs="*", default=[100, 1000])
    ap.add_argument("--old-rev", default="8985db4")
    ap.add_argument("--old-cap", type=int, default=10)
    ap.add_argument("--old-chord-cap", type=int, default=100)
    ap.add_argument("--timeout", type=float, default=1500.0)
    ap.add_argument("--keep", type=Path, help="JSON rows (this script's stdout) of an earlier run to include")
    args = ap.parse_args()
    old = old_tree(args.old_rev)
    cases = [("prism", x) for x in args.xs] + [("chord", n) for n in args.chord]
    rows = []
    load_start = os.getloadavg()[0]
    if args.keep:
        rows = [json.loads(line) for line in args.keep.read_text().splitlines() if line.startswith("{")]
        kept = sorted({tuple(r["case"].split()) for r in rows}, key=lambda c: (c[0] != "prism", int(c[1])))
        cases = [(k, int(n)) for k, n in kept] + [c for c in cases if f"{c[0]} {c[1]}" not in
                                                   {r["case"] for r in rows}]
    for kind, n in cases:
        seeds = [1] if n >= args.one_seed_from else list(range(1, args.seeds + 1))
        codes = [("new", ROOT)]
        if (kind == "prism" and n <= args.old_cap) or (kind == "chord" and n <= args.old_chord_cap):
            codes.append(("old", old))
        for code, path in codes:
            for seed in seeds:
                if any(r["case"] == f"{kind} {n}" and r["code"] == code and r["seed"] == seed for r in rows):
                    continue
                r = run_case(path, kind, n, seed, args.timeout)
                row = {"case": f"{kind} {n}", "code": code, "seed": seed, **{k: r[k] for k in
                       ("status", "steps", "routes_tried", "checks", "time_s")}, "cpu_s": r.get("cpu_s"),
                       "s_per_step": (r["time_s"] / r["steps"]) if r["steps"] else None,
                       "cpu_per_step": (r["cpu_s"] / r["steps"]) if r["steps"] and r.get("cpu_s") else None,
                       "load": os.getloadavg()[0],
                       "failures": "; ".join(r["failures"])}
                rows.append(row)
                print(json.dumps(row), flush=True)
    write_csv(RESULTS / "long_routes.csv", rows)

    L = ["# Long routes: replanning that learns", "",
         f"Command: `nice python benchmarks/bench_long.py {' '.join(sys.argv[1:])}`".rstrip() + ".",
         f"Machine: {machine()} (shared with other jobs and loaded during the run: absolute times are "
         "inflated; compare new and old within a case). " + versions("numpy", "python-fcl", "ompl") + ". "
         f"1-minute load average {load_start:.1f} at the start of this invocation, {os.getloadavg()[0]:.1f} at "
         "the end (per row: `load` in long_routes.csv).",
         f"Old code: `git archive {args.old_rev}` (lazy replanning by node pair, grip budget 2.5 x route steps), "
         f"run for prism X <= {args.old_cap} and chords <= {args.old_chord_cap} only (it ran past 10 min at X = 25).",
         "prism X: `triangular_prism(X, 3, 2)`, node 1 -> the last node (far corner). chord N: "
         "`triangular_prism(N, 1, 2)`, node 1 -> node N + 1 along the bottom chord. Time: `plan_motion` wall "
         "time in a fresh process (step graph, scene, routes, refinement, timing; not imports). Checks: "
         "collision validity checks. CPU: the child process's CPU time for the same span (less sensitive "
         "to the other work on the machine).", "",
         "| case | code | seeds | found | steps | routes tried | checks (median) | time s median (min-max) "
         "| s / route step median (min-max) | CPU s / route step median (min-max) |",
         "|---|---|---|---|---|---|---|---|---|---|"]
    for kind, n in cases:
        for code in ("new", "old"):
            rs = [r for r in rows if r["case"] == f"{kind} {n}" and r["code"] == code]
            if not rs:
                continue
            ok = [r for r in rs if r["status"] == "FOUND"]
            found = f"{len(ok)}/{len(rs)}"
            if not ok:
                L.append(f"| {kind} {n} | {code} | {len(rs)} | {found} | | | | {rs[0]['status']} | | |")
                continue
            t = spread([r["time_s"] for r in ok])
            s = spread([r["s_per_step"] for r in ok])
            cs = [r["cpu_per_step"] for r in ok if r.get("cpu_per_step")]
            cpu = spread(cs) if cs else None
            c = spread([r["checks"] for r in ok])
            steps = sorted({r["steps"] for r in ok})
            rt = sorted({r["routes_tried"] for r in ok})
            L.append(f"| {kind} {n} | {code} | {len(rs)} | {found} | {'/'.join(map(str, steps))} | "
                     f"{'/'.join(map(str, rt))} | {c['median']:.0f} | "
                     f"{t['median']:.1f} ({t['min']:.1f}-{t['max']:.1f}) | "
                     f"{s['median']:.3f} ({s['min']:.3f}-{s['max']:.3f}) | "
                     + (f"{cpu['median']:.3f} ({cpu['min']:.3f}-{cpu['max']:.3f}) |" if cpu else " |"))
    L += ["", "Failures learnt (first seed of each case, new code):", ""]
    for kind, n in cases:
        r = next((r for r in rows if r["case"] == f"{kind} {n}" and r["code"] == "new"), None)
        if r and r["failures"]:
            L.append(f"- {kind} {n}: {r['failures']}")
    atomic_write(RESULTS / "long_routes.md", "\n".join(L) + "\n")


if __name__ == "__main__":
    main()
