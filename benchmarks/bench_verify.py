"""Independent verification cost against planning cost, and checker build time against truss size.

Run: python benchmarks/bench_verify.py [--quick]
Writes benchmarks/results/verify.md and verify_*.csv. Three parts:

1. the paper route 9 -> 21 (default robot): ``plan_motion`` time, then the independent
   check ``check_trajectory`` (verifier build + every sample + the segments between
   samples, at the plan's 5 mm margin) and ``check_files`` (trajectory.json + truss file +
   URDF read back, margin 0), per seed;
2. ``triangular_prism(20, 20, 2)`` corner to corner, node 1 -> 882 (or, with ``--quick``,
   a smaller prism), the same three times;
3. building the checker on prisms with 434, 1,494 and 3,194 shapes (robot + truss, counted
   as the previous checker counted them): the previous checker (every robot shape paired
   with every truss shape in one Pinocchio ``GeometryModel``, taken from git commit
   ``OLD_COMMIT`` and run in this process) against the current one.

Every plan is also checked at margin 0 from its files; the tables say whether it passed.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import RESULTS, atomic_write, machine, spread, versions, write_csv

import trussmp as tm
from trussmp import LinkShape, Verifier, check_files, check_trajectory, plan_motion, save_truss, triangular_prism

ROOT = Path(__file__).resolve().parent.parent
OLD_COMMIT = "394ef9e"  # last commit with the all-pairs checker and flat-cylinder URDF


def _old_modules():
    """The previous verifier module and URDF, from git (None if git or the commit is missing)."""
    try:
        src = subprocess.run(["git", "-C", str(ROOT), "show", f"{OLD_COMMIT}:trussmp/verify.py"], check=True,
                             capture_output=True, text=True).stdout
        urdf = subprocess.run(["git", "-C", str(ROOT), "show", f"{OLD_COMMIT}:models/cellular_biped.urdf"],
                              check=True, capture_output=True, text=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    tmp = Path(tempfile.mkdtemp()) / "old_verify.py"
    tmp.write_text(src.replace("from .errors", "from trussmp.errors").replace("from .truss", "from trussmp.truss"))
    spec = importlib.util.spec_from_file_location("old_verify", tmp)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["old_verify"] = mod
    spec.loader.exec_module(mod)
    return mod, urdf


class _OldRobot:
    """What the previous checker needed: its flat-cylinder URDF and the capsules it swapped in."""

    joint_names = ("j1", "j2", "j3", "j4", "j5")

    def __init__(self, urdf: str) -> None:
        import xml.etree.ElementTree as ET

        self.urdf = urdf
        self._shapes = []
        root = ET.fromstring(urdf)
        for i, link in enumerate(x for x in root.findall("link") if x.find("collision") is not None):
            c = link.find("collision/geometry/cylinder")
            r, h = float(c.get("radius")), float(c.get("length"))
            name = link.get("name")
            grip = "A" if name == "grip_a" else "B" if name == "grip_b" else None
            kind, dims = ("capsule", (r, h - 2 * r)) if h >= 2 * r else ("cylinder", (r, h))
            self._shapes.append(LinkShape(name, name, kind, dims, gripper=grip, index=i))

    def collision_shapes(self):
        return list(self._shapes)


def plan_case(truss, start: int, goal: int, robot, seed: int, folder: Path) -> dict:
    t0 = time.perf_counter()
    mp = plan_motion(truss, start, goal, robot, rng=seed)
    t_plan = time.perf_counter() - t0
    if not mp.found:
        return {"seed": seed, "found": False, "plan_s": t_plan}
    tr = mp.trajectory
    n_checks = len(tr)
    t0 = time.perf_counter()
    check = check_trajectory(tr, truss, robot)
    t_verify = time.perf_counter() - t0
    tr.robot_urdf_path = robot.write_urdf(folder / f"{robot.spec.name}.urdf")
    tr.save(folder / "trajectory.json")
    t0 = time.perf_counter()
    fails = check_files(folder, margin=0.0)
    t_files = time.perf_counter() - t0
    return {"seed": seed, "found": True, "route_steps": len(mp.route.nodes) - 1, "samples": n_checks,
            "plan_s": round(t_plan, 4), "verify_s": round(t_verify, 4), "verified": check.ok,
            "files_margin0_s": round(t_files, 4), "files_margin0_ok": not fails,
            "verify_over_plan": round(t_verify / t_plan, 3)}


def part_plans(name: str, truss, start: int, goal: int, robot, seeds, tmp: Path) -> list[dict]:
    rows = []
    for s in seeds:
        folder = tmp / f"{name}_{s}"
        folder.mkdir(parents=True, exist_ok=True)
        truss_file = save_truss(truss, folder / "truss.json") if truss.source is None else truss.source
        t = tm.load_truss(truss_file)
        row = {"case": name, **plan_case(t, start, goal, robot, s, folder)}
        print(row, flush=True)
        rows.append(row)
    return rows


def part_build(robot, sizes, repeats: int, old) -> list[dict]:
    rows = []
    for bx in sizes:
        truss = triangular_prism(bx, bx, 2)
        new_t, old_t = [], []
        n_new = n_old = None
        for _ in range(repeats):
            t0 = time.perf_counter()
            v = Verifier(truss, robot)
            new_t.append(time.perf_counter() - t0)
            n_new = len(v.statics.objs) + len(v.urdf.objs)
            if old is not None:
                t0 = time.perf_counter()
                ov = old[0].Verifier(truss, _OldRobot(old[1]))
                old_t.append(time.perf_counter() - t0)
                n_old = ov.gmodel.ngeoms
        row = {"prism": f"{bx}x{bx}x2", "nodes": truss.n_nodes, "struts": truss.n_struts,
               "shapes_old_count": n_old, "shapes_new": n_new, "build_new_s": round(statistics.median(new_t), 4),
               "build_old_s": round(statistics.median(old_t), 4) if old_t else None,
               "old_over_new": round(statistics.median(old_t) / statistics.median(new_t), 1) if old_t else None,
               "repeats": repeats}
        print(row, flush=True)
        rows.append(row)
    return rows


def _table(rows: list[dict], keys: list[str]) -> str:
    out = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    out += ["| " + " | ".join(str(r.get(k, "")) for k in keys) + " |" for r in rows]
    return "\n".join(out)


def _summary(rows: list[dict], key: str) -> str:
    v = [r[key] for r in rows if r.get("found")]
    if not v:
        return "n/a"
    s = spread(v)
    return f"{s['median']:.3f} (min {s['min']:.3f}, max {s['max']:.3f}, n = {s['n']})"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer seeds, a 10 x 10 x 2 prism instead of 20 x 20 x 2")
    args = ap.parse_args()
    robot = tm.load_robot()
    seeds = [1, 2, 3] if args.quick else [1, 2, 3, 4, 5]
    tmp = Path(tempfile.mkdtemp(prefix="bench_verify_"))
    paper = tm.load_truss("paper")
    rows = part_plans("paper 9->21", paper, 9, 21, robot, seeds, tmp)
    big = 10 if args.quick else 20
    prism = triangular_prism(big, big, 2)
    goal = int(prism.node_ids[-1])
    rows += part_plans(f"prism {big}x{big}x2 1->{goal}", prism, 1, goal, robot, seeds[:1] if args.quick else seeds[:3],
                       tmp)
    old = _old_modules()
    build = part_build(robot, [4, 8, 12], 1 if args.quick else 3, old)
    write_csv(RESULTS / "verify_plans.csv", rows)
    write_csv(RESULTS / "verify_build.csv", build)
    keys = ["case", "seed", "route_steps", "samples", "plan_s", "verify_s", "verify_over_plan", "verified",
            "files_margin0_s", "files_margin0_ok"]
    cases = sorted({r["case"] for r in rows}, key=[r["case"] for r in rows].index)
    summary = "\n".join(f"* {c}: plan {_summary([r for r in rows if r['case'] == c], 'plan_s')} s, verify "
                        f"{_summary([r for r in rows if r['case'] == c], 'verify_s')} s, verify/plan "
                        f"{_summary([r for r in rows if r['case'] == c], 'verify_over_plan')}" for c in cases)
    text = f"""# Independent verification: cost against planning, build time against truss size

