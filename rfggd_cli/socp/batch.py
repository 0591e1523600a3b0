r"""A batch of SOCPs of one shape: the compiled interior point method, Clarabel where it fails.

    min ½zᵀP_bz + q_bᵀz   s.t.   A_b z + s = b_b,   s ∈ K (one ``ConeDims`` for the batch)

Each problem goes first through :mod:`rfggd_cli.socp._ipm` (numba; Mehrotra predictor-corrector
and a Newton polish); an answer is kept when its relative KKT residual
(:func:`rfggd_cli.socp.kkt.kkt_residual`) is at most 1e-12, after a few more Newton steps in
NumPy (:func:`rfggd_cli.socp.solve.polish`) where the compiled polish stopped between 1e-12 and
1e-7. Kept answers are optima to that accuracy, so that differences and derivatives of them are
exact: a residual of 5e-8, which passes Clarabel's check, left z 1e-9 off on a step of the
double integrator with a disc-bounded input, and a central difference 1e-3 off. Every other
problem (infeasible ones among them: the interior point method has no certificate of
infeasibility) is solved by :func:`rfggd_cli.socp.solve.solve_socp`, whose answer or
certificate is checked in turn. ``path`` says which one answered.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rfggd_cli.qp.compiling import note_compiling
from rfggd_cli.qp.status import QPStatus
from rfggd_cli.socp.cones import ConeDims
from rfggd_cli.socp.problem import SOCP
from rfggd_cli.socp.solve import _CHECK, SOCPSolution, polish, solve_socp

COMPILED, CLARABEL = 0, 1
TIGHT = 1e-12  # the compiled path's answers are kept at this residual (derivatives need them exact)
SOCP_COMPILE_SECONDS = 10  # the interior point kernel's first compilation (empty numba cache)
SOCP_NOTE = (f"note: compiling the SOCP kernel once (about {SOCP_COMPILE_SECONDS} s); later runs "
             "start at once")  # fmt: skip


@dataclass(frozen=True)
class BatchSolution:
    """z (B, n), s (B, m), y (B, m) (for an infeasible problem: NaN, NaN and its certificate),
    status (B,) QPStatus codes, residual (B,), certified (B,) bool, path (B,) COMPILED or
    CLARABEL."""

    z: np.ndarray
    s: np.ndarray
    y: np.ndarray
    status: np.ndarray
    residual: np.ndarray
    certified: np.ndarray
    path: np.ndarray

    def one(self, i: int) -> SOCPSolution:
        """Problem i as a :class:`~rfggd_cli.socp.solve.SOCPSolution` (for the derivatives)."""
        raw = "compiled" if self.path[i] == COMPILED else "clarabel"
        return SOCPSolution(QPStatus(int(self.status[i])), self.z[i], self.s[i], self.y[i],
                            float(self.residual[i]), bool(self.certified[i]), raw)  # fmt: skip


def solve_socp_batch(
    P: np.ndarray, q: np.ndarray, A: np.ndarray, b: np.ndarray, dims: ConeDims
) -> BatchSolution:
    """Solve the batch: P (n, n) or (B, n, n), q (B, n), A (B, m, n), b (B, m)."""
    from rfggd_cli.socp._ipm import solve_batch

    note_compiling(solve_batch, SOCP_NOTE)
    q = np.ascontiguousarray(q, dtype=float)
    B, n = q.shape
    P = np.broadcast_to(np.asarray(P, dtype=float), (B, n, n))
    P = np.ascontiguousarray(0.5 * (P + np.swapaxes(P, 1, 2)))
    A = np.ascontiguousarray(A, dtype=float)
    b = np.ascontiguousarray(b, dtype=float)
    m = dims.size
    z, s, y = np.zeros((B, n)), np.zeros((B, m)), np.zeros((B, m))
    residual, iterations = np.empty(B), np.empty(B, dtype=np.int64)
    soc = np.asarray(dims.soc, dtype=np.int64)
    solve_batch(P, q, A, b, dims.nonneg, soc, z, s, y, residual, iterations)
    status = np.full(B, int(QPStatus.OPTIMAL), dtype=np.int8)
    certified = residual <= TIGHT
    path = np.full(B, COMPILED, dtype=np.int8)
    kept = np.arange(dims.nonneg)
    for i in np.flatnonzero(~certified):
        prob = SOCP(P[i], q[i], A[i], b[i], dims, kept, dims.nonneg)
        if np.isfinite(residual[i]) and residual[i] <= _CHECK:  # close: Newton from it
            zi, si, yi, res = polish(prob, z[i], s[i], y[i], steps=6)
            if res <= TIGHT:
                z[i], s[i], y[i], residual[i], certified[i] = zi, si, yi, res, True
                continue
        one = solve_socp(prob)
        z[i], s[i], y[i] = one.z, one.s, one.y
        status[i], residual[i], certified[i] = int(one.status), one.residual, one.certified
        path[i] = CLARABEL
    return BatchSolution(z, s, y, status, residual, certified, path)
