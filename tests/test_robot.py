import copy
import dataclasses
import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
import yaml

from trussmp.errors import RobotFileError, TrussmpError
from trussmp.geometry import rpy_matrix
from trussmp.robot import (
    LinkShape,
    Robot,
    RobotSpec,
    load_robot_spec,
    reversed_spec,
    robot_spec_from_dict,
    spec_to_urdf,
    write_urdf,
)
from trussmp.truss import models_dir

JOINT = {"max_speed_deg_s": 30, "max_accel_deg_s2": 60}


def doc(**over):
    d = {
        "format": "trussmp.robot/1",
        "name": "t",
        "units": "m",
        "modules": [
            {"type": "grab", "name": "ga", "length": 0.16, "radius": 0.045, "mass": 1.0, "max_ball_radius": 0.045},
            {"type": "rot360", "name": "j1", "axis": "twist", "length": 0.1, "radius": 0.05, "mass": 1, **JOINT},
            {"type": "rot180", "name": "j2", "axis": "pitch", "length": 0.1, "radius": 0.05, "mass": 1, **JOINT},
            {"type": "link", "name": "l1", "length": 0.5, "radius": 0.04, "mass": 1},
            {"type": "grab", "name": "gb", "length": 0.16, "radius": 0.045, "mass": 1.0, "max_ball_radius": 0.045},
        ],
    }
    d.update(over)
    return d


def write(tmp_path, d, name="r.yaml"):
    p = tmp_path / name
    p.write_text(d if isinstance(d, str) else (json.dumps(d) if name.endswith(".json") else yaml.safe_dump(d)))
    return p


def with_module(i, **over):
    d = doc()
    m = d["modules"][i]
    for k, v in over.items():
        if v is None:
            m.pop(k, None)
        else:
            m[k] = v
    return d


def random_pose(rng):
    T = np.eye(4)
    T[:3, :3] = rpy_matrix(rng.uniform(-np.pi, np.pi, 3))
    T[:3, 3] = rng.uniform(-2, 2, 3)
    return T


# ------------------------------------------------------------------ module files
def test_default_spec():
    spec = load_robot_spec("default")
    assert isinstance(spec, RobotSpec)
    assert spec.source == models_dir() / "cellular_biped.yaml"
    chain = " ".join(m.type for m in spec.modules)
    assert chain == "grab rot360 rot180 link rot360 link rot180 rot360 grab"
    assert [m.axis for m in spec.joints] == ["twist", "pitch", "pitch", "pitch", "twist"]
    assert all(math.isclose(m.max_speed, math.radians(30)) for m in spec.joints)
    assert spec.gripper_a.max_ball_radius >= 0.04 and spec.notes


def test_yaml_and_json_and_mm(tmp_path):
    a = load_robot_spec(write(tmp_path, doc()))
    b = load_robot_spec(write(tmp_path, doc(), "r.json"))
    assert a.modules == b.modules
    d = doc(units="mm")
    for m in d["modules"]:
        for k in ("length", "radius", "max_ball_radius"):
            if k in m:
                m[k] = m[k] * 1000
    c = load_robot_spec(write(tmp_path, d, "mm.yaml"))
    assert all(math.isclose(x.length, y.length) for x, y in zip(a.modules, c.modules))


@pytest.mark.parametrize(
    "d, field, words",
    [
        (with_module(3, type="spring"), "modules[3].type", "unknown module type"),
        (with_module(3, length=-0.2), "modules[3].length", "must be positive, got -0.2"),
        (with_module(3, length=0), "modules[3].length", "must be positive"),
        (with_module(2, radius=-1), "modules[2].radius", "must be positive"),
        (with_module(3, length=None), "modules[3].length", "missing field"),
        (with_module(1, axis=None), "modules[1].axis", "missing field"),
        (with_module(1, axis="sideways"), "modules[1].axis", "must be one of"),
        (with_module(2, max_speed_deg_s=0), "modules[2].max_speed_deg_s", "must be positive"),
        (with_module(2, max_accel_deg_s2=-5), "modules[2].max_accel_deg_s2", "must be positive"),
        (with_module(2, max_speed_deg_s="fast"), "modules[2].max_speed_deg_s", "must be a number"),
        (with_module(2, limits_deg=[-100, 0]), "modules[2].limits_deg", "-90"),
        (with_module(3, colour="red"), "modules[3].colour", "unknown field"),
        (with_module(0, type="link", max_ball_radius=None), "modules[0].type", "start with a grabbing cell"),
        (with_module(4, type="link", max_ball_radius=None), "modules[4].type", "end with a grabbing cell"),
        (with_module(0, max_ball_radius=None), "modules[0].max_ball_radius", "missing field"),
        (with_module(0, length=0.1), "modules[0].length", "at least"),
        (with_module(3, name="j1"), "modules[3].name", "duplicate"),
        (with_module(3, name="dock_a"), "modules[3].name", "reserved"),
        (doc(format="trussmp.robot/9"), "format", "must be"),
        (doc(units="inch"), "units", "must be one of"),
        (doc(modules=[]), "modules", "non-empty"),
        ({k: v for k, v in doc().items() if k != "modules"}, "modules", "missing field"),
    ],
)
def test_bad_files(tmp_path, d, field, words):
    p = write(tmp_path, d)
    with pytest.raises(RobotFileError) as ei:
        load_robot_spec(p)
    msg = str(ei.value)
    assert str(p) in msg and field in msg and words in msg, msg
    assert "\n" not in msg
    assert isinstance(ei.value, TrussmpError)


