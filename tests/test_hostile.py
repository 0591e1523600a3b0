"""Hostile input through the real CLI: exit 2, one line naming the key or path, no data lost."""

from __future__ import annotations

import json
import shutil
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


# every name --overwrite once removed by pattern, as a user's file: the first two are no names
# rfggd writes (kept, and the run replaced), the others are (refused, the directory unchanged)
LEGACY_NAMES = (
    "trajectory_field_test.csv", "trajectory_mine.csv", "iterations.csv", "compare.csv",
    "trajectory.png", "heatmap.png", "iterates.png", "tti_vs_iteration.png",
    "leader_follower.png", "compare_panels.png", "follow.gif", "compare_follow.gif",
    "report.html", "trajectory.pdf", "heatmap.svg",
)  # fmt: skip
NO_ADAPTATION = ["--set", "adaptation.method=none", "--quiet"]
SMALL_SWEEP = ["--set", "sweep.axes.a.num=3", "--set", "sweep.axes.b.num=2", "--quiet"]


@pytest.fixture(scope="module")
def car_dirs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, list[str]]]:
    """A car run and a car sweep (whose figures are trajectory.png, heatmap.png), with the
    command line that replaces each."""
    base = tmp_path_factory.mktemp("car")
    dirs = {}
    for command, options in (("run", NO_ADAPTATION), ("sweep", SMALL_SWEEP)):
        args = [command, str(CAR), *options, "--out", str(base / command)]
        res = runner.invoke(app, args)
        assert res.exit_code == 0, res.output
        dirs[command] = (base / command, args)
    return dirs


def files_of(directory: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in directory.iterdir() if p.is_file()}


@pytest.mark.parametrize("name", LEGACY_NAMES)
def test_overwrite_never_removes_or_replaces_a_users_file_of_a_legacy_name(
    car_dirs: dict[str, tuple[Path, list[str]]], tmp_path: Path, name: str
) -> None:
    """(A run of rfggd before the manifest, recognised as such, is replaced as before:
    tests/test_artifacts.py::test_overwrite_removes_only_artifacts.)"""
    base, args = car_dirs["sweep" if name == "trajectory.png" else "run"]
    out = tmp_path / "run"
    shutil.copytree(base, out)
    (out / name).write_bytes(b"the user's own")
    before = files_of(out)
    res = runner.invoke(app, [*args[:-1], str(out), "--overwrite"])
    assert (out / name).read_bytes() == b"the user's own"
    if name.startswith("trajectory_"):  # not a name rfggd writes: the run is replaced beside it
        assert res.exit_code == 0, res.output
        assert json.loads((out / "metrics.json").read_bytes())["time_to_infeasibility"] == 91
        assert name not in (out / ".rfggd-artifacts").read_text().splitlines()
        return
    assert res.exit_code == 2, res.output
    assert res.stderr == (
        f"error: {out / name}: not written by rfggd, which writes its {name} here; move it "
        "away or choose another --out\n"
    )
    assert files_of(out) == before  # refused before anything was removed


ACC = Path(__file__).resolve().parents[1] / "configs" / "acc.yaml"


@pytest.mark.parametrize(
    ("override", "words"),
    [
        ("system.f.0=__import__('os').system('touch /tmp/rfggd-pwned')",
         ["system.f.0:", "__import__"]),
        ("system.f.1=v0.real - v", ["system.f.1:", "`v0.real`", "attribute access"]),
        ("system.barriers.0.h=(lambda: z)()", ["system.barriers.0.h:", "lambda"]),
        ("system.clfs.0.V=open('/etc/passwd')", ["system.clfs.0.V:", "function `open`"]),
        ("system.f.0=-(f0 + f1*vv)/M", ["system.f.0:", "unknown name `vv`", "`v`"]),
        ("system.cost=\"'abc'\"", ["system.cost:", "`'abc'`", "only numbers"]),
        ("system.barriers.0.h={a: 1}",
         ["system.barriers.0.h:", "expected a number or an expression"]),
        ("system.reward=exec('1')", ["system.reward:", "function `exec`"]),
        ("system.g=[[1/M]]", ["system.g:", "expected 2 rows"]),
        ("system.g.0=[1, 2]", ["system.g.0:", "expected 1 entries"]),
        ("system.x0=[20]", ["system.x0:", "expected 2 values"]),
        ("system.barriers.0.h=tau*100", ["system.barriers.0.h:", "does not depend on the state"]),
        ("system.f.0=1/(v - 20)", ["system.f:", "not finite", "x0 = [20.0, 100.0]"]),
        ("controller.input_bounds.u=['-0.3*M*gg', 1]",
         ["controller.input_bounds.u.0:", "`gg`", "`g`"]),
        ("controller.input_bounds.w=[-1, 1]", ["controller.input_bounds.w:", "not an input"]),
        ("system.states=[v, t]", ["system.states:", "'t' is not a usable name"]),
        ("system.constants.v=1.0", ["system.constants:", "'v' is declared twice"]),
        ("controller.params.alpha2=1", ["controller.params.alpha2:", "not a parameter"]),
    ],
)  # fmt: skip
def test_hostile_expression_systems_exit_2_naming_the_key_and_token(tmp_path, override, words):
    marker = Path("/tmp/rfggd-pwned")
    marker.unlink(missing_ok=True)
    res = bad(["validate", ACC, "--set", override], *words)
    lines = [line for line in res.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), res.output
    assert not marker.exists()  # nothing from the config was executed


def test_a_missing_rate_value_of_a_system_names_the_parameter(tmp_path):
    cfg = tmp_path / "s.yaml"
    cfg.write_text(ACC.read_text().replace("params: {alpha: 1.0, k: 5.0}", "params: {alpha: 1.0}"))
    bad(["validate", cfg], "controller.params.k: required by scenario system")


def test_an_out_name_longer_than_the_file_system_allows_is_refused_before_any_work(tmp_path):
    """Item 15: a 300-character ``--out`` name was an OSError (exit 1)."""
    out = tmp_path / ("r" * 300)
    res = bad(["run", CAR, "--out", out])
    assert res.stderr == (
        "error: --out: a path component of 300 characters, the file system allows 255\n"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == []
    multibyte = tmp_path / ("é" * 200)  # 200 characters, 400 bytes in UTF-8
    res = bad(["sweep", CAR, "--out", multibyte])
    assert res.stderr == (
        "error: --out: a path component of 200 characters (400 bytes), the file system allows 255\n"
    )


def test_a_directory_named_like_an_artifact_is_refused_before_any_work(tmp_path):
    """Item 15: a directory named ``metrics.json`` in the output under ``--overwrite`` was an
    IsADirectoryError after the whole run; it is the user's, refused before anything runs, and
    kept with what it holds."""
    out = tmp_path / "r"
    (out / "metrics.json").mkdir(parents=True)
    (out / "metrics.json" / "notes.txt").write_text("mine")
    res = bad(["run", CAR, "--out", out, "--overwrite"])
    assert res.stderr == (
        f"error: {out / 'metrics.json'}: not written by rfggd, which writes its metrics.json "
        "here; move it away or choose another --out\n"
    )
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json"]
    assert (out / "metrics.json" / "notes.txt").read_text() == "mine"
