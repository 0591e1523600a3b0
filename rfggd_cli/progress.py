"""Progress of long work, as an injected object: the library counts, the caller decides what shows.

A function that runs long takes ``progress: Progress = SILENT`` and reports through it:

    with progress.task("sweep chunks", total=len(chunks)) as task:
        for chunk in chunks:
            ...
            task.advance()

:data:`SILENT` counts and shows nothing (the default of every library call); :class:`Bars`
(what the CLI passes unless ``--quiet``) shows a rich bar on stderr once the work has taken more
than ``delay`` seconds, on a terminal only, and removes it when the work is done (``transient``),
so quick runs print nothing. rich is imported only when a bar is shown.
"""

from __future__ import annotations

import sys
import time
from abc import ABC, abstractmethod
from types import TracebackType
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # rich is imported when a bar is shown, not by runs that never show one
    from rich.progress import Progress as RichProgress

DELAY = 1.0  # s of work before a bar appears


class Task:
    """One piece of work being counted: ``advance(n)`` adds n to ``done`` (of ``total``, if
    known). A context manager: leaving it ends the task."""

    def __init__(self, description: str, total: int | None = None) -> None:
        self.description, self.total = description, total
        self.done = 0

    def advance(self, n: int = 1) -> None:
        self.done += n

    def close(self) -> None:
        """End the task (nothing to do for a silent one)."""

    def __enter__(self) -> Task:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()


class Progress(ABC):
    """Where long work reports how far it got (module docstring)."""

    @abstractmethod
    def task(self, description: str, total: int | None = None) -> Task:
        """A new task to count (use it in a ``with`` block)."""


class Silent(Progress):
    """Counts, shows nothing."""

    def task(self, description: str, total: int | None = None) -> Task:
        return Task(description, total)


SILENT = Silent()


class Bar(Task):
    """A task shown as a rich bar on stderr once ``delay`` seconds have passed, on a terminal."""

    def __init__(self, description: str, total: int | None, delay: float) -> None:
        super().__init__(description, total)
        self.enabled = sys.stderr.isatty()
        self.delay = delay
        self.start = time.monotonic()
        self._progress: RichProgress | None = None
        self._task: Any = None

    def advance(self, n: int = 1) -> None:
        super().advance(n)
        if not self.enabled:
            return
        if self._progress is None and time.monotonic() - self.start >= self.delay:
            self._show()
        if self._progress is not None:
            self._progress.update(self._task, completed=self.done)

    def _show(self) -> None:
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            TextColumn,
            TimeElapsedColumn,
        )
        from rich.progress import Progress as RichProgress

        self._progress = RichProgress(
            TextColumn("{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            console=Console(stderr=True),
            transient=True,
        )
        self._progress.start()
        self._task = self._progress.add_task(self.description, total=self.total)

    def close(self) -> None:
        if self._progress is not None:
            self._progress.stop()


class Bars(Progress):
    """Progress bars on a terminal (module docstring), each shown after ``delay`` seconds."""

    def __init__(self, delay: float = DELAY) -> None:
        self.delay = delay

    def task(self, description: str, total: int | None = None) -> Task:
        return Bar(description, total, self.delay)


def bars(enabled: bool) -> Progress:
    """:class:`Bars` when ``enabled`` (the CLI without ``--quiet``), else :data:`SILENT`."""
    return Bars() if enabled else SILENT


__all__ = ["SILENT", "Bar", "Bars", "Progress", "Silent", "Task", "bars"]
