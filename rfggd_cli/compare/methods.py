r"""``rfggd compare --methods``: every method under the same budget on the same problem.

The problem is the config's closed loop over ``steps`` from x₀ (offline; the config's
adaptation settings apply, except that ``rfggd``, ``rfggd_paper`` and ``rfggd_unconstrained``
run without global starts and ``rfggd_starts`` with them), scored by
:func:`rfggd_cli.adapt.assess.objective`. Each method runs with a budget of ``budget`` rollouts,
RFGGD's sensitivity passes charged ``c`` rollouts each (:func:`sensitivity_charge`): one by
default (:data:`~rfggd_cli.adapt.settings.SENSITIVITY_COST`, a fixed figure, so that the same
command gives the same table), a given number, or with ``"measured"`` their wall time over a
rollout's (:func:`~rfggd_cli.adapt.method.measure_sensitivity_cost`; it varies from run to run,
and where the budget binds so can the results); the charge and its kind are stated in the table
and in ``metrics.json`` (``sensitivity_cost``, ``sensitivity_charge``). Once per seed
for seeded methods (``random``, ``cmaes``, ``optuna``, RFGGD with starts) and once for the
deterministic ones (``constant``, ``grid``, RFGGD without starts). With ``workers`` or
``scheduler`` the runs go to Dask (one task per method and seed); results do not depend on
where they ran.

Artifacts: ``compare.csv`` (one row per method and seed: rollouts, sensitivity passes, budget
used, budget used when its best was first found, wall seconds, time to infeasibility, feasible,
reward sum, objective, the final θ, why it stopped), ``best_so_far.csv`` (method, seed, budget
used, best objective so far: one row per evaluated candidate), ``best_so_far.png`` (median and
inter-quartile band per method over the budget, log-x), ``compare.md`` (the table printed, one
row per method) and ``metrics.json``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rfggd_cli import cluster
from rfggd_cli.adapt.assess import objective
from rfggd_cli.adapt.method import Problem, make_method, measure_sensitivity_cost, run_method
from rfggd_cli.adapt.registry import method_settings
from rfggd_cli.adapt.settings import MEASURED, SENSITIVITY_COST, AdaptSettings
from rfggd_cli.artifacts import write_csv_atomic, write_text_atomic
from rfggd_cli.config import ExperimentConfig, config_to_dict, parse_config
from rfggd_cli.control.scenario import Scenario
from rfggd_cli.errors import ConfigError
from rfggd_cli.progress import SILENT, Progress
from rfggd_cli.rundir import BEST_SO_FAR, COMPARE, COMPARE_TABLE
from rfggd_cli.scenarios import build_scenario

COLUMNS = [
    "method", "seed", "rollouts", "sensitivity_passes", "budget_used", "budget_to_best",
    "wall_seconds", "time_to_infeasibility", "feasible", "reward_sum", "objective", "stop_reason",
]  # fmt: skip
TRACE_COLUMNS = ["method", "seed", "budget_used", "best_objective"]
# what the first line of compare.md says of each kind of charge (metrics: sensitivity_charge)
CHARGES = {
    "fixed": "the fixed default; --sensitivity-cost measured charges its measured wall time",
    "given": "set by --sensitivity-cost",
    MEASURED: "its measured wall time, which varies from run to run",
}
SensitivityCost = float | str | None  # a number of rollouts, "measured", or None: the default


def sensitivity_charge(
    cost: SensitivityCost, config: ExperimentConfig, scenario: Scenario
) -> tuple[float, str]:
    """(rollouts a sensitivity pass is charged, the kind of charge: ``fixed``, ``given`` or
    ``measured``) for ``cost`` (module docstring)."""
    if cost is None:
        return SENSITIVITY_COST, "fixed"
    if cost == MEASURED:
        probe = Problem(scenario, config.steps, backend=config.controller.backend)
        return measure_sensitivity_cost(probe), MEASURED
    if isinstance(cost, str) or not (math.isfinite(cost) and cost >= 0):
        raise ConfigError(
            f"sensitivity_cost: expected a number of rollouts >= 0 or {MEASURED!r}, got {cost!r}"
        )
    return float(cost), "given"


@dataclass
class MethodsResult:
    """Rows of compare.csv, the traces of best_so_far.csv, the Markdown table, the metrics."""

    rows: list[dict[str, Any]]
    traces: list[list[Any]]
    table: str
    metrics: dict[str, Any]

    def summary_lines(self) -> list[str]:
        return self.table.splitlines()


def run_one(
    config: ExperimentConfig, scenario: Scenario, method: str, seed: int, budget: int,
    cost: float,
) -> dict[str, Any]:  # fmt: skip
    """One method with one seed on the config's closed loop (offline, from x₀)."""
    settings = dataclasses.replace(compared_settings(config, method), seed=seed)
    problem = Problem(scenario, config.steps, backend=config.controller.backend,
                      budget=budget, sensitivity_cost=cost, seed=seed)  # fmt: skip
    run = run_method(make_method(method, settings), problem)
    best = run.result
    trace, top = [], -math.inf
    for used, value in problem.trace:
        top = max(top, value)
        trace.append([method, seed, used, top])
    final = objective(best, config.steps)
    to_best = next((used for _, _, used, value in trace if value >= final), problem.used)
    theta = {f"theta_{n}": float(v) for n, v in zip(scenario.param_names, best.theta, strict=True)}
    return {
        "row": {
            "method": method,
            "seed": seed,
            "rollouts": problem.rollouts,
            "sensitivity_passes": problem.passes,
            "budget_used": problem.used,
            "budget_to_best": to_best,
            "wall_seconds": run.wall_seconds,
            "time_to_infeasibility": best.T,
            "feasible": best.T >= config.steps,
            "reward_sum": best.reward if scenario.reward is not None else None,
            "objective": final,
            "stop_reason": run.method.stop_reason,
            **theta,
        },
        "trace": trace,
        "seeded": bool(run.method.seeded),
    }


