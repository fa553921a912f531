"""The FCL collision scene: what collides, allowed contacts, motions, agreement with the coal verifier."""

import numpy as np
import pytest

from trussmp.collision import Scene, Stance
from trussmp.geometry import rot_z_to
from trussmp.obstacles import Box
from trussmp.robot.shapes import LinkShape
from trussmp.truss import Truss
from trussmp.verify import Verifier


def pose(p, approach):
    """Docking pose at ``p`` with z along ``approach``."""
    T = np.eye(4)
    T[:3, :3] = rot_z_to(np.asarray(approach, float))
    T[:3, 3] = p
    return T


def _rot(axis, a):
    c, s = np.cos(a), np.sin(a)
    if axis == "z":
        return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


class StandInRobot:
    """A small numpy-FK robot with the scene's robot contract: 5 joints (z y y y z), six capsules.

    Its URDF writes each capsule exactly: a cylinder over the segment plus a sphere at each end.
    ``radius_error`` grows the URDF's radii (the verifier must then see a bigger robot).
    """

    joint_names = ("j1", "j2", "j3", "j4", "j5")
    links = ("gA", "l1", "l2", "l3", "l4", "gB")
    axes = ("z", "y", "y", "y", "z")
    joint_z = (0.15, 0.10, 0.30, 0.30, 0.10)
    dock_b_z = 0.15
    radius = (0.035, 0.03, 0.03, 0.03, 0.03, 0.035)
    segs = ((0.02, 0.13), (0.0, 0.10), (0.0, 0.30), (0.0, 0.30), (0.0, 0.10), (0.02, 0.13))
    dock_frames = ("dock_A", "dock_B")

    def __init__(self, radius_error=0.0):
        self.radius_error = radius_error

    def collision_shapes(self):
        out = []
        for i, (ln, r, (z0, z1)) in enumerate(zip(self.links, self.radius, self.segs, strict=True)):
            T = np.eye(4)
            if ln == "gB":
                z0, z1 = self.dock_b_z - z1, self.dock_b_z - z0
            T[2, 3] = (z0 + z1) / 2
            grip = "A" if ln == "gA" else "B" if ln == "gB" else None
            out.append(LinkShape(f"{ln}_caps", ln, "capsule", (r, z1 - z0), T, grip, i))
        return out

    def _chain(self, q):
        T = np.eye(4)
        frames = [T.copy()]
        for z, ax, a in zip(self.joint_z, self.axes, q, strict=True):
            J = np.eye(4)
            J[2, 3] = z
            J[:3, :3] = _rot(ax, a)
            T = T @ J
            frames.append(T.copy())
        D = np.eye(4)
        D[2, 3] = self.dock_b_z
        D[:3, :3] = np.diag([1.0, -1.0, -1.0])
        return np.stack(frames), T @ D

    def link_placements(self, q, stance, base_pose):
        F, DB = self._chain(np.asarray(q, float))
        root = base_pose if stance == "A" else base_pose @ np.linalg.inv(DB)
        return root @ F

    def dock_pose(self, q, stance, base_pose):
        _, DB = self._chain(np.asarray(q, float))
        return base_pose @ (DB if stance == "A" else np.linalg.inv(DB))

    @property
    def urdf(self):
        def coll(ln):
            sh = next(s for s in self.collision_shapes() if s.link == ln)
            r, L = sh.dims
            z, r = sh.offset[2, 3], r + self.radius_error
            return (f'<collision><origin xyz="0 0 {z}"/><geometry><cylinder radius="{r}" length="{L}"/>'
                    '</geometry></collision>'
                    + "".join(f'<collision><origin xyz="0 0 {z + e}"/><geometry><sphere radius="{r}"/></geometry>'
                              '</collision>' for e in (-L / 2, L / 2)))

        s = f'<robot name="standin"><link name="gA">{coll("gA")}</link>'
        prev = "gA"
        for i, (jn, ax, z) in enumerate(zip(self.joint_names, self.axes, self.joint_z, strict=True)):
            ln = self.links[i + 1]
            axis = "0 0 1" if ax == "z" else "0 1 0"
            s += (f'<link name="{ln}">{coll(ln)}</link><joint name="{jn}" type="revolute">'
                  f'<parent link="{prev}"/><child link="{ln}"/><origin xyz="0 0 {z}"/><axis xyz="{axis}"/>'
                  '<limit lower="-3.1" upper="3.1" effort="10" velocity="1"/></joint>')
            prev = ln
        s += ('<link name="dock_B"/><joint name="dock_B_fixed" type="fixed"><parent link="gB"/><child link="dock_B"/>'
              f'<origin xyz="0 0 {self.dock_b_z}" rpy="3.141592653589793 0 0"/></joint>'
              '<link name="dock_A"/><joint name="dock_A_fixed" type="fixed"><parent link="gA"/>'
              '<child link="dock_A"/><origin xyz="0 0 0"/></joint>')
        return s + "</robot>"


