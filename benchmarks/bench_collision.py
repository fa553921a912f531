"""Time the collision scene against its per-configuration reference, in the same run.

1. One configuration check (``StanceChecker.is_valid``): random joint vectors (uniform in
   the joint limits) of the default robot docked with gripper A on node 9 of the paper
   truss and on a node of a 1,586-strut generated truss; the fast scene and the reference
   scene (:mod:`trussmp.collision.reference`) take turns, pass by pass.
2. Segments (``is_motion_valid``, 0.01 rad): pairs of those configurations, the second
   pulled towards the first; time per segment and per configuration visited.
3. ``plan_motion(paper, 9, 21)`` end to end with either scene (the planner's ``Scene``
   swapped for the reference); time, collision checks and whether the plans are equal.

Medians over ``--repeats`` passes, spread = min-max of the per-pass medians.
Writes benchmarks/results/collision.md and collision.csv.

    python benchmarks/bench_collision.py [--configs 1000] [--repeats 5] [--plans 5] [--seed 0]
"""

from __future__ import annotations

import argparse
import csv
import io
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import fcl  # noqa: E402
import pinocchio as pin  # noqa: E402

import trussmp.motion.refine as refine_mod  # noqa: E402
from trussmp.collision import Scene, Stance, StanceChecker  # noqa: E402
from trussmp.collision.reference import ReferenceChecker, ReferenceScene  # noqa: E402
from trussmp.generators import triangular_prism  # noqa: E402
from trussmp.geometry import rot_z_to  # noqa: E402
from trussmp.robot.model import load_robot  # noqa: E402
from trussmp.truss import load_truss  # noqa: E402

OUT = ROOT / "benchmarks" / "results"


def cpu_name() -> str:
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from _common import cpu_model

    return cpu_model()


def dock(truss, node, approach):
    T = np.eye(4)
    T[:3, :3] = rot_z_to(np.asarray(approach, float))
    T[:3, 3] = truss.xyz[truss.index(node)]
    return Stance("A", node, T)


def timed(fn, Q):
    out = np.empty(len(Q))
    for i, q in enumerate(Q):
        t = time.perf_counter()
        fn(q)
        out[i] = time.perf_counter() - t
    return out


def atomic_write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _spread(passes: list[float]) -> str:
    return f"{min(passes):.1f}-{max(passes):.1f}"


def check_rows(args, robot, rng) -> list[dict]:
    paper = load_truss("paper")
    big = triangular_prism(12, 12, 3)
    big_node = int(big.node_ids[6 * 13 + 6])  # middle of the bottom level
    cases = [
        ("paper", paper, dock(paper, 9, [0.0, 0.0, 1.0]), "node 9, approach +z (into the truss)"),
        ("paper", paper, dock(paper, 9, [1.0, -1.0, -1.0]), "node 9, approach out of the corner"),
        (big.name, big, dock(big, big_node, [0.0, 0.0, 1.0]), f"node {big_node}, approach +z"),
    ]
    Q = rng.uniform(robot.lower, robot.upper, (args.configs, robot.nq))
    rows = []
    for tname, truss, st, where in cases:
        t0 = time.perf_counter()
        new = Scene(truss, robot)
        build_new = time.perf_counter() - t0
        t0 = time.perf_counter()
        old = ReferenceScene(truss, robot)
        build_old = time.perf_counter() - t0
        a, b = new.checker(st), old.checker(st)
        same = all(a.is_valid(q) == b.is_valid(q) for q in Q)
        valid = float(np.mean([a.is_valid(q) for q in Q]))
        pn, po, sn, so, vn, vo = [], [], [], [], [], []
        segs = [(Q[i], Q[i] + 0.15 * (Q[i + 1] - Q[i])) for i in range(0, min(len(Q) - 1, 200), 2)]
        for _ in range(args.repeats):
            pn.append(float(np.median(timed(a.is_valid, Q)) * 1e6))
            po.append(float(np.median(timed(b.is_valid, Q)) * 1e6))
            for ch, per_seg, per_state in ((a, sn, vn), (b, so, vo)):
                c0, t0 = ch.checks, time.perf_counter()
                for q1, q2 in segs:
                    ch.is_motion_valid(q1, q2)
                dt = time.perf_counter() - t0
                per_seg.append(dt / len(segs) * 1e6)
                per_state.append(dt / max(1, ch.checks - c0) * 1e6)
        rows.append({
            "part": "check", "truss": tname, "struts": truss.n_struts, "stance": where, "configs": args.configs,
            "valid_fraction": round(valid, 3), "same_verdicts": same, "candidates": len(a.candidates),
            "static_objects": len(new.static_labels),
            "new_us": round(float(np.median(pn)), 1), "new_spread": _spread(pn),
            "old_us": round(float(np.median(po)), 1), "old_spread": _spread(po),
            "ratio": round(float(np.median(np.array(pn) / np.array(po))), 3),
            "seg_new_us": round(float(np.median(sn)), 1), "seg_old_us": round(float(np.median(so)), 1),
            "seg_state_new_us": round(float(np.median(vn)), 1), "seg_state_old_us": round(float(np.median(vo)), 1),
            "seg_ratio": round(float(np.median(np.array(sn) / np.array(so))), 3),
            "build_new_ms": round(build_new * 1e3, 1), "build_old_ms": round(build_old * 1e3, 1),
        })
        print(f"{tname} {where}: new {rows[-1]['new_us']} us, old {rows[-1]['old_us']} us", file=sys.stderr)
    return rows


