"""Preview of an assembly output folder (``trussmp.assembly-plan/1``, or a mission plan whose robots
carried task lists): the robots on the common clock,
each member attached to its holding gripper during a payload interval, seated between its ball
heads from its install event on, and the new struts of ``truss_after.json`` from then on.

A held member's pose is the holding gripper cell's placement times the grasp's attachment
(:meth:`HeldMember.world_pose`); a seated member's is :meth:`Member.seated_pose` on the
install event's two nodes. Before its first payload interval a member is hidden; between
intervals (no holder, not yet installed) it stays where it was last held.
"""

from __future__ import annotations

import json
import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import meshcat.geometry as mg
import numpy as np

from ..motion import load_trajectory
from ..robot import load_robot
from ..truss import load_truss
from .folder import FORMAT
from .member import Grasp, MemberError, member_from_json
from .payload import HeldMember

log = logging.getLogger(__name__)

MEMBER_COLOR = 0xFFD400
NEW_STRUT_COLOR = 0x9A9AA6
#: the member tube's axis is its x; the cylinder mesh runs along its z
_Z_TO_X = np.array([[0.0, 0, 1, 0], [0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1]])


@dataclass(frozen=True)
class _Hold:
    robot: int
    t_start: float
    t_end: float
    held: HeldMember


