"""Seeded mutation fuzzing of the file loaders: bad input may only ever raise TrussmpError.

Each case mutates a valid truss or robot file, either structurally (a value replaced by
a hostile one, a field dropped or added, a list grown) or as bytes (flipped, cut,
invalid UTF-8, brackets), and runs it through the loader and, for a truss that loads,
the step graph. Anything but a TrussmpError with a short one-line message fails.
"""

from __future__ import annotations

import copy
import json
import random
from pathlib import Path

import pytest
import yaml

from trussmp.errors import TrussmpError
from trussmp.robot import load_robot
from trussmp.robot.modules import load_robot_spec, robot_spec_from_dict
from trussmp.steps import build_step_graph
from trussmp.truss import load_truss, models_dir, truss_from_dict

#: longest message a loader may produce, whatever the input
MAX_MESSAGE = 400

HOSTILE = [
    None, True, False, 0, -1, 1, 2**63, -(2**63) - 1, 10**400, -(10**400), 1e308, -1e308, 1e-320, 0.0, -0.0,
    float("inf"), float("-inf"), float("nan"), "", "mm", "m", "box", "twist", "x" * 5000, "a\x00b", "\udcff",
    "é" * 50, [], [1], ["mm"], ["box"], [1, 2], [1, 2, 3, 4], [[1, 2, 3]], {}, {"a": 1}, {"units": "m"},
    [[[[[[[[1]]]]]]]], [None, None, None], ["1", "2", "3"], [True, 0, 0], list(range(200)),
]


def hostile(rng: random.Random):
    v = rng.choice(HOSTILE)
    if rng.random() < 0.1:
        v = int("9" * rng.choice([20, 310, 400, 4000]))
    return copy.deepcopy(v)


def paths(obj, prefix=()):
    """Every (container, key) place in a JSON-like value."""
    out = []
    if isinstance(obj, dict):
        for k, v in obj.items():
            out.append((obj, k))
            out += paths(v)
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            out.append((obj, i))
            out += paths(v)
    return out


def mutate(doc, rng: random.Random):
    """A structural mutation of a parsed document (1 to 3 edits)."""
    d = copy.deepcopy(doc)
    for _ in range(rng.randint(1, 3)):
        places = paths(d)
        if not places:
            return hostile(rng)
        parent, key = rng.choice(places)
        if isinstance(d, dict) and d and rng.random() < 0.3:  # top-level fields are few: favour them
            parent, key = d, rng.choice(list(d))
        r = rng.random()
        value = parent[key]
        if isinstance(value, (int, float)) and not isinstance(value, bool) and abs(value) < 1e300 and r < 0.3:
            parent[key] = value * 10.0 ** rng.uniform(-12, 12) if rng.random() < 0.8 else -value
        elif r < 0.6:
            parent[key] = hostile(rng)
        elif r < 0.75:
            del parent[key]
        elif r < 0.85 and isinstance(parent, dict):
            parent[rng.choice(["extra", "type", "units", "obstacles", "name", "xyz", "axis", "\x00"])] = hostile(rng)
        elif isinstance(parent[key], list) and parent[key]:
            parent[key] = parent[key] * rng.randint(2, 4)  # duplicates: repeated ids, names
        else:
            parent[key] = [parent[key]]
    return d


def mutate_bytes(data: bytes, rng: random.Random) -> bytes:
    b = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        r = rng.random()
        pos = rng.randrange(len(b) + 1)
        if r < 0.3 and b:
            b[min(pos, len(b) - 1)] = rng.randrange(256)
        elif r < 0.45:
            b[pos:pos] = rng.choice([b"\xff", b"\xc3", b"\xed\xa0\x80", b"\x00", b"\xef\xbb\xbf"])
        elif r < 0.6:
            del b[pos:]
        elif r < 0.7:
            b[pos:pos] = rng.choice([b"[", b"{", b"-"]) * rng.choice([10, 100, 5000])
        elif r < 0.8:
            b[pos:pos] = rng.choice([b"9" * 400, b"9" * 5000, b"1e999", b"NaN", b"-Infinity"])
        elif r < 0.9:
            b[pos:pos] = rng.choice([b"&a ", b"*a", b" !!python/object:os.system ", b": ", b"\n  - ", b"'", b'"'])
        else:
            lo = rng.randrange(len(b) + 1)
            b[pos:pos] = b[lo:lo + rng.randrange(1, 200)]
    return bytes(b)


def expect_clean(fn, *args):
    """Run ``fn``; it may succeed or raise TrussmpError with a short one-line message."""
    try:
        return fn(*args)
    except TrussmpError as exc:
        msg = str(exc)
        assert "\n" not in msg and len(msg) <= MAX_MESSAGE, f"message too long or multi-line: {msg[:200]!r}..."
        return None


