"""The seed's Sec. 5 on the paper truss: a transfer robot hands a member over, the assembly robot installs it.

Site (the paper's figures name none): strut position **20-13**, the top-layer lateral
member from node 20 (991.44, 3483.24, 499.61) mm to node 13 (1982.88, 3483.24, 499.61) mm;
the assembly robot (``models/assembly_robot.yaml``) holds bottom corner node **12** with
gripper A, the transfer robot (``models/transfer_robot.yaml``) holds bottom node **8**.

Drives (seed Table 5, ADAMS STEP, increments on the joint's start value):

* motion1, transfer robot's 360 deg cell (knee ``j3``): STEP(0, 0, 3, -90 deg): its open
  gripper turns away from the member just handed over;
* motion2, the assembly robot's second rotating cell (``j2``, yaw): STEP(3, 0, 6, +90 deg):
  the member turns about the assembly frame's z (the approach at node 12);
* motion3, the assembly robot's 180 deg cell (``j1``, pitch): STEP(6, 0, 12, -180 deg):
  from +90 to -90 deg, the member swings about the assembly frame's y and seats.

Geometry, derived so the last pose seats the member exactly (docs/assembly.md): with
``j1 = -90, j2 = +90 deg`` the member lies on the line 20-13 with its end 1 on the j1
axis, so end 1 reaches node 13 at 6 s and pivots on it while end 0 swings onto node 20;
the base frame's spin about its approach is solved for (1-D) so gripper A docks on node
12's centre. The transfer robot's grip (node 8, approach in the plane of its target, grasp
0.3 m from the member's centre) comes from a grid search over nodes, grasp points and
approaches (:data:`TRANSFER_SITE`), solved by the grip IK.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from ..robot import Robot, load_robot
from ..robot.ik import solve_grip_ik
from ..truss import Truss, load_truss, models_dir
from .drives import Drive, RobotJoints, drive_joints, drive_times
from .member import Grasp, Member, MemberError, check_handover
from .payload import HeldMember, HoldingRobot

STRUT = (20, 13)
ASSEMBLY_NODE = 12
#: transfer robot placement found by the grid search: node, grasp offset from the member centre
#: along its axis (m), angle of the grasp approach about the member axis (deg), in-plane angle of
#: the base approach (deg)
TRANSFER_SITE = {"node": 8, "offset": -0.3, "grasp_angle_deg": 150.0, "base_angle_deg": 300.0}
#: Table 5 as (robot, joint, t0, t1, angle in deg)
TABLE5 = (("transfer", "j3", 0.0, 3.0, -90.0), ("assembly", "j2", 3.0, 6.0, 90.0),
          ("assembly", "j1", 6.0, 12.0, -180.0))
ASSEMBLY_Q0_DEG = (90.0, 0.0)


def truss_without(truss: Truss, a: int, b: int) -> Truss:
    """``truss`` without the strut between nodes ``a`` and ``b``."""
    keep = [k for k, (u, w) in enumerate(truss.struts.tolist()) if {u, w} != {a, b}]
    if len(keep) == len(truss.struts):
        raise MemberError(f"truss {truss.name}: no strut between nodes {a} and {b}")
    out = dataclasses.replace(truss, struts=truss.struts[keep])
    out.__post_init__()
    return out


@dataclass
class Sec5Scene:
    truss_after: Truss
    truss_before: Truss
    member: Member
    robots: dict[str, Robot]
    bases: dict[str, np.ndarray]
    nodes: dict[str, int]
    q0: dict[str, np.ndarray]
    grasps: dict[str, Grasp]
    drives: list[Drive]
    handover: tuple[float, float]  # (m, deg) difference of the member pose from both grasps at t = 0
    base_error: float  # m: residual of the assembly base on node 12's centre (absorbed by the seat)
    strut: tuple[int, int] = STRUT  # the strut position installed: (end 0's node, end 1's node)

    def joints(self) -> dict[str, RobotJoints]:
        return {n: RobotJoints(r.joint_names, self.q0[n], r.lower, r.upper) for n, r in self.robots.items()}

    def holding(self, name: str) -> HoldingRobot:
        return HoldingRobot(self.robots[name], HeldMember(self.member, self.grasps[name]))


def _xyz(truss: Truss, n: int) -> np.ndarray:
    return truss.xyz[truss.index(n, "sec5")]


def build_sec5(truss: Truss | None = None) -> Sec5Scene:
    """The Sec. 5 scene on the paper truss (deterministic)."""
    after = truss if truss is not None else load_truss("paper")
    before = truss_without(after, *STRUT)
    e0, e1 = (_xyz(after, n) for n in STRUT)
    member = Member(f"m{STRUT[0]}_{STRUT[1]}", float(np.linalg.norm(e1 - e0)), radius=after.strut_radius,
                    seat_radius=after.node_radius)
    md = models_dir()
    ra, rt = load_robot(md / "assembly_robot.yaml"), load_robot(md / "transfer_robot.yaml")
    qa0 = np.radians(ASSEMBLY_Q0_DEG)
    qa_end = qa0 + np.radians([-180.0, 90.0])
    S = member.seated_pose(e0, e1)
    D = ra.dock_pose(qa_end, "A")
    node = _xyz(after, ASSEMBLY_NODE)
    spin = -math.pi / 2  # member x along the dock's -y: the member lies along the arm's normal

    def miss(roll: float) -> float:
        g = Grasp("B", member.length / 2, roll, True, spin)
        return float(np.linalg.norm((S @ np.linalg.inv(D @ g.member_in_dock(member)))[:3, 3] - node))

    rolls = np.linspace(-math.pi, math.pi, 721)
    k = int(np.argmin([miss(r) for r in rolls]))
    res = minimize_scalar(miss, bounds=(rolls[k - 1], rolls[k + 1]), method="bounded", options={"xatol": 1e-12})
    ga = Grasp("B", member.length / 2, float(res.x), True, spin)
    base_a = S @ np.linalg.inv(D @ ga.member_in_dock(member))
    err = float(np.linalg.norm(base_a[:3, 3] - node))
    base_a[:3, 3] = node  # gripper A docks on the ball centre; the seat absorbs the residual
    M0 = HoldingRobot(ra, HeldMember(member, ga)).member_pose(qa0, "A", base_a)
    # the transfer robot: grasp point and approach, base approach in their plane, grip IK
    site = TRANSFER_SITE
    T = int(site["node"])
    pT = _xyz(after, T)
    u, c = M0[:3, 0], M0[:3, 3]
    p = c + float(site["offset"]) * u
    e1v = np.cross(u, [0.0, 0.0, 1.0])
    e1v /= np.linalg.norm(e1v)
    e2v = np.cross(u, e1v)
    ang = math.radians(float(site["grasp_angle_deg"]))
    ap = math.cos(ang) * e1v + math.sin(ang) * e2v
    n = np.cross(p - pT, ap)
    n /= np.linalg.norm(n)
    ea = np.cross(n, [1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.cross(n, [0.0, 1.0, 0.0])
    ea /= np.linalg.norm(ea)
    eb = np.cross(n, ea)
    beta = math.radians(float(site["base_angle_deg"]))
    aT = math.cos(beta) * ea + math.sin(beta) * eb
    base_t = np.eye(4)
    base_t[:3, :3] = np.column_stack([np.cross(n, aT), n, aT])
    base_t[:3, 3] = pT
    sols = solve_grip_ik(rt, "A", base_t, p, ap, rng=0)
    if not sols:
        raise MemberError("sec5: the transfer robot cannot reach its grasp on the member")
    qt0 = sols[0]
    gt = Grasp.from_poses(member, "B", rt.dock_pose(qt0, "A", base_t), M0)
    Mt = HoldingRobot(rt, HeldMember(member, gt)).member_pose(qt0, "A", base_t)
    handover = check_handover(member, Mt, M0)
    drives = [Drive(r, j, t0, t1, math.radians(a)) for r, j, t0, t1, a in TABLE5]
    return Sec5Scene(after, before, member, {"transfer": rt, "assembly": ra}, {"transfer": base_t, "assembly": base_a},
                     {"transfer": T, "assembly": ASSEMBLY_NODE}, {"transfer": qt0, "assembly": qa0},
                     {"transfer": gt, "assembly": ga}, drives, handover, err)


def sec5_joints(scene: Sec5Scene, dt: float = 0.01) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The common clock 0..12 s and every robot's joint angles on it."""
    t = drive_times(scene.drives, dt=dt)
    return t, drive_joints(scene.drives, scene.joints(), t)


