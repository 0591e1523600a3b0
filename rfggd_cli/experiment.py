"""``run_experiment(config) -> RunResult``: one scenario run, with its adaptation, as artifacts.

* ``adaptation.method: none`` — one closed-loop rollout with the configured θ.
* ``method: rfggd``, ``mode: offline`` — RFGGD (:mod:`rfggd_cli.adapt`) on the fixed horizon
  ``steps`` from x₀, at most ``iterations`` iterations (after ``starts`` global starts, if
  asked); the run reports the initial and the adapted θ. For two-parameter scenarios the
  time-to-infeasibility map over the parameter box (the config's ``sweep`` grid if it is over the
  parameters and covers the iterates, else 60 × 60 log-spaced from 0.05 to the parameter bound)
  is computed as the background of the iterates figure.
* ``method: rfggd``, ``mode: online`` — receding-horizon adaptation (:mod:`rfggd_cli.online`):
  RFGGD on an H-step look-ahead before every control step (H = ``horizon``; H = 0 keeps θ
  constant). The same run with constant θ₀ is written beside it (``trajectory_initial.csv``)
  for the comparison figure and animation.

Artifacts (DESIGN.md §6): config.yaml first, trajectory.csv (+ trajectory_initial.csv,
iterations.csv, heatmap.csv for an offline adaptation), figures, and metrics.json last.
``wall_seconds`` counts the computation and CSV writing, not figure drawing.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from rfggd_cli.adapt.assess import limiting_at_failure
from rfggd_cli.adapt.method import Problem, make_method, run_method
from rfggd_cli.adapt.registry import VARIANT_OF
from rfggd_cli.adapt.rfggd import AdaptResult, AdaptSettings, adapt_result
from rfggd_cli.artifacts import write_csv_atomic, write_text_atomic
from rfggd_cli.config import ExperimentConfig, dump_config_yaml
from rfggd_cli.figure_process import draw_figures_early
from rfggd_cli.progress import progress_bar
from rfggd_cli.rollout import Rollout, rollout
from rfggd_cli.rundir import finish_directory
from rfggd_cli.scenarios import Scenario, build_scenario
from rfggd_cli.tables import iterations_table, trajectory_table
from rfggd_cli.uncertainty import run_robustness

DEFAULT_BUDGET = 200  # rollouts of a black-box method when adaptation.budget is not set
LATER_ARTIFACTS = ("heatmap.csv", "robust_iterations.csv", "robustness.csv")  # after early figures


@dataclass
class RunResult:
    """What a run produced: the metrics (as written to metrics.json) and the artifact paths."""

    metrics: dict[str, Any]
    out_dir: Path | None
    roll: Rollout
    adaptation: AdaptResult | None = None
    theta_path: np.ndarray | None = None  # per-step θ of an online adaptation (steps, n_θ)
    files: list[Path] = field(default_factory=list)

    def summary_lines(self) -> list[str]:
        m = self.metrics
        lines = []
        if "initial_time_to_infeasibility" in m:
            lines.append(
                f"time to infeasibility: {m['initial_time_to_infeasibility']} -> "
                f"{m['final_time_to_infeasibility']} of {m['max_steps']} steps "
                f"in {m['iterations']} iterations"
            )
            lines.append(f"params: {_fmt(m['params_initial'])} -> {_fmt(m['params_final'])}")
            limit = (m.get("info") or {}).get("max_feasible_steps")
            if limit is not None and m["final_time_to_infeasibility"] >= limit:
                lines.append(f"the physical limit: no θ is feasible for more than {limit} steps")
            elif m["final_time_to_infeasibility"] < m["max_steps"]:
                lines.append(
                    f"not feasible: no θ found that keeps all {m['max_steps']} steps feasible; "
                    f"the best reaches {m['final_time_to_infeasibility']} steps "
                    f"(stopped: {m['stop_reason']}; limited by {_limiting(m)})"
                )
        elif "horizon" in m:
            tti = m["time_to_infeasibility"]
            const = m.get("constant_time_to_infeasibility")
            lines.append(
                f"online RFGGD, H = {m['horizon']}: feasible for {tti} of {m['max_steps']} steps"
                + (f" (constant θ: {const})" if const is not None else "")
                + f"; {m['accepted_updates']} accepted updates"
            )
            lines.append(f"params: {_fmt(m['params_initial'])} -> {_fmt(m['params_final'])}")
            if m.get("constant_reward_mean") is not None:
                lines.append(
                    f"reward mean: {m['reward_mean']:.4g} "
                    f"(constant θ: {m['constant_reward_mean']:.4g})"
                )
                return [*lines, f"wall time: {m['wall_seconds']:.3f} s"]
        else:
            tti = m["time_to_infeasibility"]
            state = "feasible for all" if m["feasible"] else f"first infeasible at step {tti} of"
            lines.append(f"{state} {m['max_steps']} steps; params {_fmt(m['params'])}")
        if m.get("reward_mean") is not None:
            lines.append(f"reward: sum {m['reward_sum']:.4g}, mean {m['reward_mean']:.4g}")
        lines += _robustness_lines(m)
        lines.append(f"wall time: {m['wall_seconds']:.3f} s")
        return lines


def _robustness_lines(metrics: dict[str, Any]) -> list[str]:
    """One line per θ of metrics["robustness"] (a run with an uncertainty block)."""
    out = []
    where = metrics.get("robustness_workers")
    for label, s in (metrics.get("robustness") or {}).items():
        out.append(
            f"on {s['samples']} samples of the true system{'' if out else where_text(where)}: "
            f"{label} θ feasible {100 * s['feasible_fraction']:.1f} %, safe "
            f"{100 * s['safe_fraction']:.1f} %; 5 % quantiles: infeasible at "
            f"{s['time_to_infeasibility_q05']:g}, unsafe at {s['time_to_unsafe_q05']:g} steps"
        )
    return out


def where_text(workers: int | None) -> str:
    return f" (on a local Dask cluster of {workers} workers)" if workers else ""


def _limiting(metrics: dict[str, Any]) -> str:
    rows = metrics.get("limiting") or []
    return ", ".join(rows) if rows else "a numerical fault"


def _fmt(params: dict[str, float]) -> str:
    return ", ".join(f"{k} = {v:.4g}" for k, v in params.items())


def run_offline(
    config: ExperimentConfig, scenario: Scenario, *, callback: Any = None, seed: int | None = None
) -> AdaptResult:
    """The configured method on the whole horizon from x₀, under ``adaptation.budget``."""
    a = config.adaptation
    budget = a.budget if a.budget is not None else (math.inf if a.uses_rfggd() else DEFAULT_BUDGET)
    settings = adapt_settings(config)
    problem = Problem(scenario, config.steps, backend=config.controller.backend, budget=budget,
                      seed=config.seed if seed is None else seed)  # fmt: skip
    run = run_method(make_method(a.method, settings), problem, callback=callback)
    result = adapt_result(run)
    result.method = a.method
    return result


def adapt_settings(config: ExperimentConfig) -> AdaptSettings:
    """The RFGGD settings of a config: every ``adaptation:`` key AdaptSettings knows, the QP
    backend of ``controller.backend`` and the config's ``seed`` (global starts)."""
    a = config.adaptation
    names = [f.name for f in fields(AdaptSettings) if f.name not in ("backend", "seed")]
    values = {n: getattr(a, n) for n in names}
    values["variant"] = VARIANT_OF.get(a.method, a.variant)
    return AdaptSettings(**values, seed=config.seed, backend=config.controller.backend)


