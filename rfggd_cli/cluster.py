"""Running pure tasks on Dask: an existing scheduler, or a local cluster of worker processes.

Used by sweeps (chunks of grid cells), Monte Carlo evaluations and method comparisons (one task
per method and seed). Tasks are pure, so a lost worker's tasks are recomputed by the scheduler:
a killed worker costs time, not results. Results are handed to ``on_result`` as each task
completes.

On Linux the local cluster's workers are **forked** from this process (Dask's
``distributed.worker.multiprocessing-method: fork``) instead of spawned: a forked worker starts
with this process's imports (the sweep, the scenario, numba, Dask) and needs none of its own,
so the cluster is ready in ~0.15–0.4 s where spawned workers took ~1.2–1.5 s on 2 cores
(``make bench``). The figure process's pipes are closed in them
(:mod:`rfggd_cli.figure_process`). A method the user's Dask configuration names is kept:
``DASK_DISTRIBUTED__WORKER__MULTIPROCESSING_METHOD=spawn`` spawns them as before; so is
spawning under a numba threading layer that a fork would hang (GNU OpenMP).
"""

from __future__ import annotations

import os
import sys
import uuid
from collections.abc import Callable, Hashable, Mapping, Sequence
from contextlib import ExitStack
from typing import Any

from rfggd_cli.errors import ConfigError
from rfggd_cli.qp import threads

START_METHOD_KEY = "distributed.worker.multiprocessing-method"


# numba threading layers that survive a fork (numba's "forksafe"); GNU OpenMP ("omp", which the
# others may select) hangs in a forked child once the parent ran a parallel region
FORK_SAFE_LAYERS = ("workqueue", "tbb", "safe", "forksafe")


def local_start_method() -> str:
    """How the local cluster starts its worker processes: the method the user's Dask
    configuration names (its YAML files or ``DASK_*`` environment, read by
    ``dask.config.collect``), or one set in this process other than Dask's default ``spawn``;
    else ``fork`` on Linux when numba's threading layer is fork-safe (this package's
    ``workqueue`` unless ``NUMBA_THREADING_LAYER`` names another), and ``spawn`` otherwise
    (macOS system libraries are not fork-safe; Windows has no fork)."""
    import dask  # Dask: only where a cluster is used

    named = dask.config.get(START_METHOD_KEY, None, config=dask.config.collect())
    if named:
        return str(named)
    current = dask.config.get(START_METHOD_KEY, "spawn")
    if current != "spawn":
        return str(current)
    layer = os.environ.get("NUMBA_THREADING_LAYER", "workqueue").lower()
    return "fork" if sys.platform == "linux" and layer in FORK_SAFE_LAYERS else "spawn"


def run_tasks(
    fn: Callable[..., Any],
    tasks: Mapping[Hashable, Sequence[Any]] | Callable[[int], Mapping[Hashable, Sequence[Any]]],
    on_result: Callable[[Hashable, Any], None],
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    name: str = "rfggd",
) -> None:
    """Submit ``fn(*args)`` for every ``key: args`` of ``tasks`` to the scheduler at
    ``scheduler`` (``tcp://host:port``) or to a local cluster of ``workers`` processes
    (started with :func:`local_start_method`), and call ``on_result(key, result)`` as each one
    completes. ``tasks`` may be a function of the cluster's worker threads (counted once
    connected), for work that is split to keep every worker busy. ConfigError if the scheduler
    is not there."""
    import dask  # Dask: only where a cluster is used
    from dask.distributed import Client, LocalCluster, as_completed

    run_id = uuid.uuid4().hex  # task keys unique across clients sharing a scheduler
    with ExitStack() as stack:
        if scheduler is not None:
            try:
                client = Client(scheduler, timeout="10s")
            except (OSError, TimeoutError) as exc:
                raise ConfigError(f"--scheduler: cannot reach {scheduler}: {exc}") from None
        else:
            # for the cluster's whole life: a worker restarted after a loss starts the same way
            stack.enter_context(dask.config.set({START_METHOD_KEY: local_start_method()}))
            # the workers share the cores: each batches on its share (inherited when forked,
            # read by numba at import when spawned)
            share = max(1, (os.cpu_count() or 1) // (workers or os.cpu_count() or 1))
            stack.callback(threads.limit_threads, threads.limit_threads(share))
            cluster = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                env={"NUMBA_NUM_THREADS": str(share)},
            )
            stack.callback(cluster.close)
            client = Client(cluster)
        with client:
            if callable(tasks):
                tasks = tasks(max(1, sum(client.nthreads().values())))
            futures = {
                client.submit(fn, *args, key=f"{name}-{i}-{run_id}", retries=3, pure=False): key
                for i, (key, args) in enumerate(tasks.items())
            }
            for future in as_completed(futures):
                on_result(futures[future], future.result())


__all__ = ["FORK_SAFE_LAYERS", "START_METHOD_KEY", "local_start_method", "run_tasks"]
