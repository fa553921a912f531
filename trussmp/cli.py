"""The ``trussmp`` command: thin wrappers over the public API.

Exit codes: 0 success, 2 bad input, 3 no route / no plan.
"""

from __future__ import annotations

import argparse
import atexit
import dataclasses
import logging
import os
import sys
from typing import Any, NoReturn

from . import interrupt
from .cliargs import add_reach, seed_type
from .errors import OptionError, TrussmpError

EXIT_OK, EXIT_BAD_INPUT, EXIT_NO_ROUTE = 0, 2, 3


class UsageError(SystemExit):
    """A command line argparse refuses; ``message`` is the one-line reason (exit 2)."""

    def __init__(self, message: str) -> None:
        super().__init__(EXIT_BAD_INPUT)
        self.message = message


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2; argparse may quote a whole argument
        message = " ".join(message.split())
        message = message if len(message) <= 200 else message[:197] + "..."
        sys.stderr.write(f"trussmp: error: {message}\n")
        raise UsageError(message)


def _parse_options(planner: str, pairs: list[str], extra: dict[str, Any]) -> Any:
    """Build the planner's options dataclass from ``key=value`` pairs and named flags."""
    from .routing import get_planner

    cls = get_planner(planner).options
    fields = {f.name: f for f in dataclasses.fields(cls)}
    kw: dict[str, Any] = {}
    for key, value in extra.items():
        if value is not None:
            if key not in fields:
                raise OptionError(f"--{key.replace('_', '-')}: planner {planner!r} has no option {key!r}")
            kw[key] = value
    from .safe_input import parse_json, short

    for pair in pairs:
        if "=" not in pair:
            raise OptionError(f"--option {short(pair)}: expected key=value")
        key, raw = pair.split("=", 1)
        key = key.strip().replace("-", "_")
        if key not in fields:
            known = ", ".join(fields) or "none"
            raise OptionError(f"--option {short(key)}: planner {planner!r} has no such option (known: {known})")
        try:
            kw[key] = parse_json(raw, f"--option {key}", OptionError)
        except OptionError:  # not JSON: the text itself (a choice such as heuristic=goal)
            kw[key] = raw
    try:
        return cls(**kw)
    except TypeError as exc:
        raise OptionError(f"options for {planner!r}: {exc}") from None


def _print_json(obj: Any) -> None:
    """Print ``obj`` as one line of strict JSON (non-finite numbers become null)."""
    from .files import dumps_strict

    sys.stdout.write(dumps_strict(obj) + "\n")


def _cmd_route(args: argparse.Namespace) -> int:
    from .routing import list_planners, plan_route
    from .routing.base import Objective
    from .steps import build_step_graph
    from .truss import load_truss

    if args.list_planners:
        rows = [{"name": p.name, "exact": p.exact, "description": p.description} for p in list_planners()]
        if args.json:
            _print_json(rows)
        else:
            for r in rows:
                print(f"{r['name']:12s} {r['description']}")
        return EXIT_OK
    for flag in ("truss", "start", "goal"):
        if getattr(args, flag) is None:
            raise OptionError(f"--{flag} is required")
    truss = load_truss(args.truss)
    graph = build_step_graph(truss, args.reach_min, args.reach_max)
    options = _parse_options(args.planner, args.option, {"ants": args.ants, "iterations": args.iterations})
    objective = Objective(args.objective, turn_penalty=args.turn_penalty)
    res = plan_route(graph, args.start, args.goal, args.planner, options, rng=args.seed, objective=objective,
                     time_limit=args.time_limit)
    if args.json:
        _print_json(res.to_dict())
    else:
        print(f"planner {res.planner}  status {res.status}  time {res.time_s * 1e3:.2f} ms")
        if res.found:
            print("route   " + " -> ".join(map(str, res.nodes)))
            print(f"length  {res.length * 1000:.2f} mm in {res.steps} steps, {res.turns} turns; "
                  f"cost ({res.objective}) {res.cost:.6g}; Eq. 20 index {res.index:.3f}")
        if res.history:
            h = res.history
            print(f"convergence over {len(h)} iterations: best {h[0]['best_cost']:.6g} -> {h[-1]['best_so_far']:.6g}"
                  f"; first best at iteration {res.extra.get('first_best_iteration')}, all ants agree at "
                  f"{res.extra.get('converged_iteration')}")
        if res.message:
            print(res.message)
    return EXIT_OK if res.found else EXIT_NO_ROUTE


