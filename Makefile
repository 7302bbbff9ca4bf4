# Quick start: `make demo` then `make test` (see README.md).
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
DEMO_MODEL ?= models/dubins/dubins_tanh_expr.yaml

.PHONY: demo test test-all bench table1 figures clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/pip install -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/pip install -e '.[test]'
	touch $@ $(VENV)/.installed

demo: $(VENV)/.installed
	$(BIN)/symbarrier verify $(DEMO_MODEL) --certificate demo_certificate.json --plot demo.png

test: $(VENV)/.installed-test
	$(BIN)/python -m pytest -ra -m "not slow"

test-all: $(VENV)/.installed-test
	$(BIN)/python -m pytest -ra

bench: $(VENV)/.installed-test
	$(BIN)/python scripts/bench_verifier.py

table1: $(VENV)/.installed-test
	$(BIN)/python scripts/reproduce_table1.py --seeds 3 --out out/table1_3seeds

clean:
	rm -rf $(VENV) demo.png demo_certificate.json .pytest_cache

figures: $(VENV)/.installed-test
	$(BIN)/python scripts/figures.py
