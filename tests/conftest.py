"""Test-suite settings shared by every test module.

Property tests are reproducible: the ``ci`` hypothesis profile (the default) derandomises the
search, so ``make test`` draws the same examples on every run and machine, and prints the
reproduction blob of a failing example. The examples also depend on Hypothesis's own version,
so pyproject.toml pins it (a release that appeared between two clean-clone runs drew an example
the pinned one never draws). ``HYPOTHESIS_PROFILE=explore`` draws fresh random
examples (for looking for new counterexamples by hand, never in CI).

Figures are described as they are written (:func:`rfggd_cli.figure_records.record_figures`) for
the whole session, so that a test can compare a figure with the data it drew.
"""

from __future__ import annotations

import os

import pytest
from hypothesis import settings

from rfggd_cli.figure_records import record_figures

settings.register_profile("ci", derandomize=True, print_blob=True, deadline=None, database=None)
settings.register_profile("explore", derandomize=False, print_blob=True, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
record_figures()  # tests compare every figure with what it drew (tests/figures.py)


@pytest.fixture(scope="session")
def shipped_runs(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """Short runs of every shipped config through the CLI, in this process, with what each
    figure drew right after the run (:func:`tests.figures.run_shipped`)."""
    from tests.figures import run_shipped

    return run_shipped(tmp_path_factory.mktemp("shipped"))
