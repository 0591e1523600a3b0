r"""The feasible-direction LP of RFGGD (paper eqs. for Case 1 and Case 2), built once.

    max_d  cᵀd   s.t.   e_i + (∇θ e_i) d ≥ 0   for every linearised margin row i,
                        ℓ ≤ d ≤ υ     (ℓ = max(−Δ, θ_lo − θ), υ = min(Δ, θ_hi − θ)),

with c = ∇θR (Case 1) or the ascent direction of the limiting constraints' C1 (Case 2). It is
one Clarabel solver object, set up once per run with a fixed sparsity pattern of ``max_rows``
margin rows (unused rows are 0 ≤ 0) and re-parameterised on every call with Clarabel's data
update (``solver.update(q=…, A=…, b=…)``), so each iteration pays only the interior-point solve.

Before the solve, rows the box already implies are dropped (exactly: row i of A d ≤ b is
redundant when max_{ℓ ≤ d ≤ υ} A_i d = Σ_j max(A_ij ℓ_j, A_ij υ_j) ≤ b_i, i.e. it cannot bind
within the trust region), and the others are scaled to ‖A_i‖∞ = 1; the objective is scaled to
‖c‖∞ = 1. None of this changes the feasible set or the maximiser; together they keep a horizon
of thousands of far-from-active rows (a 1000-step rollout with four rows a step) from swamping
the interior-point method with badly scaled constraints. Should Clarabel still stop short, the
same LP goes to HiGHS' simplex; a SolverError is raised only if both fail.
"""

from __future__ import annotations

import clarabel
import numpy as np
import scipy.sparse as sp

from rfggd_cli.errors import SolverError

SNAP_TOL = 1e-6  # relative distance (parameter units) within which d is put on its box bound
GRAD_TOL = 1e-9  # linearised rows with ‖∇e‖∞ at most this times (1 + |e|) are dropped
REDUNDANT_TOL = 1e-12  # relative: rows within this of binding at the box's worst corner stay


class DirectionLP:
    """max cᵀd s.t. A d ≤ b, ℓ ≤ d ≤ υ, with at most ``max_rows`` rows in A.

    Clarabel form: min −cᵀd s.t. [A; −I; I] d + s = [b; −ℓ; υ], s ≥ 0 (dense, all entries
    structural so that any A can be written into the same pattern).
    """

    def __init__(self, n_theta: int, max_rows: int) -> None:
        self.n, self.m = n_theta, max(1, max_rows)
        rows = self.m + 2 * n_theta
        dense = np.ones((rows, n_theta))
        indptr = np.arange(0, rows * n_theta + 1, rows)
        indices = np.tile(np.arange(rows), n_theta)
        self._A = sp.csc_matrix((dense.T.ravel(), indices, indptr), shape=(rows, n_theta))
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.presolve_enable = False
        settings.input_sparse_dropzeros = False
        P = sp.csc_matrix((n_theta, n_theta))
        self._solver = clarabel.DefaultSolver(
            P,
            np.zeros(n_theta),
            self._A,
            np.zeros(rows),
            [clarabel.NonnegativeConeT(rows)],
            settings,
        )

    def solve(
        self, c: np.ndarray, A: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray
    ) -> np.ndarray:
        """The maximiser d; A (k, n_θ), b (k,) with k ≤ max_rows. Raises SolverError."""
        if A.shape[0] > self.m:
            raise ValueError(f"A: expected at most {self.m} rows, got {A.shape[0]}")
        lo = np.minimum(lo, hi)
        c = np.asarray(c, dtype=float)
        if not np.isfinite(c).all():
            raise SolverError("feasible-direction LP: the objective (a gradient) is not finite")
        c = c / max(float(np.abs(c).max()), np.finfo(float).tiny)  # same argmax, sane scale
        A, b = binding_rows(A, b, lo, hi)
        k = A.shape[0]
        full = np.zeros((self.m + 2 * self.n, self.n))
        full[:k] = A
        full[self.m : self.m + self.n] = -np.eye(self.n)
        full[self.m + self.n :] = np.eye(self.n)
        rhs = np.concatenate([np.zeros(self.m), -lo, hi])
        rhs[:k] = b
        self._solver.update(q=-c, A=full.T.ravel().copy(), b=rhs)
        sol = self._solver.solve()
        S = clarabel.SolverStatus
        if sol.status in (S.Solved, S.AlmostSolved):
            d = np.asarray(sol.x, dtype=float)
        else:  # the interior point gave up (it happens on badly scaled rows): ask a simplex
            d = _simplex(c, A, b, lo, hi, str(sol.status))
        d = np.clip(d, lo, hi)
        # an interior-point solution sits ~1e-8 inside an active bound: put it on the bound
        for bound in (lo, hi):
            near = np.abs(d - bound) <= SNAP_TOL * (1.0 + np.abs(bound))
            d = np.where(near, bound, d)
        return d


def _simplex(
    c: np.ndarray, A: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray, why: str
) -> np.ndarray:
    """The same LP by HiGHS' dual simplex (exact vertex); SolverError if it fails too."""
    from scipy.optimize import linprog  # SciPy's optimisation: only if Clarabel stops short

    res = linprog(
        -c,
        A_ub=A if len(A) else None,
        b_ub=b if len(A) else None,
        bounds=list(zip(lo, hi, strict=True)),
        method="highs",
    )
    if res.status != 0:
        raise SolverError(
            f"feasible-direction LP failed: Clarabel {why}, HiGHS status {res.status} "
            f"({res.message})"
        )
    return np.asarray(res.x, dtype=float)


def binding_rows(
    A: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The rows of A d ≤ b that the box ℓ ≤ d ≤ υ does not imply, scaled to ‖A_i‖∞ = 1
    (module docstring); A (k, n), b (k,)."""
    worst = np.maximum(A * lo, A * hi).sum(axis=1)  # max of A_i d over the box
    keep = worst > b - REDUNDANT_TOL * (1.0 + np.abs(b))
    A, b = A[keep], b[keep]
    scale = np.abs(A).max(axis=1) if A.size else np.ones(0)
    scale = np.where(scale > 0, scale, 1.0)
    return A / scale[:, None], b / scale


def linearised_rows(
    margins: np.ndarray, d_margins: np.ndarray, *, grad_tol: float = GRAD_TOL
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
