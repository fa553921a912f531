"""3-D previews in meshcat: truss, obstacles, routes and the robot's animated motion.

The truss is drawn as two merged meshes (struts, ball heads), so trusses with 10^4
struts stay fast; the robot is drawn from the collision shapes the planner checks,
one meshcat object per shape whose transform is animated along a trajectory.

Scene content sits under one root node ``trussmp`` that is shifted so the truss's
footprint is centred on the viewer's origin and its lowest node rests on the grid.

* :func:`scene` fills a visualizer (offline by default).
* :func:`save_html` writes one self-contained HTML file (viewer JS inlined, no network).
* :func:`show` starts meshcat's server on 127.0.0.1 and returns a :class:`LiveViewer`; the
  server (:mod:`meshcat_server`) listens on 127.0.0.1 only and ends with this process.
"""

from __future__ import annotations

import base64
import logging
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import umsgpack

from ..errors import QueryError, TrussmpError
from ..files import atomic_write_text
from ..geometry import rot_z_to, rot_z_to_many
from ..obstacles import Box, Cylinder, MeshObstacle, Sphere
from ..truss import Truss
from ._meshcat import VIEWER_ROOT, Animation, SceneTree, find_node, meshcat, mg, walk
from .live import LOCALHOST, LiveViewer

log = logging.getLogger(__name__)

ROOT = "trussmp"
DEFAULT_FPS = 30.0
#: at most this many animation frames; longer trajectories are sampled more coarsely
MAX_FRAMES = 6000

STRUT_COLOR = 0x9A9AA6
NODE_COLOR = 0xC8C8D2
BLOCKED_COLOR = 0xE02020
OBSTACLE_COLOR = 0x8A5CC8
OBSTACLE_OPACITY = 0.35
ROBOT_COLOR = 0xF08A24
GRIPPER_COLOR = 0x2F6FE0
GRIP_COLOR = 0x20B050
START_COLOR = 0x20B050
GOAL_COLOR = 0xF0C020
#: route colours, in the order the routes are given
ROUTE_COLORS = (0xE0218A, 0x1F9BE0, 0x30C030, 0xF07010, 0x8040E0, 0x10C0B0, 0xB0A000, 0x606060)

_RX90 = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])  # meshcat Y-axis -> local Z


# ---- offline window ---------------------------------------------------------------------
class OfflineWindow:
    """A meshcat window that records commands in a scene tree instead of sending them.

    Duck-types :class:`meshcat.visualizer.ViewerWindow` (``send``, ``get_scene``) and keeps
    the tree the same way meshcat's server does, so :meth:`get_scene` returns the same
    self-contained HTML as ``Visualizer.static_html()`` with a live server.
    """

    web_url: str | None = None
    server_proc = None

    def __init__(self) -> None:
        self.tree = SceneTree()

    def send(self, command: Any) -> None:
        d = command.lower()
        data = umsgpack.packb(d)
        path = [p for p in d["path"].split("/") if p]
        kind = d["type"]
        if kind == "delete":
            if not path:
                self.tree = SceneTree()
            else:
                find_node(self.tree, path[:-1]).pop(path[-1], None)
            return
        node = find_node(self.tree, path)
        if kind == "set_transform":
            node.transform = data
        elif kind == "set_object":
            node.object, node.properties = data, []
        elif kind == "set_property":
            node.properties.append(data)
        elif kind == "set_animation":
            node.animation = data

    def messages(self) -> list[bytes]:
        """The recorded scene as packed viewer commands: objects, properties, transforms, then animations."""
        out: list[bytes] = []
        anims: list[bytes] = []
        for n in walk(self.tree):
            out.extend(([n.object] if n.object else []) + list(n.properties))
            if n.transform:
                out.append(n.transform)
            if n.animation:
                anims.append(n.animation)
        return out + anims

    def get_scene(self, extra_js: str = "", title: str = "trussmp") -> str:
        """Self-contained HTML of the recorded scene (meshcat's viewer inlined).

        Commands run synchronously, in order, before ``extra_js``.
        """
        js = Path(VIEWER_ROOT, "main.min.js").read_text(encoding="utf-8")
        msgs = ",\n".join('"' + base64.b64encode(m).decode("ascii") + '"' for m in self.messages())
        return (
            "<!DOCTYPE html>\n<html><head><meta charset=utf-8><title>" + _html_escape(title) + "</title>"
            "<style>body{margin:0} #meshcat-pane{width:100vw;height:100vh;overflow:hidden}</style>"
            "</head><body><div id=\"meshcat-pane\"></div>\n<script>" + js + "</script>\n<script>\n"
            "var viewer = new MeshCat.Viewer(document.getElementById(\"meshcat-pane\"));\n"
            "var trussmpCommands = [" + msgs + "];\n"
            "for (const b64 of trussmpCommands) {\n"
            "  const s = atob(b64); const buf = new Uint8Array(s.length);\n"
            "  for (let i = 0; i < s.length; i++) buf[i] = s.charCodeAt(i);\n"
            "  viewer.handle_command_bytearray(buf);\n}\n"
            "trussmpCommands = null;\n" + extra_js + "\n</script></body></html>\n"
        )


