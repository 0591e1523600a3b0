"""The ``rfggd`` command line: thin Typer commands over the pure ``run_*`` functions.

Every command validates its config before doing anything else, prepares the output directory,
then calls one library function. Errors are reported by :func:`_reported`:

- bad input (``ConfigError``, pydantic ``ValidationError``): one ``error: key.path: message``
  line per problem on stderr, exit code 2;
- any other ``RfggdError``: one line, exit 1; any other exception: one line naming its type,
  exit 1;
- Ctrl-C: the output directory (if one was prepared) is marked ``INTERRUPTED``, exit 130.

``--debug`` re-raises instead, so the traceback is shown.
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import click
import typer

from rfggd_cli.errors import ConfigError, RfggdError

if TYPE_CHECKING:  # the heavy modules are imported inside the commands that use them
    from rich.console import Console
    from rich.table import Table

    from rfggd_cli.config import ExperimentConfig

__all__ = ["app", "main"]

EXIT_ERROR = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130

app = typer.Typer(
    name="rfggd",
    help="rfggd: recursive-feasibility-guided adaptation of CBF-CLF-QP parameters "
    "(Parwana & Panagou, ICRA 2022).\n\n"
    "Run a scenario, sweep its parameters into time-to-infeasibility heatmaps, compare "
    "look-ahead horizons and redraw figures, all from one YAML config.",
    no_args_is_help=True,
    context_settings={"help_option_names": ["-h", "--help"]},
    add_completion=False,
    pretty_exceptions_enable=False,
)

# -- shared options ---------------------------------------------------------------------------

ConfigArg = Annotated[
    Path,
    typer.Argument(metavar="CONFIG", help="Experiment YAML file.", show_default=False),
]
SetOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        metavar="KEY=VALUE",
        help="Override a config value by dotted path, value parsed as YAML "
        "(e.g. --set car.x0=0.1). Repeatable.",
        show_default=False,
    ),
]
OutOpt = Annotated[
    Path | None,
    typer.Option(
        "--out",
        "-o",
        metavar="DIR",
        help="Output directory (default: runs/CONFIG-COMMAND-TIMESTAMP).",
        show_default=False,
    ),
]
OverwriteOpt = Annotated[
    bool,
    typer.Option(
        "--overwrite", help="Replace a run already in DIR (files rfggd did not write are kept)."
    ),
]
QuietOpt = Annotated[
    bool,
    typer.Option("--quiet", "-q", help="No progress bars or tables; errors are still printed."),
]
DebugOpt = Annotated[bool, typer.Option("--debug", help="Show tracebacks of errors.")]


# -- error reporting --------------------------------------------------------------------------


def _stderr() -> Console:
    from rich.console import Console

    return Console(stderr=True, highlight=False, soft_wrap=True)


def _one_line(text: str) -> str:
    return " ".join(text.splitlines()).strip()


def _print_error(line: str) -> None:
    from rich.text import Text

    _stderr().print(Text.assemble(("error: ", "bold red"), _one_line(line)), soft_wrap=True)


@dataclass
class _Session:
    """State an error handler needs: the output directory once it is prepared."""

    out: Path | None = None


def _report(exc: Exception) -> typer.Exit:
    """Print ``exc`` as one line per problem; the Exit to raise."""
    if isinstance(exc, ConfigError):
        for problem in exc.problems:
            _print_error(problem)
        return typer.Exit(EXIT_BAD_INPUT)
    from pydantic import ValidationError

    if isinstance(exc, ValidationError):
        from rfggd_cli.config import validation_problems

        for problem in validation_problems(exc):
            _print_error(problem)
        return typer.Exit(EXIT_BAD_INPUT)
    if isinstance(exc, RfggdError):
        _print_error(str(exc) or type(exc).__name__)
        return typer.Exit(EXIT_ERROR)
    _print_error(f"{type(exc).__name__}: {exc} (run with --debug for the traceback)")
    return typer.Exit(EXIT_ERROR)


def _interrupted(session: _Session) -> None:
    """Mark the prepared output directory incomplete and say so."""
    console = _stderr()
    if session.out is None:
        console.print("interrupted", soft_wrap=True, markup=False)
        return
    from rfggd_cli.artifacts import mark_interrupted

    try:
        mark_interrupted(session.out, reason="interrupted by the user (Ctrl-C)")
    except OSError as exc:
        console.print(
            f"interrupted: could not mark {session.out}: {exc}", soft_wrap=True, markup=False
        )
        return
    console.print(f"interrupted: {session.out} marked incomplete", soft_wrap=True, markup=False)


_FIGURE_CHILD = False  # set by main(): only the rfggd process itself forks a figure process


@contextmanager
def _figure_process() -> Iterator[None]:
    """A figure process for the command's figures while it computes, when run as the ``rfggd``
    process (:mod:`rfggd_cli.figure_process`; in-process callers such as tests draw here)."""
    from rfggd_cli.figure_process import drawing_in_child

    with drawing_in_child(_FIGURE_CHILD):
        yield


def _reflowed(command: Any) -> Any:
    """The command with each paragraph of its docstring on one line: Typer's help keeps single
    line breaks, which a terminal narrower than the source then wraps into ragged lines. (The
    command docstrings are prose paragraphs; a list or a ``\\b`` block would be flattened.)"""
    paragraphs = re.split(r"\n[ \t]*\n", (command.__doc__ or "").strip())
    command.__doc__ = "\n\n".join(
        " ".join(line.strip() for line in paragraph.splitlines()) for paragraph in paragraphs
    )
    return command


@contextmanager
def _reported(debug: bool) -> Iterator[_Session]:
    """Run a command body, turning exceptions into one-line messages and exit codes."""
    session = _Session()
    try:
        yield session
    except (click.exceptions.Exit, click.exceptions.ClickException, click.exceptions.Abort):
        raise
    except KeyboardInterrupt:
        _interrupted(session)
        if debug:
            raise
        raise typer.Exit(EXIT_INTERRUPTED) from None
    except Exception as exc:
        if debug:
            raise
        raise _report(exc) from None


# -- helpers ----------------------------------------------------------------------------------


def _version() -> str:
    import importlib.metadata

    try:
        return importlib.metadata.version("rfggd")
    except importlib.metadata.PackageNotFoundError:
        import rfggd_cli

        return str(getattr(rfggd_cli, "__version__", "0.1.0"))


def _version_callback(value: bool) -> None:
    if value:
        typer.echo(f"rfggd {_version()}")
        raise typer.Exit()


def _output_dir(
    config_path: Path, command: str, out: Path | None, *, overwrite: bool, resume: bool = False
) -> Path:
    """``--out`` or the default run directory, prepared for writing."""
    from rfggd_cli.artifacts import default_output_dir, prepare_output_dir

    target = out if out is not None else default_output_dir(config_path, command)
    return prepare_output_dir(target, overwrite=overwrite, resume=resume)


def _echo_result(result: Any, out: Path, label: str) -> None:
    """Print a result's ``summary_lines()`` (if it has them) and where the artifacts are."""
    summary = getattr(result, "summary_lines", None)
    if callable(summary):
        for line in summary():
            typer.echo(line)
    typer.echo(f"{label}: {out}")


