"""Config validation reports bad input and never fails inside a validator.

Bad input is a ConfigError, one ``key.path: message`` line per problem;
:func:`rfggd_cli.config.parse_config` documents the only causes of anything else. A validator
that raises instead (TypeError, ValueError, ArithmeticError, …) is a bug: its exception escapes
``parse_config`` (the CLI reports it with exit code 1, not as bad input), and these tests fail
on it. The fuzzing starts from the shipped configs (whose validators are deeper than a random
document reaches): leaves replaced by hostile values, keys dropped and added, and for the
expression systems random expressions in every expression slot and extreme constants.
Derandomised (tests/conftest.py); the ``slow`` variants draw many more examples.
"""

from __future__ import annotations

import copy
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import BaseModel, ConfigDict
from typer.testing import CliRunner

from rfggd_cli.cli import app
from rfggd_cli.config import parse_config
from rfggd_cli.config.loading import load_yaml
from rfggd_cli.config.registry import register_scenario, unregister_scenario
from rfggd_cli.errors import ConfigError
from rfggd_cli.scenarios import ScenarioSpec
from tests.paths import CONFIGS

SHIPPED = {p.stem: load_yaml(p.read_text(encoding="utf-8")) for p in sorted(CONFIGS.glob("*.yaml"))}
SYSTEMS = {name: doc for name, doc in SHIPPED.items() if doc["scenario"] == "system"}
HUGE = 10**400  # an integer beyond the float range (YAML reads it as one)


def assert_reported(document: Any, overrides: list[str] | tuple[str, ...] = ()) -> list[str]:
    """Valid, or a ConfigError of ``key.path: message`` lines; anything else escapes (a bug)."""
    try:
        parse_config(document, overrides)
    except ConfigError as exc:
        assert exc.problems
        for line in exc.problems:
            assert ": " in line and line.strip() == line and "\n" not in line, line
        return exc.problems
    return []


@pytest.mark.parametrize(
    ("config", "where", "key", "expected"),
    [
        ("leader_follower", ("sweep",), "\n", "sweep.'\\n': unknown key"),
        ("acc", ("system", "barriers", 0), "\t x", "system.barriers.0.'\\t x': unknown key"),
        ("car", ("car",), "", "car.'': unknown key"),
        ("car", ("car",), "x00", "car.x00: unknown key (did you mean `x0`?)"),
    ],
)
def test_unknown_keys_that_are_not_plain_text_are_quoted_on_one_line(
    config: str, where: tuple, key: str, expected: str
) -> None:
    """Found by the slow fuzz: a key with a newline made a two-line problem."""
    document = copy.deepcopy(SHIPPED[config])
    node = document
    for step in where:
        node = node[step]
    node[key] = None
    assert expected in assert_reported(document)


@pytest.mark.parametrize(
    ("config", "scenario", "expected"),
    [
        ("acc", "\n", "system: block for scenario `system`, but scenario is `\\n`"),
        ("car_system", "a\tb", "system: block for scenario `system`, but scenario is `a\\tb`"),
        ("acc", "car", "system: block for scenario `system`, but scenario is `car`"),
    ],
)
def test_a_scenario_name_that_is_not_plain_text_stays_on_its_line(
    config: str, scenario: str, expected: str
) -> None:
    """Found by the slow fuzz (a clean-clone CI run): ``scenario: "\\n"`` beside a ``system``
    block made the block's problem two lines."""
    document = copy.deepcopy(SHIPPED[config])
    document["scenario"] = scenario
    assert expected in assert_reported(document)


def test_every_config_problem_is_one_line_whatever_text_it_quotes() -> None:
    from rfggd_cli.errors import ConfigError

    error = ConfigError(["a: `x\ny`", "b: plain", "c: tab\there\r", "d: é and ü stay"])
    assert error.problems == ["a: `x\\ny`", "b: plain", "c: tab\\there\\r", "d: é and ü stay"]
    assert str(error).count("\n") == 3  # one line per problem


# -- hostile values in the shipped configs ---------------------------------------------------

