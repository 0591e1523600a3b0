"""Scenarios from outside rfggd: a module named in the YAML, and an installed plugin.

Both run through the real ``rfggd`` executable in a subprocess, as a user would run them; no
file of rfggd names either scenario.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

from rfggd_cli.artifacts import read_csv
from tests.paths import ROOT, checkout_env

RFGGD = str(Path(sys.executable).with_name("rfggd"))

EXTERNAL = """\
scenario: tests.scenarios_for_tests:OBSTACLES   # a module on the path, not part of rfggd
dt: 0.02
steps: 120
obstacles_2d: {goal: [3.0, 0.0]}
controller:
  params: {alpha1: 1.0, alpha2: 1.5, k: 2.0}
adaptation: {method: rfggd, iterations: 3}
sweep:
  axes:
    alpha1: {values: [0.5, 1.0, 40.0]}
    alpha2: {values: [1.0, 50.0]}
"""


def rfggd(
    *args: str | Path, cwd: Path = ROOT, env: dict | None = None
) -> subprocess.CompletedProcess:
    return subprocess.run(
        [RFGGD, *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=300,
        env=checkout_env() if env is None else env,
    )  # fmt: skip


def test_a_scenario_defined_only_under_tests_runs_through_every_command(tmp_path: Path) -> None:
    config = tmp_path / "obstacles.yaml"
    config.write_text(EXTERNAL)
    res = rfggd("validate", config)
    assert res.returncode == 0, res.stderr
    assert "obstacles_2d:" in res.stdout and "goal:" in res.stdout

    run = tmp_path / "run"
    res = rfggd("run", config, "--out", run, "-q")
    assert res.returncode == 0, res.stderr
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["scenario"] == "tests.scenarios_for_tests:OBSTACLES"
    assert metrics["param_names"] == ["alpha1", "alpha2", "k"]
    trajectory = read_csv(run / "trajectory.csv")
    assert {"x1", "x2", "u1", "u2", "obs1", "obs2", "goal", "margin_cbf_obs1"} <= set(trajectory)
    assert len(trajectory["t"]) == metrics["time_to_infeasibility"] + (
        0 if metrics["feasible"] else 1
    )
    figures = sorted(p.name for p in run.glob("*.png"))
    assert figures == ["barriers.png", "iterates.png", "trajectory.png", "tti_vs_iteration.png"]

    sweep = tmp_path / "sweep"
    res = rfggd("sweep", config, "--out", sweep, "-q")
    assert res.returncode == 0, res.stderr
    heat = read_csv(sweep / "heatmap.csv")
    assert heat["alpha1"] == ["0.5", "0.5", "1.0", "1.0", "40.0", "40.0"]
    assert (sweep / "heatmap.png").is_file()

    for png in run.glob("*.png"):
        png.unlink()
    res = rfggd("plot", run)
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in run.glob("*.png")) == figures


def test_an_unimportable_reference_is_a_one_line_error(tmp_path: Path) -> None:
    config = tmp_path / "bad.yaml"
    for reference, words in (
        ("no_such_module:SCENARIO", "cannot import 'no_such_module'"),
        ("tests.scenarios_for_tests:NOPE", "has no 'NOPE'"),
        ("tests.scenarios_for_tests:PARAMS", "is dict, expected a ScenarioSpec"),
        ("bad reference:x", "is not a reference of the form package.module:NAME"),
    ):
        config.write_text(f"scenario: {reference!r}\ndt: 0.01\nsteps: 10\n")
        res = rfggd("validate", config)
        assert res.returncode == 2, res.stdout
        assert res.stderr.startswith("error: scenario:") and words in res.stderr, res.stderr
        assert "Traceback" not in res.stderr


PLUGIN = '''\
"""An installed rfggd plugin: one scenario, registered through the rfggd.scenarios entry point."""
import numpy as np
from rfggd_cli.config.base import ConfigModel
from rfggd_cli.control.cbf_clf_qp import CBFCLFQP
from rfggd_cli.control.certificates import AffineBarrier
from rfggd_cli.control.dynamics import SingleIntegrator
from rfggd_cli.scenarios import Scenario, ScenarioSpec
from rfggd_cli.scenarios import rate_bounds


class Block(ConfigModel):
    wall: float = 2.0  # m


def build(config):
    wall = AffineBarrier(name="wall", param="a", w=(-1.0,), c0=config.block.wall)
    ctrl = CBFCLFQP(dynamics=SingleIntegrator(1), barriers=(wall,), linear_cost=(-1.0,))
    return Scenario(name="wall", controller=ctrl, dt=config.dt, x0=np.zeros(1),
                    theta0=np.array([config.controller.params["a"]]),
                    bounds=rate_bounds(("a",), config.dt))


SCENARIO = ScenarioSpec(name="wall", description="drive at a wall (plugin)", block=Block,
                        build=build, params={"a": 1.0}, rate_params=("a",), inputs=("u",),
                        states=("x",))
'''


def test_an_installed_plugin_adds_a_scenario_through_its_entry_point(tmp_path: Path) -> None:
    site = tmp_path / "site"
    (site / "wall_plugin").mkdir(parents=True)
    (site / "wall_plugin" / "__init__.py").write_text(PLUGIN)
    info = site / "wall_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: wall-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[rfggd.scenarios]\nwall = wall_plugin:SCENARIO\n")
    env = checkout_env(site)
    res = rfggd("scenarios", "-q", env=env, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "wall" in res.stdout.split()
    config = tmp_path / "wall.yaml"
    config.write_text(
        textwrap.dedent("""\
        scenario: wall
        dt: 0.01
        steps: 50
        wall: {wall: 0.5}
        controller: {params: {a: 2.0}}
    """)
    )
    res = rfggd("run", config, "--out", tmp_path / "run", "-q", env=env, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    rows = read_csv(tmp_path / "run" / "trajectory.csv")
    x = [float(v) for v in rows["x"]]
    # max u s.t. ḣ ≥ −a h with h = 0.5 − x: x_{k+1} = x_k + Δt a (0.5 − x_k), closed form
    expected = 0.5 * (1 - (1 - 0.01 * 2.0) ** (len(x) - 1))
    assert abs(x[-1] - expected) < 1e-12


# -- a user's module beside its config, run from elsewhere (issue 26, item 19) ---------------

PENDULUM = '''\
"""A pendulum kept below an angle by a high-order barrier written by hand (a user's module)."""
from dataclasses import dataclass

import numpy as np

from rfggd_cli.config.base import ConfigModel
from rfggd_cli.control.cbf_clf_qp import CBFCLFQP
from rfggd_cli.control.certificates import Certificate
from rfggd_cli.control.dynamics import ControlAffine
from rfggd_cli.scenarios import Scenario, ScenarioSpec, rate_bounds


class Block(ConfigModel):
    theta_max: float = 0.5  # rad


@dataclass(frozen=True)
class Pendulum(ControlAffine):
    n_x: int = 2
    n_u: int = 1
    state_names: tuple = ("angle", "rate")
    input_names: tuple = ("u",)

    def f(self, t, x):
        return np.stack([x[..., 1], -9.81 * np.sin(x[..., 0])], -1)

    def g(self, t, x):
        return np.zeros(x.shape + (1,)) + np.array([[0.0], [1.0]])


@dataclass(frozen=True)
class AngleBarrier(Certificate):
    """psi1 = dh/dt + p1 h, h = theta_max - angle: relative degree 2, rates p1 and p2."""

    name: str
    theta_max: float
    param: str = "p2"

    @property
    def params(self):
        return ("p1", "p2")
VALUE
    def value_and_grads(self, t, x, theta=None):
        p1 = theta[..., 0]
        h = self.theta_max - x[..., 0]
        psi = -x[..., 1] + p1 * h
        zero = 0.0 * psi
        return psi, zero, np.stack([-p1 + zero, -1.0 + zero], -1)


def build(config):
    ctrl = CBFCLFQP(dynamics=Pendulum(), barriers=(AngleBarrier("h", config.block.theta_max),),
                    linear_cost=(-1.0,), param_names=("p1", "p2"))
    p = config.controller.params
    return Scenario(name="pendulum", controller=ctrl, dt=config.dt, x0=np.array([0.0, 0.0]),
                    theta0=np.array([p["p1"], p["p2"]]),
                    bounds=rate_bounds(("p1", "p2"), config.dt))


SCENARIO = ScenarioSpec(name="pendulum", description="pendulum below an angle", block=Block,
                        build=build, params={"p1": 2.0, "p2": 2.0}, rate_params=("p1", "p2"),
                        inputs=("u",), states=("angle", "rate"))
'''
WITH_VALUE = """
    def value(self, t, x):
        return self.theta_max - x[..., 0]
"""
PENDULUM_YAML = """\
scenario: pendulum:SCENARIO
dt: 0.01
steps: 60
pendulum: {theta_max: 0.5}
adaptation: {method: rfggd, mode: offline, iterations: 2}
"""


def user_project(tmp_path: Path, value: str = WITH_VALUE, imports: str = "") -> Path:
    """tmp_path/project/pendulum.py (``value``: its barrier's value method; ``imports``: lines
    added to its imports) and pendulum.yaml naming it; tmp_path/elsewhere, the directory the
    commands run from (neither is on the Python path)."""
    project = tmp_path / "project"
    project.mkdir()
    (tmp_path / "elsewhere").mkdir()
    code = PENDULUM.replace("VALUE\n", value).replace("import numpy as np\n",
                                                      f"import numpy as np\n{imports}")  # fmt: skip
    (project / "pendulum.py").write_text(code)
    (project / "pendulum.yaml").write_text(PENDULUM_YAML)
    return project / "pendulum.yaml"


def from_elsewhere(tmp_path: Path, *args: str | Path) -> subprocess.CompletedProcess:
    res = subprocess.run(
        [RFGGD, *map(str, args)], cwd=tmp_path / "elsewhere", capture_output=True, text=True,
        timeout=60, env=checkout_env(),
    )  # fmt: skip
    assert "Traceback" not in res.stderr
    return res


def test_a_module_beside_its_config_is_found_from_another_directory(tmp_path: Path) -> None:
    """It was looked for in the working directory only: `pendulum: unknown key` came first."""
    config = user_project(tmp_path)
    res = from_elsewhere(tmp_path, "validate", config, "-q")
    assert (res.returncode, res.stderr) == (0, "")
    res = from_elsewhere(tmp_path, "run", config, "--out", tmp_path / "run", "-q")
    assert res.returncode == 0, res.stderr
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["param_names"] == ["p1", "p2"]
    assert "h" in read_csv(tmp_path / "run" / "trajectory.csv")


def test_a_module_found_nowhere_is_one_line_naming_where_it_was_looked_for(tmp_path: Path) -> None:
    config = user_project(tmp_path)
    (config.parent / "pendulum.py").unlink()
    res = from_elsewhere(tmp_path, "validate", config)
    project, elsewhere = (tmp_path / "project").resolve(), (tmp_path / "elsewhere").resolve()
    assert res.returncode == 2
    assert res.stderr == (
        f"error: scenario: cannot import 'pendulum' (searched: {project}, {elsewhere}, then "
        "the Python path)\n"
    )


def test_a_module_whose_own_import_fails_says_so(tmp_path: Path) -> None:
    config = user_project(tmp_path, imports="import no_such_dependency\n")
    res = from_elsewhere(tmp_path, "validate", config)
    assert res.returncode == 2
    assert res.stderr == (
        "error: scenario: importing 'pendulum' failed: ModuleNotFoundError: No module named "
        "'no_such_dependency'\n"
    )


FORGOTTEN = (
    "error: scenario pendulum: value() of barrier 'h' failed: TypeError: 'NoneType' object is "
    "not subscriptable (the inherited value() calls value_and_grads(t, x) without θ; a "
    "high-order barrier defines value(t, x), returning h itself)\n"
)


def test_a_forgotten_value_method_stops_validate_and_run_at_once_naming_it(tmp_path) -> None:
    """It used to pass validate and fail with a bare TypeError (exit 1) after the whole
    adaptation, while the trajectory was written."""
    config = user_project(tmp_path, value="")
    res = from_elsewhere(tmp_path, "validate", config)
    assert (res.returncode, res.stdout, res.stderr) == (2, "", FORGOTTEN)
    for command in ("run", "sweep", "compare"):
        extra = {"sweep": ["--set", "sweep.axes={p1: {values: [1, 2]}}"],
                 "compare": ["--methods", "rfggd"]}.get(command, [])  # fmt: skip
        out = tmp_path / command
        res = from_elsewhere(tmp_path, command, config, *extra, "--out", out)
        assert (res.returncode, res.stderr) == (2, FORGOTTEN), command
        assert not out.exists()  # refused before the directory was prepared


def test_a_value_method_that_returns_nothing_is_named_with_the_shape_it_owes(tmp_path) -> None:
    no_return = "\n    def value(self, t, x):\n        h = self.theta_max - x[..., 0]\n"
    config = user_project(tmp_path, value=no_return)
    res = from_elsewhere(tmp_path, "validate", config)
    assert (res.returncode, res.stderr) == (2, (
        "error: scenario pendulum: value() of barrier 'h' returned None, expected an array of "
        "shape (2,), one value per row of x (2 states)\n"
    ))  # fmt: skip


def test_load_config_from_python_finds_the_module_beside_the_file(tmp_path: Path) -> None:
    """The Python API's load_config looks beside the file too, like the CLI (in a fresh
    interpreter started elsewhere, so that no earlier import helps)."""
    config = user_project(tmp_path)
    code = (
        "import sys; from rfggd_cli import load_config; "
        "c = load_config(sys.argv[1]); print(c.scenario, list(c.controller.params))"
    )
    res = subprocess.run(
        [sys.executable, "-c", code, str(config)], cwd=tmp_path / "elsewhere",
        capture_output=True, text=True, timeout=60, env=checkout_env(),
    )  # fmt: skip
    assert (res.returncode, res.stderr) == (0, ""), res.stderr
    assert res.stdout == "pendulum:SCENARIO ['p1', 'p2']\n"