def _html_escape(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def offline_visualizer() -> meshcat.Visualizer:
    """A :class:`meshcat.Visualizer` that needs no server (see :class:`OfflineWindow`)."""
    return meshcat.Visualizer(window=OfflineWindow())


# ---- meshes -----------------------------------------------------------------------------
def tubes_mesh(p0: np.ndarray, p1: np.ndarray, radius: float, sides: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Open prisms of ``sides`` sides from ``p0[i]`` to ``p1[i]``, merged: (vertices, faces)."""
    p0 = np.asarray(p0, dtype=float).reshape(-1, 3)
    p1 = np.asarray(p1, dtype=float).reshape(-1, 3)
    keep = np.linalg.norm(p1 - p0, axis=1) > 0
    p0, p1 = p0[keep], p1[keep]
    m = len(p0)
    if m == 0:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    R = rot_z_to_many(p1 - p0)  # (m, 3, 3)
    ang = np.linspace(0.0, 2 * np.pi, sides, endpoint=False)
    ring = radius * (np.cos(ang)[:, None] * R[:, None, :, 0] + np.sin(ang)[:, None] * R[:, None, :, 1])  # (m,k,3)
    verts = np.concatenate([p0[:, None] + ring, p1[:, None] + ring], axis=1).reshape(-1, 3)
    k = np.arange(sides)
    kn = (k + 1) % sides
    local = np.concatenate([np.stack([k, kn, sides + kn], 1), np.stack([k, sides + kn, sides + k], 1)])
    faces = (local[None] + (2 * sides * np.arange(m))[:, None, None]).reshape(-1, 3)
    return verts, faces


def _unit_sphere(subdivisions: int) -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    return np.asarray(s.vertices), np.asarray(s.faces)


def balls_mesh(centers: np.ndarray, radius: float, subdivisions: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Icospheres of ``radius`` at each centre, merged: (vertices, faces)."""
    c = np.asarray(centers, dtype=float).reshape(-1, 3)
    v, f = _unit_sphere(subdivisions)
    verts = (c[:, None, :] + radius * v[None]).reshape(-1, 3)
    faces = (f[None] + (len(v) * np.arange(len(c)))[:, None, None]).reshape(-1, 3)
    return verts, faces


def _merge(parts: Iterable[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    vs, fs, off = [], [], 0
    for v, f in parts:
        vs.append(v)
        fs.append(f + off)
        off += len(v)
    if not vs:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    return np.concatenate(vs), np.concatenate(fs)


def _mesh_object(vis: meshcat.Visualizer, v: np.ndarray, f: np.ndarray, color: int, opacity: float = 1.0) -> None:
    if len(f) == 0:
        return
    vis.set_object(mg.TriangularMeshGeometry(v, f), mg.MeshLambertMaterial(color=color, opacity=opacity))


def shape_mesh(kind: str, dims: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """Mesh of a robot collision shape in its own frame (capsules/cylinders along z, centred)."""
    import trimesh

    if kind == "capsule":
        m = trimesh.creation.capsule(height=float(dims[1]), radius=float(dims[0]), count=(12, 12))
    elif kind == "cylinder":
        m = trimesh.creation.cylinder(radius=float(dims[0]), height=float(dims[1]), sections=16)
    elif kind == "sphere":
        m = trimesh.creation.icosphere(subdivisions=2, radius=float(dims[0]))
    elif kind == "box":
        m = trimesh.creation.box(extents=[float(x) for x in dims[:3]])
    else:
        raise TrussmpError(f"robot shape kind {kind!r} cannot be drawn (known: capsule, cylinder, sphere, box)")
    return np.asarray(m.vertices), np.asarray(m.faces)


# ---- routes -----------------------------------------------------------------------------
RouteLike = Sequence[int] | Any  # a node-id sequence, or an object with ``.nodes`` (RouteResult)


def route_nodes(route: RouteLike) -> list[int]:
    """Node ids of a route given as a sequence or as a route result (``.nodes``)."""
    nodes = getattr(route, "nodes", route)
    try:
        out = [int(n) for n in nodes]
    except (TypeError, ValueError):
        raise QueryError(f"route: expected a sequence of node ids, got {route!r}") from None
    return out


def normalize_routes(routes: Mapping[str, RouteLike] | RouteLike | None) -> dict[str, list[int]]:
    """``{name: node ids}`` from a mapping, a single route (named ``"route"``) or ``None``."""
    if routes is None:
        return {}
    if isinstance(routes, Mapping):
        return {str(k): route_nodes(v) for k, v in routes.items()}
    return {"route": route_nodes(routes)}


def _route_points(truss: Truss, nodes: list[int], name: str) -> np.ndarray:
    try:
        return truss.xyz[truss.indices(nodes)] if nodes else np.zeros((0, 3))
    except QueryError as exc:
        raise QueryError(f"route {name!r}: {exc}") from None


# ---- the scene --------------------------------------------------------------------------
def root_transform(truss: Truss) -> np.ndarray:
    """Shift putting the truss footprint's centre at the origin and its lowest node at z = 0."""
    lo, hi = truss.bounds()
    T = np.eye(4)
    T[:3, 3] = -np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]])
    return T


def _camera(vis: meshcat.Visualizer, truss: Truss) -> None:
    lo, hi = truss.bounds()
    ext = hi - lo
    size = max(float(np.linalg.norm(ext)), 0.5)
    # viewer's camera frame is Y-up: world (x, y, z) -> (x, z, -y)
    eye = np.array([0.5, -0.7, 0.45]) * size + np.array([0.0, 0.0, ext[2] / 2])
    vis["/Cameras/default/rotated/<object>"].set_property("position", [float(eye[0]), float(eye[2]), float(-eye[1])])


def _draw_truss(vis: meshcat.Visualizer, truss: Truss) -> None:
    m = truss.n_struts
    sides = 8 if m <= 2000 else 5
    sub = 1 if truss.n_nodes <= 5000 else 0
    idx = truss.strut_indices
    _mesh_object(vis["struts"], *tubes_mesh(truss.xyz[idx[:, 0]], truss.xyz[idx[:, 1]], truss.strut_radius, sides),
                 STRUT_COLOR)
    blocked = truss.blocked_mask
    _mesh_object(vis["nodes"], *balls_mesh(truss.xyz[~blocked], truss.node_radius, sub), NODE_COLOR)
    if blocked.any():
        _mesh_object(vis["blocked"], *balls_mesh(truss.xyz[blocked], truss.node_radius * 1.3, sub), BLOCKED_COLOR)


def _pose(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


def _draw_obstacles(vis: meshcat.Visualizer, truss: Truss) -> None:
    mat = mg.MeshLambertMaterial(color=OBSTACLE_COLOR, opacity=OBSTACLE_OPACITY)
    for k, ob in enumerate(truss.obstacles):
        node = vis[f"{k:03d}_{_safe(ob.name)}"]
        if isinstance(ob, Box):
            node.set_object(mg.Box([float(x) for x in ob.size]), mat)
            node.set_transform(_pose(ob.rotation, ob.center))
        elif isinstance(ob, Sphere):
            node.set_object(mg.Sphere(float(ob.radius)), mat)
            node.set_transform(_pose(np.eye(3), ob.center))
        elif isinstance(ob, Cylinder):
            axis = ob.end - ob.start
            node.set_object(mg.Cylinder(float(np.linalg.norm(axis)), float(ob.radius)), mat)
            node.set_transform(_pose(rot_z_to(axis), (ob.start + ob.end) / 2) @ _RX90)
        elif isinstance(ob, MeshObstacle):
            node.set_object(mg.TriangularMeshGeometry(ob.vertices, ob.faces), mat)
        else:
            log.warning("obstacle %s: kind %r is not drawn", ob.name, ob.kind)


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name) or "obstacle"


def _draw_routes(vis: meshcat.Visualizer, truss: Truss, routes: dict[str, list[int]]) -> None:
    r = max(truss.strut_radius * 1.8, truss.node_radius * 0.45)
    for k, (name, nodes) in enumerate(routes.items()):
        pts = _route_points(truss, nodes, name)
        if len(pts) == 0:
            continue
        # lift each further route a little so overlapping legs of several planners stay visible
        pts = pts + np.array([0.0, 0.0, 2.2 * r * k])
        color = ROUTE_COLORS[k % len(ROUTE_COLORS)]
        tube = tubes_mesh(pts[:-1], pts[1:], r, 10)
        joints = balls_mesh(pts, r, 1)
        _mesh_object(vis[_safe(name)], *_merge([tube, joints]), color)
    first = next((v for v in routes.values() if len(v) >= 1), None)
    if first:
        ends = _route_points(truss, [first[0], first[-1]], "route")
        _mesh_object(vis["start"], *balls_mesh(ends[:1], truss.node_radius * 1.45, 2), START_COLOR, 0.6)
        _mesh_object(vis["goal"], *balls_mesh(ends[1:], truss.node_radius * 1.45, 2), GOAL_COLOR, 0.6)


def _frame_times(trajectory: Any, fps: float) -> np.ndarray:
    t0, t1 = float(trajectory.t[0]), float(trajectory.t[-1])
    if t1 <= t0:
        return np.array([t0])
    n = int(np.floor((t1 - t0) * fps + 1e-9)) + 1
    if n > MAX_FRAMES:
        n = MAX_FRAMES
    times = t0 + np.arange(n) / fps if n < MAX_FRAMES else np.linspace(t0, t1, n)
    if times[-1] < t1 - 1e-9 and n < MAX_FRAMES:
        times = np.append(times, t1)
    return times


def trajectory_state(trajectory: Any, time: float) -> tuple[np.ndarray, str, np.ndarray]:
    """``(q, stance, base_pose)`` at ``time``: linear in ``q`` between samples of one stance."""
    k = trajectory.sample_at(time)
    q = trajectory.q[k]
    if k + 1 < len(trajectory.t):
        same = (trajectory.stance[k] == trajectory.stance[k + 1]
                and trajectory.stance_node[k] == trajectory.stance_node[k + 1])
        dt = trajectory.t[k + 1] - trajectory.t[k]
        if same and dt > 0:
            s = float(np.clip((time - trajectory.t[k]) / dt, 0.0, 1.0))
            q = (1 - s) * q + s * trajectory.q[k + 1]
    return np.asarray(q, float), trajectory.stance[k], trajectory.base_pose[k]


def _draw_robot(vis: meshcat.Visualizer, robot: Any, trajectory: Any | None, truss: Truss,
                fps: float) -> Animation | None:
    shapes = robot.collision_shapes()
    names = [f"{s.index:02d}_{_safe(s.name)}" for s in shapes]
    for s, name in zip(shapes, names):
        color = GRIPPER_COLOR if s.gripper else ROBOT_COLOR
        _mesh_object(vis[name], *shape_mesh(s.kind, s.dims), color)
    if trajectory is None:
        q = np.clip(np.zeros(robot.nq), robot.lower, robot.upper)
        lo, hi = truss.bounds()
        base = np.eye(4)
        base[:3, 3] = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2] + truss.node_radius]
        for name, T in zip(names, robot.shape_placements(q, "A", base)):
            vis[name].set_transform(T)
        return None
    if list(trajectory.joint_names) != list(robot.joint_names):
        raise TrussmpError(f"trajectory joints {list(trajectory.joint_names)} do not match robot {robot.name!r} "
                           f"joints {list(robot.joint_names)}")
    times = _frame_times(trajectory, fps)
    q, stance, base = trajectory_state(trajectory, float(times[0]))
    for name, T in zip(names, robot.shape_placements(q, stance, base)):
        vis[name].set_transform(T)
    if len(times) < 2:
        return None
    anim = Animation(default_framerate=fps)
    t0 = float(times[0])
    for time in times:
        frame_no = round((time - t0) * fps)
        q, stance, base = trajectory_state(trajectory, float(time))
        with anim.at_frame(vis, frame_no) as frame:
            for name, T in zip(names, robot.shape_placements(q, stance, base)):
                frame[name].set_transform(T)
    return anim


