"""Motion refinement speed: route 9 -> 21 on the paper truss into a checked joint trajectory.

Run: python benchmarks/bench_motion.py [--quick]
Writes benchmarks/results/motion.md and motion_*.csv. Four parts:

1. ``plan_motion`` with default options, split into route planning, scene construction,
   grips (IK), swings (OMPL or direct) and time parameterisation;
2. OMPL planners compared on the same route with OMPL forced on every swing; each seed
   runs in its own subprocess (all planners in turn, so they share the machine's load),
   since some planners crash or never return there;
3. the route planner's effect (astar, fusion-aco, aco);
4. harder scenes: a crate across the direct route, a generated truss with blocked nodes.

The split of part 1 wraps the functions ``trussmp.motion.refine`` calls (same objects,
timed on the way through); the wrappers cost well under a millisecond per plan.
"""

from __future__ import annotations

import argparse
import json
import queue
import statistics
import subprocess
import sys
import threading
import time
from collections import defaultdict
from contextlib import contextmanager
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import RESULTS, atomic_write, machine, spread, versions, write_csv

import trussmp as tm
from trussmp.motion import refine as _refine  # profiling only: wraps a private step to time it

START, GOAL = 9, 21
ROUTE = [9, 16, 18, 19, 21]  # the A* route 9 -> 21 (checked at run time)
PLANNERS = ["RRT", "RRTConnect", "RRTstar", "PRM", "BITstar", "KPIECE1", "BKPIECE1", "LBKPIECE1", "FMT", "AORRTC",
            "InformedRRTstar", "SORRTstar", "BFMT"]
QUICK_PLANNERS = ["RRT", "RRTConnect", "PRM"]
OMPL_SAFETY_STOP_S = 10.0  # the optimising planners run to their check budget; this only stops a hang
OMPL_CHECKS = 10000
HANG_TIMEOUT_S = 40.0  # one refinement is bounded by ~10 grip tries x 3 attempts x 1 s
GIVE_UP_AFTER = 2  # a planner with no success in its first 2 seeds is not run on more


# ---------------------------------------------------------------------------------------------
# timing of the pieces plan_motion / refine_route call


@contextmanager
def timed_pieces():
    """Accumulate wall time (and calls) of the functions the refinement calls, by piece."""
    acc: dict[str, float] = defaultdict(float)
    names = {"build_step_graph": "graph", "Scene": "scene", "plan_route": "route", "refine_route": "refine",
             "plan_swing": "swing", "time_parameterise": "timing"}
    saved = {n: getattr(_refine, n) for n in names}
    saved_ik = _refine._Refiner.ik

    def wrap(fn, key):
        def inner(*a, **k):
            t = time.perf_counter()
            try:
                out = fn(*a, **k)
            finally:
                acc[key] += time.perf_counter() - t
                acc[key + "_calls"] += 1
            if key == "swing" and not out.ok:
                acc["swing_failed"] += 1
            return out
        return inner

    for n, key in names.items():
        setattr(_refine, n, wrap(saved[n], key))
    _refine._Refiner.ik = wrap(saved_ik, "ik")
    try:
        yield acc
    finally:
        for n, fn in saved.items():
            setattr(_refine, n, fn)
        _refine._Refiner.ik = saved_ik


def swing_rows(traj) -> list[dict]:
    return [{"index": s["index"], "holding_node": s["holding_node"], "from_node": s["from_node"],
             "to_node": s["to_node"], "method": s["method"], "plan_time_s": s["plan_time_s"],
             "waypoints": s["waypoints"], "joint_path_length_rad": s["joint_path_length_rad"],
             "t_start": s["t_start"], "t_end": s["t_end"]} for s in traj.swings]


def fmt_s(s: dict, digits: int = 3, scale: float = 1.0) -> tuple[str, str, str]:
    f = f"{{:.{digits}f}}"
    return (f.format(s["median"] * scale), f"{f.format(s['q1'] * scale)}-{f.format(s['q3'] * scale)}",
            f"{f.format(s['min'] * scale)}-{f.format(s['max'] * scale)}")