def _with_cluster(
    config: ExperimentConfig, scheduler: str | None, workers: int | None
) -> ExperimentConfig:
    """The config with ``--scheduler`` / ``--workers`` replacing ``sweep.scheduler/workers``."""
    if scheduler is None and workers is None:
        return config
    from rfggd_cli.config import config_to_dict, parse_config

    data = config_to_dict(config)
    sweep = data["sweep"]
    sweep.pop("scheduler", None)
    sweep.pop("workers", None)
    if scheduler is not None:
        sweep["scheduler"] = scheduler
    if workers is not None:
        sweep["workers"] = workers
    try:
        return parse_config(data, source="--scheduler/--workers")
    except ConfigError as exc:
        renamed = [p.replace("sweep.scheduler:", "--scheduler:", 1) for p in exc.problems]
        raise ConfigError(renamed) from exc


def _with_cluster_address(scheduler: str) -> None:
    """ConfigError naming --scheduler unless it looks like a Dask address."""
    from rfggd_cli.config.models import is_scheduler_address

    if not is_scheduler_address(scheduler):
        raise ConfigError(
            f"--scheduler: expected a Dask scheduler address like tcp://host:8786, got "
            f"{scheduler!r}"
        )


_HORIZON = re.compile(r"\d+")


def parse_horizons(text: str) -> list[int]:
    """``"0,1,5"`` -> ``[0, 1, 5]``; ConfigError for an empty list, a non-integer, a negative
    or a repeated horizon."""
    parts = [part.strip() for part in text.split(",")]
    if not text.strip():
        raise ConfigError(
            "--horizons: expected comma-separated look-ahead steps like 0,1,5, got an empty list"
        )
    horizons: list[int] = []
    for part in parts:
        if not _HORIZON.fullmatch(part):
            raise ConfigError(
                f"--horizons: expected non-negative integers like 0,1,5, got {part!r} in {text!r}"
            )
        if int(part) in horizons:
            raise ConfigError(f"--horizons: horizon {int(part)} is given twice")
        horizons.append(int(part))
    return horizons


