r"""Leaving the ``rfggd`` process promptly once a command is done.

A finished ``rfggd run`` holds numba's typing registries, matplotlib's font and artist
machinery, pydantic's schemas and dozens of modules. The interpreter's shutdown takes them apart
one object at a time (module teardown, the final garbage collection), and on this project's
commands that took 0.5–0.7 s: a quarter of ``rfggd run configs/car.yaml``, spent after every
file was already written.

:func:`exit_process` leaves without that teardown, and keeps what a normal exit promises:

1. every ``atexit`` handler runs (last registered first, as at a normal exit): temporary
   directories are removed, ``logging`` is flushed, multiprocessing children are joined;
2. ``sys.stdout`` and ``sys.stderr`` are flushed (a reader that closed the pipe early, e.g.
   ``| head``, loses nothing it asked for: the output it did not read is dropped, as with
   Python's own exit);
3. the process exits with the command's status (``SystemExit.code``: None is 0, an int is
   itself, anything else is printed to stderr and gives 1, as Python does).

Only the freeing of memory the operating system reclaims anyway is skipped. When another
non-daemon thread is still alive, a normal exit would wait for it; then :func:`exit_process`
exits normally too (raises ``SystemExit``), so no thread loses work.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import sys
import threading
from typing import NoReturn


def status_of(code: object) -> int:
    """The exit status Python gives ``SystemExit(code)`` (printing a non-int ``code``)."""
    if code is None:
        return 0
    if isinstance(code, int):
        return int(code)
    print(code, file=sys.stderr)
    return 1


def other_threads_alive() -> bool:
    """Whether a non-daemon thread other than the main thread is still running."""
    main = threading.main_thread()
    return any(t is not main and t.is_alive() and not t.daemon for t in threading.enumerate())


def exit_process(code: object) -> NoReturn:
    """Exit with the status of ``SystemExit(code)``: atexit handlers and flushed standard
    streams, without the interpreter's teardown (module docstring)."""
    if other_threads_alive():
        raise SystemExit(code)
    status = status_of(code)
    atexit._run_exitfuncs()  # CPython's own exit sequence, run by hand
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):  # a closed pipe: nothing to deliver
            stream.flush()
    os._exit(status)


__all__ = ["exit_process", "other_threads_alive", "status_of"]
