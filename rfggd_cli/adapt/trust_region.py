r"""The verified trust-region step shared by offline, online and robust RFGGD.

From θ with assessment a (its LP objective c) and trust radius Δ, try the radii

    Δ, Δ·shrink, Δ·shrink², …      (each ≥ trust_radius_min, at most ``max_tries`` of them)

For each radius r the feasible-direction LP gives d(r); if ⟨c, d(r)⟩ ≤ ASCENT_TOL·(1 + ‖c‖₁)
there is no ascent direction in the linearised feasible set, and a smaller box cannot help, so
backtracking ends there. Otherwise θ + d(r) is rolled out and accepted if it is better than θ
(:func:`rfggd_cli.adapt.assess.better`). The first acceptable radius wins.

Candidates are evaluated ``batch`` radii at a time in one batched rollout (online RFGGD uses
one batch of three; offline evaluates one at a time): the first acceptable one in radius order
wins, so the outcome is the same as trying them one after the other; only the number of
rollouts differs (a batch evaluates radii the sequential order would not have needed).

After a step, the next radius is :func:`next_radius`: grown from the accepted radius
(min(r·grow, trust_radius_max)), or, when no radius was acceptable, shrunk from the last radius
that was rolled out (max(r·shrink, trust_radius_min); unchanged when none was). A local RFGGD run
(offline or robust) stops at a step without an acceptable radius, for :func:`stop_reason`.
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rfggd_cli.adapt.assess import Assessment, better
from rfggd_cli.adapt.settings import AdaptSettings
from rfggd_cli.errors import SolverError

# an LP objective ⟨c, d⟩ at most this times (1 + ‖c‖₁) is no ascent: rounding of a zero step
ASCENT_TOL = 1e-14

# why a local RFGGD run stops (metrics.json's stop_reason)
STOP_FEASIBLE = "feasible on the whole horizon, no reward to improve"
STOP_ITERATIONS = "iteration limit"
STOP_NO_STEP = "no improving step above the minimum trust radius"
STOP_NO_ASCENT = "no ascent direction in the linearised feasible set"
NO_ASCENT, MINIMUM_RADIUS = "no ascent", "minimum radius"  # Backtrack.reason of a failed step


@dataclass(frozen=True, eq=False)
class Trial:
    """One radius tried: the candidate θ + d, its assessment (the current one when there was no
    ascent), the radius, the ascent ⟨c, d⟩ the LP predicts and whether it was accepted."""

    theta: np.ndarray
    assessment: Assessment
    radius: float
    predicted_ascent: float
    accepted: bool
    ascent: bool = True  # False: the LP found no ascent direction at this radius


@dataclass
class Backtrack:
    """What a backtracking step did: the trials in order (an accepted trial is the last), the
    accepted one (or None), and why it ended without one (``"no ascent"``, ``"minimum radius"``,
    or the LP's failure)."""

    trials: list[Trial] = field(default_factory=list)
    accepted: Trial | None = None
    reason: str = ""
    rollouts: int = 0  # closed-loop rollouts evaluated (a batch may evaluate unused radii)


def no_ascent(c: np.ndarray, d: np.ndarray) -> bool:
    """⟨c, d⟩ is rounding of a zero step (no ascent direction)."""
    return float(c @ d) <= ASCENT_TOL * (1.0 + float(np.abs(c).sum()))


def backtrack_steps(
    current: Assessment,
    radius: float,
    *,
    direction: Callable[[float], np.ndarray],
    steps: int,
    shrink: float,
    min_radius: float,
    max_tries: int | None = None,
    batch: int = 1,
    reference: Assessment | None = None,
    accept: Callable[[Any, Any, int], bool] = better,
) -> Generator[np.ndarray, Sequence[Assessment], Backtrack]:
    """One verified step as a generator (module docstring): it yields the candidates to roll
    out (K, n_θ), is sent their assessments, and returns the :class:`Backtrack`. This is how a
    caller that owns the evaluation (a budget, a batched look-ahead) drives it; :func:`backtrack`
    drives it with an ``evaluate`` function.

    current: the assessment of θ, differentiated (``current.direction`` is c); direction(r):
    the LP solution d for radius r; steps: the horizon that ``better`` compares against;
    reference: what candidates must beat, when not ``current`` (robust RFGGD verifies on a
    fresh sample set: θ's assessment on that set); accept(new, old, steps): the acceptance
    order (``better``; robust RFGGD orders sample sets by their representative sample).
    """
    theta, c = current.theta, current.direction
    reference = current if reference is None else reference
    out = Backtrack()
    r = radius
    tries = 0
    while True:
        radii, ds = [], []
        while len(ds) < batch and r >= min_radius and (max_tries is None or tries < max_tries):
            tries += 1
            try:
                d = direction(r)
            except SolverError as exc:
                out.reason = str(exc)
                break
            if no_ascent(c, d):
                out.trials.append(Trial(theta + d, current, r, float(c @ d), False, ascent=False))
                out.reason = NO_ASCENT
                break
            radii.append(r)
            ds.append(d)
            r *= shrink
        if ds:
            out.rollouts += len(ds)
            assessed = yield theta + np.array(ds)
            for rr, d, cand in zip(radii, ds, assessed, strict=True):
                ok = accept(cand, reference, steps)
                out.trials.append(Trial(theta + d, cand, rr, float(c @ d), ok))
                if ok:
                    out.accepted = out.trials[-1]
                    return out
        if out.reason or r < min_radius or (max_tries is not None and tries >= max_tries):
            out.reason = out.reason or MINIMUM_RADIUS
            return out


def backtrack(
    current: Assessment,
    radius: float,
    *,
    evaluate: Callable[[np.ndarray], Sequence[Assessment]],
    **options: object,
) -> Backtrack:
    """One verified step, its candidates rolled out by ``evaluate(thetas (K, n_θ))`` (one
    batched rollout each); ``options`` as for :func:`backtrack_steps`."""
    steps = backtrack_steps(current, radius, **options)  # type: ignore[arg-type]
    try:
        thetas = next(steps)
        while True:
            thetas = steps.send(evaluate(thetas))
    except StopIteration as done:
        return done.value


def next_radius(bt: Backtrack, radius: float, settings: AdaptSettings) -> float:
    """The trust radius after the step ``bt`` taken from ``radius`` (module docstring)."""
    if bt.accepted is not None:
        return min(bt.accepted.radius * settings.grow, settings.trust_radius_max)
    evaluated = [trial for trial in bt.trials if trial.ascent]
    if not evaluated:
        return radius
    return max(evaluated[-1].radius * settings.shrink, settings.trust_radius_min)


def stop_reason(bt: Backtrack) -> str:
    """Why a local run ends at the step ``bt``, which found no acceptable radius."""
    return {NO_ASCENT: STOP_NO_ASCENT, MINIMUM_RADIUS: STOP_NO_STEP}.get(bt.reason, bt.reason)


__all__ = [
    "ASCENT_TOL",
    "STOP_FEASIBLE",
    "STOP_ITERATIONS",
    "STOP_NO_ASCENT",
    "STOP_NO_STEP",
    "Backtrack",
    "Trial",
    "backtrack",
    "backtrack_steps",
    "next_radius",
    "no_ascent",
    "stop_reason",
]
