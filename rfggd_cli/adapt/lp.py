r"""The feasible-direction LP of RFGGD (paper eqs. for Case 1 and Case 2), built once.

    max_d  cᵀd   s.t.   e_i + (∇θ e_i) d ≥ 0   for every linearised margin row i,
                        ℓ ≤ d ≤ υ     (ℓ = max(−Δ, θ_lo − θ), υ = min(Δ, θ_hi − θ)),

with c = ∇θR (Case 1) or the ascent direction of the limiting constraints' C1 (Case 2). The
problem is a cvxpy problem with parameters (A, b, c, ℓ, υ) of fixed size (``max_rows`` rows;
unused rows are zero), compiled once and re-solved with Clarabel on every call: the
canonicalisation cost is paid once per run, not once per iteration.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np

from rfggd_cli.errors import SolverError


class DirectionLP:
    """max cᵀd s.t. A d ≤ b, ℓ ≤ d ≤ υ, with at most ``max_rows`` rows in A."""

    def __init__(self, n_theta: int, max_rows: int) -> None:
        self.n_theta, self.max_rows = n_theta, max(1, max_rows)
        self.d = cp.Variable(n_theta)
        self.A = cp.Parameter((self.max_rows, n_theta))
        self.b = cp.Parameter(self.max_rows)
        self.c = cp.Parameter(n_theta)
        self.lo = cp.Parameter(n_theta)
        self.hi = cp.Parameter(n_theta)
        cons = [self.A @ self.d <= self.b, self.d >= self.lo, self.d <= self.hi]
        self.problem = cp.Problem(cp.Maximize(self.c @ self.d), cons)

    def solve(
        self, c: np.ndarray, A: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray
    ) -> np.ndarray:
        """The maximiser d; A (m, n_θ), b (m,) with m ≤ max_rows. Raises SolverError."""
        m = A.shape[0]
        if m > self.max_rows:
            raise ValueError(f"A: expected at most {self.max_rows} rows, got {m}")
        Af = np.zeros((self.max_rows, self.n_theta))
        bf = np.zeros(self.max_rows)
        Af[:m], bf[:m] = A, b
        self.A.value, self.b.value, self.c.value = Af, bf, np.asarray(c, dtype=float)
        self.lo.value, self.hi.value = np.minimum(lo, hi), hi
        try:
            self.problem.solve(solver=cp.CLARABEL)
        except cp.error.SolverError as exc:  # pragma: no cover - defensive
            raise SolverError(f"feasible-direction LP failed: {exc}") from exc
        if self.problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or self.d.value is None:
            raise SolverError(f"feasible-direction LP ended with status {self.problem.status}")
        d = np.clip(np.asarray(self.d.value, dtype=float), self.lo.value, hi)
        # an interior-point solution sits ~1e-8 inside an active bound: put it on the bound
        for bound in (self.lo.value, hi):
            near = np.abs(d - bound) <= 1e-6 * (1.0 + np.abs(bound))
            d = np.where(near, bound, d)
        return d


def linearised_rows(
    margins: np.ndarray, d_margins: np.ndarray, *, grad_tol: float = 1e-9
) -> tuple[np.ndarray, np.ndarray]:
    """Rows (A, b) of e + ∇e d ≥ 0 as A d ≤ b: A = −∇e, b = e.

    margins (T, p), d_margins (T, p, n_θ). Rows whose gradient is at rounding level are dropped:
    they are constant to first order (an active constraint that stays active has e ≡ 0, ∇e ≡ 0),
    and a 1e-16 row would otherwise forbid a whole half-space of directions.
    """
    e = margins.reshape(-1)
    G = d_margins.reshape(-1, d_margins.shape[-1])
    keep = np.isfinite(e) & (np.abs(G).max(axis=1) > grad_tol * (1.0 + np.abs(e)))
    return -G[keep], np.maximum(e[keep], 0.0)
