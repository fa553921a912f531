import math

import networkx as nx
import numpy as np
import pytest
from conftest import assert_valid_route
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra as scipy_dijkstra

from trussmp import (
    Objective,
    OptionError,
    QueryError,
    Status,
    build_step_graph,
    plan_route,
    route_metrics,
    triangular_prism,
)


def test_paper_anchor(paper_graph):
    r = plan_route(paper_graph, 9, 21, "astar")
    assert r.status is Status.FOUND
    assert r.nodes == [9, 16, 18, 19, 21]
    assert r.length * 1000 == pytest.approx(4509.90, abs=0.01)
    assert r.extra["tied_routes"] == 2  # 9-6-18-19-21 ties exactly; Eq. 20 ranks 9-16-... first
    d = plan_route(paper_graph, 9, 21, "dijkstra")
    assert d.nodes == r.nodes and d.cost == pytest.approx(r.cost, abs=1e-12)
    assert d.expansions > r.expansions


def test_eq20_index(paper_graph):
    r = plan_route(paper_graph, 9, 21)
    z = paper_graph.truss.xyz[paper_graph.truss.indices(r.nodes), 2] * 1000
    expected = 0.1 * r.length * 1000 + 0.1 * np.std(z) + 0.1 * r.turns
    assert r.index == pytest.approx(expected)
    assert r.turns == 3


def scipy_distance(graph, s, g, unit=False):
    w = np.ones_like(graph.weights) if unit else graph.weights
    m = csr_matrix((w, graph.indices, graph.indptr), shape=(graph.n_nodes, graph.n_nodes))
    return scipy_dijkstra(m, indices=s)[g]


@st.composite
def random_query(draw):
    bx, by, lv = draw(st.integers(1, 4)), draw(st.integers(1, 4)), draw(st.integers(1, 3))
    t = triangular_prism(bx, by, lv)
    ids = t.node_ids.tolist()
    blocked = draw(st.sets(st.sampled_from(ids), max_size=len(ids) // 4))
    free = [i for i in ids if i not in blocked]
    if len(free) < 2:
        blocked = set()
        free = ids
    s = draw(st.sampled_from(free))
    g = draw(st.sampled_from([i for i in free if i != s]))
    hi = draw(st.sampled_from([0.8, 1.0, 1.41, 2.0]))
    return t.with_blocked(blocked), s, g, hi


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_query(), st.sampled_from(["length", "steps"]))
def test_astar_equals_dijkstra_and_scipy(q, objective):
    t, s, g, hi = q
    graph = build_step_graph(t, 0, hi)
    a = plan_route(graph, s, g, "astar", objective=objective)
    d = plan_route(graph, s, g, "dijkstra", objective=objective)
    ref = scipy_distance(graph, t.index(s), t.index(g), unit=objective == "steps")
    if math.isinf(ref):
        assert a.status is d.status is Status.NO_ROUTE
        return
    assert a.found and d.found
    assert a.cost == pytest.approx(ref, rel=1e-9) and d.cost == pytest.approx(ref, rel=1e-9)
    assert a.nodes == d.nodes  # equal-cost ties are broken the same way
    assert_valid_route(graph, a.nodes, s, g)


def brute_force_turns(graph, s, g, objective, cutoff=None):
    G = nx.Graph()
    G.add_edges_from(graph.edges.tolist())
    best = math.inf
    for p in nx.all_simple_paths(G, s, g, cutoff=cutoff):
        m = route_metrics(graph, p, objective)
        best = min(best, m.length + objective.turn_penalty * m.turns)
    return best


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(1, 2), st.integers(1, 2), st.integers(1, 2), st.sampled_from([0.0, 0.3, 2.0]),
       st.data())
def test_turns_against_brute_force(bx, by, lv, penalty, data):
    t = triangular_prism(bx, by, lv)
    graph = build_step_graph(t, 0, 1.0)
    ids = t.node_ids.tolist()
    s = data.draw(st.sampled_from(ids))
    g = data.draw(st.sampled_from([i for i in ids if i != s]))
    obj = Objective("turns", turn_penalty=penalty)
    si, gi = t.index(s), t.index(g)
    ref = brute_force_turns(graph, si, gi, obj)
    for planner in ("astar", "dijkstra"):
        r = plan_route(graph, s, g, planner, objective=obj)
        assert r.found
        assert r.cost == pytest.approx(ref, rel=1e-9, abs=1e-9)
        assert_valid_route(graph, r.nodes, s, g)


def test_turns_on_paper_against_brute_force(paper_graph):
    obj = Objective("turns", turn_penalty=0.5)
    t = paper_graph.truss
    for s, g in [(9, 21), (1, 13), (5, 22)]:
        ref = brute_force_turns(paper_graph, t.index(s), t.index(g), obj, cutoff=7)
        r = plan_route(paper_graph, s, g, "astar", objective=obj)
        assert r.cost == pytest.approx(ref, rel=1e-9)


