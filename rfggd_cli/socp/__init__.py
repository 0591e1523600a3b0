"""Second-order-cone programs: the controller beyond QPs (norm bounds on inputs, robust rows).

* :mod:`~rfggd_cli.socp.cones`: K = R₊ × Q × …, arrow matrices, the Jordan product;
* :mod:`~rfggd_cli.socp.problem`: rows ``G z ≤ h``, ``‖F z + g‖ ≤ cᵀz + d`` and Clarabel's
  standard form, and the adjoint map of gradients back to the rows;
* :mod:`~rfggd_cli.socp.kkt`: the conic KKT residual and Jacobian;
* :mod:`~rfggd_cli.socp.solve`: one problem by Clarabel, Newton-polished, its answer or
  infeasibility certificate checked;
* :mod:`~rfggd_cli.socp.derivative`: implicit differentiation, forward (``socp_jvp``) and reverse
  (``socp_vjp``);
* :mod:`~rfggd_cli.socp.diagnose`: the minimum-slack program of infeasible rows and cones
  (RFGGD's Case 2: the limiting set and its weights).

NumPy only: no torch.
"""

from rfggd_cli.socp.cones import ConeDims
from rfggd_cli.socp.derivative import Cotangent, Tangent, socp_jvp, socp_vjp
from rfggd_cli.socp.diagnose import ConeDiagnosis, diagnose_socp
from rfggd_cli.socp.problem import SOCP, NormCone, RowGradients, row_gradients, socp_from_rows
from rfggd_cli.socp.solve import SOCPSolution, solve_socp

__all__ = [
    "SOCP",
    "ConeDiagnosis",
    "ConeDims",
    "Cotangent",
    "NormCone",
    "RowGradients",
    "SOCPSolution",
    "Tangent",
    "diagnose_socp",
    "row_gradients",
    "socp_from_rows",
    "socp_jvp",
    "socp_vjp",
    "solve_socp",
]
