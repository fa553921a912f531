import json

import numpy as np
import pytest

from trussmp import Box, Cylinder, Sphere, Truss, TrussFileError, TrussmpError, load_truss, save_truss
from trussmp.truss import truss_from_dict, truss_to_dict

PAPER_Y_ROW = 995.21


def base_doc(**over):
    d = {"format": "trussmp.truss/1", "name": "t", "units": "mm",
         "nodes": [{"id": 1, "xyz": [0, 0, 0]}, {"id": 2, "xyz": [1000, 0, 0]}, {"id": 3, "xyz": [0, 1000, 0]}],
         "struts": [[1, 2], [2, 3]], "node_radius": 40, "strut_radius": 15, "obstacles": [], "blocked_nodes": []}
    d.update(over)
    return d


def write(tmp_path, doc, name="t.json"):
    p = tmp_path / name
    p.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return p


def test_paper_counts(paper, paper_graph):
    assert paper.n_nodes == 24 and paper.n_struts == 55
    assert paper_graph.n_steps == 107
    assert sorted(paper.node_ids.tolist()) == list(range(1, 25))
    # node 6's misprint corrected
    assert paper.xyz[paper.index(6), 1] * 1000 == pytest.approx(PAPER_Y_ROW)
    lengths = np.round(paper.strut_lengths() * 1000, 1)
    assert set(lengths.tolist()) == {705.1, 991.4, 995.2}


def test_units_are_si(paper):
    assert paper.xyz.max() == pytest.approx(3.48324)
    assert paper.node_radius == pytest.approx(0.04)


def test_round_trip_exact(tmp_path, paper):
    p = save_truss(paper, tmp_path / "copy.json")
    again = load_truss(p)
    assert np.array_equal(again.xyz, paper.xyz)
    assert np.array_equal(again.struts, paper.struts)
    assert again.node_radius == paper.node_radius and again.units == "mm"
    assert json.loads(p.read_text()) == truss_to_dict(again)


def test_round_trip_with_obstacles_and_blocked(tmp_path):
    doc = base_doc(obstacles=[
        {"name": "b", "type": "box", "center": [500.1, 3.3, 7], "size": [10, 20, 30], "rpy_deg": [0, 0, 30]},
        {"name": "s", "type": "sphere", "center": [1, 2, 3], "radius": 0.7},
        {"name": "c", "type": "cylinder", "start": [0, 0, 0], "end": [0, 0, 99.9], "radius": 3.3},
    ], blocked_nodes=[3])
    t = load_truss(write(tmp_path, doc))
    assert t.blocked_nodes == {3}
    assert [type(o) for o in t.obstacles] == [Box, Sphere, Cylinder]
    t2 = load_truss(save_truss(t, tmp_path / "b.json"))
    assert json.loads((tmp_path / "b.json").read_text()) == truss_to_dict(t2)
    for a, b in zip(t.obstacles, t2.obstacles):
        assert a.to_json(1.0) == b.to_json(1.0)


def test_mesh_obstacle(tmp_path):
    import trimesh

    trimesh.creation.box(extents=[100, 100, 100]).export(tmp_path / "cube.stl")
    doc = base_doc(obstacles=[{"name": "m", "type": "mesh", "file": "cube.stl"}])
    t = load_truss(write(tmp_path, doc))
    ob = t.obstacles[0]
    assert ob.contains(np.array([[0.0, 0, 0], [0.2, 0, 0]])).tolist() == [True, False]
    assert np.allclose(ob.aabb()[1], [0.05, 0.05, 0.05])


