"""The CLI's input handling: help, version, validation, exit codes, one-line errors.

The numerical commands are exercised here with stand-in library modules (installed in
``sys.modules``), so these tests check the CLI's wiring, not the numerics.
"""

from __future__ import annotations

import sys
import types
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from rfggd_cli.artifacts import is_complete, write_json_atomic
from rfggd_cli.cli import app, parse_horizons
from rfggd_cli.errors import ConfigError, SolverError

runner = CliRunner()

CAR = """\
scenario: car
dt: 0.01
steps: 150
car: {x0: 0.5, c: 0.3}
controller:
  params: {a: 3.0, b: 1.0}
adaptation: {method: rfggd, iterations: 20}
"""
SWEEP = (
    CAR
    + """\
sweep:
  axes:
    a: {start: 0.1, stop: 5.0, num: 3}
    b: {start: 0.1, stop: 5.0, num: 2}
"""
)


def write(tmp_path: Path, text: str, name: str = "car.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def invoke(*args: Any) -> Any:
    return runner.invoke(app, [str(a) for a in args])


def assert_bad_input(result: Any, *words: str) -> None:
    """Exit 2, every word in stderr, each error on one line, no traceback."""
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    for word in words:
        assert word in result.stderr, (word, result.stderr)
    for line in result.stderr.splitlines():
        assert line.startswith("error: "), result.stderr


# -- help, version, scenarios ------------------------------------------------------------------


def test_version() -> None:
    result = invoke("--version")
    assert result.exit_code == 0
    assert result.stdout.startswith("rfggd ") and result.stdout.split()[1][0].isdigit()


@pytest.mark.parametrize("args", [["-h"], ["--help"], []])
def test_help(args: list[str]) -> None:
    result = runner.invoke(app, args)
    assert result.exit_code in (0, 2)  # no args: Click shows the help with exit code 2
    for command in ("run", "sweep", "compare", "plot", "validate", "scenarios"):
        assert command in result.output


@pytest.mark.parametrize("command", ["run", "sweep", "compare", "plot", "validate"])
def test_command_help(command: str) -> None:
    result = invoke(command, "-h")
    assert result.exit_code == 0
    assert "--debug" in result.stdout and "--quiet" in result.stdout


def test_scenarios_lists_both() -> None:
    result = invoke("scenarios")
    assert result.exit_code == 0
    for word in ("car", "leader_follower", "a*=3", "alpha1*=0.15"):
        assert word in result.stdout
    quiet = invoke("scenarios", "--quiet")
    assert quiet.stdout.split() == ["car", "leader_follower"]


# -- validate ---------------------------------------------------------------------------------


def test_validate_prints_resolved_yaml(tmp_path: Path) -> None:
    result = invoke("validate", write(tmp_path, "scenario: car\ndt: 0.01\nsteps: 150\n"))
    assert result.exit_code == 0, result.output
    assert "scenario: car" in result.stdout
    resolved = yaml.safe_load(result.stdout)
    assert resolved["car"] == {"x0": 0.5, "c": 0.3}
    assert resolved["controller"]["params"] == {"a": 3.0, "b": 1.0}


def test_validate_quiet_prints_nothing(tmp_path: Path) -> None:
    result = invoke("validate", write(tmp_path, CAR), "--quiet")
    assert result.exit_code == 0 and result.output == ""


def test_validate_applies_overrides(tmp_path: Path) -> None:
    result = invoke("validate", write(tmp_path, CAR), "--set", "car.x0=0.1", "--set", "seed=3")
    assert result.exit_code == 0
    resolved = yaml.safe_load(result.stdout)
    assert resolved["car"]["x0"] == 0.1 and resolved["seed"] == 3


@pytest.mark.parametrize(
    ("text", "words"),
    [
        (CAR.replace("controller:", "controler:"), ["controler: unknown key", "`controller`"]),
        (CAR.replace("{x0: 0.5", "{x00: 0.5"), ["car.x00: unknown key"]),
        (CAR.replace("params:", "parms:"), ["controller.parms: unknown key"]),
        (CAR.replace("dt: 0.01", "dt: .nan"), ["dt: must be a finite number"]),
        (CAR.replace("dt: 0.01", "dt: -1"), ["dt: must be > 0"]),
        (CAR.replace("steps: 150", "steps: 0"), ["steps: must be >= 1"]),
        (CAR.replace("a: 3.0", "a: 300.0"), ["controller.params.a: a·dt = 3 exceeds 1"]),
        (CAR.replace("scenario: car", "scenario: truck"), ["scenario: unknown scenario"]),
        (CAR + "leader_follower: {}\n", ["leader_follower: block for scenario"]),
        (CAR + "sweep: {axes: {car.x00: {values: [1]}}}\n", ["sweep.axes.car.x00:"]),
        (CAR + "sweep: {axes: {a: {start: 0, stop: 1, num: 0}}}\n", ["sweep.axes.a.num:"]),
        ("scenario: car\ndt: 0.01\n  steps: [1\n", ["not valid YAML (line 3"]),
        ("- scenario\n- car\n", ["top level must be a mapping"]),
    ],
)
def test_validate_bad_configs(tmp_path: Path, text: str, words: list[str]) -> None:
    assert_bad_input(invoke("validate", write(tmp_path, text)), *words)


def test_missing_config_file(tmp_path: Path) -> None:
    missing = tmp_path / "nope.yaml"
    for command in (["validate"], ["run"], ["sweep"], ["compare", "--horizons", "0"]):
        result = invoke(*command, missing)
        assert_bad_input(result, f"{missing}: file not found")
        assert len(result.stderr.splitlines()) == 1


def test_set_negative_param(tmp_path: Path) -> None:
    result = invoke("validate", write(tmp_path, CAR), "--set", "controller.params.a=-1")
    assert_bad_input(result, "controller.params.a")


@pytest.mark.parametrize("override", ["car.x0", "dt.x=1", "..=1"])
def test_malformed_set(tmp_path: Path, override: str) -> None:
    assert_bad_input(
        invoke("validate", write(tmp_path, CAR), f"--set={override}"), f"--set {override}:"
    )


def test_debug_shows_the_exception(tmp_path: Path) -> None:
    result = runner.invoke(app, ["validate", str(tmp_path / "nope.yaml"), "--debug"])
    assert isinstance(result.exception, ConfigError)


# -- stand-ins for the library modules ---------------------------------------------------------


class FakeResult:
    def summary_lines(self) -> list[str]:
        return ["time to infeasibility: 91 -> 142 steps"]


@pytest.fixture
def calls(monkeypatch: pytest.MonkeyPatch) -> list[tuple[str, Any, dict[str, Any]]]:
    """Install stand-in rfggd_cli.experiment/sweep/compare/plots modules recording calls."""
    record: list[tuple[str, Any, dict[str, Any]]] = []

    def recorder(name: str) -> Any:
        def call(config: Any, **kwargs: Any) -> Any:
            record.append((name, config, kwargs))
            behaviour = kwargs.get("out_dir") and (kwargs["out_dir"] / "BEHAVIOUR")
            if behaviour and behaviour.exists():
                raise {
                    "interrupt": KeyboardInterrupt(),
                    "solver": SolverError("QP blew up"),
                    "bug": ZeroDivisionError("division by zero"),
                }[behaviour.read_text()]
            if kwargs.get("out_dir") is not None:
                write_json_atomic(kwargs["out_dir"] / "metrics.json", {"wall_seconds": 0.0})
            return FakeResult()

        return call

    def redraw(run_dir: Path) -> list[Path]:
        record.append(("redraw", run_dir, {}))
        return [run_dir / "heatmap.png"]

    for module, attr, func in (
        ("experiment", "run_experiment", recorder("run")),
        ("sweep", "run_sweep", recorder("sweep")),
        ("compare", "run_compare", recorder("compare")),
        ("plots", "redraw", redraw),
    ):
        fake = types.ModuleType(f"rfggd_cli.{module}")
        setattr(fake, attr, func)
        monkeypatch.setitem(sys.modules, f"rfggd_cli.{module}", fake)
    return record


def test_run_calls_run_experiment(tmp_path: Path, calls: list) -> None:
    out = tmp_path / "out"
    result = invoke("run", write(tmp_path, CAR), "--out", out, "--set", "car.x0=0.1")
    assert result.exit_code == 0, result.output
    ((name, config, kwargs),) = calls
    assert name == "run" and config.car.x0 == 0.1
    assert kwargs == {"out_dir": out, "progress": True}
    assert "91 -> 142" in result.stdout and str(out) in result.stdout
    again = invoke("run", write(tmp_path, CAR), "--out", out)
    assert_bad_input(again, "already holds a run", "--overwrite")
    quiet = invoke("run", write(tmp_path, CAR), "--out", out, "--overwrite", "-q")
    assert quiet.exit_code == 0 and quiet.output == ""
    assert calls[-1][2]["progress"] is False


def test_run_default_output_dir(
    tmp_path: Path, calls: list, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    result = invoke("run", write(tmp_path, CAR))
    assert result.exit_code == 0, result.output
    out = calls[0][2]["out_dir"]
    assert out.parent == Path("runs") and out.name.startswith("car-run-")


def test_bad_config_fails_before_any_work(tmp_path: Path, calls: list) -> None:
    out = tmp_path / "out"
    result = invoke("run", write(tmp_path, CAR.replace("a: 3.0", "a: -3.0")), "--out", out)
    assert_bad_input(result, "controller.params.a")
    assert calls == [] and not out.exists()


def test_sweep_without_sweep_block(tmp_path: Path, calls: list) -> None:
    out = tmp_path / "out"
    result = invoke("sweep", write(tmp_path, CAR), "--out", out)
    assert_bad_input(result, "sweep: the config has no sweep block")
    assert calls == [] and not out.exists()


def test_sweep_passes_cluster_options(tmp_path: Path, calls: list) -> None:
    config = write(tmp_path, SWEEP + "  workers: 2\n")
    result = invoke("sweep", config, "--out", tmp_path / "s1", "--scheduler", "tcp://h:8786")
    assert result.exit_code == 0, result.output
    _, swept, kwargs = calls[-1]
    assert kwargs["scheduler"] == "tcp://h:8786" and kwargs["workers"] is None
    assert swept.sweep.scheduler == "tcp://h:8786" and swept.sweep.workers is None
    assert kwargs["resume"] is False and kwargs["out_dir"] == tmp_path / "s1"
    result = invoke("sweep", config, "--out", tmp_path / "s2")
    assert result.exit_code == 0 and calls[-1][2]["workers"] == 2


def test_sweep_option_errors(tmp_path: Path, calls: list) -> None:
    config = write(tmp_path, SWEEP)
    assert_bad_input(
        invoke("sweep", config, "--scheduler", "nonsense", "--out", tmp_path / "o"),
        "--scheduler: expected a Dask scheduler address",
    )
    assert_bad_input(
        invoke("sweep", config, "--scheduler", "tcp://h:1", "--workers", "2"), "exclude each other"
    )
    assert_bad_input(invoke("sweep", config, "--resume"), "--resume: give --out DIR")
    assert invoke("sweep", config, "--workers", "0").exit_code == 2
    assert calls == []


def test_sweep_resume_after_interrupt(tmp_path: Path, calls: list) -> None:
    config, out = write(tmp_path, SWEEP), tmp_path / "sweep"
    out.mkdir()
    (out / "BEHAVIOUR").write_text("interrupt")
    result = invoke("sweep", config, "--out", out, "--overwrite")
    assert result.exit_code == 130
    assert f"interrupted: {out} marked incomplete" in result.stderr
    assert (out / "INTERRUPTED").exists() and not is_complete(out)
    (out / "BEHAVIOUR").unlink()
    assert_bad_input(invoke("sweep", config, "--out", out), "already holds a run")
    result = invoke("sweep", config, "--out", out, "--resume")
    assert result.exit_code == 0, result.output
    assert calls[-1][2]["resume"] is True and is_complete(out)


@pytest.mark.parametrize(
    ("behaviour", "words"),
    [
        ("solver", ["error: QP blew up"]),
        ("bug", ["error: ZeroDivisionError: division by zero", "--debug"]),
    ],
)
def test_other_errors_exit_1_on_one_line(
    tmp_path: Path, calls: list, behaviour: str, words: list[str]
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "BEHAVIOUR").write_text(behaviour)
    result = invoke("run", write(tmp_path, CAR), "--out", out, "--overwrite")
    assert result.exit_code == 1
    assert "Traceback" not in result.output and len(result.stderr.splitlines()) == 1
    for word in words:
        assert word in result.stderr
    debug = runner.invoke(
        app, ["run", str(write(tmp_path, CAR)), "--out", str(out), "--overwrite", "--debug"]
    )
    assert debug.exit_code == 1 and debug.exception is not None


def test_compare_parses_horizons(tmp_path: Path, calls: list) -> None:
    result = invoke(
        "compare", write(tmp_path, CAR), "--horizons", "0, 1,5", "--out", tmp_path / "c"
    )
    assert result.exit_code == 0, result.output
    assert calls[-1][0] == "compare" and calls[-1][2]["horizons"] == [0, 1, 5]


@pytest.mark.parametrize("horizons", ["", "1,x", "-1", "1,,2", "1.5", "3,3"])
def test_compare_bad_horizons(tmp_path: Path, calls: list, horizons: str) -> None:
    result = invoke("compare", write(tmp_path, CAR), "--horizons", horizons)
    assert_bad_input(result, "--horizons:")
    assert calls == []


def test_parse_horizons() -> None:
    assert parse_horizons("0,1,5,10,20,30") == [0, 1, 5, 10, 20, 30]
    with pytest.raises(ConfigError):
        parse_horizons(" , ")


def test_plot(tmp_path: Path, calls: list) -> None:
    result = invoke("plot", tmp_path)
    assert result.exit_code == 0 and f"wrote {tmp_path / 'heatmap.png'}" in result.stdout
    assert_bad_input(invoke("plot", tmp_path / "missing"), "no such directory")
    assert_bad_input(invoke("plot", write(tmp_path, CAR)), "not a directory")


def test_unwritable_output_dir(tmp_path: Path, calls: list) -> None:
    (tmp_path / "file.txt").write_text("x")
    result = invoke("run", write(tmp_path, CAR), "--out", tmp_path / "file.txt" / "sub")
    assert_bad_input(result, "cannot write here")
    assert calls == []


# -- fuzz: random documents and overrides never crash the CLI -----------------------------------

KEYS = [
    "scenario",
    "dt",
    "steps",
    "seed",
    "car",
    "leader_follower",
    "controller",
    "params",
    "backend",
    "adaptation",
    "method",
    "variant",
    "iterations",
    "horizon",
    "trust_radius",
    "sweep",
    "axes",
    "start",
    "stop",
    "num",
    "scale",
    "values",
    "max_cells",
    "scheduler",
    "workers",
    "x0",
    "c",
    "a",
    "b",
    "k",
    "alpha1",
    "fov_deg",
    "s_min",
    "s_max",
    "input_bounds",
    "v",
    "omega",
    "follower_start",
    "car.x0",
    "adaptation.horizon",
]
SCALARS = (
    st.none()
    | st.booleans()
    | st.integers(-(10**20), 10**20)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.sampled_from(
        [
            "car",
            "leader_follower",
            "rfggd",
            "log",
            "fast",
            "tcp://h:1",
            "0.01",
            "1e-3",
            ".nan",
            "[1",
            "{a: 1}",
            "",
        ]
    )
    | st.text(max_size=12)
)
KEY_NAMES = st.sampled_from(KEYS) | st.text(max_size=8)
DOCUMENTS = st.recursive(
    SCALARS,
    lambda children: (
        st.lists(children, max_size=4) | st.dictionaries(KEY_NAMES, children, max_size=5)
    ),
    max_leaves=25,
)
BASE = {"scenario": "car", "dt": 0.01, "steps": 150}
TOP = (
    st.dictionaries(KEY_NAMES, DOCUMENTS, max_size=8)
    | st.builds(lambda extra: {**BASE, **extra}, st.dictionaries(KEY_NAMES, DOCUMENTS, max_size=4))
    | DOCUMENTS
)
PATHS = st.lists(st.sampled_from(KEYS) | st.text(max_size=4), min_size=0, max_size=4).map(".".join)
OVERRIDES = st.lists(
    st.builds(
        lambda key, value: f"{key}={value}",
        PATHS,
        st.sampled_from(
            [
                "1",
                "-1",
                "0.5",
                "1e9",
                ".nan",
                "[1, 2]",
                "{start: 0}",
                "car",
                "",
                "null",
                "[",
                "true",
            ]
        )
        | st.text(max_size=8),
    )
    | st.text(max_size=10),
    max_size=3,
)


@settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(document=TOP, overrides=OVERRIDES)
def test_fuzz_validate_never_crashes(tmp_path: Path, document: Any, overrides: list[str]) -> None:
    path = tmp_path / "fuzz.yaml"
    path.write_text(yaml.safe_dump(document, allow_unicode=True), encoding="utf-8")
    args = ["validate", str(path), *(f"--set={override}" for override in overrides)]
    result = runner.invoke(app, args)
    assert result.exit_code in (0, 2), (result.output, result.exception)
    assert "Traceback" not in result.output
    if result.exit_code == 2 and result.stderr:
        assert all(line.startswith("error: ") for line in result.stderr.splitlines())