def _task(
    config_data: dict[str, Any], method: str, seed: int, budget: int, cost: float
) -> dict[str, Any]:
    """One method with one seed as a Dask task: plain data in, plain data out."""
    config = parse_config({**config_data, "seed": seed})
    return run_one(config, build_scenario(config), method, seed, budget, cost)


def compare_methods(
    config: ExperimentConfig,
    scenario: Scenario,
    *,
    methods: Sequence[str],
    budget: int,
    seeds: int,
    progress: Progress = SILENT,
    workers: int | None = None,
    scheduler: str | None = None,
    sensitivity_cost: SensitivityCost = None,
) -> MethodsResult:
    """Run every method (and seed) under ``budget`` rollouts (module docstring) on the
    config's ``scenario``; ``sensitivity_cost``: see :func:`sensitivity_charge`."""
    data = config_to_dict(config)  # what a Dask task rebuilds the config from (offline)
    data.pop("sweep", None)
    data["adaptation"] = {**data.get("adaptation", {}), "mode": "offline"}
    sensitivity_cost, charge = sensitivity_charge(sensitivity_cost, config, scenario)
    seeded = {m: _is_seeded(m, config) for m in methods}
    tasks = {(m, s): (m, s, budget, sensitivity_cost) for m in methods
             for s in (range(seeds) if seeded[m] else range(1))}  # fmt: skip
    results: dict[Any, dict[str, Any]] = {}
    with progress.task("methods × seeds", total=len(tasks)) as bar:

        def done(key: Any, value: dict[str, Any]) -> None:
            results[key] = value
            bar.advance()

        if workers is None and scheduler is None:
            for key, args in tasks.items():
                done(key, run_one(config, scenario, *args))
        else:
            remote = {key: (data, *args) for key, args in tasks.items()}
            cluster.run_tasks(_task, remote, done, scheduler=scheduler, workers=workers,
                      name="rfggd-method")  # fmt: skip
    ordered = [results[k] for k in tasks]
    rows = [r["row"] for r in ordered]
    traces = [line for r in ordered for line in r["trace"]]
    table = markdown_table(rows, config.steps, budget, sensitivity_cost, charge)
    metrics = {
        "methods": list(methods),
        "budget": budget,
        "seeds": seeds,
        "sensitivity_cost": sensitivity_cost,
        "sensitivity_charge": charge,
    }
    return MethodsResult(rows, traces, table, metrics)


