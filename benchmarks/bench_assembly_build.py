"""Assembly builds executed as joint motions: `trussmp assemble --execute` on the paper truss with members taken out.

Each case writes the start truss (the paper truss without the case's struts) and runs, in a fresh process,
``trussmp assemble --truss START --target paper --depot D --robots R --execute --json --out DIR`` (the
route-level plan, its task lists executed, a stand that fails banned and the build replanned, up to
``--rounds`` executions; the executed folder checked from its files). The table gives per case the status,
the executions it took, the stands banned, the route-level and executed makespans, the process's wall
time (median and range over ``--runs``) and how many distinct assembly.json + motion folders the runs wrote.

    python benchmarks/bench_assembly_build.py [--runs 1] [--rounds 8] [--only CASE ...]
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
#: case -> (struts taken out of the paper truss, rack node, robots' start nodes)
CASES = {
    "corner_2": (((17, 24), (23, 24)), 6, "2,5"),
    "side_2": (((13, 20), (14, 19)), 4, "7,12"),
    "corner_4": (((17, 24), (23, 24), (22, 23), (18, 23)), 6, "2,5"),
    "corner_4_three_robots": (((17, 24), (23, 24), (22, 23), (18, 23)), 6, "2,5,10"),
    "top_6": (((17, 24), (23, 24), (22, 23), (18, 23), (17, 18), (16, 17)), 6, "2,5,10"),
}


def _start(tmp: Path, case: str) -> Path:
    import numpy as np

    sys.path.insert(0, str(ROOT))
    import trussmp as tm
    from trussmp.truss import Truss, save_truss

    paper = tm.load_truss("paper")
    gone = {tuple(sorted(m)) for m in CASES[case][0]}
    keep = [e for e in paper.struts.tolist() if (min(e), max(e)) not in gone]
    start = Truss(paper.node_ids, paper.xyz, np.array(keep), node_radius=paper.node_radius,
                  strut_radius=paper.strut_radius, name=f"paper_less_{case}")
    save_truss(start, tmp / f"{case}.json")
    return tmp / f"{case}.json"


def _digest(folder: Path) -> str:
    h = hashlib.sha256()
    for f in sorted(p for p in folder.rglob("*") if p.is_file()):
        h.update(str(f.relative_to(folder)).encode())
        data = f.read_bytes()
        h.update(data)
    return h.hexdigest()[:12]


def _table(rows: dict[str, dict], args: argparse.Namespace, cases: list[str], final: bool = False) -> None:
    """Write the table of the cases measured so far (after each case: a stopped run keeps its rows); with
    ``--only`` the other cases' rows of the committed table stay as they were measured."""
    old = (RESULTS / "assembly_build.md").read_text().splitlines() if (RESULTS / "assembly_build.md").is_file() else []
    kept = [ln for ln in old if ln.startswith("| ") and ln.split(" | ")[0][2:] in CASES
            and ln.split(" | ")[0][2:] not in rows] if args.only else []
    rows = {c: r for c, r in rows.items() if r["wall"]}
    lines = ["# Assembly builds executed as joint motions", "",
             f"Machine: {machine()}; {versions('numpy', 'ompl', 'pin')}; load {os.getloadavg()[0]:.1f} at the end "
             "(the 2 cores shared: absolute times are inflated).",
             f"Command: `python benchmarks/bench_assembly_build.py --runs {args.runs} --rounds {args.rounds}"
             + (f" --only {' '.join(cases)}" if args.only else "") + "`"
             + (" (the other rows as measured before)" if kept else "") + "; each case in a fresh process "
             "(`trussmp assemble ... --execute --json`), seed 1.", "",
             "| case | members | robots | status | executions | stands banned | route makespan, s "
             "| executed makespan, s | checked from files | wall time median (min-max), s | distinct outputs |",
             "|---|---|---|---|---|---|---|---|---|---|---|", *kept]
    for c, r in rows.items():
        miss, _depot, robots = CASES[c]
        w = spread(r["wall"])
        bans = "; ".join(f"{a}-{b} {role} {s1}" + (f"->{s2}" if role == "handover" else "")
                         for a, b, role, s1, s2 in r["avoid"]) or "-"
        rm, mm = (("-" if v is None else f"{float(v):.1f}") for v in (r["route_makespan"], r["motion_makespan"]))
        lines.append(f"| {c} | {len(miss)} | {robots} | {r['status']} | {r['rounds']} | {bans} | {rm} | {mm} | "
                     f"{r['verified']} | "
                     f"{w['median']:.1f} ({w['min']:.1f}-{w['max']:.1f}) | {len(r['digests'])} of {args.runs} |")
    lines += ["", "Cases: the paper truss without the struts named, rack at the node named, robots' start nodes:", ""]
    lines += [f"- `{c}`: without {', '.join(f'{a}-{b}' for a, b in miss)}; rack at node {d}; robots on {rb}"
              for c, (miss, d, rb) in CASES.items() if c in rows or any(ln.startswith(f"| {c} |") for ln in kept)]
    kept_cases = {ln.split(" | ")[0][2:] for ln in kept}
    start = old.index("Why the others end as they do (the last round's reason):") if kept_cases and \
        "Why the others end as they do (the last round's reason):" in old else len(old)
    fails = [ln for ln in old[start + 1:] if ln.startswith("- `") and ln[3:].split("`")[0] in kept_cases]
    fails += [f"- `{c}`: {r['reason']}" for c, r in rows.items() if r["status"] not in ("FOUND", "PARTIAL")]
    if fails:
        lines += ["", "Why the others end as they do (the last round's reason):", "", *fails]
    atomic_write(RESULTS / "assembly_build.md", "\n".join(lines) + "\n")
    if final:
        print("\n".join(lines))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=8)
    ap.add_argument("--only", nargs="+", choices=list(CASES), default=None)
    args = ap.parse_args()
    cases = args.only or list(CASES)
    rows: dict[str, dict] = {c: {"wall": [], "digests": set()} for c in cases}
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    with tempfile.TemporaryDirectory() as tmp:
        starts = {c: _start(Path(tmp), c) for c in cases}
        for k in range(args.runs):
            for c in cases:
                _miss, depot, robots = CASES[c]
                out = Path(tmp) / f"{c}_{k}"
                w0 = time.perf_counter()
                p = subprocess.run([sys.executable, "-W", "ignore", "-m", "trussmp", "assemble", "--truss",
                                    str(starts[c]), "--target", "paper", "--depot", str(depot), "--robots", robots,
                                    "--execute", "--rounds", str(args.rounds), "--json", "--out", str(out)],
                                   env=env, capture_output=True, text=True, check=False)
                wall = time.perf_counter() - w0
                doc = json.loads(p.stdout) if p.stdout.strip().startswith("{") else {"reason": p.stderr[-300:]}
                ex = doc.get("execution", {})
                r = rows[c]
                r["wall"].append(wall)
                r |= {"status": ex.get("status", doc.get("status", "?")), "reason": ex.get("reason", "")[:240],
                      "rounds": len(ex.get("rounds", [])), "avoid": ex.get("avoid", []),
                      "installs": len(doc.get("installs", [])), "route_makespan": doc.get("makespan_s"),
                      "motion_makespan": (ex.get("rounds") or [{}])[-1].get("motion_makespan_s"),
                      "verified": ex.get("verified")}
                if p.returncode == 0:
                    r["digests"].add(_digest(out))
                print(c, k, r["status"], f"{wall:.1f} s", flush=True)
                _table(rows, args, cases)
    _table(rows, args, cases, final=True)


if __name__ == "__main__":
    main()
