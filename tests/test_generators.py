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
