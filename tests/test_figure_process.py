"""Figures drawn by a forked figure process (:mod:`rfggd_cli.figure_process`) are the figures of
in-process drawing, byte for byte, and so are its failures; a child that dies or fails costs
nothing but time. The child is forked in fresh interpreters (a fork needs a process with one
thread), from a car run directory made here in-process."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rfggd_cli.cli import app
from rfggd_cli.errors import ConfigError
from rfggd_cli.figure_process import can_fork, drawing_in_child
from rfggd_cli.plots.families import FIGURES, redraw, redraw_ready
from tests.paths import CONFIGS, checkout_env, run_python

FIGURE_NAMES = ("trajectory.png", "iterates.png", "tti_vs_iteration.png")


@pytest.fixture(scope="module")
def car_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("car") / "run"
    res = CliRunner().invoke(app, ["run", str(CONFIGS / "car.yaml"), "--out", str(out), "-q"])
    assert res.exit_code == 0, res.output
    return out


def artifacts_only(run_dir: Path, into: Path) -> Path:
    """A copy of the run directory without its figures (and metrics.json)."""
    shutil.copytree(run_dir, into, ignore=shutil.ignore_patterns("*.png", "metrics.json"))
    return into


def metrics_of(run_dir: Path) -> dict:
    return json.loads((run_dir / "metrics.json").read_text())


def in_child(script: str, run_dir: Path, metrics: dict) -> dict:
    """Run ``script`` in a fresh interpreter with ``run_dir``, ``metrics`` and the figure
    process API in scope; it sets ``out`` (a dict), printed as JSON."""
    code = (
        textwrap.dedent(
            """
        import json, os, signal, sys
        from pathlib import Path
        from rfggd_cli.errors import ConfigError
        from rfggd_cli.figure_process import IN_PROCESS, drawing_in_child
        from rfggd_cli.figure_records import record_figures
        record_figures()
        def draw_figures_early(process, run_dir, metrics, pending):
            (process or IN_PROCESS).early(run_dir, metrics, pending)
        def draw_figures(process, run_dir, metrics):
            return (process or IN_PROCESS).final(run_dir, metrics)
        run_dir, metrics = Path(sys.argv[1]), json.loads(sys.argv[2])
        out = {}
        def reaped(pid):  # the child is gone and waited for: no process of that pid is left
            try:
                os.waitpid(pid, os.WNOHANG)
                return False
            except ChildProcessError:
                return True
        """
        )
        + textwrap.dedent(script)
        + "\nprint(json.dumps(out))\n"
    )
    res = run_python(code, str(run_dir), json.dumps(metrics))
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout.strip().splitlines()[-1])


DRAW_IN_WAVES = """
with drawing_in_child() as process:
    out["forked"] = process is not None
    pid = process.pid if process is not None else 0
    out["matplotlib_before"] = "matplotlib" in sys.modules
    draw_figures_early(process, run_dir, metrics, pending=["heatmap.csv"])
    paths = draw_figures(process, run_dir, metrics)
