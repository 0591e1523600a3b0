"""The NumPy-level QP API and the rollout import without torch (checked in a fresh process)."""

from __future__ import annotations

import subprocess
import sys
import textwrap


def _run(code: str) -> str:
    out = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, check=True
    )
    return out.stdout.strip()


def test_numpy_level_modules_do_not_import_torch():
    out = _run(
        """
        import sys
        import rfggd_cli.closed_loop
        import rfggd_cli.adapt.rfggd
        from rfggd_cli.qp import diagnose_arrays, solve_arrays
        import numpy as np
        sol = solve_arrays(np.eye(2), np.ones((3, 2)), np.eye(2), np.ones((3, 2)))
        d = diagnose_arrays(np.array([[1.0], [-1.0]]), np.array([0.0, -1.0]))
        print('torch' in sys.modules, sol.status.tolist(), d.limiting.tolist())
        """
    )
    assert out == "False ['optimal', 'optimal', 'optimal'] [True, True]"


def test_torch_names_still_import_from_the_package():
    out = _run(
        """
        import sys
        from rfggd_cli.qp import QPSolution, diagnose_infeasibility, limiting_constraints, solve_qp
        import torch
        one = torch.ones(1, dtype=torch.float64)
        sol = solve_qp(one[None], one, one[None], one)
        print('torch' in sys.modules, sol.status, type(sol).__name__)
        """
    )
    assert out == "True optimal QPSolution"
