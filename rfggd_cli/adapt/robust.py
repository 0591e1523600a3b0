r"""Robust RFGGD: θ adapted on K sampled true systems at once (``adaptation.robust``).

Each iteration draws two fresh sample sets of the uncertainty model
(:mod:`rfggd_cli.samples`): a gradient set S_g of K = ``samples`` samples and a
verification set S_v of ``verify`` samples (rolled out only, so it can be larger). θ is
rolled out on S_g in one batched rollout (every sample's true system stepping, the nominal
controller deciding) and every sample is assessed and differentiated (its sensitivities
through its own true dynamics).

**A sample's event.** Sample i fails at the first of two events: the QP is infeasible at step
T_i, or a true barrier is negative at step U_i (the state x_{U_i}; a safety violation can
happen while the QP stays feasible). Its good horizon is E_i = min(T_i, U_i) (``steps`` when
neither happens) and its failure measure m_i is the infeasibility I_i for an infeasible QP and
−min_j h_j(x_{U_i}) > 0 for a violated barrier (an unsafe event at the same step as an
infeasible one counts as unsafe: it is the worse of the two). Samples are ordered by
(E, kind, −m), kind 0 unsafe before 1 infeasible before 2 neither, worst first. The
**representative sample** is the first of that order (``objective: worst``) or its q-quantile
(``objective: quantile``). A sample set is scored by (n_safe, n_feasible, the
representative's (E, kind, −m)): the number of samples whose true barriers stay non-negative
(up to the QP's failure, if any), then the number whose QP is feasible throughout, then the
representative. Safety comes first (a violated barrier is a collision; an infeasible QP hands
over to a fallback), and a step that lifts the representative but loses a safe or a feasible
sample is no progress: the fractions are what a deployment sees.

* **Case 2** (the representative fails): c is its exact Case-2 direction
  (:mod:`rfggd_cli.adapt.assess`) when its QP is infeasible, and c = ∇θ h_j(x_U) =
  ∇ₓh_j(x_U)·∂x_U/∂θ for the barrier j that is lowest at x_U when it is unsafe (raising the
  barrier where it went negative; ∇ₓh by central differences, the barriers of the true system);
* **Case 1** (every sample feasible and safe throughout): c = the mean over samples of ∇θR.

In both cases the LP ascends c subject to every sample's linearised margins. With ``starts``
set (``robust.starts``, default ``adaptation.starts``), the local iterations begin at the best
of θ₀ and the Sobol points: all ranked on K samples in batched rollouts, the best few re-ranked
on a verification-sized set (global, then local, as for nominal RFGGD). The trust-region step
(:mod:`rfggd_cli.adapt.trust_region`) is **verified on S_v**, not on S_g: a candidate is accepted
if on S_v its score (n_safe, n_feasible, E, kind, −m) is larger than θ's, or, θ being Case 1 on
S_v, it is Case 1 with a mean reward at least θ's. At the end, the result must also beat the
start θ (the nominal RFGGD θ) on a last fresh set four times ``verify``; if it does not, the
start is kept (steps verified on separate sets can lose a little each). Sample sets use seeds
apart from ``uncertainty.seed`` (which the final Monte Carlo evaluation uses), so the reported
fractions are on samples the adaptation never saw.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any

import numpy as np

from rfggd_cli.adapt.assess import REWARD_TOL, Assessment, assess_rollout, case2_direction
from rfggd_cli.adapt.lp import DirectionLP, binding_rows, linearised_rows
from rfggd_cli.adapt.method import Candidate
from rfggd_cli.adapt.settings import AdaptSettings, RobustSettings
from rfggd_cli.adapt.starts import sobol_starts
from rfggd_cli.adapt.trust_region import STOP_ITERATIONS, backtrack, next_radius, stop_reason
from rfggd_cli.closed_loop import Rollout
from rfggd_cli.control.scenario import Scenario
from rfggd_cli.samples import (
    SampleModel,
    Samples,
    Truth,
    draw,
    representative_index,
    rollout_samples,
    tile,
    truth_of,
)
from rfggd_cli.sensitivity import rollout_jacobians

BATCH_CELLS = 2048  # cells (θ × sample) per batched rollout of a global look
SHORTLIST = 8  # Sobol points re-ranked on a verification-sized set
FINAL_SET = 10_000  # the sample set of the final check (iterations use 0, 1, 2, …)
FINAL_FACTOR = 4  # its size in multiples of ``verify``
SEED_STRIDE = 1_000_003  # sample set j uses seed + SEED_STRIDE·(j + 1)


UNSAFE, INFEASIBLE, NONE = 0, 1, 2  # event kinds, worst first
FD_STEP = 1e-6  # relative step of the central differences of ∇ₓh


@dataclass(frozen=True)
class Event:
    """How one sample fails (module docstring): good horizon E, kind, measure m ≥ 0 and, for
    an unsafe event, the lowest barrier's index."""

    E: int
    kind: int
    measure: float
    barrier: int = -1

    @property
    def key(self) -> tuple[int, int, float]:
        """Larger is better: (E, kind, −m)."""
        return (self.E, self.kind, -self.measure)


