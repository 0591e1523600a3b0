"""QP status codes: one named enumeration used by the solver, rollouts, sweeps and tables.

The integer values are what the compiled kernels return and what rollouts store per step
(``Rollout.status``, int8); ``label`` is the text written to CSV files and shown to users.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class QPStatus(IntEnum):
    """Outcome of one QP solve (``NOT_RUN``: a rollout cell that stopped at an earlier step)."""

    NOT_RUN = -1
    OPTIMAL = 0
    INFEASIBLE = 1
    UNBOUNDED = 2
    FAILED = 3  # numerical failure: non-finite data, or no backend settled the problem

    @property
    def label(self) -> str:
        """``optimal``, ``infeasible``, ``unbounded``, ``failed`` or ``not_run``."""
        return self.name.lower()

    @classmethod
    def label_of(cls, code: int) -> str:
        """The label of an integer code (unknown codes are ``failed``)."""
        try:
            return cls(int(code)).label
        except ValueError:
            return cls.FAILED.label


_LABELS = np.array([QPStatus(c).label for c in range(4)])


def labels(codes: np.ndarray) -> np.ndarray:
    """Labels of an array of solver codes 0..3, vectorised (str array of the same shape)."""
    return _LABELS[np.asarray(codes, dtype=np.int64)]


class QPDetail(IntEnum):
    """Why a problem got its status, and which backend answered (``sol.detail``, per problem).

    The kernel codes (``SOLVED`` … ``KKT_RESIDUAL``) come out of the compiled fast path; the last
    three name the reason a problem went to Clarabel (its own verdict is appended to the text).
    """

    SOLVED = 0  # fast kernel, KKT residuals checked
    CERTIFIED = 1  # infeasible / unbounded with a certificate checked in float64
    NONFINITE = 2  # NaN anywhere, or ±inf in P, q, G, A, b: not solved
    NEG_INF_BOUND = 3  # a row G_i z ≤ −∞ can never hold
    NOT_CONVERGED = 4  # fast kernel: iteration limit or singular working set -> Clarabel
    UNCERTIFIED = 5  # fast kernel's infeasibility not proven by its certificate -> Clarabel
    KKT_RESIDUAL = 6  # fast kernel's solution failed the KKT check -> Clarabel
    SIZE = 7  # n·(p + m) above the dispatch threshold -> Clarabel
    REQUESTED = 8  # backend="clarabel"

    @property
    def message(self) -> str:
        return _DETAIL_MESSAGES[self]


_DETAIL_MESSAGES = {
    QPDetail.SOLVED: "fast: KKT residuals verified",
    QPDetail.CERTIFIED: "fast: certificate verified",
    QPDetail.NONFINITE: "not solved: NaN in the data, or ±inf outside h",
    QPDetail.NEG_INF_BOUND: "a row G_i z ≤ −inf can never hold",
    QPDetail.NOT_CONVERGED: "fallback to clarabel: fast kernel did not converge",
    QPDetail.UNCERTIFIED: "fallback to clarabel: infeasibility not certified by the fast kernel",
    QPDetail.KKT_RESIDUAL: "fallback to clarabel: fast kernel's KKT residual above tolerance",
    QPDetail.SIZE: "clarabel: problem size above the dense-kernel threshold",
    QPDetail.REQUESTED: "clarabel: requested",
}

BACKEND_NAMES = np.array(["fast", "clarabel", "none"])

# an answer is ``optimal`` only with a KKT residual at most this (:mod:`rfggd_cli.qp._certify`
# defines the residual; kept here so that the closed-form path needs no numba)
KKT_TOL = 1e-9
