"""trussmp: collision-free motion planning for a cellular robot climbing a space truss.

The public API; a user never needs deeper imports::

    import trussmp as tm
    truss = tm.load_truss("paper")
    graph = tm.build_step_graph(truss, reach_max=1.41)
    route = tm.plan_route(graph, 9, 21, planner="astar")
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
from .generators import cubic_lattice, triangular_prism
from .obstacles import Box, Cylinder, MeshObstacle, Obstacle, Sphere
from .routing import PLANNERS, get_planner, list_planners, plan_route
from .routing.base import IndexWeights, Objective, RouteResult, Status, route_metrics
from .steps import StepGraph, build_step_graph
from .truss import Truss, load_truss, models_dir, save_truss, truss_from_dict, truss_to_dict

__version__ = "0.1.0"

__all__ = [
    "PLANNERS", "Box", "Cylinder", "IndexWeights", "MeshObstacle", "MissingExtraError", "Objective", "Obstacle",
    "OptionError", "QueryError", "RobotFileError", "RouteResult", "Sphere", "Status", "StepGraph",
    "TrajectoryFileError", "Truss", "TrussFileError", "TrussmpError", "__version__", "build_step_graph",
    "cubic_lattice", "get_planner", "list_planners", "load_truss", "models_dir", "plan_route", "route_metrics",
    "save_truss", "triangular_prism", "truss_from_dict", "truss_to_dict",
]
