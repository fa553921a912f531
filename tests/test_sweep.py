"""A seeded sweep gives the same results serially, on worker processes and on a Dask cluster."""

import pytest

from trussmp import OptionError, build_step_graph, load_truss, plan_route
from trussmp.routing.fusion import FusionOptions
from trussmp.sweep import run_sweep, worker_cache


def seeded_run(instance: tuple[str, int]) -> tuple:
    """One seeded colony run on the paper truss; everything but the wall-clock time."""
    planner, seed = instance
    g = worker_cache("paper-test", lambda: build_step_graph(load_truss("paper")))
    opts = FusionOptions(ants=4, iterations=4) if planner == "fusion-aco" else None
    r = plan_route(g, 9, 21, planner, options=opts, rng=seed)
    return planner, seed, tuple(r.nodes), r.length, r.index, tuple(h["best_cost"] for h in r.history or ())


INSTANCES = [(p, s) for p in ("aco", "fusion-aco", "gsa") for s in range(4)]


@pytest.fixture(scope="module")
def serial():
    return run_sweep(seeded_run, INSTANCES)


def test_rows_in_instance_order(serial):
    assert [(r[0], r[1]) for r in serial] == INSTANCES
    # the seeds matter: a sweep that ignored them would return one route per planner
    assert len({r[2:] for r in serial}) > 3


def test_workers_give_identical_rows(serial):
    assert run_sweep(seeded_run, INSTANCES, workers=2) == serial


def test_dask_local_cluster_gives_identical_rows(serial):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as c, \
            distributed.Client(c) as client:
        assert run_sweep(seeded_run, INSTANCES, dask=client) == serial


@pytest.mark.parametrize("workers", [0, -1, 1.5, True])
def test_bad_workers(workers):
    with pytest.raises(OptionError, match="workers"):
        run_sweep(seeded_run, INSTANCES, workers=workers)