def write_methods(out_dir: Path, result: MethodsResult, scenario: Scenario) -> list[Path]:
    """compare.csv, best_so_far.csv and compare.md into ``out_dir``; returns the paths."""
    columns = COLUMNS + [f"theta_{n}" for n in scenario.param_names]
    write_csv_atomic(out_dir / COMPARE, columns, [[r[c] for c in columns] for r in result.rows])
    write_csv_atomic(out_dir / BEST_SO_FAR, TRACE_COLUMNS, result.traces)
    write_text_atomic(out_dir / COMPARE_TABLE, result.table + "\n")
    return [out_dir / n for n in (COMPARE, BEST_SO_FAR, COMPARE_TABLE)]


def compared_settings(config: ExperimentConfig, method: str) -> AdaptSettings:
    """The config's adaptation settings for one compared method: ``rfggd``, ``rfggd_paper`` and
    ``rfggd_unconstrained`` run without global starts (``rfggd_starts`` is RFGGD with them), so
    that the table separates what the starts and the local method each buy (the table of
    methods says which: :func:`rfggd_cli.adapt.registry.method_settings`)."""
    return method_settings(method, config.adapt_settings(), compared=True)


def _is_seeded(method: str, config: ExperimentConfig) -> bool:
    return bool(make_method(method, compared_settings(config, method)).seeded)


def markdown_table(
    rows: Sequence[dict[str, Any]], steps: int, budget: int, cost: float, charge: str = "given"
) -> str:
    """One row per method: seeds, feasible seeds, median [IQR] time to infeasibility, median
    reward, median budget used (in all, and when the method's best was first found) and wall
    seconds; above it the budget and the sensitivity charge (``charge``: its kind, CHARGES)."""
    lines = [
        f"Budget {budget} rollouts; a sensitivity pass is charged {cost:.2f} rollouts "
        f"({CHARGES[charge]}); horizon {steps} steps.",
        "",
        "| method | seeds | feasible | time to infeasibility, median [IQR] | reward sum, median "
        "| budget used, median | budget to its best, median | wall s, median |",
        "|---|---|---|---|---|---|---|---|",
    ]
    by: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        by.setdefault(r["method"], []).append(r)
    for method, group in by.items():
        T = np.array([g["time_to_infeasibility"] for g in group], dtype=float)
        q1, med, q3 = np.percentile(T, [25, 50, 75])
        rewards = [g["reward_sum"] for g in group if g["reward_sum"] is not None]
        reward = f"{np.median(rewards):.4g}" if rewards else "–"
        used = np.median([g["budget_used"] for g in group])
        to_best = np.median([g["budget_to_best"] for g in group])
        wall = np.median([g["wall_seconds"] for g in group])
        feasible = sum(bool(g["feasible"]) for g in group)
        lines.append(
            f"| {method} | {len(group)} | {feasible} of {len(group)} | {med:g} [{q1:g}, {q3:g}] "
            f"| {reward} | {used:.0f} | {to_best:.0f} | {wall:.2f} |"
        )
    return "\n".join(lines)


__all__ = [
    "CHARGES",
    "MethodsResult",
    "SensitivityCost",
    "compare_methods",
    "compared_settings",
    "markdown_table",
    "run_one",
    "sensitivity_charge",
    "write_methods",
]