# -- commands ---------------------------------------------------------------------------------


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


@app.command()
@_reflowed
def run(
    config: ConfigArg,
    overrides: SetOpt = None,
    out: OutOpt = None,
    overwrite: OverwriteOpt = False,
    workers: Annotated[
        int | None,
        typer.Option(
            "--workers",
            min=1,
            metavar="N",
            show_default=False,
            help="Monte Carlo chunks (uncertainty block) on a local Dask cluster of N processes.",
        ),
    ] = None,
    scheduler: Annotated[
        str | None,
        typer.Option(
            "--scheduler",
            metavar="ADDR",
            show_default=False,
            help="Monte Carlo chunks on the Dask scheduler at ADDR (tcp://host:8786).",
        ),
    ] = None,
    resume: Annotated[
        bool,
        typer.Option(
            "--resume",
            help="Continue the interrupted run in --out DIR, reusing its "
            "finished Monte Carlo chunks.",
        ),
    ] = False,
    quiet: QuietOpt = False,
    debug: DebugOpt = False,
) -> None:
    """Run one scenario (with its adaptation, if configured) and write a run directory.

    With adaptation.method: rfggd, adaptation.mode says how θ is adapted: offline (the default
    of most scenarios) iterates RFGGD on the whole horizon from x0 (after adaptation.starts
    global starts, if set), then runs the final θ; online (the leader-follower's default) adapts
    before every control step on a look-ahead of adaptation.horizon steps (0 keeps θ
    constant). `rfggd validate` prints the mode a config resolves to; `rfggd scenarios` lists
    the defaults.

    With an uncertainty block, θ0, the adapted θ and the robust θ (adaptation.robust) are
    evaluated on Monte Carlo samples of the true system: robustness.csv and robustness.png.
    """
    with _reported(debug) as session:
        if scheduler is not None and workers is not None:
            raise ConfigError("--scheduler and --workers exclude each other: give one of them")
        if resume and out is None:
            raise ConfigError("--resume: give --out DIR, the run directory to continue")
        from rfggd_cli.config import load_config

        experiment = load_config(config, overrides or ())
        if scheduler is not None:
            _with_cluster_address(scheduler)
        session.out = _output_dir(config, "run", out, overwrite=overwrite, resume=resume)
        with _figure_process():
            from rfggd_cli.experiment import run_experiment

            result = run_experiment(
                experiment, out_dir=session.out, progress=not quiet, resume=resume,
                workers=workers, scheduler=scheduler,
            )  # fmt: skip
        if not quiet:
            _echo_result(result, session.out, "run directory")