@dataclass
class RobustAssessment:
    """θ on a sample set: the per-sample assessments and events, the representative sample
    and, once differentiated, the LP objective and the stacked linearised margins of every
    sample."""

    theta: np.ndarray
    samples: list[Assessment]
    events: list[Event]
    rep: int
    steps: int
    direction: np.ndarray | None = None
    jac: Any = None

    @property
    def case(self) -> int:
        return 1 if all(e.kind == NONE for e in self.events) else 2

    @property
    def E(self) -> int:
        """The representative's good horizon E (module docstring)."""
        return self.events[self.rep].E

    @property
    def safe(self) -> int:
        """Samples whose true barriers stay non-negative (up to the QP's failure, if any)."""
        return sum(e.kind != UNSAFE for e in self.events)

    @property
    def feasible(self) -> int:
        """Samples whose QP is feasible throughout."""
        return sum(a.T >= self.steps for a in self.samples)

    @property
    def key(self) -> tuple[int, int, int, int, float]:
        """Larger is better: (safe samples, feasible samples, the representative's
        (E, kind, −m))."""
        return (self.safe, self.feasible, *self.events[self.rep].key)

    @property
    def infeasibility(self) -> float:
        return self.events[self.rep].measure

    @property
    def reward(self) -> float:
        return float(np.mean([a.reward for a in self.samples]))

    @property
    def limiting(self) -> tuple[str, ...]:
        e = self.events[self.rep]
        if e.kind == UNSAFE:
            return (f"unsafe_{e.barrier}",)
        return self.samples[self.rep].limiting


def robust_better(new: RobustAssessment, old: RobustAssessment, steps: int) -> bool:
    """The acceptance order of robust RFGGD (module docstring)."""
    if old.case == 1:
        tol = REWARD_TOL * (1 + abs(old.reward))
        return new.case == 1 and new.reward >= old.reward - tol
    return new.key > old.key


def sample_events(
    scenario: Scenario, truth: Truth | None, roll: Rollout, per: list[Assessment], steps: int
) -> list[Event]:
    """Every sample's event from a rollout with ``safety`` (and ``record``)."""
    out = []
    for b, a in enumerate(per):
        T, U = a.T, int(roll.time_to_unsafe[b])
        if U <= min(T, steps):
            system = scenario if truth is None else truth(np.array([b]))
            x = roll.x[U, b][None]
            hs = [float(np.real(h.value(roll.t[U], x))[0]) for h in system.controller.barriers]
            j = int(np.argmin(hs))
            out.append(Event(U, UNSAFE, max(0.0, -hs[j]), j))
        elif T < steps:
            out.append(Event(T, INFEASIBLE, a.infeasibility))
        else:
            out.append(Event(steps, NONE, 0.0))
    return out


def barrier_gradient(system: Any, j: int, t: float, x: np.ndarray) -> np.ndarray:
    """∇ₓh_j(t, x) (n_x,) by central differences (step FD_STEP·(1 + |x_i|))."""
    h = system.controller.barriers[j]
    grad = np.empty(x.size)
    for i in range(x.size):
        step = FD_STEP * (1.0 + abs(x[i]))
        up, down = x.copy(), x.copy()
        up[i] += step
        down[i] -= step
        grad[i] = float(np.real(h.value(t, up[None]) - h.value(t, down[None]))[0]) / (2 * step)
    return grad


@dataclass
class RobustResult:
    """The robust θ, its candidates (``history``), why it stopped and the work done."""

    theta: np.ndarray
    history: list[Candidate] = field(default_factory=list)
    iterations: int = 0
    stop_reason: str = STOP_ITERATIONS
    rollouts: int = 0
    sensitivity_passes: int = 0


