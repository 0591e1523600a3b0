r"""Implicit differentiation of the QP solution through its KKT conditions (OptNet, 2017).

At a solution z* with multipliers λ* (inequalities), ν* (equalities) and active set
A = {i : λ*_i > τ}, the KKT conditions

    P z + q + G_Aᵀ λ_A + Eᵀ ν = 0,    G_A z − h_A = 0,    E z − e = 0,    λ_I = 0  (I = inactive)

(E z = e the equality constraints, called A z = b in the solver's signature) define z*(P, q, G,
h, E, e) implicitly. Differentiating gives one symmetric linear system of size n + p + m

    K [dz; dλ; dν] = −[dP z + dq + dGᵀλ + dEᵀν;  (dG z − dh)_A;  0_I;  dE z − de],
    K = [[P, G_Aᵀ, 0, Eᵀ], [G_A, 0, 0, 0], [0, 0, I_I, 0], [E, 0, 0, 0]],

which serves both directions:

* reverse mode (``vjp``): for an upstream gradient v = ∂L/∂z, solve K w = [v; 0; 0] and read off
  ∂L/∂q = −w_z, ∂L/∂P = −½(w_z zᵀ + z w_zᵀ), ∂L/∂G = −(λ w_zᵀ + w_λ zᵀ), ∂L/∂h = w_λ,
  ∂L/∂E = −(ν w_zᵀ + w_ν zᵀ), ∂L/∂e = w_ν (rows of inactive constraints are zero);
* forward mode (``jvp``): the tangent dz for given tangents of the data.

One-sided conventions (documented choices, tested in ``tests/qp/test_grad.py``)
--------------------------------------------------------------------------
* **Weakly active constraint** (margin 0, λ_i = 0: strict complementarity fails). The solution map
  has a kink there. We use A = {λ_i > τ}, i.e. such a constraint is treated as *inactive*. The
  result is the one-sided derivative for perturbations that move the constraint's margin in the
  non-binding direction (the constraint leaves the active set), which is exact on that side.
* **Degenerate LP vertex** (more than n constraints with zero margin). The multipliers are carried
  by a linearly independent basis (the Goldfarb-Idnani working set), and only those constraints
  with λ_i > τ enter A; the derivative is that of the vertex defined by this basis, the one-sided
  derivative for perturbations that keep the other zero-margin constraints slack.
* **Equalities** are always in the system. Dependent equality rows (or an equality written
  twice) make K singular: ν is then not unique, and the derivative is the least-squares one.
* **Singular K** (a non-unique solution, e.g. an LP optimum on a whole edge). The system is solved
  in the least-squares sense (minimum-norm derivative); no exception is raised.

τ = 1e-9 · max(1, ‖λ‖_∞) per problem. All arrays are NumPy float64, batched along the first axis;
equality arguments are optional (None: no equalities).
"""

from __future__ import annotations

import numpy as np


def kkt_matrix(
    P: np.ndarray, G: np.ndarray, active: np.ndarray, E: np.ndarray | None = None
) -> np.ndarray:
    """K of the module docstring; P (B,n,n), G (B,p,n), active (B,p), E (B,m,n)
    -> (B, n+p+m, n+p+m)."""
    B, n, _ = P.shape
    p = G.shape[1]
    m = 0 if E is None else E.shape[1]
    K = np.zeros((B, n + p + m, n + p + m))
    K[:, :n, :n] = 0.5 * (P + np.swapaxes(P, 1, 2))
    Ga = np.where(active[:, :, None], G, 0.0)
    K[:, n : n + p, :n] = Ga
    K[:, :n, n : n + p] = np.swapaxes(Ga, 1, 2)
    idx = np.arange(p)
    K[:, n + idx, n + idx] = np.where(active, 0.0, 1.0)
    if m:
        K[:, n + p :, :n] = E
        K[:, :n, n + p :] = np.swapaxes(E, 1, 2)
    return K