@pytest.fixture(scope="module")
def truss(paper):
    return paper


@pytest.fixture(scope="module")
def scene(truss, robot):
    return Scene(truss, robot)


#: node 9 is the corner (x max, y 0, z 0); this approach points out of the truss
OUT9 = np.array([1.0, -1.0, -1.0])


def test_far_from_everything_is_valid(scene, truss, robot):
    st = Stance("A", 9, pose(truss.xyz[truss.index(9)], OUT9))
    q = np.zeros(robot.nq)
    assert scene.is_valid(q, st)
    assert scene.report(q, st) == []


def test_config_along_a_strut_is_invalid_and_named(scene, truss, robot):
    k = next(k for k, (a, b) in enumerate(truss.struts.tolist()) if 9 in (a, b))
    a, b = truss.struts[k]
    other = b if a == 9 else a
    p9 = truss.xyz[truss.index(9)]
    st = Stance("A", 9, pose(p9, truss.xyz[truss.index(other)] - p9))
    q = np.zeros(robot.nq)
    assert not scene.is_valid(q, st)
    names = [str(c) for c in scene.report(q, st)]
    assert f"strut {k} (nodes {a}-{b})" in " ".join(names), names
    hit = [c for c in scene.report(q, st) if c.kind == "strut" and c.strut == k]
    assert hit and all(c.link not in ("grip_a",) or c.depth >= 0 for c in hit)
    # the body, not the docked gripper, is what hits it
    assert any(c.link in ("j2", "l1", "j1") for c in hit)


def test_docked_gripper_is_valid_only_on_its_own_ball(truss, robot):
    # the gripper body starts 45 mm from the ball centre: with a 10 mm margin it overlaps the 40 mm ball
    scene = Scene(truss, robot, margin=0.01)
    q = np.zeros(robot.nq)
    T = pose(truss.xyz[truss.index(9)], OUT9)
    assert scene.is_valid(q, Stance("A", 9, T))
    # the same pose claimed as a grip on another node: gripper A now touches ball 9
    wrong = Stance("A", 10, T)
    assert not scene.is_valid(q, wrong)
    assert any(c.kind == "node" and c.nodes == (9,) and c.link == "grip_a" for c in scene.report(q, wrong))
    # holding with gripper B works the same way
    assert scene.is_valid(q, Stance("B", 9, T))


def _docking_truss(robot, q, base, into_robot):
    """Truss with a node under the held gripper and one under the free gripper, plus one strut.

    The strut leaves the target node away from the robot (``into_robot=False``) or runs
    into the robot's body (``True``).
    """
    D = robot.dock_pose(q, "A", base)
    a = D[:3, 2] if into_robot else -D[:3, 2]
    xyz = np.array([base[:3, 3], D[:3, 3], D[:3, 3] + 0.9 * a])
    return Truss([1, 2, 3], xyz, [[2, 3]])


def test_free_gripper_may_touch_its_target_only_when_allowed(robot):
    q = np.array([0.3, 0.6, -1.2, 0.6, 0.2])
    base = pose([0.0, 0.0, 0.0], [0, 0, 1])
    tr = _docking_truss(robot, q, base, into_robot=False)
    sc = Scene(tr, robot, margin=0.01)  # the gripper body then overlaps the ball
    plain = Stance("A", 1, base)
    assert not sc.is_valid(q, plain)
    assert any(c.link == "grip_b" and c.nodes == (2,) for c in sc.report(q, plain))
    docking = Stance("A", 1, base, allowed={"B": {2}})
    assert sc.is_valid(q, docking), [str(c) for c in sc.report(q, docking)]
    # the other gripper gets no such permission
    assert not sc.is_valid(q, Stance("A", 1, base, allowed={"A": {2}}))


def test_allowed_node_does_not_excuse_a_strut_through_the_body(robot):
    q = np.array([0.3, 0.6, -1.2, 0.6, 0.2])
    base = pose([0.0, 0.0, 0.0], [0, 0, 1])
    tr = _docking_truss(robot, q, base, into_robot=True)
    sc = Scene(tr, robot)
    st = Stance("A", 1, base, allowed={"B": {2}})
    assert not sc.is_valid(q, st)
    hits = sc.report(q, st)
    assert any(c.kind == "strut" and c.strut == 0 for c in hits)
    # the strut past the end zone counts even for gripper B itself
    far = Scene(tr, robot, end_zone=0.0)
    assert any(c.link == "grip_b" and c.kind == "strut" for c in far.report(q, st))