def base_metrics(config: ExperimentConfig, scenario: Scenario, roll: Rollout) -> dict[str, Any]:
    """Metrics every run has (DESIGN.md §6)."""
    tti = int(roll.time_to_infeasibility[0])
    rewards = roll.rewards[:tti, 0]
    has_reward = scenario.reward is not None
    return {
        "scenario": config.scenario,
        "status": "complete",
        "dt": config.dt,
        "max_steps": config.steps,
        "time_to_infeasibility": tti,
        "time_to_infeasibility_seconds": tti * config.dt,
        "feasible": bool(roll.feasible[0]),
        "param_names": list(scenario.param_names),
        "params": scenario.params_dict(roll.theta[0]),
        "states": list(scenario.dynamics.state_names),
        "inputs": list(scenario.dynamics.input_names),
        "certificates": [c.name for c in scenario.controller.certificates],
        "reward_sum": float(np.sum(rewards)) if has_reward else None,
        "reward_mean": float(np.mean(rewards)) if has_reward and tti else None,
        "limiting": list(limiting_at_failure(scenario, roll, 0)),
        "info": dict(scenario.info),
    }


def run_experiment(
    config: ExperimentConfig,
    *,
    out_dir: Path | None = None,
    progress: bool = False,
    companion: bool = True,
    resume: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
) -> RunResult:
    """Run the configured experiment; write artifacts into ``out_dir`` if given.

    ``companion=False`` skips the constant-θ comparison run of an online adaptation (the
    compare command runs H = 0 itself). With an uncertainty block, θ₀, the adapted θ and the
    robust θ (``adaptation.robust``) are evaluated on ``uncertainty.samples`` Monte Carlo
    samples (:mod:`rfggd_cli.uncertainty`), in chunks, on Dask with ``workers``/``scheduler``,
    reusing the chunks of an interrupted run with ``resume``.
    """
    start = time.perf_counter()
    scenario = build_scenario(config)
    theta0 = scenario.theta0
    a = config.adaptation
    adapted: AdaptResult | None = None
    theta_path = constant = lookahead = None
    if a.uses_rfggd() and a.mode == "online":
        from rfggd_cli.online import run_online

        online = run_online(
            scenario, config.steps, a.horizon, adapt_settings(config), progress=progress
        )
        roll, theta_path, extra = online.roll, online.theta_path, online.metrics(scenario)
        lookahead = online.lookahead
        if companion:
            constant = rollout(scenario, theta0, config.steps, backend=config.controller.backend)
            T0 = int(constant.time_to_infeasibility[0])
            extra["constant_time_to_infeasibility"] = T0
            if scenario.reward is not None and T0:
                extra["constant_reward_mean"] = float(np.mean(constant.rewards[:T0, 0]))
    elif a.method not in ("none", "constant"):
        with progress_bar(progress, f"{a.method} (offline)") as bar:
            adapted = run_offline(config, scenario, callback=bar.advance)
        roll, extra = adapted.roll, adaptation_metrics(scenario, adapted)
    else:
        roll, extra = rollout(scenario, theta0, config.steps, backend=config.controller.backend), {}
    robust = None
    if a.robust is not None:
        from rfggd_cli.adapt.robust import RobustRFGGD

        base = adapted.theta if adapted is not None else theta0
        robust = RobustRFGGD(config, scenario, adapt_settings(config)).run(base)
        extra["robust"] = {
            "params": scenario.params_dict(robust.theta),
            "iterations": robust.iterations,
            "stop_reason": robust.stop_reason,
            "rollouts": robust.rollouts,
            "sensitivity_passes": robust.sensitivity_passes,
        }
    metrics = base_metrics(config, scenario, roll) | extra
    result = RunResult(metrics, out_dir, roll, adapted, theta_path)
    labelled = {"initial": theta0}
    if adapted is not None:
        labelled["adapted"] = adapted.theta
    if robust is not None:
        labelled["robust"] = robust.theta
    if out_dir is None:
        if config.uncertainty is not None:
            found = run_robustness(config, labelled, workers=workers, scheduler=scheduler)
            metrics["robustness"] = found.summary
            if found.auto_workers:
                metrics["robustness_workers"] = found.auto_workers
        metrics["wall_seconds"] = time.perf_counter() - start
        return result
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out_dir / "config.yaml", dump_config_yaml(config))
    table = trajectory_table(scenario, roll, 0, theta_path, lookahead)
    _write(out_dir / "trajectory.csv", table, result)
    if constant is not None:  # the constant-parameter run, for the comparison figures
        _write(out_dir / "trajectory_initial.csv", trajectory_table(scenario, constant), result)
    if adapted is not None:
        _write(
            out_dir / "trajectory_initial.csv",
            trajectory_table(scenario, adapted.initial_roll),
            result,
        )
        _write(out_dir / "iterations.csv", iterations_table(scenario, adapted.history), result)
    # the figures of the CSVs above, drawn by the command's figure process (if it has one)
    # while the artifacts still to come are computed
    draw_figures_early(out_dir, metrics, pending=LATER_ARTIFACTS)
    if adapted is not None and len(scenario.param_names) == 2:
        from rfggd_cli.sweep import parameter_heatmap

        pts = np.array([c.theta for c in adapted.history])
        _write(out_dir / "heatmap.csv", parameter_heatmap(config, scenario, pts), result)
    if robust is not None:
        _write(
            out_dir / "robust_iterations.csv", iterations_table(scenario, robust.history), result
        )
    if config.uncertainty is not None:
        found = run_robustness(config, labelled, out_dir=out_dir, resume=resume,
                               workers=workers, scheduler=scheduler, progress=progress)  # fmt: skip
        metrics["robustness"] = found.summary
        metrics["robustness_chunks"] = {"computed": found.computed_chunks,
                                        "resumed": found.resumed_chunks}  # fmt: skip
        if found.auto_workers:
            metrics["robustness_workers"] = found.auto_workers
        result.files.append(out_dir / "robustness.csv")
    result.files += finish_directory(out_dir, metrics, start)
    return result


