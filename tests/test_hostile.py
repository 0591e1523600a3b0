"""Hostile input through the real CLI: exit 2, one line naming the key or path, no data lost."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from rfggd_cli.cli import app

CAR = Path(__file__).resolve().parents[1] / "configs" / "car.yaml"
runner = CliRunner()


def bad(args, *words):
    res = runner.invoke(app, [str(a) for a in args])
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output
    for w in words:
        assert w in res.output, (w, res.output)
    return res


def test_a_billion_cell_grid_is_refused_with_size_and_limit(tmp_path):
    res = bad(
        [
            "sweep",
            CAR,
            "--set",
            "sweep.axes.a.num=100000",
            "--set",
            "sweep.axes.b.num=10000",
            "--out",
            tmp_path / "s",
        ],
        "1,000,000,000",
        "sweep.max_cells",
    )
    assert not (tmp_path / "s").exists()
    assert len([line for line in res.output.splitlines() if line.strip()]) == 1


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("scenario: car\ndt: [0.01\n", ["not valid YAML"]),
        ("scenario: car\nsteps: 10\n", ["dt"]),
        ("scenario: car\ndt: .nan\nsteps: 10\n", ["dt"]),
        ("scenario: car\ndt: -0.01\nsteps: 10\n", ["dt"]),
        ("scenario: car\ndt: 0\nsteps: 10\n", ["dt"]),
        ("scenario: car\ndt: 0.01\nsteps: ten\n", ["steps"]),
        ("scenario: car\ndt: 0.01\nsteps: 10\ncontroler: {}\n", ["controler", "controller"]),
        ("scenario: car\ndt: 0.01\nsteps: 10\ncar: {x0: .inf}\n", ["car.x0"]),
        ("- just\n- a list\n", ["mapping"]),
    ],
)
def test_bad_configs_exit_2_naming_the_key(tmp_path, text, words):
    cfg = tmp_path / "c.yaml"
    cfg.write_text(text)
    bad(["run", cfg, "--out", tmp_path / "r"], *words)
    assert not (tmp_path / "r").exists()


def test_missing_config_and_unwritable_output(tmp_path):
    bad(["run", tmp_path / "nope.yaml"], "nope.yaml")
    (tmp_path / "f").write_text("x")
    bad(["run", CAR, "--out", tmp_path / "f" / "sub"], "cannot write here")
    assert (tmp_path / "f").read_text() == "x"


def test_overwrite_keeps_unknown_files(tmp_path):
    out = tmp_path / "r"
    assert (
        runner.invoke(
            app, ["run", str(CAR), "--set", "adaptation.method=none", "--out", str(out), "--quiet"]
        ).exit_code
        == 0
    )
    (out / "notes.txt").write_text("mine")
    res = runner.invoke(
        app,
        [
            "run",
            str(CAR),
            "--set",
            "adaptation.method=none",
            "--out",
            str(out),
            "--overwrite",
            "--quiet",
        ],
    )
    assert res.exit_code == 0
    assert (out / "notes.txt").read_text() == "mine"