def test_adjacency_rule(truss, robot):
    q = np.zeros(robot.nq)
    st = Stance("A", 9, pose(truss.xyz[truss.index(9)], OUT9))
    assert Scene(truss, robot).is_valid(q, st)
    tight = Scene(truss, robot, min_index_gap=1)
    assert not tight.is_valid(q, st)
    pairs = {(c.link, c.other) for c in tight.report(q, st) if c.kind == "self"}
    assert ("l1", "j3") in pairs or ("j2", "l1") in pairs
    # a folded knee brings l2 back onto l1: a real self-collision
    folded = np.array([0.0, 0.0, np.pi, 0.0, 0.0])
    hits = Scene(truss, robot).report(folded, st)
    assert any(c.kind == "self" and {c.link, c.other} == {"l1", "l2"} for c in hits)
    assert not Scene(truss, robot).is_valid(folded, st)
    assert Scene(truss, robot, self_collision=False).is_valid(folded, st)


def test_obstacle_reported_by_name(truss, robot):
    p9 = truss.xyz[truss.index(9)]
    st = Stance("A", 9, pose(p9, OUT9))
    mid = p9 + 0.8 * OUT9 / np.linalg.norm(OUT9)
    tr = truss.with_obstacles([Box("box1", center=mid, size=np.array([0.2, 0.2, 0.2]))])
    sc = Scene(tr, robot)
    q = np.zeros(robot.nq)
    assert not sc.is_valid(q, st)
    hits = sc.report(q, st)
    assert any(c.kind == "obstacle" and c.obstacle == "box1" for c in hits)
    assert "obstacle 'box1'" in " ".join(str(c) for c in hits)


def _thin_strut_truss(base):
    """A lone held node at the origin and a thin strut 1 m above it, along the pitch axis of j2."""
    axis = base[:3, :3] @ np.array([0.0, 1.0, 0.0])
    top = np.array([0.0, 0.0, 1.0])
    return Truss([1, 2, 3], [[0, 0, 0], top - 0.6 * axis, top + 0.6 * axis], [[2, 3]], strut_radius=0.01)


def test_motion_check_catches_a_thin_strut(robot):
    base = pose([0, 0, 0], [0, 0, 1])
    sc = Scene(_thin_strut_truss(base), robot)
    ch = sc.checker(Stance("A", 1, base))
    q1 = np.array([0.0, -0.5, 0.0, 0.0, 0.0])
    q2 = np.array([0.0, 0.5, 0.0, 0.0, 0.0])
    assert ch.is_valid(q1) and ch.is_valid(q2)
    assert not ch.is_valid(np.zeros(5))
    assert not ch.is_motion_valid(q1, q2)
    assert ch.is_motion_valid(q1, q2, resolution=2.0)  # endpoints only: tunnels through
    assert not sc.is_motion_valid(q1, q2, ch.stance, resolution=0.01)
    assert ch.is_motion_valid(q1, q1 + 0.05)


def test_stance_validation():
    from trussmp.errors import QueryError

    with pytest.raises(QueryError):
        Stance("C", 1)
    with pytest.raises(QueryError):
        Stance("A", 1, np.eye(3))
    with pytest.raises(QueryError):
        Stance("A", 1, allowed={"X": {1}})
    assert Stance("A", 4, allowed={"B": [5, 6]}).allowed_nodes("A") == {4}
    assert Stance("A", 4, allowed={"B": [5, 6]}).allowed_nodes("B") == {5, 6}


def _near_contact(v_lo, v_hi, q, st):
    """True if the verdict flips when the margin moves by +-0.1 mm."""
    return v_lo.is_valid(q, st) and not v_hi.is_valid(q, st)


