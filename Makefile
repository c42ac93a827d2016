# Two entry points; both build .venv from nothing on a fresh machine.
PY ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
TEST_STAMP := $(VENV)/.installed-test

export MPLBACKEND := Agg

.PHONY: demo test lint docs warm-numba clean lock bench-traps bench-traps-test bench-traps-others bench-paper \
	bench-robustness bench-peers bench-runtime test-ros2 figures fuzz wheel-check \
	bench-sweep-overhead bench-sweep-kp-tau bench-batch bench-crossing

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
	sed -i '/^formation-control @ file:/d' requirements-test.lock  # the package itself: -e . installs it
	rm -rf .lock-venv

demo: $(STAMP)
	$(BIN)/formation reproduce all --out results/

lint: $(TEST_STAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff format --check src tests benchmarks
	$(BIN)/mypy src/formation_control

# The linters, the docs build and one compilation of the numba kernels side by side;
# then the suite in PYTEST_WORKERS processes (pytest-xdist), which load those kernels
# from numba's cache, then the tests marked serial (wall-clock processes, dask clusters
# on a fixed port) on their own.
PYTEST_WORKERS ?= 2
test: $(TEST_STAMP)
	$(MAKE) -j3 --output-sync=target lint docs warm-numba
	$(BIN)/pytest -n $(PYTEST_WORKERS) -m "not serial"
	$(BIN)/pytest -m serial
	$(MAKE) wheel-check

warm-numba: $(TEST_STAMP)
	$(BIN)/python tests/warm_numba.py

# The documentation site (MkDocs, strict: a warning fails the build) into build/site/.
docs: $(TEST_STAMP)
	NO_MKDOCS_2_WARNING=1 DISABLE_MKDOCS_2_WARNING=true $(BIN)/mkdocs build --strict --quiet

# Benchmark tables committed under docs/benchmarks/ (each names its target).
bench-traps: $(STAMP)  ## the default on trap trials 0-49 (the trials rules were tuned on)
	$(BIN)/formation bench traps --controllers default --trials 50 --quiet \
		--out docs/benchmarks/traps_default

bench-traps-test: $(STAMP)  ## the default on trap trials 100-149 (a test set: chooses nothing)
	$(BIN)/formation bench traps --controllers default --trials 100:150 --quiet \
		--out docs/benchmarks/traps_default_test

bench-traps-others: $(STAMP)  ## paper-no-escape, paper and ORCA on trap trials 0-49
	$(BIN)/formation bench traps --controllers paper-no-escape,paper,orca --trials 50 \
		--quiet --out docs/benchmarks/traps_others

bench-robustness: $(STAMP)  ## default trap rates with 1 mm more start jitter and generic CPU code
	for v in base nudge generic; do \
		$(BIN)/python benchmarks/trap_robustness.py run $$v --trials 0:50 \
			--out docs/benchmarks/trap_robustness || exit 1; done
	$(BIN)/python benchmarks/trap_robustness.py report docs/benchmarks/trap_robustness \
		> docs/benchmarks/trap_robustness.md

figures: $(STAMP)  ## the README's picture: Fig. 1 reproduced (default controller, seed 0)
	$(BIN)/python -c "import formation_control as fc, shutil, tempfile; \
		d = tempfile.mkdtemp(); fc.run('simulation', seed=0).plot(d); \
		shutil.copy(d + '/trajectory.png', 'docs/images/simulation_trajectory.png')"

# The peers in their own venv, at the versions the committed table ran with.
PEERS_VENV ?= /tmp/venv-peers
PEERS_PINS := ir-sim==2.12.0 navground==0.7.0 pyrvo==0.4.3 numpy==2.4.6 scipy==1.17.1

$(PEERS_VENV)/bin/python:
	$(PY) -m venv $(PEERS_VENV)
	$(PEERS_VENV)/bin/python -m pip install --quiet $(PEERS_PINS)

bench-peers: $(STAMP) $(PEERS_VENV)/bin/python  ## beside IR-SIM, navground, pyrvo (benchmarks/peers)
	$(BIN)/python benchmarks/peers/compare.py --n 1000,10000 --steps 50 --warmup 5 \
		--safety-steps 300 --peers-python $(PEERS_VENV)/bin/python

bench-crossing: $(STAMP)  ## the crossing scene (10,000 robots): a step's time, the score, the picture
	$(BIN)/python benchmarks/crossing.py --scenario crossing --out build/crossing \
		--picture docs/images/crossing_trajectory.png

bench-paper: $(STAMP)  ## the paper's experiments over seeds (entity 0-59, simulation 0-9)
	$(BIN)/python benchmarks/paper_quality.py > docs/benchmarks/paper_quality.md

# The runtime's CDR bytes against ROS 2's serialiser, the runtime over rclpy
# (--transport ros2), and every message of a recording through ROS 2's deserialiser: the
# PyPI builds of ROS 2 Kilted in a venv of their own (large; not part of make test).
ROS2_VENV := .venv-ros2
test-ros2: $(BIN)/python
	$(PY) -m venv $(ROS2_VENV) || python3 -m venv $(ROS2_VENV)
	$(ROS2_VENV)/bin/python -m pip install --quiet -r requirements-test.lock \
		'ros-kilted-rclpy[fastrtps]' ros-kilted-geometry-msgs ros-kilted-nav-msgs \
		ros-kilted-sensor-msgs ros-kilted-std-msgs ros-kilted-builtin-interfaces \
		ros-kilted-visualization-msgs
	$(ROS2_VENV)/bin/python -m pip install --quiet --no-deps -e .
	$(ROS2_VENV)/bin/pytest tests/test_runtime_ros2.py tests/test_runtime_ros2_bridge.py \
		tests/test_record_ros2.py -v \
		-W ignore::DeprecationWarning
	$(ROS2_VENV)/bin/pytest tests/test_docs_long.py -k runtime -v -W ignore::DeprecationWarning

bench-batch: $(STAMP)  ## fc.run of entity and simulation, 1,000 entity trials in one lockstep call
	$(BIN)/python benchmarks/bench_batch.py --trials 1000 --profile

bench-runtime: $(TEST_STAMP)  ## launched runs over Zenoh: agreement, loss, faults, 50 robots (~15 min)
	$(BIN)/python benchmarks/runtime.py > docs/benchmarks/runtime.md

fuzz: $(TEST_STAMP)  ## 100,000 mutants of the built-in scenarios through the validate path
	$(BIN)/python tests/scenario_fuzz.py --mutants $(or $(MUTANTS),100000) --jobs 2

# The wheel in a clean venv (versions from requirements.lock), then the paper's experiments
# from an empty directory: the first run compiles every numba kernel (minutes).
wheel-check: $(TEST_STAMP)
	rm -rf dist .wheel-venv .wheel-run
	$(BIN)/python -m build --wheel --outdir dist
	$(PY) -m venv .wheel-venv
	.wheel-venv/bin/python -m pip install --quiet -c requirements.lock dist/*.whl
	mkdir .wheel-run && cd .wheel-run && ../.wheel-venv/bin/formation reproduce all --out out
	test -s .wheel-run/out/entity/summary.json && test -s .wheel-run/out/simulation/errors.png
	rm -rf .wheel-venv .wheel-run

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
	rm -rf $(VENV) $(ROS2_VENV) results build dist .wheel-venv .wheel-run *.egg-info
