"""``run_compare``: the same problem several ways, one directory, one table each.

* **Look-aheads** (``horizons``): the scenario with several online look-aheads H. H = 0 runs the
  constant parameters; H > 0 runs online RFGGD with an H-step look-ahead
  (:mod:`rfggd_cli.online`), everything else as configured. Writes one ``trajectory_H<h>.csv``
  per horizon and ``horizons.csv`` (horizon, feasible_steps, reward_sum, reward_mean,
  min_barrier, wall_seconds); the scenario's figures draw them (the leader-follower's Fig. 5
  panels and animation).
* **Methods** (``methods``): every adaptation method under the same budget, per seed
  (:mod:`rfggd_cli.compare_methods`): ``compare.csv``, ``best_so_far.csv``, ``best_so_far.png``,
  ``compare.md``.

Both can be asked at once; ``metrics.json`` is written last.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rfggd_cli.artifacts import write_csv_atomic, write_text_atomic
from rfggd_cli.config import ExperimentConfig, config_to_dict, dump_config_yaml, parse_config
from rfggd_cli.errors import ConfigError
from rfggd_cli.experiment import run_experiment
from rfggd_cli.rundir import finish_directory
from rfggd_cli.scenarios import build_scenario
from rfggd_cli.tables import trajectory_table

COLUMNS = ["horizon", "feasible_steps", "reward_sum", "reward_mean", "min_barrier", "wall_seconds"]
HORIZONS_CSV = "horizons.csv"


@dataclass
class CompareResult:
    """One row per horizon (as in horizons.csv), the methods' comparison (if asked) and where
    the artifacts are."""

    rows: list[dict[str, Any]]
    metrics: dict[str, Any]
    out_dir: Path | None
    methods: Any = None  # a compare_methods.MethodsResult
    files: list[Path] = field(default_factory=list)
    tables: dict[int, Any] = field(default_factory=dict)

    def summary_lines(self) -> list[str]:
        lines = []
        if self.rows:
            lines.append(
                f"{'H':>4} {'feasible':>9} {'reward mean':>12} {'min barrier':>12} {'wall s':>8}"
            )
            for r in self.rows:
                mean = r["reward_mean"] if r["reward_mean"] is not None else float("nan")
                lines.append(
                    f"{r['horizon']:>4} {r['feasible_steps']:>9} {mean:>12.4f} "
                    f"{r['min_barrier']:>12.4f} {r['wall_seconds']:>8.2f}"
                )
        if self.methods is not None:
            lines += self.methods.summary_lines()
        return lines


def horizon_config(config: ExperimentConfig, horizon: int) -> ExperimentConfig:
    """The config with look-ahead H (method rfggd for H > 0, none for H = 0)."""
    data = config_to_dict(config)
    data.pop("sweep", None)
    data.setdefault("adaptation", {})
    data["adaptation"]["horizon"] = int(horizon)
    data["adaptation"]["mode"] = "online"
    data["adaptation"]["method"] = "rfggd" if horizon > 0 else "none"
    return parse_config(data)


def compare_horizons(
    config: ExperimentConfig, horizons: Sequence[int], *, progress: bool = False
) -> tuple[list[dict[str, Any]], dict[int, Any]]:
    """Run every look-ahead; returns the rows of horizons.csv and each trajectory table."""
    scenario = build_scenario(config)
    if scenario.reward is None:
        raise ConfigError(
            f"scenario: --horizons runs online adaptation, which improves a reward; scenario "
            f"{config.scenario} has none (compare --methods works without one, or sweep "
            f"adaptation.horizon)"
        )
    rows: list[dict[str, Any]] = []
    tables = {}
    for h in horizons:
        cfg = horizon_config(config, h)
        t0 = time.perf_counter()
        res = run_experiment(cfg, progress=progress, companion=False)
        wall = time.perf_counter() - t0
        sc = build_scenario(cfg)
        tables[h] = trajectory_table(sc, res.roll, 0, res.theta_path)
        m = res.metrics
        T = m["time_to_infeasibility"]
        xs = res.roll.x[:T, 0]
        hs = [np.asarray(b.value(res.roll.t[:T], xs)) for b in sc.controller.barriers]
        rows.append(
            {
                "horizon": int(h),
                "feasible_steps": T,
                "reward_sum": m["reward_sum"],
                "reward_mean": m["reward_mean"],
                "min_barrier": float(np.min(hs)) if T else float("nan"),
                "wall_seconds": wall,
            }
        )
    return rows, tables


def run_compare(
    config: ExperimentConfig,
    *,
    horizons: Sequence[int] = (),
    methods: Sequence[str] = (),
    budget: int = 200,
    seeds: int = 5,
    workers: int | None = None,
    scheduler: str | None = None,
    sensitivity_cost: float | None = None,
    out_dir: Path | None = None,
    progress: bool = False,
) -> CompareResult:
    """Compare look-aheads and/or methods (module docstring); artifacts into ``out_dir``."""
    from rfggd_cli.compare_methods import compare_methods, write_methods

    if not horizons and not methods:
        raise ConfigError("compare: give --horizons, --methods or both")
    start = time.perf_counter()
    scenario = build_scenario(config)
    rows, tables = compare_horizons(config, horizons, progress=progress) if horizons else ([], {})
    metrics: dict[str, Any] = {
        "scenario": config.scenario,
        "kind": "compare",
        "status": "complete",
        "dt": config.dt,
        "max_steps": config.steps,
        "info": dict(scenario.info),
        "param_names": list(scenario.param_names),
        # the names the generic figures draw by (a barriers.png over the horizons)
        "states": list(scenario.dynamics.state_names),
        "inputs": list(scenario.dynamics.input_names),
        "certificates": [c.name for c in scenario.controller.certificates],
    }
    if horizons:
        metrics |= {"horizons": [int(h) for h in horizons], "rows": rows}
    found = None
    if methods:
        found = compare_methods(
            config, methods=methods, budget=budget, seeds=seeds, workers=workers,
            scheduler=scheduler, sensitivity_cost=sensitivity_cost, progress=progress,
        )  # fmt: skip
        metrics |= found.metrics
    result = CompareResult(rows, metrics, out_dir, found, tables=tables)
    if out_dir is None:
        metrics["wall_seconds"] = time.perf_counter() - start
        return result
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out_dir / "config.yaml", dump_config_yaml(config))
    for h, (cols, trows) in tables.items():
        write_csv_atomic(out_dir / f"trajectory_H{h}.csv", cols, trows)
        result.files.append(out_dir / f"trajectory_H{h}.csv")
    if horizons:
        write_csv_atomic(out_dir / HORIZONS_CSV, COLUMNS, [[r[c] for c in COLUMNS] for r in rows])
        result.files.append(out_dir / HORIZONS_CSV)
    if found is not None:
        result.files += write_methods(out_dir, found, scenario)
    result.files += finish_directory(out_dir, metrics, start)
    return result
