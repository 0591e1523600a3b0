"""The commands: thin wrappers that validate, prepare the output directory and call one job.

Every command validates its config (and runs a scenario of the user's own for one step,
:mod:`rfggd_cli.scenarios.check`) before doing anything else, prepares the output directory,
then calls one library function (``run_experiment``, ``run_sweep``, ``run_compare``,
``redraw``); errors become one line and an exit code (:mod:`rfggd_cli.cli.reporting`). What a
command needs (its job, the config, the run directory, the figures, pydantic, rich) is imported
inside it, for start-up time: ``rfggd --help`` imports none of them.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from rfggd_cli.adapt.registry import DEFAULT_BUDGET, DEFAULT_SEEDS, require_method
from rfggd_cli.cli.application import app, figure_drawer, reflowed
from rfggd_cli.cli.arguments import (
    check_budget,
    check_cluster_options,
    check_scheduler_address,
    parse_horizons,
    parse_methods,
    parse_sensitivity_cost,
    with_cluster,
)
from rfggd_cli.cli.options import (
    BudgetOpt,
    CompareSchedulerOpt,
    CompareWorkersOpt,
    ConfigArg,
    DebugOpt,
    FormatOpt,
    HorizonsOpt,
    MethodsOpt,
    OutOpt,
    OverwriteOpt,
    QuietOpt,
    RunDirArg,
    RunResumeOpt,
    RunSchedulerOpt,
    RunWorkersOpt,
    SeedsOpt,
    SensitivityCostOpt,
    SetOpt,
    SweepResumeOpt,
    SweepSchedulerOpt,
    SweepWorkersOpt,
)
from rfggd_cli.cli.reporting import Session, print_note, reported
from rfggd_cli.cluster import require_cluster
from rfggd_cli.errors import ConfigError
from rfggd_cli.progress import bars

if TYPE_CHECKING:
    from rich.table import Table

    from rfggd_cli.config import ExperimentConfig


SWEEP_ASIDE = "rfggd sweep refuses this sweep block; run, compare and validate leave it aside"


# -- helpers ----------------------------------------------------------------------------------


def _output_dir(
    session: Session, config_path: Path, command: str, out: Path | None, *, overwrite: bool,
    resume: bool = False,
) -> Path:  # fmt: skip
    """``--out`` or the default run directory, locked for this command and prepared for
    writing (held by ``session`` until the command ends)."""
    from rfggd_cli.outdir import claim_output_dir
    from rfggd_cli.rundir import default_output_dir

    target = out if out is not None else default_output_dir(config_path, command)
    named = "--out" if out is not None else None  # how a path too long for the disk is named
    return session.hold(claim_output_dir(target, overwrite=overwrite, resume=resume, name=named))


def _load(
    config_path: Path, overrides: Sequence[str] | None, *, check_sweep: bool = False
) -> ExperimentConfig:
    """The config file with its ``--set`` overrides; a ``module:NAME`` scenario reference is
    looked for beside the file first, then in the current directory. Only ``rfggd sweep``
    checks the sweep block (``check_sweep``); the other commands set an unusable one aside
    (``ExperimentConfig.sweep_problems``)."""
    from rfggd_cli.config import load_config
    from rfggd_cli.config.registry import reference_dirs

    with reference_dirs(config_path.parent):
        return load_config(config_path, overrides or (), check_sweep=check_sweep)


def _formats(text: str | None) -> list[str] | None:
    """``--format png,pdf`` as a list (None without the option); ConfigError if unknown."""
    if text is None:
        return None
    from rfggd_cli.config.figures import parse_formats

    try:
        return parse_formats(text)
    except ValueError as exc:
        raise ConfigError(f"--format: {exc}") from None


def _with_format(overrides: Sequence[str] | None, text: str | None) -> list[str]:
    """The ``--set`` overrides, with ``figures.format`` set by ``--format`` (after them)."""
    formats = _formats(text)
    extra = [f"figures.format=[{', '.join(formats)}]"] if formats else []
    return [*(overrides or ()), *extra]


def _checked(experiment: ExperimentConfig, *, run: bool = True) -> None:
    """Build a scenario of the user's own and run one step of it
    (:mod:`rfggd_cli.scenarios.check`), before a command prepares its directory or computes
    anything. A command that ``run``s needs a value of every run-time signal."""
    from rfggd_cli.config.signals import missing_signals
    from rfggd_cli.scenarios.check import check_config

    if run:
        missing = missing_signals(
            experiment.spec.signal_names(experiment.block), experiment.signals
        )
        if missing:
            raise ConfigError(missing)
    check_config(experiment)


def _note_incomplete(run_dir: Path) -> None:
    """One line if the directory is marked INTERRUPTED (its figures show what it holds)."""
    from rfggd_cli.rundir import interruption

    reason = interruption(run_dir)
    if reason is not None:
        print_note(f"{run_dir}: incomplete (INTERRUPTED: {reason}); drawing what it holds")


def _echo_result(result: Any, out: Path, label: str) -> None:
    """Print a result's ``summary_lines()`` (if it has them) and where the artifacts are."""
    summary = getattr(result, "summary_lines", None)
    if callable(summary):
        for line in summary():
            typer.echo(line)
    typer.echo(f"{label}: {out}")


