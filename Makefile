# fluidsim: `make run` reproduces the essay's experiment, `make test` runs the tests.
# Both build a local virtual environment from nothing on first use.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
CC     ?= cc
SIZES  ?= 1024 4096 9216 12544 16384
ESSAY  ?= essay-eulerian essay-quadtree essay-sph-brute essay-sph-grid
RUN_DIR ?= results/runs/essay-$(shell date +%Y%m%d-%H%M%S)

.PHONY: install run test bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

## The essay's Table 1 (the algorithms built so far): 5 sizes x 3 trials x 10 frames, cold JIT,
## then a report. A failed trial is recorded and the loop goes on; make fails at the end.
run: $(STAMP)
	@status=0; for c in $(ESSAY); do for n in $(SIZES); do \
	  $(VENV)/bin/fluidsim run configs/$$c.yaml --set n=$$n --out $(RUN_DIR)/$$c/n$$n --no-progress || status=1; \
	done; done; \
	$(VENV)/bin/fluidsim report $(RUN_DIR) || status=1; \
	echo "report: $(RUN_DIR)/report.md"; exit $$status

test: $(STAMP)
	$(PY) -m pytest -q

## Benchmarks: the C baselines are compiled with the system cc, then measured side by side.
bench: $(STAMP)
	$(PY) benchmarks/run.py --cc '$(CC)'

clean:
	rm -rf $(VENV) benchmarks/c/build .pytest_cache
