"""The output folder of an executed task-list mission, and its independent check from the files alone.

Layout (a mission plan folder, ``trussmp.mission-plan/1``, plus the task fields)::

    DIR/mission.json          robots and files, members, events (grasp, handover, release, install; times),
                              the solved lives (grasps, stroke), each robot's base pose
    DIR/truss.json            the truss before the first install
    DIR/truss_after.json      the truss with every installed member as a strut
    DIR/<robot>/trajectory.json, .csv, <robot>.yaml, .urdf    (``payloads`` records in trajectory.json)
    DIR/<robot>/<robot>__<member>.urdf                         the robot holding that member

The check (:func:`check_task_folder`) reads only these files. Each robot: every sample and the
segments between (0.01 rad) with Pinocchio + coal against the truss as built at that time (the
URDF holding the member while a ``payloads`` record says so), a member still in its rack (its tube at
the rack pose of mission.json) an obstacle until the picker's gripper starts its straight approach
onto it (for the other robots, until the grasp). A member becomes a strut for the
installer when its gripper has backed off the member (``clear_s`` of its release) and for every other
robot at the install. Every pair of robots at every common sample time and between them (no joint
moving more than 0.01 rad), the held member links included; the one contact allowed is the
approaching taker's (or retreating giver's) gripper on the member the other robot holds, inside the
times the handover event gives, and the member with itself while both hold it. Each handover: the
member link's pose from the giver's and the taker's URDF within 1 mm / 1 deg; each install: the
member link's ends on the ball centres of truss_after within 1 mm, truss_after holding the strut.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..files import AtomicDirectory, atomic_write_text, dumps_strict
from ..motion.trajectory import load_trajectory
from ..truss import Truss, load_truss, save_truss
from .member import POSE_TOL_DEG, POSE_TOL_M, pose_difference, same_member_pose
from .payload import held_urdf
from .scenes import with_strut


def save_task_folder(plan: Any, out_dir: str | Path) -> Path:
    """Write the folder (all of it or nothing); returns mission.json's path."""
    from ..errors import OutputError
    from ..planfolder import save_plan

    run = plan.execution
    target = Path(out_dir).absolute()
    if target.exists() and (not target.is_dir() or (any(target.iterdir()) and not (target / "mission.json").is_file())):
        raise OutputError(f"output folder {out_dir}: exists and is not a mission folder (no mission.json)")
    with AtomicDirectory(target) as tmp:
        save_truss(run.truss, tmp / "truss.json")
        save_truss(run.truss_after, tmp / "truss_after.json")
        files: dict[str, dict[str, Any]] = {}
        for r in plan.robots:
            folder = save_plan(r.trajectory, tmp / r.name, run.truss, r.robot)
            held = []
            for urdf, h in sorted(run.held[r.name].items()):
                atomic_write_text(tmp / r.name / urdf, held_urdf(r.robot, h))
                held.append(f"{r.name}/{urdf}")
            files[r.name] = {k: f"{r.name}/{Path(v).name}" for k, v in
                             (("trajectory", folder.trajectory), ("csv", folder.csv), ("truss", folder.truss),
                              ("urdf", folder.robot_urdf), ("robot", folder.robot)) if v is not None}
            files[r.name]["holding_urdfs"] = held
        d = plan.to_dict(timings=False)
        d |= {"truss": "truss.json", "margin_m": float(plan.mission.margin), "moving_obstacles": []}
        for rd in d["robots"]:
            rd["files"] = files[rd["name"]]
        atomic_write_text(tmp / "mission.json", dumps_strict(d, indent=1) + "\n")
    for r in plan.robots:
        for attr in ("truss_path", "robot_path", "robot_urdf_path"):
            p = getattr(r.trajectory, attr)
            if p is not None:
                setattr(r.trajectory, attr, target / r.name / Path(p).name)
    return target / "mission.json"


@dataclass
class TaskCheck:
    robots: dict[str, str] = field(default_factory=dict)
    robot_errors: list[str] = field(default_factory=list)
    collisions: list[str] = field(default_factory=list)
    ball_heads: list[str] = field(default_factory=list)
    handovers: list[tuple[float, float]] = field(default_factory=list)
    seats: list[float] = field(default_factory=list)
    checked_times: int = 0

    @property
    def ok(self) -> bool:
        return not (self.robot_errors or self.collisions or self.ball_heads)

    def summary(self) -> str:
        if not self.ok:
            return "; ".join((self.robot_errors + self.collisions + self.ball_heads)[:5])
        ho = ", ".join(f"{1000 * d:.3f} mm / {a:.3f} deg" for d, a in self.handovers) or "none"
        se = ", ".join(f"{1000 * s:.3f} mm" for s in self.seats)
        return (f"verified from the files: {len(self.robots)} robots collision-free against the truss as built "
                f"(Pinocchio/coal, payload URDFs), no two robots meet at {self.checked_times} common times, "
                f"handovers agree within {ho}, members seated within {se}")


