r"""Small dense linear algebra for the compiled QP kernels (numba, float64, one problem a call).

* ``cholesky(H, L)``: H = L Lᵀ for a symmetric H; refuses (returns False) when a pivot falls
  below ``1e-11 · max_i H_ii``, i.e. when H is not safely positive definite (the caller then
  takes the proximal-point path of :mod:`rfggd_cli.qp._kernels`).
* ``inverse_transpose_lower(L, J)``: J = L⁻ᵀ (upper triangular), the starting basis of the
  Goldfarb–Idnani factorisation J = L⁻ᵀ Q.
* ``lu_solve(K, b, x)``: K x = b by Gaussian elimination with partial pivoting; refuses a pivot
  below ``1e-13 · max|K_ij|`` (numerically singular K); ``lu_solve_inplace`` overwrites K, b.
* ``givens(a, b)``: (c, s, r) with [c s; −s c][a; b] = [r; 0].
* ``symmetric_part(P, H)``: H = ½(P + Pᵀ), the matrix both QP paths factorise.
* ``copy_vector(src, dst)``, ``copy_matrix(src, dst)``: dst = src element by element, for arrays
  of one shape. numba's slice assignment ``dst[:] = src`` broadcasts and builds its shape-error
  message from strings: 4.7 s of compilation for one ``J[:, :] = J0`` (measured, numba 0.68).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def cholesky(H, L):
    """Lower Cholesky factor of H into L; False when a pivot is not safely positive."""
    n = H.shape[0]
    hmax = 0.0
    for i in range(n):
        hmax = max(hmax, abs(H[i, i]))
    if hmax == 0.0:
        return False
    for j in range(n):
        s = H[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if s <= 1e-11 * hmax:
            return False
        L[j, j] = np.sqrt(s)
        for i in range(j + 1, n):
            t = H[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / L[j, j]
        for i in range(j):
            L[i, j] = 0.0
    return True


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def inverse_transpose_lower(L, J):
    """J = L⁻ᵀ for a lower-triangular L with a nonzero diagonal (J is upper triangular)."""
    n = L.shape[0]
    for i in range(n):
        for j in range(n):
            J[i, j] = 0.0
    # column j of L⁻ᵀ solves Lᵀ x = e_j (back substitution; x_i = 0 for i > j)
    for j in range(n):
        J[j, j] = 1.0 / L[j, j]
        for i in range(j - 1, -1, -1):
            s = 0.0
            for k in range(i + 1, j + 1):
                s += L[k, i] * J[k, j]
            J[i, j] = -s / L[i, i]


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def lu_solve(K, b, x):
    """Solve K x = b by Gaussian elimination with partial pivoting; False if K is singular."""
    return lu_solve_inplace(K.copy(), b.copy(), x)


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def lu_solve_inplace(A, r, x):
    """``lu_solve`` that overwrites A and r (no allocation)."""
    m = A.shape[0]
    kmax = 0.0
    for i in range(m):
        for j in range(m):
            kmax = max(kmax, abs(A[i, j]))
    if kmax == 0.0:
        return m == 0
    for c in range(m):
        piv = c
        for i in range(c + 1, m):
            if abs(A[i, c]) > abs(A[piv, c]):
                piv = i
        if abs(A[piv, c]) <= 1e-13 * kmax:
            return False
        if piv != c:
            for j in range(m):
                A[c, j], A[piv, j] = A[piv, j], A[c, j]
            r[c], r[piv] = r[piv], r[c]
        for i in range(c + 1, m):
            f = A[i, c] / A[c, c]
            if f != 0.0:
                for j in range(c, m):
                    A[i, j] -= f * A[c, j]
                r[i] -= f * r[c]
    for i in range(m - 1, -1, -1):
        s = r[i]
        for j in range(i + 1, m):
            s -= A[i, j] * x[j]
        x[i] = s / A[i, i]
    return True


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def givens(a, b):
    """(c, s, r) with [c s; −s c] [a; b] = [r; 0]."""
    if b == 0.0:
        return 1.0, 0.0, a
    r = np.hypot(a, b)
    return a / r, b / r, r


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def copy_vector(src, dst):
    """dst[i] = src[i] for vectors of one length."""
    for i in range(src.shape[0]):
        dst[i] = src[i]


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def copy_matrix(src, dst):
    """dst[i, j] = src[i, j] for matrices of one shape."""
    for i in range(src.shape[0]):
        for j in range(src.shape[1]):
            dst[i, j] = src[i, j]


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def symmetric_part(P, H):
    """H[i, j] = ½(P[i, j] + P[j, i])."""
    n = P.shape[0]
    for i in range(n):
        for j in range(n):
            H[i, j] = 0.5 * (P[i, j] + P[j, i])