def _draw_grips(vis: meshcat.Visualizer, truss: Truss, trajectory: Any, anim: Animation | None, fps: float) -> None:
    t0 = float(trajectory.t[0])
    r = truss.node_radius * 1.25
    for k, g in enumerate(trajectory.grips):
        try:
            node = int(g["node"])
            p = truss.xyz[truss.index(node)]
        except (KeyError, TypeError, ValueError, QueryError):
            log.warning("grip %d: unknown node %r, not drawn", k, g.get("node") if isinstance(g, dict) else g)
            continue
        name = f"{k:03d}_node{node}"
        _mesh_object(vis[name], *balls_mesh(p[None], r, 2), GRIP_COLOR, 0.55)
        t = float(g.get("t", t0) or t0)
        if anim is not None and t > t0:
            with anim.at_frame(vis, 0) as frame:
                frame[name].set_property("visible", "boolean", False)
            with anim.at_frame(vis, round((t - t0) * fps)) as frame:
                frame[name].set_property("visible", "boolean", True)


def scene(
    truss: Truss,
    routes: Mapping[str, RouteLike] | RouteLike | None = None,
    robot: Any | None = None,
    trajectory: Any | None = None,
    vis: meshcat.Visualizer | None = None,
    *,
    fps: float = DEFAULT_FPS,
    play: bool = True,
) -> meshcat.Visualizer:
    """Draw ``truss`` (plus routes, robot, trajectory) into ``vis`` (a new offline one if ``None``).

    ``routes``: one node-id sequence, or ``{planner: nodes}`` drawn in different colours
    (``RouteResult`` values work too); defaults to the trajectory's route. ``robot``
    defaults to the trajectory's robot module file. The trajectory is resampled at
    ``fps`` into a meshcat animation; grips appear at their grip times.
    """
    from ..robot import load_robot

    if vis is None:
        vis = offline_visualizer()
    if fps <= 0:
        raise TrussmpError(f"fps: must be positive, got {fps!r}")
    if routes is None and trajectory is not None and trajectory.route:
        routes = {"route": list(trajectory.route)}
    route_map = normalize_routes(routes)
    if robot is None and trajectory is not None:
        if trajectory.robot_path is None:
            raise TrussmpError("trajectory names no robot module file: pass the robot explicitly")
        robot = load_robot(trajectory.robot_path)
    root = vis[ROOT]
    root.delete()
    root.set_transform(root_transform(truss))
    _draw_truss(root["truss"], truss)
    if truss.obstacles:
        _draw_obstacles(root["obstacles"], truss)
    if route_map:
        _draw_routes(root["routes"], truss, route_map)
    anim = None
    if robot is not None:
        anim = _draw_robot(root["robot"], robot, trajectory, truss, fps)
    if trajectory is not None and trajectory.grips:
        _draw_grips(root["grips"], truss, trajectory, anim, fps)
    if anim is not None:
        vis.set_animation(anim, play=play, repetitions=1)
    _camera(vis, truss)
    log.debug("scene: %d struts, %d routes, robot %s, %s", truss.n_struts, len(route_map),
              getattr(robot, "name", None), "animated" if anim is not None else "static")
    return vis