HOSTILE = (
    st.none()
    | st.booleans()
    | st.integers(-3, 3)
    | st.integers(-(10**400), 10**400)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.sampled_from([0, 0.0, -0.0, 5e-324, 1e-320, 1e308, 2**63, HUGE, -HUGE])
    | st.sampled_from(
        [
            "x",
            "t",
            "v",
            "alpha",
            "1/0",
            "sqrt(-1)",
            "log(0)",
            "1e400",
            "10**1000",
            "sin(1e400)",
            "atan2(0, 0)",
            "M**1000",
            "0/0",
            "x**x**x",
            "(",
            "",
            " ",
            "__import__",
            "x[0]",
            "tcp://h:1",
            "car",
            "rfggd",
            "log",
        ]
    )
    | st.text(max_size=8)
    | st.lists(st.integers(-2, 2) | st.floats(-1e3, 1e3) | st.text(max_size=3), max_size=4)
    | st.dictionaries(
        st.sampled_from(["name", "h", "rate", "V", "start", "stop", "num", "values", "x0", "c"])
        | st.text(max_size=4),
        st.integers(-2, 2) | st.floats(-10, 10) | st.text(max_size=3),
        max_size=3,
    )
)
NEW_KEYS = st.sampled_from(
    ["x0", "rate", "slack_weight", "constants", "reward", "clfs", "workers", "scheduler",
     "input_bounds", "budget", "starts", "max_cells", "mode", "variant", "backend"]
) | st.text(max_size=5)  # fmt: skip


def leaf_paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    """Paths of every key and list item of a config tree."""
    found = [prefix] if prefix else []
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(
        node, list) else ()  # fmt: skip
    for key, child in items:
        found += leaf_paths(child, (*prefix, key))
    return found


def parent_of(doc: Any, path: tuple) -> Any:
    """The container that holds the value at ``path`` (keys and list indices) in ``doc``."""
    for key in path[:-1]:
        doc = doc[key]
    return doc


@st.composite
def mutated(draw: Any) -> dict[str, Any]:
    """A shipped config with one to four hostile changes."""
    doc = copy.deepcopy(SHIPPED[draw(st.sampled_from(sorted(SHIPPED)))])
    for _ in range(draw(st.integers(1, 4))):
        path = draw(st.sampled_from(leaf_paths(doc)))
        parent = parent_of(doc, path)
        action = draw(st.sampled_from(["set", "set", "set", "drop", "add"]))
        if action == "set":
            parent[path[-1]] = draw(HOSTILE)
        elif action == "drop" and isinstance(parent, dict):
            del parent[path[-1]]
        elif action == "add" and isinstance(parent[path[-1]], dict):
            parent[path[-1]][draw(NEW_KEYS)] = draw(HOSTILE)
    return doc


OVERRIDE_VALUES = st.sampled_from(
    ["1", "-1", "0", "1e9", "1e400", ".nan", ".inf", "null", "[1, 2]", "{a: 1}", "9" * 400,
     "'1/0'", "'sqrt(-1)'", "'10**1000'", "true", "[", "x"]
) | st.text(max_size=6)  # fmt: skip


@st.composite
def overridden(draw: Any) -> tuple[dict[str, Any], list[str]]:
    """A shipped config and ``--set`` overrides of its own keys."""
    name = draw(st.sampled_from(sorted(SHIPPED)))
    doc = SHIPPED[name]
    paths = [p for p in leaf_paths(doc) if all(isinstance(k, str | int) for k in p)]
    keys = st.sampled_from([".".join(str(k) for k in p) for p in paths])
    sets = draw(st.lists(st.builds(lambda k, v: f"{k}={v}", keys, OVERRIDE_VALUES), max_size=3))
    return copy.deepcopy(doc), sets


FUZZ = {"deadline": None, "suppress_health_check": [HealthCheck.too_slow]}


@settings(max_examples=150, **FUZZ)
@given(document=mutated())
def test_mutated_shipped_configs_are_reported_never_crash(document: dict[str, Any]) -> None:
    assert_reported(document)


@settings(max_examples=100, **FUZZ)
@given(case=overridden())
def test_overrides_of_shipped_configs_are_reported_never_crash(case: tuple) -> None:
    assert_reported(*case)


@pytest.mark.slow
@settings(max_examples=5000, **FUZZ)
@given(document=mutated())
def test_mutated_shipped_configs_many(document: dict[str, Any]) -> None:
    assert_reported(document)


# -- random expressions in the expression systems --------------------------------------------

ATOMS = st.sampled_from(
    ["0", "1", "2", "0.5", "-1", "1000", "1e308", "1e-308", "5e-324", "1e400", "pi", "t"]
) | st.sampled_from(sorted({n for doc in SYSTEMS.values() for n in
                            [*doc["system"]["states"], *doc["system"]["inputs"],
                             *doc["system"].get("constants", {})]}))  # fmt: skip
