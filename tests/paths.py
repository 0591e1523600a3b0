"""Paths of the repository, and the environment of subprocesses that run its code, for tests."""

import os
import signal
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
DOCS = ROOT / "docs"


def checkout_env(*pythonpath: str | Path, **extra: str) -> dict[str, str]:
    """The environment of a subprocess (``rfggd``, ``dask worker``) that must run this
    checkout's code: an installed executable imports whichever checkout was installed (an
    editable install of another worktree, say), so ROOT goes first on PYTHONPATH, then
    ``pythonpath``; ``extra`` sets further variables."""
    path = os.pathsep.join(str(p) for p in (ROOT, *pythonpath))
    return {**os.environ, "PYTHONPATH": path, **extra}


def interruptible() -> None:
    """``preexec_fn`` of a subprocess a test interrupts with SIGINT: the signal at its default
    in the child. A suite started as a shell's background job (or by a runner that does so)
    ignores SIGINT, children inherit that, and a Ctrl-C would then never reach the command."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def run_python(code: str, *args: str, cwd: str | Path = ROOT) -> subprocess.CompletedProcess:
    """``python -c code args…`` in a fresh interpreter that runs this checkout's code (text
    output captured, five minutes at most)."""
    return subprocess.run(
        [sys.executable, "-c", code, *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=checkout_env(),
        timeout=300,
    )