def test_turn_penalty_changes_route(paper_graph):
    plain = plan_route(paper_graph, 9, 21, objective="length")
    turny = plan_route(paper_graph, 9, 21, objective=Objective("turns", turn_penalty=1.0))
    assert turny.turns <= plain.turns
    assert turny.cost <= plain.length + 1.0 * plain.turns


@pytest.mark.parametrize("start,goal,msg", [(9, 9, "same node"), (99, 21, "start node 99"),
                                            (9, 0, "goal node 0"), ("9", 21, "integers")])
def test_bad_queries(paper_graph, start, goal, msg):
    with pytest.raises(QueryError, match=msg):
        plan_route(paper_graph, start, goal)


def test_blocked_start_goal(paper):
    g = build_step_graph(paper.with_blocked({9, 21}))
    with pytest.raises(QueryError, match="start node 9 is blocked"):
        plan_route(g, 9, 20)
    with pytest.raises(QueryError, match="goal node 21 is blocked"):
        plan_route(g, 20, 21)


def test_blocked_nodes_are_avoided(paper):
    g = build_step_graph(paper.with_blocked({16, 6}))
    r = plan_route(g, 9, 21)
    assert r.found and not {16, 6} & set(r.nodes)
    assert_valid_route(g, r.nodes, 9, 21)


def test_unreachable_is_status(paper):
    ring = {10, 15, 16, 5, 6, 17, 11, 14}  # every node within 1.41 m of node 9 blocked
    g = build_step_graph(paper.with_blocked(ring))
    r = plan_route(g, 9, 21, "astar")
    assert r.status is Status.NO_ROUTE and r.nodes == [] and "no chain" in r.message


def test_unknown_planner_lists_known(paper_graph):
    with pytest.raises(OptionError, match=r"known: .*astar"):
        plan_route(paper_graph, 9, 21, "bogus")


def test_bad_objective(paper_graph):
    with pytest.raises(OptionError, match="objective"):
        plan_route(paper_graph, 9, 21, objective="fastest")


def test_result_to_dict(paper_graph):
    d = plan_route(paper_graph, 9, 21).to_dict()
    for key in ("planner", "status", "nodes", "length_m", "cost", "time_s", "index", "expansions"):
        assert key in d
    assert d["status"] == "FOUND"


def test_steps_objective_minimises_steps(paper_graph):
    r = plan_route(paper_graph, 9, 21, objective="steps")
    G = nx.Graph()
    G.add_edges_from(paper_graph.edges.tolist())
    t = paper_graph.truss
    assert r.steps == nx.shortest_path_length(G, t.index(9), t.index(21))


def test_time_limit_status(fake_clock):
    big = build_step_graph(triangular_prism(60, 60, 3))
    r = plan_route(big, 1, big.n_nodes, "dijkstra", objective="turns", time_limit=1e-4)
    # the heap searches check the limit every 4096 expansions; this query needs more than 10,000
    assert r.status is Status.TIME_LIMIT and r.nodes == []
    assert "time limit" in r.message


@pytest.mark.parametrize("objective", ["length", "steps"])
def test_many_ties_still_order_independent(objective):
    """A cubic lattice has thousands of equal corner-to-corner routes: too many to rank by Eq. 20."""
    from trussmp import cubic_lattice

    g = build_step_graph(cubic_lattice(8, 8, 8, 1.0), 0, 1.41)
    a = plan_route(g, 1, 512, "astar", objective=objective)
    d = plan_route(g, 1, 512, "dijkstra", objective=objective)
    assert a.cost == pytest.approx(21.0) and a.extra["tied_routes"] > 1000
    assert a.nodes == d.nodes
    assert_valid_route(g, a.nodes, 1, 512)


def enumerate_tied_best(graph, s, g, objective):
    """Second method for the tie ranking: every optimal route by networkx, ranked by route_metrics' Eq. 20, then ids."""
    unit = objective == "steps"
    G = nx.Graph()
    for (a, b), w in zip(graph.edges.tolist(), graph.lengths.tolist()):
        G.add_edge(a, b, weight=1.0 if unit else w)
    routes = list(nx.all_shortest_paths(G, s, g, weight="weight"))
    ids = graph.truss.node_ids
    return min(routes, key=lambda r: (round(route_metrics(graph, r).index, 6), ids[r].tolist())), len(routes)


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_query(), st.sampled_from(["length", "steps"]))
def test_tie_ranking_matches_enumeration(q, objective):
    """A* and Dijkstra (scipy distance field) return the best tied route that brute-force enumeration ranks first."""
    t, s, g, hi = q
    graph = build_step_graph(t, 0, hi)
    si, gi = t.index(s), t.index(g)
    if not graph.connected(si, gi):
        return
    best, n = enumerate_tied_best(graph, si, gi, objective)
    for planner in ("astar", "dijkstra"):
        r = plan_route(graph, s, g, planner, objective=objective)
        # networkx's float path sums can split a rounding-level tie; compare routes when it finds them all
        assert r.extra["tied_routes"] >= n
        if r.extra["tied_routes"] == n:
            assert r.nodes == t.node_ids[best].tolist()


