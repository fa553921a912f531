import numpy as np
import pytest
from conftest import assert_valid_route
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from route_cases import blocked_queries

from trussmp import OptionError, Status, build_step_graph, plan_route, triangular_prism
from trussmp.routing import make_query
from trussmp.routing.gsa import GSAOptions, gsa, masses


def test_paper_route(paper_graph):
    r = plan_route(paper_graph, 9, 21, "gsa", rng=0)
    assert r.status is Status.FOUND
    assert_valid_route(paper_graph, r.nodes, 9, 21)
    assert r.iterations == len(r.history) == 10
    assert r.length * 1000 == pytest.approx(4509.90, abs=0.01)


def test_determinism(paper_graph):
    a = plan_route(paper_graph, 9, 21, "gsa", options=GSAOptions(key_weight=4.0), rng=3)
    b = plan_route(paper_graph, 9, 21, "gsa", options=GSAOptions(key_weight=4.0), rng=3)
    assert a.nodes == b.nodes and a.history == b.history


def test_masses_eq15():
    fit = np.array([4.0, 5.0, 6.0])
    m = masses(fit, "standard")
    assert m == pytest.approx([2 / 3, 1 / 3, 0.0])  # (fit - worst) / (best - worst), normalised
    p = masses(fit, "printed")
    assert p.sum() == pytest.approx(1.0) and p[2] > p[0]  # printed: heavier for worse routes
    assert masses(np.array([3.0, 3.0]), "standard") == pytest.approx([0.5, 0.5])
    assert masses(np.array([3.0, np.inf]), "standard") == pytest.approx([1.0, 0.0])


@pytest.mark.parametrize("kw, name", [({"agents": 0}, "agents"), ({"iterations": 0}, "iterations"),
                                      ({"g0": -1}, "g0"), ({"decay": -1}, "decay"),
                                      ({"key_weight": -1}, "key_weight"), ({"mass_rule": "x"}, "mass_rule"),
                                      ({"eps": 0}, "eps")])
def test_option_errors_name_the_option(kw, name):
    with pytest.raises(OptionError, match=f"^{name}:"):
        GSAOptions(**kw)


def test_time_limit(fake_clock):
    """The limit (50 clock readings of 1 ms) stops the run early, the same way on any machine."""
    t = triangular_prism(12, 12, 4)
    g = build_step_graph(t, 0.0, 1.41)
    runs = [plan_route(g, 1, t.n_nodes, "gsa", options=GSAOptions(agents=20, iterations=2000), rng=0,
                       time_limit=0.05) for _ in range(2)]
    r = runs[0]
    assert r.status is Status.FOUND and r.message.startswith("time limit") and r.extra["time_limit_reached"]
    assert 1 <= r.iterations < 2000 and len(r.history) == r.iterations
    assert_valid_route(g, r.nodes, 1, t.n_nodes)
    assert runs[1].nodes == r.nodes and runs[1].iterations == r.iterations  # a count of checks, not seconds


def test_unreachable_when_called_directly():
    t = triangular_prism(3, 3, 1)
    g = build_step_graph(t.with_blocked({2, 6, 10, 14}), 0.0, 1.0)
    r = gsa(make_query(g, 1, 4), GSAOptions(), np.random.default_rng(0))
    assert r.status is Status.NO_ROUTE


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(blocked_queries(), st.integers(0, 2**31), st.sampled_from(["length", "turns"]))
def test_valid_and_complete(q, seed, objective):
    g, s, e = q
    exact = plan_route(g, s, e, "astar", objective=objective)
    r = plan_route(g, s, e, "gsa", options=GSAOptions(agents=4, iterations=3), rng=seed, objective=objective)
    assert r.status is exact.status
    if exact.status is Status.FOUND:  # the decoder backtracks, so every agent reaches the goal when A* does
        assert r.status is Status.FOUND
        assert_valid_route(g, r.nodes, s, e)
        assert r.cost >= exact.cost - 1e-9
        assert len(r.history) == r.iterations == 3
    else:
        assert exact.status is Status.NO_ROUTE
        assert r.status is Status.NO_ROUTE and r.nodes == [] and r.iterations == 0