def member_curves(scene: Sec5Scene, t: np.ndarray) -> dict[str, np.ndarray]:
    """Member centre in the assembly frame: position, velocity, angular velocity and acceleration.

    The assembly frame is gripper A's docking frame on node 12 (z its approach, y the axis
    of ``j1``). Velocities come from the Jacobian of the holding docking frame (the grasp is
    at the member's centre) times the STEP law's exact joint rates; the angular
    acceleration is ``J qdd + (dJ/dt) qd``, the second term by central differences of J.
    """
    r = scene.robots["assembly"]
    J = scene.joints()
    q = drive_joints(scene.drives, J, t)["assembly"]
    qd = drive_joints(scene.drives, J, t, 1)["assembly"]
    qdd = drive_joints(scene.drives, J, t, 2)["assembly"]
    M = scene.holding("assembly")
    B = scene.bases["assembly"]
    Rb = B[:3, :3]
    pos, vel, om, al = (np.zeros((len(t), 3)) for _ in range(4))
    h = 1e-6
    for i in range(len(t)):
        P = M.member_pose(q[i], "A", B)
        pos[i] = Rb.T @ (P[:3, 3] - B[:3, 3])
        _, Jq = r.dock_pose_and_jacobian(q[i], "A", None)  # in the base frame
        v = Jq @ qd[i]
        vel[i], om[i] = v[:3], v[3:]
        _, Jp = r.dock_pose_and_jacobian(q[i] + h * qd[i], "A", None)
        _, Jm = r.dock_pose_and_jacobian(q[i] - h * qd[i], "A", None)
        al[i] = (Jq @ qdd[i])[3:] + ((Jp - Jm) / (2 * h) @ qd[i])[3:]
    return {"t": t, "pos": pos, "vel": vel, "omega": om, "alpha": al}


__all__ = ["ASSEMBLY_NODE", "STRUT", "TABLE5", "TRANSFER_SITE", "Sec5Scene", "build_sec5", "member_curves",
           "sec5_joints", "truss_without"]