Machine: {machine()}; shared with other work while this ran (load average at the end
{os.getloadavg()[0]:.1f}), so compare the ratios, which were measured in the same run.
{versions("pin", "coal", "ompl", "numpy")}.
Command: `python benchmarks/bench_verify.py{' --quick' if args.quick else ''}`; seeds {seeds}.

`verify_s` is `check_trajectory` (verifier build from the URDF + every sample + the
straight segments between samples at 0.01 rad, margin 5 mm); `files_margin0_s` is
`trussmp.verify.check_files` on the written folder (trajectory.json, truss file, URDF
read back; margin 0). Both include building the checker.

## Median (min, max), seconds

{summary}

## Every plan

{_table(rows, keys)}

## Building the checker (median of {1 if args.quick else 3})

`shapes_old_count` is how the previous checker (git {OLD_COMMIT}: one Pinocchio
`GeometryModel`, every robot shape paired with every truss shape) counted its geometry
objects; `shapes_new` is robot URDF elements (17: capsules are three elements) plus truss
pieces. The new checker builds coal objects once and, per stance, trees of the shapes
within reach of the holding gripper.

{_table(build, ["prism", "nodes", "struts", "shapes_old_count", "shapes_new", "build_old_s", "build_new_s",
                "old_over_new"])}
"""
    atomic_write(RESULTS / "verify.md", text)
    print(text)


if __name__ == "__main__":
    main()
