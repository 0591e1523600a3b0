r"""The policy π_QP(t, x; θ) evaluated once: rows at (t, x), the QP, its solution.

One evaluation for a batch of B states and parameter vectors:

    (G, h_G, f, g) = rows at (t, x_b; θ_b)              (:meth:`CBFCLFQP.step_data`)
    z*_b = argmin ½zᵀPz + q(t, x_b)ᵀz  s.t.  G_b z ≤ h_G,b

with z = (u, δ) (δ: one slack per CLF); a controller with norm bounds on its inputs solves the
SOCP of the same rows and its cones instead (:func:`solve_conic`). The closed loop
(:func:`rfggd_cli.closed_loop.rollout`) and the controller a user steps in their own loop
(:class:`rfggd_cli.controller.Controller`) both evaluate the policy here, so there is one
controller, not two.

Shapes: x (B, n_x), θ (B, n_θ), t a float (seconds); G (B, p, n_z), h (B, p), f (B, n_x),
g (B, n_x, n_u); z (B, n_z) (NaN where the QP is not solved), λ (B, p), status (B,) QPStatus
codes, active (B, p).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from rfggd_cli.control.cbf_clf_qp import CBFCLFQP
from rfggd_cli.qp.batch import solve_arrays
from rfggd_cli.qp.status import QPStatus


@dataclass(frozen=True)
class PolicyStep:
    """One evaluation of π_QP for a batch (module docstring for the shapes)."""

    G: np.ndarray
    h: np.ndarray
    f: np.ndarray
    g: np.ndarray
    z: np.ndarray
    lam: np.ndarray
    status: np.ndarray
    active: np.ndarray

    def __iter__(self) -> Iterator[np.ndarray]:
        """Unpacks as ``G, h, f, g, z, lam, status, active``."""
        return iter((self.G, self.h, self.f, self.g, self.z, self.lam, self.status, self.active))


def evaluate_policy(
    controller: CBFCLFQP,
    t: float,
    x: np.ndarray,
    theta: np.ndarray,
    *,
    P: np.ndarray | None = None,
    backend: str = "fast",
) -> PolicyStep:
    """π_QP at (t, x; θ) for a batch (module docstring); ``P``: the controller's constant
    quadratic cost when the caller holds it already (it is the same matrix every step)."""
    G, h, f, g = controller.step_data(t, x, theta)
    P = controller.P() if P is None else P
    if controller.norm_bounds:
        z, lam, status, active = solve_conic(controller, t, x, P, controller.q(t, x), G, h)
    else:
        z, lam, status, active = solve_arrays(P, controller.q(t, x), G, h, backend=backend)
    return PolicyStep(G, h, f, g, z, lam, status, active)


def conic_standard_form(
    controller: CBFCLFQP, t: Any, x: np.ndarray, G: np.ndarray, h: np.ndarray
) -> tuple[np.ndarray, np.ndarray, Any]:
    """A (B, p + m_c, n_z), b (B, p + m_c) and the ``ConeDims`` of the SOCP whose rows are
    G z ≤ h (B, p, n_z), (B, p) and whose cones are the controller's norm bounds at (t, x)."""
    from rfggd_cli.socp import ConeDims

    B, p = h.shape
    A_c, b_c = controller.cone_rows(t, x)
    A = np.concatenate([G, np.broadcast_to(A_c, (B, *A_c.shape))], 1)
    b = np.concatenate([h, b_c], 1)
    return A, b, ConeDims(p, controller.cone_sizes)


def solve_conic(
    controller: CBFCLFQP, t: float, x: np.ndarray, P: np.ndarray, q: np.ndarray,
    G: np.ndarray, h: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """π at a controller with norm bounds: the SOCP of rows G z ≤ h and the cones of
    :meth:`CBFCLFQP.cone_rows`, by :func:`rfggd_cli.socp.batch.solve_socp_batch` (a problem
    with a row h = ±∞ by Clarabel, rows h = +∞ dropped; h = −∞ is infeasible). Returns z (NaN
    where not optimal), λ of the rows, the status codes and the active rows (s_j ≤ 1e-9 (1 + |h_j|)
    with λ_j > 0), as :func:`~rfggd_cli.qp.batch.solve_arrays` does."""
    from rfggd_cli.socp import SOCP, ConeDims, solve_socp
    from rfggd_cli.socp.batch import solve_socp_batch

    B, p = h.shape
    A, b, dims = conic_standard_form(controller, t, x, G, h)
    m_c = A.shape[1] - p
    regular = np.isfinite(h).all(1)
    out = solve_socp_batch(P, q[regular], A[regular], b[regular], dims)
    z, y, s = np.full((B, G.shape[2]), np.nan), np.zeros((B, b.shape[1])), np.zeros_like(b)
    status = np.empty(B, dtype=np.int8)
    z[regular], y[regular], s[regular], status[regular] = out.z, out.y, out.s, out.status
    for i in np.flatnonzero(~regular):
        keep = np.flatnonzero(h[i] != np.inf)
        rows = np.concatenate([keep, p + np.arange(m_c)])
        one = solve_socp(SOCP(P, q[i], A[i, rows], b[i, rows], ConeDims(keep.size, dims.soc),
                              keep, p))  # fmt: skip
        if (h[i] == -np.inf).any():
            one = dataclasses.replace(one, status=QPStatus.INFEASIBLE)
        z[i], status[i] = one.z, int(one.status)
        y[i, rows], s[i, rows] = one.y, one.s
    ok = status == QPStatus.OPTIMAL
    z[~ok] = np.nan
    lam = np.where(ok[:, None], np.maximum(y[:, :p], 0.0), np.nan)
    active = ok[:, None] & (lam > 0.0) & (s[:, :p] <= 1e-9 * (1.0 + np.abs(h)))
    return z, lam, status, active


__all__ = ["PolicyStep", "conic_standard_form", "evaluate_policy", "solve_conic"]
