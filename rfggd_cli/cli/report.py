"""``rfggd report DIR [DIR ...] [--out report.html]``: the HTML pages of run, sweep and compare
directories (:mod:`rfggd_cli.report`).

Each directory gets its page, ``DIR/report.html``, written while the command holds the
directory's lock (so no other command writes it meanwhile); with one directory ``--out`` moves
that page, with several it names the index page that links them (default ``report.html`` in the
current directory).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from rfggd_cli.cli.application import app, reflowed
from rfggd_cli.cli.options import DebugOpt, QuietOpt
from rfggd_cli.cli.reporting import reported
from rfggd_cli.errors import ConfigError

ReportDirsArg = Annotated[
    list[Path],
    typer.Argument(
        metavar="DIR",
        help="Run, sweep or compare directories (one page each).",
        show_default=False,
    ),
]
ReportOutOpt = Annotated[
    Path | None,
    typer.Option(
        "--out",
        "-o",
        metavar="FILE",
        help="Where the page goes (one DIR; default DIR/report.html), or the index page "
        "linking every DIR's page (several; default ./report.html).",
        show_default=False,
    ),
]


@app.command()
@reflowed
def report(
    directories: ReportDirsArg,
    out: ReportOutOpt = None,
    quiet: QuietOpt = False,
    debug: DebugOpt = False,
) -> None:
    """Write one self-contained HTML page per directory: its figures embedded, the head of its
    tables, its summary numbers, the resolved config and where the results come from (rfggd
    version, command line, seeds, start and wall time, machine). With several directories,
    an index page links the pages. Open the file in any browser; it needs no server and no
    network."""
    with reported(debug):
        from rfggd_cli.outdir import claim_directory
        from rfggd_cli.report import collect, write_index, write_page
        from rfggd_cli.rundir import REPORT

        if out is not None and out.suffix.lower() not in (".html", ".htm"):
            raise ConfigError(f"--out: expected a file name ending in .html, got {str(out)!r}")
        for directory in directories:  # each exists before any page is written
            if not directory.is_dir():
                what = "no such directory" if not directory.exists() else "is not a directory"
                raise ConfigError(f"{directory}: {what}")
        index = out if out is not None else Path("report.html")
        pages = {(d / REPORT).resolve(): d for d in directories}
        if len(directories) > 1 and index.resolve() in pages:
            raise ConfigError(
                f"--out: {index} is the page of {pages[index.resolve()]}; give the index "
                "another name"
            )
        written = []
        for directory in directories:
            claim = claim_directory(directory)
            try:
                page = collect(directory)
                target = out if out is not None and len(directories) == 1 else None
                written.append((page, write_page(page, target)))
            finally:
                claim.release()
        if len(directories) > 1:
            written.append((None, write_index(written, index)))
        if not quiet:
            for _, path in written:
                typer.echo(f"wrote {path}")
