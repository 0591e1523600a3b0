"""The report pages as HTML: the Jinja2 templates of ``templates/`` filled with
:class:`~rfggd_cli.report.collect.Page` data (autoescaped: a value never becomes markup), and
written atomically, never over a file rfggd did not write."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import jinja2

from rfggd_cli.artifacts import write_text_atomic
from rfggd_cli.errors import ConfigError
from rfggd_cli.report.collect import Page
from rfggd_cli.rundir import REPORT, REPORT_GENERATOR, is_own_report

GENERATOR = REPORT_GENERATOR  # how rfggd knows its own pages


def _environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.PackageLoader("rfggd_cli.report", "templates"),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )


def _check_ours(path: Path) -> None:
    """ConfigError unless ``path`` is free or a page rfggd wrote (its generator tag): a file of
    the user's is never replaced."""
    if path.exists() and not is_own_report(path):
        raise ConfigError(
            f"{path}: not a report rfggd wrote, which it would write here; move it away or "
            "choose another --out"
        )


def render_page(page: Page, out: Path | None = None) -> str:
    """The self-contained HTML of one directory's page, to be written at ``out`` (default
    ``DIR/report.html``): its links to the directory's files are relative to it, quoted."""
    out = Path(out) if out is not None else page.directory / REPORT
    relative = Path(os.path.relpath(page.directory.resolve(), out.resolve().parent)).as_posix()
    prefix = "./" if relative == "." else f"{relative}/"
    template = _environment().get_template("page.html.j2")
    return template.render(page=page, generator=GENERATOR, prefix=prefix)


def write_page(page: Page, out: Path | None = None) -> Path:
    """Write the page of ``page.directory`` to ``out`` (default ``DIR/report.html``)."""
    out = Path(out) if out is not None else page.directory / REPORT
    _check_ours(out)
    write_text_atomic(out, render_page(page, out))
    return out


def write_index(pages: Sequence[tuple[Page, Path]], out: Path) -> Path:
    """Write the index of several pages (each with the path of its written page) to ``out``:
    one row per directory, linking its page by a path relative to ``out``."""
    out = Path(out)
    _check_ours(out)
    rows = [
        (page, Path(os.path.relpath(Path(path).resolve(), out.resolve().parent)).as_posix())
        for page, path in pages
    ]
    html = _environment().get_template("index.html.j2").render(rows=rows, generator=GENERATOR)
    write_text_atomic(out, html)
    return out


__all__ = ["GENERATOR", "REPORT", "render_page", "write_index", "write_page"]
