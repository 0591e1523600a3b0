r"""One step of π_QP(t, x; θ) for one real state: generated rows, then one compiled QP solve.

    (G, h, q) = rows at (t, x; θ)                    (:mod:`rfggd_cli.control.fast_rows`)
    z* = argmin ½zᵀPz + qᵀz  s.t.  G z ≤ h           (:class:`rfggd_cli.qp.single.SingleQP`)

the same numbers as :func:`rfggd_cli.policy.evaluate_policy` for a batch of one (its rows to the
last bit for rational expressions, its QP answers bit for bit on the same rows), without the
batch's overhead: x (n_x,) and θ (n_θ,) float64, every output a buffer of this object that the
next call overwrites (one FastStep per thread: :meth:`FastStep.copy`). :func:`fast_step`
checks the step against the generic code once, at the scenario's start state, and gives None
where the generated rows do not apply or disagree.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from rfggd_cli.control.cbf_clf_qp import CBFCLFQP
from rfggd_cli.control.fast_rows import FastRows, fast_rows

AGREE_TOL = 1e-12  # relative to the largest entry, at the check point


@dataclass
class FastStep:
    """Generated rows and a single-problem QP of one controller (module docstring)."""

    rows: FastRows
    qp: Any  # rfggd_cli.qp.single.SingleQP

    def copy(self) -> FastStep:
        """The same step with buffers of its own (one per controller, so one per thread)."""
        return FastStep(self.rows.copy(), type(self.qp)(self.qp.P, self.qp.p))

    @staticmethod
    def plain_state(x: Any, signals: Any, n: int, names: tuple[str, ...]) -> np.ndarray | None:
        """The state (n + n_s,) of one call in the plain case: x an (n,) float64 array of
        finite values and, with signals declared (``names``), a dict giving each as a Python
        number (the values the controller's checked path makes of them); None otherwise, and
        the checked path decides."""
        if type(x) is not np.ndarray or x.dtype != np.float64 or x.shape != (n,):
            return None
        if names and (type(signals) is not dict or len(signals) != len(names)):
            return None
        if not names:  # read, never kept or written
            return None if signals or not np.isfinite(x).all() else x
        out = np.empty(n + len(names))
        out[:n] = x
        for i, name in enumerate(names):
            value = signals.get(name)  # type: ignore[union-attr]
            if type(value) is not float and type(value) is not int:
                return None
            out[n + i] = value
        return out if np.isfinite(out[:n]).all() else None

    def __call__(
        self, t: float, x: np.ndarray, theta: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int, np.ndarray]:
        """(G (p, n_z), h (p,), z (n_z,), λ (p,), status code, active (p,) bool)."""
        if not (x.flags.c_contiguous and theta.flags.c_contiguous):  # one numba signature
            x, theta = np.ascontiguousarray(x), np.ascontiguousarray(theta)
        G, h, q, _, _ = self.rows(t, x, theta)
        z, lam, status, active = self.qp.solve(q, G, h)
        return G, h, z, lam, status, active


def fast_step(ctrl: CBFCLFQP, t0: float, x0: np.ndarray, theta0: np.ndarray) -> FastStep | None:
    """The fast step of an expression system's controller, checked against
    :meth:`CBFCLFQP.generic_step_data` at (t₀, x₀; θ₀) (None where it does not apply or
    disagrees; None for a conic controller, an SOCP: the batch path solves it)."""
    rows = None if ctrl.conic else fast_rows(ctrl)
    if rows is None:
        return None
    from rfggd_cli.qp.single import SingleQP  # numba (loaded by the rows already)

    x0 = np.ascontiguousarray(x0, dtype=np.float64)
    theta0 = np.ascontiguousarray(theta0, dtype=np.float64)
    with np.errstate(all="ignore"):
        mine = [a.copy() for a in rows(float(t0), x0, theta0)]
        G, h, f, g = ctrl.generic_step_data(float(t0), x0[None], theta0[None])
        generic = [G[0], h[0], np.asarray(ctrl.q(float(t0), x0[None]))[0], f[0], g[0]]
    for a, b in zip(mine, generic, strict=True):
        if a.shape != b.shape:
            return None
        scale = max(1.0, float(np.max(np.abs(b), initial=0.0)))
        both_nan = np.isnan(a) & np.isnan(b)
        if not (both_nan | (np.abs(a - b) <= AGREE_TOL * scale)).all():
            return None
    return FastStep(rows, SingleQP(ctrl.P(), ctrl.n_rows))


__all__ = ["FastStep", "fast_step"]