def _struts_in_time(doc: dict[str, Any], name: str) -> list[tuple[float, tuple[int, int]]]:
    """(time from which the strut is in this robot's scene, nodes) for every install."""
    out = []
    for e in doc["events"]:
        if e["event"] != "install":
            continue
        t = float(e["t"])
        if e["robot"] == name:
            rel = [x for x in doc["events"] if x["event"] == "release" and x["robot"] == name
                   and x["member"] == e["member"] and "clear_s" in x]
            t = float(rel[0]["clear_s"]) if rel else float("inf")
        out.append((t, (int(e["nodes"][0]), int(e["nodes"][1]))))
    return sorted(out)


def _racked_until(doc: dict[str, Any], name: str) -> dict[str, float]:
    """Member -> the time until which it lies in its rack for this robot (the picker: until its gripper
    starts the straight approach onto it; everyone else: until the grasp)."""
    out = {}
    for e in doc["events"]:
        if e["event"] == "grasp":
            out[e["member"]] = float(e["approach_s"][0]) if e["robot"] == name else float(e["t"])
    return out


def _rack_obstacle(m: dict[str, Any], pose: Any) -> Any:
    from ..obstacles import Cylinder

    P = np.asarray(pose, float)
    h = float(m["length"]) / 2 - float(m["seat_radius"]) - float(m["connector_length"])
    return Cylinder(f"rack:{m['name']}", P[:3, 3] - h * P[:3, 0], P[:3, 3] + h * P[:3, 0], float(m["radius"]))


def _no_contact_before_walking(d: dict[str, Any], stances: list, t: np.ndarray) -> list:
    """Before a robot's first swing its free gripper may touch nothing (``file_stances`` lets it touch the
    nodes of the first swing from the start: right for a plan that starts walking, too loose for a robot
    that works with its arm first and walks later)."""
    from ..verify.files import FileStance

    starts = [float(sw["t_start"]) for sw in d.get("swings", [])]
    if not starts:
        return stances
    t0 = min(starts)
    out, cache = [], {}
    for s, tt in zip(stances, t, strict=True):
        if tt < t0 - 1e-12 and s.allowed:
            key = id(s)
            if key not in cache:
                cache[key] = FileStance(s.gripper, s.node, s.base_pose, {})
            s = cache[key]
        out.append(s)
    return out


def _check_robot(base: Path, rd: dict[str, Any], doc: dict[str, Any], before: Truss, margin: float) -> list[str]:
    from ..verify.files import file_stances, payload_runs, verify_configurations
    from ..verify.verifier import Verifier

    tj = base / rd["files"]["trajectory"]
    d = json.loads(tj.read_text(encoding="utf-8"))
    names = d["joint_names"]
    Q = np.array([s["q"] for s in d["samples"]], float).reshape(-1, len(names))
    t = np.array([float(s["t"]) for s in d["samples"]])
    stances = _no_contact_before_walking(d, file_stances(d, str(tj)), t)
    runs = payload_runs(d, tj.parent, len(Q), str(tj))
    struts = _struts_in_time(doc, rd["name"])
    racks = _racked_until(doc, rd["name"])
    level = [(sum(1 for ts, _ in struts if tt >= ts - 1e-9), frozenset(m for m, t1 in racks.items() if tt < t1 - 1e-9))
             for tt in t]
    urdf_of = np.empty(len(Q), dtype=object)
    for i0, i1, u in runs:
        urdf_of[i0:i1] = [u] * (i1 - i0)
    default = tj.parent / d["robot_urdf"]
    built = [before]
    for _, (a, b) in struts:
        built.append(with_strut(built[-1], a, b))
    members = {m["name"]: m for m in doc["members"]}

    def truss_at(key: tuple[int, frozenset]) -> Truss:
        tr = built[key[0]]
        if not key[1]:
            return tr
        return tr.with_obstacles(tuple(_rack_obstacle(members[m], doc["lives"][m]["rack_pose"])
                                       for m in sorted(key[1])))
    out: list[str] = []
    i0 = 0
    while i0 < len(Q):
        i1 = i0 + 1
        while i1 < len(Q) and level[i1] == level[i0] and urdf_of[i1] == urdf_of[i0]:
            i1 += 1
        j1 = min(i1 + 1, len(Q))
        tr = truss_at(level[i0])
        v = Verifier(tr, urdf_of[i0] or default, margin, joint_names=names)
        found = verify_configurations(tr, None, Q[i0:j1], stances[i0:j1], resolution=0.01, verifier=v)
        out += [str(dataclasses.replace(f, index=f.index + i0)) for f in found if f.index + i0 < i1 or j1 == i1]
        i0 = i1
    return out


