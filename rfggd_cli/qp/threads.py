"""How many threads the compiled kernel's parallel batches may use in this process.

Local Dask workers share the machine's cores (:mod:`rfggd_cli.cluster`): two workers with two
threads each on two cores took 2.4 s for what one thread each did in 1.7 s. The limit is set in
the process that starts the cluster, where forked workers inherit it; it is kept here, apart
from :mod:`rfggd_cli.qp._kernels`, so that setting it loads no numba.
"""

from __future__ import annotations

_LIMIT: int | None = None  # threads of the parallel kernel here (None: numba's own)


def limit_threads(n: int | None) -> int | None:
    """Run batches on at most ``n`` threads in this process, and in the processes forked from
    it while the limit holds; ``n`` = 1 solves serially, None lifts the limit. Returns the
    previous limit."""
    global _LIMIT
    previous, _LIMIT = _LIMIT, n
    return previous


def thread_limit() -> int | None:
    """The limit :func:`limit_threads` set (None: none)."""
    return _LIMIT


__all__ = ["limit_threads", "thread_limit"]
