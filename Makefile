# Everything a fresh clone needs: `make run` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp

.PHONY: install run test build validate bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

build: install
	$(BIN)/swarm-fmu build

validate: build
	$(BIN)/swarm-fmu validate

run: install
	$(BIN)/swarm-run scenarios/paper.yaml

test: install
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
