"""Atomic artifact writes, CSV/JSON formats and run-directory handling."""

from __future__ import annotations

import json
import math
import shutil
from datetime import datetime
from pathlib import Path

import numpy as np
import pytest

from rfggd_cli.artifacts import (
    MANIFEST,
    format_cell,
    format_float,
    read_csv,
    record_artifact,
    write_bytes_atomic,
    write_csv_atomic,
    write_json_atomic,
    write_text_atomic,
)
from rfggd_cli.errors import ConfigError
from rfggd_cli.outdir import is_old_run, prepare_output_dir
from rfggd_cli.rundir import (
    RUN_MARKERS,
    default_output_dir,
    finish_directory,
    is_complete,
    mark_interrupted,
)


def leftovers(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir() if p.name.startswith(".tmp-"))


# -- formatting ------------------------------------------------------------------------------


@pytest.mark.parametrize("x", [0.1, 1 / 3, 1e-300, 123456789.123, -0.0, 5e-324, 2.0**60])
def test_format_float_round_trips(x: float) -> None:
    text = format_float(x)
    assert float(text) == x and math.copysign(1, float(text)) == math.copysign(1, x)
    assert text == repr(x)


def test_format_float_special_values_and_numpy() -> None:
    assert format_float(float("nan")) == "nan"
    assert format_float(float("inf")) == "inf"
    assert format_float(float("-inf")) == "-inf"
    assert format_float(np.float64(0.1)) == "0.1"
    assert format_float(np.float32(0.5)) == "0.5"


def test_format_cell() -> None:
    assert [
        format_cell(v) for v in (True, False, np.bool_(True), 3, np.int64(-4), 2.5, "x", None)
    ] == ["true", "false", "true", "3", "-4", "2.5", "x", ""]
    assert format_cell(1.0) == "1.0"
    with pytest.raises(TypeError):
        format_cell([1])


# -- atomic writes ---------------------------------------------------------------------------


def test_atomic_writes_leave_no_temp_files(tmp_path: Path) -> None:
    write_bytes_atomic(tmp_path / "a.bin", b"\x00\x01")
    write_text_atomic(tmp_path / "b.txt", "héllo\n")
    write_json_atomic(tmp_path / "c.json", {"x": 1})
    write_csv_atomic(tmp_path / "d.csv", ["x"], [[1]])
    write_text_atomic(tmp_path / "b.txt", "replaced\n")
    assert (tmp_path / "a.bin").read_bytes() == b"\x00\x01"
    assert (tmp_path / "b.txt").read_text(encoding="utf-8") == "replaced\n"
    assert leftovers(tmp_path) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.bin", "b.txt", "c.json", "d.csv"]


def test_failed_write_keeps_old_file_and_cleans_up(tmp_path: Path) -> None:
    target = tmp_path / "rows.csv"
    write_csv_atomic(target, ["a", "b"], [[1, 2]])
    with pytest.raises(ValueError, match="row 2 has 1 cells"):
        write_csv_atomic(target, ["a", "b"], [[1, 2], [3]])
    assert target.read_text() == "a,b\n1,2\n"
    with pytest.raises(TypeError):
        write_json_atomic(tmp_path / "m.json", {"x": object()})
    assert not (tmp_path / "m.json").exists()
    assert leftovers(tmp_path) == []


def test_json_is_strict_and_ordered(tmp_path: Path) -> None:
    path = tmp_path / "metrics.json"
    write_json_atomic(
        path,
        {
            "z": float("nan"),
            "a": [1.5, float("inf"), np.float64(2.0)],
            "n": np.int64(3),
            "arr": np.array([1.0, np.nan]),
            "t": (1, 2),
            "ok": True,
            "p": Path("x/y"),
        },
    )
    text = path.read_text()
    assert text.endswith("}\n") and "NaN" not in text and "Infinity" not in text
    assert list(json.loads(text)) == ["z", "a", "n", "arr", "t", "ok", "p"]
    assert json.loads(text) == {
        "z": None,
        "a": [1.5, None, 2.0],
        "n": 3,
        "arr": [1.0, None],
        "t": [1, 2],
        "ok": True,
        "p": "x/y",
    }
    assert text.startswith('{\n  "z": null')


