"""Rollouts and adaptation histories as CSV tables (columns, rows), the artifact schemas.

``trajectory.csv``: step, t, state columns, input columns (and ``delta`` with a CLF), the
certificate values (barrier names, then the Lyapunov names), ``margin_<row>`` per QP row,
``reward`` (scenarios with a reward), scenario extras (the car's ``rear``, ``front``), the
parameter columns, ``feasible`` and ``status`` (the QP status of the step: optimal, infeasible,
unbounded, or failed for a numerical fault), ``limiting`` (the rows that limited the failing
step) and, for online runs, ``lookahead_steps`` and ``lookahead_limiting`` (each control step's
look-ahead). The failing step, if any, is the last row (inputs NaN), so a fault is recorded with
its reason, never as zeros.
``iterations.csv``: iteration, candidate, parameter columns, time_to_infeasibility, case,
accepted, trust_radius, objective (the ascent ⟨c, d⟩ the LP predicted for an RFGGD trust-region
step; for every other candidate, a start point or a black-box method's, its score in the
acceptance order, :func:`rfggd_cli.adapt.assess.objective`), reward_sum, infeasibility, start
(the global start a candidate belongs to; 0 is θ₀), limiting (the rows that limited its failing
step, ``;``-separated).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rfggd_cli.adapt.assess import limiting_at_failure
from rfggd_cli.adapt.method import Candidate
from rfggd_cli.closed_loop import Rollout
from rfggd_cli.control.scenario import Scenario
from rfggd_cli.qp.status import QPStatus

Table = tuple[list[str], list[list]]


def trajectory_table(
    scenario: Scenario,
    roll: Rollout,
    b: int = 0,
    theta_path: np.ndarray | None = None,
    lookahead: Sequence[tuple[int, tuple[str, ...]]] | None = None,
) -> Table:
    """The trajectory of cell ``b``; ``theta_path`` (K, n_θ) gives per-step parameters (online
    adaptation), else the rollout's θ is repeated. ``limiting`` names the rows that limited the
    failing step (``;``-separated, empty elsewhere). ``lookahead`` (online runs): per control
    step, the look-ahead's feasible steps and its limiting rows, written as
    ``lookahead_steps`` and ``lookahead_limiting``."""
    ctrl, dyn = scenario.controller, scenario.dynamics
    T = int(roll.time_to_infeasibility[b])
    K = min(T + 1, roll.steps)  # feasible steps, plus the failing one
    t = roll.t[:K]
    x = roll.x[:K, b]
    z = roll.z[:K, b]
    cols = ["step", "t", *dyn.state_names, *dyn.input_names]
    data = [np.arange(K), t, *x.T, *z[:, : dyn.n_u].T]
    for j, clf in enumerate(ctrl.clfs):
        cols.append("delta" if len(ctrl.clfs) == 1 else f"delta_{clf.name}")
        data.append(z[:, dyn.n_u + j])
    for c in ctrl.certificates:
        cols.append(c.name)
        data.append(np.asarray(c.value(t, x), dtype=float))
    cols += [f"margin_{r}" for r in ctrl.row_names]
    data += list(roll.margins[:K, b].T)
    if scenario.reward is not None:
        cols.append("reward")
        data.append(roll.rewards[:K, b])
    if scenario.extras is not None:
        for name, values in scenario.extras(t, x).items():
            cols.append(name)
            data.append(np.asarray(values, dtype=float))
    thetas = np.broadcast_to(roll.theta[b], (K, roll.theta.shape[1]))
    if theta_path is not None:
        thetas = theta_path[:K]
    cols += list(scenario.param_names)
    data += list(np.asarray(thetas).T)
    cols += ["feasible", "status", "limiting"]
    feas = np.arange(K) < T
    status = [QPStatus.label_of(c) for c in roll.status[:K, b]]
    limiting = [""] * K
    if T < roll.steps:
        limiting[T] = ";".join(limiting_at_failure(scenario, roll, b))
    extra: list[list] = [[] for _ in range(K)]
    if lookahead is not None:
        cols += ["lookahead_steps", "lookahead_limiting"]
        for k in range(K):
            steps, names = lookahead[k] if k < len(lookahead) else (0, ())
            extra[k] = [int(steps), ";".join(names)]
    rows = [
        [int(v) if i == 0 else float(v) for i, v in enumerate(vals)] + [bool(f), st, lim, *ex]
        for vals, f, st, lim, ex in zip(
            zip(*data, strict=True), feas, status, limiting, extra, strict=True
        )
    ]
    return cols, rows


def iterations_table(scenario: Scenario, history: Sequence[Candidate]) -> Table:
    """One row per evaluated candidate (iteration 0: the initial θ)."""
    cols = [
        "iteration",
        "candidate",
        *scenario.param_names,
        "time_to_infeasibility",
        "case",
        "accepted",
        "trust_radius",
        "objective",
        "reward_sum",
        "infeasibility",
        "start",
        "limiting",
    ]
    rows = [
        [
            c.iteration,
            c.candidate,
            *map(float, c.theta),
            c.time_to_infeasibility,
            c.case,
            c.accepted,
            c.trust_radius,
            c.score if c.predicted_ascent is None else c.predicted_ascent,
            c.reward_sum,
            c.infeasibility,
            c.start,
            ";".join(c.limiting),
        ]
        for c in history
    ]
    return cols, rows
