"""``rfggd report``: each page holds its directory's figures (the very bytes), the head of its
tables, its metrics, its config and its provenance; an index links several pages; bad input is
one line. (The pages in a real browser: tests/test_report_browser.py.)"""

from __future__ import annotations

import base64
import csv
import html
import json
import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rfggd_cli.cli import app
from tests.paths import CONFIGS

runner = CliRunner()
RUN = ["run", str(CONFIGS / "car.yaml"), "--set", "adaptation.iterations=2", "-q"]
SWEEP = ["sweep", str(CONFIGS / "car.yaml"), "--set", "sweep.axes.a.num=4", "--set",
         "sweep.axes.b.num=3", "-q"]  # fmt: skip


@pytest.fixture(scope="module")
def dirs(tmp_path_factory) -> dict[str, Path]:
    base = tmp_path_factory.mktemp("report")
    out = {}
    for name, args in (("run", RUN), ("sweep", SWEEP)):
        res = runner.invoke(app, [*args, "--out", str(base / name)])
        assert res.exit_code == 0, res.output
        out[name] = base / name
    return out


def _images(page: str) -> dict[str, bytes]:
    """{alt: decoded bytes} of the page's embedded images."""
    found = re.findall(r'<img src="data:image/(?:png|gif);base64,([A-Za-z0-9+/=]+)" alt="([^"]+)"',
                       page)  # fmt: skip
    return {alt: base64.b64decode(data) for data, alt in found}


def test_a_run_page_holds_the_runs_files(dirs: dict[str, Path]) -> None:
    run = dirs["run"]
    res = runner.invoke(app, ["report", str(run)])
    assert res.exit_code == 0, res.output
    assert res.output.splitlines() == [f"wrote {run / 'report.html'}"]
    page = (run / "report.html").read_text(encoding="utf-8")
    assert page.startswith("<!DOCTYPE html>") and "http://" not in page and "https://" not in page
    figures = {p.name: p.read_bytes() for p in run.glob("*.png")}
    assert set(figures) == {"trajectory.png", "iterates.png", "tti_vs_iteration.png"}
    assert _images(page) == figures  # every figure embedded, byte for byte
    config = (run / "config.yaml").read_text(encoding="utf-8")
    assert f"<pre>{html.escape(config, quote=True)}</pre>" in page
    metrics = json.loads((run / "metrics.json").read_text(encoding="utf-8"))
    assert (
        f"<dt>final_time_to_infeasibility</dt><dd>{metrics['final_time_to_infeasibility']}" in page
    )
    made = metrics["provenance"]
    command = "rfggd " + " ".join(RUN[:4]) + " -q --out " + str(run)
    assert made["command"] == command
    machine = f"{made['host']}, {made['platform']}"
    for text in (made["rfggd"], html.escape(command), made["started"], machine, "seed = 0",
                 f"{metrics['wall_seconds']:.3f} s"):  # fmt: skip
        assert f"<dd>{text}</dd>" in page, text
    with (run / "iterations.csv").open(newline="") as handle:
        rows = list(csv.reader(handle))
    head = "".join(f"<th>{c}</th>" for c in rows[0])
    assert head in page and f"<p>{len(rows) - 1} rows" in page
    first = "".join(f'<td class="num">{c}</td>' for c in rows[1])
    assert first in page


def test_several_directories_get_pages_and_an_index(dirs: dict[str, Path], tmp_path) -> None:
    index = tmp_path / "all.html"
    res = runner.invoke(app, ["report", str(dirs["run"]), str(dirs["sweep"]), "--out", str(index)])
    assert res.exit_code == 0, res.output
    assert res.output.splitlines() == [f"wrote {dirs['run'] / 'report.html'}",
                                       f"wrote {dirs['sweep'] / 'report.html'}",
                                       f"wrote {index}"]  # fmt: skip
    text = index.read_text(encoding="utf-8")
    links = re.findall(r'<td><a href="([^"]+)">', text)
    assert [(tmp_path / link).resolve() for link in links] == [
        (dirs[name] / "report.html").resolve() for name in ("run", "sweep")
    ]
    sweep = (dirs["sweep"] / "report.html").read_text(encoding="utf-8")
    assert _images(sweep) == {"heatmap.png": (dirs["sweep"] / "heatmap.png").read_bytes()}
    assert "<p>12 rows.</p>" in sweep  # heatmap.csv: 4 × 3 cells, all shown
    assert "car sweep" in text and "car run" in text
    # the pages are rfggd's: written again, no refusal; the manifest records them
    res = runner.invoke(app, ["report", str(dirs["run"]), str(dirs["sweep"]), "--out", str(index)])
    assert res.exit_code == 0, res.output
    assert "report.html" in (dirs["run"] / ".rfggd-artifacts").read_text().splitlines()


def test_values_are_escaped_never_markup(tmp_path) -> None:
    out = tmp_path / "run"
    name = "<script>alert(1)</script>"
    res = runner.invoke(app, ["run", str(CONFIGS / "acc.yaml"), "--set", f"system.name='{name}'",
                              "--set", "steps=20", "--set", "adaptation.method=none", "-q",
                              "--out", str(out)])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert runner.invoke(app, ["report", str(out), "-q"]).exit_code == 0
    page = (out / "report.html").read_text(encoding="utf-8")
    assert "<script>" not in page and html.escape(name) in page