@app.command()
@_reflowed
def sweep(
    config: ConfigArg,
    overrides: SetOpt = None,
    out: OutOpt = None,
    scheduler: Annotated[
        str | None,
        typer.Option(
            "--scheduler",
            metavar="ADDR",
            show_default=False,
            help="Address of a running Dask scheduler, e.g. tcp://host:8786.",
        ),
    ] = None,
    workers: Annotated[
        int | None,
        typer.Option(
            "--workers",
            min=1,
            metavar="N",
            show_default=False,
            help="Start a local Dask cluster of N worker processes.",
        ),
    ] = None,
    resume: Annotated[
        bool,
        typer.Option("--resume", help="Continue the interrupted sweep in --out DIR."),
    ] = False,
    overwrite: OverwriteOpt = False,
    quiet: QuietOpt = False,
    debug: DebugOpt = False,
) -> None:
    """Sweep the grid of the config's sweep block into a time-to-infeasibility heatmap."""
    with _reported(debug) as session:
        if scheduler is not None and workers is not None:
            raise ConfigError("--scheduler and --workers exclude each other: give one of them")
        if resume and out is None:
            raise ConfigError("--resume: give --out DIR, the sweep directory to continue")
        from rfggd_cli.config import load_config

        experiment = load_config(config, overrides or ())
        if experiment.sweep is None:
            raise ConfigError("sweep: the config has no sweep block (add sweep.axes)")
        experiment = _with_cluster(experiment, scheduler, workers)
        assert experiment.sweep is not None
        session.out = _output_dir(config, "sweep", out, overwrite=overwrite, resume=resume)
        with _figure_process():
            from rfggd_cli.sweep import run_sweep

            result = run_sweep(
                experiment,
                out_dir=session.out,
                progress=not quiet,
                scheduler=experiment.sweep.scheduler,
                workers=experiment.sweep.workers,
                resume=resume,
            )
        if not quiet:
            _echo_result(result, session.out, "sweep directory")


@app.command()
@_reflowed
def compare(
    config: ConfigArg,
    horizons: Annotated[
        str | None,
        typer.Option(
            "--horizons",
            metavar="H1,H2,...",
            show_default=False,
            help="Comma-separated online look-ahead horizons in steps, e.g. 0,1,5,10 "
            "(a scenario with a reward): horizons.csv and the scenario's figures.",
        ),
    ] = None,
    methods: Annotated[
        str | None,
        typer.Option(
            "--methods",
            metavar="M1,M2,...",
            show_default=False,
            help="Comma-separated adaptation methods run offline under the same budget: "
            "constant, grid, random, cmaes, optuna, rfggd, rfggd_paper, rfggd_unconstrained, "
            "rfggd_starts (and any registered method): compare.csv, best_so_far.png, "
            "compare.md.",
        ),
    ] = None,
    budget: Annotated[
        int, typer.Option("--budget", min=1, help="Rollouts each method may use.")
    ] = 200,
    seeds: Annotated[int, typer.Option("--seeds", min=1, help="Seeds of each seeded method.")] = 5,
    workers: Annotated[
        int | None,
        typer.Option(
            "--workers",
            min=1,
            metavar="N",
            show_default=False,
            help="Run the methods' seeds on a local Dask cluster of N processes.",
        ),
    ] = None,
    scheduler: Annotated[
        str | None,
        typer.Option(
            "--scheduler",
            metavar="ADDR",
            show_default=False,
            help="Run the methods' seeds on the Dask scheduler at ADDR (tcp://host:8786).",
        ),
    ] = None,
    sensitivity_cost: Annotated[
        float | None,
        typer.Option(
            "--sensitivity-cost",
            min=0.0,
            metavar="C",
            show_default=False,
            help="Rollouts a sensitivity pass is charged (default: its measured wall time "
            "over one rollout's).",
        ),
    ] = None,
    overrides: SetOpt = None,
    out: OutOpt = None,
    overwrite: OverwriteOpt = False,
    quiet: QuietOpt = False,
    debug: DebugOpt = False,
) -> None:
    """Compare online look-ahead horizons (--horizons) and/or adaptation methods under one
    budget (--methods), one table each, in one directory."""
    with _reported(debug) as session:
        if horizons is None and methods is None:
            raise ConfigError("compare: give --horizons, --methods or both")
        if scheduler is not None and workers is not None:
            raise ConfigError("--scheduler and --workers exclude each other: give one of them")
        steps = parse_horizons(horizons) if horizons is not None else []
        from rfggd_cli.compare_methods import parse_methods

        names = parse_methods(methods) if methods is not None else []
        from rfggd_cli.config import load_config

        experiment = load_config(config, overrides or ())
        session.out = _output_dir(config, "compare", out, overwrite=overwrite)
        with _figure_process():
            from rfggd_cli.compare import run_compare

            result = run_compare(
                experiment, horizons=steps, methods=names, budget=budget, seeds=seeds,
                workers=workers, scheduler=scheduler, sensitivity_cost=sensitivity_cost,
                out_dir=session.out, progress=not quiet,
            )  # fmt: skip
        if not quiet:
            _echo_result(result, session.out, "compare directory")


