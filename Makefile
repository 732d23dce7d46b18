# Two commands do all set-up: `make run` and `make test`. Both create .venv if missing.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: run test lint format bench numbers mutants docker-test clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install -q -e '.[server,dask,test]'
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/walker serve --host 127.0.0.1 --port 8000

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

format: $(STAMP)
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

test: lint
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_simulate.py
	$(BIN)/python benchmarks/bench_gaits.py

# Every number the README quotes, regenerated (tools/readme_numbers.py; about 2 min).
numbers: $(STAMP)
	$(BIN)/python tools/readme_numbers.py

# Mutation check: the mutants of tools/mutants.toml, one at a time on a copy of the tree, each
# against its own test files (tools/mutants.py; docs/mutation-testing.md). Slow: not in `make test`.
mutants: $(STAMP)
	$(BIN)/python tools/mutants.py

# Builds the Dockerfile with podman (../shared/tools/container-smoke.sh) and checks the container.
docker-test:
	bash scripts/docker_test.sh

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache test-output
