"""Where each step of one member's life happens: the pick, the handovers and the install, solved backwards.

A member is picked at a depot by one robot, handed over zero or more times and installed by the
last robot that takes it. Each robot's free gripper holds it with a grasp that stays fixed until it
lets go, and a robot's base orientation on its ball head stays fixed once chosen, so the search goes
backwards from the seat (docs/assembly.md, "Task lists"):

1. **install**: the installer's grasp (``s`` candidates along the tube; the roll and spin come out
   of the solve) and, while still free, its base orientation are solved so that the member lies
   seated between the two ball heads (a few IK solutions per grasp first, more once those are used
   up: :data:`SEAT_PASSES`). The insertion stroke: straight, 0.2 m along a sideways
   direction (``insertion.lateral_candidates``) whose swept slab clears what is in place (the FCL
   test of ``insertion.member_sweep``), tracked by the pose solve at 1 cm steps; a chain
   that cannot translate the member (fewer joints than the five a tube's pose needs) instead seats
   it by turning one joint whose axis runs through one of the two ball centres (the seat solve
   with that pivot as extra equations), from 0.2 m (chord of the far end) back.
2. **handover**, latest first: the taker's grasp and base are known, so its member pose is a
   function of its joints: joint vectors are sampled (uniform in the limits, from the seeded
   generator; ``handover_samples`` in all, the work budget) and the giver's grasp (``s`` at least two
   jaw widths from the taker's) and base solved to hold the member there.
3. **pick**: the picker's grasp is known: the pose solve puts it on the member in the rack.

Every configuration found is checked in the scene it will be used in (the structure, the member
held, the other robot of a handover, the members still in their rack slots -- those picked after
this one; the straight approaches and retreats, 0.1 m, too); the first life that passes all is taken.
An unsolvable life is a reason (no exception).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..collision import Stance
from ..truss import Truss
from .insertion import STROKE_M, InstalledScene, lateral_candidates, member_sweep
from .member import Grasp, Member, same_member_pose
from .payload import HeldMember, HoldingRobot
from .reach import backed_off, held_at, on_axis, solve_pose
from .scenes import Pose, member_obstacle, scene_for, shape_obstacles, with_strut

#: how far (m) a gripper backs off along its approach before and after closing on a member
APPROACH_M = 0.1
#: straight strokes are tracked at this spacing (m)
STROKE_STEP_M = 0.01
#: the install search's passes over the grasp offsets: (IK starts, solutions kept) per offset; the wider
#: second pass runs only when the seat poses of the first are used up (a fixed base leaves few of them
#: free: in the corner builds 5 of 36 seat poses of 23-24 from node 2 were, none of the first pass's)
SEAT_PASSES = ((6, 2), (24, 8))


@dataclass
class Actor:
    """A robot of the task run: where it stands and (once chosen) its base orientation."""

    name: str
    robot: Any
    stance: str
    node: int
    base: np.ndarray | None = None
    q_stow: np.ndarray | None = None

    @property
    def free(self) -> str:
        return "B" if self.stance == "A" else "A"


@dataclass
class Handover:
    giver: str
    taker: str
    member_pose: np.ndarray
    q_giver: np.ndarray
    q_giver_away: np.ndarray
    q_taker: np.ndarray
    q_taker_pre: np.ndarray
    grasp_giver: Grasp
    grasp_taker: Grasp


@dataclass
class Life:
    """The solved life of one member: grasps, joint vectors, the stroke; bases chosen on the way."""

    member: Member
    picker: str
    depot_pose: np.ndarray
    q_pick: np.ndarray
    q_pick_pre: np.ndarray
    grasp_pick: Grasp
    handovers: list[Handover]
    installer: str
    ends: tuple[int, int]
    seat_pose: np.ndarray
    stroke: np.ndarray  # (k, nq) joint path from the pre-insertion pose to the seat
    stroke_kind: str
    q_away: np.ndarray  # installer's gripper backed off the seated member
    samples: int = 0
    depot: int = 0


class SiteSearch:
    """Backward search of one member's life (see the module docstring)."""

    def __init__(self, truss: Truss, robots: dict[str, Actor], node_xyz: dict[str, np.ndarray], margin: float,
                 rng: np.random.Generator, handover_samples: int = 60,
                 racked: list[tuple[str, Any]] | None = None) -> None:
        self.truss, self.robots, self.xyz, self.margin, self.rng = truss, robots, node_xyz, margin, rng
        #: (member name, rack obstacle) of every racked member, in the order they are picked: a pick is
        #: checked against those picked after it (still in their rack slots then)
        self.racked = list(racked or ())
        self.budget = handover_samples
        self.samples = 0
        #: why seat poses of the installs searched so far were dropped (stage -> count; :meth:`seat_report`)
        self.seat_stats: dict[str, int] = {}
        #: what the seated poses that collide meet first (a strut, a ball head, an obstacle, itself) -> count
        self.seat_hits: dict[str, int] = {}

    # ---- checks ----------------------------------------------------------------------------
    def _checker(self, robot_like: Any, r: Actor, base: np.ndarray, obstacles: list, truss: Truss | None = None):
        sc = scene_for(truss or self.truss, robot_like, obstacles, self.margin)
        return sc.checker(Stance(r.stance, r.node, base))

    def _valid(self, robot_like: Any, r: Actor, base: np.ndarray, q: np.ndarray, obstacles: list,
               truss: Truss | None = None, q2: np.ndarray | None = None) -> bool:
        ch = self._checker(robot_like, r, base, obstacles, truss)
        if q2 is not None:
            return bool(ch.is_valid(q) and ch.is_valid(q2) and ch.is_motion_valid(q, q2, 0.01))
        return bool(ch.is_valid(q))

    def _installed(self) -> InstalledScene:
        """Struts, ball heads and obstacles in place, for the FCL test of a straight stroke's sweep."""
        t = self.truss
        sc = InstalledScene({int(n): t.xyz[i] for i, n in enumerate(t.node_ids.tolist())}, t.node_radius,
                            t.strut_radius, tuple(t.obstacles))
        for n in t.node_ids.tolist():
            sc.add_node(int(n))
        for u, v in t.struts.tolist():
            sc.add_strut(int(u), int(v))
        return sc

    def _stow(self, r: Actor, base: np.ndarray, others: list | None = None) -> np.ndarray | None:
        """The first stowed pose clear of the truss, every racked member and ``others`` (obstacles)."""
        from ..motion.stow import stow_candidates

        racks = [o for _n, o in self.racked] + list(others or [])
        for q in stow_candidates(r.robot):
            if self._valid(r.robot, r, base, q, racks):
                return q
        return None

    def _later(self, m: Member) -> list:
        """The racked members still in their slots while ``m`` is carried: those picked after it."""
        names = [n for n, _o in self.racked]
        return [o for _n, o in self.racked[names.index(m.name) + 1:]] if m.name in names else []

    def _grasp_offsets(self, m: Member, robot: Any, gripper: str) -> list[float]:
        cell = robot.spec.modules[0] if gripper == "A" else robot.spec.modules[-1]
        lim = m.body_half_length() - cell.radius
        out = [0.0]
        for d in (0.15, 0.25, 0.35):
            if d <= lim:
                out += [d, -d]
        return out

    # ---- 1. install ------------------------------------------------------------------------
    def installs(self, m: Member, name: str, ends: tuple[int, int]):
        """Candidate (base, seat q, grasp, stroke path, kind, q_away) for the installer, best first."""
        r = self.robots[name]
        a, b = (self.truss.xyz[self.truss.index(n)] for n in ends)
        S = m.seated_pose(a, b)
        u, c = S[:3, 0], S[:3, 3]
        stand = self.xyz[name]
        seen: list[tuple[float, np.ndarray]] = []  # (grasp offset, seat q) of the seat poses tried
        for starts, most in SEAT_PASSES:
            for off in self._grasp_offsets(m, r.robot, r.free):
                f = on_axis(r.robot, r.stance, c + off * u, u)
                for sol in solve_pose(r.robot, r.stance, stand, r.base, f, self.rng, starts=starts,
                                      max_solutions=most):
                    if any(o == off and np.abs(q - sol.q).max() < 0.05 for o, q in seen):
                        continue  # found by the pass before
                    seen.append((off, sol.q))
                    yield from self._strokes(m, r, sol.base, sol.q, S, ends, "straight")
        # chains that cannot translate the member: pivot on one seat, one joint turning
        for j in range(r.robot.nq):
            for pe in (a, b):
                f = on_axis(r.robot, r.stance, c, u)

                def g(B, q, j=j, pe=pe, f=f):
                    return np.concatenate([f(B, q), _point_rate(r.robot, r.stance, B, q, j, pe)])

                for sol in solve_pose(r.robot, r.stance, stand, r.base, g, self.rng, starts=16, max_solutions=4,
                                      tol=2e-4):
                    yield from self._strokes(m, r, sol.base, sol.q, S, ends, "pivot", j, pe)

    def _drop(self, why: str) -> None:
        self.seat_stats[why] = self.seat_stats.get(why, 0) + 1

    def seat_report(self) -> str:
        """What the install search met, e.g. "12 seat poses solved: 7 collide, 3 strokes blocked, ..."."""
        st = self.seat_stats
        if not st.get("solved"):
            return "no seat pose within the chain's reach and joint limits"
        parts = [f"{v} {k}" for k, v in sorted(st.items()) if k != "solved"]
        if self.seat_hits:
            top = sorted(self.seat_hits.items(), key=lambda kv: (-kv[1], kv[0]))[:3]
            parts = [p + (" (" + ", ".join(f"{k[:40]} {v}" for k, v in top) + ")" if p.endswith("collide seated")
                          else "") for p in parts]
        return f"{st.get('solved', 0)} seat poses solved" + (": " + ", ".join(parts) if parts else "")

    def _strokes(self, m: Member, r: Actor, base: np.ndarray, q_seat: np.ndarray, S: np.ndarray,
                 ends: tuple[int, int], kind: str, joint: int = -1, pivot: np.ndarray | None = None):
        D = r.robot.dock_pose(q_seat, r.stance, base)
        self._drop("solved")
        try:
            g = Grasp.from_poses(m, r.free, D, S)
            held = HoldingRobot(r.robot, HeldMember(m, g))
        except Exception:
            self._drop("grasps off the tube")
            return
        later = self._later(m)
        seated = self._checker(held, r, base, later)
        if not seated.is_valid(q_seat):
            self._drop("collide seated")
            hit = seated.report(q_seat)
            what = "itself" if hit and hit[0].kind == "self" else (hit[0].other if hit else "?")
            self.seat_hits[what] = self.seat_hits.get(what, 0) + 1
            return
        paths: list[np.ndarray] = []
        if kind == "straight":
            axis_in_dock = np.linalg.solve(D[:3, :3], S[:3, 0])
            a, b = (self.truss.xyz[self.truss.index(n)] for n in ends)
            placed = self._installed()
            for w in lateral_candidates(a, b, self.xyz[r.name]):
                # the stroke's swept slab against what is in place (insertion.py), before tracking it
                sweep = member_sweep(a, b, m.radius, self.truss.node_radius, False, self.xyz[r.name],
                                     connector=m.connector_length, direction=w)
                if placed.first_hit(sweep, ends, False) is not None:
                    self._drop("stroke directions blocked by what is in place")
                    continue
                track = [q_seat]
                n = math.ceil(STROKE_M / STROKE_STEP_M)
                for k in range(1, n + 1):
                    p = D[:3, 3] - (k * STROKE_M / n) * w
                    sols = solve_pose(r.robot, r.stance, base[:3, 3], base, held_at(r.robot, r.stance, p, S[:3, 0],
                                      axis_in_dock), self.rng, starts=1, q0=track[-1], max_solutions=1)
                    if not sols or np.abs(sols[0].q - track[-1]).max() > 0.2:
                        self._drop("strokes the chain cannot follow")
                        break
                    track.append(sols[0].q)
                else:
                    paths.append(np.array(track[::-1]))
        else:
            delta = 2.0 * math.asin(min(1.0, 0.5 * STROKE_M / m.length))  # the far end's chord: the stroke
            for sg in (1.0, -1.0):
                q_pre = q_seat.copy()
                q_pre[joint] += sg * delta
                if r.robot.within_limits(q_pre):
                    n = 10
                    paths.append(np.array([q_pre + (q_seat - q_pre) * k / n for k in range(n + 1)]))
        after = with_strut(self.truss, *ends)
        for path in paths:
            if not all(self._valid(held, r, base, path[k], later, q2=path[k + 1]) for k in range(len(path) - 1)):
                self._drop("strokes collide")
                continue
            q_away = backed_off(r.robot, r.stance, base, q_seat, APPROACH_M, S[:3, 0])
            if q_away is None or not self._valid(r.robot, r, base, q_seat, later, q2=q_away) \
                    or not self._valid(r.robot, r, base, q_away, later, truss=after):
                self._drop("grippers that cannot back off the seated member")
                continue
            yield base, q_seat, g, path, kind, q_away

    # ---- 2. handover -----------------------------------------------------------------------
    def handovers(self, m: Member, giver: str, taker: str, t_base: np.ndarray, g_taker: Grasp):
        rg, rt = self.robots[giver], self.robots[taker]
        held_t = HoldingRobot(rt.robot, HeldMember(m, g_taker))
        later = self._later(m)
        while self.samples < self.budget:
            self.samples += 1
            q_t = rt.robot.random_q(self.rng)
            if not self._valid(held_t, rt, t_base, q_t, later):
                continue
            M = held_t.member_pose(q_t, rt.stance, t_base)
            u = M[:3, 0]
            for off in self._grasp_offsets(m, rg.robot, rg.free):
                s_g = m.length / 2 + off
                if abs(s_g - g_taker.s) < 2.5 * _jaw(rg.robot, rg.free) + 2.5 * _jaw(rt.robot, rt.free):
                    continue
                f = on_axis(rg.robot, rg.stance, M[:3, 3] + off * u, u)
                for sol in solve_pose(rg.robot, rg.stance, self.xyz[giver], rg.base, f, self.rng, starts=3,
                                      max_solutions=2):
                    D = rg.robot.dock_pose(sol.q, rg.stance, sol.base)
                    try:
                        g_g = Grasp.from_poses(m, rg.free, D, M)
                        held_g = HoldingRobot(rg.robot, HeldMember(m, g_g))
                    except Exception:
                        continue
                    pg = Pose(giver, held_g, rg.stance, rg.node, sol.base, sol.q, m.name)
                    pt = Pose(taker, held_t, rt.stance, rt.node, t_base, q_t, m.name)
                    cell_t = rt.robot.cell_names[0 if rt.free == "A" else -1]
                    if not (self._valid(rt.robot, rt, t_base, q_t, shape_obstacles(pg, skip_member=True) + later)
                            and self._valid(held_g, rg, sol.base, sol.q,
                                            shape_obstacles(pt, True, (cell_t,)) + later)):
                        continue
                    q_tp = backed_off(rt.robot, rt.stance, t_base, q_t, APPROACH_M, u)
                    q_ga = backed_off(rg.robot, rg.stance, sol.base, sol.q, APPROACH_M, u)
                    if q_tp is None or q_ga is None:
                        continue
                    if not (self._valid(rt.robot, rt, t_base, q_tp, shape_obstacles(pg) + later)
                            and self._valid(rg.robot, rg, sol.base, q_ga, shape_obstacles(pt) + later)):
                        continue
                    yield Handover(giver, taker, M, sol.q, q_ga, q_t, q_tp, g_g, g_taker), sol.base

    # ---- 3. pick ---------------------------------------------------------------------------
    def picks(self, m: Member, name: str, depot_pose: np.ndarray, base: np.ndarray | None, grasp: Grasp | None):
        r = self.robots[name]
        P = depot_pose
        u = P[:3, 0]
        dep = member_obstacle(m, P, "depot member")
        later = self._later(m)
        if grasp is None:  # the picker installs the member itself: any grasp
            cands = [(off, on_axis(r.robot, r.stance, P[:3, 3] + off * u, u))
                     for off in self._grasp_offsets(m, r.robot, r.free)]
        else:  # the grasp carried on: the racked member taken either way round (its ends are alike)
            a_dock = grasp.member_in_dock(m)[:3, 0]
            cands = [(sg * (grasp.s - m.length / 2), held_at(r.robot, r.stance,
                                                              P[:3, 3] + sg * (grasp.s - m.length / 2) * u,
                                                              sg * u, a_dock)) for sg in (1.0, -1.0)]
        for _off, f in cands:
            for sol in solve_pose(r.robot, r.stance, self.xyz[name], base, f, self.rng, starts=8, max_solutions=3):
                if not self._valid(r.robot, r, sol.base, sol.q, later):
                    continue
                q_pre = backed_off(r.robot, r.stance, sol.base, sol.q, APPROACH_M, u)
                if q_pre is None or not self._valid(r.robot, r, sol.base, q_pre, [dep, *later]) \
                        or (later and not self._valid(r.robot, r, sol.base, q_pre, later, q2=sol.q)):
                    continue
                D = r.robot.dock_pose(sol.q, r.stance, sol.base)
                g = Grasp.from_poses(m, r.free, D, P) if grasp is None else grasp
                held = D @ g.member_in_dock(m)
                if not same_member_pose(held, P):
                    # the solve aligns the axis up to its sign: this grasp would hold the member turned
                    # half round its grasp point, not the racked one
                    continue
                yield sol.base, sol.q, q_pre, g, held


def _jaw(robot: Any, gripper: str) -> float:
    return float((robot.spec.modules[0] if gripper == "A" else robot.spec.modules[-1]).radius)


def _point_rate(robot: Any, stance: str, B: np.ndarray, q: np.ndarray, j: int, p: np.ndarray) -> np.ndarray:
    """Velocity of world point ``p`` (rigid with the free gripper) per unit rate of joint ``j``: zero when
    the joint's axis runs through ``p``."""
    D, J = robot.dock_pose_and_jacobian(q, stance, B)
    v, w = J[:3, j], J[3:, j]
    return v + np.cross(w, p - D[:3, 3])


__all__ = ["APPROACH_M", "Actor", "Handover", "Life", "SiteSearch"]