def test_grab_in_middle_and_no_joint():
    d = doc()
    d["modules"].insert(2, copy.deepcopy(d["modules"][0]) | {"name": "gm"})
    with pytest.raises(RobotFileError, match=r"modules\[2\]\.type: grabbing cells are allowed only at the two ends"):
        robot_spec_from_dict(d, "x.yaml")
    d = doc()
    d["modules"] = [d["modules"][0], d["modules"][3], d["modules"][4]]
    with pytest.raises(RobotFileError, match="no rotating cell"):
        robot_spec_from_dict(d, "x.yaml")


@pytest.mark.parametrize(
    "text, ext, words",
    [("modules: [a, b\n", ".yaml", "malformed YAML at line"), ('{"a": ', ".json", "malformed JSON at line")],
)
def test_malformed(tmp_path, text, ext, words):
    p = tmp_path / f"bad{ext}"
    p.write_text(text)
    with pytest.raises(RobotFileError, match=words) as ei:
        load_robot_spec(p)
    assert str(p) in str(ei.value)


# ------------------------------------------------------------------ hostile module files
def alias_bomb(levels: int = 9, width: int = 9) -> str:
    """A billion-laughs YAML robot file: ``length`` expands to width**levels numbers."""
    parts = ["&l0 [" + ",".join(["1"] * width) + "]"]
    parts += [f"&l{i} [" + ",".join([f"*l{i - 1}"] * width) + "]" for i in range(1, levels)]
    d = doc()
    d["modules"][3]["length"] = 0.5
    text = yaml.safe_dump(d)
    return text.replace("length: 0.5", "length: [" + ", ".join(parts) + "]")


@pytest.mark.parametrize("where", ["length", "name"])
def test_alias_bomb_refused_fast_in_bounded_memory(tmp_path, where):
    import resource
    import time
    import tracemalloc

    text = alias_bomb()
    if where == "name":
        text = text.replace("length: [", "name: [").replace("name: l1\n", "")
    p = write(tmp_path, text)
    assert len(text) < 4000
    load_robot_spec("default")  # imports done before measuring
    cpu = time.process_time()
    tracemalloc.start()
    try:
        with pytest.raises(RobotFileError, match=r"r.yaml: malformed YAML at line \d+ column \d+: aliases"):
            load_robot_spec(p)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert time.process_time() - cpu < 1.0  # CPU seconds, not wall-clock: the expansion never starts
    assert peak < 200e6 and resource.getrusage(resource.RUSAGE_SELF).ru_maxrss < 2_000_000  # kB


def test_python_tags_never_execute(tmp_path):
    marker = tmp_path / "ran"
    text = yaml.safe_dump(doc()) + f'notes: !!python/object/apply:os.system ["touch {marker}"]\n'
    with pytest.raises(RobotFileError, match="malformed YAML"):
        load_robot_spec(write(tmp_path, text))
    assert not marker.exists()
    text = yaml.safe_dump(doc()).replace("name: t\n", "name: !!python/name:os.system\n")
    with pytest.raises(RobotFileError, match="malformed YAML"):
        load_robot_spec(write(tmp_path, text))


def deep_yaml_block(levels: int) -> str:
    return "".join(" " * k + f"k{k}:\n" for k in range(levels)) + " " * levels + "v\n"