EXPRESSIONS = st.recursive(
    ATOMS,
    lambda inner: st.one_of(
        st.builds(lambda a, op, b: f"({a}{op}{b})", inner, st.sampled_from("+-*/"), inner),
        st.builds(lambda a, b: f"({a})**({b})", inner, inner),
        st.builds(
            lambda f, a: f"{f}({a})",
            st.sampled_from(["sin", "cos", "tan", "exp", "log", "sqrt", "abs", "tanh"]),
            inner,
        ),
        st.builds(lambda a, b: f"atan2({a}, {b})", inner, inner),
        st.builds(lambda a: f"-{a}", inner),
    ),
    max_leaves=5,
)
NUMBERS = (
    st.floats(allow_nan=False, allow_infinity=False)
    | st.integers(-(10**300), 10**300)
    | st.sampled_from([0, 0.0, -0.0, 5e-324, 1e308, -1e308, HUGE])
)


def expression_slots(doc: dict[str, Any]) -> list[tuple]:
    """Every place of an expression system that holds an expression, a constant or x₀."""
    system = doc["system"]
    slots = [("system", "f", i) for i in range(len(system["f"]))]
    slots += [("system", "g", i, j) for i, row in enumerate(system["g"]) for j in range(len(row))]
    slots += [("system", "barriers", i, "h") for i in range(len(system.get("barriers", [])))]
    slots += [("system", "clfs", i, "V") for i in range(len(system.get("clfs", [])))]
    slots += [("system", key) for key in ("cost", "reward") if key in system]
    for name in doc.get("controller", {}).get("input_bounds", {}):
        slots += [("controller", "input_bounds", name, 0), ("controller", "input_bounds", name, 1)]
    slots += [("system", "constants", name) for name in system.get("constants", {})]
    return slots + [("system", "x0", i) for i in range(len(system["x0"]))]


@st.composite
def expression_systems(draw: Any) -> dict[str, Any]:
    doc = copy.deepcopy(SYSTEMS[draw(st.sampled_from(sorted(SYSTEMS)))])
    for _ in range(draw(st.integers(1, 3))):
        slot = draw(st.sampled_from(expression_slots(doc)))
        parent = parent_of(doc, slot)
        numeric = slot[1] in ("constants", "x0")
        parent[slot[-1]] = draw(NUMBERS if numeric else EXPRESSIONS)
    return doc


@settings(max_examples=20, **FUZZ)
@given(document=expression_systems())
def test_random_expressions_are_reported_never_crash(document: dict[str, Any]) -> None:
    assert_reported(document)


@pytest.mark.slow
@settings(max_examples=500, **FUZZ)
@given(document=expression_systems())
def test_random_expressions_many(document: dict[str, Any]) -> None:
    assert_reported(document)


# -- what the fuzzing found, each reported with its key ---------------------------------------


def with_value(name: str, path: tuple, value: Any) -> dict[str, Any]:
    doc = copy.deepcopy(SHIPPED[name])
    parent = doc
    for key in path[:-1]:
        parent = parent[key]
    parent[path[-1]] = value
    return doc


FOUND = [
    # (config, path, value, the problem reported); each crashed a validator before
    ("acc", ("system", "constants", "f2"), HUGE,
     "system.constants.f2: integer of 1329 bits, beyond the float range"),
    ("acc", ("system", "constants", "M"), 0.0,
     "system.cost: is not a real number with the constants' values"),
    ("acc", ("system", "g", 0, 0), "10**1000",
     "system.g.0.0: contains a number beyond the float range"),
    ("acc", ("system", "reward"), "M**1000", "system.reward: is not finite (NaN or inf) at x0"),
    ("acc", ("system", "f", 1), "v0 - v/0",
     "system.f.1: is not a finite real number: it contains a division by zero"),
    ("acc", ("controller", "input_bounds", "u", 1), "sqrt(-1)",
     "controller.input_bounds.u.1: is not a finite real number: it contains an imaginary"),
    ("acc", ("controller", "input_bounds", "u", 0), "-0.3*M*g/(M - 1650)",
     "controller.input_bounds.u.0: is not a real number with the constants' values"),
    ("double_integrator", ("system", "barriers", 0, "h"), "atan2(abs(0), log(0))",
     "system.barriers.0.h: cannot be evaluated: Invalid NaN comparison"),
    ("double_integrator", ("system", "g", 0, 0), "sin(sin(1e400))",
     "system.g.0.0: is not a finite real number: it contains a function of an infinite number"),
    ("double_integrator", ("system", "clfs", 0, "V"), "atan2(0, 0)",
     "system.clfs.0.V: is not a finite real number: it contains an undefined value"),
    ("car", ("car", "x0"), HUGE, "car.x0: integer of 1329 bits, beyond the float range"),
    ("car", ("sweep", "axes", "a", "values"), [1.0, HUGE],
     "sweep.axes.a.values.1: integer of 1329 bits, beyond the float range"),
]  # fmt: skip