@app.command()
@_reflowed
def plot(
    run_dir: Annotated[
        Path,
        typer.Argument(
            metavar="RUN_DIR", help="A run, sweep or compare directory.", show_default=False
        ),
    ],
    quiet: QuietOpt = False,
    debug: DebugOpt = False,
) -> None:
    """Redraw the figures of a run directory from its CSV files."""
    with _reported(debug):
        if not run_dir.exists():
            raise ConfigError(f"{run_dir}: no such directory")
        if not run_dir.is_dir():
            raise ConfigError(f"{run_dir}: is not a directory")
        from rfggd_cli.plots import redraw

        written = redraw(run_dir)
        if not quiet:
            for path in written:
                typer.echo(f"wrote {path}")


@app.command()
@_reflowed
def validate(
    config: ConfigArg,
    overrides: SetOpt = None,
    quiet: QuietOpt = False,
    debug: DebugOpt = False,
) -> None:
    """Check a config and print it resolved (defaults filled, overrides applied)."""
    with _reported(debug):
        from rfggd_cli.config import load_config

        experiment = load_config(config, overrides or ())
        if not quiet:
            from rfggd_cli.config import dump_config_yaml

            typer.echo(dump_config_yaml(experiment), nl=False)
            for line in experiment.spec.describe(experiment):
                typer.echo(line)


def _scenario_table(names: Sequence[str]) -> Table:
    from pydantic import ValidationError
    from rich.table import Table
    from rich.text import Text

    from rfggd_cli.scenarios.registry import find_scenario

    table = Table(caption="* class-K rate (1/s), kept in 0 <= p <= 1/dt")
    table.add_column("scenario", no_wrap=True, style="bold")
    table.add_column("parameters (defaults)", ratio=1)
    table.add_column("description", ratio=2)
    for name in names:
        spec = find_scenario(name)
        try:
            block = spec.block()
        except ValidationError:  # a block without defaults declares its own parameters
            params = spec.params_help
        else:
            rates = spec.rates(block)
            params = ", ".join(
                f"{key}{'*' if key in rates else ''}={value:g}"
                for key, value in spec.parameters(block).items()
                if value is not None
            )
        table.add_row(Text(name), Text(params), Text(spec.description))
    return table


@app.command()
@_reflowed
def scenarios(quiet: QuietOpt = False, debug: DebugOpt = False) -> None:
    """List the registered scenarios and their controller parameters."""
    with _reported(debug):
        from rfggd_cli.scenarios.registry import scenario_names

        names = scenario_names()
        if quiet:
            for name in names:
                typer.echo(name)
            return
        from rich.console import Console

        Console(highlight=False).print(_scenario_table(names))


def main() -> None:
    """Console entry point (``rfggd``): the command (its figures drawn by a figure process,
    :func:`_figure_process`), then a prompt exit with its status (:mod:`rfggd_cli.exiting`:
    atexit handlers and flushed output, no interpreter teardown)."""
    from rfggd_cli.exiting import exit_process

    global _FIGURE_CHILD
    _FIGURE_CHILD = True
    try:
        app(prog_name="rfggd")
    except SystemExit as exc:  # Click ends every standalone command with one
        exit_process(exc.code)
    exit_process(0)


if __name__ == "__main__":
    main()
