import math

import numpy as np
import pytest
from conftest import assert_valid_route
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from route_cases import blocked_queries

from trussmp import OptionError, Status, build_step_graph, plan_route, triangular_prism
from trussmp.routing import make_query
from trussmp.routing.aco import ACOOptions, aco


def test_paper_route_and_history(paper_graph):
    r = plan_route(paper_graph, 9, 21, "aco", rng=0)
    assert r.status is Status.FOUND
    assert_valid_route(paper_graph, r.nodes, 9, 21)
    assert r.iterations == 10 and len(r.history) == 10
    assert set(r.history[0]) == {"iteration", "best_cost", "mean_cost", "best_so_far"}
    assert r.history[-1]["best_so_far"] == pytest.approx(r.cost)
    assert 1 <= r.extra["first_best_iteration"] <= 10
    assert r.length * 1000 >= 4509.90 - 1e-6
    best = [h["best_so_far"] for h in r.history]
    assert all(a >= b for a, b in zip(best, best[1:]))


def test_determinism(paper_graph):
    a = plan_route(paper_graph, 9, 21, "aco", rng=7)
    b = plan_route(paper_graph, 9, 21, "aco", rng=7)
    assert a.nodes == b.nodes and a.history == b.history


def test_goal_heuristic_reaches_optimum(paper_graph):
    hits = sum(plan_route(paper_graph, 9, 21, "aco", options=ACOOptions(heuristic="goal"), rng=s).length * 1000
               < 4509.91 for s in range(10))
    assert hits >= 8


@pytest.mark.parametrize("kw, name", [({"ants": 0}, "ants"), ({"iterations": -1}, "iterations"),
                                      ({"rho": 1.5}, "rho"), ({"alpha": -1}, "alpha"), ({"beta": -0.1}, "beta"),
                                      ({"q": 0}, "q"), ({"heuristic": "x"}, "heuristic"),
                                      ({"dead_end": "x"}, "dead_end"), ({"ants": 2.5}, "ants")])
def test_option_errors_name_the_option(kw, name):
    with pytest.raises(OptionError, match=f"^{name}:"):
        ACOOptions(**kw)


def test_time_limit(fake_clock):
    """With 50 ants and a limit of 50 clock readings the run stops in its first iterations."""
    t = triangular_prism(12, 12, 4)
    g = build_step_graph(t, 0.0, 1.41)
    r = plan_route(g, 1, t.n_nodes, "aco", options=ACOOptions(ants=50, iterations=500), rng=0, time_limit=0.05)
    assert r.status in (Status.FOUND, Status.TIME_LIMIT)
    assert r.message.startswith("time limit")
    assert r.iterations < 500 and len(r.history) == r.iterations
    if r.status is Status.FOUND:
        assert_valid_route(g, r.nodes, 1, t.n_nodes)
        assert r.history[-1]["best_so_far"] == pytest.approx(r.cost)
    else:  # no ant finished before the limit
        assert r.nodes == [] and all(math.isinf(h["best_so_far"]) for h in r.history)
    again = plan_route(g, 1, t.n_nodes, "aco", options=ACOOptions(ants=50, iterations=500), rng=0, time_limit=0.05)
    assert (again.status, again.nodes, again.iterations) == (r.status, r.nodes, r.iterations)


def test_unreachable_when_called_directly():
    t = triangular_prism(3, 3, 1)
    g = build_step_graph(t.with_blocked({2, 6, 10, 14}), 0.0, 1.0)  # the x = 1 column cuts the layer in two
    q = make_query(g, 1, 4)
    assert not g.connected(q.start, q.goal)
    r = aco(q, ACOOptions(), np.random.default_rng(0))
    assert r.status is Status.NO_ROUTE and r.nodes == []
    assert plan_route(g, 1, 4, "aco").status is Status.NO_ROUTE


def test_discard_mode_and_turns(paper_graph):
    found = 0
    for seed in range(10):
        r = plan_route(paper_graph, 9, 21, "aco", options=ACOOptions(dead_end="discard"), rng=seed, objective="turns")
        assert r.objective == "turns"
        if r.status is Status.FOUND:
            found += 1
            assert_valid_route(paper_graph, r.nodes, 9, 21)
            assert r.cost == pytest.approx(r.length + 0.25 * r.turns)
        else:
            assert r.status is Status.NO_ROUTE and r.nodes == [] and r.message == "no agent reached the goal"
    assert found >= 9


def test_discard_mode_drops_ants(paper_graph):
    """With two ants and one iteration, discarded ants leave some seeds without a route; backtracking never does."""
    def n_found(dead_end):
        opts = ACOOptions(ants=2, iterations=1, dead_end=dead_end)
        return sum(plan_route(paper_graph, 9, 21, "aco", options=opts, rng=s).found for s in range(40))

    assert n_found("backtrack") == 40
    assert 20 <= n_found("discard") < 40


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(blocked_queries(), st.integers(0, 2**31))
def test_valid_and_complete(q, seed):
    g, s, e = q
    exact = plan_route(g, s, e, "astar")
    r = plan_route(g, s, e, "aco", options=ACOOptions(ants=3, iterations=3), rng=seed)
    assert r.status is exact.status
    if exact.status is Status.FOUND:  # backtracking ants reach the goal whenever A* does
        assert r.status is Status.FOUND
        assert_valid_route(g, r.nodes, s, e)
        assert r.length >= exact.length - 1e-9
        assert len(r.history) == r.iterations == 3
        assert math.isfinite(r.history[-1]["best_so_far"])
    else:
        assert exact.status is Status.NO_ROUTE
        assert r.status is Status.NO_ROUTE and r.nodes == [] and r.iterations == 0
