"""Status and detail codes as plain ints, for the compiled kernels (numba freezes module-level
ints as constants): the values of :class:`~rfggd_cli.qp.status.QPStatus` and
:class:`~rfggd_cli.qp.status.QPDetail`."""

from __future__ import annotations

from rfggd_cli.qp.status import QPDetail, QPStatus

OPTIMAL = int(QPStatus.OPTIMAL)
INFEASIBLE = int(QPStatus.INFEASIBLE)
UNBOUNDED = int(QPStatus.UNBOUNDED)
NOT_CONVERGED = int(QPStatus.FAILED)
D_SOLVED = int(QPDetail.SOLVED)
D_CERTIFIED = int(QPDetail.CERTIFIED)
D_NONFINITE = int(QPDetail.NONFINITE)
D_NEG_INF = int(QPDetail.NEG_INF_BOUND)
D_NOT_CONVERGED = int(QPDetail.NOT_CONVERGED)
D_UNCERTIFIED = int(QPDetail.UNCERTIFIED)
D_KKT = int(QPDetail.KKT_RESIDUAL)
EPS = 2.220446049250313e-16  # unit roundoff of float64 (numpy.finfo(float).eps), for tolerances
