"""The examples in docs/ run as written: Python blocks in order, YAML configs validate and run,
and the printed rows and outputs shown in the text are the ones the code prints."""

from __future__ import annotations

import contextlib
import io
import re
import subprocess
import sys
from pathlib import Path

import pytest

from rfggd_cli.config import load_config
from rfggd_cli.experiment import run_experiment
from tests.paths import DOCS, ROOT, checkout_env

BLOCK = re.compile(r"```(\w+)\n(.*?)```", re.S)
RFGGD = str(Path(sys.executable).with_name("rfggd"))


def blocks(name: str, language: str) -> list[str]:
    return [body for lang, body in BLOCK.findall((DOCS / name).read_text()) if lang == language]


@pytest.fixture(scope="module")
def python_md_directory(tmp_path_factory) -> Path:
    """A directory where python.md's shell block has run (``rfggd init`` of its configs and
    the tutorial's ``rfggd run``), through the CLI in this process, as a pip user would."""
    import shlex

    from typer.testing import CliRunner

    from rfggd_cli.cli import app

    directory = tmp_path_factory.mktemp("python_md")
    (shell,) = blocks("python.md", "sh")
    runner = CliRunner()
    with contextlib.chdir(directory):
        for line in shell.strip().splitlines():
            command, *args = shlex.split(line)
            assert command == "rfggd", line
            result = runner.invoke(app, [*args, "-q"] if args[0] == "run" else args)
            assert result.exit_code == 0, (line, result.output)
    return directory


PYTHON_MD_PRINTS = [  # per python block of docs/python.md, what it prints (in part)
    ["{'alpha': 5.074, 'k': 0.0}",
     "305 infeasible ('cbf_headway', 'u_min') first unsafe step: None",
     "1000 optimal () first unsafe step: 557"],
    ["initial 305 false 1001 true\nadapted 1000 true 557 false"],
    ["cbf_headway (relative degree 1, rate alpha): G = [tau/M]; h = alpha*(-tau*v + z) - v + "
     "v0 - tau*(-f0 - f1*v - f2*v**2)/M", "[4855.95] ('clf_speed', 'u_max')",
     "(2, 1) ['optimal', 'optimal']"],
    ["[20.0, 100.0] 1500.0 -> [1500.] ()", "[18.0, 33.0] 1500.0 -> [-3431.4] ('cbf_headway',)"],
    ["300 ('k', 'alpha1', 'alpha2', 'alpha3') [0.709 4.257 0.239 0.   ]"],
    ["1000 150"],
    ["91 -> 142", "(151, 1, 1) [142]"],
    ["car.c: must be < 1"],
    ["of 400 cells"],
    ["constant 0 91 1.0\nrandom 0 142 30.0\nrandom 1 142 30.0\nrfggd 0 142 12.0\n"],
    ["[500 121]", "121 (6, 3)"],
    ["optimal [0.5, 0.5]"],
    ["optimal [1.5, 2.0] [-0.08, 0.06]"],
]  # fmt: skip


@pytest.mark.parametrize("index", range(len(PYTHON_MD_PRINTS)))
def test_python_md_runs_block_by_block_and_prints_what_it_says(python_md_directory, index):
    """Each block alone, in a fresh namespace, in the directory its shell block prepared."""
    code = blocks("python.md", "python")[index]
    printed = io.StringIO()
    with contextlib.chdir(python_md_directory), contextlib.redirect_stdout(printed):
        exec(compile(code, f"docs/python.md block {index + 1}", "exec"), {})
    for text in PYTHON_MD_PRINTS[index]:
        assert text in printed.getvalue(), (text, printed.getvalue())


def test_python_md_has_as_many_blocks_as_the_test_checks():
    assert len(blocks("python.md", "python")) == len(PYTHON_MD_PRINTS)


def test_python_md_imports_only_the_public_api():
    """Every rfggd import of python.md is from ``rfggd_cli`` itself, and names ``__all__``."""
    import rfggd_cli

    imports = [
        line
        for code in blocks("python.md", "python")
        for line in code.splitlines()
        if re.match(r"(from|import) rfggd_cli", line)
    ]
    assert imports, "python.md shows no import of rfggd: the test proves nothing"
    for line in imports:
        match = re.fullmatch(r"from rfggd_cli import (.+)", line)
        assert match, line
        names = [name.strip() for name in match.group(1).split(",")]
        assert set(names) <= set(rfggd_cli.__all__), line


def test_the_public_api_names_what_its_modules_define_and_imports_nothing_heavy():
    import rfggd_cli

    for name in rfggd_cli.__all__:
        assert getattr(rfggd_cli, name).__name__ == name, name
    from tests.test_imports import loaded_after

    assert loaded_after("import rfggd_cli") == set()


