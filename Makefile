# Everything a fresh clone needs: `make run` and `make test`.
# Three installs, each with its own stamp: `make run` (and build, validate, reproduce) the
# runtime dependencies only (pip install -e .); `make test` also the test extras (-e '.[test]':
# pytest, scipy, pyarrow, libcosimpy, ecospy, nbclient, ...); `make test` and `make bench`
# Basilisk (the extra `basilisk`). Editing pyproject.toml redoes them.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
PIP    := $(BIN)/python -m pip install --quiet --disable-pip-version-check
RUN_STAMP  := $(VENV)/.installed-run
TEST_STAMP := $(VENV)/.installed-test
BSK_STAMP  := $(VENV)/.installed-basilisk

.PHONY: install install-test bytecode run test build validate bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(RUN_STAMP): pyproject.toml | $(BIN)/python
	$(PIP) -e .
	touch $(RUN_STAMP)

$(TEST_STAMP): pyproject.toml $(RUN_STAMP) $(BSK_STAMP)
	$(PIP) -e '.[test]'
	touch $(TEST_STAMP)

# Basilisk (the oracle of tests/e2e/test_perf_oracles.py, the peer of benchmarks/bench_basilisk.py),
# pinned in the `basilisk` extra and installed without its own dependencies, whose pins conflict
# with ours (pyproject.toml says which); the extra lists the one it needs to import beside ours.
$(BSK_STAMP): pyproject.toml $(RUN_STAMP)
	$(PIP) --no-deps $$($(BIN)/python -c "import tomllib; print(*tomllib.load(open('pyproject.toml', 'rb'))['project']['optional-dependencies']['basilisk'])")
	touch $(BSK_STAMP)

install: $(RUN_STAMP)

install-test: $(TEST_STAMP)

# The project's bytecode, written where it is out of date: machines of this kind set
# PYTHONDONTWRITEBYTECODE, and without it every swarm-run compiled ~60 of its modules again
# (~0.1 s of a 0.8 s `--engine direct` run; __pycache__ is not in git).
bytecode: $(RUN_STAMP)
	$(BIN)/python -m compileall -q -j 0 -x '/(build|__pycache__)/' src runner fmus benchmarks > /dev/null

build: install
	$(BIN)/swarm-fmu build

validate: build
	$(BIN)/swarm-fmu validate

run: install bytecode
	$(BIN)/swarm-run scenarios/paper.yaml

# Two test processes (pytest-xdist), each taking the next test as it frees up: the suite fits this
# kind of machine's 2 cores (11.8 -> 7.6 min measured), and every test also passes on its own.
test: install-test bytecode
	$(BIN)/python -m pytest -n 2 --dist worksteal

bench: install $(BSK_STAMP) bytecode
	$(BIN)/python benchmarks/run_all.py

clean:
	rm -rf $(VENV) out

# The paper reproduced: every case and sweep into out/reproduce/ (2 processes), every figure
# into docs/figures/, the numbers into docs/reproduction-tables.md (see docs/reproduction.md).
.PHONY: reproduce
reproduce: install
	$(BIN)/python -m swarm_fmu_runner.reproduce