class RobustRFGGD:
    """Robust RFGGD (module docstring) on ``scenario`` over ``steps`` steps, robust to the true
    systems of ``model``; ``seed``: the Monte Carlo evaluation's (sample sets use seeds apart
    from it)."""

    def __init__(
        self, scenario: Scenario, steps: int, *, model: SampleModel, seed: int,
        robust: RobustSettings, settings: AdaptSettings,
    ) -> None:  # fmt: skip
        self.scenario, self.steps, self.settings = scenario, steps, settings
        self.model, self.seed, self.robust = model, seed, robust
        self.lo, self.hi = scenario.bounds[:, 0], scenario.bounds[:, 1]
        self.rollouts = self.passes = 0

    def sample_set(self, j: int, size: int) -> Samples:
        """Sample set j (``size`` samples; seeds apart from the evaluation's)."""
        seed = self.seed + SEED_STRIDE * (j + 1)
        return draw(self.model, self.scenario, range(size), steps=self.steps, seed=seed)

    def _rollout(self, thetas: np.ndarray, samples: Samples) -> Any:
        return rollout_samples(self.scenario, thetas, samples, steps=self.steps,
                               backend=self.settings.backend, record=True)  # fmt: skip

    def assess(
        self, theta: np.ndarray, samples: Samples, *, gradient: bool = False
    ) -> RobustAssessment:
        """θ on ``samples`` (one batched rollout); with ``gradient``, differentiated too."""
        theta = np.clip(np.asarray(theta, dtype=float), self.lo, self.hi)
        roll = self._rollout(theta, samples)
        self.rollouts += len(samples)
        truth = truth_of(self.scenario, samples)
        (out,) = self._assess_cells(roll, truth, theta[None], len(samples))
        if gradient:
            self._differentiate(out, roll, truth)
        return out

    def assess_many(self, thetas: np.ndarray, samples: Samples) -> list[RobustAssessment]:
        """Every θ of ``thetas`` (P, n_θ) on ``samples``, in batched rollouts of at most
        BATCH_CELLS cells (P·K cells in all)."""
        thetas = np.clip(np.atleast_2d(np.asarray(thetas, dtype=float)), self.lo, self.hi)
        K = len(samples)
        per_batch = max(1, BATCH_CELLS // K)
        out: list[RobustAssessment] = []
        for lo in range(0, thetas.shape[0], per_batch):
            part = thetas[lo : lo + per_batch]
            cells = tile(samples, part.shape[0])
            roll = self._rollout(np.repeat(part, K, axis=0), cells)
            self.rollouts += len(cells)
            out += self._assess_cells(roll, truth_of(self.scenario, cells), part, K)
        return out

    def _assess_cells(
        self, roll: Any, truth: Any, thetas: np.ndarray, K: int
    ) -> list[RobustAssessment]:
        """Cells p·K … p·K + K − 1 of ``roll`` are θ_p on the K samples."""
        per = assess_rollout(self.scenario, roll, self.steps)
        events = sample_events(self.scenario, truth, roll, per, self.steps)
        out = []
        for p, theta in enumerate(thetas):
            mine = slice(p * K, (p + 1) * K)
            keys = [e.key for e in events[mine]]
            rep = representative_index(keys, self.robust.objective, self.robust.q)
            out.append(RobustAssessment(theta, per[mine], events[mine], rep, self.steps))
        return out

    def _differentiate(self, a: RobustAssessment, roll: Any, truth: Any) -> None:
        jacs = []
        for b in range(len(a.samples)):
            dyn = None if truth is None else truth(np.array([b])).dynamics
            jacs.append(rollout_jacobians(self.scenario, roll, b, dynamics=dyn))
            self.passes += 1
        event = a.events[a.rep]
        if a.case == 1:
            a.direction = np.mean([j.d_reward for j in jacs], axis=0)
        elif event.kind == UNSAFE:
            system = self.scenario if truth is None else truth(np.array([a.rep]))
            d_x = jacs[a.rep].d_x
            U = min(event.E, d_x.shape[0] - 1)
            grad = barrier_gradient(system, event.barrier, roll.t[U], roll.x[U, a.rep])
            a.direction = grad @ d_x[U]
        elif a.samples[a.rep].slacks is None:  # a numerical fault, not an infeasible QP
            a.direction = np.zeros_like(a.theta)
        else:
            rep, j = a.samples[a.rep], jacs[a.rep]
            weights = rep.weights if rep.weights is not None else rep.slacks
            a.direction = case2_direction(weights, j.d_C1_fail, j.d_G_fail, rep.slack_z)
        a.jac = SimpleNamespace(
            margins=np.concatenate([j.margins for j in jacs]),
            d_margins=np.concatenate([j.d_margins for j in jacs]),
        )

    def direction(self, a: RobustAssessment, radius: float) -> np.ndarray:
        """max ⟨c, d⟩ s.t. every sample's linearised margins, the trust region and the box."""
        theta = a.theta
        lo = np.maximum(-radius, self.lo - theta)
        hi = np.minimum(radius, self.hi - theta)
        if not np.any(a.direction):
            return np.zeros_like(theta)
        A, b = linearised_rows(a.jac.margins, a.jac.d_margins)
        A, b = binding_rows(A, b, lo, hi)
        return DirectionLP(theta.size, max(1, A.shape[0])).solve(a.direction, A, b, lo, hi)

    def global_start(self, theta0: np.ndarray) -> np.ndarray:
        """Global, then local: θ₀ and ``robust.starts`` Sobol points (default
        ``adaptation.starts``) ranked on K samples in batched rollouts; the best SHORTLIST
        re-ranked on a verification-sized set; the best of those by the robust order (the score
        on that set, then the mean reward)."""
        s = self.settings
        n = self.robust.starts if self.robust.starts is not None else s.starts
        points = sobol_starts(self.scenario.bounds, [True] * theta0.size, n, s.seed)
        pool = np.vstack([theta0[None], points])
        first = self.assess_many(pool, self.sample_set(0, self.robust.samples))
        order = sorted(range(len(pool)), key=lambda i: (*first[i].key, first[i].reward))
        shortlist = pool[order[-SHORTLIST:]]
        ranked = self.assess_many(shortlist, self.sample_set(1, self.robust.verify))
        best = max(range(len(shortlist)), key=lambda i: (*ranked[i].key, ranked[i].reward))
        return shortlist[best]

    def run(self, theta0: np.ndarray) -> RobustResult:
        """Robust iterations from θ₀ (typically the nominal RFGGD result), after a global look
        at the ``starts`` Sobol points on a sample set when ``starts`` is set."""
        s = self.settings
        theta = np.asarray(theta0, dtype=float).copy()
        if (self.robust.starts if self.robust.starts is not None else s.starts) > 0:
            theta = self.global_start(theta)
        radius = s.trust_radius
        out = RobustResult(theta)
        for it in range(1, self.robust.iterations + 1):
            grad_set = self.sample_set(2 * it, self.robust.samples)
            check_set = self.sample_set(2 * it + 1, self.robust.verify)
            cur = self.assess(theta, grad_set, gradient=True)
            ref = self.assess(theta, check_set)
            if it == 1:
                out.history.append(_record(0, 0, ref, True, radius, 0.0))
            if cur.case == 1 and self.scenario.reward is None:
                out.stop_reason = "every sample feasible, no reward to improve"
                break
            bt = backtrack(
                cur, radius, direction=lambda r, cur=cur: self.direction(cur, r),
                evaluate=lambda thetas, cs=check_set: [self.assess(t, cs) for t in thetas],
                steps=self.steps, shrink=s.shrink, min_radius=s.trust_radius_min,
                reference=ref, accept=robust_better,
            )  # fmt: skip
            for k, trial in enumerate(bt.trials, start=1):
                record = _record(it, k, trial.assessment, trial.accepted, trial.radius,
                                 trial.predicted_ascent, theta=trial.theta)  # fmt: skip
                out.history.append(record)
            out.iterations = it
            if bt.accepted is None:
                out.stop_reason = stop_reason(bt)
                break
            theta = bt.accepted.theta.copy()
            radius = next_radius(bt, radius, s)
        out.theta = self.final_check(np.asarray(theta0, dtype=float), theta, out)
        out.rollouts, out.sensitivity_passes = self.rollouts, self.passes
        return out

    def final_check(self, theta0: np.ndarray, theta: np.ndarray, out: RobustResult) -> np.ndarray:
        """θ if it beats θ₀ on a last fresh set of FINAL_FACTOR·``verify`` samples, else θ₀:
        each step was verified on its own set, and small losses that no single set resolves
        must not add up to a result worse than the start."""
        if np.array_equal(theta, theta0):
            return theta
        final = self.sample_set(FINAL_SET, FINAL_FACTOR * self.robust.verify)
        start, end = self.assess(theta0, final), self.assess(theta, final)
        if robust_better(end, start, self.steps):
            return theta
        out.stop_reason += "; the start θ kept: the result did not beat it on the final check"
        return theta0


def _record(
    it: int, k: int, a: RobustAssessment, accepted: bool, radius: float, ascent: float,
    theta: np.ndarray | None = None,
) -> Candidate:  # fmt: skip
    """A robust step's candidate (its score is not kept: NaN; the start has ascent 0)."""
    th = a.theta if theta is None else theta
    return Candidate(it, k, np.asarray(th, dtype=float).copy(), a.E, a.case, accepted,
                     float(radius), math.nan, a.reward, a.infeasibility, 0, a.limiting,
                     ascent)  # fmt: skip


__all__ = [
    "Event",
    "RobustAssessment",
    "RobustRFGGD",
    "RobustResult",
    "robust_better",
    "sample_events",
]