out["paths"] = [str(p) for p in paths]
out["matplotlib_after"] = "matplotlib" in sys.modules
from rfggd_cli.plots import drawn
out["drawn_titles"] = [drawn(p)["axes"][0]["title"] for p in paths]
out["reaped"] = reaped(pid)
"""


def test_the_child_draws_the_in_process_figures_byte_for_byte(car_run, tmp_path):
    child_dir = artifacts_only(car_run, tmp_path / "child")
    here_dir = artifacts_only(car_run, tmp_path / "here")
    metrics = metrics_of(car_run)
    out = in_child(DRAW_IN_WAVES, child_dir, metrics)
    assert out["forked"] and out["reaped"]
    assert not out["matplotlib_before"] and not out["matplotlib_after"]  # drawn by the child
    here = redraw(here_dir, metrics)
    assert [Path(p).name for p in out["paths"]] == [p.name for p in here]  # table order
    assert sorted(Path(p).name for p in out["paths"]) == sorted(FIGURE_NAMES)
    for name in FIGURE_NAMES:
        assert (child_dir / name).read_bytes() == (here_dir / name).read_bytes(), name
    from rfggd_cli.plots import drawn

    assert out["drawn_titles"] == [drawn(p)["axes"][0]["title"] for p in here]


def test_a_child_killed_before_it_is_asked_leaves_the_figures_to_this_process(car_run, tmp_path):
    run_dir = artifacts_only(car_run, tmp_path / "run")
    out = in_child(
        """
        with drawing_in_child() as process:
            os.kill(process.pid, signal.SIGKILL)
            paths = draw_figures(process, run_dir, metrics)
        out["paths"] = [str(p) for p in paths]
        out["matplotlib"] = "matplotlib" in sys.modules
        """,
        run_dir,
        metrics_of(car_run),
    )
    assert out["matplotlib"]  # drawn in-process
    assert sorted(Path(p).name for p in out["paths"]) == sorted(FIGURE_NAMES)
    assert all(Path(p).is_file() for p in out["paths"])


def test_a_failing_child_gives_the_in_process_error(car_run, tmp_path):
    run_dir = artifacts_only(car_run, tmp_path / "run")
    (run_dir / "iterations.csv").write_text("iteration,a\n0,1\n")  # no time_to_infeasibility
    metrics = metrics_of(car_run)
    with pytest.raises(ConfigError) as here:
        redraw(run_dir, metrics)
    out = in_child(
        """
        try:
            with drawing_in_child() as process:
                out["forked"] = process is not None
                draw_figures_early(process, run_dir, metrics, pending=["heatmap.csv"])
                draw_figures(process, run_dir, metrics)
        except ConfigError as exc:
            out["error"] = str(exc)
        """,
        run_dir,
        metrics,
    )
    assert out["forked"]
    assert out["error"] == str(here.value)


def test_the_final_wave_of_another_directory_draws_all_of_its_figures(car_run, tmp_path):
    first = artifacts_only(car_run, tmp_path / "first")
    second = artifacts_only(car_run, tmp_path / "second")
    out = in_child(
        f"""
        with drawing_in_child() as process:
            out["forked"] = process is not None
            draw_figures_early(process, run_dir, metrics, pending=["heatmap.csv"])
            paths = draw_figures(process, Path({str(second)!r}), metrics)
        out["paths"] = [str(p) for p in paths]
        out["matplotlib"] = "matplotlib" in sys.modules
        """,
        first,
        metrics_of(car_run),
    )
    assert out["forked"] and not out["matplotlib"]
    assert sorted(Path(p).name for p in out["paths"]) == sorted(FIGURE_NAMES)
    assert all(Path(p).parent == second for p in out["paths"])


def test_a_command_that_ends_without_figures_kills_and_reaps_the_child(tmp_path):
    out = in_child(
        """
        with drawing_in_child() as process:
            pid = process.pid
        out["reaped"] = reaped(pid)
        """,
        tmp_path,
        {},
    )
    assert out["reaped"]


def process_state(pid: int) -> str:
    """The state letter of process ``pid`` in /proc ('' once it is gone)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return ""


def test_a_process_forked_from_the_command_lets_go_of_the_child(tmp_path):
    """A process forked from the command later (a local Dask worker) closes its copies of the
    command's pipe ends: the worker cannot talk to the child, and a killed command leaves a
    child that exits at once, though the worker lives on."""
    code = textwrap.dedent(
        """
        import json, os, signal, sys, time
        from rfggd_cli import figure_process
        with figure_process.drawing_in_child() as process:
            fds = (process._request, process._answer)
            report_r, report_w = os.pipe()
            worker = os.fork()
            if worker == 0:  # the worker: report, then outlive the command
                open_fds = []
                for fd in fds:
                    try:
                        os.fstat(fd)
                        open_fds.append(fd)
                    except OSError:
                        pass
                state = {"open": open_fds, "active": len(figure_process._LIVE) > 0}
                os.write(report_w, json.dumps(state).encode())
                time.sleep(60)
                os._exit(0)
            state = json.loads(os.read(report_r, 1000))
            print(json.dumps({"child": process.pid, "worker": worker, **state}), flush=True)
            os.kill(os.getpid(), signal.SIGKILL)  # the command dies
        """
    )
    output = tmp_path / "output"
    with output.open("w") as stdout:  # a file: pipes would stay open while any of them lives
        res = subprocess.run([sys.executable, "-c", code], stdout=stdout, stderr=subprocess.STDOUT,
                             env=checkout_env(), timeout=300)  # fmt: skip
    assert res.returncode == -signal.SIGKILL, output.read_text()
    out = json.loads(output.read_text())
    try:
        assert out["open"] == [] and not out["active"]
        deadline = time.monotonic() + 10
        while process_state(out["child"]) not in ("", "Z") and time.monotonic() < deadline:
            time.sleep(0.05)
        assert process_state(out["child"]) in ("", "Z")  # it saw its request pipe end
        assert process_state(out["worker"]) not in ("", "Z")  # while the worker lives
    finally:
        os.kill(out["worker"], signal.SIGKILL)