def test_dijkstra_time_limit_is_reported():
    big = build_step_graph(triangular_prism(60, 60, 3))
    r = plan_route(big, 1, big.n_nodes, "dijkstra", time_limit=1e-6)
    assert r.status is Status.TIME_LIMIT and "time limit" in r.message


def test_search_without_ranking_finds_an_optimum(paper_graph):
    """The unranked search (used to measure what ranking costs) is optimal but may return the other tied route."""
    from trussmp.routing import make_query
    from trussmp.routing.exact import _astar_nodes

    r = _astar_nodes(make_query(paper_graph, 9, 21), "astar", True, rank_ties=False)
    assert r.length * 1000 == pytest.approx(4509.90, abs=0.01)
    assert r.nodes in ([9, 16, 18, 19, 21], [9, 6, 18, 19, 21])


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_query(), st.sampled_from(["length", "steps"]))
def test_ranking_dp_equals_listing_every_route(q, objective):
    """The bounded DP over the tie DAG and the one-by-one listing of tied routes pick the same route."""
    from trussmp.routing import ties

    t, s, g, hi = q
    graph = build_step_graph(t, 0, hi)
    if not graph.connected(t.index(s), t.index(g)):
        return
    saved = ties._ENUMERATE_MAX
    try:
        ties._ENUMERATE_MAX = 0
        dp = plan_route(graph, s, g, "astar", objective=objective)
        ties._ENUMERATE_MAX = 10**9
        listed = plan_route(graph, s, g, "astar", objective=objective)
    finally:
        ties._ENUMERATE_MAX = saved
    assert dp.nodes == listed.nodes and dp.extra == listed.extra


def enumerate_near_optimal(graph, s, g, rel=1e-9):
    """Every route within ``rel`` of the shortest length, by scipy distance fields from both ends and a
    depth-first listing over the steps that lie on such a route; ranked by route_metrics' Eq. 20, then ids."""
    ds = scipy_dijkstra(graph.csr, indices=s)
    dg = scipy_dijkstra(graph.csr, indices=g)
    best = ds[g]
    tol = rel * best
    out, stack = [], [[s]]
    while stack:
        r = stack.pop()
        u = r[-1]
        if u == g:
            out.append(r)
            continue
        a, b = graph.indptr[u], graph.indptr[u + 1]
        for v, w in zip(graph.indices[a:b].tolist(), graph.weights[a:b].tolist()):
            if abs(ds[u] + w + dg[v] - best) <= tol and ds[v] > ds[u]:
                stack.append([*r, v])
    ids = graph.truss.node_ids
    return min(out, key=lambda r: (round(route_metrics(graph, r).index, 6), ids[r].tolist())), len(out)


@pytest.mark.parametrize("bays", [20, 31])
def test_ranked_ladder_of_ties_matches_enumeration(bays):
    """Corner to corner on a two-level prism the tied routes form a ladder (one climb, anywhere along
    the diagonal): more than the listing handles, so the bounded DP ranks them; brute force agrees."""
    from trussmp.routing import ties

    g = build_step_graph(triangular_prism(bays, bays, 2), 0, 1.41)
    best, n = enumerate_near_optimal(g, 0, g.n_nodes - 1)
    assert n > ties._ENUMERATE_MAX
    for planner in ("astar", "dijkstra"):
        r = plan_route(g, 1, g.n_nodes, planner)
        assert r.extra["tied_routes"] == n
        assert r.nodes == g.truss.node_ids[best].tolist()


# --- the tie pass against the previous one (tests/ties_reference.py), route for route ---------------