@pytest.mark.parametrize("text, ext, words", [
    ("[" * 100_000 + "]" * 100_000, ".json", "nested deeper than 64"),
    ("[" * 100_000 + "]" * 100_000, ".yaml", "nested deeper than 64"),
    ("{a: " * 100_000 + "1" + "}" * 100_000, ".yaml", "nested deeper than 64"),
    (deep_yaml_block(500), ".yaml", "nested deeper than 64"),
    ("- " * 3000 + "x\n", ".yaml", "nested deeper than 64"),
    ("format: trussmp.robot/1\nname: x\nlength: " + "9" * 5000 + "\n", ".yaml", "malformed YAML"),
    ('{"format": "trussmp.robot/1", "name": ' + "9" * 5000 + "}", ".json", "more than 4300 digits"),
    ("name: \"\\udcff\"\n", ".yaml", "surrogate"),
    ("name: \"a\\0b\"\nformat: trussmp.robot/1\nmodules: [1]\n", ".yaml", "name: must be 1 to 64 printable"),
])
def test_hostile_text(tmp_path, text, ext, words):
    p = tmp_path / f"r{ext}"
    p.write_text(text)
    with pytest.raises(RobotFileError) as ei:
        load_robot_spec(p)
    msg = str(ei.value)
    assert words in msg and str(p) in msg and "\n" not in msg and len(msg) < 300, msg[:400]


def test_invalid_utf8(tmp_path):
    p = tmp_path / "r.yaml"
    p.write_bytes(yaml.safe_dump(doc()).encode().replace(b"name: t", b"name: t\xff\xfe"))
    with pytest.raises(RobotFileError, match=r"r.yaml: not UTF-8 text \(invalid byte at line \d+, byte offset"):
        load_robot_spec(p)


@pytest.mark.parametrize("d, field, words", [
    (with_module(1, axis=["twist"]), "modules[1].axis", "must be one of"),
    (doc(units=["m"]), "units", "must be one of"),
    (doc(units={"m": 1}), "units", "must be one of"),
    (with_module(3, type=["link"]), "modules[3].type", "unknown module type"),
    (with_module(3, length=1e300), "modules[3].length", "must lie in [1e-06, 100]"),
    (with_module(3, length=10**400), "modules[3].length", "must be finite, got <integer of 401 digits>"),
    (with_module(3, length=1e-300), "modules[3].length", "must lie in"),
    (with_module(3, mass=1e300), "modules[3].mass", "must lie in"),
    (with_module(2, max_speed_deg_s=10**400), "modules[2].max_speed_deg_s", "must be finite"),
    (with_module(2, limits_deg=[-(10**400), 0]), "modules[2].limits_deg[0]", "must be finite"),
    (with_module(3, name="l1\n"), "modules[3].name", "must be an identifier"),
    (with_module(3, name="x" * 100_000), "modules[3].name", "must be an identifier"),
    (doc(name="a\x00b"), "name", "printable"),
    (doc(name="../../etc/evil"), "name", "without '/'"),
    (doc(name=".hidden"), "name", "not starting with '.'"),
    (doc(name="n" * 65), "name", "1 to 64"),
    (doc(format="f" * 100_000), "format", "must be"),
    (doc(modules=[doc()["modules"][0]] * 300), "modules", "at most 256 cells"),
    (doc(**{"z" * 100_000: 1}), "unknown top-level field", "allowed"),
])
def test_hostile_values(tmp_path, d, field, words):
    p = write(tmp_path, d, "r.json")
    with pytest.raises(RobotFileError) as ei:
        load_robot_spec(p)
    msg = str(ei.value)
    assert field in msg and words in msg and "\n" not in msg and len(msg) < 300, msg[:400]


def test_robot_name_with_xml_characters_builds(tmp_path):
    """Names are XML-escaped in the URDF; a name that is a valid file name and XML text loads."""
    from trussmp.robot import load_robot

    robot = load_robot(load_robot_spec(write(tmp_path, doc(name='a<b>&"c d'), "r.json")))
    assert robot.spec.name == 'a<b>&"c d' and ET.fromstring(robot.urdf).get("name") == 'a<b>&"c d'


def test_missing_file_and_extension(tmp_path):
    with pytest.raises(RobotFileError, match="no such robot file"):
        load_robot_spec(tmp_path / "nope.yaml")
    p = tmp_path / "r.txt"
    p.write_text("x")
    with pytest.raises(RobotFileError, match="extension"):
        load_robot_spec(p)