def test_csv_exact_format_and_read_back(tmp_path: Path) -> None:
    path = tmp_path / "heatmap.csv"
    values = [0.1, 1 / 3, 1e-7, float("nan")]
    rows = [[v, i, i % 2 == 0, "a,b" if i == 1 else "x"] for i, v in enumerate(values)]
    write_csv_atomic(path, ["a", "time_to_infeasibility", "feasible", "note"], rows)
    raw = path.read_bytes()
    assert b"\r" not in raw
    assert raw.decode().splitlines()[:3] == [
        "a,time_to_infeasibility,feasible,note",
        "0.1,0,true,x",
        '0.3333333333333333,1,false,"a,b"',
    ]
    table = read_csv(path)
    assert [float(x) for x in table["a"][:3]] == values[:3]
    assert math.isnan(float(table["a"][3]))
    assert table["feasible"] == ["true", "false", "true", "false"]
    assert table["note"][1] == "a,b"


def test_read_csv_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="file not found"):
        read_csv(tmp_path / "missing.csv")
    ragged = tmp_path / "ragged.csv"
    ragged.write_text("a,b\n1\n")
    with pytest.raises(ConfigError, match="line 2 has 1 fields"):
        read_csv(ragged)
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    assert read_csv(empty) == {}


# -- run directories -------------------------------------------------------------------------


def make_run(directory: Path) -> None:
    """A sweep directory as rfggd 0.1 left it, before the manifest existed: its metrics.json
    (which begins like rfggd's), its INTERRUPTED marker, its chunks."""
    directory.mkdir(parents=True, exist_ok=True)
    for name in ("config.yaml", "heatmap.csv", "iterations.csv", "heatmap.png", "follow.gif"):
        (directory / name).write_text("x")
    (directory / "metrics.json").write_text('{"scenario": "car", "wall_seconds": 1.0}\n')
    (directory / "INTERRUPTED").write_text("interrupted\n2024-05-01T12:30:05+00:00\n")
    (directory / "chunks").mkdir()
    (directory / "chunks" / "chunk-00000.csv").write_text("x")
    (directory / "chunks" / "plan.json").write_text('{"config_sha256": "0"}')


def test_prepare_creates_directory_with_parents(tmp_path: Path) -> None:
    out = prepare_output_dir(tmp_path / "a" / "b")
    assert out == tmp_path / "a" / "b" and out.is_dir()
    assert [p.name for p in out.iterdir()] == [MANIFEST]  # the (hidden) manifest only
    assert prepare_output_dir(out) == out  # empty directory: fine


def test_prepare_refuses_existing_run(tmp_path: Path) -> None:
    make_run(tmp_path / "run")
    with pytest.raises(ConfigError) as info:
        prepare_output_dir(tmp_path / "run")
    assert info.value.problems == [
        f"{tmp_path / 'run'}: already holds a run; pass --overwrite to replace it or --resume "
        "to continue it"
    ]


@pytest.mark.parametrize("marker", RUN_MARKERS)
def test_prepare_refuses_any_marker(tmp_path: Path, marker: str) -> None:
    (tmp_path / marker).write_text("x")
    with pytest.raises(ConfigError, match="already holds a run"):
        prepare_output_dir(tmp_path)


def test_prepare_refuses_unknown_files_but_ignores_hidden(tmp_path: Path) -> None:
    (tmp_path / ".keep").write_text("")
    assert prepare_output_dir(tmp_path) == tmp_path
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(ConfigError, match="--overwrite"):
        prepare_output_dir(tmp_path)


def test_overwrite_removes_only_artifacts(tmp_path: Path) -> None:
    run = tmp_path / "run"
    make_run(run)
    (run / "notes.txt").write_text("mine")
    (run / "data").mkdir()
    (run / "data" / "keep.csv").write_text("mine")
    (run / ".tmp-abc-heatmap.csv").write_text("stale")
    (run / "mydata.csv").write_text("mine")  # not a name rfggd writes
    (run / "iterates.png").write_text("figure")
    assert prepare_output_dir(run, overwrite=True) == run
    visible = sorted(p.name for p in run.iterdir() if not p.name.startswith("."))
    assert visible == ["data", "mydata.csv", "notes.txt"]
    assert (run / "data" / "keep.csv").read_text() == "mine"


