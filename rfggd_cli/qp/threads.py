"""How many threads the compiled kernel's large batches may use in this process.

Local Dask workers share the machine's cores (:mod:`rfggd_cli.cluster`): two workers with two
threads each on two cores took 2.4 s for what one thread each did in 1.7 s. The limit is set in
the process that starts the cluster and handed to its (spawned) workers in the environment
variable ``RFGGD_KERNEL_THREADS``, read here at import; it is kept here, apart from
:mod:`rfggd_cli.qp._kernels`, so that setting it loads no numba.
"""

from __future__ import annotations

import os

ENV = "RFGGD_KERNEL_THREADS"  # a worker's limit, set by the process that starts the cluster


def _from_environment() -> int | None:
    """The limit ``RFGGD_KERNEL_THREADS`` gives this process (None: unset or not a count)."""
    text = os.environ.get(ENV, "")
    return int(text) if text.isdigit() and int(text) > 0 else None


_LIMIT: int | None = _from_environment()  # threads of a large batch (None: one per core)


def limit_threads(n: int | None) -> int | None:
    """Run batches on at most ``n`` threads in this process (and in processes forked from it
    while the limit holds); ``n`` = 1 solves serially, None lifts the limit. Returns the
    previous limit."""
    global _LIMIT
    previous, _LIMIT = _LIMIT, n
    return previous


def thread_limit() -> int | None:
    """The limit :func:`limit_threads` set (None: none)."""
    return _LIMIT


__all__ = ["ENV", "limit_threads", "thread_limit"]
