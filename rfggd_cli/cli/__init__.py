"""The ``rfggd`` command line: thin Typer commands over the library's jobs.

* :mod:`~rfggd_cli.cli.application`: the Typer application, its global options, the invocation;
* :mod:`~rfggd_cli.cli.options`: every option, declared once;
* :mod:`~rfggd_cli.cli.commands`: run, sweep, compare, plot, validate, scenarios;
* :mod:`~rfggd_cli.cli.init`: init (a shipped config copied out);
* :mod:`~rfggd_cli.cli.report`: report (HTML pages of directories);
* :mod:`~rfggd_cli.cli.arguments`: what the options ask, parsed and checked before any work;
* :mod:`~rfggd_cli.cli.reporting`: errors as one line and an exit code (2 for bad input).

:func:`main` is the ``rfggd`` executable: the command (its figures drawn by a figure process,
:mod:`rfggd_cli.figure_process`), then a prompt exit with its status (:mod:`rfggd_cli.exiting`:
atexit handlers and flushed output, no interpreter teardown).
"""

from __future__ import annotations

from rfggd_cli.cli import commands as commands  # registers the commands on the app
from rfggd_cli.cli import init as init  # registers rfggd init
from rfggd_cli.cli import report as report  # registers rfggd report
from rfggd_cli.cli.application import Invocation, app
from rfggd_cli.cli.arguments import parse_horizons as parse_horizons


def main() -> None:
    """Console entry point (``rfggd``; module docstring)."""
    from rfggd_cli.exiting import exit_process  # only the rfggd process leaves this way

    try:
        app(prog_name="rfggd", obj=Invocation(figure_process=True))
    except SystemExit as exc:  # Click ends every standalone command with one
        exit_process(exc.code)
    exit_process(0)


__all__ = ["app", "main", "parse_horizons"]
