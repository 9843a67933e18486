# The two commands a user needs: `make demo` and `make test`.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint notebooks bench clean venv

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(BIN)/python -m blf_drake run paper --json results/paper.json --plots results

lint: $(STAMP)
	$(BIN)/ruff check blf_drake tests notebooks

notebooks: $(STAMP)
	$(BIN)/python -m blf_drake.notebook_runner --output-dir results/notebooks notebooks/*.ipynb

test: $(STAMP) lint
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python -m blf_drake.bench --json results/bench.json --scaling

clean:
	rm -rf $(VENV) results build *.egg-info
