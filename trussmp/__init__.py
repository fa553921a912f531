"""trussmp: collision-free motion planning for a cellular robot climbing a space truss.

The public API; a user never needs deeper imports::

    import trussmp as tm
    truss = tm.load_truss("paper")
    graph = tm.build_step_graph(truss, reach_max=1.41)
    route = tm.plan_route(graph, 9, 21, planner="astar")
    plan = tm.plan_motion(truss, 9, 21)          # route + collision-checked trajectory
    tm.save_plan(plan, "plan_9_21", truss)       # self-contained folder, written whole

Everything but the exceptions loads on first use (``import trussmp`` imports neither
numpy nor scipy). Besides the calls above it exports their options (``ExactOptions``,
``ACOOptions``, ``GSAOptions``, ``FusionOptions``, ``RefineOptions``, ``SwingOptions``),
results (``RouteResult``, ``MotionPlan``, ``StepFailure``, ``TrajectoryCheck``), the one
``Status`` enum (``MotionStatus`` is the same class), the verifier and the figures.

What a library caller must know about process-wide state: importing trussmp changes
none. OMPL's random generator is global to the process: a motion plan seeds it for its
swings inside ``trussmp.motion.swing.ompl_seeded``, which afterwards re-seeds it with the
seed it had before (a caller's OMPL sequence restarts from that seed), and it raises the
recursion limit for the call on long routes (restored after), so do not plan motions from
two threads at once. OMPL's bindings may print a "leaked instances" report
on stderr when the interpreter exits; the ``trussmp`` command silences it, library calls
leave stderr alone.
"""

from __future__ import annotations

from .errors import (
    MissingExtraError,
    OptionError,
    QueryError,
    RobotFileError,
    TrajectoryFileError,
    TrussFileError,
    TrussmpError,
)

__version__ = "0.1.0"