def solve_kkt(K: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Batched solve of K x = rhs, (B,m,m) and (B,m) or (B,m,k); least squares where singular."""
    vec = rhs.ndim == 2
    R = rhs[..., None] if vec else rhs
    try:
        X = np.linalg.solve(K, R)
        bad = ~np.isfinite(X).all(axis=(1, 2))
        cond_bad = np.zeros(K.shape[0], dtype=bool)
    except np.linalg.LinAlgError:
        X = np.empty_like(R)
        bad = np.ones(K.shape[0], dtype=bool)
        cond_bad = bad
    if not bad.all():
        # guard against near-singular systems: the residual must be small
        res = np.abs(np.einsum("bij,bjk->bik", K, X) - R).max(axis=(1, 2))
        scale = (
            1.0
            + np.abs(R).max(axis=(1, 2))
            + np.abs(K).max(axis=(1, 2)) * np.abs(X).max(axis=(1, 2))
        )
        cond_bad = ~(res <= 1e-8 * scale)
    bad = bad | cond_bad
    for b in np.flatnonzero(bad):
        X[b] = np.linalg.lstsq(K[b], R[b], rcond=None)[0]
    return X[..., 0] if vec else X


def vjp(
    P: np.ndarray,
    G: np.ndarray,
    z: np.ndarray,
    lam: np.ndarray,
    active: np.ndarray,
    v: np.ndarray,
    E: np.ndarray | None = None,
    nu: np.ndarray | None = None,
) -> tuple[np.ndarray, ...]:
    """Gradients (dP, dq, dG, dh) of L with ∂L/∂z = v (B, n), plus (dE, de) when E is given;
    problems with NaN z get zeros."""
    B, n = z.shape
    p = G.shape[1]
    m = 0 if E is None else E.shape[1]
    ok = np.isfinite(z).all(axis=1)
    zz = np.where(ok[:, None], z, 0.0)
    ll = np.where(ok[:, None], np.nan_to_num(lam), 0.0)
    vv = np.where(ok[:, None], v, 0.0)
    K = kkt_matrix(P, G, active, E)
    rhs = np.concatenate([vv, np.zeros((B, p + m))], axis=1)
    w = solve_kkt(K, rhs)
    wz, wl = w[:, :n], np.where(active, w[:, n : n + p], 0.0)
    dq = -wz
    outer = wz[:, :, None] * zz[:, None, :]
    dP = -0.5 * (outer + np.swapaxes(outer, 1, 2))
    lam_a = np.where(active, ll, 0.0)
    dG = -(lam_a[:, :, None] * wz[:, None, :] + wl[:, :, None] * zz[:, None, :])
    dh = wl
    if E is None:
        return dP, dq, dG, dh
    wn = np.where(ok[:, None], w[:, n + p :], 0.0)
    nn = np.where(ok[:, None], np.nan_to_num(nu), 0.0)
    dE = -(nn[:, :, None] * wz[:, None, :] + wn[:, :, None] * zz[:, None, :])
    return dP, dq, dG, dh, dE, wn


def jvp(
    P: np.ndarray,
    G: np.ndarray,
    z: np.ndarray,
    lam: np.ndarray,
    active: np.ndarray,
    dP: np.ndarray | None,
    dq: np.ndarray | None,
    dG: np.ndarray | None,
    dh: np.ndarray | None,
    E: np.ndarray | None = None,
    nu: np.ndarray | None = None,
    dE: np.ndarray | None = None,
    de: np.ndarray | None = None,
) -> np.ndarray:
    """Tangent dz for data tangents with a trailing tangent axis k.

    Shapes: dP (B,n,n,k), dq (B,n,k), dG (B,p,n,k), dh (B,p,k), dE (B,m,n,k), de (B,m,k); any
    may be None (zero). Returns dz (B, n, k). This is the forward-mode sensitivity used by the
    rollout graph.
    """
    B, n = z.shape
    p = G.shape[1]
    m = 0 if E is None else E.shape[1]
    k = next(t.shape[-1] for t in (dq, dh, dG, dP, dE, de) if t is not None)
    r_top = np.zeros((B, n, k))
    r_bot = np.zeros((B, p, k))
    r_eq = np.zeros((B, m, k))
    if dP is not None:
        dPs = 0.5 * (dP + np.swapaxes(dP, 1, 2))
        r_top += np.einsum("bijk,bj->bik", dPs, z)
    if dq is not None:
        r_top += dq
    lam_a = np.where(active, lam, 0.0)
    if dG is not None:
        r_top += np.einsum("bjik,bj->bik", dG, lam_a)
        r_bot += np.einsum("bjik,bi->bjk", dG, z)
    if dh is not None:
        r_bot -= dh
    if dE is not None:
        r_top += np.einsum("bjik,bj->bik", dE, nu)
        r_eq += np.einsum("bjik,bi->bjk", dE, z)
    if de is not None:
        r_eq -= de
    r_bot = np.where(active[:, :, None], r_bot, 0.0)
    K = kkt_matrix(P, G, active, E)
    sol = solve_kkt(K, -np.concatenate([r_top, r_bot, r_eq], axis=1))
    return sol[:, :n, :]
