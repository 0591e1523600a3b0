# rfggd: every target creates the virtual environment and installs what it needs.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup run test test-slow test-all lint bench reproduce clean chromium

setup: $(STAMP)

# pip builds rfggd in an isolated environment with the setuptools pyproject.toml asks for, so
# the venv's own setuptools is never used and not upgraded; the CPU torch goes first (the
# default index's torch pulls the CUDA libraries), then everything: .[all,dev].
$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip
	$(BIN)/python -m pip install torch==2.13.0
	$(BIN)/python -m pip install -e '.[all,dev]'
	$(BIN)/python -m rfggd_cli.warmup
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/rfggd run configs/car.yaml

test: $(STAMP)
	$(BIN)/python -m pytest -q -x

test-slow: $(STAMP) chromium
	$(BIN)/python -m pytest -q -m slow

# the slow report test opens the pages in a real headless browser: Debian's chromium
chromium:
	command -v chromium >/dev/null 2>&1 || { apt-get update -q && \
		DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium; }

test-all: $(STAMP) chromium
	$(BIN)/python -m pytest -q -m "slow or not slow"

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/lint-imports

bench: $(STAMP)
	$(BIN)/python -m bench

reproduce: $(STAMP)
	$(BIN)/rfggd sweep configs/car.yaml --out results/car_sweep --overwrite
	$(BIN)/rfggd run configs/car.yaml --out results/car_run --overwrite
	$(BIN)/rfggd compare configs/leader_follower.yaml --horizons 0,1,5,10,20,30 \
		--out results/leader_follower_compare --overwrite
	$(BIN)/rfggd run configs/leader_follower.yaml --set adaptation.mode=offline \
		--set "controller.input_bounds={v: [-4, 4], omega: [-4, 4]}" \
		--out results/leader_follower_bounded_offline --overwrite
	$(BIN)/rfggd run configs/car_system.yaml --out results/car_system_run --overwrite
	$(BIN)/rfggd run configs/leader_follower_system.yaml --set adaptation.method=none \
		--out results/leader_follower_system_run --overwrite
	$(BIN)/rfggd sweep configs/acc.yaml --out results/acc_sweep --overwrite
	$(BIN)/rfggd run configs/acc.yaml --set controller.params.alpha=5 --out results/acc_run --overwrite
	$(BIN)/rfggd sweep configs/double_integrator.yaml --out results/double_integrator_sweep --overwrite
	$(BIN)/rfggd run configs/double_integrator.yaml --set controller.params.p1=10 \
		--set controller.params.p2=3 --out results/double_integrator_run --overwrite
	$(BIN)/rfggd run configs/double_integrator_disc.yaml --out results/double_integrator_disc_run \
		--overwrite
	$(BIN)/rfggd sweep configs/double_integrator_disc.yaml \
		--out results/double_integrator_disc_sweep --overwrite
	$(BIN)/rfggd run configs/acc_robust.yaml --out results/acc_robust_run --overwrite
	$(BIN)/python -m bench.reproduce
	$(BIN)/python -m bench.actuators
	$(BIN)/python -m bench.robustness
	$(BIN)/python -m bench.robust_cone
	$(BIN)/python -m bench.methods

clean:
	rm -rf $(VENV) .pytest_cache
