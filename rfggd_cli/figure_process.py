r"""Figures drawn by a child process that imported matplotlib while the command computed.

A fresh ``rfggd run`` spends ~0.45 s importing matplotlib and the figure modules, which need
nothing the computation produces. On a machine with a second core that time can overlap the
computation: the command forks a **figure process** before it starts computing. The child
imports :mod:`rfggd_cli.plots` at once, then waits. The figures are drawn in waves, by the code
in-process drawing runs (:func:`rfggd_cli.plots.families.redraw_ready`): once the trajectory and
iteration CSVs of a run are written, :meth:`FigureProcess.early` hands the child the directory,
the metrics and the artifacts still to come (``pending``: the companion heatmap, Monte Carlo
tables), and it draws the figures that read none of them while the command computes the rest;
:meth:`FigureProcess.final` (at :func:`rfggd_cli.rundir.finish_directory`) asks for the others,
and the child answers with every path it wrote, in table order, and what they drew
(:func:`rfggd_cli.figure_records.drawn_records`), and exits.

Who draws is explicit: the command starts a figure process with :func:`drawing_in_child` and
hands it to its job as the job's figure drawer (:class:`rfggd_cli.rundir.FigureDrawer`); a job
given none draws in its own process (:data:`IN_PROCESS`).

The child is only an accelerator; the figures and every message are those of in-process
drawing:

* it is started only where ``fork`` is safe and pays: on Linux, from a process with no other
  thread (before progress bars, numba's or Dask's threads exist) that has not imported
  matplotlib yet; otherwise :func:`drawing_in_child` yields None and figures are drawn here;
* whatever the child does not answer with figures (it failed, was killed, or could not
  read the directory) is drawn in-process, which raises the error in-process drawing raises;
* it ignores SIGINT (Ctrl-C interrupts the command, which then closes the child) and exits
  when the command ends without asking for figures, or dies (its request pipe closes);
* the command writes ``metrics.json`` only after the figures are drawn, as before, so a child
  that outlives a killed command never makes a directory look complete;
* a process forked from the command later (a local Dask worker, :mod:`rfggd_cli.cluster`)
  closes its copies of the command's pipe ends at once (:func:`_forget_in_forked_child`): the
  command stays the only writer of the request pipe, so the child still sees its end when the
  command dies, and a worker never kills or talks to the figure process (the live figure
  processes are kept in ``_LIVE`` for that, and only for that).

Messages are pickles behind their 8-byte length, over two pipes; both ends are this package's
own processes. Measured on ``rfggd run configs/car.yaml`` (2 cores): the child's import and the
first wave overlap the computation; the command waits ~0.5 s for the figures after its last CSV
where in-process drawing took ~1.0 s (matplotlib's import and three figures).
"""

from __future__ import annotations

import os
import pickle
import signal
import sys
import threading
import weakref
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import Any, NoReturn

from rfggd_cli.figure_records import adopt_drawn, drawn_records

# the figure processes of this process, closed in a process forked from it (module docstring)
_LIVE: weakref.WeakSet[FigureProcess] = weakref.WeakSet()


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view) :]


def _read_exactly(fd: int, size: int) -> bytes | None:
    """``size`` bytes, or None at the end of the pipe (or when it ends before them)."""
    chunks, left = [], size
    while left:
        chunk = os.read(fd, min(left, 1 << 20))
        if not chunk:
            return None
        chunks.append(chunk)
        left -= len(chunk)
    return b"".join(chunks)


def _send(fd: int, message: Any) -> None:
    """One message: its pickle's length (8 bytes, big-endian), then the pickle."""
    data = pickle.dumps(message)
    _write_all(fd, len(data).to_bytes(8, "big") + data)


def _receive(fd: int) -> Any | None:
    """The next message, or None when the pipe ended (the sender closed it, or died)."""
    header = _read_exactly(fd, 8)
    data = None if header is None else _read_exactly(fd, int.from_bytes(header, "big"))
    return None if data is None else pickle.loads(data)


def can_fork() -> bool:
    """Whether a figure process may be forked here: Linux, no other live thread."""
    return sys.platform == "linux" and hasattr(os, "fork") and threading.active_count() == 1


class InProcessFigures:
    """Figures drawn in this process, all at the end (:func:`rfggd_cli.plots.families`)."""

    def early(self, run_dir: Path, metrics: Mapping[str, Any], pending: Sequence[str]) -> None:
        """Nothing yet: every figure is drawn by :meth:`final`."""

    def final(self, run_dir: Path, metrics: Mapping[str, Any]) -> list[Path]:
        from rfggd_cli.plots.families import redraw  # matplotlib: only where figures are drawn

        return redraw(run_dir, metrics)


IN_PROCESS = InProcessFigures()


