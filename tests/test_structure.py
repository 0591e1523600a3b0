"""The package's structure: modules a reader can hold, functions of one concept each.

No module of ``rfggd_cli`` over MODULE_LINES lines and no function over FUNCTION_LINES lines
(docstring included). The layering itself (imports only downwards, no cycles) is checked by
``lint-imports`` (``make lint``, CI) against the contracts in ``pyproject.toml``; here the
graph of ``tools/import_graph.py`` is checked too, so that ``make test`` fails on a cycle even
without the linter.
"""

from __future__ import annotations

import ast
import subprocess
import sys

import pytest

from tests.paths import ROOT

MODULE_LINES = 450
FUNCTION_LINES = 80
MODULES = sorted((ROOT / "rfggd_cli").rglob("*.py"))


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_module_and_function_is_of_a_size_one_reader_holds(path):
    text = path.read_text(encoding="utf-8")
    assert len(text.splitlines()) <= MODULE_LINES
    long = [
        f"{node.name} ({node.end_lineno - node.lineno + 1} lines)"
        for node in ast.walk(ast.parse(text))
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
        and node.end_lineno - node.lineno + 1 > FUNCTION_LINES
    ]
    assert long == []


def test_the_import_graph_has_no_cycle_and_climbs_only_through_declared_seams():
    res = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "import_graph.py")],
        capture_output=True, text=True, cwd=ROOT, timeout=120,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert "import cycles (module to module): 0" in lines
    assert "import cycles (counting the package __init__ each import runs): 0" in lines
    climbs = [line for line in lines if line.startswith("upward imports:")]
    assert len(climbs) == 1 and climbs[0].endswith(", 0 undeclared)"), climbs
