"""The report pages in a real headless browser (Debian's chromium, ``make test-slow`` installs
it; tests/browser.py): every image of every page loads, the console stays silent, and the
index links every page. The directories are short runs of shipped configs of each kind: a run
with iterates, a leader-follower run with its animation, a sweep with several metric panels, a
method comparison, a run with Monte Carlo robustness, a run with PDF and SVG figures."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rfggd_cli.cli import app
from tests import figures as fig
from tests.browser import open_page

pytestmark = pytest.mark.slow
runner = CliRunner()
KINDS = ("car_run", "lf_run", "di_sweep", "car_methods", "acc_uncertain", "di_disc_run")


def test_every_page_loads_every_image_without_console_errors(tmp_path: Path, capsys) -> None:
    dirs = []
    for name in KINDS:
        command, config, options = fig.RUNS[name]
        extra = ["--format", "png,pdf,svg"] if name == "di_disc_run" else []
        args = [command, str(fig.CONFIGS / config), *options, *extra, "-q"]
        res = runner.invoke(app, [*args, "--out", str(tmp_path / name)])
        assert res.exit_code == 0, (name, res.output)
        dirs.append(tmp_path / name)
    index = tmp_path / "index.html"
    res = runner.invoke(app, ["report", *map(str, dirs), "--out", str(index), "-q"])
    assert res.exit_code == 0, res.output
    seen = open_page(index, screenshot=tmp_path / "index.png")
    assert seen.errors == [] and len(seen.images) == len(dirs)
    assert all(image["complete"] and image["width"] > 0 for image in seen.images), seen.images
    links = re.findall(r'<td><a href="([^"]+)">', index.read_text(encoding="utf-8"))
    assert [(tmp_path / link).resolve() for link in links] == [
        (d / "report.html").resolve() for d in dirs
    ]
    lines = [f"index: {len(seen.images)} images loaded, {len(seen.errors)} console errors"]
    for directory in dirs:
        figures = sorted(p.name for p in directory.iterdir() if p.suffix in (".png", ".gif"))
        seen = open_page(directory / "report.html")
        loaded = sorted(i["alt"] for i in seen.images if i["complete"] and i["width"] > 0)
        assert loaded == figures, (directory.name, seen.images)
        assert seen.errors == [], (directory.name, seen.errors)
        assert seen.title.endswith("— rfggd report") and "Provenance" in seen.text
        assert "rfggd " in seen.text and "started (UTC)" in seen.text
        lines.append(f"{directory.name}: {len(loaded)} of {len(figures)} images loaded "
                     f"({', '.join(loaded)}), {len(seen.errors)} console errors")  # fmt: skip
    shot = (tmp_path / "index.png").read_bytes()
    assert shot.startswith(b"\x89PNG\r\n\x1a\n")
    with capsys.disabled():
        print("\n" + "\n".join(lines))


def test_the_browser_check_sees_a_broken_image_and_a_console_error(tmp_path: Path) -> None:
    """The same check on a page built to fail it: it must not pass."""
    page = tmp_path / "bad.html"
    page.write_text('<!DOCTYPE html><html><head><title>bad</title></head><body>'
                    '<img src="data:image/png;base64,AAAA" alt="broken">'
                    '<img src="missing.png" alt="missing">'
                    '<script>console.error("drawn wrong")</script></body></html>')  # fmt: skip
    seen = open_page(page)
    assert [(i["alt"], i["width"]) for i in seen.images] == [("broken", 0), ("missing", 0)]
    assert any("drawn wrong" in e for e in seen.errors), seen.errors
    assert any("missing.png" in e for e in seen.errors), seen.errors