def _seek_js(time: float) -> str:
    return (f"viewer.animator.play(); viewer.animator.pause(); viewer.animator.seek({float(time)!r}); "
            f"viewer.animator.display_progress({float(time)!r});")


def scene_html(vis: meshcat.Visualizer, paused_at: float | None = None, title: str = "trussmp") -> str:
    """Self-contained HTML of an offline visualizer; ``paused_at``: open paused at that time (s)."""
    window = vis.window
    if not isinstance(window, OfflineWindow):
        return vis.static_html()
    return window.get_scene(_seek_js(paused_at) if paused_at is not None else "", title=title)


def write_scene_html(path: str | os.PathLike, vis: meshcat.Visualizer, paused_at: float | None, title: str) -> Path:
    """Write an offline visualizer's scene as one self-contained HTML file (atomically); returns the path."""
    html = scene_html(vis, paused_at, title)
    out = Path(path)
    atomic_write_text(out, html)
    log.info("wrote %s (%.2f MB)", out, len(html) / 1e6)
    return out


def serve_scene(draw: Callable[[meshcat.Visualizer], Any], host: str = LOCALHOST) -> LiveViewer:
    """Start a meshcat server, ``draw(vis)`` into it, return the running :class:`LiveViewer`
    (the server is stopped again if drawing fails)."""
    viewer = LiveViewer(host)
    try:
        draw(viewer.vis)
    except BaseException:
        viewer.close()
        raise
    return viewer


