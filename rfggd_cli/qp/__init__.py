"""Differentiable batched QP/LP layer (see :mod:`rfggd_cli.qp.solve`)."""

from rfggd_cli.qp.diagnose import InfeasibilityDiagnosis as InfeasibilityDiagnosis
from rfggd_cli.qp.diagnose import diagnose_infeasibility as diagnose_infeasibility
from rfggd_cli.qp.diagnose import limiting_constraints as limiting_constraints
from rfggd_cli.qp.solve import QPSolution as QPSolution
from rfggd_cli.qp.solve import solve_qp as solve_qp

__all__ = [
    "InfeasibilityDiagnosis",
    "QPSolution",
    "diagnose_infeasibility",
    "limiting_constraints",
    "solve_qp",
]
