r"""NumPy-level batched QP/LP solve without torch: ``solve_arrays`` and the backend dispatch.

    z* = argmin_z ½ zᵀPz + qᵀz   s.t.   G z ≤ h,   A z = b,      P = Pᵀ ⪰ 0 (P = 0: an LP).

This module never imports torch (rollouts and sweeps run without it); the differentiable torch
layer on top of it is :mod:`rfggd_cli.qp.solve`.

Rows and bounds
---------------
* h_i = +∞: no constraint. The row is dropped for that problem (λ_i = 0, never active), and its
  margin h_i − G_i z is +∞.
* h_i = −∞: the row can never hold; the problem is ``infeasible`` (detail ``NEG_INF_BOUND``).
* NaN anywhere, or ±∞ in P, q, G, A, b: that problem is ``failed`` (detail ``NONFINITE``); its
  neighbours in the batch are solved as usual. Nothing raises.

Backends and dispatch (``sol.backend``, ``sol.detail`` per problem)
-------------------------------------------------------------------
* ``backend="fast"`` (default): the compiled dense kernel (:mod:`rfggd_cli.qp._kernels`:
  Goldfarb–Idnani with a QR-factorised working set, proximal point for PSD P, polish), except
  for problems that are both large, n·(p + m) > ``DENSE_MAX_WORK`` = 40 000 (e.g. 100
  variables × 400 rows), and sparse, at most ``SPARSE_DENSITY`` = 10% nonzero entries in
  [P; G; A]: those go to Clarabel (detail ``SIZE``), whose sparse factorisation is then the
  better-suited method. Measured here (dense kernel vs Clarabel called directly): dense data,
  150 variables × 300 rows 0.02 s vs 0.06–0.3 s, 500 × 500 0.4 s vs ~1 s, 500 × 1000 1.3 s vs
  3–5 s (the kernel's cost grows like n²(n + p + m), Clarabel's like (n + p + m)³ on dense
  data, so dense problems of any size stay on the kernel); sparse data, 300 × 600 at 2%
  0.16 s vs 0.04 s, 500 × 1000 at 1% 1.5 s vs 0.09 s.
* One variable and no equalities (the car): a process that has not loaded the kernel solves
  them with the NumPy closed form (:mod:`rfggd_cli.qp._closed_form`, the kernel's answers bit
  for bit) for as long as that costs less than numba's ~0.5 s start-up
  (:func:`_closed_form_serves`).
* Every answer of the kernel is verified before it is reported (:mod:`rfggd_cli.qp._certify`):
  ``optimal`` needs a KKT residual ≤ 1e-9, ``infeasible`` a Farkas certificate that passes its
  float64 check. A problem the kernel cannot settle that way (not converged, uncertified
  infeasibility, KKT residual above tolerance) is re-solved by Clarabel, and the detail says why.
* ``backend="clarabel"``: every problem through Clarabel (detail ``REQUESTED``).
* Clarabel's answers are verified too. An optimal point is polished (the KKT system on its
  active set {λ_i > h_i − G_i z} solved exactly, kept if feasible with λ ≥ 0) and reported
  ``optimal`` when its KKT residual is ≤ 1e-9 (polished) or ≤ ``REFERENCE_KKT_TOL`` = 1e-7 (the
  interior point's own answer, which stops at relative tolerances of 1e-10 on a scaled
  problem; the detail then gives the residual); above that it is ``failed``. Infeasible and
  unbounded verdicts keep Clarabel's status; the detail says whether its certificate passed
  the float64 checks.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

from rfggd_cli.qp import _closed_form
from rfggd_cli.qp.status import BACKEND_NAMES, KKT_TOL, QPDetail, QPStatus, labels

BACKENDS = ("fast", "clarabel")
DENSE_MAX_WORK = 40_000
SPARSE_DENSITY = 0.1
REFERENCE_KKT_TOL = 1e-7
# multiplier threshold of the active set: the fast path's λ are exact, an unpolished interior
# point leaves ~1e-9 on slack constraints
ACT_TOL = {"fast": 1e-9, "clarabel": 1e-6}
_FALLBACK = (int(QPDetail.NOT_CONVERGED), int(QPDetail.UNCERTIFIED), int(QPDetail.KKT_RESIDUAL))
FAST, CLARABEL, NONE = 0, 1, 2  # backend codes (``BACKEND_NAMES``)


@dataclass(slots=True)
class ArraySolution:
    """Solution of a batch of B problems (NumPy arrays; NaN where not optimal).

    z (B, n); lam: λ ≥ 0 (B, p), 0 on dropped rows; nu: ν (B, m); codes: :class:`QPStatus`
    (B,) int8; active: (B, p) bool, the active set used by the derivative; detail_codes:
    :class:`QPDetail` (B,) int8; backend_codes: (B,) int8 into ``BACKEND_NAMES`` (None: all
    ``fast``); notes: extra text per problem index (Clarabel's verdict). Unpacks as
    ``z, lam, status, active`` (the rollout's four arrays).
    """

    z: np.ndarray
    lam: np.ndarray
    nu: np.ndarray
    codes: np.ndarray
    active: np.ndarray
    detail_codes: np.ndarray
    backend_codes: np.ndarray | None = None
    notes: dict[int, str] | None = None

    def __iter__(self):
        return iter((self.z, self.lam, self.codes, self.active))

    @property
    def status(self) -> np.ndarray:
        """Labels ``optimal`` | ``infeasible`` | ``unbounded`` | ``failed`` (B,) str."""
        return labels(self.codes)

    @property
    def backend(self) -> np.ndarray:
        """``fast`` | ``clarabel`` | ``none`` (data not solvable) per problem (B,) str."""
        codes = self.backend_codes
        names = BACKEND_NAMES[np.zeros(self.codes.shape[0], np.int8) if codes is None else codes]
        unsolved = (self.detail_codes == QPDetail.NONFINITE) | (
            self.detail_codes == QPDetail.NEG_INF_BOUND
        )
        names[unsolved] = BACKEND_NAMES[NONE]
        return names

    @property
    def detail(self) -> np.ndarray:
        """Why each problem has its status and who answered (B,) str."""
        out = [QPDetail(int(c)).message for c in self.detail_codes]
        for k, note in (self.notes or {}).items():
            out[k] = f"{out[k]}; {note}"
        return np.array(out, dtype=object)


def _batched(x: np.ndarray, core: int, B: int) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    if x.ndim == core:
        x = np.broadcast_to(x, (B, *x.shape))
    # C-contiguous and writeable: numba compiles a separate kernel for read-only arrays (a
    # broadcast array is one), which would cost a second compilation
    return np.require(x, np.float64, ["C", "W"])


_NO_EQUALITIES: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # A (1, 0, n), b (1, 0) by n


def no_equalities(B: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """A (B, 0, n) and b (B, 0): no equality rows (empty, so shared freely for B = 1)."""
    if B != 1:
        return np.zeros((B, 0, n)), np.zeros((B, 0))
    empty = _NO_EQUALITIES.get(n)
    if empty is None:
        empty = _NO_EQUALITIES[n] = (np.zeros((1, 0, n)), np.zeros((1, 0)))
    return empty


def solve_arrays(
    P: np.ndarray,
    q: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    *,
    backend: str = "fast",
    A: np.ndarray | None = None,
    b: np.ndarray | None = None,
) -> ArraySolution:
    """Batched solve without autograd, for rollouts and sweeps (module docstring).

    q (B, n) and h (B, p) are batched; P (n, n), G (p, n), A (m, n) may be shared or batched
    (B, …); b (B, m) or (m,). Returns an :class:`ArraySolution` (unpacks as z, λ, status, active).
    """
    q = np.asarray(q, dtype=np.float64)
    B, n = q.shape
    arrays = [
        _batched(P, 2, B),
        np.require(q, np.float64, ["C", "W"]),
        _batched(G, 2, B),
        _batched(h, 1, B),
    ]
    if A is None:
        arrays += list(no_equalities(B, n))
    else:
        arrays += [_batched(A, 2, B), _batched(np.zeros(0) if b is None else b, 1, B)]
    return solve_batch(*arrays, backend=backend)


def solve_batch(
    P: np.ndarray,
    q: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    A: np.ndarray,
    b: np.ndarray,
    *,
    backend: str = "fast",
) -> ArraySolution:
    """Solve (B,n,n), (B,n), (B,p,n), (B,p), (B,m,n), (B,m) float64 C-contiguous arrays."""
    B, n = q.shape
    p, me = h.shape[1], b.shape[1]
    if backend not in BACKENDS:
        raise ValueError(f"backend: expected one of {BACKENDS}, got {backend!r}")
    fast = None
    if backend == "fast" and _closed_form_serves(B, n, p, me):
        fast = _closed_form.solve_batch(P, q, G, h, act_tol=ACT_TOL["fast"])
    elif backend == "fast" and not _large_and_sparse(P, G, A, n, p, me):
        from rfggd_cli.qp import _kernels  # numba: imported where a batch needs it

        fast = _kernels.solve_batch(P, q, G, h, A, b, act_tol=ACT_TOL["fast"])
    if fast is not None:
        z, lam, nu, act, status, detail, bad = fast
        if not bad:
            return ArraySolution(z, lam, nu, status, act, detail)
        redo = np.flatnonzero((status == QPStatus.FAILED) & np.isin(detail, _FALLBACK))
        bk = np.zeros(B, dtype=np.int8)
        sol = ArraySolution(z, lam, nu, status, act, detail, bk, {})
    else:
        reason = QPDetail.REQUESTED if backend == "clarabel" else QPDetail.SIZE
        sol = ArraySolution(
            np.full((B, n), np.nan),
            np.full((B, p), np.nan),
            np.full((B, me), np.nan),
            np.empty(B, dtype=np.int8),
            np.zeros((B, p), dtype=bool),
            np.full(B, reason, dtype=np.int8),
            np.ones(B, dtype=np.int8),
            {},
        )
        redo = np.arange(B)
    for k in redo:
        _settle_with_clarabel(sol, k, P[k], q[k], G[k], h[k], A[k], b[k])
    return sol


# The kernel's start-up and the closed form's extra cost, in seconds, measured on 2 cores
# (the docstring of _closed_form_serves)
KERNEL_START_SECONDS = 0.5  # numba's import and first call, in a fresh process
CLOSED_FORM_EXCESS = (85e-6, 0.12e-6, 0.05e-6)  # extra time per batch, per problem, per row
_excess = 0.0  # the closed form's estimated extra time so far in this process, seconds


def _closed_form_serves(B: int, n: int, p: int, me: int) -> bool:
    """Whether a batch of B one-variable problems with p rows and no equalities goes to the
    NumPy closed form (:mod:`rfggd_cli.qp._closed_form`, the kernel's answers bit for bit)
    rather than the compiled kernel.

    The kernel is faster once loaded, but loading it costs a fresh process
    KERNEL_START_SECONDS (numba's import and first call, with the compiled kernels cached on
    disk as ``make`` leaves them). So this is a rent-or-buy rule: the closed form serves while
    this process has not loaded the kernel, and while its estimated extra time so far stays
    within the kernel's start-up; the batch that would pass it loads the kernel, which then
    serves every batch. The estimate per batch is CLOSED_FORM_EXCESS: 85 µs + (0.12 + 0.05 p)
    µs per problem (measured: B = 1 85–89 µs against 3 µs; B = 10 000 and p = 2, 8, 16: 0.22,
    0.57, 0.88 µs per problem more than the kernel). With accurate estimates a process pays
    at most about twice what the better of the two would have cost it; a cold numba cache
    (a first compilation takes ~20 s) makes renting the better choice still. ``rfggd run
    configs/car.yaml`` (~800 single QPs and a 60 × 60 heatmap, p = 2) ends at ~0.15 s of
    estimated extra time and ``rfggd sweep`` of a 100 × 100 car grid below 0.5 s, so neither
    imports numba; a process with more problems loads the kernel on the way, and its answers
    have the same bits."""
    global _excess
    if n != 1 or me != 0 or "rfggd_cli.qp._kernels" in sys.modules:
        return False
    per_batch, per_problem, per_row = CLOSED_FORM_EXCESS
    cost = per_batch + (per_problem + per_row * p) * B
    if _excess + cost > KERNEL_START_SECONDS:
        return False  # rented long enough: the kernel from now on
    _excess += cost
    return True


def _large_and_sparse(P, G, A, n: int, p: int, me: int) -> bool:
    """The size dispatch of the module docstring (one decision per batch: shapes are shared)."""
    if n * (p + me) <= DENSE_MAX_WORK:
        return False
    nnz = np.count_nonzero(P) + np.count_nonzero(G) + np.count_nonzero(A)
    return nnz <= SPARSE_DENSITY * (P.size + G.size + A.size)


def _settle_with_clarabel(sol: ArraySolution, k: int, P, q, G, h, A, b) -> None:
    """Solve problem k with Clarabel, verify, polish; write into row k of ``sol``."""
    from rfggd_cli.qp import _certify, _kernels  # numba, like the fast path: when used

    sol.backend_codes[k] = CLARABEL
    st, det = _kernels._data_check(P, q, G, h, A, b)
    if st >= 0:  # not solvable data: same verdict as the fast path
        sol.codes[k], sol.detail_codes[k], sol.backend_codes[k] = st, det, NONE
        _nan_row(sol, k)
        return
    from rfggd_cli.qp.reference import solve_one_clarabel  # Clarabel and scipy: when used

    r = solve_one_clarabel(P, q, G, h, A, b)
    _nan_row(sol, k)
    if r.status == QPStatus.OPTIMAL:
        z, lam, nu = r.z, r.lam, r.nu
        res0 = _certify.kkt_residual(P, q, G, h, A, b, z, lam, nu)
        polished = _polish(P, q, G, h, A, b, z, lam)
        res1 = np.inf
        if polished is not None:
            res1 = _certify.kkt_residual(P, q, G, h, A, b, *polished)
        if res1 <= KKT_TOL:
            z, lam, nu = polished
            act = lam > ACT_TOL["fast"] * max(1.0, lam.max(initial=0.0))
            sol.notes[k] = f"clarabel: optimal (polished, KKT residual {res1:.1e})"
        elif res0 <= REFERENCE_KKT_TOL:
            act = lam > ACT_TOL["clarabel"] * max(1.0, lam.max(initial=0.0))
            sol.notes[k] = f"clarabel: optimal (KKT residual {res0:.1e})"
        else:
            sol.codes[k] = QPStatus.FAILED
            sol.notes[k] = (
                f"clarabel: {r.raw}, but KKT residual {res0:.1e} > {REFERENCE_KKT_TOL:.0e}"
            )
            return
        sol.codes[k] = QPStatus.OPTIMAL
        sol.z[k], sol.lam[k], sol.nu[k], sol.active[k] = z, lam, nu, act
        return
    sol.codes[k] = r.status
    if r.status == QPStatus.INFEASIBLE:
        scale = max(np.abs(h[np.isfinite(h)]).max(initial=0.0), np.abs(b).max(initial=0.0))
        radius = _certify.farkas_radius(G, h, A, b, np.maximum(r.lam, 0.0), r.nu)
        ok = radius >= _certify.FARKAS_RADIUS * (1.0 + scale)
        sol.notes[k] = f"clarabel: {r.raw} (certificate {'verified' if ok else 'not verified'})"
    elif r.status == QPStatus.UNBOUNDED:
        ok = _certify.is_recession_descent(P, q, G, h, A, r.z)
        sol.notes[k] = f"clarabel: {r.raw} (certificate {'verified' if ok else 'not verified'})"
    else:
        sol.notes[k] = f"clarabel: {r.raw}"


def _nan_row(sol: ArraySolution, k: int) -> None:
    sol.z[k] = np.nan
    sol.lam[k] = np.nan
    sol.nu[k] = np.nan
    sol.active[k] = False


def _polish(P, q, G, h, A, b, z, lam):
    """KKT solve on the active set {λ_i > h_i − G_i z} (LAPACK; least squares when the system is
    singular); None unless λ ≥ 0 (the caller checks the KKT residual)."""
    n = q.shape[0]
    slack = h - G @ z
    act = np.isfinite(h) & (lam > slack)
    Ga = G[act]
    m, me = Ga.shape[0], A.shape[0]
    K = np.zeros((n + m + me, n + m + me))
    K[:n, :n] = 0.5 * (P + P.T)
    K[n : n + m, :n] = Ga
    K[n + m :, :n] = A
    K[:n, n:] = K[n:, :n].T
    rhs = np.concatenate([-q, h[act], b])
    try:
        sol = np.linalg.solve(K, rhs)
    except np.linalg.LinAlgError:  # a non-unique solution: the minimum-norm one
        sol = np.linalg.lstsq(K, rhs, rcond=None)[0]
    if not np.isfinite(sol).all():
        return None
    lam_a = sol[n : n + m]
    if (lam_a < -1e-9 * max(1.0, np.abs(lam_a).max(initial=0.0))).any():
        return None
    lam_p = np.zeros_like(lam)
    lam_p[act] = np.maximum(lam_a, 0.0)
    return sol[:n], lam_p, sol[n + m :]


def margins(G: np.ndarray, h: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Constraint margins e = h − G z (B, p); +∞ on dropped rows (h_i = +∞), never NaN there."""
    with np.errstate(invalid="ignore"):
        e = h - np.einsum("...pn,...n->...p", G, z)
    return np.where(h == np.inf, np.inf, e)
