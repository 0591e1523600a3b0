"""The scene of a planar system (``system.plane``): obstacles and goals found from the
expressions (discs, regions to stay in, half-planes; ``draw:`` where h has another form), the
refusals, and ``scene.png`` checked against the trajectory it draws."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from rfggd_cli.cli import app
from rfggd_cli.config import load_config, parse_config
from rfggd_cli.plots import drawn
from rfggd_cli.scenarios import build_scenario
from tests.paths import CONFIGS

runner = CliRunner()


@pytest.mark.parametrize(
    ("name", "discs"),
    [("double_integrator.yaml", [("obstacle", (4.0, 0.3), 1.0)]),
     ("double_integrator_disc.yaml", [("obstacle", (4.0, 0.3), 1.0),
                                      ("second", (6.5, -0.6), 0.6)])],
)  # fmt: skip
def test_the_shipped_double_integrators_have_their_discs_and_goal(name, discs):
    scene = build_scenario(load_config(CONFIGS / name)).info["scene"]
    assert (scene["x"], scene["y"], scene["heading"]) == ("px", "py", None)
    assert scene["goal"] == pytest.approx([8.0, 0.0], abs=1e-12)
    assert [(o["name"], o["kind"]) for o in scene["obstacles"]] == [
        (n, "disc") for n, _, _ in discs
    ]
    for obstacle, (_, centre, radius) in zip(scene["obstacles"], discs, strict=True):
        assert obstacle["centre"] == pytest.approx(centre, abs=1e-12)
        assert obstacle["radius"] == pytest.approx(radius, abs=1e-12)


def planar(barriers: list[dict], clfs: list[dict] | None = None, **plane) -> dict:
    """A 2-D double integrator with the given barriers (rates a1, a2) and CLFs."""
    return {"scenario": "system", "dt": 0.02, "steps": 5,
            "system": {"states": ["px", "py", "vx", "vy"], "inputs": ["ax", "ay"],
                       "constants": {"c": 2.0}, "x0": [0.0, 0.0, 0.0, 0.0],
                       "f": ["vx", "vy", "0", "0"],
                       "g": [["0", "0"], ["0", "0"], ["1", "0"], ["0", "1"]],
                       "barriers": barriers, "clfs": clfs or [],
                       "plane": plane or {"x": "px", "y": "py"}},
            "controller": {"params": {"a1": 1.0, "a2": 1.0, "k": 1.0}}}  # fmt: skip


def test_shapes_are_found_from_the_expressions_and_declared_where_they_are_not():
    """A wall c − px (half-plane, n = (−1, 0), d = 2), an arena 9 − px² − py² (stay inside a
    disc of radius 3), a shifted disc written expanded, an ellipse, a moving disc and a speed
    limit (none drawn), the moving disc declared with ``draw:``; the CLF's goal with the
    velocities at zero."""
    rates = {"rate": ["a1", "a2"]}
    barriers = [
        {"name": "wall", "h": "c - px", **rates},
        {"name": "arena", "h": "9 - px**2 - py**2", **rates},
        {"name": "expanded", "h": "px**2 - 2*px + py**2 + 4*py + 4.75", **rates},
        {"name": "ellipse", "h": "px**2 + 2*py**2 - 1", **rates},
        {"name": "moving", "h": "(px - t)**2 + py**2 - 1", **rates},
        {"name": "declared", "h": "(px - t)**2 + py**2 - 1", **rates, "draw": {"disc": [0, 0, 1]}},
        {"name": "speed", "h": "1 - vx**2 - vy**2", "rate": "a1"},
    ]
    clfs = [{"name": "goal", "V": "(vx + px - 1)**2 + 3*(vy + py + 2)**2", "rate": "k"}]
    scene = build_scenario(parse_config(planar(barriers, clfs))).info["scene"]
    found = {o["name"]: o for o in scene["obstacles"]}
    assert set(found) == {"wall", "arena", "expanded", "declared"}
    assert found["wall"]["kind"] == "half_plane" and not found["wall"]["declared"]
    assert found["wall"]["normal"] == pytest.approx([-1.0, 0.0]) and found["wall"]["offset"] == 2.0
    assert found["arena"]["kind"] == "keep_in" and found["arena"]["radius"] == pytest.approx(3.0)
    assert found["expanded"]["centre"] == pytest.approx([1.0, -2.0])
    assert found["expanded"]["radius"] == pytest.approx(0.5)
    assert found["declared"] == {"name": "declared", "kind": "disc", "centre": [0.0, 0.0],
                                 "radius": 1.0, "declared": True}  # fmt: skip
    assert scene["goal"] == pytest.approx([1.0, -2.0])


@pytest.mark.parametrize(
    ("sets", "line"),
    [
        (["system.plane={x: px, y: pz}"],
         "error: system.plane.y: 'pz' is not a state (the states: px, py, vx, vy)"),
        (["system.plane={x: px, y: px}"],
         "error: system.plane.y: expected a state other than plane.x ('px')"),
        (["system.barriers.0.draw={disc: [0, 0, 1], hide: true}"],
         "error: system.barriers.0.draw: expected one of disc, half_plane, hide, got ['disc', "
         "'hide']"),
        (["system.barriers.0.draw={disc: [0, 0, -1]}"],
         "error: system.barriers.0.draw.disc.2: must be > 0, got integer -1"),
    ],
)  # fmt: skip
def test_bad_planes_and_draws_exit_2_with_one_line(sets, line):
    args = ["validate", str(CONFIGS / "double_integrator.yaml")]
    res = runner.invoke(app, [*args, *[a for s in sets for a in ("--set", s)]])
    assert res.exit_code == 2, res.output
    assert res.output.splitlines() == [line]


def test_the_scene_figure_draws_the_run_it_comes_from(tmp_path):
    """The double integrator from (p1, p2) = (10, 3), not adapted (infeasible at step 121): the
    path's segments are the trajectory's positions, the disc is the obstacle's, the start, end,
    goal and first infeasible step are where the run puts them, and everything drawn is inside
    the axes, the legend outside them."""
    out = tmp_path / "run"
    res = runner.invoke(app, ["run", str(CONFIGS / "double_integrator.yaml"), "--set",
                              "controller.params={p1: 10, p2: 3, k: 1}", "--set",
                              "adaptation.method=none", "--out", str(out), "-q"])  # fmt: skip
    assert res.exit_code == 0, res.output
    table = np.genfromtxt(out / "trajectory.csv", delimiter=",", names=True, dtype=None,
                          encoding="utf-8")  # fmt: skip
    px, py = table["px"], table["py"]
    ok = np.isfinite(px) & np.isfinite(py)
    fig = drawn(out / "scene.png")
    ax = fig["axes"][0]
    assert (ax["xlabel"], ax["ylabel"]) == ("px", "py")
    (path,) = [c for c in ax["collections"] if c["type"] == "LineCollection"]
    points = np.column_stack([px[ok], py[ok]])
    np.testing.assert_allclose(np.array([s[0] for s in path["segments"]]), points[:-1])
    np.testing.assert_allclose(path["segments"][-1][1], points[-1])
    (disc,) = [p for p in ax["patches"] if p["type"] == "Circle"]
    on_curve = disc["vertices"][:-1:3]  # a circle's cubic Bézier path: every third vertex
    np.testing.assert_allclose(np.hypot(on_curve[:, 0] - 4.0, on_curve[:, 1] - 0.3), 1.0,
                               atol=1e-9)  # fmt: skip
    lines = {line["label"]: line for line in ax["lines"]}
    assert (lines["start"]["x"][0], lines["start"]["y"][0]) == (px[0], py[0])
    last = np.flatnonzero(ok)[-1]
    assert (lines["end"]["x"][0], lines["end"]["y"][0]) == (px[last], py[last])
    assert (lines["goal (CLF)"]["x"][0], lines["goal (CLF)"]["y"][0]) == (8.0, 0.0)
    fail = int(np.flatnonzero(~table["feasible"])[0])
    assert fail == 121
    assert (lines["first infeasible"]["x"][0], lines["first infeasible"]["y"][0]) == (
        px[fail],
        py[fail],
    )
    (x0, x1), (y0, y1) = ax["xlim"], ax["ylim"]
    drawn_x = np.concatenate([points[:, 0], disc["vertices"][:, 0], [8.0]])
    drawn_y = np.concatenate([points[:, 1], disc["vertices"][:, 1], [0.0]])
    assert x0 < drawn_x.min() and drawn_x.max() < x1 and y0 < drawn_y.min() and drawn_y.max() < y1
    styles = [(line["marker"], line["color"], line["linestyle"]) for line in ax["lines"]]
    assert len(set(styles)) == len(styles)
    (legend,) = fig["legends"]  # below the axes, never over the path
    assert len(set(legend)) == len(legend) and {"start", "end", "goal (CLF)"} <= set(legend)
    assert fig["axes"][1]["colorbar"] and fig["axes"][1]["ylabel"] == "time t (s)"


def test_a_half_plane_is_shaded_on_its_unsafe_side_and_obstacles_differ_in_colour(tmp_path):
    """A wall c − px (c = 2) and an arena of radius 3: the wall's polygon lies where
    nᵀp + d ≤ 0 (px ≥ 2) inside the limits; the two obstacles have different colours."""
    import yaml

    rates = {"rate": ["a1", "a2"]}
    barriers = [{"name": "wall", "h": "c - px", **rates},
                {"name": "arena", "h": "9 - px**2 - py**2", **rates}]  # fmt: skip
    data = planar(barriers, [{"name": "goal", "V": "(vx + px - 3)**2 + (vy + py)**2", "rate": "k"}])
    data["steps"] = 100
    config = tmp_path / "wall.yaml"
    config.write_text(yaml.safe_dump(data))
    out = tmp_path / "run"
    res = runner.invoke(app, ["run", str(config), "--set", "adaptation.method=none", "--out",
                              str(out), "-q"])  # fmt: skip
    assert res.exit_code == 0, res.output
    ax = drawn(out / "scene.png")["axes"][0]
    (wall,) = [p for p in ax["patches"] if p["type"] == "Polygon"]
    (arena,) = [p for p in ax["patches"] if p["type"] == "Circle"]
    v = wall["vertices"]
    assert (v[:, 0] >= 2.0 - 1e-9).all() and np.isclose(v[:, 0], 2.0).sum() >= 2
    (_, x1), (y0, y1) = ax["xlim"], ax["ylim"]
    assert (v[:, 0] <= x1 + 1e-9).all()
    assert (y0 - 1e-9 <= v[:, 1]).all() and (v[:, 1] <= y1 + 1e-9).all()
    assert wall["facecolor"] != arena["facecolor"] and arena["facecolor"][3] == 0.0  # outline only


def test_a_declared_shape_beyond_floating_point_leaves_the_figure_to_the_path(tmp_path):
    """A hostile ``draw:`` (a disc of radius 1e308 at x = 1e308) is data the figure cannot
    frame: before, the run failed drawing (figure size NaN, the directory INTERRUPTED); now the
    shape is left out and the scene frames the path."""
    out = tmp_path / "run"
    res = runner.invoke(app, ["run", str(CONFIGS / "double_integrator.yaml"), "--set",
                              "system.barriers.0.draw={disc: [1e308, 0, 1e308]}", "--set",
                              "adaptation.method=none", "--set", "steps=20", "--out", str(out),
                              "-q"])  # fmt: skip
    assert res.exit_code == 0, res.output
    ax = drawn(out / "scene.png")["axes"][0]
    assert not ax["patches"] and np.isfinite([*ax["xlim"], *ax["ylim"]]).all()
    assert not (out / "INTERRUPTED").exists()
