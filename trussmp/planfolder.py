"""A plan's output folder: every file the plan needs, put in place all at once.

A plan folder is self-contained::

    plan_9_21/
        trajectory.json        # names the files below by plain names inside the folder
        trajectory.csv
        truss.json             # the truss exactly as planned (obstacles, blocked nodes)
        meshes/...             # mesh files of mesh obstacles, if any
        cellular_biped.yaml    # the robot's module file (its own name)
        cellular_biped.urdf    # the same robot as URDF
        preview.html           # optional static preview, when asked for inside the folder

:func:`save_plan` writes the whole set into a staging folder beside the target, reads
it back to check it (the truss must load to exactly the truss that was planned, the
robot to the same robot), and renames it into place last (see
:class:`~trussmp.files.AtomicDirectory` for the guarantee). The folder can then be
copied or moved anywhere and reopened from any current directory.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import os
import shutil
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import OutputError, TrussmpError
from .files import AtomicDirectory, atomic_write_text
from .obstacles import MeshObstacle
from .truss import Truss, load_truss, save_truss

log = logging.getLogger(__name__)

TRAJECTORY_JSON = "trajectory.json"
TRAJECTORY_CSV = "trajectory.csv"
TRUSS_FILE = "truss.json"
MESH_DIR = "meshes"
RESERVED = frozenset({TRAJECTORY_JSON, TRAJECTORY_CSV, TRUSS_FILE, MESH_DIR})


@dataclass
class PlanFolder:
    """The files of a written plan folder (final paths)."""

    path: Path
    trajectory: Path
    csv: Path
    truss: Path
    robot: Path | None
    robot_urdf: Path
    meshes: list[Path] = field(default_factory=list)
    html: Path | None = None

    def files(self) -> list[Path]:
        """Every file written, the HTML included."""
        out = [self.trajectory, self.csv, self.truss, *self.meshes]
        out += [p for p in (self.robot, self.robot_urdf, self.html) if p is not None]
        return out


# ---- validation ---------------------------------------------------------------------------
def _writable_dir(d: Path, what: str, p: Path) -> None:
    if not d.exists():
        raise OutputError(f"{what} {p}: folder {d} does not exist")
    if not d.is_dir():
        raise OutputError(f"{what} {p}: {d} is not a folder")
    if not os.access(d, os.W_OK | os.X_OK):
        raise OutputError(f"{what} {p}: folder {d} is not writable")


def _is_plan_folder(d: Path) -> bool:
    try:
        entries = os.listdir(d)
    except OSError:
        return False
    return not entries or TRAJECTORY_JSON in entries


def check_output_dir(path: str | os.PathLike, what: str = "output folder") -> Path:
    """Check that a plan folder can be written at ``path`` (before any planning).

    The parent must exist and be writable; ``path`` must not exist, or be an empty folder
    or a previous plan folder (one holding ``trajectory.json``), which is replaced whole.
    Returns the absolute path; raises :class:`OutputError` naming it.
    """
    p = Path(os.path.abspath(path))
    if p.parent == p:
        raise OutputError(f"{what} {path}: cannot replace the root folder")
    _writable_dir(p.parent, what, Path(path))
    if p.is_symlink():
        raise OutputError(f"{what} {path}: is a symbolic link (name the folder itself)")
    if p.exists():
        if not p.is_dir():
            raise OutputError(f"{what} {path}: exists and is not a folder")
        if not _is_plan_folder(p):
            raise OutputError(f"{what} {path}: folder exists and is not a plan folder (no {TRAJECTORY_JSON})")
        if not os.access(p, os.W_OK | os.X_OK):
            raise OutputError(f"{what} {path}: folder is not writable")
    return p


def check_output_file(path: str | os.PathLike, out_dir: str | os.PathLike | None = None,
                      what: str = "output file") -> Path:
    """Check that a file can be written at ``path``: its folder exists and is writable (or is
    the plan folder ``out_dir`` about to be written) and ``path`` is not a folder."""
    p = Path(os.path.abspath(path))
    if p.is_dir():
        raise OutputError(f"{what} {path}: is a folder")
    if out_dir is not None and p.parent == Path(os.path.abspath(out_dir)):
        if p.name in RESERVED:
            raise OutputError(f"{what} {path}: {p.name!r} is a file of the plan itself")
        return p
    _writable_dir(p.parent, what, Path(path))
    if p.exists() and not os.access(p, os.W_OK):
        raise OutputError(f"{what} {path}: is not writable")
    return p


# ---- writing ------------------------------------------------------------------------------
def _copy_meshes(truss: Truss, folder: Path) -> tuple[Truss, list[str]]:
    """The truss with its mesh obstacles' files copied to ``folder/meshes``."""
    if not any(isinstance(o, MeshObstacle) for o in truss.obstacles):
        return truss, []
    mesh_dir = folder / MESH_DIR
    mesh_dir.mkdir()
    used: set[str] = set()
    names: list[str] = []
    obstacles = []
    for k, ob in enumerate(truss.obstacles):
        if not isinstance(ob, MeshObstacle):
            obstacles.append(ob)
            continue
        if ob.path is not None and Path(ob.path).is_file():
            stem, ext = Path(ob.path).stem, Path(ob.path).suffix
        else:
            stem, ext = _safe(ob.name), ".obj"
        name = stem + ext
        if name in used:
            name = f"{stem}_{k}{ext}"
        used.add(name)
        dest = mesh_dir / name
        if ob.path is not None and Path(ob.path).is_file():
            shutil.copyfile(ob.path, dest)
            obstacles.append(dataclasses.replace(ob, file=f"{MESH_DIR}/{name}", path=dest))
        else:  # built in code: export its triangles in metres, every digit kept
            import trimesh
            from trimesh.exchange.obj import export_obj

            mesh = trimesh.Trimesh(ob.vertices, ob.faces, process=False)
            dest.write_text(export_obj(mesh, include_normals=False, include_color=False, include_texture=False,
                                       digits=17, header=None), encoding="utf-8")
            obstacles.append(dataclasses.replace(ob, file=f"{MESH_DIR}/{name}", path=dest, units="m"))
        names.append(f"{MESH_DIR}/{name}")
    return dataclasses.replace(truss, obstacles=tuple(obstacles)), names


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name) or "mesh"