def test_overwrite_removes_every_file_rfggd_wrote_and_nothing_else(tmp_path: Path) -> None:
    """Whatever a scenario's figures are called, --overwrite removes them: every file written
    into a prepared directory is in its manifest; a user's file of the same kind stays."""
    run = prepare_output_dir(tmp_path / "run")
    write_text_atomic(run / "config.yaml", "scenario: x\n")
    write_bytes_atomic(run / "my_scenario_phase_portrait.png", b"png")
    write_csv_atomic(run / "robot_extras.csv", ["a"], [[1]])
    (run / "mine.png").write_bytes(b"user")
    assert (run / MANIFEST).read_text().splitlines() == [
        "config.yaml", "my_scenario_phase_portrait.png", "robot_extras.csv"
    ]  # fmt: skip
    with pytest.raises(ConfigError, match="already holds a run"):
        prepare_output_dir(run)
    prepare_output_dir(run, overwrite=True)
    assert sorted(p.name for p in run.iterdir()) == [MANIFEST, "mine.png"]
    assert (run / MANIFEST).read_text() == ""


class NoFigures:
    """A FigureDrawer of a directory without figures (what finish_directory draws is not what
    these tests are about)."""

    def early(self, run_dir: Path, metrics: object, pending: object) -> None:
        pass

    def final(self, run_dir: Path, metrics: object) -> list[Path]:
        return []


def test_resume_keeps_the_run_and_its_marker_until_the_work_is_done(tmp_path: Path) -> None:
    """prepare_output_dir(resume=True) changes nothing the run wrote (a resume the job then
    refuses leaves the directory as it was); the marker goes when the resumed work is done."""
    run = tmp_path / "run"
    make_run(run)
    before = {p.relative_to(run): p.read_bytes() for p in run.rglob("*") if p.is_file()}
    assert prepare_output_dir(run, resume=True) == run
    after = {p.relative_to(run): p.read_bytes() for p in run.rglob("*") if p.is_file()}
    assert after.pop(Path(MANIFEST)) != b""  # the old run's names, adopted
    assert after == before
    finish_directory(run, {}, 0.0, NoFigures())
    assert not (run / "INTERRUPTED").exists() and is_complete(run)
    assert (run / "chunks" / "chunk-00000.csv").exists()


def test_resume_drops_the_marker_from_the_manifest(tmp_path: Path) -> None:
    """An interrupted, then resumed directory lists what an uninterrupted one lists."""
    run = prepare_output_dir(tmp_path / "run")
    write_text_atomic(run / "config.yaml", "scenario: car\n")
    mark_interrupted(run)
    assert (run / MANIFEST).read_text().splitlines() == ["config.yaml", "INTERRUPTED"]
    prepare_output_dir(run, resume=True)
    assert (run / MANIFEST).read_text().splitlines() == ["config.yaml", "INTERRUPTED"]
    finish_directory(run, {}, 0.0, NoFigures())
    assert (run / MANIFEST).read_text().splitlines() == ["config.yaml", "metrics.json"]
    assert is_complete(run)


def test_overwrite_and_resume_exclude_each_other(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="exclude each other"):
        prepare_output_dir(tmp_path, overwrite=True, resume=True)


def test_path_is_a_file(tmp_path: Path) -> None:
    target = tmp_path / "file.txt"
    target.write_text("x")
    with pytest.raises(ConfigError, match="not a directory"):
        prepare_output_dir(target)


def test_path_under_a_file_cannot_be_written(tmp_path: Path) -> None:
    (tmp_path / "file.txt").write_text("x")
    with pytest.raises(ConfigError) as info:
        prepare_output_dir(tmp_path / "file.txt" / "sub")
    (line,) = info.value.problems
    assert line.startswith(f"{tmp_path / 'file.txt' / 'sub'}: cannot write here: ")


