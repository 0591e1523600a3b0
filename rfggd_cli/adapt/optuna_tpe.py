r"""``optuna``: Optuna's TPE sampler (seeded) over log-scaled parameters.

``BATCH`` trials are asked at once (TPE samples the pending ones independently) and rolled out
in one batched rollout: ``trial.suggest_float(name, lo, hi, log=True)`` for each parameter on
[max(θ_lo, RATE_FLOOR·θ_hi), θ_hi], the first trial enqueued at θ₀ (clipped into that range),
each told its objective (maximised). A trial whose evaluation fails is told ``FAIL`` and recorded,
never a crash. The same seed gives the same trials.
"""

from __future__ import annotations

import math

import numpy as np

from rfggd_cli.adapt.assess import objective
from rfggd_cli.adapt.method import Method, Problem, register_method

BATCH = 8  # trials per batched rollout


@register_method("optuna")
class OptunaTPE(Method):
    """ask one trial → rollout → tell, until the budget is used up."""

    name = "optuna"
    seeded = True

    def begin(self, problem, first) -> None:
        super().begin(problem, first)
        import optuna  # an optional baseline's package: only where TPE runs

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        sampler = optuna.samplers.TPESampler(seed=problem.seed)
        self.study = optuna.create_study(direction="maximize", sampler=sampler)
        self.names = list(problem.scenario.param_names)
        lo, hi = problem.log_box()
        self.lo, self.hi = np.exp(lo), np.exp(hi)
        start = np.clip(problem.theta0, self.lo, self.hi)
        self.study.enqueue_trial(dict(zip(self.names, map(float, start), strict=True)))
        self.trials: list = []

    def propose(self, problem: Problem) -> np.ndarray | None:
        k = int(min(BATCH, max(1, np.floor(min(problem.remaining, BATCH) + 1e-9))))
        self.trials = [self.study.ask() for _ in range(k)]
        return np.array([
            [trial.suggest_float(n, float(lo), float(hi), log=True)
             for n, lo, hi in zip(self.names, self.lo, self.hi, strict=True)]
            for trial in self.trials
        ])  # fmt: skip

    def accept(self, problem: Problem, thetas: np.ndarray, assessed: list) -> None:
        import optuna  # an optional baseline's package: only where TPE runs

        super().accept(problem, thetas, assessed)
        for trial, a in zip(self.trials, assessed, strict=False):
            value = objective(a, problem.steps)
            if a.failed or not math.isfinite(value):
                self.study.tell(trial, state=optuna.trial.TrialState.FAIL)
            else:
                self.study.tell(trial, value)
        for trial in self.trials[len(assessed) :]:  # cut by the budget: never evaluated
            self.study.tell(trial, state=optuna.trial.TrialState.FAIL)
