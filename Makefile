# Everything a fresh clone needs: `make run` and `make test`.
# Two installs, each with its own stamp: `make run` (and build, validate, bench, reproduce) the
# runtime dependencies only (pip install -e .); `make test` also the test extras (-e '.[test]':
# pytest, scipy, pyarrow, libcosimpy, ecospy, nbclient, ...). Editing pyproject.toml redoes both.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
PIP    := $(BIN)/python -m pip install --quiet --disable-pip-version-check
RUN_STAMP  := $(VENV)/.installed-run
TEST_STAMP := $(VENV)/.installed-test

.PHONY: install install-test run test build validate bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(RUN_STAMP): pyproject.toml | $(BIN)/python
	$(PIP) -e .
	touch $(RUN_STAMP)

$(TEST_STAMP): pyproject.toml $(RUN_STAMP)
	$(PIP) -e '.[test]'
	touch $(TEST_STAMP)

install: $(RUN_STAMP)

install-test: $(TEST_STAMP)

build: install
	$(BIN)/swarm-fmu build

validate: build
	$(BIN)/swarm-fmu validate

run: install
	$(BIN)/swarm-run scenarios/paper.yaml

test: install-test
	$(BIN)/python -m pytest

bench: install
	$(BIN)/python benchmarks/run_all.py

clean:
	rm -rf $(VENV) out

# The paper reproduced: every case and sweep into out/reproduce/ (2 processes), every figure
# into docs/figures/, the numbers into docs/reproduction-tables.md (see docs/reproduction.md).
.PHONY: reproduce
reproduce: install
	$(BIN)/python -m swarm_fmu_runner.reproduce