def test_mark_interrupted_and_is_complete(tmp_path: Path) -> None:
    assert not is_complete(tmp_path)
    write_json_atomic(tmp_path / "metrics.json", {"wall_seconds": 1.0})
    assert is_complete(tmp_path)
    mark_interrupted(tmp_path, reason="killed")
    text = (tmp_path / "INTERRUPTED").read_text()
    reason, stamp = text.splitlines()
    assert reason == "killed"
    assert datetime.fromisoformat(stamp).utcoffset().total_seconds() == 0
    assert not is_complete(tmp_path)
    assert leftovers(tmp_path) == []


def test_default_output_dir_is_unique(tmp_path: Path) -> None:
    now = datetime(2024, 5, 1, 12, 30, 5)
    first = default_output_dir("configs/car.yaml", "sweep", root=tmp_path, now=now)
    assert first == tmp_path / "car-sweep-20240501-123005"
    first.mkdir()
    second = default_output_dir("configs/car.yaml", "sweep", root=tmp_path, now=now)
    assert second == tmp_path / "car-sweep-20240501-123005-2"
    second.mkdir()
    assert default_output_dir("car.yaml", "sweep", root=tmp_path, now=now).name.endswith("-3")
    assert default_output_dir("car.yaml", "run").parent == Path("runs")


