"""Map one function over a list of instances: serially, on worker processes, or on a Dask cluster.

``run_sweep(fn, instances, workers=1, dask=None)`` returns ``[fn(x) for x in instances]``
in instance order whichever way it runs, so a seeded sweep gives the same results
serially, with ``workers=N`` processes (``concurrent.futures.ProcessPoolExecutor``) and
on a Dask cluster (``dask="tcp://host:8786"`` or a ``distributed.Client``; optional
dependency, the ``dask`` extra). Every instance must carry its own seed: nothing in
the result may depend on which worker ran it or when.

``fn`` and the instances must be picklable (a module-level function; Dask's
cloudpickle also takes functions of a script's ``__main__``). Worker processes keep
their module state between instances, so an instance function may cache a graph it
builds (see ``worker_cache``).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Hashable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any, TypeVar

from .errors import OptionError

log = logging.getLogger(__name__)

T = TypeVar("T")
R = TypeVar("R")

_CACHE: dict[Hashable, Any] = {}


def worker_cache(key: Hashable, build: Callable[[], R]) -> R:
    """``build()`` once per process for ``key`` (e.g. a step graph every instance of a sweep shares)."""
    if key not in _CACHE:
        _CACHE[key] = build()
    return _CACHE[key]


def check_workers(workers: int) -> int:
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise OptionError(f"workers: expected a positive integer, got {workers!r}")
    return workers


def run_sweep(fn: Callable[[T], R], instances: Sequence[T], workers: int = 1, dask: Any = None,
              chunksize: int | None = None) -> list[R]:
    """``[fn(x) for x in instances]``, serially, on ``workers`` processes, or on a Dask cluster.

    ``dask``: a scheduler address (str) or a ``distributed.Client``; it takes precedence
    over ``workers``. ``chunksize`` (process pool only): instances sent to a worker at a
    time; by default about sixteen chunks per worker, so that instances of unequal cost (a
    sweep ordered by problem size) still share out evenly at the end.
    """
    items = list(instances)
    check_workers(workers)
    if dask is not None:
        return _run_dask(fn, items, dask)
    if workers == 1 or len(items) <= 1:
        return [fn(x) for x in items]
    if chunksize is None:
        chunksize = max(1, len(items) // (16 * workers))
    log.info("sweep: %d instances on %d worker processes", len(items), workers)
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(fn, items, chunksize=chunksize))


def _run_dask(fn: Callable[[T], R], items: list[T], dask: Any) -> list[R]:
    try:
        from distributed import Client
    except ImportError as exc:  # the optional extra is missing
        raise OptionError("dask: needs the 'dask' extra (pip install 'trussmp[dask]')") from exc
    own = isinstance(dask, str)
    client = Client(dask) if own else dask
    if not isinstance(client, Client):
        raise OptionError(f"dask: expected a scheduler address or a distributed.Client, got {type(dask).__name__}")
    try:
        log.info("sweep: %d instances on Dask at %s", len(items), getattr(client.scheduler, "address", "?"))
        futures = client.map(fn, items, pure=False)
        return client.gather(futures)  # a list in the order of ``items``
    finally:
        if own:
            client.close()
