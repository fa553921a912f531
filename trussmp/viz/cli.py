"""The ``trussmp view`` and ``trussmp plot`` commands; :func:`register` adds them to the CLI.

Command functions return an exit code (0 ok, 2 bad input, 3 no route) and raise
:class:`~trussmp.errors.TrussmpError` subclasses for bad input.
"""

from __future__ import annotations

import argparse
import dataclasses
import signal
import sys
import time
from pathlib import Path
from typing import Any

from ..cliargs import add_reach, seed_type
from ..errors import OptionError

EXIT_OK, EXIT_BAD_INPUT, EXIT_NO_ROUTE = 0, 2, 3

SWEEP_HELP = (
    "sweep CSV: columns alpha, beta (or beta_over_alpha) and either an index column "
    "(index | mean_index | path_index | evaluation_index) with an optional planner column, "
    "or one index column per planner (<planner> or <planner>_index)"
)


def _int_list(text: str, flag: str) -> list[int]:
    try:
        out = [int(x) for x in text.replace(" ", "").split(",") if x]
    except ValueError:
        raise OptionError(f"{flag} {text!r}: expected comma-separated node ids, e.g. 9,16,18") from None
    if not out:
        raise OptionError(f"{flag}: expected at least one node id")
    return out


def _names(text: str | None, flag: str) -> list[str]:
    names = [x.strip() for x in (text or "").split(",") if x.strip()]
    if not names:
        raise OptionError(f"{flag}: expected comma-separated planner names, e.g. astar,aco")
    return names


def plan_routes(truss: Any, start: int, goal: int, planners: list[str], *, seed: int | None = None,
                reach_min: float = 0.0, reach_max: float = 1.41, ants: int | None = None,
                iterations: int | None = None, show_progress: bool | None = None) -> dict[str, Any]:
    """Run each named route planner on ``truss`` from ``start`` to ``goal``: ``{name: RouteResult}``.

    Unknown planner names raise :class:`OptionError` listing the known ones, before any planning.
    """
    from ..progress import progress
    from ..routing import get_planner, plan_route
    from ..steps import build_step_graph

    infos = [get_planner(name) for name in planners]
    graph = build_step_graph(truss, reach_min, reach_max)
    out: dict[str, Any] = {}
    for info in progress(infos, desc="route planners", enabled=show_progress):
        fields = {f.name for f in dataclasses.fields(info.options)}
        kw = {k: v for k, v in (("ants", ants), ("iterations", iterations)) if v is not None and k in fields}
        try:
            options = info.options(**kw)
        except (TypeError, ValueError) as exc:
            raise OptionError(f"options for {info.name!r}: {exc}") from None
        out[info.name] = plan_route(graph, start, goal, info.name, options, rng=seed)
    return out


def _found(results: dict[str, Any]) -> dict[str, Any]:
    for name, res in results.items():
        if not res.found:
            sys.stderr.write(f"trussmp: {name}: no route ({res.status}){': ' + res.message if res.message else ''}\n")
    return {name: res for name, res in results.items() if res.found}


# ---- view ---------------------------------------------------------------------------------
def _named_file(path: Path | None, trajectory: str, key: str, flag: str) -> Path:
    """A file the trajectory names, which must exist unless ``flag`` overrides it."""
    from ..errors import TrajectoryFileError

    if path is None:
        raise TrajectoryFileError(f"{trajectory}: {key}: the trajectory names no {key} file (give {flag})")
    if not Path(path).is_file():
        raise TrajectoryFileError(f"{trajectory}: {key}: no such file {str(path)[-80:]!r} (give {flag})")
    return Path(path)


def cmd_view(args: argparse.Namespace) -> int:
    """``trussmp view``: a static HTML file (``--html``) or a live viewer until Ctrl-C."""
    from ..motion.trajectory import check_nodes, load_trajectory
    from ..robot import load_robot
    from ..truss import load_truss
    from .scene import LOCALHOST, save_html, show

    if args.trajectory is not None and (Path(args.trajectory).is_dir() or Path(args.trajectory).name == "mission.json"):
        return _view_folder(args)
    trajectory = robot = None
    if args.trajectory is not None:
        # files named in the trajectory are relative to its folder; --truss/--robot override them
        overridden = args.truss is not None or args.robot is not None
        trajectory = load_trajectory(args.trajectory, require_files=not overridden)
        truss = load_truss(args.truss if args.truss else
                           _named_file(trajectory.truss_path, args.trajectory, "truss", "--truss"))
        check_nodes(trajectory, truss, str(args.trajectory))
        if args.robot is None:
            robot = load_robot(_named_file(trajectory.robot_path, args.trajectory, "robot", "--robot"))
    elif args.truss is not None:
        truss = load_truss(args.truss)
    else:
        raise OptionError("view: give a TRAJECTORY.json or --truss FILE|paper")
    if args.robot is not None:
        robot = load_robot(args.robot)
    routes: dict[str, Any] = {}
    if args.route:
        nodes = _int_list(args.route, "--route")
        truss.indices(nodes)  # unknown nodes -> QueryError naming the node
        routes["route"] = nodes
    elif trajectory is not None and trajectory.route:
        routes["route"] = list(trajectory.route)
    if args.routes_from_planners:
        start, goal = args.start, args.goal
        ref = routes.get("route")
        if start is None and ref:
            start = ref[0]
        if goal is None and ref:
            goal = ref[-1]
        if start is None or goal is None:
            raise OptionError("--routes-from-planners needs --start and --goal (or a route to take them from)")
        found = _found(plan_routes(truss, start, goal, _names(args.routes_from_planners, "--routes-from-planners"),
                                   seed=args.seed, reach_min=args.reach_min, reach_max=args.reach_max))
        routes.update({name: res.nodes for name, res in found.items()})
    if args.html:
        path = save_html(args.html, truss, routes or None, robot, trajectory, fps=args.fps, paused_at=args.paused_at)
        print(f"wrote {path}")
        return EXIT_OK
    host = getattr(args, "host", None) or LOCALHOST
    if host != LOCALHOST:
        sys.stderr.write(f"trussmp: warning: the viewer's web server listens on {host}: anyone who can reach "
                         "this address can open it\n")
    return serve_until_stopped(show(truss, routes or None, robot, trajectory, fps=args.fps, host=host))


