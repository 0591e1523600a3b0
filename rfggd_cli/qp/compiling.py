"""One line on stderr before the QP kernels are compiled, the first time only.

numba compiles the dense QP kernels (:mod:`rfggd_cli.qp._kernels`) on their first call and
caches the machine code: beside the package (``__pycache__``) when that is writable, else in the
user's cache directory (numba's own fallback, ``$XDG_CACHE_HOME/numba`` or ``~/.cache/numba``;
tests/qp/test_compiling.py), or in ``NUMBA_CACHE_DIR``. A run that finds them cached starts at
once; the first one after an install compiles them, which would otherwise be silence.

What the compilation costs, CPU seconds of the compiling thread with an empty cache
(``python -m bench.compile_costs``; 2 cores, another job beside it, numba 0.68). Inclusive: with
what a kernel calls; numba relinks and re-optimises the callees' code at every level, so a
kernel's exclusive time grows with what lies beneath it.

==========================================  =============  ============
kernel (one signature each)                 before: incl.  now: incl.
==========================================  =============  ============
``_solve_range`` (strictly convex batch)    39.2           19.0
``_solve_parallel`` (``prange`` copy)       15.4           (gone: threads)
``_solve_proximal`` (PSD P, on demand)      in the above   7.0
``_proximal_point`` (its ``J[:, :] = J0``   9.1 (4.7)      3.9 (loops)
broadcast alone)
``vjp_batch_into`` (backward)               2.2            2.1
the whole QP warm-up                        57.8           28.8
==========================================  =============  ============

Before, ``_directions``, ``_add``, ``_certificate`` and ``verify_optimal`` compiled twice (a
literal ``0`` argument is a signature of its own), and every helper carried a Python wrapper
that only compiled code calls. ``rfggd run configs/acc.yaml`` with an empty cache: 67.2 s
before, 36.0 s now, against 16.3–18.1 s warm. ``python -m rfggd_cli.warmup`` (``make setup``)
compiles every kernel ahead, its two parts in two processes.
"""

from __future__ import annotations

import sys
from typing import Any

COMPILE_SECONDS = 20  # what the note announces (module docstring: a first run compiles ~20 s)
NOTE = f"note: compiling the QP kernels once (about {COMPILE_SECONDS} s); later runs start at once"
_said = False  # the note is printed once per process


def is_cached(kernel: Any) -> bool:
    """Whether ``kernel`` (a numba dispatcher) is compiled in this process or has compiled
    code for its current source in numba's cache. Read from numba's cache index (internals):
    True when it cannot be read, so that nothing is said rather than something wrong."""
    if getattr(kernel, "signatures", None):
        return True
    try:
        return bool(kernel._cache._cache_file._load_index())
    except Exception:  # another numba, caching off: say nothing
        return True


def note_compiling(kernel: Any) -> None:
    """Print :data:`NOTE` on stderr if ``kernel`` is about to be compiled, once a process."""
    global _said
    if _said or is_cached(kernel):
        return
    _said = True
    print(NOTE, file=sys.stderr, flush=True)


__all__ = ["COMPILE_SECONDS", "NOTE", "is_cached", "note_compiling"]
