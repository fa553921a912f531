"""Generated route queries shared by the tests of the colony planners (a helper module, not a test)."""

from hypothesis import strategies as st

from trussmp import build_step_graph, triangular_prism


@st.composite
def blocked_queries(draw):
    """A small generated truss with random blocked nodes and a free start/goal pair."""
    t = triangular_prism(draw(st.integers(1, 4)), draw(st.integers(1, 5)), draw(st.integers(1, 3)))
    ids = t.node_ids.tolist()
    start, goal = draw(st.lists(st.sampled_from(ids), min_size=2, max_size=2, unique=True))
    others = [i for i in ids if i not in (start, goal)]
    blocked = draw(st.sets(st.sampled_from(others), max_size=len(others) // 2)) if others else set()
    reach = draw(st.sampled_from([1.0, 1.41]))
    return build_step_graph(t.with_blocked(blocked), 0.0, reach), start, goal
