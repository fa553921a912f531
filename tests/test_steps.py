import numpy as np
import pytest
from scipy.spatial.distance import pdist, squareform

from trussmp import Box, QueryError, Sphere, build_step_graph, triangular_prism


def brute_force_steps(truss, lo, hi):
    d = squareform(pdist(truss.xyz))
    usable = ~truss.blocked_mask
    i, j = np.nonzero(np.triu((d >= lo) & (d <= hi) & (d > 0), 1))
    keep = usable[i] & usable[j]
    return {(int(a), int(b)) for a, b in zip(i[keep], j[keep])}


@pytest.mark.parametrize("lo,hi", [(0, 1.41), (0.8, 1.0), (0, 0.71), (1.0, 2.5)])
def test_steps_match_brute_force(lo, hi):
    t = triangular_prism(3, 3, 3).with_blocked({2, 7, 30})
    g = build_step_graph(t, lo, hi)
    assert {tuple(e) for e in g.edges.tolist()} == brute_force_steps(t, lo, hi)
    # CSR is symmetric and consistent with edges
    assert len(g.indices) == 2 * g.n_steps
    for k, (a, b) in enumerate(g.edges[:20]):
        assert g.has_step(int(a), int(b)) and g.has_step(int(b), int(a))
        assert g.lengths[k] == pytest.approx(np.linalg.norm(t.xyz[a] - t.xyz[b]))


def test_paper_reach_steps(paper):
    assert build_step_graph(paper, 0, 1.41).n_steps == 107
    # only struts' lengths (0.705, 0.991, 0.995) below 1.0 m
    assert build_step_graph(paper, 0, 1.0).n_steps == 55


@pytest.mark.parametrize("lo,hi,msg", [(1.0, 0.5, "greater than reach_max"), (0, 0, "reach_max"),
                                       (0, -1, "reach_max"), (-0.1, 1, "reach_min"), (0, float("nan"), "reach_max")])
def test_bad_reach(paper, lo, hi, msg):
    with pytest.raises(QueryError, match=msg):
        build_step_graph(paper, lo, hi)


def test_obstacles_cover_nodes_and_cut_steps(paper):
    n9 = paper.xyz[paper.index(9)]
    t = paper.with_obstacles([Sphere("ball", n9, 0.01)])
    g = build_step_graph(t)
    assert not g.usable[paper.index(9)]
    assert g.degree(paper.index(9)) == 0
    # a thin wall across the middle of the truss cuts every step that crosses y = 1.75 in it
    wall = Box("wall", np.array([1.0, 1.75, 0.25]), np.array([4.0, 0.02, 2.0]))
    g2 = build_step_graph(paper.with_obstacles([wall]))
    y = paper.xyz[:, 1]
    crossing = [(a, b) for a, b in g2.edges.tolist() if (y[a] - 1.75) * (y[b] - 1.75) < 0]
    assert crossing == []
    assert not g2.connected(paper.index(9), paper.index(21))


def test_without_steps(paper_graph):
    g = paper_graph.without_steps([(9, 16), (21, 19)])
    assert g.n_steps == paper_graph.n_steps - 2
    assert not g.has_step(g.truss.index(9), g.truss.index(16))
    assert (9, 16) in g.removed_steps
