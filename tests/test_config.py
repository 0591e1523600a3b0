"""Config models, YAML loading, --set overrides and their error messages."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from rfggd_cli.config import (
    AxisSpec,
    ExperimentConfig,
    apply_overrides,
    axis_target,
    cell_config,
    config_to_dict,
    dump_config_yaml,
    load_config,
    parse_config,
)
from rfggd_cli.config.registry import find_scenario
from rfggd_cli.errors import ConfigError

CAR_YAML = """\
scenario: car            # registry name; `rfggd scenarios` lists them
dt: 0.01                 # s
steps: 150               # rollout length
car: {x0: 0.5, c: 0.3}   # scenario block, named after the scenario
controller:
  params: {a: 3.0, b: 1.0}          # class-K rates, 1/s
adaptation: {method: rfggd, iterations: 20}
sweep:
  axes:
    a: {start: 0.1, stop: 5.0, num: 50}
    b: {start: 0.1, stop: 5.0, num: 50}
"""

MINIMAL = {"scenario": "car", "dt": 0.01, "steps": 150}


def write(tmp_path: Path, text: str, name: str = "config.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def problems_of(data: dict, overrides: tuple[str, ...] = ()) -> list[str]:
    with pytest.raises(ConfigError) as info:
        parse_config(data, overrides)
    assert info.value.problems, "a ConfigError must carry at least one problem"
    for line in info.value.problems:
        assert "\n" not in line
    return info.value.problems


def assert_problem(problems: list[str], key: str, *words: str) -> None:
    """Some problem starts with ``key:`` and contains every word."""
    matching = [p for p in problems if p.startswith(f"{key}:")]
    assert matching, f"no problem for {key!r} in {problems}"
    assert any(all(w in p for w in words) for p in matching), (key, words, problems)


# -- the documented example ------------------------------------------------------------------


def test_design_example_parses(tmp_path: Path) -> None:
    config = load_config(write(tmp_path, CAR_YAML))
    assert config.scenario == "car"
    assert config.dt == 0.01 and config.steps == 150
    assert (config.block.x0, config.block.c) == (0.5, 0.3)
    assert config.controller.params == {"a": 3.0, "b": 1.0}
    assert config.adaptation.method == "rfggd" and config.adaptation.iterations == 20
    assert config.sweep is not None
    assert list(config.sweep.axes) == ["a", "b"]
    assert config.sweep.grid_shape() == (50, 50)
    assert config.sweep.n_cells() == 2500
    assert type(config.block).__name__ == "CarConfig"


def test_defaults_are_filled() -> None:
    config = parse_config(MINIMAL)
    assert (config.block.x0, config.block.c) == (0.5, 0.3)
    assert config.controller.params == find_scenario("car").params
    assert config.controller.backend == "fast"
    assert config.adaptation.method == "none" and config.adaptation.horizon == 0
    assert config.seed == 0 and config.sweep is None


def test_missing_params_filled_in_schema_order() -> None:
    config = parse_config({**MINIMAL, "controller": {"params": {"b": 2}}})
    assert list(config.controller.params.items()) == [("a", 3.0), ("b", 2.0)]


def test_leader_follower_defaults() -> None:
    config = parse_config({"scenario": "leader_follower", "dt": 0.01, "steps": 1000})
    block = config.block
    assert type(block).__name__ == "LeaderFollowerConfig"
    assert block.follower_start == (0.0, 0.2, 0.0) and block.leader_start == (1.0, 0.0)
    assert (block.fov_deg, block.s_min, block.s_max) == (60.0, 0.3, 3.0)
    assert (block.slack_weight, block.reward_rho) == (100.0, 10.0)
    assert config.controller.params == {"k": 0.1, "alpha1": 0.15, "alpha2": 0.15, "alpha3": 0.15}
    assert config_to_dict(config)["leader_follower"]["fov_deg"] == 60.0


def test_yaml12_floats_and_bom(tmp_path: Path) -> None:
    path = tmp_path / "c.yaml"
    path.write_bytes("\ufeffscenario: car\ndt: 1e-2\nsteps: 10\n".encode())
    assert load_config(path).dt == 0.01


# -- unknown keys, types, values -------------------------------------------------------------


@pytest.mark.parametrize(
    ("data", "key", "hint"),
    [
        ({**MINIMAL, "controler": {"params": {}}}, "controler", "`controller`"),
        ({**MINIMAL, "controller": {"parms": {"a": 1}}}, "controller.parms", "`params`"),
        ({**MINIMAL, "car": {"x00": 0.1}}, "car.x00", "`x0`"),
        (
            {**MINIMAL, "sweep": {"axes": {"a": {"strat": 0, "stop": 1, "num": 2}}}},
            "sweep.axes.a.strat",
            "`start`",
        ),
    ],
)
def test_unknown_keys_give_dotted_path(data: dict, key: str, hint: str) -> None:
    assert_problem(problems_of(data), key, "unknown key", hint)


@pytest.mark.parametrize(
    ("data", "key", "words"),
    [
        ({**MINIMAL, "dt": "fast"}, "dt", ("expected a number", "'fast'")),
        ({**MINIMAL, "steps": 1.5}, "steps", ("expected an integer",)),
        ({**MINIMAL, "steps": True}, "steps", ("expected an integer",)),
        ({**MINIMAL, "car": 5}, "car", ("expected a mapping",)),
        ({**MINIMAL, "scenario": 3}, "scenario", ("expected a string",)),
        (
            {**MINIMAL, "controller": {"params": {"a": "x"}}},
            "controller.params.a",
            ("expected a number",),
        ),
        (
            {**MINIMAL, "controller": {"backend": "gpu"}},
            "controller.backend",
            ("'fast' or 'clarabel'", "'gpu'"),
        ),
        ({**MINIMAL, "adaptation": {"variant": "magic"}}, "adaptation.variant", ("'paper'",)),
    ],
)
def test_wrong_types(data: dict, key: str, words: tuple[str, ...]) -> None:
    assert_problem(problems_of(data), key, *words)


@pytest.mark.parametrize("text", [".nan", ".inf", "-.inf"])
def test_nan_and_inf_rejected(tmp_path: Path, text: str) -> None:
    yaml_text = f"scenario: car\ndt: 0.01\nsteps: 10\ncar: {{x0: {text}}}\n"
    with pytest.raises(ConfigError) as info:
        load_config(write(tmp_path, yaml_text))
    assert_problem(info.value.problems, "car.x0", "finite")


def test_nan_in_params_and_sweep_values(tmp_path: Path) -> None:
    yaml_text = (
        "scenario: car\ndt: 0.01\nsteps: 10\ncontroller: {params: {a: .nan}}\n"
        "sweep: {axes: {b: {values: [1.0, .inf]}}}\n"
    )
    with pytest.raises(ConfigError) as info:
        load_config(write(tmp_path, yaml_text))
    assert_problem(info.value.problems, "controller.params.a", "finite")
    assert_problem(info.value.problems, "sweep.axes.b.values.1", "finite")


@pytest.mark.parametrize("dt", [0, -0.01])
def test_dt_must_be_positive(dt: float) -> None:
    assert_problem(problems_of({**MINIMAL, "dt": dt}), "dt", "> 0")


def test_steps_zero_and_too_many() -> None:
    assert_problem(problems_of({**MINIMAL, "steps": 0}), "steps", ">= 1")
    assert_problem(problems_of({**MINIMAL, "steps": 10**8}), "steps", "<= 10000000")


def test_missing_required_keys() -> None:
    problems = problems_of({"scenario": "car"})
    assert_problem(problems, "dt", "required")
    assert_problem(problems, "steps", "required")


def test_all_field_problems_reported_together() -> None:
    data = {
        **MINIMAL,
        "dt": -1,
        "steps": 0,
        "car": {"c": 2.0},
        "controller": {"params": {"a": -1, "zz": 1}},
    }
    problems = problems_of(data)
    for key in ("dt", "steps", "car.c", "controller.params.a", "controller.params.zz"):
        assert_problem(problems, key)


def test_car_c_must_be_below_one() -> None:
    assert_problem(problems_of({**MINIMAL, "car": {"c": 1.0}}), "car.c", "< 1", "slower")


def test_leader_follower_block_checks() -> None:
    base = {"scenario": "leader_follower", "dt": 0.01, "steps": 10}
    assert_problem(
        problems_of({**base, "leader_follower": {"fov_deg": 360}}),
        "leader_follower.fov_deg",
        "< 360",
    )
    assert_problem(
        problems_of({**base, "leader_follower": {"s_min": 3.0, "s_max": 1.0}}),
        "leader_follower",
        "s_min < s_max",
    )
    bad_bounds = {"input_bounds": {"v": [1.0, -1.0]}}
    assert_problem(
        problems_of({**base, "controller": bad_bounds}),
        "controller.input_bounds",
        "lo < hi",
    )
    # the old place of the bounds says where they moved
    assert_problem(
        problems_of({**base, "leader_follower": bad_bounds}),
        "leader_follower.input_bounds",
        "moved to `controller.input_bounds`",
    )
    assert_problem(
        problems_of({**base, "controller": {"input_bounds": {"w": [-1, 1]}}}),
        "controller.input_bounds.w",
        "not an input of scenario leader_follower",
        "(expected v, omega)",
    )
    assert_problem(
        problems_of({**base, "leader_follower": {"follower_start": [0, 1]}}),
        "leader_follower.follower_start",
    )


def test_adaptation_checks() -> None:
    assert_problem(
        problems_of({**MINIMAL, "adaptation": {"shrink": 1.0}}), "adaptation.shrink", "< 1"
    )
    assert_problem(problems_of({**MINIMAL, "adaptation": {"grow": 1.0}}), "adaptation.grow")
    assert_problem(
        problems_of({**MINIMAL, "adaptation": {"horizon": -1}}), "adaptation.horizon", ">= 0"
    )
    assert_problem(
        problems_of({**MINIMAL, "adaptation": {"trust_radius_max": 1.0}}),
        "adaptation",
        "trust_radius <= trust_radius_max",
    )


# -- scenario and parameter rules --------------------------------------------------------------


def test_rate_param_times_dt_above_one() -> None:
    problems = problems_of({**MINIMAL, "controller": {"params": {"a": 150.0}}})
    assert problems == [
        "controller.params.a: a·dt = 1.5 exceeds 1 (the class-K safe range is 0 <= a <= 1/dt = 100)"
    ]


def test_rate_param_at_the_boundary_is_accepted() -> None:
    config = parse_config({**MINIMAL, "controller": {"params": {"a": 100.0, "b": 0.0}}})
    assert config.controller.params["a"] == 100.0


def test_negative_param() -> None:
    assert_problem(
        problems_of({**MINIMAL, "controller": {"params": {"b": -0.5}}}),
        "controller.params.b",
        ">= 0",
        "-0.5",
    )


def test_unknown_param_name() -> None:
    problems = problems_of({**MINIMAL, "controller": {"params": {"alpha1": 1.0}}})
    assert_problem(problems, "controller.params.alpha1", "scenario car", "a, b")


def test_unknown_scenario_lists_known_names() -> None:
    problems = problems_of({**MINIMAL, "scenario": "cart"})
    assert_problem(problems, "scenario", "'cart'", "`car`", "car, leader_follower")


def test_unknown_scenario_reported_with_field_errors() -> None:
    problems = problems_of({**MINIMAL, "scenario": "cart", "dt": -1})
    assert_problem(problems, "scenario", "unknown scenario")
    assert_problem(problems, "dt")


def test_block_for_another_scenario() -> None:
    problems = problems_of({**MINIMAL, "leader_follower": {"s_min": 0.2}})
    assert_problem(problems, "leader_follower", "scenario is `car`")


def test_direct_construction_validates_too() -> None:
    with pytest.raises(ConfigError):
        ExperimentConfig(
            scenario="car", dt=0.01, steps=10, car=None, controller={"params": {"q": 1.0}}
        )


# -- overrides ---------------------------------------------------------------------------------


def test_overrides_nested_and_typed() -> None:
    config = parse_config(
        MINIMAL,
        ["car.x0=0.1", "controller.params.a=3", "seed=7", "adaptation.method=rfggd", "dt=1e-2"],
    )
    assert config.block.x0 == 0.1
    assert config.controller.params["a"] == 3.0
    assert config.seed == 7 and config.adaptation.method == "rfggd" and config.dt == 0.01


def test_override_creates_new_blocks() -> None:
    config = parse_config(
        MINIMAL, ["sweep.axes.a.start=0.1", "sweep.axes.a.stop=2", "sweep.axes.a.num=5"]
    )
    assert config.sweep is not None and config.sweep.axes["a"].points()[-1] == 2.0


def test_override_yaml_values() -> None:
    data = apply_overrides({"a": 1}, ["b.c=[1, 2.5]", "d={x: true}", "e=", "f=x=y"])
    assert data == {"a": 1, "b": {"c": [1, 2.5]}, "d": {"x": True}, "e": None, "f": "x=y"}


def test_override_does_not_mutate_input() -> None:
    data = {"car": {"x0": 0.5}}
    apply_overrides(data, ["car.x0=0.1"])
    assert data == {"car": {"x0": 0.5}}


def test_override_dotted_axis_name() -> None:
    config = parse_config(MINIMAL, ["sweep.axes.car.x0.values=[0.1, 0.5]"])
    assert config.sweep is not None and list(config.sweep.axes) == ["car.x0"]


def test_override_list_index() -> None:
    data = apply_overrides({"lf": {"start": [0.0, 0.2, 0.0]}}, ["lf.start.1=0.5"])
    assert data["lf"]["start"] == [0.0, 0.5, 0.0]


@pytest.mark.parametrize(
    "override", ["car.x0", "=1", "car..x0=1", ".car=1", "car.=1", "dt.x=1", "steps=[1"]
)
def test_malformed_override_names_it(override: str) -> None:
    problems = problems_of(MINIMAL, (override,))
    assert len(problems) == 1 and problems[0].startswith(f"--set {override}:"), problems


def test_override_with_invalid_value_reports_the_key() -> None:
    assert_problem(problems_of(MINIMAL, ("controller.params.a=-1",)), "controller.params.a")


# -- sweeps ------------------------------------------------------------------------------------


def test_axis_points() -> None:
    assert AxisSpec(start=0, stop=1, num=5).points() == [0.0, 0.25, 0.5, 0.75, 1.0]
    log = AxisSpec(start=0.1, stop=10.0, num=3, scale="log").points()
    assert log[0] == pytest.approx(0.1) and log[1] == pytest.approx(1.0)
    assert log[2] == pytest.approx(10.0)
    assert AxisSpec(values=[3, 1, 2]).points() == [3.0, 1.0, 2.0]
    assert AxisSpec(start=2, stop=5, num=1).points() == [2.0]


def test_axis_form_errors() -> None:
    def axis_problems(axis: dict) -> list[str]:
        return problems_of({**MINIMAL, "sweep": {"axes": {"a": axis}}})

    assert_problem(axis_problems({"num": 0, "start": 0, "stop": 1}), "sweep.axes.a.num", ">= 1")
    assert_problem(axis_problems({"start": 0, "stop": 1}), "sweep.axes.a", "`num`")
    assert_problem(axis_problems({"values": [1], "num": 2}), "sweep.axes.a", "either")
    assert_problem(
        axis_problems({"start": 0, "stop": 1, "num": 3, "scale": "log"}),
        "sweep.axes.a",
        "log",
        "> 0",
    )
    assert_problem(axis_problems({"values": []}), "sweep.axes.a.values", "at least 1")
    assert_problem(problems_of({**MINIMAL, "sweep": {"axes": {}}}), "sweep.axes", "at least 1")


def test_grid_order_and_shape() -> None:
    config = parse_config(
        {
            **MINIMAL,
            "sweep": {"axes": {"b": {"values": [1, 2, 3]}, "a": {"start": 1, "stop": 2, "num": 2}}},
        }
    )
    assert config.sweep is not None
    assert list(config.sweep.axes) == ["b", "a"] and config.sweep.grid_shape() == (3, 2)


def test_sweep_over_dotted_path() -> None:
    config = parse_config(
        {
            **MINIMAL,
            "sweep": {
                "axes": {
                    "car.x0": {"values": [0.1, 0.5]},
                    "adaptation.horizon": {"start": 0, "stop": 30, "num": 4},
                }
            },
        }
    )
    assert axis_target(config, "car.x0") == "car.x0"
    assert axis_target(config, "a") == "controller.params.a"
    cell = cell_config(config, {"car.x0": 0.1, "adaptation.horizon": 20.0})
    assert cell.block.x0 == 0.1
    assert cell.adaptation.horizon == 20 and isinstance(cell.adaptation.horizon, int)
    assert cell.sweep is None


def test_sweep_over_unknown_path() -> None:
    problems = problems_of({**MINIMAL, "sweep": {"axes": {"car.x00": {"values": [0.1]}}}})
    assert_problem(problems, "sweep.axes.car.x00", "nor a numeric config path", "`car.x0`")
    problems = problems_of({**MINIMAL, "sweep": {"axes": {"alpha1": {"values": [0.1]}}}})
    assert_problem(problems, "sweep.axes.alpha1", "scenario car")


def test_sweep_over_non_numeric_or_sweep_path() -> None:
    problems = problems_of({**MINIMAL, "sweep": {"axes": {"controller.backend": {"values": [1]}}}})
    assert_problem(problems, "sweep.axes.controller.backend", "not numeric")
    problems = problems_of({**MINIMAL, "sweep": {"axes": {"sweep.chunk_size": {"values": [1]}}}})
    assert_problem(problems, "sweep.axes.sweep.chunk_size", "sweep block")


def test_sweep_integer_field_needs_integer_points() -> None:
    axes = {"adaptation.horizon": {"start": 0, "stop": 10, "num": 4}}
    problems = problems_of({**MINIMAL, "sweep": {"axes": axes}})
    assert_problem(problems, "sweep.axes.adaptation.horizon", "integers")


def test_sweep_rate_points_respect_the_range() -> None:
    problems = problems_of(
        {**MINIMAL, "sweep": {"axes": {"a": {"start": 0, "stop": 150, "num": 4}}}}
    )
    assert_problem(problems, "sweep.axes.a", "point 150", "controller.params.a", "exceeds 1")
    problems = problems_of({**MINIMAL, "sweep": {"axes": {"b": {"values": [-1, 1]}}}})
    assert_problem(problems, "sweep.axes.b", "point -1", ">= 0")


def test_sweep_corner_of_two_axes_checked() -> None:
    axes = {"a": {"values": [10.0, 60.0]}, "dt": {"values": [0.01, 0.02]}}
    problems = problems_of({**MINIMAL, "sweep": {"axes": axes}})
    assert_problem(problems, "sweep.axes", "a=60", "dt=0.02", "exceeds 1")


def test_sweep_duplicate_target() -> None:
    axes = {"a": {"values": [1.0]}, "controller.params.a": {"values": [2.0]}}
    assert_problem(
        problems_of({**MINIMAL, "sweep": {"axes": axes}}),
        "sweep.axes.controller.params.a",
        "same value as axis `a`",
    )


def test_grid_over_max_cells_refused() -> None:
    axes = {"a": {"start": 0, "stop": 1, "num": 2000}, "b": {"start": 0, "stop": 1, "num": 1000}}
    problems = problems_of({**MINIMAL, "sweep": {"axes": axes}})
    assert_problem(
        problems,
        "sweep",
        "2,000,000 cells",
        "2000 x 1000",
        "sweep.max_cells",
        "--set sweep.max_cells=2000000",
    )
    raised = parse_config({**MINIMAL, "sweep": {"axes": axes, "max_cells": 2_000_000}})
    assert raised.sweep is not None and raised.sweep.n_cells() == 2_000_000


def test_sweep_cluster_options() -> None:
    ok = parse_config(
        {**MINIMAL, "sweep": {"axes": {"a": {"values": [1]}}, "scheduler": "tcp://10.0.0.1:8786"}}
    )
    assert ok.sweep is not None and ok.sweep.scheduler == "tcp://10.0.0.1:8786"
    assert_problem(
        problems_of(
            {**MINIMAL, "sweep": {"axes": {"a": {"values": [1]}}, "scheduler": "not an address"}}
        ),
        "sweep.scheduler",
        "tcp://host:8786",
    )
    assert_problem(
        problems_of({**MINIMAL, "sweep": {"axes": {"a": {"values": [1]}}, "workers": 0}}),
        "sweep.workers",
        ">= 1",
    )
    both = {"axes": {"a": {"values": [1]}}, "scheduler": "tcp://h:1", "workers": 2}
    assert_problem(problems_of({**MINIMAL, "sweep": both}), "sweep", "not both")


# -- round trip and dumping ----------------------------------------------------------------


def test_round_trip(tmp_path: Path) -> None:
    config = load_config(write(tmp_path, CAR_YAML), ["sweep.axes.car.x0.values=[0.1, 0.5]"])
    assert parse_config(config_to_dict(config)) == config
    lf = parse_config(
        {
            "scenario": "leader_follower",
            "dt": 0.01,
            "steps": 100,
            "controller": {"input_bounds": {"v": [-1, 1], "omega": [float("-inf"), 2]}},
        }
    )
    data = config_to_dict(lf)
    assert data["leader_follower"]["follower_start"] == [0.0, 0.2, 0.0]
    assert "car" not in data and "sweep" not in data
    assert parse_config(data) == lf


def test_dump_yaml_field_order_and_reload(tmp_path: Path) -> None:
    config = load_config(write(tmp_path, CAR_YAML))
    text = dump_config_yaml(config)
    keys = [line.split(":")[0] for line in text.splitlines() if line and line[0] != " "]
    assert keys == [
        "scenario",
        "dt",
        "steps",
        "seed",
        "car",
        "controller",
        "adaptation",
        "sweep",
        "figures",
    ]
    assert load_config(write(tmp_path, text, "resolved.yaml")) == config


# -- files -------------------------------------------------------------------------------------


def test_malformed_yaml(tmp_path: Path) -> None:
    path = write(tmp_path, "scenario: car\ndt: 0.01\n  steps: [1\n")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    (line,) = info.value.problems
    assert line.startswith(f"{path}: not valid YAML (line 3, column")


def test_duplicate_keys_rejected(tmp_path: Path) -> None:
    with pytest.raises(ConfigError) as info:
        load_config(write(tmp_path, "scenario: car\ndt: 0.01\nsteps: 1\ndt: 0.02\n"))
    assert "duplicate key 'dt'" in info.value.problems[0]


@pytest.mark.parametrize(
    ("text", "words"), [("- 1\n- 2\n", "got list"), ("", "empty"), ("car\n", "got string")]
)
def test_top_level_must_be_a_mapping(tmp_path: Path, text: str, words: str) -> None:
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert info.value.problems[0].startswith(f"{path}: top level must be a mapping")
    assert words in info.value.problems[0]


def test_missing_file_and_directory(tmp_path: Path) -> None:
    with pytest.raises(ConfigError) as info:
        load_config(tmp_path / "nope.yaml")
    assert info.value.problems == [f"{tmp_path / 'nope.yaml'}: file not found"]
    with pytest.raises(ConfigError, match="is a directory"):
        load_config(tmp_path)


def test_binary_file_and_python_tags(tmp_path: Path) -> None:
    binary = tmp_path / "b.yaml"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ConfigError, match="not UTF-8"):
        load_config(binary)
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(write(tmp_path, "scenario: !!python/object:os.system x\n"))
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(write(tmp_path, "when: 2024-13-45\n"))


def test_recursive_alias_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError):
        load_config(write(tmp_path, "scenario: car\ndt: 0.01\nsteps: 1\nx: &a [*a]\n"))


def test_rate_tolerance_keeps_linspace_endpoint() -> None:
    dt = 0.03
    config = parse_config(
        {**MINIMAL, "dt": dt, "sweep": {"axes": {"a": {"start": 0.0, "stop": 1 / dt, "num": 7}}}}
    )
    assert config.sweep is not None and math.isclose(config.sweep.axes["a"].points()[-1], 1 / dt)
