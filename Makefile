PY ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-slow bench clean

# uv installs what pip would, a few times faster (benchmarks/results/install_time_uv.json); pip where uv
# cannot be had; both at the versions of constraints.txt (those behind the results since 2026-12-23)
INSTALL = $(BIN)/pip install -q -c constraints.txt uv && $(BIN)/uv pip install -q --python $(BIN)/python --compile-bytecode -c constraints.txt -e
PIP_INSTALL = $(BIN)/pip install -q -c constraints.txt -e

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(INSTALL) ".[dev,bench]" || $(PIP_INSTALL) ".[dev,bench]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/python -m uavsearch.demo --out runs/demo

# one pytest-xdist worker per core, each test file on one worker (its module fixtures made once)
XDIST := -n auto --dist loadfile

test: $(STAMP)
	$(BIN)/python -m pytest -q $(XDIST)

test-slow: $(STAMP)
	$(INSTALL) ".[dev,bench,ray]" || $(PIP_INSTALL) ".[dev,bench,ray]"
	$(BIN)/python -m pytest -q -m slow $(XDIST)

bench: $(STAMP)
	$(BIN)/python benchmarks/env_throughput.py --repeats 11 --out benchmarks/results/env_throughput.json
	$(BIN)/python benchmarks/update_latency.py --repeats 11 --out benchmarks/results/update_latency.json

clean:
	rm -rf $(VENV) runs
