"""Figures and animations drawn from a run's artifacts (the paper's Figs. 2–5 and generic ones).

One module per figure family: :mod:`~rfggd_cli.plots.heatmap` (Fig. 3),
:mod:`~rfggd_cli.plots.iterates` (Fig. 4), :mod:`~rfggd_cli.plots.car` (Fig. 2),
:mod:`~rfggd_cli.plots.leader_follower` (Fig. 5), :mod:`~rfggd_cli.plots.trajectory` (any
scenario), :mod:`~rfggd_cli.plots.bounds` and :mod:`~rfggd_cli.plots.methods`;
:mod:`~rfggd_cli.plots.style` holds what they share and :mod:`~rfggd_cli.plots.redraw` the table
that decides which figures a directory gets; :func:`drawn` (what a written figure drew, as plain
data) lives in :mod:`rfggd_cli.figure_records`, which imports no matplotlib.
"""

from rfggd_cli.figure_records import drawn as drawn
from rfggd_cli.plots.redraw import redraw as redraw

__all__ = ["drawn", "redraw"]
