"""trussmp: collision-free motion planning for a cellular robot climbing a space truss.

The public API; a user never needs deeper imports::

    import trussmp as tm
    truss = tm.load_truss("paper")
    graph = tm.build_step_graph(truss, reach_max=1.41)
    route = tm.plan_route(graph, 9, 21, planner="astar")
    plan = tm.plan_motion(truss, 9, 21)          # route + collision-checked trajectory
    plan.trajectory.save("trajectory.json", "trajectory.csv")

Heavier pieces (robot, collision scene, motion) load on first use.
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
from .generators import cubic_lattice, mast, octet_lattice, ring_segment, triangular_prism
from .obstacles import Box, Cylinder, MeshObstacle, Obstacle, Sphere
from .routing import PLANNERS, get_planner, list_planners, plan_route
from .routing.base import IndexWeights, Objective, RouteResult, Status, route_metrics
from .steps import StepGraph, build_step_graph
from .truss import Truss, load_truss, models_dir, save_truss, truss_from_dict, truss_to_dict

__version__ = "0.1.0"

#: names resolved on first use (they import Pinocchio, FCL or OMPL)
_LAZY = {
    "Robot": "trussmp.robot", "load_robot": "trussmp.robot", "solve_grip_ik": "trussmp.robot",
    "Scene": "trussmp.collision", "Stance": "trussmp.collision", "Contact": "trussmp.collision",
    "verify_configurations": "trussmp.verify",
    "plan_motion": "trussmp.motion", "refine_route": "trussmp.motion", "MotionPlan": "trussmp.motion",
    "MotionStatus": "trussmp.motion", "RefineOptions": "trussmp.motion", "SwingOptions": "trussmp.motion",
    "Trajectory": "trussmp.motion", "load_trajectory": "trussmp.motion", "check_trajectory": "trussmp.motion",
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'trussmp' has no attribute {name!r}")

__all__ = [
    "PLANNERS", "Box", "Cylinder", "IndexWeights", "MeshObstacle", "MissingExtraError", "Objective", "Obstacle",
    "OptionError", "QueryError", "RobotFileError", "RouteResult", "Sphere", "Status", "StepGraph",
    "TrajectoryFileError", "Truss", "TrussFileError", "TrussmpError", "__version__", "build_step_graph",
    "cubic_lattice", "get_planner", "list_planners", "load_truss", "mast", "models_dir", "octet_lattice",
    "plan_route", "ring_segment", "route_metrics", "save_truss", "triangular_prism", "truss_from_dict",
    "truss_to_dict", *_LAZY,
]
