"""Preview of a saved mission: every robot animated on the common clock, each in its own colour,
with the moving obstacles; a live meshcat server or one self-contained HTML file.

The truss and its static obstacles come from :func:`trussmp.viz.scene.scene`; every robot's
route (translucent) and body are drawn in the robot's colour, the moving obstacles in one
colour no robot has, under ``trussmp/routes``, ``trussmp/robots`` and ``trussmp/moving``, all
animated in one meshcat animation (frame k at t = k / fps). :func:`draw_mission` is the
drawing routine the assembly preview (:mod:`trussmp.assembly.view`) adds its members to.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import meshcat.geometry as mg
import numpy as np
from meshcat.animation import Animation

from ..motion import load_trajectory
from ..robot import load_robot
from .check import _keyframe_obstacle, read_plan_folder
from .format import MissionFileError

log = logging.getLogger(__name__)

#: one colour per robot, in listing order (then repeating)
PALETTE = (0xF08A24, 0x2A9D8F, 0x8E44AD, 0xE63946, 0x457B9D, 0x6A994E, 0xF4A261, 0x1D3557)
#: moving obstacles: one colour no robot of the palette has
OBSTACLE_COLOR = 0xE0218A
MAX_FRAMES = 6000


def _state(traj: Any, t: float) -> tuple[np.ndarray, str, np.ndarray]:
    k = int(np.clip(np.searchsorted(traj.t, t, side="right") - 1, 0, len(traj.t) - 1))
    if k + 1 < len(traj.t) and traj.t[k + 1] > traj.t[k]:
        s = float(np.clip((t - traj.t[k]) / (traj.t[k + 1] - traj.t[k]), 0.0, 1.0))
        return (1 - s) * traj.q[k] + s * traj.q[k + 1], traj.stance[k + 1], traj.base_pose[k + 1]
    return traj.q[k], traj.stance[k], traj.base_pose[k]


def robot_colour(k: int) -> int:
    """The colour of the ``k``-th robot of a mission (listing order)."""
    return PALETTE[k % len(PALETTE)]


def frame_times(end: float, fps: float) -> np.ndarray:
    """Animation frame times on the common clock, 0 .. ``end`` (frame k at ``times[k]``)."""
    if fps <= 0:
        raise MissionFileError(f"fps: must be positive, got {fps!r}")
    n = min(MAX_FRAMES, math.ceil(end * fps - 1e-9) + 1)  # frames k / fps apart when end * fps is whole
    return np.linspace(0.0, end, n)


def draw_mission(vis: Any, truss: Any, robots: list[tuple[str, Any, Any]], moving: list[Any], *,
                 fps: float = 10.0, play: bool = True, end: float | None = None,
                 extra: Callable[[Any, Animation, np.ndarray], None] | None = None) -> Any:
    """Draw ``truss`` and animate ``robots`` (``(name, trajectory, robot)``, each in its own colour)
    and the keyframed ``moving`` obstacles on one clock; ``extra(root, anim, times)`` adds more
    animated content (e.g. members) to the same animation before it is sent."""
    from ..viz.scene import ROOT, _merge, _safe, balls_mesh, scene, shape_mesh, tubes_mesh

    scene(truss, vis=vis, play=False)
    root = vis[ROOT]
    r = max(truss.strut_radius * 1.5, truss.node_radius * 0.35)
    for k, (name, tr, _) in enumerate(robots):  # each route in its robot's colour, translucent
        if tr.route and len(tr.route) > 1:
            pts = truss.xyz[truss.indices(list(tr.route))] + np.array([0.0, 0.0, 2.2 * r * k])
            v, f = _merge([tubes_mesh(pts[:-1], pts[1:], r, 10), balls_mesh(pts, r, 1)])
            root["routes"][_safe(name)].set_object(mg.TriangularMeshGeometry(v, f),
                                                  mg.MeshLambertMaterial(color=robot_colour(k), opacity=0.45))
    if end is None:
        end = max(float(tr.t[-1]) for _, tr, _ in robots)
    times = frame_times(end, fps)
    anim = Animation(default_framerate=(len(times) - 1) / end if end > 0 else fps)  # frame k at times[k]
    for k, (name, tr, robot) in enumerate(robots):
        node = root["robots"][name]
        shapes = robot.collision_shapes()
        for i, s in enumerate(shapes):
            v, f = shape_mesh(s.kind, s.dims)
            node[f"{i:02d}"].set_object(mg.TriangularMeshGeometry(v, f),
                                        mg.MeshLambertMaterial(color=robot_colour(k)))
        for fno, t in enumerate(times):
            q, st, b = _state(tr, float(t))
            P = robot.shape_placements(q, st, b)
            with anim.at_frame(node, fno) as frame:
                for i in range(len(shapes)):
                    frame[f"{i:02d}"].set_transform(P[i])
            if fno == 0:
                for i in range(len(shapes)):
                    node[f"{i:02d}"].set_transform(P[i])
    group = root["moving"]
    for ob in moving:
        v, f = shape_mesh({"box": "box", "sphere": "sphere", "cylinder": "cylinder"}[ob.shape], ob.dims)
        group[ob.name].set_object(mg.TriangularMeshGeometry(v, f),
                                  mg.MeshLambertMaterial(color=OBSTACLE_COLOR, opacity=0.8))
        group[ob.name].set_transform(ob.pose_at(0.0))
        for fno, t in enumerate(times):
            with anim.at_frame(group, fno) as frame:
                frame[ob.name].set_transform(ob.pose_at(float(t)))
    if extra is not None:
        extra(root, anim, times)
    vis.set_animation(anim, play=play, repetitions=1)
    log.debug("mission scene: %d robots, %d moving obstacles, %d frames", len(robots), len(moving), len(times))
    return vis


def mission_scene(folder: str | os.PathLike, vis: Any = None, *, fps: float = 10.0, play: bool = True) -> Any:
    """Draw the mission plan in ``folder`` (its ``mission.json``) into ``vis`` (a new offline one if None)."""
    from ..viz.scene import offline_visualizer

    mj, base, d, truss = read_plan_folder(folder)
    if d.get("status") != "FOUND":
        raise MissionFileError(f"{mj}: not a found mission plan")
    robots = []
    for rd in d["robots"]:
        tr = load_trajectory(base / rd["files"]["trajectory"])
        robots.append((rd["name"], tr, load_robot(tr.robot_path) if tr.robot_path else load_robot("default")))
    moving = [_keyframe_obstacle(o) for o in d.get("moving_obstacles", []) if "keyframes" in o]
    for o in d.get("moving_obstacles", []):
        if "trajectory" in o:
            tr = load_trajectory(base / o["trajectory"])
            robots.append((o["name"], tr, load_robot(tr.robot_path) if tr.robot_path else load_robot("default")))
    if vis is None:
        vis = offline_visualizer()
    return draw_mission(vis, truss, robots, moving, fps=fps, play=play)


def save_mission_html(path: str | os.PathLike, folder: str | os.PathLike, *, paused_at: float | None = None,
                      fps: float = 10.0) -> Path:
    """One self-contained HTML file animating the mission plan in ``folder``."""
    from ..viz.scene import write_scene_html

    return write_scene_html(path, mission_scene(folder, fps=fps, play=paused_at is None), paused_at, "trussmp: mission")


def show_mission(folder: str | os.PathLike, *, fps: float = 10.0) -> Any:
    """Serve the mission on a live meshcat server (127.0.0.1); returns the running LiveViewer."""
    from ..viz.scene import serve_scene

    return serve_scene(lambda vis: mission_scene(folder, vis, fps=fps))
