"""``rfggd report DIR [DIR ...]``: one self-contained HTML page per run, sweep or compare
directory, and an index page when several are given.

A page (``DIR/report.html``) holds what the directory holds, read from its artifacts: its
figures embedded (PNG and GIF as data URIs, with links to their PDF and SVG files where
``figures.format`` wrote them), its summary numbers from ``metrics.json``, the head of each CSV
table, the resolved ``config.yaml``, and its provenance (rfggd version, command line, seeds,
start and wall time, machine; :mod:`rfggd_cli.provenance`). :mod:`.collect` reads a directory
into a :class:`~rfggd_cli.report.collect.Page`; :mod:`.render` fills the Jinja2 templates of
``templates/`` (the HTML is the template's, every value escaped) and writes the files.
"""

from rfggd_cli.report.collect import Page, collect
from rfggd_cli.report.render import REPORT, write_index, write_page

__all__ = ["REPORT", "Page", "collect", "write_index", "write_page"]