def folder_viewers(with_members: bool) -> tuple[Any, Any]:
    """(save html, serve live) for a plan folder: the assembly preview when members are carried
    (an assembly plan, or a mission whose robots had task lists), else the mission preview."""
    if with_members:
        from ..assembly.view import save_assembly_html, show_assembly

        return save_assembly_html, show_assembly
    from ..mission.view import save_mission_html, show_mission

    return save_mission_html, show_mission


def _view_folder(args: argparse.Namespace) -> int:
    """``trussmp view FOLDER``: a mission or assembly plan folder, told apart by its mission.json's format."""
    import json

    from ..assembly.folder import FORMAT as ASSEMBLY_FORMAT
    from ..errors import TrajectoryFileError

    folder = Path(args.trajectory)
    mj = folder / "mission.json" if folder.is_dir() else folder
    try:
        doc = json.loads(mj.read_text(encoding="utf-8"))
        fmt = doc.get("format")
    except (OSError, ValueError, AttributeError):
        raise TrajectoryFileError(f"{str(mj)[-80:]}: not a readable mission.json") from None
    for flag in ("truss", "robot", "route", "routes_from_planners"):
        if getattr(args, flag, None):
            raise OptionError(f"view: --{flag.replace('_', '-')} does not apply to a plan folder")
    fps = args.fps
    save, show_folder = folder_viewers(fmt == ASSEMBLY_FORMAT or bool(doc.get("members")))
    if args.html:
        print(f"wrote {save(args.html, mj.parent, paused_at=args.paused_at, fps=fps)}")
        return EXIT_OK
    return serve_until_stopped(show_folder(mj.parent, fps=fps))


def serve_until_stopped(viewer: Any) -> int:
    """Keep a live viewer open until Ctrl-C or SIGTERM (its server stops too); 1 if the server died."""

    def _terminate(_signum: int, _frame: Any) -> None:  # SIGTERM: stop like Ctrl-C, server included
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        print(f"meshcat viewer at {viewer.url}  (Ctrl-C to stop)", flush=True)
        while viewer.running:
            time.sleep(0.2)
        sys.stderr.write("trussmp: the meshcat server stopped unexpectedly\n")
        return 1
    except KeyboardInterrupt:
        return EXIT_OK
    finally:
        signal.signal(signal.SIGTERM, previous)
        viewer.close()


# ---- plot ---------------------------------------------------------------------------------
def _query_args(p: argparse.ArgumentParser, planners_default: str) -> None:
    p.add_argument("--truss", required=True, help="truss JSON file, or 'paper'")
    p.add_argument("--start", type=int, required=True, help="start node id")
    p.add_argument("--goal", type=int, required=True, help="goal node id")
    p.add_argument("--planners", default=planners_default,
                   help=f"comma-separated planners (default {planners_default})")
    p.add_argument("--seed", type=seed_type, default=None, help="random seed for randomised planners")
    p.add_argument("--ants", type=int, default=None, help="ants per iteration (metaheuristics)")
    p.add_argument("--iterations", type=int, default=None, help="iterations (metaheuristics)")
    add_reach(p)


def _out(p: argparse.ArgumentParser) -> None:
    p.add_argument("-o", "--output", required=True, metavar="FILE", help="figure file, .png or .svg")


def _check_output(path: str) -> None:
    if Path(path).suffix.lower() not in (".png", ".svg"):
        raise OptionError(f"-o {path}: figure files end in .png or .svg")


def _plan_for_plot(args: argparse.Namespace) -> dict[str, Any]:
    from ..truss import load_truss

    truss = load_truss(args.truss)
    results = plan_routes(truss, args.start, args.goal, _names(args.planners, "--planners"), seed=args.seed,
                          reach_min=args.reach_min, reach_max=args.reach_max, ants=args.ants,
                          iterations=args.iterations)
    return {"truss": truss, "results": results}


