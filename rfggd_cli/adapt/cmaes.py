r"""``cmaes``: CMA-ES (the ``cma`` package) in log-space over the parameter box, seeded.

The search variable is y = log θ, bounded to [log max(θ_lo, RATE_FLOOR·θ_hi), log θ_hi], started
at log θ₀ (clipped into the box) with σ₀ = ``SIGMA0`` of the widest log-range. Each generation
(``cma``'s default population, 4 + ⌊3 ln n⌋) is one batched rollout; CMA-ES minimises
−objective. ``cma`` treats seed 0 as "random", so the seed passed is ``seed + 1``.
"""

from __future__ import annotations

import numpy as np

from rfggd_cli.adapt.assess import objective
from rfggd_cli.adapt.method import Method, Problem, register_method

SIGMA0 = 0.3  # initial step, as a fraction of the widest log-range


@register_method("cmaes")
class CMAES(Method):
    """ask → batched rollout → tell, until the budget is used up or CMA-ES stops."""

    name = "cmaes"
    seeded = True

    def begin(self, problem, first) -> None:
        super().begin(problem, first)
        import cma  # an optional baseline's package: only where CMA-ES runs

        lo, hi = problem.log_box()
        y0 = np.clip(np.log(np.maximum(problem.theta0, np.exp(lo))), lo, hi)
        sigma = SIGMA0 * float(np.max(hi - lo))
        options = {"bounds": [lo.tolist(), hi.tolist()], "seed": problem.seed + 1,
                   "verbose": -9, "verb_log": 0, "verb_disp": 0}  # fmt: skip
        self.es = cma.CMAEvolutionStrategy(y0.tolist(), sigma, options)
        self.asked: list = []

    def propose(self, problem: Problem) -> np.ndarray | None:
        if self.es.stop():
            self.stop_reason = f"CMA-ES stopped: {', '.join(self.es.stop())}"
            return None
        self.asked = self.es.ask()
        return np.exp(np.array(self.asked))

    def accept(self, problem: Problem, thetas: np.ndarray, assessed: list) -> None:
        super().accept(problem, thetas, assessed)
        values = [-objective(a, problem.steps) for a in assessed]
        if len(values) == len(self.asked):  # a generation cut short by the budget is not told
            self.es.tell(self.asked, values)
