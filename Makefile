# ftnav: `make demo` and `make test` work as the first command on a fresh machine.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-$(shell cat pyproject.toml | sha1sum | cut -c1-12)

.PHONY: demo test lint bench bench-quick scale clean

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[dev,mcap,gym,dask,anim,live,logs]"
	@rm -f $(VENV)/.installed-*; touch $(STAMP)

$(VENV)/.bench-installed: $(STAMP)
	$(BIN)/python -m pip install -q -e ".[bench]"
	@touch $@

# ir-sim and irsim-x both install the package `irsim`: ir-sim gets its own environment
.venv-irsim/.installed: pyproject.toml
	@test -x .venv-irsim/bin/python || $(PY) -m venv .venv-irsim
	.venv-irsim/bin/python -m pip install -q --upgrade pip
	.venv-irsim/bin/python -m pip install -q -e ".[bench-irsim]"
	@touch $@

demo: $(STAMP)
	$(BIN)/ftnav run default --out out/demo

test: $(STAMP)
	$(BIN)/python -m ftnav.warmup
	$(BIN)/python -m pytest -x -n 2 -p no:cacheprovider

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/mypy src/ftnav --ignore-missing-imports

bench: $(VENV)/.bench-installed .venv-irsim/.installed
	$(BIN)/python benchmarks/run_all.py

bench-quick: $(VENV)/.bench-installed .venv-irsim/.installed
	$(BIN)/python benchmarks/run_all.py --quick

clean:
	rm -rf out .pytest_cache
