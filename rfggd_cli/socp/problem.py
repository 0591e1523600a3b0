r"""A controller's second-order-cone program, in rows and in Clarabel's standard form.

In rows (what a CBF-CLF controller with norm bounds or robust rows writes):

    min ½zᵀPz + qᵀz   s.t.   G z ≤ h   (p rows; h_i = +∞ is no row),
                             ‖F_j z + g_j‖₂ ≤ c_jᵀ z + d_j   (one per cone j; F_j (k_j − 1, n)).

In standard form (what is solved and differentiated):

    min ½zᵀPz + qᵀz   s.t.   A z + s = b,   s ∈ K = R₊^{p'} × Q^{k_1} × … × Q^{k_N},

with A = [G_kept; −c_1ᵀ; −F_1; …], b = [h_kept; d_1; g_1; …], so that s = (h − Gz, cᵀz + d,
F z + g) per block. The map rows → (A, b) is linear, so :func:`socp_from_rows` applied to
tangents (dG, dh, dF, dg, dc, dd) gives (dA, db), and :func:`row_gradients` is its adjoint.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rfggd_cli.socp.cones import ConeDims


@dataclass(frozen=True)
class NormCone:
    """‖F z + g‖₂ ≤ cᵀz + d: F (k − 1, n), g (k − 1,), c (n,), d a float."""

    F: np.ndarray
    g: np.ndarray
    c: np.ndarray
    d: float


@dataclass(frozen=True)
class SOCP:
    """min ½zᵀPz + qᵀz s.t. A z + s = b, s ∈ K(dims): P (n, n) symmetric PSD, q (n,), A (m, n),
    b (m,). ``kept``: the rows of G (of ``p`` in all) that are rows of A (those with finite h)."""

    P: np.ndarray
    q: np.ndarray
    A: np.ndarray
    b: np.ndarray
    dims: ConeDims
    kept: np.ndarray
    p: int

    @property
    def n(self) -> int:
        return int(self.q.shape[0])


def socp_from_rows(
    P: np.ndarray,
    q: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    cones: Sequence[NormCone] = (),
    kept: np.ndarray | None = None,
) -> SOCP:
    """The standard form of the rows above; ``kept`` (default: the rows with h < +∞) fixes
    which linear rows enter, so that tangents map with the rows of the problem they perturb."""
    n = q.shape[0]
    G = np.asarray(G, dtype=float).reshape(-1, n)
    h = np.asarray(h, dtype=float).reshape(-1)
    rows = np.flatnonzero(h != np.inf) if kept is None else np.asarray(kept, dtype=np.int64)
    blocks_A, blocks_b = [G[rows]], [h[rows]]
    for cone in cones:
        F = np.asarray(cone.F, dtype=float).reshape(-1, n)
        blocks_A += [-np.asarray(cone.c, dtype=float).reshape(1, n), -F]
        blocks_b += [np.array([float(cone.d)]), np.asarray(cone.g, dtype=float).reshape(-1)]
    dims = ConeDims(int(rows.size), tuple(int(np.size(c.g)) + 1 for c in cones))
    return SOCP(
        np.asarray(P, dtype=float),
        np.asarray(q, dtype=float),
        np.vstack(blocks_A),
        np.concatenate(blocks_b),
        dims,
        rows,
        int(h.shape[0]),
    )


@dataclass(frozen=True)
class RowGradients:
    """∂L/∂ of the rows: G (p, n) and h (p,) (zero on rows that were not kept), one
    (F, g, c, d) per cone."""

    G: np.ndarray
    h: np.ndarray
    cones: list[NormCone]


def row_gradients(prob: SOCP, gA: np.ndarray, gb: np.ndarray) -> RowGradients:
    """The adjoint of :func:`socp_from_rows`: ∂L/∂A (m, n), ∂L/∂b (m,) → ∂L/∂ of the rows."""
    n, m0 = prob.n, prob.dims.nonneg
    gG = np.zeros((prob.p, n))
    gh = np.zeros(prob.p)
    gG[prob.kept] = gA[:m0]
    gh[prob.kept] = gb[:m0]
    cones = []
    for blk in prob.dims.soc_blocks():
        a = blk.start
        cones.append(NormCone(-gA[a + 1 : blk.stop], gb[a + 1 : blk.stop], -gA[a], float(gb[a])))
    return RowGradients(gG, gh, cones)
