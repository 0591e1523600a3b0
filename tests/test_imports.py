"""Imports only where used: the CLI starts without the heavy packages, and a plain run of the
car loads neither torch, cvxpy, Dask nor sympy (fresh interpreters, so nothing is cached)."""

from __future__ import annotations

import json
import subprocess
import sys

from tests.paths import CONFIGS, ROOT

HEAVY = ("torch", "cvxpy", "cvxpylayers", "distributed", "dask", "sympy", "matplotlib",
         "numba", "scipy", "optuna", "cma", "pydantic", "numpy", "rich")  # fmt: skip


def loaded_after(code: str) -> set[str]:
    probe = (
        f"import sys, json\n{code}\n"
        f"print(json.dumps(sorted({{m.split('.')[0] for m in sys.modules}} & {set(HEAVY)!r})))"
    )
    res = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    return set(json.loads(res.stdout.strip().splitlines()[-1]))


def test_importing_the_cli_imports_none_of_the_heavy_packages():
    assert loaded_after("import rfggd_cli.cli") == set()


def test_help_imports_nothing_heavy_either():
    code = (
        "from rfggd_cli.cli import app\n"
        "try:\n    app(['--help'], standalone_mode=False)\nexcept SystemExit:\n    pass"
    )
    loaded = loaded_after(code)
    assert not loaded & {"torch", "cvxpy", "distributed", "dask", "sympy", "numba", "numpy"}


def test_a_car_run_imports_no_torch_cvxpy_dask_sympy_or_numba(tmp_path):
    code = (
        "from rfggd_cli.cli import app\n"
        "try:\n"
        f"    app(['run', {str(CONFIGS / 'car.yaml')!r}, '--out', {str(tmp_path / 'run')!r},"
        " '-q'], standalone_mode=False)\n"
        "except SystemExit:\n    pass"
    )
    loaded = loaded_after(code)
    assert (tmp_path / "run" / "metrics.json").is_file()
    assert not loaded & {"torch", "cvxpy", "cvxpylayers", "distributed", "dask", "sympy", "numba"}
    assert "numpy" in loaded and "matplotlib" in loaded  # the run really ran and drew


def test_listing_scenarios_and_validating_a_builtin_config_import_no_numba_or_sympy():
    """The scenario modules are imported to list them; the compiled leader-follower rows and
    the expression systems' sympy wait until a scenario is built or a system checked."""
    for args in (["scenarios"], ["validate", str(CONFIGS / "leader_follower.yaml")]):
        code = (
            "from rfggd_cli.cli import app\n"
            f"try:\n    app({args!r}, standalone_mode=False)\nexcept SystemExit:\n    pass"
        )
        loaded = loaded_after(code)
        assert not loaded & {"numba", "sympy", "torch", "scipy"}, args
        assert "pydantic" in loaded  # the scenarios really were read


def test_reading_a_config_imports_no_solver_and_no_figure_library():
    loaded = loaded_after(
        "from rfggd_cli.config import load_config\n"
        f"load_config({str(CONFIGS / 'car.yaml')!r})\n"
        "import rfggd_cli.figure_process, rfggd_cli.figure_records"
    )
    assert not loaded & {"numba", "scipy", "matplotlib", "torch", "cvxpy", "distributed", "sympy"}
    assert "pydantic" in loaded  # the config really was validated
