"""Progress bars (:mod:`rfggd_cli.progress`): counted always, shown by rich only on a terminal
after the delay, and rich is not even imported by work that never shows a bar."""

from __future__ import annotations

import io
import sys

import pytest

from rfggd_cli.progress import SILENT, Bars
from tests.test_imports import loaded_after


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_bar_on_a_terminal_shows_the_count_and_goes_away(monkeypatch: pytest.MonkeyPatch):
    terminal = Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    with Bars(delay=0.0).task("rfggd (offline)", total=4) as bar:
        bar.advance(3)
        assert bar._progress is not None  # shown: the delay has passed
        task = bar._progress.tasks[0]
        assert (task.description, task.completed, task.total) == ("rfggd (offline)", 3, 4)
    assert bar.done == 3
    assert not bar._progress.live.is_started  # stopped on the way out


def test_quiet_or_not_a_terminal_counts_without_a_bar(monkeypatch: pytest.MonkeyPatch):
    with SILENT.task("x") as quiet:
        quiet.advance(2)
    monkeypatch.setattr(sys, "stderr", io.StringIO())  # not a TTY
    with Bars(delay=0.0).task("x") as piped:
        piped.advance(5)
    assert (quiet.done, getattr(quiet, "_progress", None)) == (2, None)
    assert (piped.done, piped._progress) == (5, None)


def test_a_bar_before_its_delay_is_not_shown(monkeypatch: pytest.MonkeyPatch):
    monkeypatch.setattr(sys, "stderr", Terminal())
    with Bars(delay=3600.0).task("x") as bar:
        bar.advance()
    assert bar._progress is None


def test_work_without_a_bar_does_not_import_rich():
    loaded = loaded_after(
        "from rfggd_cli.progress import SILENT, Bars\n"
        "with SILENT.task('x') as bar:\n    bar.advance()\n"
        "with Bars().task('y') as bar:\n    bar.advance()"
    )
    assert "rich" not in loaded
