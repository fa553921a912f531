"""The ``trussmp`` command: thin wrappers over the public API.

Exit codes: 0 success, 2 bad input, 3 no route / no plan.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import sys
from typing import Any

from .errors import OptionError, TrussmpError

EXIT_OK, EXIT_BAD_INPUT, EXIT_NO_ROUTE = 0, 2, 3


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        self.exit(EXIT_BAD_INPUT, f"trussmp: error: {message}\n")


def seed_type(text: str) -> int:
    """argparse type of --seed: a non-negative integer."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}")
    return value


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
    for pair in pairs:
        if "=" not in pair:
            raise OptionError(f"--option {pair!r}: expected key=value")
        key, raw = pair.split("=", 1)
        key = key.strip().replace("-", "_")
        if key not in fields:
            known = ", ".join(fields) or "none"
            raise OptionError(f"--option {key}: planner {planner!r} has no such option (known: {known})")
        try:
            kw[key] = json.loads(raw)
        except json.JSONDecodeError:
            kw[key] = raw
    try:
        return cls(**kw)
    except TypeError as exc:
        raise OptionError(f"options for {planner!r}: {exc}") from None


def _print_json(obj: Any) -> None:
    sys.stdout.write(json.dumps(obj, default=float) + "\n")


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
        lo, hi = info["bounds_m"]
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

    from .motion import RefineOptions, SwingOptions, check_trajectory, plan_motion
    from .robot import load_robot
    from .routing.base import Objective
    from .steps import build_step_graph
    from .truss import load_truss

    truss = load_truss(args.truss)
    robot = load_robot(args.robot)
    graph = build_step_graph(truss, args.reach_min, args.reach_max)
    route_options = _parse_options(args.planner, args.option, {"ants": args.ants, "iterations": args.iterations})
    options = RefineOptions(swing=SwingOptions(planner=args.swing_planner, time_limit=args.swing_time))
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
    out = mp.to_dict()
    if not mp.found:
        if args.json:
            _print_json(out)
        else:
            print(f"status {mp.status}: {mp.message}")
        return EXIT_NO_ROUTE
    traj = mp.trajectory
    assert traj is not None
    check = check_trajectory(traj, truss, robot) if args.verify else None
    out_dir = Path(args.out or f"plan_{args.start}_{args.goal}")
    urdf = robot.write_urdf(out_dir / f"{robot.spec.name}.urdf")
    traj.robot_urdf_path = urdf
    traj.save(out_dir / "trajectory.json", out_dir / "trajectory.csv")
    out |= {"out": str(out_dir), "trajectory": str(out_dir / "trajectory.json"),
            "verified": None if check is None else check.ok,
            "verification": None if check is None else check.summary()}
    if args.json:
        _print_json(out)
    else:
        r = mp.route
        print(f"route ({r.planner})  " + " -> ".join(map(str, r.nodes)) + f"  {r.length * 1000:.2f} mm")
        if mp.failures:
            print(mp.message)
        for sw in traj.swings:
            came = f"from {sw['from_node']}" if sw["from_node"] is not None else "from the stowed pose"
            print(f"swing {sw['index']}: holding {sw['holding_node']} ({sw['stance']}), {came} to {sw['to_node']}"
                  f"  [{sw['method']}, planned in {sw['plan_time_s'] * 1e3:.0f} ms, "
                  f"{sw['t_end'] - sw['t_start']:.1f} s of motion]")
        print(f"trajectory {traj.duration:.1f} s, {len(traj)} samples; planned in {mp.time_s:.2f} s")
        if check is not None:
            print(check.summary())
        print(f"wrote {out_dir / 'trajectory.json'}, {out_dir / 'trajectory.csv'}, {urdf}")
    if args.html or args.view:
        from .viz.cli import cmd_view

        view_args = argparse.Namespace(trajectory=str(out_dir / "trajectory.json"), truss=None, robot=args.robot,
                                       route=None, routes_from_planners=None, start=None, goal=None, seed=args.seed,
                                       reach_min=args.reach_min, reach_max=args.reach_max, html=args.html,
                                       paused_at=None, fps=30.0)
        rc = cmd_view(view_args)
        if args.html and args.view:
            view_args.html = None
            rc = cmd_view(view_args)
        if rc != EXIT_OK:
            return rc
    if check is not None and not check.ok:
        sys.stderr.write(f"trussmp: the independent check failed: {check.summary()}\n")
        return 1
    return EXIT_OK


def add_reach(p: argparse.ArgumentParser) -> None:
    p.add_argument("--reach-min", type=float, default=0.0, help="shortest step in metres (default 0)")
    p.add_argument("--reach-max", type=float, default=1.41, help="longest step in metres (default 1.41)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="trussmp", description="Plan a cellular robot's route and motions across a space truss.")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    r = sub.add_parser("route", help="plan a node route on the step graph")
    r.add_argument("--truss", help="truss JSON file, or 'paper' for the shipped paper truss")
    r.add_argument("--start", type=int, help="start node id")
    r.add_argument("--goal", type=int, help="goal node id")
    r.add_argument("--planner", default="astar", help="route planner (see --list-planners)")
    add_reach(r)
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
    add_reach(ti)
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
    pl.add_argument("--swing-time", type=float, default=0.5, help="seconds per OMPL attempt (default 0.5)")
    add_reach(pl)
    pl.add_argument("--objective", default="length", help="length | steps | turns")
    pl.add_argument("--seed", type=seed_type, default=1, help="random seed (route metaheuristics, IK restarts, OMPL)")
    pl.add_argument("--ants", type=int, default=None, help="ants per iteration (metaheuristics)")
    pl.add_argument("--iterations", type=int, default=None, help="iterations (metaheuristics)")
    pl.add_argument("--option", action="append", default=[], metavar="KEY=VALUE", help="any route planner option")
    pl.add_argument("--out", default=None, help="output folder (default plan_START_GOAL)")
    pl.add_argument("--no-verify", dest="verify", action="store_false",
                    help="skip the independent (Pinocchio/coal) check of the trajectory")
    pl.add_argument("--html", default=None, metavar="FILE", help="also write a static HTML preview")
    pl.add_argument("--view", action="store_true", help="serve a live meshcat preview until Ctrl-C")
    pl.add_argument("--json", action="store_true", help="print one JSON object")
    pl.set_defaults(func=_cmd_plan)

    for register in _EXTRA_COMMANDS:
        register(sub)
    return parser


def _register_viz(sub: Any) -> None:
    from .viz.cli import register

    register(sub)


#: subcommands defined outside this module (view, plot)
_EXTRA_COMMANDS: list = [_register_viz]


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, format="%(levelname)s %(message)s")
    try:
        return int(args.func(args))
    except TrussmpError as exc:
        sys.stderr.write(f"trussmp: error: {exc}\n")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        sys.stderr.write("trussmp: interrupted\n")
        return 130


if __name__ == "__main__":
    sys.exit(main())
