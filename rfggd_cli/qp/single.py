r"""One QP at a time, without the batch's overhead: :class:`SingleQP`.

    z* = argmin_z ½ zᵀPz + qᵀz   s.t.   G z ≤ h,      P (n, n) fixed, q (n,), G (p, n), h (p,)

:func:`rfggd_cli.qp.batch.solve_arrays` stacks a batch, checks its shapes, allocates its
outputs and dispatches on its size: ~15 µs for one small problem. A controller that solves one
QP of a fixed shape per step needs none of that: :class:`SingleQP` holds P and preallocated
z, λ, ν, the working set and the empty equality block as a batch of one, and calls the same
compiled kernel (:func:`rfggd_cli.qp._kernels._solve_range`) on them, so its answers are
solve_arrays' answers bit for bit (tests/qp/test_single.py). What the kernel does not settle
(not converged, uncertified infeasibility, a KKT residual above tolerance) goes to Clarabel
exactly as in solve_arrays (:func:`rfggd_cli.qp.batch.solve_batch`), and so does a problem of
the size dispatch's large and sparse kind.

The arrays returned are this object's buffers, overwritten by the next call: copy what you
keep.
"""

from __future__ import annotations

import numpy as np

from rfggd_cli.qp import _kernels
from rfggd_cli.qp.batch import _FALLBACK, ACT_TOL, ArraySolution, _large_and_sparse, solve_batch
from rfggd_cli.qp.status import QPStatus

MAX_OUTER = 200  # proximal-point steps, as _kernels.solve_batch


class SingleQP:
    """A QP of fixed shape (n variables, p rows) with a fixed P (module docstring)."""

    def __init__(self, P: np.ndarray, p: int) -> None:
        self.P = np.require(np.asarray(P, dtype=np.float64), np.float64, ["C", "W"]).copy()
        n = self.P.shape[0]
        self.n, self.p = n, p
        self.A, self.b = np.zeros((0, n)), np.zeros(0)
        self.z, self.lam, self.nu = np.empty(n), np.empty(p), np.empty(0)
        self.active = np.zeros(p, dtype=np.bool_)
        self.status, self.detail = int(QPStatus.OPTIMAL), 0
        self.note: str | None = None  # Clarabel's verdict when it answered
        self._sparse: bool | None = None
        # the kernel's batch of one: views of the buffers above (written through)
        self._codes = np.zeros((2, 1), dtype=np.int8)  # status, detail
        self._fixed = (self.P[None], self.A[None], self.b[None])
        self._out = (self.z[None], self.lam[None], self.nu[None], self.active[None], *self._codes)
        _kernels.note_compiling(_kernels._solve_range)  # one line if it is not cached yet

    def solve(
        self, q: np.ndarray, G: np.ndarray, h: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, int, np.ndarray]:
        """z (n,), λ (p,), the QPStatus code and the active set (p,) bool for q (n,), G (p, n),
        h (p,) float64 C-contiguous (NaN z and λ unless optimal)."""
        if self._sparse is None:
            self._sparse = _large_and_sparse(self.P, G, self.A, self.n, self.p, 0)
        self.note = None
        if self._sparse:
            return self._batch(q, G, h)
        P, A, b = self._fixed
        arrays = (P, q[None], G[None], h[None], A, b, *self._out)
        if _kernels._solve_range(*arrays, ACT_TOL["fast"]):  # solve_into without its checks
            _kernels.proximal_pass(arrays, MAX_OUTER, ACT_TOL["fast"])
        st, det = int(self._codes[0, 0]), int(self._codes[1, 0])
        self.status, self.detail = st, det
        if st != QPStatus.OPTIMAL and det in _FALLBACK:
            return self._batch(q, G, h)
        return self.z, self.lam, self.status, self.active

    def _batch(self, q: np.ndarray, G: np.ndarray, h: np.ndarray):
        """The problem through solve_batch (Clarabel for the size dispatch or a fallback)."""
        sol: ArraySolution = solve_batch(self.P[None], q[None], G[None], h[None], self.A[None],
                                         self.b[None])  # fmt: skip
        self.z[:], self.lam[:], self.active[:] = sol.z[0], sol.lam[0], sol.active[0]
        self.status, self.detail = int(sol.codes[0]), int(sol.detail_codes[0])
        self.note = (sol.notes or {}).get(0)
        return self.z, self.lam, self.status, self.active


def solve_single(
    P: np.ndarray, q: np.ndarray, G: np.ndarray, h: np.ndarray
) -> tuple[np.ndarray, np.ndarray, int, np.ndarray]:
    """One QP (module docstring): copies of z (n,), λ (p,), the status code and the active set
    (p,). For many problems of one shape, keep a :class:`SingleQP`."""
    G = np.require(np.asarray(G, dtype=np.float64), np.float64, ["C", "W"])
    solver = SingleQP(P, G.shape[0])
    z, lam, status, active = solver.solve(
        np.require(np.asarray(q, dtype=np.float64), np.float64, ["C", "W"]),
        G,
        np.require(np.asarray(h, dtype=np.float64), np.float64, ["C", "W"]),
    )
    return z.copy(), lam.copy(), status, active.copy()


__all__ = ["SingleQP", "solve_single"]
