"""The options of the commands, each declared once (its flag, metavar and help).

A command's signature names them (``config: ConfigArg, overrides: SetOpt = None, …``); the help
text is what ``rfggd COMMAND --help`` prints.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

ConfigArg = Annotated[
    Path,
    typer.Argument(metavar="CONFIG", help="Experiment YAML file.", show_default=False),
]
RunDirArg = Annotated[
    Path,
    typer.Argument(
        metavar="RUN_DIR", help="A run, sweep or compare directory.", show_default=False
    ),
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
        "--overwrite",
        help="Replace a run already in DIR: remove the files its manifest records "
        "(files rfggd did not write are kept, and never written over).",
    ),
]
FormatOpt = Annotated[
    str | None,
    typer.Option(
        "--format",
        metavar="FORMATS",
        help="Figure formats from png, pdf, svg, e.g. png,pdf: every figure is also written "
        "in each vector format listed, next to its PNG (the PNG always; animations stay GIF). "
        "Sets figures.format.",
        show_default=False,
    ),
]
QuietOpt = Annotated[
    bool,
    typer.Option("--quiet", "-q", help="No progress bars or tables; errors are still printed."),
]
DebugOpt = Annotated[bool, typer.Option("--debug", help="Show tracebacks of errors.")]


def workers_option(help: str) -> typer.models.OptionInfo:
    """``--workers N``: a local Dask cluster of N processes, for what ``help`` says."""
    return typer.Option("--workers", min=1, metavar="N", show_default=False, help=help)


def scheduler_option(help: str) -> typer.models.OptionInfo:
    """``--scheduler ADDR``: an existing Dask scheduler, for what ``help`` says."""
    return typer.Option("--scheduler", metavar="ADDR", show_default=False, help=help)


RunWorkersOpt = Annotated[
    int | None,
    workers_option(
        "Monte Carlo chunks (uncertainty block) on a local Dask cluster of N processes."
    ),
]
RunSchedulerOpt = Annotated[
    str | None,
    scheduler_option("Monte Carlo chunks on the Dask scheduler at ADDR (tcp://host:8786)."),
]
RunResumeOpt = Annotated[
    bool,
    typer.Option(
        "--resume",
        help="Continue the interrupted run in --out DIR, reusing its finished Monte Carlo chunks.",
    ),
]
SweepSchedulerOpt = Annotated[
    str | None, scheduler_option("Address of a running Dask scheduler, e.g. tcp://host:8786.")
]
SweepWorkersOpt = Annotated[
    int | None, workers_option("Start a local Dask cluster of N worker processes.")
]
SweepResumeOpt = Annotated[
    bool, typer.Option("--resume", help="Continue the interrupted sweep in --out DIR.")
]
HorizonsOpt = Annotated[
    str | None,
    typer.Option(
        "--horizons",
        metavar="H1,H2,...",
        show_default=False,
        help="Comma-separated online look-ahead horizons in steps, e.g. 0,1,5,10 "
        "(a scenario with a reward): horizons.csv and the scenario's figures.",
    ),
]
MethodsOpt = Annotated[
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
]
BudgetOpt = Annotated[int, typer.Option("--budget", min=1, help="Rollouts each method may use.")]
SeedsOpt = Annotated[int, typer.Option("--seeds", min=1, help="Seeds of each seeded method.")]
CompareWorkersOpt = Annotated[
    int | None,
    workers_option("Run the methods' seeds on a local Dask cluster of N processes."),
]
CompareSchedulerOpt = Annotated[
    str | None,
    scheduler_option("Run the methods' seeds on the Dask scheduler at ADDR (tcp://host:8786)."),
]
SensitivityCostOpt = Annotated[
    str | None,
    typer.Option(
        "--sensitivity-cost",
        metavar="C|measured",
        show_default=False,
        help="Rollouts a sensitivity pass is charged (default: 1, a fixed figure, so the same "
        "command gives the same table); 'measured' charges its wall time over one rollout's, "
        "which varies from run to run.",
    ),
]
InitNameArg = Annotated[
    str | None,
    typer.Argument(
        metavar="NAME",
        help="A shipped config, by name: acc, car, leader_follower, … (rfggd init --list).",
        show_default=False,
    ),
]
InitDirArg = Annotated[
    Path,
    typer.Argument(
        metavar="DIR",
        help="Directory to write NAME.yaml into (created if missing; default: the current one).",
        show_default=False,
    ),
]
InitListOpt = Annotated[
    bool, typer.Option("--list", help="List the shipped configs, with what each one is.")
]
InitOverwriteOpt = Annotated[
    bool, typer.Option("--overwrite", help="Replace DIR/NAME.yaml if it exists.")
]

__all__ = [
    "BudgetOpt",
    "CompareSchedulerOpt",
    "CompareWorkersOpt",
    "ConfigArg",
    "DebugOpt",
    "FormatOpt",
    "HorizonsOpt",
    "InitDirArg",
    "InitListOpt",
    "InitNameArg",
    "InitOverwriteOpt",
    "MethodsOpt",
    "OutOpt",
    "OverwriteOpt",
    "QuietOpt",
    "RunDirArg",
    "RunResumeOpt",
    "RunSchedulerOpt",
    "RunWorkersOpt",
    "SeedsOpt",
    "SensitivityCostOpt",
    "SetOpt",
    "SweepResumeOpt",
    "SweepSchedulerOpt",
    "SweepWorkersOpt",
]
