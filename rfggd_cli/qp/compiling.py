"""One line on stderr before the QP kernels are compiled, the first time only.

numba compiles the dense QP kernels (:mod:`rfggd_cli.qp._kernels`) on their first call and
caches the machine code: beside the package (``__pycache__``) when that is writable, else in the
user's cache directory (numba's own fallback, ``$XDG_CACHE_HOME/numba`` or ``~/.cache/numba``;
tests/qp/test_compiling.py), or in ``NUMBA_CACHE_DIR``. A run that finds them cached starts at
once; the first one after an install compiles them, which would otherwise be silence.

What the compilation costs, in seconds of the one compiling thread with an empty cache, on a
quiet 2-core machine (``python -m bench.compile_costs`` prints the whole table; numba 0.68).
Inclusive: with what a kernel calls. numba relinks and re-optimises the callees' code at every
level of calls, so the kernels are shallow: the path of one problem is written out in the
batch kernels rather than in a function per problem (an A/B of the two layouts, interleaved,
three times: the batch part 15.6–16.8 s against 17.8–20.5 s, the rest 16.0–17.9 s against
19.1–23.5 s).

==============================================  ==============  ======
kernel (one signature each)                     before (incl.)  now
==============================================  ==============  ======
``_solve_range`` (the strictly convex batch)    36.3            14.6
``_solve_parallel`` (its ``prange`` copy)       14.4            gone
proximal point (PSD P; now ``_solve_proximal``, 8.6 (4.7 of it  16.0
compiled on demand, with its own copy of the    one ``J[:, :] =
dual method)                                    J0``)
``vjp_batch_into`` (backward)                   2.4             2.0
==============================================  ==============  ======

Before, four helpers compiled twice (a literal ``0`` argument is a signature of its own), and
every helper carried a Python wrapper that only compiled code calls. The whole warm-up
(``python -m rfggd_cli.warmup``, ``make setup``: its two parts in two processes) took 56.0 s
and takes 17.0–22.2 s; ``rfggd run configs/acc.yaml`` with an empty cache took 3.8× its warm
time (67.2 s against 16.9–18.1 s) and takes 2.0× (27.2 s against 13.4 s; 32.2 s against
16.2 s).
"""

from __future__ import annotations

import sys
from typing import Any

COMPILE_SECONDS = 20  # what the note announces (module docstring: a first run compiles ~20 s)
NOTE = f"note: compiling the QP kernels once (about {COMPILE_SECONDS} s); later runs start at once"
_said: set[str] = set()  # the notes printed in this process (each once)
_ready: dict[int, Any] = {}  # the kernels (by id) found compiled or cached in this process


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


def note_compiling(kernel: Any, note: str = NOTE) -> None:
    """Print ``note`` (:data:`NOTE`: the QP kernels') on stderr if ``kernel`` is about to be
    compiled, each note once a process. A kernel found compiled or cached is not looked at again
    (reading numba's dispatcher costs 6 µs, three times the solve of a small QP)."""
    if note in _said or _ready.get(id(kernel)) is kernel:
        return
    if is_cached(kernel):
        _ready[id(kernel)] = kernel  # held, so that its id is never another's
        return
    _said.add(note)
    print(note, file=sys.stderr, flush=True)


__all__ = ["COMPILE_SECONDS", "NOTE", "is_cached", "note_compiling"]
