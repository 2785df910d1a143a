# fluidsim: `make run` reproduces the essay's experiment, `make test` runs the tests.
# Both build a local virtual environment from nothing on first use.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-test
RUN_STAMP := $(VENV)/.installed-run
CC     ?= cc
RUN_DIR ?= results/runs/essay-$(shell date +%Y%m%d-%H%M%S)

.PHONY: install run test test-fast bench stability clean

## `make run` installs what a run needs; `make test` adds the test tools and the optional extras.
$(RUN_STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e .
	touch $(RUN_STAMP)

$(STAMP): $(RUN_STAMP)
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

## The essay's whole experiment (configs/essay.yaml: 4 algorithms x 5 sizes x 3 trials x 10 frames,
## cold JIT, each trial in a fresh process), then its report. A failed trial is recorded and the
## sweep goes on; make fails at the end. An interrupted run continues with
## `.venv/bin/fluidsim sweep --resume $(RUN_DIR)`.
run: $(RUN_STAMP)
	@status=0; \
	$(VENV)/bin/fluidsim sweep configs/essay.yaml --out $(RUN_DIR) || status=1; \
	$(VENV)/bin/fluidsim report $(RUN_DIR) || status=1; \
	echo "report: $(RUN_DIR)/report.md"; exit $$status

## One xdist worker per core, tests sharing an expensive fixture kept on one worker; the order is
## shuffled by pytest-randomly with a new seed every run, printed first (`make test TEST_SEED=N`
## repeats an order). docs/testing.md has the tiers.
TEST_WORKERS ?= auto
TEST_SEED ?= $(shell date +%s)
test: $(STAMP)
	@echo "make test: tests in a random order, seed $(TEST_SEED) (make test TEST_SEED=$(TEST_SEED) repeats it)"
	$(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadgroup -p randomly --randomly-seed=$(TEST_SEED)

## The edit loop's tier: config and CLI errors, results files, sweep planning (no kernel compiles; under a minute).
test-fast: $(STAMP)
	$(PY) -m pytest -q -m fast

## Benchmarks: the C baselines are compiled with the system cc, then measured side by side.
bench: $(RUN_STAMP)
	$(PY) benchmarks/run.py --cc '$(CC)'

## SPH's stability region on the dam break (about 7 minutes on 2 cores) into results/stability-<timestamp>/report.md
## (results/stability is the committed run).
STABILITY_DIR ?= results/stability-$(shell date +%Y%m%d-%H%M%S)
stability: $(RUN_STAMP)
	$(VENV)/bin/fluidsim stability --out $(STABILITY_DIR) --workers 2

clean:
	rm -rf $(VENV) benchmarks/c/build .pytest_cache examples/*/build examples/*/*.egg-info
