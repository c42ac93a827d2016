# Two entry points; both build .venv from nothing on a fresh machine.
PY ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
TEST_STAMP := $(VENV)/.installed-test

export MPLBACKEND := Agg

.PHONY: demo test lint clean lock bench-traps bench-traps-test bench-paper bench-sweep-overhead \
	bench-sweep-kp-tau

$(BIN)/python:
	$(PY) -m venv $(VENV) || python3 -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# Installs come from the lock files (every version pinned), then the package itself
# without resolving again: benchmarks rebuild with the versions they were measured on.
$(STAMP): $(BIN)/python pyproject.toml requirements.lock
	$(BIN)/python -m pip install --quiet -r requirements.lock
	$(BIN)/python -m pip install --quiet --no-deps -e .
	touch $@

$(TEST_STAMP): $(BIN)/python pyproject.toml requirements-test.lock
	$(BIN)/python -m pip install --quiet -r requirements-test.lock
	$(BIN)/python -m pip install --quiet --no-deps -e .
	touch $@ $(STAMP)

# Re-resolve the lock files from pyproject.toml (pip-tools, in a throw-away venv).
lock:
	$(PY) -m venv .lock-venv && .lock-venv/bin/python -m pip install --quiet pip-tools
	.lock-venv/bin/pip-compile -q --strip-extras --no-emit-index-url --no-emit-find-links \
		-o requirements.lock pyproject.toml
	.lock-venv/bin/pip-compile -q --strip-extras --extra test --no-emit-index-url \
		--no-emit-find-links -o requirements-test.lock pyproject.toml
	rm -rf .lock-venv

demo: $(STAMP)
	$(BIN)/formation reproduce all --out results/

lint: $(TEST_STAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff format --check src tests benchmarks
	$(BIN)/mypy src/formation_control

test: lint
	$(BIN)/pytest

# Benchmark tables committed under docs/benchmarks/ (each names its target).
bench-traps: $(STAMP)  ## the default on trap trials 0-49 (the trials rules were tuned on)
	$(BIN)/formation bench traps --controllers default --trials 50 --quiet \
		--out docs/benchmarks/traps_default

bench-traps-test: $(STAMP)  ## the default on trap trials 100-149 (a test set: chooses nothing)
	$(BIN)/formation bench traps --controllers default --trials 100:150 --quiet \
		--out docs/benchmarks/traps_default_test

bench-paper: $(STAMP)  ## the paper's experiments over seeds (entity 0-59, simulation 0-9)
	$(BIN)/python benchmarks/paper_quality.py > docs/benchmarks/paper_quality.md

SWEEP_TRIALS ?= 10000
bench-sweep-overhead: $(STAMP)  ## the sweep engine: SWEEP_TRIALS entity trials, one process vs LocalCluster
	$(BIN)/python benchmarks/sweep_overhead.py --trials $(SWEEP_TRIALS) > docs/benchmarks/sweep_overhead.md

KP_TAU := docs/benchmarks/sweep_kp_tau
bench-sweep-kp-tau: $(STAMP)  ## eqs. 9-10 of the default: kp x tau over every trap scenario, seeds 0-2
	$(BIN)/formation sweep traps --param controller.conflict.kp=0,1,2,4 \
		--param controller.conflict.tau=0,0.01,0.02,0.04 --seeds 3 --quiet --out build/sweep_kp_tau
	mkdir -p $(KP_TAU)
	cp build/sweep_kp_tau/summary.md build/sweep_kp_tau/manifest.json \
		build/sweep_kp_tau/results.parquet build/sweep_kp_tau/*.png $(KP_TAU)/

clean:
	rm -rf $(VENV) results build *.egg-info
