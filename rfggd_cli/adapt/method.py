r"""Adaptation methods behind one protocol — propose → evaluate → accept — under a budget.

Every method (RFGGD and its variants, and the black-box baselines) tunes θ for one
:class:`Problem`: a scenario's closed loop over ``steps`` steps from x₀, scored by
:func:`rfggd_cli.adapt.assess.objective` (time to infeasibility, then the failing step's
infeasibility, then the reward). :func:`run_method` drives it:

    first = problem.evaluate(θ₀)                # every method starts from the same look at θ₀
    method.begin(problem, first)
    while budget left:
        thetas = method.propose(problem)        # (K, n_θ) candidates, or None when finished
        method.accept(problem, thetas, problem.evaluate(thetas))   # one batched rollout

**Budget** is counted in closed-loop rollouts of the horizon: K candidates cost K; a sensitivity
pass (RFGGD's ∂/∂θ of a rollout, :mod:`rfggd_cli.sensitivity`) costs ``sensitivity_cost``
rollouts: :data:`SENSITIVITY_COST` (one) unless given, a fixed figure, so that the same problem
gives the same accounting and the same results on every run; or, when asked, the ratio of their
wall times measured on the problem (:func:`measure_sensitivity_cost`), which varies from run to
run with the machine's load (0.05-0.72 on the shipped problems, so one rollout never undercharges
the gradient there). Every comparison states the charge it used. The driver never lets a method
exceed the budget: proposals are cut to what is left, and a method that needs a sensitivity pass
asks ``problem.affords``.
A candidate whose rollout raises is recorded as a failure (worst score), never a crash.

**A method** is one class in one module under ``rfggd_cli/adapt/`` that subclasses
:class:`Method` (implementing :meth:`Method.propose`) and is registered with
:func:`~rfggd_cli.adapt.registry.register_method`; the config's ``adaptation.method`` choices
and the CLI's ``--methods`` come from the table of :mod:`rfggd_cli.adapt.registry`. A method
records every evaluated candidate in ``history`` (:class:`Candidate`) and reports its result
through :meth:`Method.best`.
"""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from rfggd_cli.adapt.assess import Assessment, assess_thetas, differentiate, objective
from rfggd_cli.adapt.registry import make_method as make_method
from rfggd_cli.adapt.registry import register_method as register_method
from rfggd_cli.adapt.settings import SENSITIVITY_COST as SENSITIVITY_COST
from rfggd_cli.adapt.settings import AdaptSettings
from rfggd_cli.adapt.starts import RATE_FLOOR
from rfggd_cli.closed_loop import rollout
from rfggd_cli.control.scenario import Scenario
from rfggd_cli.sensitivity import rollout_jacobians


@dataclass
class Problem:
    """One tuning problem and its bookkeeping (module docstring).

    scenario, steps: the closed loop and its horizon; budget: rollouts (inf: none);
    sensitivity_cost: rollouts one sensitivity pass is worth; seed: for seeded methods.
    trace: (budget used, objective) of every evaluated candidate, in evaluation order.
    """

    scenario: Scenario
    steps: int
    backend: str = "fast"
    budget: float = math.inf
    sensitivity_cost: float = SENSITIVITY_COST
    seed: int = 0
    rollouts: int = 0
    passes: int = 0
    failures: int = 0
    trace: list[tuple[float, float]] = field(default_factory=list)

    @property
    def theta0(self) -> np.ndarray:
        return np.asarray(self.scenario.theta0, dtype=float)

    @property
    def box(self) -> np.ndarray:
        """The parameter box (n_θ, 2)."""
        return np.asarray(self.scenario.bounds, dtype=float)

    def log_box(self) -> tuple[np.ndarray, np.ndarray]:
        """log θ bounds for log-scaled search: [log max(lo, RATE_FLOOR·hi), log hi]."""
        lo, hi = self.box[:, 0], self.box[:, 1]
        return np.log(np.maximum(lo, RATE_FLOOR * hi)), np.log(hi)

    @property
    def used(self) -> float:
        """Budget used so far: rollouts + sensitivity_cost · passes."""
        return self.rollouts + self.sensitivity_cost * self.passes

    @property
    def remaining(self) -> float:
        return self.budget - self.used

    def affords(self, rollouts: float) -> bool:
        return self.remaining >= rollouts - 1e-9

    def evaluate(self, thetas: np.ndarray, **at: Any) -> list[Assessment]:
        """Assess θ (K, n_θ) in one batched rollout (``at``: x0, k0 of a look-ahead); a batch
        that raises is re-run one by one and the failing candidates get the worst score."""
        if not set(at) <= {"x0", "k0"}:  # a caller's bug, not a candidate's fault
            raise TypeError(f"evaluate: unexpected options {sorted(set(at) - {'x0', 'k0'})}")
        thetas = np.clip(np.atleast_2d(np.asarray(thetas, dtype=float)), self.box[:, 0],
                         self.box[:, 1])  # fmt: skip
        before = self.used
        self.rollouts += thetas.shape[0]
        try:
            out = assess_thetas(self.scenario, thetas, self.steps, backend=self.backend, **at)
        except Exception:  # a bug or a solver fault in one candidate: find it, keep the others
            out = [self._one(theta, at) for theta in thetas]
        if not at:  # the k-th candidate of a batch has used the budget up to itself
            for k, a in enumerate(out, start=1):
                self.trace.append((before + k, objective(a, self.steps)))
        return out

    def _one(self, theta: np.ndarray, at: dict[str, Any]) -> Assessment:
        try:
            return assess_thetas(self.scenario, theta, self.steps, backend=self.backend, **at)[0]
        except Exception:
            self.failures += 1
            return failed_assessment(self.scenario, theta, self.steps)

    def differentiate(self, a: Assessment, *, exact: bool = True) -> Assessment:
        """``a`` with its sensitivities (one pass, counted once)."""
        if a.jac is None:
            self.passes += 1
        return differentiate(self.scenario, a, exact=exact)


