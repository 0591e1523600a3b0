"""Input bounds with an open side, straight through ``solve_arrays``: a rollout whose bound rows
carry ±inf equals one with large finite bounds (the old ±1e6 workaround) and one without those
rows at all, and the margins of the open rows are +inf (never NaN)."""

from __future__ import annotations

import dataclasses

import numpy as np

from rfggd_cli.closed_loop import rollout
from rfggd_cli.control.cbf_clf_qp import BoundRow
from rfggd_cli.scenarios.leader_follower import leader_follower_scenario


def test_infinite_input_bounds_match_the_finite_workaround_and_no_rows():
    sc = leader_follower_scenario(input_bounds={"v": (float("-inf"), 50.0)})
    assert sc.controller.row_names[-1:] == ("v_max",)  # the open side has no row at all
    inf = np.inf

    def with_rows(lo_v: float, lo_w: float, hi_w: float):
        rows = (
            BoundRow(0, "v", "max", 50.0),
            BoundRow(0, "v", "min", lo_v),
            BoundRow(1, "omega", "max", hi_w),
            BoundRow(1, "omega", "min", lo_w),
        )
        return dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, bounds=rows))

    sc_open = with_rows(-inf, -inf, inf)  # rows whose h is +inf: no constraint
    sc_wide = with_rows(-1e6, -1e6, 1e6)
    a, b, c = (rollout(s, sc.theta0, 300) for s in (sc_wide, sc_open, sc))
    np.testing.assert_array_equal(a.time_to_infeasibility, b.time_to_infeasibility)
    np.testing.assert_array_equal(c.time_to_infeasibility, b.time_to_infeasibility)
    T = int(b.time_to_infeasibility[0])
    assert T > 100
    np.testing.assert_allclose(b.x[: T + 1], a.x[: T + 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(c.x[: T + 1], b.x[: T + 1], rtol=0, atol=1e-12)
    rows = sc_open.controller.row_names
    for name in ("v_min", "omega_max", "omega_min"):
        j = rows.index(name)
        assert np.isposinf(b.margins[:T, 0, j]).all(), name
    assert not np.isnan(b.margins[:T]).any()
    j = rows.index("v_max")
    np.testing.assert_allclose(b.margins[:T, 0, j], a.margins[:T, 0, j], atol=1e-12)