def _obstacle_key(ob: Any) -> Any:
    if isinstance(ob, MeshObstacle):
        return ("mesh", ob.name, ob.vertices.tobytes(), ob.vertices.shape, ob.faces.tobytes(), ob.faces.shape)
    return (ob.kind, ob.name, repr(ob.to_json(1.0)))


def same_truss(a: Truss, b: Truss) -> bool:
    """``a`` and ``b`` describe exactly the same truss (bit-equal coordinates and radii)."""
    return (np.array_equal(a.node_ids, b.node_ids) and np.array_equal(a.xyz, b.xyz)
            and np.array_equal(a.struts, b.struts) and a.node_radius == b.node_radius
            and a.strut_radius == b.strut_radius and a.blocked_nodes == b.blocked_nodes
            and a.name == b.name and [_obstacle_key(o) for o in a.obstacles] == [_obstacle_key(o) for o in b.obstacles])


def _robot_names(robot: Any) -> tuple[str | None, str]:
    src = getattr(robot.spec, "source", None)
    if src is not None and Path(src).is_file():
        module = Path(src).name
        stem = Path(src).stem
        if module in RESERVED or stem + ".urdf" in RESERVED:
            module, stem = "robot" + Path(src).suffix, "robot"
        return module, stem + ".urdf"
    return None, _safe(robot.spec.name) + ".urdf"