def test_scenarios_md_yaml_system_validates_prints_the_documented_rows_and_runs(tmp_path):
    cart = tmp_path / "cart.yaml"
    cart.write_text(blocks("scenarios.md", "yaml")[0])
    res = subprocess.run(
        [RFGGD, "validate", str(cart)], capture_output=True, text=True, env=checkout_env()
    )
    assert res.returncode == 0, res.stderr
    derived = [line for line in res.stdout.splitlines() if line.startswith("#")]
    (documented,) = [b for b in blocks("scenarios.md", "text") if "derived QP rows" in b]
    assert derived == documented.strip().splitlines()
    result = run_experiment(load_config(cart, ["steps=200", "adaptation.iterations=2"]))
    assert result.metrics["final_time_to_infeasibility"] == 200
    # the cart stops before the wall
    assert result.roll.x[:, 0, 0].max() < 1.0


def test_scenarios_md_python_module_runs_from_a_yaml_reference(tmp_path):
    (tmp_path / "wall_robot.py").write_text(blocks("scenarios.md", "python")[0])
    yaml_blocks = blocks("scenarios.md", "yaml")
    (reference,) = [b for b in yaml_blocks if "wall_robot:SCENARIO" in b]
    (tmp_path / "wall.yaml").write_text(reference)
    env = checkout_env()
    res = subprocess.run(
        [RFGGD, "run", "wall.yaml", "--out", "run", "-q"],
        cwd=tmp_path, capture_output=True, text=True, env=env,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    rows = (tmp_path / "run" / "trajectory.csv").read_text().splitlines()
    header = rows[0].split(",")
    x = [float(r.split(",")[header.index("x")]) for r in rows[1:]]
    u = [float(r.split(",")[header.index("u")]) for r in rows[1:]]
    assert max(u) == pytest.approx(1.0)  # the bound |u| ≤ 1 is active at first
    assert x[-1] < 1.5 and x[-1] > 1.4  # it approaches the wall at 1.5 m without crossing
    assert (tmp_path / "run" / "barriers.png").is_file()


def test_docs_link_only_inside_the_repository():
    for path in [*DOCS.glob("*.md"), ROOT / "README.md"]:
        text = path.read_text()
        assert "../shared" not in text, path
        for target in re.findall(r"\]\(([^)#]+)\)", text):
            if target.startswith("http"):
                continue
            assert (path.parent / target).exists(), (path, target)


def test_robustness_md_config_runs_and_its_error_line_is_what_rfggd_prints(tmp_path):
    (config,) = blocks("robustness.md", "yaml")
    path = tmp_path / "acc_wrong_model.yaml"
    path.write_text(config)
    result = run_experiment(
        load_config(path, ["uncertainty.samples=20", "adaptation.robust.iterations=1"]),
        out_dir=tmp_path / "run",
    )
    summary = result.metrics["robustness"]
    assert set(summary) == {"initial", "adapted", "robust"}
    assert summary["initial"]["feasible_fraction"] == 0.0  # α = 5 brakes too late
    assert summary["robust"]["feasible_fraction"] >= summary["adapted"]["feasible_fraction"]
    assert (tmp_path / "run" / "robustness.png").is_file()
    bad = tmp_path / "bad.yaml"
    bad.write_text(config.replace("M: [1500, 1800]", "M: [1800, 1500]"))
    res = subprocess.run([RFGGD, "validate", str(bad)], capture_output=True, text=True)
    assert res.returncode == 2
    documented = re.search(r"`(error: uncertainty\.mismatch\.M: [^`]+)`", read("robustness.md"))
    assert documented and res.stderr.strip() == documented.group(1)


def read(name: str) -> str:
    return (DOCS / name).read_text().replace("\n", " ")


def test_scenarios_md_cone_excerpts_are_the_shipped_configs_and_validate_prints_the_cone():
    """The YAML excerpts of the cones section are lines of the shipped configs they name, and
    the cone line shown is what `rfggd validate` prints."""
    from tests.paths import CONFIGS

    excerpts = [b for b in blocks("scenarios.md", "yaml") if b.startswith("# configs/")]
    assert len(excerpts) == 2
    for excerpt in excerpts:
        name = excerpt.split()[1].removeprefix("configs/").rstrip(",")
        shipped = (CONFIGS / name).read_text().splitlines()
        for line in excerpt.splitlines()[1:]:
            assert line in shipped, (name, line)
    texts = blocks("scenarios.md", "text")
    (shown,) = [b for b in texts if "validate configs/double_integrator_disc" in b]
    res = subprocess.run([RFGGD, "validate", str(CONFIGS / "double_integrator_disc.yaml")],
                         capture_output=True, text=True, env=checkout_env())  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert shown.strip().splitlines()[-1] in res.stdout.splitlines()


def test_scenarios_md_robust_wall_prints_what_the_text_says(tmp_path):
    wall, robust = blocks("scenarios.md", "python")[:2]
    (tmp_path / "wall_robot.py").write_text(wall)
    (tmp_path / "robust_wall.py").write_text(robust)
    res = subprocess.run([sys.executable, "robust_wall.py"], cwd=tmp_path, capture_output=True,
                         text=True, env=checkout_env())  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert res.stdout.splitlines() == ["False 1.4987 0.0013", "True 1.4655 0.0345"]
    assert "prints `False 1.4987 0.0013` and `True 1.4655 0.0345`" in read("scenarios.md")
