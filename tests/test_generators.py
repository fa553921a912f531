import numpy as np
import pytest

from trussmp import TrussmpError, build_step_graph, cubic_lattice, triangular_prism


def test_prism_reproduces_paper_geometry(paper):
    t = triangular_prism(2, 3, 2)
    assert t.n_nodes == 24 and t.n_struts == 55
    # Table 1 rounds the half-bay offset 497.605 mm to 497.61: match within 0.01 mm
    d = np.linalg.norm(t.xyz[:, None, :] - paper.xyz[None, :, :], axis=2)
    assert np.all(d.min(axis=1) < 1e-5) and len(set(d.argmin(axis=1).tolist())) == 24
    assert build_step_graph(t, 0, 1.41).n_steps == 107


@pytest.mark.parametrize("bx,by,lv", [(1, 1, 1), (3, 2, 3), (4, 4, 4)])
def test_prism_struts_are_members(bx, by, lv):
    t = triangular_prism(bx, by, lv)
    assert t.n_nodes == (bx + 1) * (by + 1) * lv
    lengths = np.round(t.strut_lengths() * 1000, 1)
    assert set(lengths.tolist()) <= {705.1, 991.4, 995.2}
    pairs = {tuple(sorted(p)) for p in t.struts.tolist()}
    assert len(pairs) == t.n_struts


def test_cubic_lattice():
    t = cubic_lattice(3, 4, 5, spacing=0.5)
    assert t.n_nodes == 60
    assert t.n_struts == 2 * 4 * 5 + 3 * 3 * 5 + 3 * 4 * 4
    assert np.allclose(t.strut_lengths(), 0.5)


def test_bad_generator_args():
    with pytest.raises(TrussmpError, match="levels"):
        triangular_prism(2, 2, 0)
    with pytest.raises(TrussmpError, match="spacing"):
        cubic_lattice(2, 2, 2, spacing=-1)


def _pairs(t):
    return {tuple(sorted(p)) for p in t.struts.tolist()}


def test_octet_lattice_is_fcc_nearest_neighbours():
    from trussmp.generators import octet_lattice

    t = octet_lattice(2, 3, 1, spacing=2.0)
    # corners + face centres of 2 x 3 x 1 cubes
    assert t.n_nodes == 3 * 4 * 2 + 2 * 3 * 2 + 2 * 1 * 4 + 3 * 3 * 1
    assert np.allclose(t.strut_lengths(), 2.0 / np.sqrt(2))
    assert len(_pairs(t)) == t.n_struts
    # every pair of nodes at the nearest-neighbour distance is a strut (second method: brute force)
    d = np.linalg.norm(t.xyz[:, None] - t.xyz[None], axis=2)
    near = {(int(a) + 1, int(b) + 1) for a, b in zip(*np.nonzero(np.isclose(d, np.sqrt(2)))) if a < b}
    assert near == _pairs(t)
    # an interior node of a bigger lattice has the 12 octet struts
    big = octet_lattice(2, 2, 2)
    centre = int(np.argmin(np.linalg.norm(big.xyz - 1.0, axis=1)))
    assert int((big.strut_indices == centre).sum()) == 12


@pytest.mark.parametrize("sides", [3, 4])
def test_mast(sides):
    from trussmp.generators import mast

    t = mast(5, sides=sides, width=0.8, level_height=1.2)
    assert t.n_nodes == 5 * sides
    assert t.n_struts == 5 * sides + 2 * 4 * sides  # horizontals, verticals, one diagonal per face and bay
    lengths = set(np.round(t.strut_lengths(), 6).tolist())
    assert lengths == {0.8, 1.2, round(float(np.hypot(0.8, 1.2)), 6)}
    assert len(_pairs(t)) == t.n_struts
    assert np.allclose(np.unique(t.xyz[:, 2]), 1.2 * np.arange(5))


def test_ring_segment():
    from trussmp.generators import ring_segment

    t = ring_segment(6, radius=5.0, angle_deg=60.0, width=1.0)
    assert t.n_nodes == 21 and t.n_struts == 7 * 3 + 6 * 3 + 6 * 3
    r = np.hypot(t.xyz[:, 0], t.xyz[:, 1])
    assert np.allclose(sorted(set(np.round(r, 9))), [4.5, 5.0, 5.5])
    ang = np.degrees(np.arctan2(t.xyz[:, 1], t.xyz[:, 0]))
    assert np.isclose(ang.min(), 0) and np.isclose(ang.max(), 60)
    assert len(_pairs(t)) == t.n_struts
    sec = t.xyz[:3]
    assert np.allclose(np.linalg.norm(sec - np.roll(sec, 1, axis=0), axis=1), 1.0)  # equilateral section


def test_generate_by_name_and_bad_params():
    from trussmp.generators import generate

    assert generate("mast", {"levels": "4", "sides": "3", "width": "0.9"}).n_nodes == 12
    assert generate("cubic_lattice", {"nx": 2, "ny": 2, "nz": 2}).n_nodes == 8
    for family, params, match in [("dome", {}, "family"), ("mast", {"levels": "x"}, "levels"),
                                  ("mast", {"levels": 3, "sides": 5}, "sides"), ("mast", {}, "levels"),
                                  ("mast", {"levels": 3, "height": 1}, "height"),
                                  ("ring_segment", {"bays": 3, "angle_deg": 400}, "angle_deg"),
                                  ("ring_segment", {"bays": 3, "radius": 0.2}, "radius"),
                                  ("octet_lattice", {"nx": 0, "ny": 1, "nz": 1}, "nx")]:
        with pytest.raises(TrussmpError, match=match):
            generate(family, params)


def test_cli_truss_generate_writes_a_loadable_file(tmp_path, capsys):
    from trussmp import load_truss
    from trussmp.cli import main
    from trussmp.generators import octet_lattice

    out = tmp_path / "octet.json"
    assert main(["truss", "generate", "octet_lattice", "--param", "nx=2", "--param", "ny=1", "--param", "nz=1",
                 "-o", str(out)]) == 0
    t = load_truss(out)
    ref = octet_lattice(2, 1, 1)
    assert t.n_nodes == ref.n_nodes and np.allclose(t.xyz, ref.xyz) and (t.struts == ref.struts).all()
    bad = tmp_path / "bad.json"
    assert main(["truss", "generate", "mast", "--param", "levels", "-o", str(bad)]) == 2
    assert "--param" in capsys.readouterr().err and not bad.exists()
