PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DEV_STAMP := $(VENV)/.installed-dev

.PHONY: demo test lint bench bench-quick clean report-check docs

# What make demo needs: parapath and its dependencies, without byte-compiling them all
# (Python compiles what a run imports, once; most of plotly's and dask's files never are).
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --no-compile -e .
	touch $(STAMP)

# make test also needs the dev tools (pytest, ruff, mypy, hypothesis, import-linter, the
# notebook runner) and the docs tools (tests/test_docs.py builds the site).
$(DEV_STAMP): $(STAMP)
	$(BIN)/pip install --quiet -e '.[dev,docs]'
	touch $(DEV_STAMP)

demo: $(STAMP)
	$(BIN)/parapath paper --out results/paper

# Every report in headless Chromium (docs/reports.md): REPORTS="results/paper other/folder".
REPORTS ?= results/paper
report-check: $(STAMP)
	@test -f results/paper/report.html || $(MAKE) demo
	$(BIN)/python -m parapath.reporting.browser_check $(REPORTS)

# The documentation site into site/, offline and strict (mkdocs.yml): a broken link, a missing
# reference or a docstring warning fails. It runs the tutorial notebook (docs/hooks.py).
# make test builds it too (tests/test_docs.py).
docs: $(DEV_STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

test: $(DEV_STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy
	$(BIN)/lint-imports
	$(BIN)/pytest -q -n 2 --dist loadfile

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_kinematics.py
	$(BIN)/python benchmarks/bench_dynamics.py
	$(BIN)/python benchmarks/bench_problem.py
	$(BIN)/python benchmarks/bench_compiled.py
	$(BIN)/python benchmarks/bench_optimizers.py
	$(BIN)/python benchmarks/bench_time_optimal.py
	$(BIN)/python benchmarks/bench_animation.py
	$(BIN)/python benchmarks/bench_view3d.py
	$(BIN)/python benchmarks/bench_delta.py
	$(BIN)/python benchmarks/bench_mjcf.py
	$(BIN)/python benchmarks/bench_mjcf_solves.py
	$(BIN)/python benchmarks/bench_sweep.py

# The headline table (evaluations/s, inverse dynamics, Table 2, parapath paper warm and
# cold) in one run of about 3 min, as ratios to the reference machine (docs/kernels.md).
bench-quick: $(STAMP)
	$(BIN)/python benchmarks/bench_quick.py

clean:
	rm -rf $(VENV) results build site src/*.egg-info .pytest_cache .ruff_cache