def failed_assessment(scenario: Scenario, theta: np.ndarray, steps: int) -> Assessment:
    """The assessment of a candidate whose rollout raised: T = 0, infeasibility ∞."""
    roll = rollout(scenario, theta, 0)
    roll.time_to_infeasibility[:] = 0
    return Assessment(roll, 0, 2, math.inf, 0.0, None, failed=True)


@dataclass(frozen=True)
class Candidate:
    """One evaluated candidate (or a start point: candidate 0 of iteration 0).

    score: the candidate's place in the acceptance order as one number
    (:func:`~rfggd_cli.adapt.assess.objective`; NaN where no such score is kept, robust RFGGD);
    predicted_ascent: the increase ⟨c, d⟩ of the LP objective that an RFGGD trust-region step
    predicted for it (None when it is no such step: a start point, a black-box candidate, an
    unverified baseline update); start: which global start it belongs to (0: θ₀); limiting:
    names of the rows that limited its failing step (empty when feasible).
    """

    iteration: int
    candidate: int
    theta: np.ndarray
    time_to_infeasibility: int
    case: int
    accepted: bool
    trust_radius: float
    score: float
    reward_sum: float
    infeasibility: float  # ½ Σ s_j² at the failing step (0 if feasible)
    start: int = 0
    limiting: tuple[str, ...] = ()
    predicted_ascent: float | None = None


class Method(ABC):
    """Base of every adaptation method (module docstring).

    settings: the ``adaptation:`` block as :class:`~rfggd_cli.adapt.settings.AdaptSettings`.
    """

    name: ClassVar[str] = ""
    seeded: bool = False  # whether the seed changes the result (seeded methods run per seed)

    def __init__(self, settings: AdaptSettings) -> None:
        self.settings = settings
        self.history: list[Candidate] = []
        self.stop_reason = "budget used up"
        self.round = 0
        self.steps = 0

    def begin(self, problem: Problem, first: Assessment) -> None:
        """Start from θ₀'s assessment ``first`` (already evaluated and counted)."""
        self.steps = problem.steps
        self._best = first
        self.record(first, accepted=True)

    @abstractmethod
    def propose(self, problem: Problem) -> np.ndarray | None:
        """The next candidates (K, n_θ), or None when the method has finished."""

    def accept(self, problem: Problem, thetas: np.ndarray, assessed: list[Assessment]) -> None:
        """Take the assessments of the proposed candidates (default: keep the best)."""
        self.round += 1
        for k, a in enumerate(assessed):
            improved = objective(a, problem.steps) > objective(self._best, problem.steps)
            if improved:
                self._best = a
            self.record(a, accepted=improved, candidate=k + 1)

    def best(self) -> Assessment:
        """The result: the best assessment found."""
        return self._best

    def record(
        self, a: Assessment, *, accepted: bool, candidate: int = 0, radius: float = math.nan,
        predicted_ascent: float | None = None, start: int = 0, theta: np.ndarray | None = None,
    ) -> None:  # fmt: skip
        """Add ``a`` to the history (``theta``: the candidate's θ when it is not ``a.theta``,
        e.g. a step the LP found no ascent for, which keeps the current assessment)."""
        self.history.append(
            Candidate(
                self.round, candidate, (a.theta if theta is None else theta).copy(), a.T, a.case,
                accepted, radius, objective(a, self.steps), a.reward, a.infeasibility, start,
                a.limiting, predicted_ascent,
            )
        )  # fmt: skip


@dataclass
class MethodRun:
    """What :func:`run_method` returns: the method (its history), the problem (its counters and
    trace), the θ₀ assessment, the result and the wall time (s)."""

    method: Method
    problem: Problem
    first: Assessment
    result: Assessment
    wall_seconds: float


def run_method(
    method: Method, problem: Problem, *, callback: Callable[[], None] | None = None
) -> MethodRun:
    """Drive ``method`` on ``problem`` until it finishes or the budget is used up."""
    start = time.perf_counter()
    first = problem.evaluate(problem.theta0)[0]
    method.begin(problem, first)
    while True:
        if problem.remaining < 1:
            method.stop_reason = "budget used up"
            break
        thetas = method.propose(problem)
        if thetas is None:
            break
        thetas = np.atleast_2d(thetas)
        if math.isfinite(problem.remaining):  # never more candidates than the budget pays for
            thetas = thetas[: max(1, math.floor(problem.remaining + 1e-9))]
        method.accept(problem, thetas, problem.evaluate(thetas))
        if callback is not None:
            callback()
    return MethodRun(method, problem, first, method.best(), time.perf_counter() - start)


def measure_sensitivity_cost(problem: Problem, repeats: int = 3) -> float:
    """The wall time of one sensitivity pass over one rollout of θ₀ (medians of ``repeats``),
    the ratio the budget charges for a pass. Not counted against the budget."""
    roll_t, sens_t = [], []
    for _ in range(repeats):
        t = time.perf_counter()
        (a,) = assess_thetas(problem.scenario, problem.theta0, problem.steps,
                             backend=problem.backend)  # fmt: skip
        roll_t.append(time.perf_counter() - t)
        t = time.perf_counter()
        rollout_jacobians(problem.scenario, a.roll, 0)
        sens_t.append(time.perf_counter() - t)
    return float(np.median(sens_t) / max(np.median(roll_t), 1e-12))


__all__ = [
    "SENSITIVITY_COST",
    "Candidate",
    "Method",
    "MethodRun",
    "Problem",
    "make_method",
    "measure_sensitivity_cost",
    "register_method",
    "run_method",
]