#: names resolved on first use: importing trussmp (and its command line) stays instant
_LAZY = {
    "cubic_lattice": "trussmp.generators", "triangular_prism": "trussmp.generators",
    "mast": "trussmp.generators", "octet_lattice": "trussmp.generators", "ring_segment": "trussmp.generators",
    "Box": "trussmp.obstacles", "Cylinder": "trussmp.obstacles", "MeshObstacle": "trussmp.obstacles",
    "Obstacle": "trussmp.obstacles", "Sphere": "trussmp.obstacles",
    "PLANNERS": "trussmp.routing", "get_planner": "trussmp.routing", "list_planners": "trussmp.routing",
    "plan_route": "trussmp.routing",
    "IndexWeights": "trussmp.routing.base", "Objective": "trussmp.routing.base",
    "RouteResult": "trussmp.routing.base", "Status": "trussmp.status", "route_metrics": "trussmp.routing.base",
    "StepGraph": "trussmp.steps", "build_step_graph": "trussmp.steps",
    "Truss": "trussmp.truss", "load_truss": "trussmp.truss", "models_dir": "trussmp.truss",
    "save_truss": "trussmp.truss", "truss_from_dict": "trussmp.truss", "truss_to_dict": "trussmp.truss",
    "Robot": "trussmp.robot", "load_robot": "trussmp.robot", "solve_grip_ik": "trussmp.robot",
    "Scene": "trussmp.collision", "Stance": "trussmp.collision", "Contact": "trussmp.collision",
    "verify_configurations": "trussmp.verify",
    "plan_motion": "trussmp.motion", "refine_route": "trussmp.motion", "MotionPlan": "trussmp.motion",
    "MotionStatus": "trussmp.motion", "RefineOptions": "trussmp.motion", "SwingOptions": "trussmp.motion",
    "Trajectory": "trussmp.motion", "load_trajectory": "trussmp.motion", "check_trajectory": "trussmp.motion",
    "save_plan": "trussmp.planfolder", "PlanFolder": "trussmp.planfolder",
    "robot_reach": "trussmp.robot.reach", "RobotReach": "trussmp.robot.reach",
    "plan_mission": "trussmp.mission", "load_mission": "trussmp.mission", "Mission": "trussmp.mission",
    "MissionPlan": "trussmp.mission", "MissionStatus": "trussmp.mission", "MissionOptions": "trussmp.mission",
    "MissionFileError": "trussmp.mission", "check_mission": "trussmp.mission",
}
#: the options, results and checks of the calls above, the figures (``plot`` extra) and previews
_LAZY.update({name: module for module, names in {
    "trussmp.routing": ("PlannerInfo",),
    "trussmp.routing.base": ("RouteMetrics",),
    "trussmp.routing.exact": ("ExactOptions",),
    "trussmp.routing.aco": ("ACOOptions",),
    "trussmp.routing.gsa": ("GSAOptions",),
    "trussmp.routing.fusion": ("FusionOptions",),
    "trussmp.motion": ("StepFailure", "SwingResult", "TrajectoryCheck"),
    "trussmp.verify": ("Failure", "Verifier", "check_files"),
    "trussmp.robot": ("LinkShape", "load_robot_spec"),
    "trussmp.viz.figures": ("plot_convergence", "plot_joints", "plot_routes", "plot_sweep", "read_sweep_csv"),
    "trussmp.viz.scene": ("save_html", "show"),
    "trussmp.sweep": ("run_sweep", "worker_cache"),
}.items() for name in names})

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing (mypy reads the name)
if TYPE_CHECKING:  # what the lazy names resolve to, for type checkers (a test keeps it in step with _LAZY)
    from .collision import Contact, Scene, Stance
    from .generators import cubic_lattice, mast, octet_lattice, ring_segment, triangular_prism
    from .mission import (
        Mission,
        MissionFileError,
        MissionOptions,
        MissionPlan,
        MissionStatus,
        check_mission,
        load_mission,
        plan_mission,
    )
    from .motion import (
        MotionPlan,
        MotionStatus,
        RefineOptions,
        StepFailure,
        SwingOptions,
        SwingResult,
        Trajectory,
        TrajectoryCheck,
        check_trajectory,
        load_trajectory,
        plan_motion,
        refine_route,
    )
    from .obstacles import Box, Cylinder, MeshObstacle, Obstacle, Sphere
    from .planfolder import PlanFolder, save_plan
    from .robot import LinkShape, Robot, load_robot, load_robot_spec, solve_grip_ik
    from .robot.reach import RobotReach, robot_reach
    from .routing import PLANNERS, PlannerInfo, get_planner, list_planners, plan_route
    from .routing.aco import ACOOptions
    from .routing.base import IndexWeights, Objective, RouteMetrics, RouteResult, route_metrics
    from .routing.exact import ExactOptions
    from .routing.fusion import FusionOptions
    from .routing.gsa import GSAOptions
    from .status import Status
    from .steps import StepGraph, build_step_graph
    from .sweep import run_sweep, worker_cache
    from .truss import Truss, load_truss, models_dir, save_truss, truss_from_dict, truss_to_dict
    from .verify import Failure, Verifier, check_files, verify_configurations
    from .viz.figures import plot_convergence, plot_joints, plot_routes, plot_sweep, read_sweep_csv
    from .viz.scene import save_html, show


def __getattr__(name: str) -> object:
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value  # resolve once
        return value
    raise AttributeError(f"module 'trussmp' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})


__all__ = [
    "PLANNERS", "Box", "Cylinder", "IndexWeights", "MeshObstacle", "MissingExtraError", "Objective", "Obstacle",
    "OptionError", "QueryError", "RobotFileError", "RouteResult", "Sphere", "Status", "StepGraph",
    "TrajectoryFileError", "Truss", "TrussFileError", "TrussmpError", "__version__", "build_step_graph",
    "cubic_lattice", "get_planner", "list_planners", "load_truss", "mast", "models_dir", "octet_lattice",
    "plan_route", "ring_segment", "route_metrics", "save_truss", "triangular_prism", "truss_from_dict",
    "truss_to_dict", *_LAZY,
]
