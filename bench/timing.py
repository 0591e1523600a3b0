"""Timing helpers of the benchmarks: medians of repeated calls, and of alternating blocks."""

from __future__ import annotations

import statistics
import time


def _median_time(fn, repeats: int) -> float:
    """The median wall time of ``repeats`` calls of ``fn`` (after one untimed call)."""
    fn()
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts)


def _interleaved_medians(a, b, *, rounds: int, calls: tuple[int, int]) -> tuple[float, float]:
    """Median call times of ``a`` and ``b``, measured in alternating blocks of ``calls`` calls
    each, so that a change of the machine's load between them moves both (their ratio is what
    a row reports)."""
    a(), b()
    times: tuple[list[float], list[float]] = ([], [])
    for _ in range(rounds):
        for fn, n, out in ((a, calls[0], times[0]), (b, calls[1], times[1])):
            for _ in range(n):
                t = time.perf_counter()
                fn()
                out.append(time.perf_counter() - t)
    return statistics.median(times[0]), statistics.median(times[1])
