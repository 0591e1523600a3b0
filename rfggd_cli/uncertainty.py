r"""Parameters that survive a wrong model: Monte Carlo over the true system.

The controller always uses the nominal model; the **true system** of sample i differs from it
(the ``uncertainty:`` block):

* ``mismatch: {constant: [lo, hi]}``: each listed constant of the scenario drawn uniformly
  (``ScenarioSpec.constants``; the true dynamics and barriers use them,
  ``ScenarioSpec.with_constants``);
* ``disturbance: {state: σ}``: x_{k+1} = x_k + Δt (f + g u + w_k) with w_k,j ~ N(0, σ_j²)
  independent at every step;
* ``x0: {state: [lo, hi]}``: the initial state drawn uniformly (other states nominal).

Sample i is drawn from its own generator ``numpy.random.default_rng([seed, i])`` (constants in
config order, then x₀, then the noise sequence), so a sample is the same whatever chunk or
worker computes it: chunked, Dask and in-process evaluations give the same bytes. With point
ranges and σ = 0 every sample is the nominal system, bit for bit.

Per sample and θ: the time to infeasibility of the QP and the **time to unsafety**, the first
step whose state has a true barrier below zero (``steps + 1``: safe throughout) — a safety
violation can happen while the QP stays feasible. :func:`evaluate` rolls all samples of a chunk
out in one batched rollout per θ; :func:`summarise` gives the feasible and safe fractions and
the quantiles of both times (censored at the horizon).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rfggd_cli import chunks
from rfggd_cli.artifacts import format_cell, write_text_atomic
from rfggd_cli.config import ExperimentConfig, config_to_dict, parse_config
from rfggd_cli.errors import ConfigError
from rfggd_cli.progress import progress_bar
from rfggd_cli.rollout import Rollout, rollout
from rfggd_cli.scenarios import Scenario, build_scenario

CHUNK_DIR = "robustness_chunks"
QUANTILES = (0.05, 0.5, 0.95)


@dataclass(frozen=True)
class Samples:
    """K sampled true systems: ``index`` (K,), ``constants`` name → (K,), ``x0`` (K, n_x),
    ``noise`` (steps, K, n_x) or None."""

    index: np.ndarray
    constants: dict[str, np.ndarray]
    x0: np.ndarray
    noise: np.ndarray | None

    def __len__(self) -> int:
        return int(self.index.size)


def draw(
    config: ExperimentConfig, scenario: Scenario, indices: Sequence[int], *, seed: int
) -> Samples:
    """The samples ``indices`` (module docstring: one generator per sample)."""
    u = config.uncertainty
    assert u is not None
    states = list(scenario.dynamics.state_names)
    n_x, steps = len(states), config.steps
    consts = {name: np.empty(len(indices)) for name in u.mismatch}
    x0 = np.broadcast_to(np.asarray(scenario.x0, dtype=float), (len(indices), n_x)).copy()
    sigma = np.zeros(n_x)
    for name, s in u.disturbance.items():
        sigma[states.index(name)] = s
    noise = np.zeros((steps, len(indices), n_x)) if sigma.any() else None
    for k, i in enumerate(indices):
        rng = np.random.default_rng([seed, int(i)])
        for name, (lo, hi) in u.mismatch.items():
            consts[name][k] = lo + (hi - lo) * rng.random()
        for name, (lo, hi) in u.x0.items():
            x0[k, states.index(name)] = lo + (hi - lo) * rng.random()
        if noise is not None:
            noise[:, k, :] = rng.standard_normal((steps, n_x)) * sigma
    return Samples(np.asarray(indices, dtype=np.int64), consts, x0, noise)


def tile(samples: Samples, P: int) -> Samples:
    """The K samples repeated for P parameter vectors: cell p·K + k is sample k (P·K cells)."""
    noise = None if samples.noise is None else np.tile(samples.noise, (1, P, 1))
    return Samples(
        np.tile(samples.index, P),
        {n: np.tile(v, P) for n, v in samples.constants.items()},
        np.tile(samples.x0, (P, 1)),
        noise,
    )


def truth_of(config: ExperimentConfig, scenario: Scenario, samples: Samples) -> Any:
    """``truth(cells)`` for the rollout: the scenario with the sampled constants of ``cells``
    (None when no constant is uncertain: the true dynamics are the model's)."""
    if not samples.constants:
        return None
    spec = config.spec

    def truth(cells: np.ndarray) -> Scenario:
        return spec.with_constants(scenario, {n: v[cells] for n, v in samples.constants.items()})

    return truth


def rollout_samples(
    config: ExperimentConfig, scenario: Scenario, theta: np.ndarray, samples: Samples, *,
    record: bool = False,
) -> Rollout:  # fmt: skip
    """One batched rollout of θ (n_θ,) on every sample, or of one θ per sample (K, n_θ), the
    time to unsafety tracked."""
    theta = np.asarray(theta, dtype=float)
    thetas = np.broadcast_to(theta, (len(samples), theta.shape[-1]))
    return rollout(
        scenario, thetas, config.steps, x0=samples.x0, backend=config.controller.backend,
        record=record, truth=truth_of(config, scenario, samples), noise=samples.noise,
        safety=True,
    )  # fmt: skip


def columns(config: ExperimentConfig, scenario: Scenario) -> list[str]:
    """robustness.csv: which θ, the sample, its draws, and the two times."""
    u = config.uncertainty
    assert u is not None
    return [
        "theta", "sample", *(f"{n}" for n in u.mismatch), *(f"x0_{n}" for n in u.x0),
        "time_to_infeasibility", "feasible", "time_to_unsafe", "safe",
        *(f"theta_{n}" for n in scenario.param_names),
    ]  # fmt: skip


def evaluate(
    config: ExperimentConfig, thetas: Mapping[str, np.ndarray], indices: Sequence[int]
) -> list[list[str]]:
    """Formatted robustness.csv rows of the samples ``indices`` for every labelled θ (pure:
    the same samples give the same rows)."""
    scenario = build_scenario(config)
    u = config.uncertainty
    assert u is not None
    samples = draw(config, scenario, indices, seed=u.seed)
    states = list(scenario.dynamics.state_names)
    rows = []
    for label, theta in thetas.items():
        roll = rollout_samples(config, scenario, np.asarray(theta, dtype=float), samples)
        for k, i in enumerate(samples.index):
            T, unsafe = int(roll.time_to_infeasibility[k]), int(roll.time_to_unsafe[k])
            cells = [
                label, int(i), *(samples.constants[n][k] for n in u.mismatch),
                *(samples.x0[k, states.index(n)] for n in u.x0),
                T, T >= config.steps, unsafe, unsafe > config.steps, *map(float, theta),
            ]  # fmt: skip
            rows.append([format_cell(c) for c in cells])
    return rows


def _task(config_data: dict, thetas: dict[str, list[float]], indices: list[int]) -> list[list[str]]:
    """Dask task: plain data in, formatted rows out."""
    return evaluate(parse_config(config_data), {k: np.array(v) for k, v in thetas.items()}, indices)


@dataclass
class Robustness:
    """robustness.csv as rows (grouped by chunk, then θ), its columns and the summary."""

    columns: list[str]
    rows: list[list[str]]
    summary: dict[str, dict[str, Any]]
    computed_chunks: int
    resumed_chunks: int
    auto_workers: int | None = None  # the local cluster started because the work was large


AUTO_DASK_SAMPLE_STEPS = 10_000_000  # closed-loop steps (samples × θs × steps) from which an
# evaluation without --workers/--scheduler starts a local Dask cluster itself. In-process, the
# samples are solved as one batch on every core, so the cluster pays late even though its
# forked workers start in ~0.4 s: configs/leader_follower_uncertain.yaml, 3 θs, 2 cores, run
# both ways in one process: 3e6 steps 0.43 s in-process against 0.57 s on 2 workers, 1.2e7
# steps 1.33 s against 1.22 s.


def auto_workers(config: ExperimentConfig, n_thetas: int, n_chunks: int) -> int | None:
    """The local cluster size for a large Monte Carlo evaluation (``uncertainty.auto_workers``
    and at least AUTO_DASK_SAMPLE_STEPS closed-loop steps over at least two chunks, on a
    machine with several cores), else None (in-process)."""
    u = config.uncertainty
    cores = os.cpu_count() or 1
    work = u.samples * n_thetas * config.steps
    if not u.auto_workers or work < AUTO_DASK_SAMPLE_STEPS or n_chunks < 2 or cores < 2:
        return None
    return min(cores, n_chunks)


def run_robustness(
    config: ExperimentConfig,
    thetas: Mapping[str, np.ndarray],
    *,
    out_dir: Path | None = None,
    resume: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = False,
) -> Robustness:
    """Evaluate every labelled θ on ``uncertainty.samples`` samples, in chunks of
    ``uncertainty.chunk_size`` (in-process, or on Dask with ``workers``/``scheduler``, or on a
    local cluster started here when the work is large: :func:`auto_workers`); chunk files in
    ``out_dir/robustness_chunks`` (resumed with ``resume`` when the plan matches). The rows are
    the same on every path."""
    u = config.uncertainty
    if u is None:
        raise ConfigError("uncertainty: the config has no uncertainty block")
    scenario = build_scenario(config)
    cols = columns(config, scenario)
    header = ",".join(cols) + "\n"
    parts = chunks.split(u.samples, u.chunk_size)
    plain = {k: [float(v) for v in np.asarray(t)] for k, t in thetas.items()}
    data = config_to_dict(config)
    plan = {"config_sha256": chunks.digest({**data, "thetas": plain}), "samples": u.samples,
            "chunk_size": u.chunk_size}  # fmt: skip
    store = None if out_dir is None else Path(out_dir) / CHUNK_DIR
    done: dict[int, list[list[str]]] = {}
    if store is not None:
        try:
            old = chunks.read_plan(store)
        except ValueError:
            old = None
        if resume and old == plan:
            done = chunks.resumed_chunks(store, len(parts))
        elif store.is_dir():  # chunks of another plan (or of a run not resumed): never reused
            chunks.clear_chunks(store)
        chunks.write_plan(store, plan)
    resumed = len(done)
    todo = [i for i in range(len(parts)) if i not in done]
    started = None
    if workers is None and scheduler is None:
        workers = started = auto_workers(config, len(plain), len(todo))
    with progress_bar(progress, "Monte Carlo chunks", total=len(parts)) as bar:
        bar.advance(resumed)

        def finish(i: int, rows: list[list[str]]) -> None:
            done[i] = rows
            chunks.save_chunk(store, i, header, rows)
            bar.advance()

        chunks.compute_chunks(
            todo,
            lambda i: evaluate(config, thetas, parts[i]),
            _task,
            lambda i: (data, plain, parts[i]),
            finish,
            scheduler=scheduler,
            workers=workers,
            name="rfggd-mc",
        )
    rows = [r for i in range(len(parts)) for r in done[i]]
    if out_dir is not None:
        write_text_atomic(Path(out_dir) / "robustness.csv", header + chunks.lines(rows))
    summary = summarise(cols, rows, config.steps)
    return Robustness(cols, rows, summary, len(todo), resumed, started)


def summarise(cols: list[str], rows: list[list[str]], steps: int) -> dict[str, dict[str, Any]]:
    """Per θ label: samples, feasible and safe fractions, quantiles of the time to
    infeasibility and of the time to unsafety (censored at the horizon, steps)."""
    i_theta, i_T, i_U = (
        cols.index("theta"),
        cols.index("time_to_infeasibility"),
        cols.index("time_to_unsafe"),
    )
    out: dict[str, dict[str, Any]] = {}
    for label in dict.fromkeys(r[i_theta] for r in rows):
        mine = [r for r in rows if r[i_theta] == label]
        T = np.array([int(r[i_T]) for r in mine])
        U = np.minimum(np.array([int(r[i_U]) for r in mine]), steps)
        out[label] = {
            "samples": len(mine),
            "feasible_fraction": float(np.mean(T >= steps)),
            "safe_fraction": float(np.mean(np.array([int(r[i_U]) for r in mine]) > steps)),
            **{f"time_to_infeasibility_q{int(q * 100):02d}": float(np.quantile(T, q))
               for q in QUANTILES},
            **{f"time_to_unsafe_q{int(q * 100):02d}": float(np.quantile(U, q))
               for q in QUANTILES},
        }  # fmt: skip
    return out


def robust_score(keys: Sequence[tuple], objective: str, q: float) -> int:
    """The index of the representative sample: the worst by ``keys`` (smaller is worse, e.g.
    robust RFGGD's (good horizon, event kind, −measure)) or the ``q``-quantile of that order."""
    order = sorted(range(len(keys)), key=lambda k: keys[k])
    if objective == "worst":
        return order[0]
    return order[min(len(order) - 1, math.floor(q * len(order)))]


Truth = Callable[[np.ndarray], Scenario]

__all__ = [
    "AUTO_DASK_SAMPLE_STEPS",
    "Robustness",
    "Samples",
    "auto_workers",
    "columns",
    "draw",
    "evaluate",
    "robust_score",
    "rollout_samples",
    "run_robustness",
    "summarise",
    "tile",
    "truth_of",
]
