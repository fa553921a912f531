import numpy as np
import pytest
from conftest import assert_valid_route
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from route_cases import blocked_queries

from trussmp import OptionError, Status, build_step_graph, load_truss, plan_route, triangular_prism
from trussmp.routing import make_query
from trussmp.routing.fusion import FusionOptions, fusion_aco, prepare, schedule

OPTIMUM_MM = 4509.90


def test_paper_optimum_27_of_30(paper_graph):
    hits = 0
    for seed in range(30):
        r = plan_route(paper_graph, 9, 21, "fusion-aco", options=FusionOptions(ants=10, iterations=10), rng=seed)
        assert r.status is Status.FOUND
        assert_valid_route(paper_graph, r.nodes, 9, 21)
        assert r.iterations == len(r.history) == 10
        hits += abs(r.length * 1000 - OPTIMUM_MM) < 0.01
    assert hits >= 27


def test_extras_and_determinism(paper_graph):
    a = plan_route(paper_graph, 9, 21, "fusion-aco", rng=5)
    b = plan_route(paper_graph, 9, 21, "fusion-aco", rng=5)
    assert a.nodes == b.nodes and a.history == b.history
    assert a.extra["gsa_route"][0] == 9 and a.extra["gsa_route"][-1] == 21
    fb = a.extra["first_best_iteration"]
    assert 1 <= fb <= 10 and a.history[fb - 1]["best_cost"] == pytest.approx(a.cost)
    cv = a.extra["converged_iteration"]
    assert cv is None or 1 <= cv <= 10


@pytest.mark.parametrize("kw", [{"q_reading": "step"}, {"xi_schedule": "printed"}, {"pheromone_rule": "printed"},
                                {"mass_rule": "printed"}, {"layered": False}, {"gsa_iterations": 0},
                                {"nc_max": None}, {"x_max": 3, "z_max": 2}])
def test_readings_give_valid_routes(paper_graph, kw):
    r = plan_route(paper_graph, 9, 21, "fusion-aco", options=FusionOptions(**kw), rng=0)
    assert r.status is Status.FOUND
    assert_valid_route(paper_graph, r.nodes, 9, 21)


def test_schedules():
    assert schedule(10, 50, 0.3) == pytest.approx(0.3 + 0.7 * 0.2)  # Eq. 19
    assert schedule(60, 50, 0.3) == 1.0
    assert schedule(5, 50, 0.75, printed=True) == pytest.approx(0.75 + 0.25 * 10)  # Eq. 11 as printed exceeds 1


def test_prepare_layers_and_factors(paper_graph):
    q = make_query(paper_graph, 9, 21)
    p = prepare(q, FusionOptions())
    t = paper_graph.truss
    layers = p.layer[t.indices([9, 16, 18, 19, 21])]
    assert np.all(np.diff(layers) > 0)  # the optimum advances layer by layer
    assert np.all(p.g_factor <= 1.0) and p.g_factor[q.goal] == 1.0
    assert p.phi[q.start] == pytest.approx(0.01) and p.phi[q.goal] == pytest.approx(0.01)
    blocked = build_step_graph(t.with_blocked({16, 18}), 0.0, 1.41)
    pb = prepare(make_query(blocked, 9, 21), FusionOptions())
    assert pb.g_factor[q.start] < p.g_factor[q.start]  # blocked nodes in the window lower G (Eqs. 4-6)


def test_goal_behind_obstacle_wall():
    """A wall of blocked nodes across the main direction leaves the window empty; widening still finds a way."""
    t = triangular_prism(4, 6, 2)
    ids = t.node_ids.reshape(2, 7, 5)
    wall = set(ids[:, 3, :4].ravel().tolist())  # the middle row, except one gap at x = 4
    g = build_step_graph(t.with_blocked(wall), 0.0, 1.0)
    exact = plan_route(g, int(ids[0, 0, 0]), int(ids[0, 6, 0]), "astar")
    r = plan_route(g, int(ids[0, 0, 0]), int(ids[0, 6, 0]), "fusion-aco", rng=0)
    assert exact.status is Status.FOUND and r.status is Status.FOUND
    assert_valid_route(g, r.nodes, int(ids[0, 0, 0]), int(ids[0, 6, 0]))


