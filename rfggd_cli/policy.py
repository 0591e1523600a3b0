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
    if controller.conic:
        z, lam, status, active = solve_conic(controller, t, x, P, controller.q(t, x), G, h)
    else:
        z, lam, status, active = solve_arrays(P, controller.q(t, x), G, h, backend=backend)
    return PolicyStep(G, h, f, g, z, lam, status, active)


def conic_standard_form(
    controller: CBFCLFQP, t: Any, x: np.ndarray, G: np.ndarray, h: np.ndarray
) -> tuple[np.ndarray, np.ndarray, Any]:
    """A (B, p_l + m_c, n_z), b (B, p_l + m_c) and the ``ConeDims`` of the SOCP whose linear
    rows are the controller's :attr:`~CBFCLFQP.linear_rows` of G z ≤ h (B, p, n_z), (B, p) and
    whose cones are its norm bounds and robust rows at (t, x) (:meth:`CBFCLFQP.cone_blocks`)."""
    from rfggd_cli.socp import ConeDims

    lin = controller.linear_rows
    A_c, b_c = controller.cone_blocks(t, x, G, h)
    A = np.concatenate([G[:, lin], A_c], 1)
    b = np.concatenate([h[:, lin], b_c], 1)
    return A, b, ConeDims(lin.size, controller.cone_sizes)


def row_entries(controller: CBFCLFQP, v: np.ndarray) -> np.ndarray:
    """The entries (B, p) of the rows of G from a vector v (B, p_l + m_c) of the standard form
    of :func:`conic_standard_form` (slacks s or duals y): a linear row's own entry, a robust
    row's the first entry of its cone (its margin h_j − G_j z, or its multiplier)."""
    lin = controller.linear_rows
    out = np.zeros((v.shape[0], controller.n_rows), dtype=v.dtype)
    out[:, lin] = v[:, : lin.size]
    starts = lin.size + np.cumsum((0, *controller.cone_sizes))  # each cone's first entry
    for rr, start in zip(controller.robust, starts[len(controller.norm_bounds) :], strict=False):
        out[:, rr.row] = v[:, start]
    return out


def solve_conic(
    controller: CBFCLFQP, t: float, x: np.ndarray, P: np.ndarray, q: np.ndarray,
    G: np.ndarray, h: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """π at a conic controller (norm bounds or robust rows): the SOCP of
    :func:`conic_standard_form`, by :func:`rfggd_cli.socp.batch.solve_socp_batch` (a problem
    with a row h = ±∞ by Clarabel, rows h = +∞ dropped; h = −∞ is infeasible). Returns z (NaN
    where not optimal), λ of the rows (a robust row's: its cone's first dual entry), the status
    codes and the active rows (s_j ≤ 1e-9 (1 + |h_j|) with λ_j > 0, s_j − σ_j‖(1, u)‖ for a
    robust row), as :func:`~rfggd_cli.qp.batch.solve_arrays` does."""
    from rfggd_cli.socp import SOCP, ConeDims, solve_socp
    from rfggd_cli.socp.batch import solve_socp_batch

    B = h.shape[0]
    A, b, dims = conic_standard_form(controller, t, x, G, h)
    p_l = dims.nonneg
    regular = np.isfinite(b).all(1)
    out = solve_socp_batch(P, q[regular], A[regular], b[regular], dims)
    z, y, s = np.full((B, G.shape[2]), np.nan), np.zeros_like(b), np.zeros_like(b)
    status = np.empty(B, dtype=np.int8)
    z[regular], y[regular], s[regular], status[regular] = out.z, out.y, out.s, out.status
    for i in np.flatnonzero(~regular):
        if not (np.isfinite(b[i, p_l:]).all() and np.isfinite(A[i, p_l:]).all()):
            status[i] = QPStatus.FAILED  # a cone's data not finite: no problem to solve
            continue
        keep = np.flatnonzero(b[i, :p_l] != np.inf)
        rows = np.concatenate([keep, p_l + np.arange(b.shape[1] - p_l)])
        one = solve_socp(SOCP(P, q[i], A[i, rows], b[i, rows], ConeDims(keep.size, dims.soc),
                              keep, p_l))  # fmt: skip
        if (b[i] == -np.inf).any():
            one = dataclasses.replace(one, status=QPStatus.INFEASIBLE)
        z[i], status[i] = one.z, int(one.status)
        y[i, rows], s[i, rows] = one.y, one.s
    ok = status == QPStatus.OPTIMAL
    z[~ok] = np.nan
    lam = np.where(ok[:, None], np.maximum(row_entries(controller, y), 0.0), np.nan)
    gap = row_entries(controller, s)
    if controller.robust:  # a robust row is active where its cone's slack is on the boundary
        u1 = np.concatenate([np.ones((B, 1)), np.nan_to_num(z[:, : controller.n_u])], 1)
        for rr in controller.robust:
            sigma = np.abs(np.asarray(rr.value(t, x), dtype=float))
            gap[:, rr.row] -= sigma * np.linalg.norm(u1, axis=1)
    active = ok[:, None] & (lam > 0.0) & (gap <= 1e-9 * (1.0 + np.abs(h)))
    return z, lam, status, active


__all__ = ["PolicyStep", "conic_standard_form", "evaluate_policy", "row_entries", "solve_conic"]