def save_plan(plan: Any, out_dir: str | os.PathLike, truss: Truss | None = None, robot: Any | None = None, *,
              html: str | os.PathLike | None = None, paused_at: float | None = None,
              fps: float = 30.0) -> PlanFolder:
    """Write ``plan`` (a found :class:`MotionPlan` or a :class:`Trajectory`) as a plan folder.

    ``truss`` and ``robot`` are the ones it was planned with (default: loaded from the
    trajectory's files). ``html``: also write a static preview there; inside ``out_dir``
    it is part of the folder, elsewhere it is written atomically right after the folder.
    On any error nothing new is left on disk and a previous folder stays as it was.
    Afterwards the trajectory names the files inside the folder.
    """
    from .motion.trajectory import Trajectory, load_trajectory
    from .robot import Robot, load_robot
    from .robot.modules import load_robot_spec

    traj = plan if isinstance(plan, Trajectory) else getattr(plan, "trajectory", None)
    if not isinstance(traj, Trajectory):
        raise TrussmpError("save_plan: the plan has no trajectory (no motion was found)")
    target = check_output_dir(out_dir)
    html_path = check_output_file(html, target, "preview file") if html is not None else None
    if truss is None:
        if traj.truss_path is None:
            raise TrussmpError("save_plan: pass the truss (the trajectory names no truss file)")
        truss = load_truss(traj.truss_path)
    if robot is None:
        if traj.robot_path is None:
            raise TrussmpError("save_plan: pass the robot (the trajectory names no robot module file)")
        robot = load_robot(traj.robot_path)
    if list(traj.joint_names) != list(robot.joint_names):
        raise TrussmpError(f"save_plan: trajectory joints do not match robot {robot.name!r}")
    module_name, urdf_name = _robot_names(robot)
    inside_html = html_path is not None and html_path.parent == target
    if html_path is not None and inside_html and html_path.name in {module_name, urdf_name}:
        raise OutputError(f"preview file {html}: {html_path.name!r} is a file of the plan itself")
    page = None
    if html_path is not None:  # render before anything touches the disk
        from .viz.scene import scene, scene_html

        vis = scene(truss, None, robot, traj, fps=fps, play=paused_at is None)
        page = scene_html(vis, paused_at, f"trussmp: {truss.name}")

    outside_tmp: str | None = None
    try:
        with AtomicDirectory(target) as tmp, _output_errors(target, tmp):
            staged, meshes = _copy_meshes(truss, tmp)
            save_truss(staged, tmp / TRUSS_FILE)
            module_path = None
            source = robot.spec.source  # a module name (see _robot_names) means a source file
            if module_name is not None and source is not None:
                module_path = tmp / module_name
                shutil.copyfile(source, module_path)
            urdf_path = tmp / urdf_name
            atomic_write_text(urdf_path, robot.urdf)
            out = dataclasses.replace(traj, truss_path=tmp / TRUSS_FILE, robot_path=module_path,
                                      robot_urdf_path=urdf_path)
            out.save(tmp / TRAJECTORY_JSON, tmp / TRAJECTORY_CSV)
            if inside_html:
                assert page is not None and html_path is not None
                atomic_write_text(tmp / html_path.name, page)
            # read the set back: the truss and robot must be exactly the ones planned
            if not same_truss(load_truss(tmp / TRUSS_FILE), truss):
                raise OutputError(f"{target / TRUSS_FILE}: the written truss does not load back to the planned one")
            if module_path is not None and Robot(load_robot_spec(module_path)).urdf != robot.urdf:
                raise OutputError(f"{target / module_path.name}: the copied module file is not the planned robot")
            back = load_trajectory(tmp / TRAJECTORY_JSON)
            if not (np.array_equal(back.t, traj.t) and np.array_equal(back.q, traj.q)):
                raise OutputError(f"{target / TRAJECTORY_JSON}: the written trajectory does not load back")
            if page is not None and not inside_html:
                assert html_path is not None
                outside_tmp = _stage_file(html_path, page)
        if outside_tmp is not None:
            assert html_path is not None
            try:
                os.replace(outside_tmp, html_path)
            except OSError as exc:
                raise OutputError(f"{html_path}: cannot write: {exc.strerror or exc}") from None
            outside_tmp = None
    finally:
        if outside_tmp is not None and os.path.exists(outside_tmp):
            os.unlink(outside_tmp)
    traj.truss_path = target / TRUSS_FILE
    traj.robot_path = target / module_name if module_name is not None else None
    traj.robot_urdf_path = target / urdf_name
    folder = PlanFolder(target, target / TRAJECTORY_JSON, target / TRAJECTORY_CSV, target / TRUSS_FILE,
                        traj.robot_path, target / urdf_name, [target / m for m in meshes], html_path)
    log.info("wrote plan folder %s (%d files)", target, len(folder.files()))
    return folder


@contextlib.contextmanager
def _output_errors(target: Path, staging: Path) -> Iterator[None]:
    """Errors while staging (a full disk, say) become one-line :class:`OutputError` naming the target."""
    try:
        yield
    except OutputError as exc:
        raise OutputError(str(exc).replace(str(staging), str(target))) from None
    except OSError as exc:
        raise OutputError(f"{target}: cannot write: {exc.strerror or exc}") from None


def _stage_file(path: Path, text: str) -> str:
    """Write ``text`` to a temporary file beside ``path``; returns its name (moved in later)."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise OutputError(f"{path}: cannot write: {exc.strerror or exc}") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(text.encode("utf-8"))
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
    except BaseException as exc:
        os.unlink(tmp)
        if isinstance(exc, OSError):
            raise OutputError(f"{path}: cannot write: {exc.strerror or exc}") from None
        raise
    return tmp
