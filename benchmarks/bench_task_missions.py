"""Planning time of the task-list missions, and their output against another checkout's.

Each mission is planned by the CLI in a fresh process (`trussmp mission FILE --out DIR --json --no-verify`),
the missions alternated, ``--runs`` times; then each folder is checked (`check_mission`, timed). The table
gives the plan time (`timings_s.total` of the JSON: planning only, not the imports), the check time, the makespan
and how many distinct folders (bytes of every file) the runs wrote.

    python benchmarks/bench_task_missions.py [--runs 3] [--base DIR] [--only ROW ...]

``--only ROW ...`` plans only those rows and replaces their lines in the committed table (the other rows
stay as they were measured).

``--base DIR`` also plans the missions that DIR's models/ holds with DIR's package on PYTHONPATH (e.g. the
code before walks between arm tasks) and says whether its folder has the same bytes as this checkout's,
or which files differ and whether only in the swings' wall-clock ``plan_time_s``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import RESULTS, atomic_write, machine, spread, versions

ROOT = Path(__file__).resolve().parent.parent
MISSIONS = ["sec5_mission.yaml", "walk_mission.yaml", "walk_handover_mission.yaml", "assembled_relay",
            "assembled_relay_corner"]
#: the generated rows: `trussmp assemble` on the paper truss without these struts (rack node, robots' start
#: nodes), its mission.yaml planned as the other rows
ASSEMBLED = {"assembled_relay": (((13, 20), (14, 19)), 4, "7,12"),
             "assembled_relay_corner": (((17, 24), (23, 24)), 6, "2,5")}


def _assembled(tmp: Path, row: str) -> Path:
    """Write the start truss of ``row`` and run `trussmp assemble` on it: the exported mission.yaml."""
    import numpy as np

    sys.path.insert(0, str(ROOT))
    import trussmp as tm
    from trussmp.truss import Truss, save_truss

    paper = tm.load_truss("paper")
    missing, depot, robots = ASSEMBLED[row]
    keep = [e for e in paper.struts.tolist() if tuple(sorted(e)) not in missing]
    start = Truss(paper.node_ids, paper.xyz, np.array(keep), node_radius=paper.node_radius,
                  strut_radius=paper.strut_radius, name="paper_less")
    save_truss(start, tmp / f"{row}_start.json")
    subprocess.run([sys.executable, "-m", "trussmp", "assemble", "--truss", str(tmp / f"{row}_start.json"),
                    "--target", "paper", "--depot", str(depot), "--robots", robots, "--out", str(tmp / row)],
                   env=dict(os.environ, PYTHONPATH=str(ROOT)), check=True, capture_output=True)
    return tmp / row / "mission.yaml"


def _run(code: Path, mission: Path, out: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(code))
    p = subprocess.run([sys.executable, "-W", "ignore", "-m", "trussmp", "mission", str(mission), "--out", str(out),
                        "--json", "--no-verify"], env=env, cwd=str(code), capture_output=True, text=True,
                       check=False)
    return json.loads(p.stdout)


def _digest(folder: Path) -> str:
    h = hashlib.sha256()
    for f in sorted(p for p in folder.rglob("*") if p.is_file()):
        h.update(str(f.relative_to(folder)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:12]


def _strip(x):
    if isinstance(x, dict):
        return {k: _strip(v) for k, v in x.items() if k != "plan_time_s"}
    if isinstance(x, list):
        return [_strip(v) for v in x]
    return x


def _compare(a: Path, b: Path) -> str:
    fa = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    fb = sorted(p.relative_to(b) for p in b.rglob("*") if p.is_file())
    if fa != fb:
        return f"other files: {sorted(map(str, set(fa) ^ set(fb)))[:3]}"
    diff = []
    for f in fa:
        x, y = (a / f).read_bytes(), (b / f).read_bytes()
        if x != y:
            only = f.suffix == ".json" and _strip(json.loads(x)) == _strip(json.loads(y))
            diff.append(f"{f} ({'only plan_time_s' if only else 'content'})")
    return "same bytes" if not diff else "differs: " + ", ".join(diff)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--base", type=Path, default=None, help="another checkout to compare outputs with")
    ap.add_argument("--only", nargs="+", choices=MISSIONS, default=None, help="plan only these rows")
    args = ap.parse_args()
    missions = args.only or MISSIONS
    from trussmp.mission.check import check_mission

    rows: dict[str, dict] = {m: {"plan": [], "check": [], "digests": set(), "makespan": None} for m in missions}
    base_lines = []
    with tempfile.TemporaryDirectory() as tmp:
        src = {m: ROOT / "models" / m if m not in ASSEMBLED else _assembled(Path(tmp), m) for m in missions}
        for k in range(args.runs):
            for m in missions:
                out = Path(tmp) / f"{m}_{k}"
                w0 = time.perf_counter()
                doc = _run(ROOT, src[m], out)
                if m in ASSEMBLED and doc["status"] != "FOUND":  # said so in the table, not a crash
                    rows[m]["plan"].append(time.perf_counter() - w0)  # the process's wall clock: imports too
                    rows[m]["status"] = f"{doc['status']}: {doc.get('message', '')}"
                    print(m, k, doc["status"], flush=True)
                    continue
                assert doc["status"] == "FOUND", doc
                t0 = time.perf_counter()
                ok = check_mission(out).ok
                rows[m]["check"].append(time.perf_counter() - t0)
                assert ok, m
                rows[m]["plan"].append(float(doc["timings_s"]["total"]))
                rows[m]["digests"].add(_digest(out))
                rows[m]["makespan"] = doc["makespan_s"]
                rows[m]["members"] = len(doc.get("members", []))
                rows[m]["redocks"] = sum(1 for e in doc.get("events", []) if e["event"] == "redock")
                print(m, k, f"{rows[m]['plan'][-1]:.2f} s", flush=True)
        if args.base is not None:
            for m in [m for m in missions if m not in ASSEMBLED]:
                src = args.base / "models" / m
                if not src.is_file():
                    base_lines.append(f"| {m} | not in {args.base} |")
                    continue
                out = Path(tmp) / f"base_{m}"
                doc = _run(args.base, src, out)
                base_lines.append(f"| {m} | {_compare(out, Path(tmp) / f'{m}_0')} |")
    lines = ["# Task-list missions: planning time", "",
             f"Machine: {machine()}; {versions('numpy', 'ompl', 'pin')}. The 2 cores were shared with other "
             f"heavy jobs while this ran (load {os.getloadavg()[0]:.1f} at the end): absolute times are inflated.",
             f"Command: `python benchmarks/bench_task_missions.py --runs {args.runs}"
             + (" --base MAIN" if args.base else "") + "`; each plan in a fresh process, missions alternated; "
             "seeds as in the mission files.", "",
             "| mission | members | re-dockings | plan time median (min-max), s | check time median, s | makespan, s "
             "| distinct folders |",
             "|---|---|---|---|---|---|---|"]
    head = len(lines)
    for m, r in rows.items():
        if "status" in r:
            p = spread(r["plan"])
            lines.append(f"| {m} | 2 | - | {p['median']:.2f} ({p['min']:.2f}-{p['max']:.2f}), process wall clock | - "
                         f"| - | {r['status'][:300]} |")
            continue
        p, c = spread(r["plan"]), spread(r["check"])
        ms = r["makespan"]
        lines.append(f"| {m} | {r.get('members', '?')} | {r.get('redocks', '?')} | "
                     f"{p['median']:.2f} ({p['min']:.2f}-{p['max']:.2f}) | {c['median']:.2f} | "
                     f"{'?' if ms is None else f'{float(ms):.1f}'} | {len(r['digests'])} of {args.runs} runs |")
    notes = [f"`{m}`: `trussmp assemble --truss START --target paper --depot {d} --robots {rb}` with START the paper "
             f"truss without struts {', '.join(f'{a}-{b}' for a, b in miss)}; its mission.yaml (a relay of both "
             "members by the same two robots) planned as the rows above." for m, (miss, d, rb) in ASSEMBLED.items()]
    if args.only:  # replace (or add) only these rows of the committed table
        old = (RESULTS / "task_missions.md").read_text().splitlines()
        new_rows = {ln.split(" | ")[0][2:]: ln for ln in lines[head:]}
        table = [i for i, ln in enumerate(old) if ln.startswith("| ")]
        kept = [new_rows.pop(ln.split(" | ")[0][2:], ln) if i in table else ln for i, ln in enumerate(old)]
        at = table[-1] + 1
        kept[at:at] = list(new_rows.values())
        kept = [ln for ln in kept if not ln.startswith(("`assembled_relay", "Rows "))]
        while kept and not kept[-1]:
            kept.pop()
        lines = [*kept, "", f"Rows {', '.join(args.only)} re-run alone (`--only`, --runs {args.runs}; load "
                 f"{os.getloadavg()[0]:.1f} at the end); the others as measured before."]
    lines += ["", *notes]
    if base_lines:
        lines += ["", "Output of the other checkout (`--base`) against this one's first run:", "",
                  "| mission | folder |", "|---|---|", *base_lines, "",
                  "`plan_time_s` is the wall-clock planning time the refinement records per swing; task-mission "
                  "trajectories now leave it out (two runs of a checkout that writes it differ there)."]
    atomic_write(RESULTS / "task_missions.md", "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
