# Every target bootstraps .venv on a fresh machine.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: test test-fast check demo results sweeps bench faults clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	$(PY) -m pip install -q --no-deps 'MAVProxy>=1.8.75'
	touch $(STAMP)

# The whole suite, after the code checks: ruff (lint and format), mypy and the import contracts
# (pyproject.toml [tool.importlinter]: no package cycle, the autopilot's layers, pure laws).
# Three pytest-xdist workers on the 2-core machine: the tests wait on real processes for about
# 40 % of their wall time, which a third worker fills (7:08 against 9:48 with two, one commit,
# clean clones); whole files to a worker so a module's fixtures are built once; TEST_WORKERS=0
# runs it in this one process. A failed test is run once more and counted as "rerun" in the
# summary (the known timing-dependent ones: README, Tests).
TEST_WORKERS ?= 3
test: check
	$(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile --reruns 1 --durations=15

# The unit tests only (pure code in this process, no sockets): under a minute.
test-fast: $(STAMP)
	$(PY) -m pytest -q -m unit

check: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/lint-imports
	$(VENV)/bin/mypy

# The main job: the paper's high-speed scenario with the mass change (case 2c) through the real
# sitl-sim and sitl-autopilot processes over MAVLink; prints the claim table and the report path.
demo: $(STAMP)
	$(VENV)/bin/sitl-gcs scenario paper-2c --controller paper --report reports/demo-paper-2c

# docs/results.md: every paper scenario with every controller through the real processes
# (sitl-gcs scenario --all), copied without the bulky run logs (.npz, .tlog stay in reports/all).
results: $(STAMP)
	$(VENV)/bin/sitl-gcs scenario --all --report reports/all
	rm -rf docs/results && mkdir -p docs/results
	tar -C reports/all --exclude='*.npz' --exclude='*.tlog' --exclude='*.csv' --exclude=report.html -cf - . | tar -C docs/results -xf -
	find docs/results -name summary.md -exec sed -i -E '/run_log\.npz|run\.tlog/d' {} +
	sed -E 's#\]\(([^)#:]+)\)#](results/\1)#g' docs/results/summary.md > docs/results.md
	$(PY) -m gcs_tools.sweep.publish --insert-only

# The sweeps of config/sweeps/ (sitl-gcs sweep, 2 Dask workers) into reports/sweeps/<name>, then
# their summaries, figures and CSV tables into docs/sweeps/<name>/ and their section of docs/results.md.
SWEEP_WORKERS ?= 2
sweeps: $(STAMP)
	for f in config/sweeps/*.yaml; do \
	  $(VENV)/bin/sitl-gcs sweep $$f --report reports/sweeps/$$(basename $$f .yaml) --workers $(SWEEP_WORKERS) || exit $$?; \
	done
	$(PY) -m gcs_tools.sweep.publish $(patsubst config/sweeps/%.yaml,reports/sweeps/%,$(wildcard config/sweeps/*.yaml))

# Benchmarks (speed is measured here, never asserted in tests): prints a table and writes
# bench/results.json. RotorPy (the Python simulator we compare against) is an optional extra.
bench: $(STAMP)
	$(PY) -m pip install -q -e '.[bench]' || echo "bench: RotorPy could not be installed; its comparison is skipped"
	$(PY) bench/run_all.py

# The fault campaign (tests/faults) at full size: 10^5 mutated datagrams per port, longer floods,
# more fuzzed commands; its figures into docs/reliability.md (make test runs it reduced).
faults: $(STAMP)
	rm -f reports/faults/figures.json
	FAULTS_FULL=1 FAULTS_FIGURES=reports/faults/figures.json $(PY) -m pytest -q -m faults; status=$$?; \
	$(PY) tests/faults/report.py reports/faults/figures.json docs/reliability.md; exit $$status

clean:
	rm -rf $(VENV) build *.egg-info .numba_cache