def _ball_heads(out: TaskCheck, names: list[str], ts: np.ndarray, trajs: dict[str, Any], placed: dict[str, Any],
                q_at: Any, truss: Truss, tol: float = 1e-3) -> None:
    """No ball head gripped by two robots at one sample time: the holding gripper's node, and the free
    gripper's docking frame within ``tol`` of a ball centre (forward kinematics of the URDF)."""
    for tt in ts:
        grips: dict[str, set[int]] = {}
        for n in names:
            q, B, g = q_at(n, float(tt))
            k = int(np.clip(np.searchsorted(trajs[n].t, tt, side="right") - 1, 0, len(trajs[n].t) - 1))
            s = {int(trajs[n].stance_node[k])}
            p = placed[n].link_pose(q, B, "dock_b" if g == "A" else "dock_a", g)[:3, 3]
            d = np.linalg.norm(truss.xyz - p, axis=1)
            if float(d.min()) <= tol:
                s.add(int(truss.node_ids[int(np.argmin(d))]))
            grips[n] = s
        for i, a in enumerate(names):
            for b in names[i + 1:]:
                both = grips[a] & grips[b]
                if both:
                    out.ball_heads.append(f"{a} and {b} both grip ball head {min(both)} at t = {tt:.3f} s")
                    return


def check_task_folder(path: str | Path) -> TaskCheck:
    """Check a task-list mission folder from its files alone (see the module docstring)."""
    import coal

    from .folder import _Placed

    base = Path(path)
    if not base.is_dir():
        base = base.parent
    doc = json.loads((base / "mission.json").read_text(encoding="utf-8"))
    before = load_truss(base / doc["truss"])
    after = load_truss(base / doc["truss_after"])
    margin = float(doc.get("margin_m", 0.0))
    out = TaskCheck()
    trajs, empty, held = {}, {}, {}
    for rd in doc["robots"]:
        n = rd["name"]
        fails = _check_robot(base, rd, doc, before, margin)
        out.robots[n] = "collision-free" if not fails else fails[0]
        out.robot_errors += [f"{n}: {f}" for f in fails[:1]]
        tj = base / rd["files"]["trajectory"]
        tr = load_trajectory(tj)
        trajs[n] = tr
        empty[n] = _Placed(tj.parent, tr, tr.robot_urdf_path)  # type: ignore[arg-type]
        held[n] = [(float(p["t_start"]), float(p["t_end"]), p["member"],
                    _Placed(tj.parent, tr, tj.parent / p["robot_urdf"])) for p in tr.meta.get("payloads", [])]
    names = list(trajs)
    ts = np.unique(np.concatenate([trajs[n].t for n in names]))

    def q_at(n: str, tt: float) -> tuple[np.ndarray, np.ndarray, str]:
        """Joints (linear between samples of one stance), base pose and stance at time ``tt``."""
        tr = trajs[n]
        k = int(np.clip(np.searchsorted(tr.t, tt, side="right") - 1, 0, len(tr.t) - 1))
        if k + 1 < len(tr.t) and tr.t[k + 1] > tr.t[k] and tr.stance[k + 1] == tr.stance[k]:
            f = (tt - tr.t[k]) / (tr.t[k + 1] - tr.t[k])
            return tr.q[k] + min(1.0, max(0.0, f)) * (tr.q[k + 1] - tr.q[k]), tr.base_pose[k], tr.stance[k]
        return tr.q[k], tr.base_pose[k], tr.stance[k]

    def model(n: str, tt: float) -> tuple[Any, str | None]:
        for t0, t1, m, pl in held[n]:
            if t0 - 1e-9 <= tt <= t1 + 1e-9:
                return pl, m
        return empty[n], None

    def holding(n: str, member: str, tt: float) -> Any:
        """Robot n's payload URDF while it holds ``member`` at ``tt`` (None if it does not)."""
        return next((pl for t0, t1, m, pl in held[n] if m == member and t0 - 1e-9 <= tt <= t1 + 1e-9), None)

    times = [ts[0]]
    for a, b in zip(ts[:-1], ts[1:], strict=True):
        step = max(float(np.abs(q_at(n, b)[0] - q_at(n, a)[0]).max()) for n in names)
        k = max(1, int(np.ceil(step / 0.01)))
        times += [a + (b - a) * j / k for j in range(1, k + 1)]
    out.checked_times = len(times)
    allow = []  # (t0, t1, robot whose gripper link, link, robot whose member)
    for e in doc["events"]:
        if e["event"] == "handover":
            allow.append((*e["taker_approach_s"], e["taker"], e["taker_gripper_link"], e["giver"]))
            allow.append((*e["giver_away_s"], e["giver"], e["giver_gripper_link"], e["taker"]))
    req = coal.CollisionRequest()
    for tt in times:
        placed = {}
        for n in names:
            pl, m = model(n, tt)
            q, B, g = q_at(n, tt)
            objs = pl.objects(q, B, g)
            placed[n] = (pl, m, objs)
        for x in range(len(names)):
            for y in range(x + 1, len(names)):
                a, b = names[x], names[y]
                pa, ma, oa = placed[a]
                pb, mb, ob = placed[b]
                hit = None
                for i, oi in enumerate(oa):
                    for j, oj in enumerate(ob):
                        la, lb = pa.u.link[i], pb.u.link[j]
                        if ma is not None and ma == mb and la == lb == f"member_{ma}":
                            continue
                        if any(t0 - 1e-9 <= tt <= t1 + 1e-9 and ((g == a and la == gl and lb == f"member_{mb}"
                                                                  and w == b) or (g == b and lb == gl and la ==
                                                                                  f"member_{ma}" and w == a))
                               for t0, t1, g, gl, w in allow):
                            continue
                        if coal.collide(oi, oj, req, coal.CollisionResult()):
                            hit = f"t = {tt:.3f} s: {a} {la} <-> {b} {lb}"
                            break
                    if hit:
                        break
                if hit and len(out.collisions) < 5:
                    out.collisions.append(hit)
    _ball_heads(out, names, ts, trajs, empty, q_at, before)
    members = {m["name"]: m for m in doc["members"]}
    for e in doc["events"]:
        tt = float(e["t"])
        if e["event"] == "handover":
            link = f"member_{e['member']}"
            P = []
            for n in (e["giver"], e["taker"]):
                pl = holding(n, e["member"], tt)
                if pl is None:
                    out.robot_errors.append(f"handover at {tt:.3f} s: {n} holds no {e['member']} then")
                    break
                q, B, g = q_at(n, tt)
                P.append(pl.link_pose(q, B, link, g))
            if len(P) == 2:
                d, ang = pose_difference(P[0], P[1])
                out.handovers.append((d, ang))
                if d > POSE_TOL_M or ang > POSE_TOL_DEG:
                    out.robot_errors.append(f"handover at {tt:.3f} s: member poses {1000 * d:.2f} mm, "
                                            f"{ang:.2f} deg apart")
        elif e["event"] == "install":
            n = e["robot"]
            pl = holding(n, e["member"], tt)
            if pl is None:
                out.robot_errors.append(f"install at {tt:.3f} s: {n} holds no {e['member']} then")
                continue
            q, B, g = q_at(n, tt)
            M = pl.link_pose(q, B, f"member_{e['member']}", g)
            h = float(members[e["member"]]["length"]) / 2
            ends = [M[:3, 3] - h * M[:3, 0], M[:3, 3] + h * M[:3, 0]]
            nodes = [after.xyz[after.index(int(x), "install")] for x in e["nodes"]]
            err = float(max(np.linalg.norm(p - c) for p, c in zip(ends, nodes, strict=True)))
            out.seats.append(err)
            if err > POSE_TOL_M:
                out.robot_errors.append(f"install at {tt:.3f} s: member ends {1000 * err:.2f} mm off their ball heads")
        elif e["event"] == "grasp" and "depot" in e:
            # the pick: the member as the picker's holding URDF places it agrees with its rack pose
            n = e["robot"]
            pl = holding(n, e["member"], tt)
            rack = doc.get("lives", {}).get(e["member"], {}).get("rack_pose")
            if pl is None or rack is None:
                out.robot_errors.append(f"pick at {tt:.3f} s: {n} holds no {e['member']} then, or no rack pose")
                continue
            q, B, g = q_at(n, tt)
            M = pl.link_pose(q, B, f"member_{e['member']}", g)
            if not same_member_pose(M, np.asarray(rack, float)):  # a tube's turn about its axis, ends swapped: same
                d = float(np.linalg.norm(M[:3, 3] - np.asarray(rack, float)[:3, 3]))
                out.robot_errors.append(f"pick at {tt:.3f} s: the member held is not the racked one "
                                        f"(centres {1000 * d:.2f} mm apart, or axes turned)")
    # truss_after is the truss before plus the installed struts, no more and no fewer
    installed = {frozenset(int(x) for x in e["nodes"]) for e in doc["events"] if e["event"] == "install"}
    have = {frozenset((int(u), int(w))) for u, w in after.struts.tolist()}
    want = {frozenset((int(u), int(w))) for u, w in before.struts.tolist()} | installed
    for extra in sorted(tuple(sorted(x)) for x in have - want)[:1]:
        out.robot_errors.append(f"truss_after has strut {extra[0]}-{extra[1]}, which no install event put in")
    for miss in sorted(tuple(sorted(x)) for x in want - have)[:1]:
        out.robot_errors.append(f"truss_after has no strut {miss[0]}-{miss[1]}")
    return out


__all__ = ["TaskCheck", "check_task_folder", "save_task_folder"]