# ---------------------------------------------------------------------------------------------
# 1. end to end


def end_to_end(seeds: list[int]) -> tuple[list[dict], list[dict]]:
    truss, robot = tm.load_truss("paper"), tm.load_robot("default")
    opt = tm.RefineOptions(swing=tm.SwingOptions(planner="RRTConnect", direct_first=True))
    tm.plan_motion(truss, START, GOAL, robot, options=opt, rng=10_000)  # warm-up: imports, first FCL objects
    rows, swings = [], []
    for seed in seeds:
        with timed_pieces() as acc:
            t0 = time.perf_counter()
            mp = tm.plan_motion(truss, START, GOAL, robot, route_planner="astar", options=opt, rng=seed)
            wall = time.perf_counter() - t0
        tr = mp.trajectory
        chk = tm.check_trajectory(tr, truss, robot).ok if tr is not None else False
        refine = acc["refine"]
        rows.append({"seed": seed, "status": str(mp.status), "route": "-".join(map(str, mp.route.nodes)),
                     "routes_tried": len(mp.routes_tried), "total_s": mp.time_s, "wall_s": wall,
                     "route_s": acc["graph"] + acc["route"], "graph_s": acc["graph"], "plan_route_s": acc["route"],
                     "scene_s": acc["scene"], "refine_s": refine, "ik_s": acc["ik"], "ik_calls": int(acc["ik_calls"]),
                     "swing_s": acc["swing"], "swing_calls": int(acc["swing_calls"]),
                     "swing_failed": int(acc["swing_failed"]), "timing_s": acc["timing"],
                     "refine_other_s": refine - acc["ik"] - acc["swing"] - acc["timing"],
                     "duration_s": tr.duration if tr else float("nan"), "samples": len(tr) if tr else 0,
                     "check_ok": chk})
        if tr is not None:
            swings += [{"seed": seed} | s for s in swing_rows(tr)]
    return rows, swings


# ---------------------------------------------------------------------------------------------
# 2. OMPL planners (worker side runs in a subprocess per seed)


def ompl_worker(seed: int, planners: list[str]) -> None:
    truss, robot = tm.load_truss("paper"), tm.load_robot("default")
    t = time.perf_counter()
    scene = tm.Scene(truss, robot, tm.RefineOptions().margin)
    scene_s = time.perf_counter() - t
    for name in planners:
        print(json.dumps({"start": name}), flush=True)
        opt = tm.RefineOptions(swing=tm.SwingOptions(planner=name, direct_first=False, max_checks=OMPL_CHECKS,
                                                     time_limit=OMPL_SAFETY_STOP_S))
        out: dict = {"planner": name, "seed": seed, "scene_s": scene_s}
        try:
            with timed_pieces() as acc:
                t = time.perf_counter()
                tr, fail = tm.refine_route(truss, ROUTE, robot, scene, opt, rng=seed)
                out["refine_s"] = time.perf_counter() - t
        except Exception as e:  # an OMPL planner that raises is reported, not fatal
            out |= {"error": f"{type(e).__name__}: {e}"}
            print(json.dumps(out), flush=True)
            continue
        out |= {"ok": tr is not None, "failure": str(fail) if fail else "",
                "swing_calls": int(acc["swing_calls"]), "swing_failed": int(acc["swing_failed"]),
                "swing_s": acc["swing"], "ik_s": acc["ik"]}
        if tr is not None:
            out |= {"duration_s": tr.duration, "check_ok": tm.check_trajectory(tr, truss, robot).ok,
                    "swings": swing_rows(tr)}
        print(json.dumps(out), flush=True)


