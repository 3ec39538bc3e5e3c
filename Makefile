# biooc: set-up, demo, tests and benchmarks. Every target creates .venv when missing.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test bench lint clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/biooc solve scenarios/shotput.yaml -o results/shotput.h5
	$(BIN)/biooc solve scenarios/reach.yaml -o results/reach.h5
	$(BIN)/biooc report results/shotput.h5 results/reach.h5

test: $(STAMP)
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/python -m biooc.bench --out results/bench.json
	$(BIN)/python -m biooc.sweep.bench --out results/sweep_bench.json
	$(BIN)/python -m biooc.osim_bench --model models/arm26.osim --out tests/data/arm26_opensim_reference.json
	$(BIN)/python -m pytest -m slow -s

lint: $(STAMP)
	$(BIN)/ruff check src tests
	$(BIN)/ruff format --check src tests

clean:
	rm -rf $(VENV) build src/*.egg-info .pytest_cache