# ----------------------------------------------------------------------- URDF
def test_urdf_loads_in_pinocchio(robot):
    urdf = spec_to_urdf(load_robot_spec())
    model = pin.buildModelFromXML(urdf)
    assert model.nq == 5 and [model.names[i] for i in range(1, 6)] == ["j1", "j2", "j3", "j4", "j5"]
    np.testing.assert_allclose(np.degrees(model.upperPositionLimit), [180, 90, 180, 90, 180])
    np.testing.assert_allclose(np.degrees(model.lowerPositionLimit), [-180, -90, -180, -90, -180])
    np.testing.assert_allclose(np.degrees(model.velocityLimit), 30)
    geom = pin.buildGeomFromUrdfString(model, urdf, pin.GeometryType.COLLISION)
    vis = pin.buildGeomFromUrdfString(model, urdf, pin.GeometryType.VISUAL)
    # capsules (grippers, links) are a cylinder + 2 spheres, the rest one element each
    assert geom.ngeoms == 17 and vis.ngeoms == 17
    assert model.existFrame("dock_a") and model.existFrame("dock_b")
    assert robot.nq == 5 and robot.joint_names == ("j1", "j2", "j3", "j4", "j5")
    np.testing.assert_allclose(robot.max_acceleration, math.radians(60))


def test_urdf_structure():
    root = ET.fromstring(spec_to_urdf(load_robot_spec()))
    assert root.tag == "robot" and root.get("name") == "cellular_biped"
    joints = root.findall("joint")
    rev = [j for j in joints if j.get("type") == "revolute"]
    assert len(rev) == 5 and all(
        j.find("limit") is not None and float(j.find("limit").get("velocity")) > 0 for j in rev
    )
    links = {lk.get("name"): lk for lk in root.findall("link")}
    assert {"dock_a", "dock_b", "grip_a", "grip_b", "l1", "l2"} <= set(links)
    for name, lk in links.items():
        if name.startswith("dock"):
            assert lk.find("inertial") is None
            continue
        assert lk.find("inertial/mass") is not None
        kinds = [[g.tag for g in lk.findall(f"{tag}/geometry/*")] for tag in ("visual", "collision")]
        assert kinds[0] == kinds[1] and kinds[0] in (["cylinder"], ["sphere"], ["cylinder", "sphere", "sphere"])
    assert "capsule" not in ET.tostring(root, encoding="unicode")


def _capsule_elements(s):
    """(kind, radius, length, centre, axis) of the URDF elements an exact capsule/cylinder/sphere is made of."""
    c, z = s.offset[:3, 3], s.offset[:3, 2]
    if s.kind == "sphere":
        return [("sphere", s.dims[0], 0.0, c, None)]
    out = [("cylinder", s.dims[0], s.dims[1], c, z)]
    if s.kind == "capsule":
        out += [("sphere", s.dims[0], 0.0, c + e * z * s.dims[1] / 2, None) for e in (-1, 1)]
    return out


@pytest.mark.parametrize("which", ["default", "yaw"])
def test_urdf_describes_exactly_the_planned_shapes(robot, which):
    """Pinocchio's reading of the URDF, element by element, is the planner's collision shapes."""
    robot = robot if which == "default" else yaw_robot()
    model = pin.buildModelFromXML(robot.urdf)
    data = model.createData()
    for tag in (pin.GeometryType.COLLISION, pin.GeometryType.VISUAL):
        gm = pin.buildGeomFromUrdfString(model, robot.urdf, tag)
        q = robot.random_q(np.random.default_rng(2))
        pin.framesForwardKinematics(model, data, q)
        gd = pin.GeometryData(gm)
        pin.updateGeometryPlacements(model, data, gm, gd)
        got = []
        for i, go in enumerate(gm.geometryObjects):
            M = gd.oMg[i]
            g = go.geometry
            kind = type(g).__name__.lower()
            length = 2 * g.halfLength if kind == "cylinder" else 0.0
            got.append((model.frames[go.parentFrame].name, kind, g.radius, length, M.translation, M.rotation[:, 2]))
        want = []
        for s, T in zip(robot.collision_shapes(), robot.shape_placements(q, "A")):
            moved = LinkShape(s.name, s.link, s.kind, s.dims, T, s.gripper, s.index)
            want += [(s.link, *e) for e in _capsule_elements(moved)]
        assert len(got) == len(want)
        for a, b in zip(sorted(got, key=lambda x: (x[0], x[1], tuple(np.round(x[4], 9)))),
                        sorted(want, key=lambda x: (x[0], x[1], tuple(np.round(x[4], 9)))), strict=True):
            assert a[:4] == b[:4]
            np.testing.assert_allclose(a[4], b[4], atol=1e-12)
            if b[5] is not None:
                assert abs(abs(a[5] @ b[5]) - 1.0) < 1e-12