def test_failed_replace_leaves_target_and_no_temp(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "config.yaml"
    write_text_atomic(target, "old\n")

    def broken_replace(src: str, dst: str) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("rfggd_cli.artifacts.os.replace", broken_replace)
    with pytest.raises(OSError, match="No space"):
        write_text_atomic(target, "new\n")
    assert target.read_text() == "old\n"
    assert leftovers(tmp_path) == []


# -- --overwrite removes what the manifest records, and only that -------------------------------


def test_an_old_run_is_recognised_by_what_rfggd_wrote_into_it(tmp_path: Path) -> None:
    """A directory without a manifest is an old run (its legacy names may be removed) only if
    its metrics.json, INTERRUPTED marker or chunk plan is rfggd's."""
    for name, text in (
        ("metrics.json", '{"scenario": "car", "max_steps": 150, "wall_seconds": 0.5}'),
        ("INTERRUPTED", "interrupted by the user (Ctrl-C)\n2024-05-01T12:30:05+00:00\n"),
        ("chunks/plan.json", '{"config_sha256": "ab", "cells": 4, "chunk_size": 2}'),
    ):
        old = tmp_path / name.replace("/", "-")
        (old / name).parent.mkdir(parents=True)
        (old / name).write_text(text)
        assert is_old_run(old), name
        (old / MANIFEST).write_text("")
        assert not is_old_run(old), name  # with a manifest, the manifest decides
    for name, text in (
        ("metrics.json", '{"accuracy": 0.9}'),
        ("metrics.json", "[1, 2]"),
        ("INTERRUPTED", "x"),
        ("config.yaml", "scenario: car\ndt: 0.01\nsteps: 150\n"),  # a user's own config
    ):
        mine = tmp_path / f"mine-{name}-{len(text)}"
        mine.mkdir()
        (mine / name).write_text(text)
        assert not is_old_run(mine), (name, text)


def test_overwrite_of_a_users_directory_without_manifest_removes_nothing(tmp_path: Path) -> None:
    """Files of rfggd's names in a directory that is no old run are the user's: --overwrite
    refuses to write over them (naming the first), and removes nothing."""
    mine = tmp_path / "mine"
    mine.mkdir()
    for name in ("config.yaml", "trajectory.csv", "heatmap.png", "trajectory_field_test.csv"):
        (mine / name).write_text("mine")
    (mine / "chunks").mkdir()
    (mine / "chunks" / "chunk-00000.csv").write_text("mine")
    before = {p.relative_to(mine): p.read_bytes() for p in mine.rglob("*") if p.is_file()}
    with pytest.raises(ConfigError) as info:
        prepare_output_dir(mine, overwrite=True)
    assert info.value.problems == [
        f"{mine / 'chunks'}: not written by rfggd, which writes its chunks here; move it away "
        "or choose another --out"
    ]
    after = {p.relative_to(mine): p.read_bytes() for p in mine.rglob("*") if p.is_file()}
    assert after == before
    for name in ("chunks", "config.yaml", "heatmap.png", "trajectory.csv"):
        (mine / name).rename(tmp_path / f"moved-{name}")  # the user moves them away
    assert prepare_output_dir(mine, overwrite=True) == mine
    assert sorted(p.name for p in mine.iterdir()) == [MANIFEST, "trajectory_field_test.csv"]


def test_overwrite_keeps_a_users_files_beside_a_run_with_a_manifest(tmp_path: Path) -> None:
    """Of a prepared directory, --overwrite removes the recorded files, rfggd's stale temporary
    files and its chunk files; a user's files of the legacy names, a user's hidden .tmp-notes
    and a user's file inside the chunk store stay."""
    run = prepare_output_dir(tmp_path / "run")
    write_text_atomic(run / "config.yaml", "scenario: car\n")
    (run / "chunks").mkdir()
    write_text_atomic(run / "chunks" / "plan.json", "{}")
    write_text_atomic(run / "chunks" / "chunk-00000.csv", "a\n1\n")
    record_artifact(run / "chunks")
    (run / "chunks" / "notes.txt").write_text("mine")
    users = ("trajectory_field_test.csv", "trajectory_mine.csv", ".tmp-notes", "mine.gif")
    for name in users:
        (run / name).write_text("mine")
    (run / ".tmp-k2j4h5g6-heatmap.csv").write_text("a stale temporary file of rfggd's")
    prepare_output_dir(run, overwrite=True)
    assert sorted(p.name for p in run.iterdir()) == sorted([MANIFEST, "chunks", *users])
    assert [p.name for p in (run / "chunks").iterdir()] == ["notes.txt"]
    assert all((run / name).read_text() == "mine" for name in users)


def test_rfggd_never_writes_over_a_file_it_did_not_write(tmp_path: Path) -> None:
    """In a prepared directory, a write over a file the manifest does not list (a plugin's
    figure named like the user's file) is refused before anything is written; so is a write
    over a directory, anywhere."""
    run = prepare_output_dir(tmp_path / "run")
    (run / "phase.png").write_bytes(b"mine")
    with pytest.raises(ConfigError) as info:
        write_bytes_atomic(run / "phase.png", b"rfggd's figure")
    assert info.value.problems == [
        f"{run / 'phase.png'}: not written by rfggd (not in {run / MANIFEST}), which writes a "
        "file of this name here; move it away"
    ]
    assert (run / "phase.png").read_bytes() == b"mine" and leftovers(run) == []
    write_bytes_atomic(run / "ours.png", b"1")
    write_bytes_atomic(run / "ours.png", b"2")  # its own file: replaced
    assert (run / "ours.png").read_bytes() == b"2"
    (tmp_path / "metrics.json").mkdir()
    with pytest.raises(ConfigError) as info:
        write_json_atomic(tmp_path / "metrics.json", {})
    assert info.value.problems == [
        f"{tmp_path / 'metrics.json'}: is a directory, where rfggd writes a file; move it away"
    ]
    assert (tmp_path / "metrics.json").is_dir()


RESULTS = Path(__file__).resolve().parents[1] / "results"


@pytest.mark.parametrize("name", sorted(p.name for p in RESULTS.iterdir() if p.is_dir()))
def test_overwrite_takes_every_file_of_a_shipped_results_directory(
    tmp_path: Path, name: str
) -> None:
    """The repository's results/ directories are runs of rfggd written before the manifest (a
    fresh clone has none: .gitignore), so `make reproduce` may overwrite them: every name in
    them is one rfggd wrote then (horizons.csv, bounds.png, ... were not, and make reproduce
    stopped at results/leader_follower_compare)."""
    copy = tmp_path / name
    shutil.copytree(RESULTS / name, copy, ignore=shutil.ignore_patterns(MANIFEST, "*_chunks"))
    assert is_old_run(copy)
    assert prepare_output_dir(copy, overwrite=True) == copy
    assert [p.name for p in copy.iterdir()] == [MANIFEST]