def read_assembly_folder(path: str | os.PathLike) -> tuple[Path, dict[str, Any]]:
    """``(folder, mission.json content)`` of an assembly output folder (or its ``mission.json``)."""
    p = Path(path)
    mj = p / "mission.json" if p.is_dir() else p
    try:
        d = json.loads(mj.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise MemberError(f"{mj}: cannot read the assembly plan ({str(exc)[:60]})") from None
    from ..mission.result import PLAN_FORMAT

    # a mission plan whose robots carried task lists has the same members, events and payloads
    if not isinstance(d, dict) or not (d.get("format") == FORMAT or (d.get("format") == PLAN_FORMAT
                                                                     and "members" in d)):
        raise MemberError(f"{mj}: format: expected {FORMAT!r} or a mission plan with members")
    for key in ("truss", "robots", "members", "events"):
        if key not in d:
            raise MemberError(f"{mj}: {key}: missing")
    return mj.resolve().parent, d


def member_pose_at(t: float, holds: list[_Hold], robots: list[tuple[str, Any, Any]],
                   seated: np.ndarray | None, t_install: float | None) -> np.ndarray | None:
    """The member's world pose at ``t`` (None: not yet picked up); see the module docstring."""
    from ..mission.view import _state

    if seated is not None and t_install is not None and t >= t_install:
        return seated
    live = [h for h in holds if h.t_start - 1e-9 <= t <= h.t_end + 1e-9]
    past = [h for h in holds if h.t_end < t]
    h = max(live, key=lambda h: h.t_start) if live else (max(past, key=lambda h: h.t_end) if past else None)
    if h is None:
        return None
    _, tr, robot = robots[h.robot]
    q, st, b = _state(tr, min(t, h.t_end) if not live else t)
    return h.held.world_pose(robot, q, st, b)


def assembly_scene(folder: str | os.PathLike, vis: Any = None, *, fps: float = 10.0, play: bool = True) -> Any:
    """Draw the assembly plan in ``folder`` into ``vis`` (a new offline one if None)."""
    from ..mission.view import draw_mission
    from ..viz.scene import offline_visualizer, shape_mesh, tubes_mesh

    base, d = read_assembly_folder(folder)
    truss = load_truss(base / d["truss"])
    after = load_truss(base / d["truss_after"]) if d.get("truss_after") else None
    robots: list[tuple[str, Any, Any]] = []
    for rd in d["robots"]:
        tr = load_trajectory(base / rd["files"]["trajectory"])
        robots.append((rd["name"], tr, load_robot(tr.robot_path) if tr.robot_path else load_robot("default")))
    members = {m.name: m for m in (member_from_json(x, f"{base / 'mission.json'}: members") for x in d["members"])}
    holds: dict[str, list[_Hold]] = {n: [] for n in members}
    for k, (_, tr, _) in enumerate(robots):
        for pl in tr.meta.get("payloads", []) or []:
            m = members.get(pl.get("member"))
            if m is None:
                raise MemberError(f"{base / robots[k][0]}: payloads: member {str(pl.get('member'))[:40]!r} "
                                  "is not in mission.json")
            g = Grasp(**pl["grasp"])
            holds[m.name].append(_Hold(k, float(pl["t_start"]), float(pl["t_end"]), HeldMember(m, g)))
    installs = {e["member"]: e for e in d["events"] if e.get("event") == "install"}
    end = max([float(tr.t[-1]) for _, tr, _ in robots] + [float(e["t"]) for e in installs.values()])

    def extra(root: Any, anim: Any, times: np.ndarray) -> None:
        group = root["members"]
        for name, m in members.items():
            ev = installs.get(name)
            seated = t_in = None
            if ev is not None:
                seat = after or truss
                p0, p1 = (seat.xyz[seat.index(int(n), "install")] for n in ev["nodes"])
                seated, t_in = m.seated_pose(p0, p1), float(ev["t"])
            v, f = shape_mesh("cylinder", (m.radius, m.length - 2.0 * m.seat_radius))
            node = group[name]
            node.set_object(mg.TriangularMeshGeometry(v, f), mg.MeshLambertMaterial(color=MEMBER_COLOR))
            shown = None
            for fno, t in enumerate(times):
                P = member_pose_at(float(t), holds[name], robots, seated, t_in)
                with anim.at_frame(group, fno) as frame:
                    if P is not None:
                        frame[name].set_transform(P @ _Z_TO_X)
                    if (P is not None) != shown:
                        frame[name].set_property("visible", "boolean", P is not None)
                        shown = P is not None
                if fno == 0:
                    if P is not None:
                        node.set_transform(P @ _Z_TO_X)
                    node.set_property("visible", P is not None)
        if after is None:
            return
        old = {frozenset((int(a), int(b))) for a, b in truss.struts.tolist()}
        new = [(int(a), int(b)) for a, b in after.struts.tolist() if frozenset((int(a), int(b))) not in old]
        t_new = max((float(e["t"]) for e in installs.values()), default=0.0)
        for a, b in new:
            t_ab = next((float(e["t"]) for e in installs.values() if {int(x) for x in e["nodes"]} == {a, b}), t_new)
            p = after.xyz[after.indices([a, b])]
            v, f = tubes_mesh(p[:1], p[1:], after.strut_radius * 0.98, 8)
            name = f"{a}-{b}"
            root["new_struts"][name].set_object(mg.TriangularMeshGeometry(v, f),
                                                mg.MeshLambertMaterial(color=NEW_STRUT_COLOR))
            root["new_struts"][name].set_property("visible", t_ab <= 0.0)
            k = int(np.searchsorted(times, t_ab - 1e-9))
            with anim.at_frame(root["new_struts"], 0) as frame:
                frame[name].set_property("visible", "boolean", t_ab <= 0.0)
            if 0 < k < len(times):
                with anim.at_frame(root["new_struts"], k) as frame:
                    frame[name].set_property("visible", "boolean", True)

    if vis is None:
        vis = offline_visualizer()
    draw_mission(vis, truss, robots, [], fps=fps, play=play, end=end, extra=extra)
    log.debug("assembly scene: %d robots, %d members", len(robots), len(members))
    return vis


def save_assembly_html(path: str | os.PathLike, folder: str | os.PathLike, *, paused_at: float | None = None,
                       fps: float = 10.0) -> Path:
    """One self-contained HTML file animating the assembly plan in ``folder``."""
    from ..viz.scene import write_scene_html

    return write_scene_html(path, assembly_scene(folder, fps=fps, play=paused_at is None), paused_at,
                            "trussmp: assembly")


def show_assembly(folder: str | os.PathLike, *, fps: float = 10.0) -> Any:
    """Serve the assembly plan on a live meshcat server (127.0.0.1); returns the running LiveViewer."""
    from ..viz.scene import serve_scene

    return serve_scene(lambda vis: assembly_scene(folder, vis, fps=fps))


__all__ = ["MEMBER_COLOR", "assembly_scene", "member_pose_at", "read_assembly_folder", "save_assembly_html",
           "show_assembly"]