def _cmd_truss_info(args: argparse.Namespace) -> int:
    from .steps import build_step_graph
    from .truss import load_truss

    truss = load_truss(args.file)
    graph = build_step_graph(truss, args.reach_min, args.reach_max)
    info = truss.info() | {"steps": graph.n_steps, "reach_m": [graph.reach_min, graph.reach_max],
                           "source": str(truss.source)}
    if args.json:
        _print_json(info)
    else:
        bounds: Any = info["bounds_m"]
        lo, hi = bounds
        print(f"truss {info['name']} ({info['source']})")
        print(f"nodes {info['nodes']}, struts {info['struts']}, blocked {info['blocked_nodes']}, "
              f"obstacles {info['obstacles']}")
        print("bounds (m) " + " .. ".join("[" + ", ".join(f"{v:.4f}" for v in p) + "]" for p in (lo, hi)))
        print(f"steps {info['steps']} with reach [{graph.reach_min:g}, {graph.reach_max:g}] m")
    return EXIT_OK


def _cmd_truss_generate(args: argparse.Namespace) -> int:
    from .generators import generate
    from .truss import save_truss

    params: dict[str, str] = {}
    for pair in args.param:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise OptionError(f"--param {pair[:40]!r}: expected key=value")
        params[key.strip()] = value.strip()
    truss = generate(args.family, params)
    path = save_truss(truss, args.output)
    print(f"wrote {path}: {args.family}, {truss.n_nodes} nodes, {truss.n_struts} struts")
    return EXIT_OK