def _run_worker(seed: int, planners: list[str]) -> list[dict]:
    """Run planners for one seed in a subprocess; a crash or hang ends that planner's run there."""
    results: list[dict] = []
    todo = list(planners)
    while todo:
        proc = subprocess.Popen([sys.executable, __file__, "--ompl-worker", str(seed), ",".join(todo)],
                                stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        lines: queue.Queue = queue.Queue()

        def pump(p=proc, q=lines):
            for line in p.stdout:
                q.put(line)
            q.put(None)

        threading.Thread(target=pump, daemon=True).start()
        current, t_start = None, time.perf_counter()
        while True:
            try:
                line = lines.get(timeout=HANG_TIMEOUT_S)
            except queue.Empty:
                proc.kill()
                proc.wait()
                results.append({"planner": current, "seed": seed, "error": f"no return within {HANG_TIMEOUT_S:.0f} s "
                                f"(killed)", "refine_s": time.perf_counter() - t_start})
                break
            if line is None:
                rc = proc.wait()
                if current is not None:
                    results.append({"planner": current, "seed": seed, "error": f"process died (exit code {rc})",
                                    "refine_s": time.perf_counter() - t_start})
                break
            msg = json.loads(line)
            if "start" in msg:
                current, t_start = msg["start"], time.perf_counter()
                todo.remove(current)
            else:
                results.append(msg)
                current = None
        proc.stdout.close()
    return results


def ompl_compare(seeds: list[int], planners: list[str]) -> list[dict]:
    rows: list[dict] = []
    dropped: set[str] = set()
    for i, seed in enumerate(seeds):
        active = [p for p in planners if p not in dropped]
        for r in _run_worker(seed, active):
            rows.append(r)
            print(f"  seed {seed} {r['planner']:16s} ok={r.get('ok')} {r.get('refine_s', 0):.2f}s "
                  f"{r.get('error') or r.get('failure', '')}", flush=True)
            if "error" in r:  # crashed / hung / raised: not run again
                dropped.add(r["planner"])
        if i + 1 == GIVE_UP_AFTER:
            for p in active:
                if not any(r.get("ok") for r in rows if r["planner"] == p):
                    dropped.add(p)
    return rows


# ---------------------------------------------------------------------------------------------
# 3. route planners and 4. harder scenes


def motion_runs(case: str, truss, start: int, goal: int, seeds: list[int], route_planner: str = "astar") -> list[dict]:
    robot = tm.load_robot("default")
    rows = []
    for seed in seeds:
        with timed_pieces() as acc:
            mp = tm.plan_motion(truss, start, goal, robot, route_planner=route_planner, rng=seed)
        tr = mp.trajectory
        found_route = mp.route is not None and mp.route.found
        rows.append({"case": case, "route_planner": route_planner, "seed": seed, "status": str(mp.status),
                     "route": "-".join(map(str, mp.route.nodes)) if found_route else "",
                     "route_steps": len(mp.route.nodes) - 1 if found_route else 0,
                     "route_length_m": mp.route.length if found_route else float("nan"),
                     "routes_tried": len(mp.routes_tried), "replans": len(mp.failures),
                     "failures": "; ".join(map(str, mp.failures)), "total_s": mp.time_s,
                     "route_s": acc["graph"] + acc["route"], "refine_s": acc["refine"], "swing_s": acc["swing"],
                     "ik_s": acc["ik"],
                     "swing_calls": int(acc["swing_calls"]), "swing_failed": int(acc["swing_failed"]),
                     "duration_s": tr.duration if tr else float("nan"),
                     "check_ok": tm.check_trajectory(tr, truss, robot).ok if tr else False})
    return rows


def hard_scenes() -> dict[str, tuple]:
    paper = tm.load_truss("paper")
    box = tm.Box("crate", center=paper.xyz[paper.index(18)] + [0, 0, 0.15], size=np.array([0.5, 0.5, 0.4]))
    prism = tm.triangular_prism(6, 6, 2)
    blocked = {17, 25, 33, 41}  # on the straight A* route 1 -> 98 (level 0 diagonal)
    return {"paper + crate at node 18": (paper.with_obstacles([box]), START, GOAL, "crate 0.5 x 0.5 x 0.4 m centred "
                                         "0.15 m above node 18"),
            "prism 6x6x2, blocked nodes": (prism.with_blocked(blocked), 1, prism.n_nodes,
                                           f"blocked nodes {sorted(blocked)}")}


# ---------------------------------------------------------------------------------------------
# report


def _med(values) -> float:
    v = [x for x in values if x == x]
    return statistics.median(v) if v else float("nan")


def report(args, seeds, e2e, e2e_sw, ompl_rows, planners, route_rows, aco_seeds, hard_rows, hard_desc) -> str:
    q = "--quick" if args.quick else ""
    L = ["# Motion refinement speed", "",
         f"Machine: {machine()}. {versions('numpy', 'ompl', 'python-fcl', 'pin')}.",
         f"Command: `python benchmarks/bench_motion.py{(' ' + q) if q else ''}`. Seeds: part 1 {seeds['e2e']}, "
         f"parts 2-4 {seeds['other']} (route planners: {aco_seeds}).",
         "The machine is shared and noisy: tables give median, q1-q3 and min-max; ratios compare medians "
         "measured in the same run.",
         "OMPL's random generator is seeded once per process (from the first seed); parts 1, 3 and 4 run in one "
         "process, part 2 in one process per seed.", ""]
    # ---- part 1
    ok = [r for r in e2e if r["status"] == "FOUND"]
    L += ["## 1. End to end: `plan_motion(paper, 9, 21)`, default options", "",
          "Options: route planner astar, `SwingOptions(planner=\"RRTConnect\", direct_first=True)` "
          "(the defaults). One warm-up call first (imports, first FCL objects).",
          f"Found: {len(ok)}/{len(e2e)}; routes: {sorted({r['route'] for r in e2e})}; "
          f"routes tried per plan: {sorted({r['routes_tried'] for r in e2e})}; "
          f"`check_trajectory` ok: {sum(r['check_ok'] for r in e2e)}/{len(e2e)}.", "",
          "| piece | median (ms) | q1-q3 | min-max | share of total (median) |", "|---|---|---|---|---|"]
    parts = [("total (`MotionPlan.time_s`, target < 2000 ms)", "total_s"),
             ("route planning (step graph + A*)", "route_s"), ("  step graph", "graph_s"),
             ("  A* query", "plan_route_s"), ("scene construction (FCL objects)", "scene_s"),
             ("refinement (`refine_route`)", "refine_s"), ("  grips: IK (dock, retreat, approach)", "ik_s"),
             ("  swings: direct check or OMPL", "swing_s"), ("  time parameterisation", "timing_s"),
             ("  rest (stance checkers, motion checks, assembly)", "refine_other_s")]
    tot = _med(r["total_s"] for r in e2e)
    for label, key in parts:
        s = spread([r[key] for r in e2e])
        m, iq, mm = fmt_s(s, 1, 1e3)
        L.append(f"| {label} | {m} | {iq} | {mm} | {s['median'] / tot:.0%} |")
    dur = spread([r["duration_s"] for r in ok]) if ok else None
    if dur:
        m, iq, mm = fmt_s(dur, 2)
        L += ["", f"Trajectory duration: median {m} s [{iq}], min-max {mm} s (includes 0.5 s dwell per grip). "
              f"IK calls per plan: median {_med(r['ik_calls'] for r in e2e):.0f}; swing plans per plan: median "
              f"{_med(r['swing_calls'] for r in e2e):.0f} (failed: {sum(r['swing_failed'] for r in e2e)} in all)."]
    L += ["", "Per swing (over seeds):", "",
          "| swing | holding node | from | to node | method (count over seeds) | plan time median (ms) | q1-q3 | "
          "min-max | joint path (rad, median) |", "|---|---|---|---|---|---|---|---|---|"]
    by_k: dict[int, list[dict]] = defaultdict(list)
    for s in e2e_sw:
        by_k[s["index"]].append(s)
    for k in sorted(by_k):
        v = by_k[k]
        methods = defaultdict(int)
        for s in v:
            methods[s["method"]] += 1
        m, iq, mm = fmt_s(spread([s["plan_time_s"] for s in v]), 1, 1e3)
        L.append(f"| {k} | {v[0]['holding_node']} | {v[0]['from_node'] or '-'} | {v[0]['to_node']} | "
                 f"{', '.join(f'{a} {b}' for a, b in sorted(methods.items()))} | {m} | {iq} | {mm} | "
                 f"{_med(s['joint_path_length_rad'] for s in v):.2f} |")
    # ---- part 2
    L += ["", f"## 2. OMPL planners on the same four swings (route {'-'.join(map(str, ROUTE))})", "",
          f"`SwingOptions(planner=NAME, direct_first=False, max_checks={OMPL_CHECKS})`, other options default "
          "(3 attempts per swing, fixed shortcut passes, dense re-validation). Scene built once per process and passed "
          "to `refine_route`, so refinement time excludes scene construction (scene build: median "
          f"{_med(r.get('scene_s', float('nan')) for r in ompl_rows) * 1e3:.1f} ms). "
          "A failed swing makes the refinement back off and try other grips, so failing planners cost several "
          f"times the limit. A planner that crashed, hung (no answer within {HANG_TIMEOUT_S:.0f} s) or raised is "
          f"not run again; one with no success in its first {GIVE_UP_AFTER} seeds is not run on more.",
          "Joint path = the swing's waypoints after OMPL simplification, including the retreat/approach segments "
          "(sum of L2 joint steps). Swing time = plan time of one swing (successful runs); ratios to RRT are of "
          "medians from this run.", "",
          "| planner | success | swing time median (ms) | q1-q3 | refinement median (s) | q1-q3 | min-max | "
          "refinement / RRT | swing / RRT | joint path per route (rad, median) | duration (s, median) | "
          "check ok | note |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    stats = {}
    for p in planners:
        runs = [r for r in ompl_rows if r["planner"] == p]
        good = [r for r in runs if r.get("ok")]
        sw = [s["plan_time_s"] for r in good for s in r["swings"]]
        stats[p] = {"runs": runs, "good": good, "sw": _med(sw) if sw else float("nan"),
                    "sw_spread": spread(sw) if sw else None,
                    "ref": spread([r["refine_s"] for r in good]) if good else None}
    base = stats.get("RRT")
    for p in planners:
        st = stats[p]
        runs, good = st["runs"], st["good"]
        if not runs:
            continue
        errors = sorted({r["error"] for r in runs if "error" in r})
        fails = sorted({r["failure"] for r in runs if r.get("failure")})
        note = "; ".join(errors + ([f"failures: {fails[0]}" + (f" (+{len(fails) - 1} more)" if len(fails) > 1 else "")]
                                   if fails else []))
        if p in ("RRTstar", "InformedRRTstar", "SORRTstar", "BITstar", "AORRTC") and good:
            note = "optimising: runs to its check budget" + (
                "; " + note if note else "")
        if st["ref"] is None:
            L.append(f"| {p} | {len(good)}/{len(runs)} | - | - | - | - | - | - | - | - | - | - | {note} |")
            continue
        swm, swiq, _ = fmt_s(st["sw_spread"], 0, 1e3)
        rm, riq, rmm = fmt_s(st["ref"], 2)
        r1 = st["ref"]["median"] / base["ref"]["median"] if base and base["ref"] else float("nan")
        r2 = st["sw"] / base["sw"] if base and base["ref"] else float("nan")
        jpl = _med(sum(s["joint_path_length_rad"] for s in r["swings"]) for r in good)
        L.append(f"| {p} | {len(good)}/{len(runs)} | {swm} | {swiq} | {rm} | {riq} | {rmm} | {r1:.2f} | {r2:.2f} | "
                 f"{jpl:.2f} | {_med(r['duration_s'] for r in good):.1f} | "
                 f"{sum(bool(r.get('check_ok')) for r in good)}/{len(good)} | {note} |")
    # ---- part 3
    L += ["", "## 3. Route planner effect: `plan_motion(paper, 9, 21, route_planner=...)`, default options", "",
          "| route planner | success | route length (m, median) | steps (median) | routes tried (median, max) | "
          "total time median (s) | q1-q3 | min-max | duration (s, median) | check ok |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for rp in dict.fromkeys(r["route_planner"] for r in route_rows):
        v = [r for r in route_rows if r["route_planner"] == rp]
        good = [r for r in v if r["status"] == "FOUND"]
        m, iq, mm = fmt_s(spread([r["total_s"] for r in v]), 2)
        L.append(f"| {rp} | {len(good)}/{len(v)} | {_med(r['route_length_m'] for r in good):.3f} | "
                 f"{_med(r['route_steps'] for r in good):.0f} | {_med(r['routes_tried'] for r in v):.0f}, "
                 f"{max(r['routes_tried'] for r in v)} | {m} | {iq} | {mm} | "
                 f"{_med(r['duration_s'] for r in good):.1f} | {sum(r['check_ok'] for r in good)}/{len(good)} |")
    L += ["", "Routes found (count over seeds):", ""]
    for rp in dict.fromkeys(r["route_planner"] for r in route_rows):
        c = defaultdict(int)
        for r in route_rows:
            if r["route_planner"] == rp:
                c[r["route"] if r["status"] == "FOUND" else r["status"]] += 1
        L.append(f"- {rp}: " + ", ".join(f"{k} x{n}" for k, n in sorted(c.items(), key=lambda x: -x[1])))
    # ---- part 4
    L += ["", "## 4. Harder scenes (astar, default options)", "",
          "| scene | start -> goal | success | routes tried (median, max) | total time median (s) | q1-q3 | min-max | "
          "swing time (s, median) | IK time (s, median) | swing plans (median) | failed swing plans (median) | "
          "route (most common) | duration (s, median) | "
          "check ok |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for case, desc in hard_desc.items():
        v = [r for r in hard_rows if r["case"] == case]
        good = [r for r in v if r["status"] == "FOUND"]
        m, iq, mm = fmt_s(spread([r["total_s"] for r in v]), 2)
        routes = defaultdict(int)
        for r in good:
            routes[r["route"]] += 1
        common = max(routes, key=routes.get) if routes else "-"
        L.append(f"| {case} ({desc[1]}) | {desc[0]} | {len(good)}/{len(v)} | {_med(r['routes_tried'] for r in v):.0f}, "
                 f"{max(r['routes_tried'] for r in v)} | {m} | {iq} | {mm} | {_med(r['swing_s'] for r in v):.2f} | "
                 f"{_med(r['ik_s'] for r in v):.2f} | {_med(r['swing_calls'] for r in v):.0f} | "
                 f"{_med(r['swing_failed'] for r in v):.0f} | {common} ({routes.get(common, 0)}/{len(v)}) | "
                 f"{_med(r['duration_s'] for r in good):.1f} | {sum(r['check_ok'] for r in good)}/{len(good)} |")
    return "\n".join(L) + "\n"


def figures() -> None:
    """Figs. 19-22 (joint angle, velocity, acceleration) of the 9 -> 21 plan and of the crate scene."""
    try:
        from trussmp import plot_joints, plot_routes
    except ImportError as exc:  # matplotlib missing
        print(f"no figures: {exc}")
        return
    robot = tm.load_robot("default")
    paper = tm.load_truss("paper")
    plan = tm.plan_motion(paper, START, GOAL, robot, rng=1)
    plot_joints(plan.trajectory, RESULTS / "motion_joints.png", title="joint motion, route 9 -> 21 (seed 1)")
    truss, s, g, _ = hard_scenes()[next(iter(hard_scenes()))]
    crate = tm.plan_motion(truss, s, g, robot, rng=1)
    plot_routes(truss, {"A* without the crate": plan.route.nodes, "refined around the crate": crate.route.nodes},
                RESULTS / "motion_crate_routes.png")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--figures-only", action="store_true", help="only redraw the figures")
    ap.add_argument("--ompl-worker", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.ompl_worker:
        ompl_worker(int(args.ompl_worker[0]), args.ompl_worker[1].split(","))
        return
    if args.figures_only:
        figures()
        return
    n1, n2 = (3, 2) if args.quick else (15, 10)
    seeds1, seeds2 = list(range(1, n1 + 1)), list(range(1, n2 + 1))
    # ACO-based routes make plan_motion replan many times (tens of seconds per plan): fewer seeds
    fusion_seeds, aco_seeds = (seeds2[:1], []) if args.quick else (seeds2[:5], seeds2[:2])
    g = tm.build_step_graph(tm.load_truss("paper"), 0, 1.41)
    assert tm.plan_route(g, START, GOAL, "astar").nodes == ROUTE, "A* route 9 -> 21 changed"
    t_all = time.perf_counter()

    print("1. end to end", flush=True)
    e2e, e2e_sw = end_to_end(seeds1)
    write_csv(RESULTS / "motion_e2e.csv", e2e)
    write_csv(RESULTS / "motion_e2e_swings.csv", e2e_sw)

    print("2. OMPL planners", flush=True)
    planners = QUICK_PLANNERS if args.quick else PLANNERS
    ompl_rows = ompl_compare(seeds2, planners)
    flat = []
    for r in ompl_rows:
        base = {k: r.get(k, "") for k in ("planner", "seed", "ok", "refine_s", "scene_s", "swing_s", "ik_s",
                                          "swing_calls", "swing_failed", "duration_s", "check_ok", "failure", "error")}
        for s in r.get("swings") or [{}]:
            flat.append(base | {f"swing_{k}": s.get(k, "") for k in ("index", "holding_node", "to_node", "method",
                                                                     "plan_time_s", "waypoints",
                                                                     "joint_path_length_rad")})
    write_csv(RESULTS / "motion_ompl.csv", flat)

    print("3. route planners", flush=True)
    paper = tm.load_truss("paper")
    route_rows = []
    for rp, ss in (("astar", seeds2), ("fusion-aco", fusion_seeds), ("aco", aco_seeds)):
        if ss:
            route_rows += motion_runs("paper 9->21", paper, START, GOAL, ss, rp)
            print(f"  {rp} done", flush=True)
    write_csv(RESULTS / "motion_route_planners.csv", route_rows)

    print("4. harder scenes", flush=True)
    scenes = hard_scenes()
    hard_rows, hard_desc = [], {}
    for case, (truss, s, gl, desc) in scenes.items():
        hard_rows += motion_runs(case, truss, s, gl, seeds2)
        hard_desc[case] = (f"{s} -> {gl}", desc)
        print(f"  {case} done", flush=True)
    write_csv(RESULTS / "motion_hard.csv", hard_rows)

    text = report(args, {"e2e": f"{seeds1[0]}..{seeds1[-1]}", "other": f"{seeds2[0]}..{seeds2[-1]}"}, e2e, e2e_sw,
                  ompl_rows, planners, route_rows,
                  f"fusion-aco {fusion_seeds}, aco {aco_seeds or 'not run with --quick'}",
                  hard_rows, hard_desc)
    text += f"\nWall time of this run: {time.perf_counter() - t_all:.0f} s.\n"
    text += "\nFigures: `motion_joints.png` (Figs. 19-22 for the 9 -> 21 plan), `motion_crate_routes.png`.\n"
    atomic_write(RESULTS / "motion.md", text)
    figures()
    print(text)


if __name__ == "__main__":
    main()
