# The pipeline, stage by stage: parameters -> strategies -> models -> engines -> results -> report.
# `make verify` and `make test` each create the pinned venv on their own.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
HRC    := $(BIN)/hrc
STAMP  := $(VENV)/.installed

.DEFAULT_GOAL := help
.PHONY: help setup test test-all coverage lint verify models docs check-models sweep tables figures bench beyond clean

help:  ## list the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  make %-13s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml requirements.lock
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet -c requirements.lock -e '.[test]'
	touch $(STAMP)

setup: $(STAMP)  ## create .venv with the pinned dependencies and the hrc command

# Two tiers (docs/development.md): the fast one for the edit loop, both in CI. Which tests
# are slow, and why, is said once in tests/conftest.py (SLOW_TIER). Two xdist workers, one
# module per worker at a time (module fixtures are built once).
PYTEST := $(BIN)/pytest -q --durations=15 -n 2 --dist loadscope

test: $(STAMP)  ## the fast tier: every behaviour on small models (~2 min on 2 cores)
	$(PYTEST)

test-all: $(STAMP)  ## both tiers (CI): adds 100-round models, real sweeps, PRISM, Dask, Chromium
	$(PYTEST) --runslow

# coverage: the fast tier, then the slow tier alone (together: the full suite, run once)
SLOW_ONLY := -m "slow or prism or dask or browser"

coverage: $(STAMP)  ## coverage of generator/ by the fast tier, as % of the lines the full suite covers
	rm -f .coverage.fast .coverage.slow
	COVERAGE_FILE=.coverage.fast $(BIN)/pytest -q -n 2 --dist loadscope --cov=generator --cov-report=
	COVERAGE_FILE=.coverage.slow $(BIN)/pytest -q -n 2 --dist loadscope --runslow $(SLOW_ONLY) --cov=generator --cov-report=
	$(BIN)/python tests/tier_coverage.py .coverage.fast .coverage.fast .coverage.slow --min 85

lint: $(STAMP)  ## ruff check and ruff format --check (rules and line length: pyproject.toml)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

models: $(STAMP)  ## render templates/ into models/ (hrc render) and the model reference
	$(HRC) render
	$(HRC) docs

docs: $(STAMP)  ## write docs/model-reference.md from the rendered models (hrc docs)
	$(HRC) docs

check-models: $(STAMP)  ## fail if committed models/ differ from a fresh render
	$(HRC) render --check

sweep: $(STAMP)  ## run the default paper sweep into results/
	$(HRC) sweep --results results

tables: $(STAMP)  ## collate results/records into results/tables
	$(HRC) tables

figures: $(STAMP)  ## draw results/figures
	$(HRC) figures

# --results results: make verify (re)writes the committed paper evidence by name; a bare
# `hrc verify` whose inputs differ from results/tables/inputs.json writes to results/runs/
verify: $(STAMP)  ## CI gate: render check, sweep, requirements, goldens, report
	$(HRC) verify --results results

beyond: $(STAMP)  ## optimality gap and task-mix robustness into results/beyond/ (~10 min)
	$(HRC) beyond

bench: $(STAMP)  ## print speed and memory figures (no asserts), write results/bench/
	$(HRC) bench

clean:  ## remove the venv and caches (not committed results)
	rm -rf $(VENV) results/cache .pytest_cache .coverage.fast .coverage.slow
