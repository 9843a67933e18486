# The two commands a user needs: `make demo` and `make test`.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
LAB_STAMP := $(VENV)/.installed-notebooks

.PHONY: demo test test-stress lint notebooks lab bench clean venv

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(BIN)/python -m blf_drake run paper --json results/paper.json --plots results

# ruff, and the import contracts of pyproject.toml ([tool.importlinter]).
lint: $(STAMP)
	$(BIN)/ruff check blf_drake tests notebooks
	$(BIN)/lint-imports

notebooks: $(STAMP)
	$(BIN)/python -m blf_drake.outputs.notebook_runner --output-dir results/notebooks notebooks/*.ipynb

# JupyterLab (the `notebooks` extra) in the same .venv, on the notebooks.
$(LAB_STAMP): $(STAMP)
	$(BIN)/pip install --quiet -e '.[test,notebooks]'
	touch $(LAB_STAMP)

# Jupyter refuses to run as root unless told to (as in a container).
lab: $(LAB_STAMP)
	$(BIN)/jupyter lab notebooks/ $(if $(filter 0,$(shell id -u)),--allow-root)

test: $(STAMP) lint
	$(BIN)/python -m pytest -q

# The tests marked `concurrency` (processes, signals, sockets, timing),
# STRESS_RUNS times in a row beside a CPU hog per core: run it before landing
# such a test.
STRESS_RUNS ?= 20
test-stress: $(STAMP)
	$(BIN)/python tests/stress.py --runs $(STRESS_RUNS)

bench: $(STAMP)
	$(BIN)/python -m blf_drake.bench --json results/bench.json --scaling

clean:
	rm -rf $(VENV) results build *.egg-info