@pytest.mark.parametrize(("name", "path", "value", "problem"), FOUND)
def test_what_the_fuzzing_found_is_reported_with_its_key(name, path, value, problem) -> None:
    problems = assert_reported(with_value(name, path, value))
    assert any(p.startswith(problem) for p in problems), problems


def test_a_huge_integer_from_the_command_line_is_reported(tmp_path: Path) -> None:
    config = tmp_path / "car.yaml"
    config.write_text(yaml.safe_dump(SHIPPED["car"]), encoding="utf-8")
    result = CliRunner().invoke(app, ["validate", str(config), "--set", f"car.c={'9' * 400}"])
    assert result.exit_code == 2, result.output
    assert result.stderr.startswith("error: car.c: integer of 1329 bits, beyond the float range")


# -- a validator that fails is a bug, not bad input ---------------------------------------------


class Block(BaseModel):
    model_config = ConfigDict(extra="forbid")


class FailingSpec(ScenarioSpec):
    """A scenario whose cross-field check raises what ``failure`` names."""

    def problems(self, config: Any) -> list[str]:
        failure = {"type": TypeError("bad type"), "value": ValueError("bad value"),
                   "zero": ZeroDivisionError("division by zero"),
                   "overflow": OverflowError("too large"), "key": KeyError("missing")}  # fmt: skip
        raise failure[self.description]


@pytest.fixture
def failing_scenario(request: pytest.FixtureRequest) -> Iterator[str]:
    name = f"failing_{request.param}"
    spec = FailingSpec(name=name, description=request.param, block=Block,
                       build=lambda config: None, params={"a": 1.0})  # fmt: skip
    register_scenario(spec, replace=True)
    try:
        yield name
    finally:
        unregister_scenario(name)


FAILURES = {"type": TypeError, "value": RuntimeError, "zero": ZeroDivisionError,
            "overflow": OverflowError, "key": KeyError}  # fmt: skip


@pytest.mark.parametrize("failing_scenario", list(FAILURES), indirect=True)
def test_a_failing_validator_is_an_error_not_bad_input(failing_scenario: str, tmp_path) -> None:
    kind = failing_scenario.removeprefix("failing_")
    document = {"scenario": failing_scenario, "dt": 0.01, "steps": 10}
    with pytest.raises(FAILURES[kind]) as raised:
        parse_config(document)
    assert not isinstance(raised.value, ConfigError)
    config = tmp_path / "c.yaml"
    config.write_text(yaml.safe_dump(document), encoding="utf-8")
    result = CliRunner().invoke(app, ["validate", str(config)])
    assert result.exit_code == 1, result.output  # not 2: the input is not what is wrong
    (line,) = result.stderr.splitlines()
    assert line.startswith(f"error: {FAILURES[kind].__name__}: ")
    assert line.endswith("(run with --debug for the traceback)")
    debug = CliRunner().invoke(app, ["validate", str(config), "--debug"])
    assert isinstance(debug.exception, FAILURES[kind])


def test_deep_nesting_is_reported_with_its_key(tmp_path: Path) -> None:
    """Nesting beyond the recursion limit, and a self-referential YAML alias, are one problem
    each, naming the key where the nesting starts (not the document as a whole)."""
    deep: Any = 1.0
    for _ in range(sys.getrecursionlimit() + 100):
        deep = [deep]
    problems = assert_reported({"scenario": "car", "dt": 0.01, "steps": 10, "car": {"x0": deep}})
    assert problems == ["car.x0.0.0…: nested more than 50 levels deep (recursive YAML aliases?)"]
    config = tmp_path / "loop.yaml"
    config.write_text("scenario: car\ndt: 0.01\nsteps: 10\ncar: {x0: &a [*a]}\n")
    result = CliRunner().invoke(app, ["validate", str(config)])
    assert result.exit_code == 2
    assert result.stderr == (
        "error: car.x0.0.0…: nested more than 50 levels deep (recursive YAML aliases?)\n"
    )
