"""``rfggd compare --horizons``: the same scenario with several online look-aheads H.

H = 0 runs the constant parameters; H > 0 runs online RFGGD with an H-step look-ahead
(:mod:`rfggd_cli.online`), everything else as configured. Every look-ahead changes only the
adaptation, so one scenario serves them all. One row per horizon (``horizons.csv``: horizon,
feasible_steps, reward_sum, reward_mean, min_barrier, wall_seconds) and one trajectory table
each (``trajectory_H<h>.csv``); the scenario's figures draw them (the leader-follower's Fig. 5
panels and animation).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from rfggd_cli.closed_loop import Rollout, rollout
from rfggd_cli.config import ExperimentConfig, config_to_dict, parse_config
from rfggd_cli.control.scenario import Scenario
from rfggd_cli.errors import ConfigError
from rfggd_cli.metrics import reward_stats
from rfggd_cli.online import run_online
from rfggd_cli.progress import SILENT, Progress
from rfggd_cli.tables import Table, trajectory_table

COLUMNS = ["horizon", "feasible_steps", "reward_sum", "reward_mean", "min_barrier", "wall_seconds"]


def horizon_config(config: ExperimentConfig, horizon: int) -> ExperimentConfig:
    """The config with look-ahead H (method rfggd for H > 0, none for H = 0)."""
    data = config_to_dict(config)
    data.pop("sweep", None)
    data.setdefault("adaptation", {})
    data["adaptation"]["horizon"] = int(horizon)
    data["adaptation"]["mode"] = "online"
    data["adaptation"]["method"] = "rfggd" if horizon > 0 else "none"
    return parse_config(data)


def _closed_loop(
    config: ExperimentConfig, scenario: Scenario, progress: Progress
) -> tuple[Rollout, np.ndarray | None]:
    """The closed loop of one look-ahead's config, and its per-step θ (online RFGGD)."""
    a = config.adaptation
    if a.is_online():
        online = run_online(scenario, config.steps, a.horizon, config.adapt_settings(),
                            progress=progress)  # fmt: skip
        return online.roll, online.theta_path
    return rollout(scenario, scenario.theta0, config.steps,
                   backend=config.controller.backend), None  # fmt: skip


def _row(horizon: int, scenario: Scenario, roll: Rollout, wall: float) -> dict[str, Any]:
    T = int(roll.time_to_infeasibility[0])
    reward_sum, reward_mean = reward_stats(scenario, roll)
    hs = [np.asarray(b.value(roll.t[:T], roll.x[:T, 0])) for b in scenario.controller.barriers]
    return {
        "horizon": int(horizon),
        "feasible_steps": T,
        "reward_sum": reward_sum,
        "reward_mean": reward_mean,
        "min_barrier": float(np.min(hs)) if T else float("nan"),
        "wall_seconds": wall,
    }


def compare_horizons(
    config: ExperimentConfig, scenario: Scenario, horizons: Sequence[int], *,
    progress: Progress = SILENT,
) -> tuple[list[dict[str, Any]], dict[int, Table]]:  # fmt: skip
    """Run every look-ahead; returns the rows of horizons.csv and each trajectory table."""
    if scenario.reward is None:
        raise ConfigError(
            f"scenario: --horizons runs online adaptation, which improves a reward; scenario "
            f"{config.scenario} has none (compare --methods works without one, or sweep "
            f"adaptation.horizon)"
        )
    rows: list[dict[str, Any]] = []
    tables = {}
    for h in horizons:
        t0 = time.perf_counter()
        roll, theta_path = _closed_loop(horizon_config(config, h), scenario, progress)
        wall = time.perf_counter() - t0
        tables[h] = trajectory_table(scenario, roll, 0, theta_path)
        rows.append(_row(h, scenario, roll, wall))
    return rows, tables


__all__ = ["COLUMNS", "compare_horizons", "horizon_config"]
