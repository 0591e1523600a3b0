"""The one line before the QP kernels compile (:mod:`rfggd_cli.qp.compiling`): said when a
kernel has no cached code, once a process, never when the cache holds it."""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from rfggd_cli.qp import compiling
from tests.paths import ROOT, run_python


def kernel(index: dict | Exception, signatures: tuple = ()) -> SimpleNamespace:
    """A stand-in numba dispatcher whose cache index is ``index`` (or raises it)."""

    def load() -> dict:
        if isinstance(index, Exception):
            raise index
        return index

    cache_file = SimpleNamespace(_load_index=load)
    return SimpleNamespace(
        signatures=list(signatures), _cache=SimpleNamespace(_cache_file=cache_file)
    )


def test_the_note_is_said_once_and_only_for_a_kernel_without_cached_code(monkeypatch, capsys):
    monkeypatch.setattr(compiling, "_said", set())
    compiling.note_compiling(kernel({"sig": "entry"}))  # cached
    compiling.note_compiling(kernel({}, signatures=("float64",)))  # compiled in this process
    compiling.note_compiling(kernel(AttributeError("another numba")))  # cannot tell: silent
    assert capsys.readouterr().err == ""
    compiling.note_compiling(kernel({}))
    compiling.note_compiling(kernel({}))
    assert capsys.readouterr().err == compiling.NOTE + "\n"
    assert compiling.NOTE.startswith("note: compiling the QP kernels once (about ")


def test_the_socp_kernel_has_its_own_note_said_once_beside_the_qp_one(monkeypatch, capsys):
    from rfggd_cli.socp.batch import SOCP_NOTE

    monkeypatch.setattr(compiling, "_said", set())
    compiling.note_compiling(kernel({}))
    compiling.note_compiling(kernel({}), SOCP_NOTE)
    compiling.note_compiling(kernel({}), SOCP_NOTE)
    compiling.note_compiling(kernel({}))
    assert capsys.readouterr().err == compiling.NOTE + "\n" + SOCP_NOTE + "\n"
    assert SOCP_NOTE.startswith("note: compiling the SOCP kernel once (about ")


def test_a_kernel_found_cached_is_not_looked_at_again(monkeypatch):
    """SingleQP calls the kernel once a control step: reading numba's cache index each time
    cost 6 µs, three times the solve."""
    monkeypatch.setattr(compiling, "_said", set())
    reads = []
    cached = kernel({"sig": "entry"})
    load = cached._cache._cache_file._load_index
    cached._cache._cache_file._load_index = lambda: reads.append(1) or load()
    for _ in range(3):
        compiling.note_compiling(cached)
    assert reads == [1]


def test_the_real_kernels_are_cached_once_compiled():
    from rfggd_cli.qp import _kernels

    _kernels.solve_batch(*(a for a in _tiny()))
    assert compiling.is_cached(_kernels._solve_range)


def _tiny():
    import numpy as np

    return (np.eye(2)[None], np.ones((1, 2)), np.eye(2)[None], np.ones((1, 2)),
            np.zeros((1, 0, 2)), np.zeros((1, 0)))  # fmt: skip


@pytest.mark.slow
def test_a_first_run_with_an_empty_cache_says_it_compiles_and_the_second_does_not(tmp_path):
    """Two fresh interpreters on one empty NUMBA_CACHE_DIR (compiles the kernel: ~30 s)."""
    code = (
        "import numpy as np\nfrom rfggd_cli.qp import solve_arrays\n"
        "solve_arrays(np.eye(3)[None], np.ones((1, 3)), np.eye(3)[None], np.ones((1, 3)),"
        " A=np.zeros((1, 0, 3)), b=np.zeros((1, 0)))"
    )
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    first = run_python(f"import os; os.environ.update({env!r})\n{code}")
    assert first.returncode == 0, first.stderr
    assert first.stderr.splitlines() == [compiling.NOTE]
    second = run_python(f"import os; os.environ.update({env!r})\n{code}")
    assert second.returncode == 0 and second.stderr == "", second.stderr


def _as_a_user() -> None:
    """``preexec_fn``: a child of root loses CAP_DAC_OVERRIDE and CAP_DAC_READ_SEARCH (dropped
    from its bounding set), so that, as any user's process, it cannot write into a directory
    without write permission; a child of another user is one already."""
    if os.geteuid() != 0:
        return
    libc = ctypes.CDLL(None, use_errno=True)
    for capability in (1, 2):  # CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH
        if libc.prctl(24, capability, 0, 0, 0) != 0:  # PR_CAPBSET_DROP
            raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP)")


def _chmod_tree(root: Path, writable: bool) -> None:
    for path in (root, *root.rglob("*")):
        if path.is_dir():
            path.chmod(0o755 if writable else 0o555)
        else:
            path.chmod(0o644 if writable else 0o444)


def test_a_package_directory_that_is_not_writable_caches_in_the_users_cache_directory(tmp_path):
    """An install whose package directory the user cannot write (a system site-packages):
    numba caches the kernels in the user's cache directory ($XDG_CACHE_HOME/numba), the next
    process finds them there (no note), and nothing is written beside the package."""
    site, cache = tmp_path / "site", tmp_path / "cache"
    shutil.copytree(ROOT / "rfggd_cli", site / "rfggd_cli",
                    ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(PYTHONPATH=str(site), XDG_CACHE_HOME=str(cache), HOME=str(tmp_path))
    code = (
        "import numpy as np, rfggd_cli\nfrom rfggd_cli.qp import _certify, compiling\n"
        f"assert rfggd_cli.__file__.startswith({str(site)!r}), rfggd_cli.__file__\n"
        "print(compiling.is_cached(_certify.farkas_radius))\n"
        "_certify.farkas_radius(np.eye(2), np.ones(2), np.zeros((0, 2)), np.zeros(0),"
        " np.ones(2), np.zeros(0))"
    )
    _chmod_tree(site, writable=False)
    try:
        runs = [
            subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           env=env, cwd=tmp_path, preexec_fn=_as_a_user, timeout=300)
            for _ in range(2)
        ]  # fmt: skip
    finally:
        _chmod_tree(site, writable=True)
    assert [r.returncode for r in runs] == [0, 0], runs[0].stderr + runs[1].stderr
    assert [r.stdout for r in runs] == ["False\n", "True\n"]
    assert list(site.rglob("*.nbi")) == []
    assert [p.name.split("-")[0] for p in cache.glob("numba/*/*.nbi")] == ["_certify.farkas_radius"]
