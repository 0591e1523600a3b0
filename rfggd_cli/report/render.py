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
from rfggd_cli.rundir import REPORT

GENERATOR = '<meta name="generator" content="rfggd report">'  # how rfggd knows its own pages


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
    if not path.exists():
        return
    try:
        with path.open("rb") as handle:
            head = handle.read(4096).decode("utf-8", errors="replace")
    except OSError:
        head = ""
    if not path.is_file() or GENERATOR not in head:
        raise ConfigError(
            f"{path}: not a report rfggd wrote, which it would write here; move it away or "
            "choose another --out"
        )


def render_page(page: Page) -> str:
    """The self-contained HTML of one directory's page."""
    return _environment().get_template("page.html.j2").render(page=page, generator=GENERATOR)


def write_page(page: Page, out: Path | None = None) -> Path:
    """Write the page of ``page.directory`` to ``out`` (default ``DIR/report.html``)."""
    out = Path(out) if out is not None else page.directory / REPORT
    _check_ours(out)
    write_text_atomic(out, render_page(page))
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