def test_neighbouring_bodies_never_interpenetrate(robot):
    """Cells joined by one joint touch at most, at any q in range; the knee's links meet only past 137.3 deg."""
    import coal

    model = pin.buildModelFromXML(robot.urdf)
    data = model.createData()
    gm = pin.buildGeomFromUrdfString(model, robot.urdf, pin.GeometryType.COLLISION)
    gd = pin.GeometryData(gm)
    index = {s.link: s.index for s in robot.collision_shapes()}
    link = [model.frames[go.parentFrame].name for go in gm.geometryObjects]
    pairs = [(a, b) for a in range(gm.ngeoms) for b in range(a + 1, gm.ngeoms)
             if abs(index[link[a]] - index[link[b]]) == 1]
    rng = np.random.default_rng(11)
    Q = np.vstack([robot.random_q(rng) for _ in range(200)] + [np.radians([0, 90, 135, -90, 0])])
    worst = np.inf
    for q in Q:
        pin.updateGeometryPlacements(model, data, gm, gd, q)
        for a, b in pairs:
            d = coal.distance(gm.geometryObjects[a].geometry, gd.oMg[a],
                              gm.geometryObjects[b].geometry, gd.oMg[b],
                              coal.DistanceRequest(), coal.DistanceResult())
            worst = min(worst, d)
    assert worst > -1e-6
    # knee at +-135 deg: l1 and l2 end spheres (0.11 m from the axis, r 0.04) 4.2 mm apart
    for j3 in np.radians([-135.0, 135.0]):
        P = robot.shape_placements(np.array([0, 0, j3, 0, 0]), "A")
        ends = [P[k, :3, 3] + sgn * P[k, :3, 2] * 0.32 for k, sgn in ((3, 1), (5, -1))]
        assert math.isclose(np.linalg.norm(ends[0] - ends[1]) - 0.08, 0.0042, abs_tol=1e-4)


def test_shipped_urdf_reproducible(tmp_path, robot):
    shipped = models_dir() / "cellular_biped.urdf"
    assert shipped.read_bytes() == spec_to_urdf(load_robot_spec()).encode()
    assert robot.urdf_path == shipped
    out = write_urdf(load_robot_spec(), tmp_path / "sub" / "r.urdf")
    assert out.read_bytes() == shipped.read_bytes()
    assert not [p for p in (tmp_path / "sub").iterdir() if p.name != "r.urdf"]
    r = Robot(load_robot_spec())
    assert r.urdf_path is None
    assert r.write_urdf(tmp_path / "x.urdf") == tmp_path / "x.urdf" and r.urdf_path == tmp_path / "x.urdf"


# ----------------------------------------------------------------- kinematics
def test_straight_chain(robot):
    T = robot.dock_pose(np.zeros(5), "A")
    np.testing.assert_allclose(T[:3, 3], [0, 0, robot.spec.total_length], atol=1e-12)
    np.testing.assert_allclose(T[:3, 2], [0, 0, -1], atol=1e-12)  # z out of the ball into the robot
    P = robot.link_placements(np.zeros(5), "A")
    z = np.cumsum([0] + [m.length for m in robot.spec.modules])
    np.testing.assert_allclose(P[:, 2, 3], (z[:-1] + z[1:]) / 2, atol=1e-12)


def test_stance_symmetry(robot):
    rng = np.random.default_rng(3)
    for _ in range(50):
        q, base = robot.random_q(rng), random_pose(rng)
        free = robot.dock_pose(q, "A", base)
        np.testing.assert_allclose(robot.dock_pose(q, "B", free), base, atol=1e-12)
        # the whole body sits in the same place whichever gripper holds
        np.testing.assert_allclose(robot.link_placements(q, "B", free), robot.link_placements(q, "A", base), atol=1e-12)
        np.testing.assert_allclose(
            robot.shape_placements(q, "B", free), robot.shape_placements(q, "A", base), atol=1e-12
        )


def yaw_robot():
    d = doc()
    d["modules"].insert(4, dict(d["modules"][1], name="j3", axis="yaw", limits_deg=[-30, 120]))
    d["modules"].insert(4, dict(d["modules"][2], name="j4", type="rot360"))
    return Robot(robot_spec_from_dict(d, "yaw.yaml"))


