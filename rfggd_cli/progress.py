"""Progress bars: rich on a terminal, silent when disabled (``--quiet``) or not a TTY.

The bar appears only once the work has taken more than ``delay`` seconds, so quick runs print
nothing; it writes to stderr and disappears when done (``transient``).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # rich is imported when a bar is shown, not by runs that never show one
    from rich.progress import Progress


class _Bar:
    """``advance(n)`` counts work; the rich bar starts after ``delay`` seconds on a TTY."""

    def __init__(self, enabled: bool, description: str, total: int | None, delay: float) -> None:
        self.enabled = enabled and sys.stderr.isatty()
        self.description, self.total, self.delay = description, total, delay
        self.start = time.monotonic()
        self.done = 0
        self._progress: Progress | None = None
        self._task = None

    def advance(self, n: int = 1) -> None:
        self.done += n
        if not self.enabled:
            return
        if self._progress is None and time.monotonic() - self.start >= self.delay:
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
            )

            self._progress = Progress(
                TextColumn("{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TimeElapsedColumn(),
                console=Console(stderr=True),
                transient=True,
            )
            self._progress.start()
            self._task = self._progress.add_task(self.description, total=self.total)
        if self._progress is not None:
            self._progress.update(self._task, completed=self.done)

    def close(self) -> None:
        if self._progress is not None:
            self._progress.stop()


@contextmanager
def progress_bar(
    enabled: bool, description: str, total: int | None = None, delay: float = 1.0
) -> Iterator[_Bar]:
    bar = _Bar(enabled, description, total, delay)
    try:
        yield bar
    finally:
        bar.close()
