"""Figures and animations drawn from a run's artifacts (the paper's Figs. 2–5 and generic ones).

One module per figure family: :mod:`~rfggd_cli.plots.heatmap` (Fig. 3),
:mod:`~rfggd_cli.plots.iterates` (Fig. 4), :mod:`~rfggd_cli.plots.car` (Fig. 2),
:mod:`~rfggd_cli.plots.leader_follower` (Fig. 5), :mod:`~rfggd_cli.plots.trajectory` (any
scenario), :mod:`~rfggd_cli.plots.bounds`, :mod:`~rfggd_cli.plots.methods` and
:mod:`~rfggd_cli.plots.robustness` and :mod:`~rfggd_cli.plots.scene` (a planar system's path
among its obstacles); what they share: :mod:`~rfggd_cli.plots.read` (artifacts
back), :mod:`~rfggd_cli.plots.style` (look, writing PNG and GIF), :mod:`~rfggd_cli.plots.describe`
(what a figure drew); :mod:`~rfggd_cli.plots.families` holds the table that decides which
figures a directory gets; :func:`drawn` (what a written figure drew, as plain data) lives in
:mod:`rfggd_cli.figure_records`, which imports no matplotlib.
"""

from rfggd_cli.figure_records import drawn as drawn
from rfggd_cli.plots.families import redraw as redraw

__all__ = ["drawn", "redraw"]
