# biooc: set-up, demo, tests and benchmarks. Every target creates .venv when missing.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test bench lint lock clean

# exact versions from constraints.txt: two machines run the same code
$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c constraints.txt -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/biooc solve scenarios/shotput.yaml -o results/shotput.h5
	$(BIN)/biooc solve scenarios/reach.yaml -o results/reach.h5
	$(BIN)/biooc report results/shotput.h5 results/reach.h5

test: $(STAMP)
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/python -m biooc.bench --out results/bench.json
	$(BIN)/python -m biooc.bench --starts-table 16 --out results/starts_bench.json
	$(BIN)/python -m biooc.bench.sweep --out results/sweep_bench.json
	$(BIN)/python -m biooc.bench.osim --model models/arm26.osim --out tests/data/arm26_opensim_reference.json
	$(BIN)/python -m pytest -m slow -s

lint: $(STAMP)
	$(BIN)/ruff check src tests
	$(BIN)/ruff format --check src tests

# refresh constraints.txt: the newest versions pyproject.toml allows, resolved in a fresh venv
lock:
	rm -rf .lock-venv
	$(PYTHON) -m venv .lock-venv
	.lock-venv/bin/python -m pip install --quiet --upgrade pip
	.lock-venv/bin/python -m pip install --quiet '.[dev]'
	{ echo "# Exact versions of every runtime and dev dependency that make demo / make test install"; \
	  echo "# (pip install -c constraints.txt -e '.[dev]'). Regenerate with: make lock"; \
	  .lock-venv/bin/python -m pip freeze --exclude-editable | grep -v '^biooc' | grep -v ' @ '; } > constraints.txt
	rm -rf .lock-venv build

clean:
	rm -rf $(VENV) build src/*.egg-info .pytest_cache