@st.composite
def tied_query(draw):
    """A small truss with many equal-cost routes: a cubic lattice (unit steps, or with face diagonals)
    or a prism, some nodes blocked, a free start and goal."""
    from trussmp import cubic_lattice

    if draw(st.booleans()):
        t = cubic_lattice(draw(st.integers(2, 5)), draw(st.integers(2, 5)), draw(st.integers(1, 4)), 1.0)
        hi = draw(st.sampled_from([1.0, 1.41, 1.8]))
    else:
        t = triangular_prism(draw(st.integers(1, 8)), draw(st.integers(1, 6)), draw(st.integers(1, 3)))
        hi = draw(st.sampled_from([1.0, 1.41, 2.0]))
    ids = t.node_ids.tolist()
    s, g = draw(st.lists(st.sampled_from(ids), min_size=2, max_size=2, unique=True))
    others = [i for i in ids if i not in (s, g)]
    blocked = draw(st.sets(st.sampled_from(others), max_size=len(others) // 5)) if others else set()
    return build_step_graph(t.with_blocked(blocked), 0, hi), s, g


def _compare_with_previous_pass(graph, s, g, objective):
    """The ranked A* and Dijkstra against the previous tie pass on the same search results; returns the tie count."""
    import ties_reference
    from scipy.sparse.csgraph import dijkstra as field_of

    from trussmp.routing import make_query, ties
    from trussmp.routing.exact import _astar_nodes, _astar_search, _scipy_nodes

    query = make_query(graph, s, g, objective)
    best, dist, closed, _, _ = _astar_search(query, True, True)
    if math.isinf(best):
        return 0
    ref_route, ref_n = ties_reference._best_tied(query, dist, closed)
    ids = graph.truss.node_ids
    a = _astar_nodes(query, "astar", True)  # the parent-free drained search and the tie pass
    assert a.nodes == ids[ref_route].tolist() and a.extra["tied_routes"] == ref_n
    assert ties._best_tied(query, dist, closed) == (ref_route, ref_n)  # closed set from the flags
    field = field_of(graph.csr, directed=True, indices=query.start, unweighted=objective == "steps")
    assert ties._best_tied(query, field, None) == ties_reference._best_tied(query, field, None)
    d = _scipy_nodes(query, "dijkstra")
    assert d.nodes == a.nodes
    return ref_n


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(tied_query(), st.sampled_from(["length", "steps"]))
def test_tie_pass_returns_the_previous_pass_route(q, objective):
    graph, s, g = q
    _compare_with_previous_pass(graph, s, g, objective)


def test_tie_pass_matches_previous_on_generated_prisms():
    """Seeded random queries on generated prisms and a lattice (most with ties): same route and tie count."""
    from trussmp import cubic_lattice

    rng = np.random.default_rng(7)
    tied = total = 0
    for t in (triangular_prism(12, 12, 2), triangular_prism(8, 3, 3), triangular_prism(6, 6, 4),
              cubic_lattice(5, 5, 4, 1.0)):
        graph = build_step_graph(t, 0, 1.41)
        ids = t.node_ids
        for _ in range(25):
            s, g = rng.choice(ids, 2, replace=False).tolist()
            for objective in ("length", "steps"):
                n = _compare_with_previous_pass(graph, s, g, objective)
                total += n > 0
                tied += n > 1
    assert total == 200 and tied > 100  # the comparison ran, mostly on ties


@pytest.mark.parametrize("objective", ["length", "steps"])
def test_ranked_grid_with_ties_on_both_sides_matches_enumeration(objective):
    """Corner to corner on a unit grid, 1,680 tied routes: most DAG nodes have several routes from the
    start and to the goal, so the ranking runs its state table; brute force and the previous pass agree."""
    from trussmp import cubic_lattice

    graph = build_step_graph(cubic_lattice(4, 4, 4, 1.0), 0, 1.0)
    best, n = enumerate_tied_best(graph, 0, graph.n_nodes - 1, objective)
    assert n == 1680
    assert _compare_with_previous_pass(graph, 1, graph.n_nodes, objective) == n
    r = plan_route(graph, 1, graph.n_nodes, "astar", objective=objective)
    assert r.nodes == graph.truss.node_ids[best].tolist()


def test_parent_free_drained_search_is_the_drained_search():
    """The ranked A* keeps no parents; it closes the same nodes with the same distances, and lists them."""
    from trussmp.routing import make_query
    from trussmp.routing.exact import _astar_drain, _astar_search
    from trussmp.routing.ties import _tolerance

    graph = build_step_graph(triangular_prism(15, 15, 2), 0, 1.41)
    for s, g, objective in ((1, graph.n_nodes, "length"), (7, 300, "steps"), (250, 3, "length")):
        query = make_query(graph, s, g, objective)
        best, dist, closed, _, expansions = _astar_search(query, True, True)
        best2, dist2, closed2, (nodes, dists), expansions2 = _astar_drain(query, True, _tolerance(query))
        assert (best2, dist2, closed2, expansions2) == (best, dist, closed, expansions)
        assert sorted(nodes) == np.flatnonzero(np.frombuffer(closed, dtype=np.uint8)).tolist()
        assert dists == [dist[i] for i in nodes] and len(nodes) == expansions
