r"""Global starts for RFGGD: a space-filling look at the parameter box before the local method.

RFGGD is local: from a θ₀ whose closed loop fails early (a conflict between a barrier and the
input bounds, say) every first-order step may stay infeasible at the same step, while a
different region of the box is feasible throughout. ``adaptation.starts: N`` draws N parameter
vectors from a scrambled Sobol sequence (``scipy.stats.qmc.Sobol``, seeded by ``seed``: the same
config gives the same starts), rolls all of them out in **one batched rollout**, ranks them by
the order RFGGD itself uses (time to infeasibility, then smaller infeasibility at the failing
step, then larger reward) and hands the best ``refine`` of them, θ₀ included, to RFGGD.

Coordinates that are class-K rates are drawn log-uniformly in [ρ_lo, ρ_hi], with
ρ_lo = max(θ_lo, RATE_FLOOR · ρ_hi): rates matter by their order of magnitude (α = 0.15 and
α = 15 behave differently, α = 15 and α = 15.5 do not), and a log scale cannot reach 0, so the
floor stands for "off". Other parameters are drawn uniformly in their box.

Why starts and not a continuation (a sequence of problems with the input bounds tightened
step by step, each solved by RFGGD from the previous θ): measured on the leader-follower with
|v|, |ω| ≤ 4 from the default θ₀ (the shipped settings, 20 iterations per stage), the
continuation 40 → 20 → 12 → 8 → 6 → 5 → 4 m/s, rad/s stays feasible for 1000 steps down to 8,
loses it at 6 (8 steps, no ascent direction), regains it at 5 and ends at 4 with 32 feasible
steps, after 33 s. The optimum for loose bounds sits where tight bounds fail early; the
feasible cells for |v|, |ω| ≤ 4 are elsewhere in the box, and 64 Sobol starts reach 1000/1000
steps there in 18 s (``tests/adapt/test_starts.py`` checks a shorter version). Starts cost one
batched rollout of N + 1 cells, and they are deterministic.

**Under a budget** of B rollouts (``rfggd compare --budget``, ``adaptation.budget``) the local
run from θ₀ goes first, exactly as RFGGD without starts would run it, and the starts get what it
leaves: N_B = min(N, ⌊STARTS_SHARE · B_left⌋) (:func:`starts_within`), so that ranking them
takes at most that share and the rest pays for refining the best of them. The result is the best
of every local run (θ₀'s included) and of the starts left unrefined, so it is never worse than
RFGGD without starts under the same budget. Measured on the car from both paper starts (a
sensitivity pass charged one rollout, budgets 2 to 128, seeds 0 to 4): 64 starts drawn first
used the whole of any budget ≤ 64 on the ranking and returned θ₀ (91 steps where RFGGD reaches
142); scaled and drawn first, they still ended below RFGGD in most seeds of budgets 4 to 20; in
this order no budget and no seed ends below it. On the leader-follower with |v|, |ω| ≤ 4, where
RFGGD stalls at 7 steps, every seed reaches 1000 of 1000 steps from a budget of 64.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

RATE_FLOOR = 1e-4  # lowest rate drawn, as a fraction of the rate's upper bound
STARTS_SHARE = 0.5  # the largest share of a finite budget that ranking global starts may take


def starts_within(n: int, budget: float) -> int:
    """The global starts a budget of ``budget`` rollouts pays for (module docstring): ``n`` when
    the budget is unlimited, else at most ⌊STARTS_SHARE · budget⌋."""
    if not math.isfinite(budget):
        return n
    return max(0, min(n, math.floor(STARTS_SHARE * budget + 1e-9)))


def sobol_starts(bounds: np.ndarray, rates: Sequence[bool], n: int, seed: int) -> np.ndarray:
    """n points (n, n_θ) of a scrambled Sobol sequence in the box ``bounds`` (n_θ, 2); rate
    coordinates log-uniform (module docstring). Deterministic for a given seed."""
    bounds = np.asarray(bounds, dtype=float)
    dim = bounds.shape[0]
    if n <= 0:
        return np.zeros((0, dim))
    from scipy.stats import qmc  # scipy.stats takes ~0.5 s to import: only where starts are drawn

    sampler = qmc.Sobol(d=dim, scramble=True, seed=np.random.default_rng(seed))
    m = int(np.ceil(np.log2(max(n, 2))))
    unit = sampler.random_base2(m)[:n]
    lo, hi = bounds[:, 0], bounds[:, 1]
    out = lo + unit * (hi - lo)
    for j, is_rate in enumerate(rates):
        if is_rate and hi[j] > 0:
            floor = max(lo[j], RATE_FLOOR * hi[j])
            out[:, j] = np.exp(np.log(floor) + unit[:, j] * (np.log(hi[j]) - np.log(floor)))
    return np.clip(out, lo, hi)


def rank_key(T: int, infeasibility: float, reward: float) -> tuple[float, float, float]:
    """Sort key of an assessed θ, best first: longer horizon, then smaller infeasibility at
    the failing step, then larger reward (the lexicographic order of RFGGD's acceptance)."""
    return (-float(T), float(infeasibility), -float(reward))


__all__ = ["RATE_FLOOR", "STARTS_SHARE", "rank_key", "sobol_starts", "starts_within"]
