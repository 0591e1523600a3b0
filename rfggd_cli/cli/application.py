"""The Typer application, its global options, and what an invocation of it knows.

Commands register on :data:`app` (:mod:`rfggd_cli.cli.commands`); their help comes from their
docstrings, reflowed (:func:`reflowed`). An invocation's :class:`Invocation` (Click's context
object) says whether the command may fork a figure process: :func:`rfggd_cli.cli.main` (the
``rfggd`` executable) says yes; in-process callers of :data:`app` (tests, notebooks) get the
default, and draw their figures in their own process.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated, Any

import typer
from typer.core import TyperCommand, TyperGroup

from rfggd_cli.provenance import record_command

if TYPE_CHECKING:  # the CLI imports no NumPy until a command runs
    from rfggd_cli.rundir import FigureDrawer


def flags_as_flags(params: list[Any]) -> list[Any]:
    """``params`` with an empty metavar on each boolean flag, so that help shows it as a flag
    (``--quiet``): typer 0.29 gives every option without a metavar a type column, ``--quiet
    <bool>``, which reads as if it took a value (a flag's metavar is used nowhere else)."""
    for param in params:
        if getattr(param, "is_bool_flag", False) and param.metavar is None:
            param.metavar = ""
    return params


class FlagCommand(TyperCommand):
    """A command whose help shows its boolean flags as flags (:func:`flags_as_flags`)."""

    def get_params(self, ctx: Any) -> list[Any]:
        return flags_as_flags(super().get_params(ctx))


class FlagGroup(TyperGroup):
    """The application's group, its flags (``--version``, ``--help``) shown as flags; it
    records the arguments it is called with for the directories' provenance."""

    def get_params(self, ctx: Any) -> list[Any]:
        return flags_as_flags(super().get_params(ctx))

    def main(self, args: Sequence[str] | None = None, *rest: Any, **kwargs: Any) -> Any:
        record_command(sys.argv[1:] if args is None else list(args))
        try:
            return super().main(args, *rest, **kwargs)
        finally:
            record_command(None)  # a job called from Python later has no command line


class Application(typer.Typer):
    """The Typer application whose commands are :class:`FlagCommand` unless they say."""

    def command(self, *args: Any, cls: Any = FlagCommand, **kwargs: Any) -> Any:
        return super().command(*args, cls=cls, **kwargs)


app = Application(
    name="rfggd",
    cls=FlagGroup,
    help="rfggd: recursive-feasibility-guided adaptation of CBF-CLF-QP parameters "
    "(Parwana & Panagou, ICRA 2022).\n\n"
    "Run a scenario, sweep its parameters into time-to-infeasibility heatmaps, compare "
    "look-ahead horizons and redraw figures, all from one YAML config.",
    no_args_is_help=True,
    context_settings={"help_option_names": ["-h", "--help"]},
    add_completion=True,  # --install-completion, --show-completion (typer, for the user's shell)
    pretty_exceptions_enable=False,
)


@dataclass(frozen=True)
class Invocation:
    """What the caller of :data:`app` says about this run of a command (Click's ``obj``)."""

    figure_process: bool = False  # fork a figure process (only the rfggd process itself)


def invocation(ctx: typer.Context) -> Invocation:
    """The invocation of the running command (the default when the caller gave none)."""
    return ctx.obj if isinstance(ctx.obj, Invocation) else Invocation()


@contextmanager
def figure_drawer(ctx: typer.Context) -> Iterator[FigureDrawer]:
    """Who draws the command's figures while it computes: a figure process when the invocation
    allows one and it can be forked here (:mod:`rfggd_cli.figure_process`), else this
    process."""
    # matplotlib-free, but the figure machinery is only for commands that draw
    from rfggd_cli.figure_process import IN_PROCESS, drawing_in_child

    with drawing_in_child(invocation(ctx).figure_process) as process:
        yield process if process is not None else IN_PROCESS


def reflowed(command: Any) -> Any:
    """The command with each paragraph of its docstring on one line: Typer's help keeps single
    line breaks, which a terminal narrower than the source then wraps into ragged lines. (The
    command docstrings are prose paragraphs; a list or a ``\\b`` block would be flattened.)"""
    paragraphs = re.split(r"\n[ \t]*\n", (command.__doc__ or "").strip())
    command.__doc__ = "\n\n".join(
        " ".join(line.strip() for line in paragraph.splitlines()) for paragraph in paragraphs
    )
    return command


def _version_callback(value: bool) -> None:
    if value:
        import rfggd_cli

        typer.echo(f"rfggd {rfggd_cli.__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version",
            callback=_version_callback,
            is_eager=True,
            help="Show the version and exit.",
        ),
    ] = False,
) -> None:
    """Global options (the app help is given to ``typer.Typer``)."""


__all__ = [
    "Application",
    "FlagCommand",
    "FlagGroup",
    "Invocation",
    "app",
    "figure_drawer",
    "flags_as_flags",
    "invocation",
    "reflowed",
]
