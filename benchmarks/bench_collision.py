"""Time one configuration check of the FCL scene (and, for scale, the coal verifier).

Random joint vectors (uniform in the joint limits) of the default robot docked with
gripper A on node 9 of the paper truss, and on a node of a generated truss with more
than 1,000 struts. Each case runs ``--repeats`` passes over ``--configs`` configurations;
the table shows the median over all checks, the IQR, and the min-max of the per-pass
medians. Writes benchmarks/results/collision.md and collision.csv.

    python benchmarks/bench_collision.py [--configs 2000] [--repeats 7] [--seed 0]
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

from trussmp.collision import Scene, Stance  # noqa: E402
from trussmp.generators import triangular_prism  # noqa: E402
from trussmp.geometry import rot_z_to  # noqa: E402
from trussmp.robot.model import load_robot  # noqa: E402
from trussmp.truss import load_truss  # noqa: E402
from trussmp.verify import Verifier  # noqa: E402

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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--verify-configs", type=int, default=300, help="configurations for the coal verifier row")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-write", action="store_true", help="print only")
    args = ap.parse_args(argv)

    robot = load_robot("default")
    paper = load_truss("paper")
    big = triangular_prism(12, 12, 3)
    big_node = int(big.node_ids[6 * 13 + 6])  # middle of the bottom level
    cases = [
        ("paper", paper, dock(paper, 9, [0.0, 0.0, 1.0]), "node 9, approach +z (into the truss)"),
        ("paper", paper, dock(paper, 9, [1.0, -1.0, -1.0]), "node 9, approach out of the corner"),
        (big.name, big, dock(big, big_node, [0.0, 0.0, 1.0]), f"node {big_node}, approach +z"),
    ]
    rng = np.random.default_rng(args.seed)
    Q = rng.uniform(robot.lower, robot.upper, (args.configs, robot.nq))
    rows = []
    for tname, truss, st, where in cases:
        t0 = time.perf_counter()
        scene = Scene(truss, robot)
        build = time.perf_counter() - t0
        ch = scene.checker(st)
        valid = float(np.mean([ch.is_valid(q) for q in Q]))
        fk = np.concatenate([timed(lambda q, st=st: robot.link_placements(q, "A", st.base_pose), Q)
                             for _ in range(max(1, args.repeats // 2))])
        passes = [timed(ch.is_valid, Q) for _ in range(args.repeats)]
        allt = np.concatenate(passes) * 1e6
        meds = [float(np.median(p) * 1e6) for p in passes]
        v = Verifier(truss, robot, scene.margin)
        v._activate(st)
        vt = timed(lambda q, v=v, st=st: v.is_valid(q, st, activate=False), Q[: args.verify_configs]) * 1e6
        q25, q50, q75 = np.percentile(allt, [25, 50, 75])
        rows.append({
            "truss": tname, "struts": truss.n_struts, "static_objects": len(scene.static_labels), "stance": where,
            "configs": args.configs, "repeats": args.repeats, "valid_fraction": round(valid, 3),
            "median_us": round(q50, 1), "q25_us": round(q25, 1), "q75_us": round(q75, 1),
            "pass_median_min_us": round(min(meds), 1), "pass_median_max_us": round(max(meds), 1),
            "fk_median_us": round(float(np.median(fk) * 1e6), 1),
            "verifier_median_us": round(float(np.median(vt)), 1),
            "scene_build_ms": round(build * 1e3, 1),
        })
        print(f"{tname} {where}: median {q50:.1f} us", file=sys.stderr)

    machine = (f"{cpu_name()}, {os.cpu_count()} logical cores; Python {platform.python_version()}, "
               f"python-fcl {fcl.__version__}, pin {pin.__version__}, numpy {np.__version__}")
    md = io.StringIO()
    md.write("# Collision check timings\n\n")
    md.write(f"Machine: {machine}.  \nSeed {args.seed}: {args.configs} joint vectors uniform in the limits of the "
             f"default robot, gripper A docked; {args.repeats} passes, single thread.  \n")
    md.write("Check = `StanceChecker.is_valid(q)`: robot FK + placing the FCL shapes + self pairs + "
             "robot-vs-truss broad and narrow phase (python-fcl), early exit. FK alone is shown for "
             "reference; the verifier column is the independent Pinocchio/coal check "
             f"(all pairs, {args.verify_configs} configs).\n\n")
    md.write("| truss | struts | stance | valid | median (us) | IQR (us) | pass medians min-max (us) "
             "| FK (us) | verifier (us) | scene build (ms) |\n")
    md.write("|---|---|---|---|---|---|---|---|---|---|\n")
    for r in rows:
        md.write(f"| {r['truss']} | {r['struts']} | {r['stance']} | {r['valid_fraction']:.3f} | {r['median_us']} "
                 f"| {r['q25_us']}-{r['q75_us']} | {r['pass_median_min_us']}-{r['pass_median_max_us']} "
                 f"| {r['fk_median_us']} | {r['verifier_median_us']} | {r['scene_build_ms']} |\n")
    text = md.getvalue()
    print(text)
    if not args.no_write:
        atomic_write(OUT / "collision.md", text)
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=["machine", "seed", *rows[0].keys()])
        w.writeheader()
        for r in rows:
            w.writerow({"machine": machine, "seed": args.seed, **r})
        atomic_write(OUT / "collision.csv", buf.getvalue())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