def plan_rows(args) -> list[dict]:
    paper = load_truss("paper")
    counts = {"new": 0, "old": 0}
    runs: dict[str, list[float]] = {"new": [], "old": []}
    plans: dict[str, object] = {}

    saved = refine_mod.Scene
    try:
        refine_mod.plan_motion(paper, 9, 21)  # warm-up: imports, OMPL
        for _ in range(args.plans):
            for key, cls in (("new", Scene), ("old", ReferenceScene)):
                refine_mod.Scene = cls
                t0 = time.perf_counter()
                plan = refine_mod.plan_motion(paper, 9, 21, rng=args.seed)
                runs[key].append(time.perf_counter() - t0)
                plans[key] = plan
    finally:
        refine_mod.Scene = saved
    # checks per plan and the time spent in the checkers (extra, counted runs; new and old alternated)
    spent: dict[str, list[float]] = {"new": [], "old": []}
    for _ in range(args.plans):
        for key, cls, ch in (("new", Scene, StanceChecker), ("old", ReferenceScene, ReferenceChecker)):
            made: list = []
            clock = [0.0]
            depth = [0]
            saved_methods = {n: getattr(ch, n) for n in ("__init__", "is_valid", "is_motion_valid", "are_valid",
                                                          "report") if hasattr(ch, n)}

            def timed_method(orig, name, _made=made, _clock=clock, _depth=depth):
                def f(self, *a, **k):
                    _depth[0] += 1
                    t0 = time.perf_counter()
                    try:
                        return orig(self, *a, **k)
                    finally:
                        _depth[0] -= 1
                        if not _depth[0]:
                            _clock[0] += time.perf_counter() - t0
                        if name == "__init__":
                            _made.append(self)
                return f
            for n, m in saved_methods.items():
                setattr(ch, n, timed_method(m, n))
            refine_mod.Scene = cls
            try:
                refine_mod.plan_motion(paper, 9, 21, rng=args.seed)
            finally:
                for n, m in saved_methods.items():
                    setattr(ch, n, m)
                refine_mod.Scene = saved
            counts[key] = sum(c.checks for c in made)
            spent[key].append(clock[0])
    pn, po = plans["new"], plans["old"]
    same = (pn.trajectory is not None and po.trajectory is not None
            and np.array_equal(np.asarray(pn.trajectory.q), np.asarray(po.trajectory.q)))
    ratio = float(np.median(np.array(runs["new"]) / np.array(runs["old"])))
    return [{
        "part": "plan", "truss": "paper", "stance": "plan_motion 9 -> 21", "same_plan": same,
        "route": "-".join(str(n) for n in pn.route.nodes) if pn.route is not None else "",
        "new_s": round(float(np.median(runs["new"])), 3), "new_spread": _spread(runs["new"]),
        "old_s": round(float(np.median(runs["old"])), 3), "old_spread": _spread(runs["old"]),
        "ratio": round(ratio, 3), "checks_new": counts["new"], "checks_old": counts["old"],
        "collision_new_s": round(float(np.median(spent["new"])), 3),
        "collision_old_s": round(float(np.median(spent["old"])), 3),
        "collision_ratio": round(float(np.median(np.array(spent["new"]) / np.array(spent["old"]))), 3),
        "per_check_new_us": round(float(np.median(spent["new"])) / max(1, counts["new"]) * 1e6, 1),
        "per_check_old_us": round(float(np.median(spent["old"])) / max(1, counts["old"]) * 1e6, 1),
    }]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--plans", type=int, default=5, help="plan_motion runs per scene")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-write", action="store_true", help="print only")
    args = ap.parse_args(argv)

    robot = load_robot("default")
    rng = np.random.default_rng(args.seed)
    checks = check_rows(args, robot, rng)
    plan = plan_rows(args)
    machine = (f"{cpu_name()}, {os.cpu_count()} logical cores; Python {platform.python_version()}, "
               f"python-fcl {fcl.__version__}, pin {pin.__version__}, numpy {np.__version__}")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    md = io.StringIO()
    md.write("# Collision check timings: fast scene vs the per-configuration reference\n\n")
    md.write(f"Machine: {machine}; shared, 1-min load {load:.1f} at the end of the run (times are "
             "inflated by the load; the ratios are measured pass by pass in the same run).  \n")
    md.write(f"Seed {args.seed}: {args.configs} joint vectors uniform in the limits of the default robot, gripper A "
             f"docked; {args.repeats} passes alternating new and reference; spread = min-max of the pass medians.  \n")
    md.write("`new` = `trussmp.collision.Scene` (one Pinocchio + coal call per configuration: kinematics, broad and "
             "narrow phase over shapes padded by 10 um, a shallow hit confirmed by FCL; on trusses with over 256 "
             "rows in reach, numpy FK and sphere broad phase, coal prefilter, FCL on the pairs left); "
             "`old` = `trussmp.collision.reference.ReferenceScene` "
             "(FCL managers, Python narrow-phase callback).\n\n")
    md.write("## One configuration (`is_valid`) and one segment (`is_motion_valid`, 0.01 rad)\n\n")
    md.write("| truss | struts | stance | valid | same verdicts | candidates / static | new (us) | old (us) | ratio "
             "| segment new / old (us) | per visited state new / old (us) | segment ratio |\n")
    md.write("|---|---|---|---|---|---|---|---|---|---|---|---|\n")
    for r in checks:
        md.write(f"| {r['truss']} | {r['struts']} | {r['stance']} | {r['valid_fraction']:.3f} | {r['same_verdicts']} "
                 f"| {r['candidates']} / {r['static_objects']} | {r['new_us']} ({r['new_spread']}) "
                 f"| {r['old_us']} ({r['old_spread']}) | {r['ratio']} | {r['seg_new_us']} / {r['seg_old_us']} "
                 f"| {r['seg_state_new_us']} / {r['seg_state_old_us']} | {r['seg_ratio']} |\n")
    p = plan[0]
    md.write("\n## `plan_motion(paper, 9, 21)` end to end\n\n")
    md.write("Plan time: median of the runs, scenes alternated (seeded: both plan the same). Collision time: "
             "the time inside the checkers (construction and queries) in separate, timed runs alternated the "
             "same way; per check = that time over the configurations judged.\n\n")
    md.write("| route | same plan | new (s) | old (s) | ratio | collision checks new / old "
             "| collision time new / old (s) | collision ratio | per check new / old (us) |\n")
    md.write("|---|---|---|---|---|---|---|---|---|\n")
    md.write(f"| {p['route']} | {p['same_plan']} | {p['new_s']} ({p['new_spread']}) | {p['old_s']} ({p['old_spread']}) "
             f"| {p['ratio']} | {p['checks_new']} / {p['checks_old']} | {p['collision_new_s']} / "
             f"{p['collision_old_s']} | {p['collision_ratio']} | {p['per_check_new_us']} / {p['per_check_old_us']} |\n")
    text = md.getvalue()
    print(text)
    if not args.no_write:
        atomic_write(OUT / "collision.md", text)
        buf = io.StringIO()
        keys = sorted({k for r in checks + plan for k in r})
        w = csv.DictWriter(buf, fieldnames=["machine", "seed", *keys])
        w.writeheader()
        for r in checks + plan:
            w.writerow({"machine": machine, "seed": args.seed, **r})
        atomic_write(OUT / "collision.csv", buf.getvalue())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
