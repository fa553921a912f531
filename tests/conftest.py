import numpy as np
import pytest

from trussmp import build_step_graph, load_truss


@pytest.fixture(scope="session")
def paper():
    return load_truss("paper")


@pytest.fixture(scope="session")
def robot():
    """The default cellular biped (models/cellular_biped.yaml)."""
    from trussmp.robot import load_robot

    return load_robot("default")


@pytest.fixture(scope="session")
def paper_graph(paper):
    return build_step_graph(paper, 0.0, 1.41)


def assert_valid_route(graph, nodes, start, goal):
    """Every route is a chain of valid steps: no repeats, no blocked node."""
    assert nodes[0] == start and nodes[-1] == goal
    assert len(set(nodes)) == len(nodes), f"repeated node in {nodes}"
    idx = graph.truss.indices(nodes)
    assert np.all(graph.usable[idx]), f"unusable node in {nodes}"
    for a, b in zip(idx, idx[1:]):
        assert graph.has_step(int(a), int(b)), f"{nodes}: no step between indices {a} and {b}"