def _cmd_plan(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .planfolder import check_output_dir, check_output_file, save_plan
    from .robot import load_robot, load_robot_spec
    from .truss import load_truss

    out_dir = Path(args.out or f"plan_{args.start}_{args.goal}")
    check_output_dir(out_dir, "--out")  # every output path is checked before planning
    if args.html:
        check_output_file(args.html, out_dir, "--html")
    truss = load_truss(args.truss)
    robot_spec = load_robot_spec(args.robot)  # bad files are refused before the planners load

    from .motion import RefineOptions, SwingOptions, check_trajectory, plan_motion
    from .routing.base import Objective
    from .steps import build_step_graph

    robot = load_robot(robot_spec)
    graph = build_step_graph(truss, args.reach_min, args.reach_max)
    route_options = _parse_options(args.planner, args.option, {"ants": args.ants, "iterations": args.iterations})
    options = RefineOptions(swing=SwingOptions(planner=args.swing_planner, max_checks=args.swing_checks,
                                               time_limit=args.swing_time),
                            timing=args.timing, precheck=args.precheck, lookahead=args.lookahead)
    from .motion.swing import check_planner

    check_planner(args.swing_planner)
    from .progress import progress

    with progress(total=None, desc="swings", unit="swing", enabled=False if args.json else None) as bar:

        def on_swing(k: int, total: int) -> None:
            bar.total = total
            bar.n = k
            bar.refresh()

        mp = plan_motion(truss, args.start, args.goal, robot, args.planner, route_options, graph=graph,
                         objective=Objective(args.objective), options=options, rng=args.seed, on_swing=on_swing)
    mp.reach = {"min": graph.reach_min, "max": graph.reach_max, "source": args.reach_source}
    out = mp.to_dict()
    if not mp.found:
        if args.json:
            _print_json(out)
        else:
            if mp.failures and mp.message.startswith(("no route is left", "gave up after")):
                print(f"status {mp.status}: {mp.message.split(':', 1)[0]}:")  # then the removed steps
                _print_failures(mp.failures)
            else:
                print(f"status {mp.status}: {mp.message}")
        return EXIT_NO_ROUTE
    traj = mp.trajectory
    assert traj is not None
    check = check_trajectory(traj, truss, robot) if args.verify else None
    folder = save_plan(mp, out_dir, truss, robot, html=args.html)  # the whole set, or nothing
    out |= {"out": str(out_dir), "trajectory": str(out_dir / "trajectory.json"),
            "files": [str(p.relative_to(folder.path)) for p in folder.files() if p.is_relative_to(folder.path)],
            "html": str(args.html) if args.html else None,
            "verified": None if check is None else check.ok,
            "verification": None if check is None else check.summary()}
    if args.json:
        _print_json(out)
    else:
        r = mp.route
        assert r is not None  # a plan that was found has its route
        print(f"route ({r.planner})  " + " -> ".join(map(str, r.nodes)) + f"  {r.length * 1000:.2f} mm")
        if mp.failures:
            print(f"replanned around {len(mp.failures)} removed step(s):")
            _print_failures(mp.failures)
        for sw in traj.swings:
            came = f"from {sw['from_node']}" if sw["from_node"] is not None else "from the stowed pose"
            print(f"swing {sw['index']}: holding {sw['holding_node']} ({sw['stance']}), {came} to {sw['to_node']}"
                  f"  [{sw['method']}, planned in {sw['plan_time_s'] * 1e3:.0f} ms, "
                  f"{sw['t_end'] - sw['t_start']:.1f} s of motion]")
        print(f"trajectory {traj.duration:.1f} s, {len(traj)} samples; planned in {mp.time_s:.2f} s")
        if check is not None:
            print(check.summary())
        names = [str(p.relative_to(folder.path)) for p in folder.files() if p.is_relative_to(folder.path)]
        print(f"wrote {out_dir}/: " + ", ".join(names))
        if folder.html is not None and not folder.html.is_relative_to(folder.path):
            print(f"wrote {args.html}")
    if args.view:
        from .viz.cli import cmd_view

        view_args = argparse.Namespace(trajectory=str(out_dir / "trajectory.json"), truss=None, robot=None,
                                       route=None, routes_from_planners=None, start=None, goal=None, seed=args.seed,
                                       reach_min=args.reach_min, reach_max=args.reach_max, html=None,
                                       paused_at=None, fps=30.0)
        rc = cmd_view(view_args)
        if rc != EXIT_OK:
            return rc
    if check is not None and not check.ok:
        sys.stderr.write(f"trussmp: the independent check failed: {check.summary()}\n")
        return 1
    return EXIT_OK


def _print_failures(failures: list[Any]) -> None:
    """Removed steps, one per line."""
    for f in failures:
        print(f"  {f}")


def _cmd_mission(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .mission import MissionOptions, load_mission, plan_mission
    from .mission.check import check_mission

    mission = load_mission(args.file)
    options = MissionOptions.from_mission(mission.options, method=args.method, budget=args.budget,
                                          baselines=not args.no_baselines)
    plan = plan_mission(mission, options, seed=args.seed)
    out = plan.to_dict()
    if not plan.found:
        if args.json:
            _print_json(out)
        else:
            print(f"status {plan.status}: {plan.message}")
        return EXIT_NO_ROUTE
    out_dir = Path(args.out or f"mission_{mission.name}")
    path = plan.save(out_dir)
    check = check_mission(out_dir) if args.verify else None
    out |= {"out": str(out_dir), "mission": str(path), "verified": None if check is None else check.ok,
            "verification": None if check is None else check.summary()}
    if args.json:
        _print_json(out)
    else:
        for r in plan.robots:
            print(f"{r.name}: " + " -> ".join(map(str, r.route)) + f"  done at {r.end_s:.1f} s "
                  f"(alone {r.solo_duration_s:.1f} s; waits {r.wait_s:.1f} s; {r.resolved_by})")
        for e in out.get("events", []):
            if e["event"] == "redock":  # a robot changed its base on its stand for the next member
                print(f"{e['robot']} re-docks on node {e['node']} via node {e['via']} at {e['t']:.1f} s "
                      f"(approach turned {e['turn_deg']:.1f} deg) for member {e['member']}")
        print(f"makespan {plan.makespan:.1f} s, sum of durations {plan.sum_of_durations:.1f} s "
              f"({plan.sum_of_durations / plan.lower_bound:.3f} x the lower bound); {len(plan.conflicts)} conflicts "
              f"resolved ({plan.method}); planned in {plan.time_s:.1f} s")
        if check is not None:
            print(check.summary())
        print(f"wrote {path} and one folder per robot")
    if args.html or args.view:
        from .viz.cli import folder_viewers, serve_until_stopped

        save, show = folder_viewers(bool(out.get("members")))
        if args.html:
            page = save(args.html, out_dir)
            if not args.json:
                print(f"wrote {page}")
        if args.view:
            serve_until_stopped(show(out_dir))
    if check is not None and not check.ok:
        sys.stderr.write(f"trussmp: the independent check failed: {check.summary()}\n")
        return 1
    return EXIT_OK


def _resolve_reach(args: argparse.Namespace) -> None:
    """Fill a missing --reach-max with the reach of the command's robot (args.reach_source says which)."""
    if getattr(args, "reach_max", 0.0) is not None:
        args.reach_source = "option"
        return
    args.reach_source = "robot"
    if getattr(args, "command", None) == "view" and not args.routes_from_planners:
        return  # a view draws no step graph unless it plans routes
    from .robot import load_robot
    from .robot.reach import robot_reach

    robot_file = getattr(args, "robot", None)
    if robot_file is None and getattr(args, "trajectory", None):
        from .motion.trajectory import load_trajectory

        robot_file = load_trajectory(args.trajectory).robot_path
    args.reach_max = robot_reach(load_robot(robot_file or "default")).max


def _cmd_robot_info(args: argparse.Namespace) -> int:
    import math

    from .robot import load_robot
    from .robot.reach import robot_reach

    robot = load_robot(args.file)
    reach = robot_reach(robot)
    spec = robot.spec
    joints = [{"name": n, "axis": m.axis, "lower_deg": math.degrees(lo), "upper_deg": math.degrees(hi),
               "max_speed_deg_s": math.degrees(v), "max_accel_deg_s2": math.degrees(a)}
              for n, m, lo, hi, v, a in zip(robot.joint_names, spec.joints, robot.lower, robot.upper,
                                            robot.max_velocity, robot.max_acceleration)]
    info = {"name": robot.name, "source": str(spec.source) if spec.source else None, "dof": robot.nq,
            "cells": len(spec.modules), "length_m": spec.total_length,
            "dock_offset_m": {"A": robot.dock_offset("A"), "B": robot.dock_offset("B")},
            "joints": joints, "reach": reach.to_dict()}
    if args.json:
        _print_json(info)
        return EXIT_OK
    print(f"robot {info['name']} ({info['source']})")
    print(f"{robot.nq} DOF, {info['cells']} cells, {spec.total_length:.3f} m dock to dock (straight), "
          f"dock to first bending joint {robot.dock_offset('A'):.3f} m (A) / {robot.dock_offset('B'):.3f} m (B)")
    for j in joints:
        print(f"  {j['name']:8s} {j['axis']:6s} [{j['lower_deg']:7.1f}, {j['upper_deg']:6.1f}] deg  "
              f"{j['max_speed_deg_s']:.0f} deg/s  {j['max_accel_deg_s2']:.0f} deg/s^2")
    print(f"reach (0, {reach.max:.3f}] m: longest equal-height step docked with every landing tilt within "
          f"+-{reach.slack_deg:g} deg (upright grips only: {reach.upright:.3f} m; bound {reach.bound:.3f} m)")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="trussmp", description="Plan a cellular robot's route and motions across a space truss.")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    r = sub.add_parser("route", help="plan a node route on the step graph")
    r.add_argument("--truss", help="truss JSON file, or 'paper' for the shipped paper truss")
    r.add_argument("--start", type=int, help="start node id")
    r.add_argument("--goal", type=int, help="goal node id")
    r.add_argument("--planner", default="astar", help="route planner (see --list-planners)")
    add_reach(r, from_robot=False)
    r.add_argument("--objective", default="length", help="length | steps | turns")
    r.add_argument("--turn-penalty", type=float, default=0.25, help="metres added per turn (objective turns)")
    r.add_argument("--seed", type=seed_type, default=None, help="random seed for randomised planners")
    r.add_argument("--ants", type=int, default=None, help="ants per iteration (metaheuristics)")
    r.add_argument("--iterations", type=int, default=None, help="iterations (metaheuristics)")
    r.add_argument("--option", action="append", default=[], metavar="KEY=VALUE", help="any planner option")
    r.add_argument("--time-limit", type=float, default=None, help="seconds")
    r.add_argument("--list-planners", action="store_true", help="list the route planners and exit")
    r.add_argument("--json", action="store_true", help="print one JSON object")
    r.set_defaults(func=_cmd_route)

    t = sub.add_parser("truss", help="truss files")
    tsub = t.add_subparsers(dest="truss_command", required=True, parser_class=_Parser)
    ti = tsub.add_parser("info", help="counts, bounds and step count of a truss")
    ti.add_argument("file", help="truss JSON file, or 'paper'")
    add_reach(ti, from_robot=False)
    ti.add_argument("--json", action="store_true")
    ti.set_defaults(func=_cmd_truss_info)
    tg = tsub.add_parser("generate", help="write a generated truss (see docs/truss-families.md)")
    tg.add_argument("family", help="triangular_prism | cubic_lattice | octet_lattice | mast | ring_segment")
    tg.add_argument("--param", action="append", default=[], metavar="KEY=VALUE", help="generator parameter")
    tg.add_argument("-o", "--output", required=True, help="truss JSON file to write")
    tg.set_defaults(func=_cmd_truss_generate)

    pl = sub.add_parser("plan", help="route + collision-checked joint trajectory, written to files")
    pl.add_argument("--truss", required=True, help="truss JSON file, or 'paper' for the shipped paper truss")
    pl.add_argument("--start", type=int, required=True, help="start node id (gripper A starts there)")
    pl.add_argument("--goal", type=int, required=True, help="goal node id")
    pl.add_argument("--planner", default="astar", help="route planner (see trussmp route --list-planners)")
    pl.add_argument("--robot", default="default", help="robot module file (default: models/cellular_biped.yaml)")
    pl.add_argument("--swing-planner", default="RRTConnect", help="OMPL geometric planner for the swings")
    pl.add_argument("--swing-checks", type=int, default=2500,
                    help="validity checks per OMPL attempt, the swing budget (default 2500)")
    pl.add_argument("--swing-time", type=float, default=60.0,
                    help="safety stop in seconds per OMPL attempt; when it fires the plan stops with status "
                         "TIME_LIMIT (default 60)")
    pl.add_argument("--precheck", action="store_true",
                    help="test each route step's class for a docked pose before refining it (masts, octet lattices)")
    pl.add_argument("--lookahead", action="store_true",
                    help="plan the grip approaches along each route before refining it (cubic and octet lattices)")
    pl.add_argument("--timing", choices=("topp", "quintic", "step"), default="topp",
                    help="time law: topp (blended path, TOPP-RA; default), quintic or step (rest at every waypoint)")
    add_reach(pl)
    pl.add_argument("--objective", default="length", help="length | steps | turns")
    pl.add_argument("--seed", type=seed_type, default=1, help="random seed (route metaheuristics, IK restarts, OMPL)")
    pl.add_argument("--ants", type=int, default=None, help="ants per iteration (metaheuristics)")
    pl.add_argument("--iterations", type=int, default=None, help="iterations (metaheuristics)")
    pl.add_argument("--option", action="append", default=[], metavar="KEY=VALUE", help="any route planner option")
    pl.add_argument("--out", default=None, help="output folder, written whole or not at all; a previous plan "
                    "folder there is replaced (default plan_START_GOAL)")
    pl.add_argument("--no-verify", dest="verify", action="store_false",
                    help="skip the independent (Pinocchio/coal) check of the trajectory")
    pl.add_argument("--html", default=None, metavar="FILE", help="also write a static HTML preview")
    pl.add_argument("--view", action="store_true", help="serve a live meshcat preview until Ctrl-C")
    pl.add_argument("--json", action="store_true", help="print one JSON object")
    pl.set_defaults(func=_cmd_plan)

    rb = sub.add_parser("robot", help="robot module files")
    rbsub = rb.add_subparsers(dest="robot_command", required=True, parser_class=_Parser)
    ri = rbsub.add_parser("info", help="dimensions, joints, limits and reach of a robot")
    ri.add_argument("file", nargs="?", default="default", help="robot module file, or 'default'")
    ri.add_argument("--json", action="store_true", help="print one JSON object")
    ri.set_defaults(func=_cmd_robot_info)

    mi = sub.add_parser("mission", help="several robots on one truss (trussmp.mission/1 file), conflict-free")
    mi.add_argument("file", help="mission file (.json, .yaml)")
    mi.add_argument("--out", default=None, help="output folder (default mission_NAME)")
    mi.add_argument("--seed", type=seed_type, default=None, help="override the mission's seed")
    mi.add_argument("--method", default=None, help="auto | ccbs | prioritised (default: the file's, else auto)")
    mi.add_argument("--budget", type=int, default=None, help="constraint-tree expansions CCBS may spend")
    mi.add_argument("--no-baselines", action="store_true", help="skip the prioritised baseline where not needed")
    mi.add_argument("--no-verify", dest="verify", action="store_false", help="skip the independent check")
    mi.add_argument("--html", default=None, metavar="FILE", help="also write a static HTML preview of all robots")
    mi.add_argument("--view", action="store_true", help="serve a live meshcat preview until Ctrl-C")
    mi.add_argument("--json", action="store_true", help="print one JSON object")
    mi.set_defaults(func=_cmd_mission)

    for register in _EXTRA_COMMANDS:
        register(sub)
    return parser


def _register_viz(sub: Any) -> None:
    from .viz.cli import register

    register(sub)


def _register_assembly(sub: Any) -> None:
    from .assembly.cli import register

    register(sub)


#: subcommands defined outside this module (view, plot, assemble)
_EXTRA_COMMANDS: list = [_register_viz, _register_assembly]


#: exit handlers main() registered (once per process)
_EXIT_HANDLERS: list[Any] = []


def _bad_input(message: str, as_json: bool) -> int:
    """Report bad input: one line on stderr and, with --json, one JSON object on stdout."""
    if as_json:
        _print_json({"status": "BAD_INPUT", "error": message})
    return EXIT_BAD_INPUT


def _quiet_exit() -> None:
    """At exit, once OMPL was used, send stderr to /dev/null: OMPL's bindings (nanobind) print a
    "leaked instances" report at interpreter shutdown (API notes, pitfall 10). The command only."""
    if "ompl" in sys.modules:
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(os.open(os.devnull, os.O_WRONLY), 2)


def main(argv: list[str] | None = None) -> int:
    """Run the command line; exit codes 0, 1 (check failed), 2 (bad input), 3 (no route), 130 (Ctrl-C)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if _quiet_exit not in _EXIT_HANDLERS:
        atexit.register(_quiet_exit)
        _EXIT_HANDLERS.append(_quiet_exit)
    as_json = "--json" in argv[: argv.index("--")] if "--" in argv else "--json" in argv
    previous = interrupt.install()
    try:
        return _run(argv, as_json)
    finally:
        interrupt.restore(previous)


def _run(argv: list[str], as_json: bool) -> int:
    try:
        parser = build_parser()
        try:
            args = parser.parse_args(argv)
        except UsageError as exc:
            return _bad_input(exc.message, as_json)
        as_json = bool(getattr(args, "json", False))
        logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                            format="%(levelname)s %(message)s")
        _resolve_reach(args)
        return int(args.func(args))
    except TrussmpError as exc:
        message = " ".join(str(exc).split())  # one line whatever the message holds, and a short one
        message = message if len(message) <= 300 else message[:297] + "..."
        sys.stderr.write(f"trussmp: error: {message}\n")
        return _bad_input(message, as_json)
    except KeyboardInterrupt:
        sys.stderr.write("trussmp: interrupted\n")
        return 130
    except Exception as exc:
        if not interrupt.interrupted(exc):
            raise
        sys.stderr.write("trussmp: interrupted\n")  # what the SIGINT became inside compiled code
        return 130


if __name__ == "__main__":
    sys.exit(main())