def _write(path: Path, table: tuple[list[str], list[list]], result: RunResult) -> None:
    write_csv_atomic(path, table[0], table[1])
    result.files.append(path)


def adaptation_metrics(scenario: Scenario, res: AdaptResult) -> dict[str, Any]:
    """The adaptation part of metrics.json (DESIGN.md §6)."""
    accepted = [c for c in res.history if c.accepted]
    return {
        "adaptation": res.method,
        "initial_time_to_infeasibility": res.initial_time_to_infeasibility,
        "final_time_to_infeasibility": res.final_time_to_infeasibility,
        "iterations": res.iterations,
        "accepted_steps": len([c for c in accepted if c.iteration > 0]),
        "candidates": len([c for c in res.history if c.iteration > 0]),
        "stop_reason": res.stop_reason,
        "rollouts": res.rollouts,
        "sensitivity_passes": res.sensitivity_passes,
        "starts": 0 if res.start_thetas is None else len(res.start_thetas),
        "start": res.start,
        "params_initial": scenario.params_dict(res.initial_roll.theta[0]),
        "params_final": scenario.params_dict(res.theta),
        "initial_reward_mean": _reward_mean(scenario, res.initial_roll),
        "time_to_infeasibility_per_iteration": _per_iteration(res),
    }


def _reward_mean(scenario: Scenario, roll: Rollout) -> float | None:
    """Mean reward over the feasible steps of cell 0 (None without a reward or a step)."""
    T = int(roll.time_to_infeasibility[0])
    return float(np.mean(roll.rewards[:T, 0])) if scenario.reward is not None and T else None


def _per_iteration(res: AdaptResult) -> list[int]:
    """Time to infeasibility of the current iterate after each iteration (0 = initial θ₀); with
    global starts, of the iterates of the start the run chose (``res.start``), from its point."""
    mine = [c for c in res.history if c.start == res.start and c.accepted]
    out = [res.initial_time_to_infeasibility]
    current = next((c.time_to_infeasibility for c in mine if c.iteration == 0), out[0])
    for it in range(1, res.iterations + 1):
        acc = [c.time_to_infeasibility for c in mine if c.iteration == it]
        current = acc[-1] if acc else current
        out.append(current)
    return out