PAPER = json.loads((models_dir() / "paper_truss.json").read_text())
ROBOT_TEXT = (models_dir() / "cellular_biped.yaml").read_text()
ROBOT = yaml.safe_load(ROBOT_TEXT)


def _truss_case(d):
    t = truss_from_dict(d, "fuzz.json")
    build_step_graph(t, 0.0, 1.41)
    return t


@pytest.mark.parametrize("seed", range(4))
def test_fuzz_truss_structure(seed):
    rng = random.Random(seed)
    for _ in range(500):
        expect_clean(_truss_case, mutate(PAPER, rng))


def test_fuzz_truss_bytes(tmp_path):
    rng = random.Random(11)
    data = json.dumps(PAPER).encode()
    p = tmp_path / "t.json"
    for _ in range(600):
        p.write_bytes(mutate_bytes(data, rng))
        t = expect_clean(load_truss, p)
        if t is not None:
            expect_clean(build_step_graph, t, 0.0, 1.41)


def test_fuzz_truss_obstacles():
    """Obstacles with hostile fields: the truss loads or fails cleanly, and so does its step graph."""
    rng = random.Random(5)
    base = copy.deepcopy(PAPER)
    base["obstacles"] = [{"name": "b", "type": "box", "center": [500, 500, 500], "size": [100, 100, 100]},
                         {"name": "s", "type": "sphere", "center": [0, 0, 2000], "radius": 50},
                         {"name": "c", "type": "cylinder", "start": [0, 0, 3000], "end": [100, 0, 3000],
                          "radius": 10},
                         {"name": "m", "type": "mesh", "file": "nope.stl"}]
    for _ in range(600):
        d = copy.deepcopy(base)
        ob = d["obstacles"]
        ob[:] = [mutate(o, rng) if rng.random() < 0.7 else o for o in ob if o["type"] != "mesh" or rng.random() < 0.3]
        expect_clean(_truss_case, d)


def test_fuzz_robot_structure():
    rng = random.Random(3)
    for k in range(1500):
        spec = expect_clean(robot_spec_from_dict, mutate(ROBOT, rng), "fuzz.yaml")
        if spec is not None and k % 5 == 0:  # building the Pinocchio model is the slow part
            expect_clean(load_robot, spec)


@pytest.mark.parametrize("ext", [".yaml", ".json"])
def test_fuzz_robot_bytes(tmp_path, ext):
    rng = random.Random(7)
    data = (ROBOT_TEXT if ext == ".yaml" else json.dumps(ROBOT)).encode()
    p = tmp_path / f"r{ext}"
    for _ in range(400):
        p.write_bytes(mutate_bytes(data, rng))
        expect_clean(load_robot_spec, p)


def trajectory_doc():
    eye = [[1.0 if i == j else 0.0 for j in range(4)] for i in range(4)]
    m = models_dir()
    return {"format": "trussmp.trajectory/1", "truss": str(m / "paper_truss.json"),
            "robot": str(m / "cellular_biped.yaml"), "robot_urdf": str(m / "cellular_biped.urdf"),
            "joint_names": ["j1", "j2", "j3", "j4", "j5"], "route": [9, 16], "route_planner": "astar",
            "samples": [{"t": float(k), "q": [0.1 * k] * 5, "stance": "A", "stance_node": 9, "base_pose": eye}
                        for k in range(3)],
            "swings": [{"index": 1, "stance": "A", "holding_node": 9, "from_node": None, "to_node": 16,
                        "t_start": 0.0, "t_end": 2.0}],
            "grips": [{"node": 9, "gripper": "A", "approach": [0, 0, 1], "t": 0.0}]}


def test_fuzz_trajectory_structure(paper):
    from trussmp.motion.trajectory import check_nodes, trajectory_from_dict

    rng = random.Random(13)
    base = trajectory_doc()
    assert len(trajectory_from_dict(copy.deepcopy(base), "t.json")) == 3
    for _ in range(1000):
        traj = expect_clean(trajectory_from_dict, mutate(base, rng), "t.json")
        if traj is not None:
            expect_clean(check_nodes, traj, paper)


def test_valid_files_still_load():
    """The fuzz seeds are valid: the mutations, not the base files, are what fail."""
    assert truss_from_dict(copy.deepcopy(PAPER)).n_nodes == 24
    assert robot_spec_from_dict(copy.deepcopy(ROBOT)).name == "cellular_biped"
    assert Path(models_dir() / "cellular_biped.yaml").is_file()