# -- commands ---------------------------------------------------------------------------------


@app.command()
@reflowed
def run(
    ctx: typer.Context,
    config: ConfigArg,
    overrides: SetOpt = None,
    out: OutOpt = None,
    overwrite: OverwriteOpt = False,
    figure_format: FormatOpt = None,
    workers: RunWorkersOpt = None,
    scheduler: RunSchedulerOpt = None,
    resume: RunResumeOpt = False,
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
    with reported(debug) as session:
        check_cluster_options(scheduler, workers)
        if resume and out is None:
            raise ConfigError("--resume: give --out DIR, the run directory to continue")
        experiment = _load(config, _with_format(overrides, figure_format))
        method = experiment.adaptation.method
        require_method(method, f"adaptation.method {method}")
        if scheduler is not None:
            check_scheduler_address(scheduler)
        _checked(experiment)
        _output_dir(session, config, "run", out, overwrite=overwrite, resume=resume)
        with figure_drawer(ctx) as figures:  # the job is imported after the fork
            from rfggd_cli.experiment import run_experiment

            result = run_experiment(
                experiment, out_dir=session.out, progress=bars(not quiet), resume=resume,
                workers=workers, scheduler=scheduler, figures=figures,
            )  # fmt: skip
        if not quiet:
            _echo_result(result, session.out, "run directory")


@app.command()
@reflowed
def sweep(
    ctx: typer.Context,
    config: ConfigArg,
    overrides: SetOpt = None,
    out: OutOpt = None,
    scheduler: SweepSchedulerOpt = None,
    workers: SweepWorkersOpt = None,
    resume: SweepResumeOpt = False,
    overwrite: OverwriteOpt = False,
    figure_format: FormatOpt = None,
    quiet: QuietOpt = False,
    debug: DebugOpt = False,
) -> None:
    """Sweep the grid of the config's sweep block into a time-to-infeasibility heatmap."""
    with reported(debug) as session:
        check_cluster_options(scheduler, workers)
        if resume and out is None:
            raise ConfigError("--resume: give --out DIR, the sweep directory to continue")
        experiment = _load(config, _with_format(overrides, figure_format), check_sweep=True)
        if experiment.sweep is None:
            from rfggd_cli.sweep import NO_SWEEP

            raise ConfigError(NO_SWEEP)
        experiment = with_cluster(experiment, scheduler, workers)
        assert experiment.sweep is not None
        require_cluster(experiment.sweep.scheduler, experiment.sweep.workers, "sweep.")
        _checked(experiment)
        _output_dir(session, config, "sweep", out, overwrite=overwrite, resume=resume)
        with figure_drawer(ctx) as figures:  # the job is imported after the fork
            from rfggd_cli.sweep import run_sweep

            result = run_sweep(
                experiment, out_dir=session.out, progress=bars(not quiet),
                scheduler=experiment.sweep.scheduler, workers=experiment.sweep.workers,
                resume=resume, figures=figures,
            )  # fmt: skip
        if not quiet:
            _echo_result(result, session.out, "sweep directory")


@app.command()
@reflowed
def compare(
    ctx: typer.Context,
    config: ConfigArg,
    horizons: HorizonsOpt = None,
    methods: MethodsOpt = None,
    budget: BudgetOpt = DEFAULT_BUDGET,
    seeds: SeedsOpt = DEFAULT_SEEDS,
    workers: CompareWorkersOpt = None,
    scheduler: CompareSchedulerOpt = None,
    sensitivity_cost: SensitivityCostOpt = None,
    overrides: SetOpt = None,
    out: OutOpt = None,
    overwrite: OverwriteOpt = False,
    figure_format: FormatOpt = None,
    quiet: QuietOpt = False,
    debug: DebugOpt = False,
) -> None:
    """Compare online look-ahead horizons (--horizons) and/or adaptation methods under one
    budget (--methods), one table each, in one directory."""
    with reported(debug) as session:
        if horizons is None and methods is None:
            from rfggd_cli.compare import NOTHING_ASKED

            raise ConfigError(NOTHING_ASKED)
        check_cluster_options(scheduler, workers)
        steps = parse_horizons(horizons) if horizons is not None else []
        names = parse_methods(methods) if methods is not None else []
        charge = parse_sensitivity_cost(sensitivity_cost)
        check_budget(budget, seeds, names)
        experiment = _load(config, _with_format(overrides, figure_format))
        _checked(experiment)
        _output_dir(session, config, "compare", out, overwrite=overwrite)
        with figure_drawer(ctx) as figures:  # the job is imported after the fork
            from rfggd_cli.compare import run_compare

            result = run_compare(
                experiment, horizons=steps, methods=names, budget=budget, seeds=seeds,
                workers=workers, scheduler=scheduler, sensitivity_cost=charge,
                out_dir=session.out, progress=bars(not quiet), figures=figures,
            )  # fmt: skip
        if not quiet:
            _echo_result(result, session.out, "compare directory")


@app.command()
@reflowed
def plot(
    run_dir: RunDirArg,
    figure_format: FormatOpt = None,
    quiet: QuietOpt = False,
    debug: DebugOpt = False,
) -> None:
    """Redraw the figures of a run directory from its CSV files (in the formats of its
    figures.format, or of --format)."""
    with reported(debug) as session:
        formats = _formats(figure_format)
        if not run_dir.exists():
            raise ConfigError(f"{run_dir}: no such directory")
        if not run_dir.is_dir():
            raise ConfigError(f"{run_dir}: is not a directory")
        from rfggd_cli.outdir import claim_directory
        from rfggd_cli.plots import redraw

        session.hold(claim_directory(run_dir), output=False)  # no other command writes it now
        _note_incomplete(run_dir)

        written = redraw(run_dir, formats=formats)
        if not quiet:
            for path in written:
                typer.echo(f"wrote {path}")


@app.command()
@reflowed
def validate(
    config: ConfigArg,
    overrides: SetOpt = None,
    quiet: QuietOpt = False,
    debug: DebugOpt = False,
) -> None:
    """Check a config and print it resolved (defaults filled, overrides applied).

    A scenario of your own (a module reference, a plugin) is built and run for one step (its
    model's methods, one QP, one Euler step, one sensitivity pass), so that a mistake in its
    code shows here, not after a run's work.

    Only `rfggd sweep` needs the sweep block: one it would refuse is a note here (one line per
    problem, the line sweep exits with), left out of the printed config, and the exit code is 0,
    as run and compare leave it aside.
    """
    with reported(debug):
        experiment = _load(config, overrides)
        _checked(experiment, run=False)  # signals without values are said, not refused
        for problem in experiment.sweep_problems:
            print_note(f"{problem} ({SWEEP_ASIDE})")
        if not quiet:
            from rfggd_cli.config import dump_config_yaml

            typer.echo(dump_config_yaml(experiment), nl=False)
            for line in experiment.spec.describe(experiment):
                typer.echo(line)
            from rfggd_cli.cli.cones import cone_lines

            for line in cone_lines(experiment):
                typer.echo(line)


def _scenario_table(names: Sequence[str]) -> Table:
    from pydantic import ValidationError
    from rich.table import Table
    from rich.text import Text

    from rfggd_cli.config.registry import find_scenario

    table = Table(caption="* class-K rate (1/s), kept in 0 <= p <= 1/dt")
    table.add_column("scenario", no_wrap=True, style="bold")
    table.add_column("parameters (defaults)", ratio=1)
    table.add_column("description", ratio=2)
    for name in names:
        spec = find_scenario(name)
        assert spec is not None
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
@reflowed
def scenarios(quiet: QuietOpt = False, debug: DebugOpt = False) -> None:
    """List the registered scenarios and their controller parameters."""
    with reported(debug):
        from rfggd_cli.config.registry import scenario_names

        names = scenario_names()
        if quiet:
            for name in names:
                typer.echo(name)
            return
        from rich.console import Console

        Console(highlight=False).print(_scenario_table(names))


__all__ = [
    "compare",
    "plot",
    "run",
    "scenarios",
    "sweep",
    "validate",
]
