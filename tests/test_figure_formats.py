"""``--format png,pdf,svg`` and ``figures.format``: every PNG figure also as PDF and SVG, drawn
from the same figure (its titles, axis labels and legend entries read back from each file),
written again byte for byte by ``rfggd plot``, and never over a file of the user's."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pypdf
import pytest
from typer.testing import CliRunner

from rfggd_cli.cli import app
from rfggd_cli.plots import drawn
from tests.paths import CONFIGS

runner = CliRunner()
CAR = ["run", str(CONFIGS / "car.yaml"), "--set", "adaptation.iterations=2", "-q"]


def _texts(drawing: dict) -> set[str]:
    """Titles, axis labels and legend entries of a drawing (what a reader reads)."""
    out = {text for legend in drawing["legends"] for text in legend}
    for ax in drawing["axes"]:
        out |= {ax["title"], ax["xlabel"], ax["ylabel"], *(ax["legend"] or [])}
    return {text for text in out if text}


def _svg_texts(path: Path) -> str:
    root = ET.parse(path).getroot()
    return "\n".join(
        "".join(node.itertext()) for node in root.iter("{http://www.w3.org/2000/svg}text")
    )


def _pdf_texts(path: Path) -> str:
    pages = pypdf.PdfReader(path).pages
    assert len(pages) == 1
    return pages[0].extract_text()


@pytest.fixture(scope="module")
def car_formats(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("formats") / "run"
    res = runner.invoke(app, [*CAR, "--format", "png,pdf,svg", "--out", str(out)])
    assert res.exit_code == 0, res.output
    return out


def test_every_figure_is_written_in_every_format_with_the_same_texts(car_formats: Path) -> None:
    pngs = sorted(car_formats.glob("*.png"))
    assert [p.name for p in pngs] == ["iterates.png", "trajectory.png", "tti_vs_iteration.png"]
    for png in pngs:
        texts = _texts(drawn(png))
        assert len(texts) >= 4, texts
        pdf, svg = png.with_suffix(".pdf"), png.with_suffix(".svg")
        assert pdf.read_bytes().startswith(b"%PDF-") and drawn(pdf)["kind"] == "pdf"
        assert drawn(svg)["kind"] == "svg"
        for vector, read in ((pdf, _pdf_texts), (svg, _svg_texts)):
            found = read(vector)
            missing = [text for text in texts if text not in found]
            assert not missing, (vector.name, missing)
        width, height = drawn(png)["size"]  # the same figure: its size in points in each file
        box = [float(v) for v in pypdf.PdfReader(pdf).pages[0].mediabox]
        assert box == pytest.approx([0, 0, 72 * width, 72 * height])
        root = ET.parse(svg).getroot()
        assert float(root.get("width").removesuffix("pt")) == pytest.approx(72 * width)
    assert "infeasible at step" in _pdf_texts(car_formats / "trajectory.pdf")


def test_plot_redraws_the_same_bytes_in_each_format(car_formats: Path) -> None:
    before = {p.name: p.read_bytes() for p in car_formats.iterdir() if p.suffix in (".pdf", ".svg")}
    assert len(before) == 6
    for name in before:
        (car_formats / name).unlink()
    res = runner.invoke(app, ["plot", str(car_formats), "-q"])  # the config's figures.format
    assert res.exit_code == 0, res.output
    after = {p.name: p.read_bytes() for p in car_formats.iterdir() if p.suffix in (".pdf", ".svg")}
    assert after == before


def test_the_config_key_and_plot_format(tmp_path: Path) -> None:
    out = tmp_path / "run"
    res = runner.invoke(app, [*CAR, "--set", "figures.format=[svg]", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert sorted(p.suffix for p in out.glob("trajectory.*")) == [".csv", ".png", ".svg"]
    res = runner.invoke(app, ["plot", str(out), "--format", "pdf"])
    assert res.exit_code == 0, res.output
    assert (out / "trajectory.pdf").is_file() and f"wrote {out / 'trajectory.png'}" in res.output
    # --overwrite removes them with the run (the manifest records them)
    res = runner.invoke(app, [*CAR, "--set", "adaptation.method=none", "--out", str(out),
                              "--overwrite"])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert not list(out.glob("*.pdf")) and not list(out.glob("*.svg"))


def test_a_file_of_the_users_named_like_a_vector_figure_is_kept(tmp_path: Path) -> None:
    out = tmp_path / "run"
    out.mkdir()
    (out / "trajectory.pdf").write_text("mine")
    res = runner.invoke(app, [*CAR, "--format", "pdf", "--out", str(out), "--overwrite"])
    assert res.exit_code == 2
    assert res.output.splitlines() == [
        f"error: {out / 'trajectory.pdf'}: not written by rfggd, which writes its trajectory.pdf "
        "here; move it away or choose another --out"
    ]
    assert (out / "trajectory.pdf").read_text() == "mine"


@pytest.mark.parametrize(
    ("args", "line"),
    [
        (["--format", "png,tiff"],
         "error: --format: expected formats from png, pdf, svg separated by commas, got "
         "'png,tiff'"),
        (["--set", "figures.format=[pdf, pdf]"], "error: figures.format: lists pdf more than once"),
        (["--set", "figures.format=[]"],
         "error: figures.format: expected at least 1 item(s), got 0"),
    ],
)  # fmt: skip
def test_bad_formats_exit_2_with_one_line(tmp_path: Path, args: list[str], line: str) -> None:
    res = runner.invoke(app, [*CAR, *args, "--out", str(tmp_path / "run")])
    assert res.exit_code == 2, res.output
    assert res.output.splitlines() == [line]
    assert not (tmp_path / "run").exists()
