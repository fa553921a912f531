"""Plan time and repeatability of `trussmp plan`, optionally against another checkout.

Each scene is planned N times by the CLI, each run in a fresh process; the table gives
the plan time (`time_s` of `plan --json`, median and spread) and how many distinct
outcomes (route, removed steps, trajectory.csv hash) the runs gave.

    python benchmarks/bench_determinism.py [--runs 5] [--base DIR] [--label NAME]

``--base DIR`` also runs the scenes with the package of another checkout on
PYTHONPATH (e.g. the code before swing budgets counted checks), as column "base".
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from _common import RESULTS, atomic_write, machine, spread, versions

ROOT = Path(__file__).resolve().parent.parent
SHORT_LINKS = "short_links.yaml"

SCENES = {
    "paper astar seed 1": ["--seed", "1"],
    "paper fusion-aco seed 5": ["--planner", "fusion-aco", "--seed", "5"],
    "0.45 m links: robot reach": ["--robot", SHORT_LINKS, "--seed", "1"],
    "0.45 m links: --reach-max 1.41": ["--robot", SHORT_LINKS, "--seed", "1", "--reach-max", "1.41"],
}


def short_links(folder: Path) -> Path:
    text = (ROOT / "models" / "cellular_biped.yaml").read_text()
    path = folder / SHORT_LINKS
    path.write_text(text.replace("length: 0.72", "length: 0.45").replace("name: cellular_biped", "name: short_biped"))
    return path


def run(code_root: Path, folder: Path, args: list[str]) -> dict:
    out = Path(tempfile.mkdtemp(dir=folder))
    env = dict(os.environ, PYTHONPATH=str(code_root))
    proc = subprocess.run([sys.executable, "-m", "trussmp", "plan", "--truss", "paper", "--start", "9", "--goal",
                           "21", "--no-verify", "--json", "--out", str(out / "p"), *args],
                          capture_output=True, text=True, env=env, cwd=folder)
    d = json.loads(proc.stdout) if proc.stdout.strip() else {"status": f"exit {proc.returncode}"}
    csv = out / "p" / "trajectory.csv"
    digest = hashlib.sha1(csv.read_bytes()).hexdigest()[:10] if csv.is_file() else "-"
    return {"status": d.get("status"), "time_s": d.get("time_s", float("nan")), "route": d.get("route"),
            "failures": d.get("failures", []), "csv": digest}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--base", type=Path, default=None, help="another checkout to compare with")
    ap.add_argument("--scenes", default=",".join(SCENES), help="comma-separated scene names")
    args = ap.parse_args()
    roots = {"this": ROOT} | ({"base": args.base.resolve()} if args.base else {})
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        short_links(folder)
        for scene in args.scenes.split(","):
            for label, root in roots.items():
                if label == "base" and "--reach-max" not in SCENES[scene] and SHORT_LINKS in SCENES[scene]:
                    continue  # the base code has no robot reach: its default is the 1.41 m scene
                res = [run(root, folder, SCENES[scene]) for _ in range(args.runs)]
                outcomes = {(str(r["route"]), tuple(r["failures"]), r["csv"]) for r in res}
                s = spread([r["time_s"] for r in res])
                rows.append({"scene": scene, "code": label, "runs": len(res), "status": res[0]["status"],
                             "median_s": s["median"], "min_s": s["min"], "max_s": s["max"],
                             "distinct_outcomes": len(outcomes), "removed_steps": len(res[0]["failures"]),
                             "route": "-".join(map(str, res[0]["route"] or []))})
                print(rows[-1], flush=True)
    lines = ["# Plan time and repeatability of `trussmp plan` (paper truss, 9 -> 21)", "",
             f"Machine: {machine()} (shared with other work, loaded: times are noisy). "
             f"{versions('numpy', 'ompl', 'python-fcl', 'pin')}.",
             f"Command: `python benchmarks/bench_determinism.py --runs {args.runs}"
             + (" --base DIR`" if args.base else "`") + "; each run a fresh process, `--no-verify`. "
             "`this` = swing budgets in validity checks (2500 per attempt) and the robot's reach; "
             "`base` = the code before (0.5 s per OMPL attempt, reach 1.41 m).", "",
             "| scene | code | runs | status | plan time median (s) | min-max (s) | distinct outcomes | "
             "removed steps | route |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['scene']} | {r['code']} | {r['runs']} | {r['status']} | {r['median_s']:.2f} | "
                     f"{r['min_s']:.2f}-{r['max_s']:.2f} | {r['distinct_outcomes']} | {r['removed_steps']} | "
                     f"{r['route']} |")
    atomic_write(RESULTS / "determinism.md", "\n".join(lines) + "\n")
    print(f"wrote {RESULTS / 'determinism.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
