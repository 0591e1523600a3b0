r"""Online receding-horizon RFGGD (paper §VI-B): adaptation before every control step.

At control step k (state x_k, parameters θ_k):

1. roll out H steps ahead from (t_k, x_k) with θ_k and differentiate;
2. adapt: Case 1 (∇θR over the look-ahead) when the look-ahead is feasible and k is a
   multiple of ``replan_every`` (θ is kept at the other steps), Case 2 (the infeasibility at
   the failing look-ahead step) at every step where it is infeasible. ``verified``: one trust-region
   step (:mod:`rfggd_cli.adapt.trust_region`) whose radii Δ, Δ·shrink, … (at most
   ``MAX_TRIES``, not below ``trust_radius_min``) are evaluated as one batched rollout; the
   first acceptable candidate wins, a rejection of all keeps θ and shrinks Δ (floored at
   ``trust_radius_min``), an acceptance grows it. While the look-ahead is still infeasible
   after an accepted step, up to ``max_updates_per_step`` steps are taken at the same control
   step ("for Case 2, we can perform multiple GD updates until T+1 becomes feasible", §V). If
   the look-ahead is still infeasible after them and ``starts: N`` is set, the N Sobol points
   of the parameter box (drawn once, at the first such step, :mod:`rfggd_cli.adapt.starts`)
   are rolled out over the
   look-ahead from the current state in one batched rollout, and the best of them replaces θ
   if it is better (global, then local: the next control step refines it).
   ``paper``/``unconstrained``: one unverified baseline update;
3. apply u_k = π_QP(t_k, x_k; θ_{k+1}) and step the true system.

H = 0 means constant parameters (no adaptation). The trust radius persists across control steps.

**Never earlier than the look-ahead saw.** Every accepted update is at least as good as keeping
θ on the look-ahead by the acceptance order (:func:`rfggd_cli.adapt.assess.better`), and the
look-ahead of step k + 1 is the accepted one of step k shifted by a step, so k + T_k (T_k: the
feasible steps of the look-ahead seen at step k) never decreases in the model's own closed
loop: a run ends no earlier than min(H, the constant θ's failure step)
(``tests/test_online_replan.py``).

**Look-aheads are reused.** θ_{k+1} was rolled out from x_k (the look-ahead of step 1, or the
candidate that was accepted), so u_k is that rollout's first input, x_{k+1} its second state,
and its steps 1 … H − 1 are the first H − 1 steps of the look-ahead of step k + 1: that one
costs a single new step (:func:`~rfggd_cli.closed_loop.shift_lookahead`) instead of H, and the true
step costs nothing. Times are computed from the absolute step index (``k0``), so the reused
look-ahead is bit for bit the one a fresh rollout gives (tested). What remains per control step
is the sensitivity pass, the direction LP and the candidates' batched rollout.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rfggd_cli.adapt.assess import Assessment, assess_rollout, better
from rfggd_cli.adapt.rfggd import RFGGD
from rfggd_cli.adapt.settings import AdaptSettings
from rfggd_cli.adapt.starts import rank_key, sobol_starts
from rfggd_cli.adapt.trust_region import next_radius
from rfggd_cli.closed_loop import Rollout, rollout, shift_lookahead
from rfggd_cli.control.scenario import Scenario
from rfggd_cli.progress import SILENT, Progress

MAX_TRIES = 3  # radii evaluated per verified step (one batched rollout)

# (θ, radius, accepted, rejected, (look-ahead T, limiting rows), θ's own look-ahead or None)
Adapted = tuple[np.ndarray, float, int, int, tuple[int, tuple[str, ...]], "Assessment | None"]


@dataclass
class OnlineResult:
    """The true closed loop (``roll``, with per-step θ in ``theta_path`` (steps, n_θ)).

    accepted: accepted updates; rejected: evaluated candidates that were not; rollouts and
    sensitivity_passes: the look-ahead work done (each over H steps; a look-ahead shifted from
    the last control step costs one step and is counted in ``reused_lookaheads``, not here).
    """

    roll: Rollout
    theta_path: np.ndarray
    accepted: int
    rejected: int
    horizon: int
    theta0: np.ndarray
    rollouts: int = 0
    sensitivity_passes: int = 0
    reused_lookaheads: int = 0  # look-aheads shifted from the last step, not rolled out
    lookahead: list[tuple[int, tuple[str, ...]]] | None = None  # per step: (T, limiting rows)

    def metrics(self, scenario: Scenario) -> dict:
        valid = self.theta_path[np.isfinite(self.theta_path).all(axis=1)]
        return {
            "adaptation": "rfggd-online",
            "horizon": self.horizon,
            "accepted_updates": self.accepted,
            "rejected_candidates": self.rejected,
            "lookahead_rollouts": self.rollouts,
            "reused_lookaheads": self.reused_lookaheads,
            "sensitivity_passes": self.sensitivity_passes,
            "params_initial": scenario.params_dict(self.theta0),
            "params_final": scenario.params_dict(valid[-1]),
        }


class OnlineLoop:
    """Online RFGGD between control steps (module docstring): θ, the trust radius, the work
    counters, and θ's look-ahead shifted from the last step, reused when the next state is the
    one it predicted (in the model's own closed loop it always is; a plant that differs from
    the model gets a fresh look-ahead).

    :meth:`step` adapts θ at control step k from x_k and returns it with the one-step rollout
    whose first step applies it; H = 0 keeps θ constant."""

    def __init__(
        self, scenario: Scenario, horizon: int, settings: AdaptSettings,
        theta0: np.ndarray | None = None,
    ) -> None:  # fmt: skip
        self.scenario, self.horizon, self.settings = scenario, horizon, settings
        self.opt = RFGGD(scenario, horizon, settings) if horizon > 0 else None
        self.theta0 = np.array(scenario.theta0 if theta0 is None else theta0, dtype=float)
        self.reset()

    def reset(self) -> None:
        """Back to θ₀, the initial trust radius, no look-ahead and zero counts."""
        self.theta = self.theta0.copy()
        self.radius = self.settings.trust_radius
        self.accepted = self.rejected = self.reused = 0
        self.lookahead: list[tuple[int, tuple[str, ...]]] = []
        self._ahead: Rollout | None = None  # θ's look-ahead from the predicted next state
        self._predicted: tuple[int, np.ndarray] | None = None

    def step(self, k: int, x: np.ndarray) -> tuple[np.ndarray, Rollout, int]:
        """θ adapted at control step k from x_k (n_x,), and (rollout, cell): the rollout
        whose step 0 of that cell is u_k = π_QP(t_k, x_k; θ)."""
        used = None
        ahead = self._ahead
        if ahead is not None and not (self._predicted is not None and self._predicted[0] == k
                                      and np.array_equal(self._predicted[1], x)):  # fmt: skip
            ahead = None
        if self.opt is not None:
            self.theta, self.radius, acc, rej, seen, used = adapt_once(
                self.opt, self.theta, x, k, self.radius, ahead,
                reward_step=k % self.settings.replan_every == 0,
            )  # fmt: skip
            self.accepted, self.rejected = self.accepted + acc, self.rejected + rej
            self.reused += ahead is not None
            self.lookahead.append(seen)
        if used is not None:  # u_k is the first input of θ's own look-ahead from x_k
            one, b = used.roll, used.b
        else:
            one = rollout(self.scenario, self.theta, 1, x0=x, k0=k, backend=self.settings.backend)
            b = 0
        self._ahead = self._predicted = None
        if used is not None and one.time_to_infeasibility[b] > 0:
            self._ahead = shift_lookahead(self.scenario, one, b, k, backend=self.settings.backend)
            self._predicted = (k + 1, one.x[1, b].copy())
        return self.theta, one, b


def run_online(
    scenario: Scenario,
    steps: int,
    horizon: int,
    settings: AdaptSettings,
    *,
    theta0: np.ndarray | None = None,
    progress: Progress = SILENT,
) -> OnlineResult:
    """Simulate ``steps`` control steps with an H = ``horizon`` look-ahead adaptation."""
    loop = OnlineLoop(scenario, horizon, settings, theta0)
    theta = loop.theta
    dyn, ctrl, dt = scenario.dynamics, scenario.controller, scenario.dt
    true = _empty_rollout(steps, dyn.n_x, ctrl.n_z, ctrl.n_rows, theta)
    true.t = scenario.t0 + dt * np.arange(steps + 1)
    true.x[0, 0] = scenario.x0
    path = np.full((steps, theta.size), np.nan)
    x = np.asarray(scenario.x0, dtype=float)
    with progress.task(f"online RFGGD (H = {horizon})", total=steps) as bar:
        for k in range(steps):
            theta, one, b = loop.step(k, x)
            path[k] = theta
            _copy_step(true, one, k, b)
            if one.time_to_infeasibility[b] == 0:
                true.time_to_infeasibility[0] = k
                break
            x = one.x[1, b]
            true.x[k + 1, 0] = x
            bar.advance()
    true.theta = path[:1].copy()
    opt = loop.opt
    work = (opt.rollouts, opt.sensitivity_passes) if opt is not None else (0, 0)
    seen = loop.lookahead if opt is not None else None
    return OnlineResult(true, path, loop.accepted, loop.rejected, horizon, loop.theta0.copy(),
                        *work, loop.reused, seen)  # fmt: skip


def adapt_once(
    opt: RFGGD, theta: np.ndarray, x: np.ndarray, k: int, radius: float,
    ahead: Rollout | None = None, *, reward_step: bool = True,
) -> Adapted:  # fmt: skip
    """The adaptation of control step k (module docstring); returns (θ, radius, accepted
    updates, rejected candidates, (the look-ahead's feasible steps, its limiting rows), the
    assessment of the returned θ's look-ahead from x_k, or None when it was not rolled out).

    ``ahead``: θ's look-ahead from x_k when the last step already holds it (shifted by
    :func:`~rfggd_cli.closed_loop.shift_lookahead`), so it is not rolled out again;
    ``reward_step``: whether a feasible look-ahead is ascended for reward (Case 1) at this step
    (``replan_every``); an infeasible one (Case 2) is adapted whatever it says."""
    s = opt.settings
    if ahead is not None and np.array_equal(ahead.theta[0], theta):
        cur = assess_rollout(opt.scenario, ahead, opt.steps)[0]
    else:
        cur = opt.problem.evaluate(theta, x0=x, k0=k)[0]
    seen = (cur.T, cur.limiting)
    if cur.case == 1 and (opt.scenario.reward is None or not reward_step):
        return theta, radius, 0, 0, seen, cur
    cur = opt.differentiate(cur)
    if s.variant != "verified":
        new, _ = opt.baseline_step(cur)
        changed = not np.array_equal(new, theta)
        return new, radius, int(changed), 0, seen, None if changed else cur
    accepted = rejected = 0
    for _ in range(s.max_updates_per_step):
        bt = opt.step(cur, radius, max_tries=MAX_TRIES, batch=MAX_TRIES, x0=x, k0=k)
        radius = next_radius(bt, radius, s)  # a rejection: the next control step starts shrunk
        if bt.accepted is None:
            rejected += sum(trial.ascent for trial in bt.trials)
            break
        rejected += len(bt.trials) - 1  # the accepted trial is the last one
        accepted += 1
        theta = bt.accepted.theta
        if bt.accepted.assessment.case == 1:
            cur = bt.accepted.assessment
            break  # the look-ahead is feasible: no more Case-2 updates at this step
        cur = opt.differentiate(bt.accepted.assessment)
    if cur.case == 2 and s.starts > 0:
        found = _global_look(opt, cur, x, k)
        if found is not None:
            theta, cur = found.theta.copy(), found
            accepted += 1
    return (
        theta,
        radius,
        accepted,
        rejected,
        seen,
        cur if np.array_equal(cur.theta, theta) else None,
    )


def _global_look(opt: RFGGD, cur: Assessment, x: np.ndarray, k: int) -> Assessment | None:
    """The best start point over the current look-ahead, if it beats ``cur`` (module doc).
    The points are drawn at the first global look (scipy's Sobol sampler takes a second to
    import: a run whose look-ahead never stalls does not pay it)."""
    if opt.start_points is None:
        n_theta, s = opt.scenario.theta0.size, opt.settings
        opt.start_points = sobol_starts(opt.scenario.bounds, [True] * n_theta, s.starts, s.seed)
    cands = opt.problem.evaluate(opt.start_points, x0=x, k0=k)
    best = min(cands, key=lambda a: rank_key(a.T, a.infeasibility, a.reward))
    return best if better(best, cur, opt.steps) else None


def _empty_rollout(steps: int, n_x: int, n_z: int, p: int, theta: np.ndarray) -> Rollout:
    nan = np.nan
    return Rollout(
        t=np.arange(steps + 1) * 0.0,
        x=np.full((steps + 1, 1, n_x), nan),
        z=np.full((steps, 1, n_z), nan),
        lam=np.full((steps, 1, p), nan),
        active=np.zeros((steps, 1, p), dtype=bool),
        margins=np.full((steps, 1, p), nan),
        C1=np.full((steps, 1, p), nan),
        G=np.full((steps, 1, p, n_z), nan),
        rewards=np.full((steps, 1), nan),
        status=np.full((steps, 1), -1, dtype=np.int8),
        time_to_infeasibility=np.array([steps]),
        theta=theta[None].copy(),
        steps=steps,
    )


def _copy_step(true: Rollout, one: Rollout, k: int, b: int = 0) -> None:
    """Step 0 of cell ``b`` of ``one`` as step k of the true closed loop."""
    for name in ("z", "lam", "active", "margins", "C1", "G", "rewards", "status"):
        getattr(true, name)[k, 0] = getattr(one, name)[0, b]