@pytest.mark.parametrize(
    ("args", "line"),
    [
        (["nowhere"], "error: nowhere: no such directory"),
        (["{run}", "--out", "page.txt"],
         "error: --out: expected a file name ending in .html, got 'page.txt'"),
        (["{empty}"], "error: {empty}: not a run, sweep or compare directory (no metrics.json)"),
        (["{run}", "--out", "{mine}"],
         "error: {mine}: not a report rfggd wrote, which it would write here; move it away or "
         "choose another --out"),
    ],
)  # fmt: skip
def test_bad_input_is_one_line_and_nothing_is_lost(dirs, tmp_path, args, line) -> None:
    (tmp_path / "empty").mkdir()
    mine = tmp_path / "mine.html"
    mine.write_text("my notes")
    names = {"run": dirs["run"], "empty": tmp_path / "empty", "mine": mine}
    args = [a.format(**names) for a in args]
    res = runner.invoke(app, ["report", *args])
    assert res.exit_code == 2, res.output
    assert res.output.splitlines() == [line.format(**names)]
    assert mine.read_text() == "my notes"


def test_an_index_of_a_directory_without_figures_and_an_unreadable_table(dirs, tmp_path) -> None:
    """A directory that holds no figure yet (a run interrupted before drawing) still has its
    row in the index; a CSV file that is not a table is named on its page, not a failure."""
    bare = tmp_path / "bare"
    bare.mkdir()
    for name in ("config.yaml", "metrics.json", "trajectory.csv"):
        (bare / name).write_bytes((dirs["run"] / name).read_bytes())
    (bare / "INTERRUPTED").write_text("interrupted\n")
    (bare / "notes.csv").write_bytes(b"a,b\n1\n")
    index = tmp_path / "index.html"
    res = runner.invoke(app, ["report", str(bare), str(dirs["run"]), "--out", str(index), "-q"])
    assert res.exit_code == 0, res.output
    page = (bare / "report.html").read_text(encoding="utf-8")
    assert "incomplete: interrupted" in page and not _images(page)
    assert f"not shown: {bare / 'notes.csv'}" in page
    assert len(_images(index.read_text(encoding="utf-8"))) == 1  # the run's first figure


def test_links_to_the_directorys_files_are_quoted_and_relative_to_the_page(tmp_path) -> None:
    run = tmp_path / "run"
    res = runner.invoke(app, [*RUN, "--set", "adaptation.method=none", "--format", "pdf",
                              "--out", str(run)])  # fmt: skip
    assert res.exit_code == 0, res.output
    odd = "javascript:alert(1) #x.png"
    (run / odd).write_bytes((run / "trajectory.png").read_bytes())
    (run / odd.replace(".png", ".pdf")).write_bytes(b"%PDF-")
    out = tmp_path / "pages" / "run.html"
    out.parent.mkdir()
    assert runner.invoke(app, ["report", str(run), "--out", str(out), "-q"]).exit_code == 0
    page = out.read_text(encoding="utf-8")
    assert '<a href="../run/trajectory.pdf">trajectory.pdf</a>' in page
    assert '<a href="../run/javascript%3Aalert%281%29%20%23x.pdf">' in page
    assert 'href="javascript' not in page


def test_an_index_never_replaces_a_page(dirs) -> None:
    page = dirs["run"] / "report.html"
    res = runner.invoke(app, ["report", str(dirs["run"]), str(dirs["sweep"]), "--out", str(page)])
    assert res.exit_code == 2
    assert res.output.splitlines() == [
        f"error: --out: {page} is the page of {dirs['run']}; give the index another name"
    ]


def test_a_users_report_html_in_a_run_of_before_the_manifest_is_kept(dirs, tmp_path) -> None:
    """A directory of an rfggd run without a manifest: its report.html is rfggd's only when it
    carries rfggd's generator tag; a page of the user's is refused, never removed."""
    old = tmp_path / "old"
    old.mkdir()
    for path in dirs["run"].iterdir():
        if path.is_file() and path.name not in (".rfggd-artifacts", "report.html"):
            (old / path.name).write_bytes(path.read_bytes())
    (old / "report.html").write_text("<html>my own notes</html>")
    args = [*RUN, "--set", "adaptation.method=none", "--out", str(old), "--overwrite"]
    res = runner.invoke(app, args)
    assert res.exit_code == 2 and "report.html: not written by rfggd" in res.output
    assert (old / "report.html").read_text() == "<html>my own notes</html>"
    (old / "report.html").unlink()
    assert runner.invoke(app, ["report", str(old), "-q"]).exit_code == 0  # now rfggd's page
    assert not (old / ".rfggd-artifacts").exists()  # still a run of before the manifest
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    assert not (old / "report.html").exists()  # rfggd's page, removed with the old run


def test_the_command_line_is_only_that_of_a_running_command(dirs) -> None:
    from rfggd_cli.provenance import command_line

    assert command_line() is None  # the CliRunner invocations above have ended