@pytest.mark.parametrize("gripper, approach", [("A", OUT9), ("B", [0.0, 0.0, -1.0]), ("A", [0.0, 0.0, 1.0])])
def test_scene_and_verifier_agree_on_random_configs(truss, robot, scene, gripper, approach):
    """Exact agreement except within 0.1 mm of contact (FCL's and coal's GJK/EPA differ there)."""
    st = Stance(gripper, 9, pose(truss.xyz[truss.index(9)], approach))
    v = Verifier(truss, robot, scene.margin)
    v_lo = Verifier(truss, robot, scene.margin - 1e-4, end_zone=scene.end_zone)
    v_hi = Verifier(truss, robot, scene.margin + 1e-4, end_zone=scene.end_zone)
    rng = np.random.default_rng(20240)
    Q = rng.uniform(robot.lower, robot.upper, (600, robot.nq))
    ch = scene.checker(st)
    fcl_ok = np.array([ch.is_valid(q) for q in Q])
    coal_ok = np.array([v.is_valid(q, st) for q in Q])
    assert 0.2 < fcl_ok.mean() < 0.95  # both verdicts well represented
    bad = [i for i in np.flatnonzero(fcl_ok != coal_ok) if not _near_contact(v_lo, v_hi, Q[i], st)]
    assert not bad, [(i, [str(c) for c in ch.report(Q[i])], v.collisions(Q[i], st)) for i in bad]
    assert (fcl_ok != coal_ok).mean() < 0.01
    # reports agree on what is hit (link and object names)
    for i in np.flatnonzero(~fcl_ok)[:40]:
        if fcl_ok[i] == coal_ok[i]:
            assert {str(c) for c in ch.report(Q[i])} == set(v.collisions(Q[i], st))


def test_stand_in_robot_agrees_with_verifier(truss):
    rb = StandInRobot()
    sc = Scene(truss, rb)
    st = Stance("B", 16, pose(truss.xyz[truss.index(16)], [0.0, 0.0, 1.0]))
    v = Verifier(truss, rb)
    ch = sc.checker(st)
    rng = np.random.default_rng(3)
    Q = rng.uniform(-3.1, 3.1, (300, 5))
    f = np.array([ch.is_valid(q) for q in Q])
    c = np.array([v.is_valid(q, st) for q in Q])
    assert 0.1 < f.mean() < 0.95
    assert (f != c).sum() <= 3


def test_fixed_shapes_are_checked_once(truss, robot, scene):
    st = Stance("A", 9, pose(truss.xyz[truss.index(9)], OUT9))
    scene = Scene(truss, robot, margin=0.01)
    ch = scene.checker(st)
    names = {scene.shapes[i].name for i in ch.fixed_shapes}
    assert "grip_a" in names and "l1" not in names
    # a fixed shape in collision makes every configuration invalid
    T = pose(truss.xyz[truss.index(9)], OUT9)
    bad = Stance("A", 10, T)
    assert not scene.checker(bad).is_valid(np.array([0.0, 1.0, 0.5, 0.0, 0.0]))


def test_every_obstacle_kind_is_named_and_agrees_with_verifier(truss, robot):
    import trimesh

    from trussmp.obstacles import Cylinder, MeshObstacle, Sphere

    p9 = truss.xyz[truss.index(9)]
    d = OUT9 / np.linalg.norm(OUT9)
    m = trimesh.creation.icosphere(radius=0.1).apply_translation(p9 + 1.2 * d)
    obs = [MeshObstacle("mesh1", "ball.stl", np.asarray(m.vertices), np.asarray(m.faces)),
           Sphere("s1", p9 + 1.6 * d, 0.08),
           Cylinder("c1", p9 + 1.9 * d - [0.2, 0, 0], p9 + 1.9 * d + [0.2, 0, 0], 0.03)]
    tr = truss.with_obstacles(obs)
    sc, v = Scene(tr, robot), Verifier(tr, robot)
    st = Stance("A", 9, pose(p9, OUT9))
    q = np.zeros(robot.nq)
    hits = {c.obstacle for c in sc.report(q, st) if c.kind == "obstacle"}
    assert hits == {"mesh1", "s1", "c1"}
    assert {str(c) for c in sc.report(q, st)} == set(v.collisions(q, st))
    rng = np.random.default_rng(5)
    Q = rng.uniform(robot.lower, robot.upper, (200, robot.nq)) * 0.3
    a = np.array([sc.is_valid(x, st) for x in Q])
    b = np.array([v.is_valid(x, st) for x in Q])
    assert 0.1 < a.mean() < 0.9 and (a != b).sum() <= 2


def test_knee_links_are_checked_against_each_other(robot):
    """l1 and l2 are two cells apart (the knee between them): the scene checks them, at its margin."""
    far = Truss([1, 2], [[50.0, 0.0, 0.0], [51.0, 0.0, 0.0]], [[1, 2]])
    st = Stance("A", 1, np.eye(4))
    exact, padded = Scene(far, robot, margin=0.0), Scene(far, robot, margin=0.005)
    q = np.radians([0.0, 0.0, 134.0, 0.0, 0.0])
    assert exact.is_valid(q, st) and not padded.is_valid(q, st)  # 5 mm per body: limit 131.7 deg
    assert padded.is_valid(np.radians([0.0, 0.0, 131.0, 0.0, 0.0]), st)
    q[2] = np.radians(139.0)
    assert [str(c) for c in exact.report(q, st)] == ["self: link l1 <-> link l2"]