@pytest.mark.parametrize("kw, name", [({"ants": 0}, "ants"), ({"iterations": 0}, "iterations"),
                                      ({"rho0": -0.1}, "rho0"), ({"rho0": 1.1}, "rho0"), ({"alpha": -1}, "alpha"),
                                      ({"beta": -1}, "beta"), ({"xi0": 2}, "xi0"), ({"x_max": 0}, "x_max"),
                                      ({"z_max": 0.5}, "z_max"), ({"tau0": 0}, "tau0"), ({"nc_max": 0}, "nc_max"),
                                      ({"epsilon": 0}, "epsilon"), ({"layer_thickness": -1}, "layer_thickness"),
                                      ({"grid": 0}, "grid"), ({"gsa_iterations": -1}, "gsa_iterations"),
                                      ({"q_reading": "x"}, "q_reading"), ({"xi_schedule": "x"}, "xi_schedule"),
                                      ({"pheromone_rule": "x"}, "pheromone_rule"), ({"layered": 1}, "layered")])
def test_option_errors_name_the_option(kw, name):
    with pytest.raises(OptionError, match=f"^{name}:"):
        FusionOptions(**kw)


def test_time_limit(fake_clock):
    t = triangular_prism(12, 12, 4)
    g = build_step_graph(t, 0.0, 1.41)
    r = plan_route(g, 1, t.n_nodes, "fusion-aco", options=FusionOptions(ants=50, iterations=2000), rng=0,
                   time_limit=0.1)
    assert r.status in (Status.FOUND, Status.TIME_LIMIT) and r.message.startswith("time limit")
    assert r.iterations < 2000 and len(r.history) == r.iterations
    if r.status is Status.FOUND:
        assert_valid_route(g, r.nodes, 1, t.n_nodes)
    else:  # neither GSA nor any ant finished before the limit
        assert r.nodes == [] and r.extra["gsa_route"] is None


def test_unreachable_when_called_directly():
    t = triangular_prism(3, 3, 1)
    g = build_step_graph(t.with_blocked({2, 6, 10, 14}), 0.0, 1.0)
    r = fusion_aco(make_query(g, 1, 4), FusionOptions(), np.random.default_rng(0))
    assert r.status is Status.NO_ROUTE and r.iterations == 0


def test_paper_truss_other_pairs():
    g = build_step_graph(load_truss("paper"), 0.0, 1.41)
    for s, e in [(21, 9), (1, 24), (13, 4)]:
        r = plan_route(g, s, e, "fusion-aco", rng=0)
        assert r.status is Status.FOUND
        assert_valid_route(g, r.nodes, s, e)
        assert r.length >= plan_route(g, s, e).length - 1e-9


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(blocked_queries(), st.integers(0, 2**31), st.sampled_from(["length", "turns", "steps"]))
def test_valid_and_complete(q, seed, objective):
    g, s, e = q
    exact = plan_route(g, s, e, "astar", objective=objective)
    r = plan_route(g, s, e, "fusion-aco", options=FusionOptions(ants=3, iterations=3, gsa_iterations=2), rng=seed,
                   objective=objective)
    assert r.status is exact.status
    if exact.status is Status.FOUND:  # the ants backtrack, so they reach the goal whenever A* does
        assert r.status is Status.FOUND
        assert_valid_route(g, r.nodes, s, e)
        assert r.cost >= exact.cost - 1e-9
        assert len(r.history) == r.iterations == 3
    else:
        assert exact.status is Status.NO_ROUTE
        assert r.status is Status.NO_ROUTE and r.nodes == [] and r.iterations == 0


def test_time_limit_during_gsa_returns_its_route(fake_clock):
    t = triangular_prism(12, 12, 4)
    g = build_step_graph(t, 0.0, 1.41)
    r = plan_route(g, 1, t.n_nodes, "fusion-aco", options=FusionOptions(gsa_agents=20, gsa_iterations=100000),
                   rng=0, time_limit=0.05)
    assert r.status is Status.FOUND and r.iterations == 0 and r.history == []
    assert r.nodes == r.extra["gsa_route"]
    assert_valid_route(g, r.nodes, 1, t.n_nodes)