BAD = [
    ("{not json", "malformed JSON"),
    (base_doc(format="other/1"), "format: unknown format"),
    ({k: v for k, v in base_doc().items() if k != "format"}, "format: missing"),
    (base_doc(units="inch"), "units: unknown units"),
    ({k: v for k, v in base_doc().items() if k != "units"}, "units: missing"),
    ({k: v for k, v in base_doc().items() if k != "nodes"}, "nodes: missing"),
    (base_doc(nodes=[{"id": 1}]), "nodes[0].xyz: missing"),
    (base_doc(nodes=[{"xyz": [0, 0, 0]}]), "nodes[0].id: missing"),
    (base_doc(nodes=[{"id": 1, "xyz": [0, "a", 0]}]), "expected a number"),
    (base_doc(nodes=[{"id": 1, "xyz": [0, float("nan"), 0]}]), "finite"),
    (base_doc(nodes=[{"id": 1, "xyz": [0, float("inf"), 0]}]), "finite"),
    (base_doc(nodes=[{"id": 1, "xyz": [0, 0]}]), "expected [x, y, z]"),
    (base_doc(nodes=[{"id": 1, "xyz": [0, 0, 0]}, {"id": 1, "xyz": [1, 0, 0]}], struts=[]), "duplicate node id 1"),
    (base_doc(struts=[[1, 7]]), "struts[0]: unknown node 7"),
    (base_doc(struts=[[1, 1]]), "struts[0]: zero-length strut"),
    (base_doc(nodes=[{"id": 1, "xyz": [0, 0, 0]}, {"id": 2, "xyz": [0, 0, 0]}], struts=[[1, 2]]), "zero-length"),
    (base_doc(blocked_nodes=[9]), "blocked_nodes: unknown node 9"),
    (base_doc(node_radius=-1), "node_radius"),
    (base_doc(obstacles=[{"name": "x", "type": "cone"}]), "unknown obstacle type 'cone'"),
    (base_doc(obstacles=[{"name": "x", "type": "sphere", "center": [0, 0, 0]}]), "obstacles[0].radius: missing"),
    (base_doc(obstacles=[{"name": "x", "type": "mesh", "file": "nope.stl"}]), "no such mesh file"),
    (base_doc(node_radus=40), "unknown field 'node_radus'"),
    (base_doc(obstacles=[{"name": "b", "type": "box", "center": [0, 0, 0], "size": [1, 1, 1],
                          "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}]), "unknown field 'rotation'"),
    (base_doc(nodes=[{"id": 2**70, "xyz": [0, 0, 0]}]), "64-bit range"),
    (base_doc(nodes=[{"id": 1, "xyz": [0, 1e308, 0]}], struts=[]), "check the units"),
]


@pytest.mark.parametrize("doc,message", BAD, ids=[m for _, m in BAD])
def test_bad_files(tmp_path, doc, message):
    p = write(tmp_path, doc)
    with pytest.raises(TrussFileError) as err:
        load_truss(p)
    text = str(err.value)
    assert message in text
    assert str(p) in text, "error must name the file"
    assert "\n" not in text
    assert isinstance(err.value, TrussmpError) and isinstance(err.value, ValueError)


def test_missing_file(tmp_path):
    with pytest.raises(TrussFileError, match="no such truss file"):
        load_truss(tmp_path / "absent.json")


def test_truss_from_arrays_validates():
    with pytest.raises(TrussFileError, match="duplicate node id"):
        Truss(np.array([1, 1]), np.zeros((2, 3)))
    t = truss_from_dict(base_doc())
    assert t.n_nodes == 3 and t.xyz[1, 0] == 1.0


def test_save_is_atomic(tmp_path, paper, monkeypatch):
    target = tmp_path / "x.json"
    target.write_text("old")
    import trussmp.truss as mod

    def boom(*a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(mod.json, "dumps", boom)
    with pytest.raises(RuntimeError):
        save_truss(paper, target)
    assert target.read_text() == "old"
    assert list(tmp_path.iterdir()) == [target]


def test_mesh_obstacle_survives_save_elsewhere_and_in_other_units(tmp_path):
    import trimesh

    (tmp_path / "meshes").mkdir()
    trimesh.creation.box(extents=[100, 100, 100]).export(tmp_path / "meshes" / "cube.stl")
    doc = base_doc(obstacles=[{"name": "m", "type": "mesh", "file": "meshes/cube.stl"}])
    t = load_truss(write(tmp_path, doc))
    (tmp_path / "elsewhere").mkdir()
    for units in ("mm", "m"):
        again = load_truss(save_truss(t, tmp_path / "elsewhere" / f"t_{units}.json", units=units))
        assert np.allclose(again.obstacles[0].aabb()[1], [0.05, 0.05, 0.05])
        assert np.allclose(again.xyz, t.xyz)


# ------------------------------------------------------------------ hostile input
BIG = 10**400


@pytest.mark.parametrize("doc,field", [
    (base_doc(units=["mm"]), "units"),
    (base_doc(units={"mm": 1}), "units"),
    (base_doc(obstacles=[{"name": "b", "type": ["box"], "center": [0, 0, 0], "size": [1, 1, 1]}]),
     "obstacles[0].type"),
    (base_doc(obstacles=[{"name": "m", "type": "mesh", "file": "x.stl", "units": ["m"]}]), "obstacles[0].units"),
    (base_doc(nodes=[{"id": 1, "xyz": [BIG, 0, 0]}], struts=[]), "nodes[0].xyz (node 1)"),
    (base_doc(nodes=[{"id": BIG, "xyz": [0, 0, 0]}], struts=[]), "nodes[0].id"),
    (base_doc(node_radius=BIG), "node_radius"),
    (base_doc(strut_radius=-BIG), "strut_radius"),
    (base_doc(node_radius=1e300), "node_radius"),
    (base_doc(obstacles=[{"name": "b", "type": "box", "center": [0, 0, 0], "size": [BIG, 1, 1]}]),
     "obstacles[0].size"),
    (base_doc(obstacles=[{"name": "s", "type": "sphere", "center": [0, 0, 0], "radius": BIG}]),
     "obstacles[0].radius"),
    (base_doc(obstacles=[{"name": "s", "type": "sphere", "center": [0, 0, 0], "radius": True}]),
     "obstacles[0].radius"),
    (base_doc(obstacles=[{"name": "m", "type": "mesh", "file": "a\x00b.stl"}]), "obstacles[0].file"),
    (base_doc(obstacles=[{"name": "m", "type": "mesh", "file": "x" * 5000 + ".stl"}]), "obstacles[0].file"),
    (base_doc(name="n" * 100_000, format="other"), "format"),
    (base_doc(format="f" * 100_000), "format"),
    (base_doc(**{"z" * 100_000: 1}), "unknown field"),
])
def test_hostile_values_name_the_field_briefly(tmp_path, doc, field):
    with pytest.raises(TrussFileError) as err:
        load_truss(write(tmp_path, doc))
    msg = str(err.value)
    assert field in msg and "\n" not in msg and len(msg) < 300, msg[:400]


@pytest.mark.parametrize("text,words", [
    ('{"format": "trussmp.truss/1", "units": "mm", "node_radius": ' + "9" * 5000 + "}",
     "more than 4300 digits"),
    ("[" * 100_000 + "]" * 100_000, "nested deeper than 64"),
    ('{"a": ' * 3000 + "1" + "}" * 3000, "nested deeper than 64"),
    ("[" * 40 + " " * (1 << 20) + "[" * 40 + "]" * 80, "nested deeper than 64 levels at line 1 column 1048641"),
    ('{"name": "\\udcff"}', "surrogate"),
])
def test_hostile_text(tmp_path, text, words):
    with pytest.raises(TrussFileError) as err:
        load_truss(write(tmp_path, text))
    msg = str(err.value)
    assert words in msg and "t.json" in msg and len(msg) < 300, msg[:400]


def test_invalid_utf8_and_oversized(tmp_path, monkeypatch):
    p = tmp_path / "t.json"
    p.write_bytes(json.dumps(base_doc()).encode()[:40] + b"\xff\xfe" + b"}")
    with pytest.raises(TrussFileError, match=r"t.json: not UTF-8 text \(invalid byte at line 1"):
        load_truss(p)
    import trussmp.safe_input as si

    p.write_text(json.dumps(base_doc()))
    monkeypatch.setattr(si, "MAX_BYTES", 100)
    with pytest.raises(TrussFileError, match="larger than 100 bytes"):
        load_truss(p)
    with pytest.raises(TrussFileError, match="is a folder"):
        load_truss(tmp_path)


def test_short_cuts_any_value():
    from trussmp.safe_input import short

    text = short("x" * 10_000)
    assert len(text) <= 40 and text.startswith("'xxx") and "..." in text
    assert short(10**5000) == "<integer of over 4000 digits>"
    assert short(10**400) == "<integer of 401 digits>"
    deep: list = []
    for _ in range(100_000):
        deep = [deep]
    assert len(short(deep)) <= 40
    assert len(short([10**5000, {"a": "b" * 10_000}])) <= 40
    assert short("a\x00b") == "'a\\x00b'"
