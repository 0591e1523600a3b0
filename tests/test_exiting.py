"""The prompt exit of the ``rfggd`` process (:mod:`rfggd_cli.exiting`): the status Python would
give, every atexit handler run, every byte of output delivered, and a normal exit (waiting)
while another thread still works. Each case runs in a fresh interpreter, since the exit ends it."""

from __future__ import annotations

import subprocess
import textwrap

import pytest

from rfggd_cli.exiting import status_of
from tests.paths import CONFIGS, run_python


def run_code(code: str, tmp_path) -> subprocess.CompletedProcess:
    return run_python(textwrap.dedent(code), cwd=tmp_path)


@pytest.mark.parametrize(("code", "status"), [(None, 0), (0, 0), (3, 3), (True, 1), (130, 130)])
def test_the_status_is_the_one_python_gives(code, status):
    assert status_of(code) == status


def test_a_message_as_status_is_printed_and_gives_1(capsys):
    assert status_of("bad thing") == 1
    assert capsys.readouterr().err == "bad thing\n"


def test_atexit_handlers_run_last_registered_first_and_buffered_output_is_delivered(tmp_path):
    res = run_code(
        """
        import atexit, sys
        from rfggd_cli.exiting import exit_process
        atexit.register(lambda: open("order.txt", "a").write("first\\n"))
        atexit.register(lambda: open("order.txt", "a").write("second\\n"))
        sys.stdout.write("x" * 200000)  # buffered, no newline: only a flush delivers it
        sys.stderr.write("to stderr")
        exit_process(7)
        print("never printed")
        """,
        tmp_path,
    )
    assert res.returncode == 7
    assert res.stdout == "x" * 200000
    assert res.stderr == "to stderr"
    assert (tmp_path / "order.txt").read_text() == "second\nfirst\n"


def test_a_working_thread_makes_it_a_normal_exit_that_waits_for_the_thread(tmp_path):
    res = run_code(
        """
        import threading, time
        from rfggd_cli.exiting import exit_process, other_threads_alive
        def work():
            time.sleep(0.5)
            open("thread.txt", "w").write("done")
        threading.Thread(target=work).start()
        assert other_threads_alive()
        exit_process(4)
        """,
        tmp_path,
    )
    assert res.returncode == 4, res.stderr
    assert (tmp_path / "thread.txt").read_text() == "done"


def test_daemon_threads_do_not_hold_the_exit(tmp_path):
    res = run_code(
        """
        import threading, time
        from rfggd_cli.exiting import exit_process, other_threads_alive
        threading.Thread(target=time.sleep, args=(60,), daemon=True).start()
        assert not other_threads_alive()
        exit_process(0)
        """,
        tmp_path,
    )
    assert res.returncode == 0, res.stderr


def rfggd(*args: str) -> subprocess.CompletedProcess:
    """The console entry point (``main``) in a fresh process, as the ``rfggd`` script runs it."""
    code = "import sys; from rfggd_cli.cli import main; sys.argv[0] = 'rfggd'; main()"
    return run_python(code, *args)


def test_the_console_entry_point_keeps_its_output_and_exit_codes():
    from typer.testing import CliRunner

    from rfggd_cli.cli import app

    res = rfggd("validate", str(CONFIGS / "car.yaml"))
    in_process = CliRunner().invoke(app, ["validate", str(CONFIGS / "car.yaml")])
    assert res.returncode == 0 == in_process.exit_code, res.stderr
    assert res.stdout == in_process.stdout
    bad = rfggd("run", "no_such_config.yaml")
    assert bad.returncode == 2
    assert bad.stderr == "error: no_such_config.yaml: file not found\n"
    assert rfggd("--version").stdout.strip()