@pytest.mark.parametrize("which", ["default", "yaw"])
def test_reversed_chain_model_agrees(robot, which):
    """An independent Pinocchio model rooted at dock_b gives the same stance-B kinematics."""
    robot = robot if which == "default" else yaw_robot()
    rev = Robot(reversed_spec(robot.spec))
    # yaw joints change sign when the chain is described from the other end
    sign = np.array([-1.0 if m.axis == "yaw" else 1.0 for m in robot.spec.joints])
    np.testing.assert_allclose(rev.lower[::-1], np.where(sign < 0, -robot.upper, robot.lower))
    assert rev.joint_names == robot.joint_names[::-1]
    rng = np.random.default_rng(5)
    for _ in range(50):
        q, base = robot.random_q(rng), random_pose(rng)
        a = robot.dock_pose(q, "B", base)
        b = rev.dock_pose((sign * q)[::-1], "A", base)
        np.testing.assert_allclose(a[:3, 3], b[:3, 3], atol=1e-12)
        np.testing.assert_allclose(a[:3, 2], b[:3, 2], atol=1e-12)
        pa, pb = robot.link_placements(q, "B", base), rev.link_placements((sign * q)[::-1], "A", base)[::-1]
        np.testing.assert_allclose(pa[:, :3, 3], pb[:, :3, 3], atol=1e-12)


def test_jacobian_matches_finite_differences(robot):
    rng = np.random.default_rng(7)
    eps = 1e-6
    for stance in "AB":
        for _ in range(10):
            q, base = robot.random_q(rng), random_pose(rng)
            J = robot.jacobian(q, stance, base)
            T0 = robot.dock_pose(q, stance, base)
            Jn = np.zeros_like(J)
            for i in range(robot.nq):
                d = np.zeros(robot.nq)
                d[i] = eps
                T1 = robot.dock_pose(q + d, stance, base)
                T2 = robot.dock_pose(q - d, stance, base)
                Jn[:3, i] = (T1[:3, 3] - T2[:3, 3]) / (2 * eps)
                dR = (T1[:3, :3] - T2[:3, :3]) / (2 * eps) @ T0[:3, :3].T
                Jn[3:, i] = [dR[2, 1], dR[0, 2], dR[1, 0]]
            np.testing.assert_allclose(J, Jn, atol=1e-6)
            T, J2 = robot.dock_pose_and_jacobian(q, stance, base)
            np.testing.assert_allclose(T, T0, atol=1e-12)
            np.testing.assert_allclose(J2, J, atol=1e-12)


def test_collision_shapes(robot):
    shapes = robot.collision_shapes()
    assert len(shapes) == 9 and all(isinstance(s, LinkShape) for s in shapes)
    assert [s.index for s in shapes] == list(range(9))
    assert shapes[0].gripper == "A" and shapes[-1].gripper == "B" and all(s.gripper is None for s in shapes[1:-1])
    for s in shapes:
        assert s.kind in ("capsule", "cylinder", "sphere") and all(x >= 0 for x in s.dims)
    l1 = shapes[3]
    assert l1.kind == "capsule" and math.isclose(l1.dims[0] * 2 + l1.dims[1], 0.72)
    # gripper bodies stay clear of the docked ball (radius 0.04)
    T = robot.shape_placements(np.zeros(5), "A")
    g = shapes[0]
    lowest = T[0, 2, 3] - g.dims[1] / 2 - g.dims[0]
    assert lowest >= 0.04 - 1e-12
    # non-neighbouring cells are apart in the straight chain
    P = T[:, :3, 3]
    for i in range(9):
        for j in range(i + 2, 9):
            assert np.linalg.norm(P[i] - P[j]) > 0.09


def test_bad_stance(robot):
    with pytest.raises(ValueError, match="stance"):
        robot.dock_pose(np.zeros(5), "C")
    with pytest.raises(ValueError, match="stance"):
        robot.link_placements(np.zeros(5), "C")


def test_spec_cache_returns_immutable_spec_and_sees_rewrites(tmp_path):
    p = write(tmp_path, doc())
    a = load_robot_spec(p)
    assert load_robot_spec(str(p)) is a  # unchanged file: not parsed again
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.name = "other"  # type: ignore[misc]
    assert isinstance(a.modules, tuple)
    d = doc()
    d["name"] = "renamed_robot"
    write(tmp_path, d)  # same path, new content and size
    b = load_robot_spec(p)
    assert b is not a and b.name == "renamed_robot" and a.name != "renamed_robot"