def save_html(
    path: str | os.PathLike,
    truss: Truss,
    routes: Mapping[str, RouteLike] | RouteLike | None = None,
    robot: Any | None = None,
    trajectory: Any | None = None,
    *,
    fps: float = DEFAULT_FPS,
    paused_at: float | None = None,
    title: str | None = None,
) -> Path:
    """Write the scene as one self-contained HTML file (atomically); returns the path.

    The file needs no server and makes no network request. ``paused_at`` opens the
    animation paused at that trajectory time (seconds from its start) instead of playing.
    """
    vis = scene(truss, routes, robot, trajectory, fps=fps, play=paused_at is None)
    return write_scene_html(path, vis, paused_at, title or f"trussmp: {truss.name}")


def show(
    truss: Truss,
    routes: Mapping[str, RouteLike] | RouteLike | None = None,
    robot: Any | None = None,
    trajectory: Any | None = None,
    *,
    fps: float = DEFAULT_FPS,
    host: str = LOCALHOST,
) -> LiveViewer:
    """Start a meshcat server on 127.0.0.1, draw the scene, return the running :class:`LiveViewer`.

    Nothing is printed: read ``viewer.url``. Stop it with ``viewer.close()`` or a ``with`` block.
    ``host``: the web server's address; anything but 127.0.0.1 opens it to other machines.
    """
    return serve_scene(lambda vis: scene(truss, routes, robot, trajectory, vis=vis, fps=fps), host)
