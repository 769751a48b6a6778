# Two commands do all the set-up on a fresh clone: `make sim` and `make test`.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin

.PHONY: sim test lint typecheck pytest bench soak clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: $(BIN)/python setup.cfg pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[sim,plot]'
	touch $@

$(VENV)/.installed-test: $(BIN)/python setup.cfg pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[test,sim,plot]'
	touch $@ $(VENV)/.installed

sim: $(VENV)/.installed
	$(BIN)/reefglider-sitl $(SIM_ARGS)

lint: $(VENV)/.installed-test
	$(BIN)/ruff check autopilot sitl gcs_scripts tests bench

typecheck: $(VENV)/.installed-test
	$(BIN)/mypy autopilot sitl

pytest: $(VENV)/.installed-test
	$(BIN)/python -m pytest $(PYTEST_ARGS)

test: lint typecheck pytest

# Issue 14 item 7: 24 h of vehicle time in lockstep, a ground station connected, a mission
# repeating (SOAK_ARGS=--minutes 10 for a short one).
soak: $(VENV)/.installed-test
	$(BIN)/python bench/soak.py $(or $(SOAK_ARGS),--hours 24)

clean:
	rm -rf $(VENV) build *.egg-info .mypy_cache .pytest_cache .ruff_cache
