r"""RFGGD: recursive-feasibility-guided gradient steps on θ (paper §V).

Given a rollout of θ with T feasible steps over a horizon of ``steps``:

* **Case 1** (θ feasible, T = steps): direction d = argmax ⟨∇θR, d⟩ over the linearised feasible
  set F = {d : e_t + ∇θe_t d ≥ 0, t < T} ∩ {‖d‖∞ ≤ Δ} ∩ {θ_lo ≤ θ + d ≤ θ_hi}.
* **Case 2** (θ T-feasible): at the failing step T the minimum-slack problem gives the limiting
  set L and the slacks s (:mod:`rfggd_cli.adapt.assess`); d = argmax ⟨c, d⟩ over the same F
  with c = −∇θ ½Σs² (exact, by the envelope theorem; ``verified``) or the paper's ascent of the
  limiting rows' u-independent parts c = Σ_{j∈L} s_j ∇θC1_j (``paper``, ``unconstrained``); for
  T = 0, F is only the box and the bounds. Input-bound rows take part in L like any row; the
  derivation of the direction when they do is in :mod:`rfggd_cli.adapt.assess`.

Variants (``adaptation.variant``):

* ``verified`` (default, beyond the paper): every candidate θ + d is re-rolled and accepted only
  if it is better (Case 2: the feasible horizon grew, or stayed with a smaller infeasibility;
  Case 1: the horizon stays fully feasible and R did not drop); a rejection shrinks Δ and the LP
  is re-solved, an acceptance grows it (:mod:`rfggd_cli.adapt.trust_region`). Iteration stops when
  the run is fully feasible with no reward to improve, when no improving step is found above
  ``trust_radius_min``, or after ``iterations``. The time to infeasibility never decreases.
* ``paper``: the original code's update θ ← θ + β d with the LP over the box |d_i| ≤ ``paper_box``
  (β = ``learning_rate``), no verification. The bounds θ_lo ≤ θ + βd ≤ θ_hi are kept in the LP.
* ``unconstrained``: a plain gradient step on the same objective without the feasibility LP,
  normalised to the paper's step length β·box: θ ← clip(θ + β·box·c/‖c‖∞, θ_lo, θ_hi).

**Global starts** (``starts: N``, offline): N Sobol points of the parameter box are rolled out in
one batch, and RFGGD refines the best ``refine`` of them (θ₀ among the candidates); the best
refined θ is the result (:mod:`rfggd_cli.adapt.starts`). Under a finite budget (``rfggd compare
--budget``, ``adaptation.budget``) the local run from θ₀ goes first, exactly as without starts,
and the starts get what it leaves, scaled to it (:func:`~rfggd_cli.adapt.starts.starts_within`);
the result is the best of every local run's end and of the starts the budget left unrefined, so
it is never worse than RFGGD without starts under the same budget. Every variant runs with
starts and with input bounds.

Cost is counted as the rollouts evaluated (``rollouts``) and the sensitivity passes
(``sensitivity_passes``, one per differentiated assessment).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from rfggd_cli.adapt.assess import Assessment
from rfggd_cli.adapt.lp import DirectionLP, linearised_rows
from rfggd_cli.adapt.method import Candidate, Method, MethodRun, Problem, run_method
from rfggd_cli.adapt.registry import BUILTIN, register_method
from rfggd_cli.adapt.settings import AdaptSettings
from rfggd_cli.adapt.starts import rank_key, sobol_starts, starts_within
from rfggd_cli.adapt.trust_region import (
    STOP_FEASIBLE,
    STOP_ITERATIONS,
    Backtrack,
    backtrack,
    backtrack_steps,
    next_radius,
    stop_reason,
)
from rfggd_cli.closed_loop import Rollout
from rfggd_cli.control.scenario import Scenario


@dataclass
class AdaptResult:
    """History of candidates, the final θ and its rollout, and why iteration stopped."""

    history: list[Candidate]
    theta: np.ndarray
    roll: Rollout
    initial_roll: Rollout
    iterations: int
    stop_reason: str
    accepted_path: list[np.ndarray] = field(default_factory=list)
    rollouts: int = 0
    sensitivity_passes: int = 0
    start: int = 0  # the start the result was refined from (0: θ₀)
    start_thetas: np.ndarray | None = None  # the Sobol points (N, n_θ), if any
    method: str = "rfggd"

    @property
    def initial_time_to_infeasibility(self) -> int:
        return int(self.initial_roll.time_to_infeasibility[0])

    @property
    def final_time_to_infeasibility(self) -> int:
        return int(self.roll.time_to_infeasibility[0])


class RFGGD:
    """RFGGD on a scenario over a horizon of ``steps``: offline :meth:`run` from x₀, or single
    :meth:`step` calls on a look-ahead (online)."""

    def __init__(
        self,
        scenario: Scenario,
        steps: int,
        settings: AdaptSettings,
        problem: Problem | None = None,
    ) -> None:
        self.scenario, self.steps, self.settings = scenario, steps, settings
        self.problem = problem or Problem(scenario, steps, backend=settings.backend,
                                          seed=settings.seed)  # fmt: skip
        self.lp = DirectionLP(len(scenario.param_names), steps * scenario.controller.n_rows)
        self.lo, self.hi = scenario.bounds[:, 0], scenario.bounds[:, 1]
        self.start_points: np.ndarray | None = None  # Sobol points of an online global look

    @property
    def rollouts(self) -> int:
        return self.problem.rollouts

    @property
    def sensitivity_passes(self) -> int:
        return self.problem.passes

    # -- evaluation, counted (by the problem) ---------------------------------------------

    def differentiate(self, a: Assessment) -> Assessment:
        """``a`` with its sensitivities and LP objective (exact Case 2 for ``verified``)."""
        return self.problem.differentiate(a, exact=self.settings.variant == "verified")

    def assess(self, theta: np.ndarray, **at: object) -> Assessment:
        return self.differentiate(self.problem.evaluate(theta, **at)[0])

    # -- directions ------------------------------------------------------------------------

    def direction(self, a: Assessment, radius: float) -> np.ndarray:
        """The LP direction over F with trust radius ``radius`` (module docstring)."""
        theta = a.theta
        A, b = linearised_rows(a.jac.margins, a.jac.d_margins)
        lo = np.maximum(-radius, self.lo - theta)
        hi = np.minimum(radius, self.hi - theta)
        if not np.any(a.direction):
            return np.zeros_like(theta)
        return self.lp.solve(a.direction, A, b, lo, hi)

    def baseline_step(self, a: Assessment) -> tuple[np.ndarray, float]:
        """The unverified update of ``paper`` or ``unconstrained``: (new θ, ⟨c, step⟩)."""
        s, theta, c = self.settings, a.theta, a.direction
        if s.variant == "paper":
            A, b = linearised_rows(a.jac.margins, a.jac.d_margins)
            lo = np.maximum(-s.paper_box, (self.lo - theta) / s.learning_rate)
            hi = np.minimum(s.paper_box, (self.hi - theta) / s.learning_rate)
            d = self.lp.solve(c, A, b, lo, hi) if np.any(c) else 0 * theta
            return np.clip(theta + s.learning_rate * d, self.lo, self.hi), float(c @ d)
        norm = np.abs(c).max()
        step = s.learning_rate * s.paper_box * c / norm if norm > 0 else 0 * c
        return np.clip(theta + step, self.lo, self.hi), float(c @ step)

    def step_options(self, a: Assessment, *, max_tries: int | None = None, batch: int = 1) -> dict:
        """The backtracking options of a verified step from ``a`` (differentiated)."""
        s = self.settings
        return {
            "direction": lambda r: self.direction(a, r),
            "steps": self.steps,
            "shrink": s.shrink,
            "min_radius": s.trust_radius_min,
            "max_tries": max_tries,
            "batch": batch,
        }

    def step(
        self, a: Assessment, radius: float, *, max_tries: int | None = None, batch: int = 1,
        **at: object,
    ) -> Backtrack:  # fmt: skip
        """One verified trust-region step from ``a`` (differentiated) at radius ``radius``."""
        return backtrack(
            a,
            radius,
            evaluate=lambda thetas: self.problem.evaluate(thetas, **at),
            **self.step_options(a, max_tries=max_tries, batch=batch),
        )

    def run(self, theta0: np.ndarray, callback: Callable[[], None] | None = None) -> AdaptResult:
        """Offline RFGGD from θ₀ (with global starts if configured), as the ``rfggd`` method
        on an unlimited budget; ``callback()`` after each evaluation (progress bars)."""
        scenario = dataclasses.replace(self.scenario, theta0=np.asarray(theta0, dtype=float))
        self.problem = dataclasses.replace(self.problem, scenario=scenario)
        run = run_method(RFGGDMethod(self.settings, core=self), self.problem, callback=callback)
        return adapt_result(run)


@dataclass
class _Local:
    """A local RFGGD run from one start: the current iterate and trust radius."""

    cur: Assessment
    start: int
    radius: float
    iterations: int = 0
    reason: str = ""
    pending: np.ndarray | None = None  # an unverified baseline candidate awaiting assessment


class RFGGDMethod(Method):
    """RFGGD behind the method protocol (:mod:`rfggd_cli.adapt.method`): the global starts (if
    ``starts``) are one proposal (before the local runs, or under a finite budget after the one
    from θ₀); each local run proposes the candidates of its verified steps
    (:func:`rfggd_cli.adapt.trust_region.backtrack_steps`) or its unverified baseline updates; the
    result is the best end point of the local runs (a start the budget left unrefined counts as
    one). Sensitivity passes are charged to the budget."""

    name = "rfggd"

    def __init__(self, settings: AdaptSettings, core: RFGGD | None = None) -> None:
        super().__init__(settings)
        self.seeded = settings.starts > 0  # the starts are the only random part
        self.core = core
        self.queue: list[tuple[Assessment, int]] = []
        self.done: list[_Local] = []
        self.local: _Local | None = None
        self.steps_gen = None
        self.next_thetas: np.ndarray | None = None
        self.pool: np.ndarray | None = None
        self.theta0_first = self.starts_due = False  # under a budget (begin)

    def begin(self, problem: Problem, first: Assessment) -> None:
        super().begin(problem, first)
        s = self.settings
        if self.core is None:
            self.core = RFGGD(problem.scenario, problem.steps, s, problem=problem)
        self.first = first
        # under a finite budget the local run from θ₀ goes first, the starts get what it leaves
        self.theta0_first = self.starts_due = s.starts > 0 and math.isfinite(problem.budget)
        if s.starts > 0 and not self.theta0_first:
            self.pool = sobol_starts(problem.box, [True] * problem.box.shape[0], s.starts, s.seed)
        else:
            self.queue = [(first, 0)]

    def _draw_starts(self, problem: Problem) -> bool:
        """Under a finite budget, once the local run from θ₀ has ended: draw the starts the
        budget left pays for (:func:`~rfggd_cli.adapt.starts.starts_within`); False if none."""
        if not self.starts_due:
            return False
        self.starts_due = False
        n = starts_within(self.settings.starts, problem.remaining)
        if n <= 0:
            return False
        box = problem.box
        self.pool = sobol_starts(box, [True] * box.shape[0], n, self.settings.seed)
        return True

    # -- proposing ----------------------------------------------------------------------

    def propose(self, problem: Problem) -> np.ndarray | None:
        if self.pool is not None:
            return self.pool
        if self.next_thetas is not None:
            thetas, self.next_thetas = self.next_thetas, None
            return thetas
        s = self.settings
        while True:
            if self.local is None and not self._next_local(problem):
                return self.pool if self._draw_starts(problem) else None
            L = self.local
            assert L is not None
            if L.iterations >= s.iterations:
                self._finish(STOP_ITERATIONS)
                continue
            if L.cur.case == 1 and problem.scenario.reward is None:
                self._finish(STOP_FEASIBLE)
                continue
            if s.variant != "verified":
                L.pending, _ = self.core.baseline_step(L.cur)
                return L.pending[None]
            self.steps_gen = backtrack_steps(L.cur, L.radius, **self.core.step_options(L.cur))
            try:
                return next(self.steps_gen)
            except StopIteration as done:
                self._backtracked(problem, done.value)

    def _next_local(self, problem: Problem) -> bool:
        """Start the next queued local run (its start differentiated); False if none is left
        or the budget cannot pay for the sensitivity pass."""
        if not self.queue:
            return False
        if not _affords_step(problem):
            # the starts left unrefined are local runs of no iteration: the best of them is
            # still a result (never θ₀ when a ranked start beat it)
            self.done += [_Local(a, i, 0.0, reason="budget used up") for a, i in self.queue]
            self.queue.clear()
            self.stop_reason = "budget used up"
            return False
        a, start = self.queue.pop(0)
        self.local = _Local(self.core.differentiate(a), start, self.settings.trust_radius)
        return True

    # -- accepting ----------------------------------------------------------------------

    def accept(self, problem: Problem, thetas: np.ndarray, assessed: list[Assessment]) -> None:
        if self.pool is not None:
            self._accept_starts(problem, assessed)
            return
        L = self.local
        assert L is not None
        if L.pending is not None:  # an unverified baseline update: always taken
            a = assessed[0]
            L.pending = None
            L.iterations += 1
            self.round = L.iterations
            self.record(a, accepted=True, candidate=1, start=L.start)
            if not _affords_step(problem):
                L.cur = a
                self._finish("budget used up")
                return
            L.cur = self.core.differentiate(a)
            return
        try:
            self.next_thetas = self.steps_gen.send(assessed)
        except StopIteration as done:
            self._backtracked(problem, done.value)

    def _accept_starts(self, problem: Problem, assessed: list[Assessment]) -> None:
        """Rank the N starts (and θ₀, unless its local run has been done); queue the best
        ``refine`` for local runs."""
        refined = self.theta0_first  # θ₀ has had its local run
        pool = [self.first, *assessed]
        order = sorted(range(int(refined), len(pool)), key=lambda i: _rank(pool[i]))
        chosen = set(order[: max(1, self.settings.refine)])
        if not refined:
            self.history[0] = dataclasses.replace(self.history[0], accepted=0 in chosen)
        self.round = 0  # start points are iteration 0
        for i, a in enumerate(assessed, start=1):
            self.record(a, accepted=i in chosen, start=i)
        self.queue = [(pool[i], i) for i in order[: max(1, self.settings.refine)]]
        self.start_thetas, self.pool = self.pool[: len(assessed)], None

    def _backtracked(self, problem: Problem, bt: Backtrack) -> None:
        """Record a finished verified step; move (and grow Δ) or end the local run."""
        L = self.local
        assert L is not None
        L.iterations += 1
        self.round = L.iterations
        for k, trial in enumerate(bt.trials, start=1):
            self.record(
                trial.assessment, accepted=trial.accepted, candidate=k, radius=trial.radius,
                predicted_ascent=trial.predicted_ascent, start=L.start, theta=trial.theta,
            )  # fmt: skip
        if bt.accepted is None:
            self._finish(stop_reason(bt))
            return
        L.radius = next_radius(bt, L.radius, self.settings)
        if not _affords_step(problem):
            L.cur = bt.accepted.assessment
            self._finish("budget used up")
            return
        L.cur = self.core.differentiate(bt.accepted.assessment)

    def _finish(self, reason: str) -> None:
        assert self.local is not None
        self.local.reason = reason
        self.done.append(self.local)
        self.local = None

    # -- the result ---------------------------------------------------------------------

    def chosen(self) -> _Local | None:
        runs = [*self.done, *([self.local] if self.local is not None else [])]
        return min(runs, key=lambda L: _rank(L.cur)) if runs else None

    def best(self) -> Assessment:
        chosen = self.chosen()
        if chosen is None:
            return self.first
        self.stop_reason = chosen.reason or self.stop_reason
        return chosen.cur


def _affords_step(problem: Problem) -> bool:
    """Whether the budget pays for a sensitivity pass and at least one candidate after it (a
    pass the budget leaves no candidate for is wasted, and would overrun the budget by one)."""
    return problem.affords(problem.sensitivity_cost + 1)


def _rank(a: Assessment) -> tuple[float, float, float]:
    return rank_key(a.T, a.infeasibility, a.reward)


def adapt_result(run: MethodRun) -> AdaptResult:
    """A method run as the result of an offline adaptation (history, final θ and rollout)."""
    method, result, first = run.method, run.result, run.first
    start = getattr(method.chosen(), "start", 0) if hasattr(method, "chosen") else 0
    mine = [c for c in method.history if c.start == start]
    iterations = max((c.iteration for c in mine), default=0)
    path = [c.theta for c in mine if c.accepted]
    return AdaptResult(
        history=method.history,
        theta=result.theta.copy(),
        roll=result.roll.select(result.b),
        initial_roll=first.roll.select(first.b),
        iterations=iterations,
        stop_reason=method.stop_reason,
        accepted_path=path,
        rollouts=run.problem.rollouts,
        sensitivity_passes=run.problem.passes,
        start=start,
        start_thetas=getattr(method, "start_thetas", None),
    )


# every row of the methods table that names this module is RFGGD: the row fixes its settings
# (variant, default starts; rfggd_cli.adapt.registry.method_settings)
for _name, _row in BUILTIN.items():
    if _row.module == __name__:
        register_method(_name, RFGGDMethod)


__all__ = ["RFGGD", "AdaptResult", "RFGGDMethod", "adapt_result"]