def cmd_plot_route(args: argparse.Namespace) -> int:
    from .figures import plot_routes

    _check_output(args.output)
    run = _plan_for_plot(args)
    found = _found(run["results"])
    if not found:
        return EXIT_NO_ROUTE
    print(f"wrote {plot_routes(run['truss'], {n: r.nodes for n, r in found.items()}, args.output)}")
    return EXIT_OK


def cmd_plot_convergence(args: argparse.Namespace) -> int:
    from ..routing import get_planner
    from .figures import plot_convergence

    _check_output(args.output)
    for name in _names(args.planners, "--planners"):
        if get_planner(name).exact:
            raise OptionError(f"--planners: {name!r} is an exact planner and has no iteration history")
    run = _plan_for_plot(args)
    histories = {n: r.history for n, r in _found(run["results"]).items() if r.history}
    if not histories:
        return EXIT_NO_ROUTE
    print(f"wrote {plot_convergence(histories, args.output)}")
    return EXIT_OK


def cmd_plot_sweep(args: argparse.Namespace) -> int:
    from .figures import plot_sweep, read_sweep_csv

    _check_output(args.output)
    print(f"wrote {plot_sweep(read_sweep_csv(args.csv), args.output)}")
    return EXIT_OK


def cmd_plot_joints(args: argparse.Namespace) -> int:
    from ..motion.trajectory import load_trajectory
    from .figures import plot_joints

    _check_output(args.output)
    print(f"wrote {plot_joints(load_trajectory(args.trajectory, require_files=False), args.output)}")
    return EXIT_OK


def register(sub: Any) -> None:
    """Add ``view`` and ``plot`` to the ``trussmp`` subparsers object ``sub``."""
    v = sub.add_parser("view", help="3-D preview of a trajectory or a truss (live viewer or static HTML)",
                       description="Without --html: serve a live meshcat viewer on 127.0.0.1 until Ctrl-C. "
                                   "With --html FILE: write one self-contained HTML file and exit.")
    v.add_argument("trajectory", nargs="?", default=None,
                   help="trajectory.json written by 'trussmp plan', or a mission or assembly plan folder")
    v.add_argument("--truss", default=None, help="truss JSON file or 'paper' (default: the trajectory's truss)")
    v.add_argument("--robot", default=None, help="robot module file (default: the trajectory's robot)")
    v.add_argument("--route", default=None, metavar="IDS", help="route to highlight, e.g. 9,16,18,19,21")
    v.add_argument("--routes-from-planners", default=None, metavar="NAMES",
                   help="also plan and draw routes with these planners, e.g. astar,aco")
    v.add_argument("--start", type=int, default=None, help="start node for --routes-from-planners")
    v.add_argument("--goal", type=int, default=None, help="goal node for --routes-from-planners")
    v.add_argument("--seed", type=seed_type, default=None, help="random seed for randomised planners")
    add_reach(v)
    v.add_argument("--html", default=None, metavar="FILE", help="write a static HTML file instead of serving")
    v.add_argument("--paused-at", type=float, default=None, metavar="T",
                   help="with --html: open the animation paused at T seconds")
    v.add_argument("--fps", type=float, default=30.0, help="animation frames per second (default 30)")
    v.add_argument("--host", default=None, metavar="ADDR",
                   help="address the live viewer's web server listens on (default 127.0.0.1; another "
                        "address, e.g. 0.0.0.0, opens it to the network, with a warning)")
    v.set_defaults(func=cmd_view)

    p = sub.add_parser("plot", help="figures: routes, convergence, parameter sweep, joint motion")
    psub = p.add_subparsers(dest="plot_command", required=True, parser_class=type(p))
    r = psub.add_parser("route", help="3-D truss with the routes of several planners (Fig. 11)")
    _query_args(r, "astar,aco,fusion-aco")
    _out(r)
    r.set_defaults(func=cmd_plot_route)
    c = psub.add_parser("convergence", help="best and mean cost per iteration (Fig. 12)")
    _query_args(c, "aco,fusion-aco")
    _out(c)
    c.set_defaults(func=cmd_plot_convergence)
    s = psub.add_parser("sweep", help="path evaluation index vs beta/alpha (Fig. 10)", description=SWEEP_HELP)
    s.add_argument("--csv", required=True, help=SWEEP_HELP)
    _out(s)
    s.set_defaults(func=cmd_plot_sweep)
    j = psub.add_parser("joints", help="joint angle, velocity, acceleration over time (Figs. 19-22)")
    j.add_argument("trajectory", help="trajectory.json")
    _out(j)
    j.set_defaults(func=cmd_plot_joints)


__all__ = ["SWEEP_HELP", "cmd_plot_convergence", "cmd_plot_joints", "cmd_plot_route",
           "cmd_plot_sweep", "cmd_view", "plan_routes", "register"]