class FigureProcess:
    """A forked child that imports the figure modules now and draws one directory later."""

    def __init__(self, pid: int, request: int, answer: int) -> None:
        self.pid = pid
        self._request: int | None = request  # written by this process, read by the child
        self._answer: int | None = answer  # written by the child, read by this process

    @classmethod
    def start(cls) -> FigureProcess | None:
        """Fork the child (None where :func:`can_fork` says no)."""
        if not can_fork():
            return None
        for stream in (sys.stdout, sys.stderr):  # or the child would inherit buffered output
            stream.flush()
        request_r, request_w = os.pipe()
        answer_r, answer_w = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child: never returns into the command
            try:
                os.close(request_w)
                os.close(answer_r)
                _serve(request_r, answer_w)
            finally:
                os._exit(1)
        os.close(request_r)
        os.close(answer_w)
        process = cls(pid, request_w, answer_r)
        _LIVE.add(process)
        return process

    def early(self, run_dir: Path, metrics: Mapping[str, Any], pending: Sequence[str]) -> None:
        """Let the child draw now the figures of ``run_dir`` that read none of ``pending``
        (artifacts the command writes later); the rest follow at :meth:`final`. ``metrics``
        must be final for the figures drawn now."""
        if self._request is not None:
            with suppress(OSError):  # EPIPE: the child is gone, final() draws in-process
                _send(self._request, ("wave", str(run_dir), dict(metrics), tuple(pending)))

    def final(self, run_dir: Path, metrics: Mapping[str, Any]) -> list[Path]:
        """Every figure of ``run_dir`` (those of earlier waves included), in table order: the
        child's, or, when it drew none (already asked once, gone, or failed), drawn here."""
        paths = self.redraw(run_dir, metrics)
        return paths if paths is not None else IN_PROCESS.final(run_dir, metrics)

    def redraw(self, run_dir: Path, metrics: Mapping[str, Any]) -> list[Path] | None:
        """Every figure of ``run_dir`` drawn by the child (those of earlier waves included):
        their paths in table order, or None when it drew none (already asked once, gone, or
        failed). Its records of what they drew are adopted
        (:func:`rfggd_cli.figure_records.adopt_drawn`)."""
        if self._request is None or self._answer is None:
            return None
        with suppress(OSError):  # EPIPE: the child is gone
            _send(self._request, ("final", str(run_dir), dict(metrics), ()))
        os.close(self._request)
        self._request = None
        try:
            reply = _receive(self._answer)
        except Exception:  # a cut or unreadable answer: draw in-process
            reply = None
        self.close()
        if not isinstance(reply, tuple) or len(reply) != 2 or reply[0] != "figures":
            return None
        paths, records = reply[1]
        adopt_drawn(records)
        return [Path(path) for path in paths]

    def close(self) -> None:
        """End the child and reap it. It is killed: after its answer it has nothing left to
        do, and before it (the command failed, or Ctrl-C stopped it while it waited for the
        figures) nothing it does is wanted; the command waits for no drawing."""
        for fd in (self._request, self._answer):
            if fd is not None:
                os.close(fd)
        self._request = self._answer = None
        if self.pid:
            with suppress(ProcessLookupError):
                os.kill(self.pid, signal.SIGKILL)
            with suppress(ChildProcessError):
                os.waitpid(self.pid, 0)
            self.pid = 0
        _LIVE.discard(self)


def _serve(request: int, answer: int) -> NoReturn:
    """The child: import the figure modules, then draw the waves of one directory as they are
    asked for (:func:`rfggd_cli.plots.families.redraw_ready`), answer after the final one, exit.
    A failed wave draws nothing more: the answer says so and the command draws in-process."""
    status = 0
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        from rfggd_cli.plots.families import has_artifacts, redraw_ready  # the point: matplotlib

        done: set[int] = set()
        drew: list[tuple[int, list[Path]]] = []
        failed: str | None = None
        current = None
        while (message := _receive(request)) is not None:
            kind, run_dir, metrics, pending = message
            if run_dir != current:  # waves of another directory: its figures start afresh
                current, done, drew, failed = run_dir, set(), [], None
            if failed is None:
                try:
                    drew += redraw_ready(Path(run_dir), metrics, done, pending)
                except Exception as exc:  # drawn again in-process, which reports it
                    failed = f"{type(exc).__name__}: {exc}"
            if kind == "final":
                if failed is None and not has_artifacts(Path(run_dir)):
                    failed = "no artifacts"  # in-process drawing raises its ConfigError
                paths = [path for _, group in sorted(drew, key=lambda d: d[0]) for path in group]
                reply: tuple[str, Any] = (
                    ("failed", failed)
                    if failed is not None
                    else ("figures", ([str(path) for path in paths], drawn_records(paths)))
                )
                _send(answer, reply)
                break
    except BaseException:  # no answer: the command draws in-process
        status = 1
    finally:
        os._exit(status)


@contextmanager
def drawing_in_child(enabled: bool = True) -> Iterator[FigureProcess | None]:
    """A figure process for the block's figures (when ``enabled``, :func:`can_fork` and
    matplotlib is not imported yet), else None (draw in-process: :data:`IN_PROCESS`); closed on
    the way out."""
    process = None
    if enabled and "matplotlib" not in sys.modules:
        process = FigureProcess.start()
    try:
        yield process
    finally:
        if process is not None:
            process.close()


def _forget_in_forked_child() -> None:
    """In a process forked from the command (not the figure process, forked before the command
    knows it): close the command's ends of the figure processes' pipes and forget them."""
    for process in list(_LIVE):
        for fd in (process._request, process._answer):
            if fd is not None:
                with suppress(OSError):
                    os.close(fd)
        process._request = process._answer = None
        process.pid = 0
    _LIVE.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_in_forked_child)


__all__ = ["IN_PROCESS", "FigureProcess", "InProcessFigures", "can_fork", "drawing_in_child"]