def test_an_interrupted_wait_for_the_figures_does_not_wait_for_the_drawing(car_run, tmp_path):
    run_dir = artifacts_only(car_run, tmp_path / "run")
    out = in_child(
        """
        import time
        def interrupt(signum, frame):
            raise KeyboardInterrupt
        signal.signal(signal.SIGALRM, interrupt)
        try:
            with drawing_in_child() as process:
                pid = process.pid
                time.sleep(1.0)  # the child has imported matplotlib: drawing takes ~0.5 s
                signal.setitimer(signal.ITIMER_REAL, 0.05)  # Ctrl-C while waiting for it
                draw_figures(process, run_dir, metrics)
        except KeyboardInterrupt:
            out["interrupted"] = True
        out["reaped"] = reaped(pid)
        """,
        run_dir,
        metrics_of(car_run),
    )
    assert out["interrupted"] and out["reaped"]
    drawn_files = [name for name in FIGURE_NAMES if (run_dir / name).is_file()]
    assert len(drawn_files) < len(FIGURE_NAMES)  # killed mid-drawing, not waited for


def test_no_child_is_forked_beside_another_thread_or_when_asked_not_to():
    stop = threading.Event()
    worker = threading.Thread(target=stop.wait)
    worker.start()
    try:
        assert not can_fork()
        with drawing_in_child() as process:
            assert process is None
    finally:
        stop.set()
        worker.join()
    with drawing_in_child(enabled=False) as process:
        assert process is None


def test_waves_draw_each_family_once_and_together_what_redraw_draws(car_run, tmp_path):
    run_dir = artifacts_only(car_run, tmp_path / "run")
    metrics = metrics_of(car_run)
    done: set[int] = set()
    first = redraw_ready(run_dir, metrics, done, pending=("heatmap.csv",))
    names = [p.name for _, paths in first for p in paths]
    assert "iterates.png" not in names and "tti_vs_iteration.png" in names
    assert all("heatmap.csv" not in FIGURES[k].inputs() for k, _ in first)
    second = redraw_ready(run_dir, metrics, done)
    assert [p.name for _, paths in second for p in paths] == ["iterates.png"]
    assert redraw_ready(run_dir, metrics, done) == []
    both = sorted(first + second)
    assert [p for _, paths in both for p in paths] == redraw(run_dir, metrics)


def test_the_rfggd_process_draws_through_the_child_and_its_parent_never_imports_matplotlib(
    tmp_path,
):
    out = tmp_path / "run"
    probe = textwrap.dedent(
        """
        import atexit, json, sys
        from rfggd_cli.cli import main
        atexit.register(lambda: print(json.dumps("matplotlib" in sys.modules)))
        sys.argv = ["rfggd", *sys.argv[1:]]
        main()
        """
    )
    res = run_python(probe, "run", str(CONFIGS / "car.yaml"), "--out", str(out), "-q")
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "false"
    assert all((out / name).is_file() for name in (*FIGURE_NAMES, "metrics.json"))
    again = artifacts_only(out, tmp_path / "again")
    redraw(again, metrics_of(out))
    for name in FIGURE_NAMES:
        assert (out / name).read_bytes() == (again / name).read_bytes(), name
