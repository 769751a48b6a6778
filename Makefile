# Two commands do all the set-up on a fresh clone: `make sim` and `make test`.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin

.PHONY: sim test lint typecheck pytest bench fuzz clean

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

# Coverage-guided fuzzing (atheris) of the GCS endpoint, signed and not, the MCU link and the
# file readers, FUZZ_SECONDS each; prints libFuzzer's figures (inputs tried, coverage).
FUZZ_SECONDS ?= 120
$(VENV)/.installed-fuzz: $(BIN)/python setup.cfg pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[test,sim,fuzz]'
	touch $@ $(VENV)/.installed $(VENV)/.installed-test

fuzz: $(VENV)/.installed-fuzz
	for target in gcs gcs-signed mcu files; do \
		echo "== $$target"; \
		$(BIN)/python bench/fuzz.py --target $$target -- -max_total_time=$(FUZZ_SECONDS) \
			> $(VENV)/fuzz-$$target.log 2>&1; status=$$?; \
		grep -E "INITED|DONE|ERROR" $(VENV)/fuzz-$$target.log; \
		[ $$status -eq 0 ] || { tail -40 $(VENV)/fuzz-$$target.log; exit 1; }; \
	done

clean:
	rm -rf $(VENV) build *.egg-info .mypy_cache .pytest_cache .ruff_cache
