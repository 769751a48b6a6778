# Two commands do all the set-up on a fresh clone: `make sim` and `make test`.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin

.PHONY: sim test lint typecheck pytest firmware firmware-test bench soak fuzz clean
FIRMWARE_BUILD := build/firmware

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

# MAVSDK 4.1's C++ core can die by a signal in its telemetry callback thread under heavy load,
# which would take the whole pytest process with it: its suite runs in a process of its own, run
# once more only when that process was killed by a signal (a failed assertion is a failure).
MAVSDK_SUITE := tests/clients/test_mavsdk.py
# The suite runs on one pytest-xdist worker a core (at most 4), each test file on one worker (the
# flights a file's tests share are flown once); PYTEST_WORKERS=0 runs it in this process.
PYTEST_WORKERS ?= auto

pytest: $(VENV)/.installed-test
ifeq ($(PYTEST_ARGS),)
	$(BIN)/python -m pytest --durations=25 --ignore=$(MAVSDK_SUITE) \
	  --numprocesses=$(PYTEST_WORKERS) --maxprocesses=4 --dist=loadfile
	$(BIN)/python -m pytest $(MAVSDK_SUITE) || { status=$$?; test $$status -gt 128 && \
	  echo "MAVSDK suite killed by signal $$((status - 128)): running it once more" && \
	  $(BIN)/python -m pytest $(MAVSDK_SUITE); }
else
	$(BIN)/python -m pytest $(PYTEST_ARGS)
endif

# The firmware's host build (core, host firmware for `reefglider-sitl --mcu firmware`, unit
# tests) with the cmake of the test extra; then the Cortex-M7 cross-compile where
# arm-none-eabi-g++ is installed (skipped, and said so, where it is not).
firmware: $(VENV)/.installed-test
	$(BIN)/cmake -S firmware -B $(FIRMWARE_BUILD) -DPython3_EXECUTABLE=$(abspath $(BIN)/python) > /dev/null
	$(BIN)/cmake --build $(FIRMWARE_BUILD) -j2

firmware-test: firmware
	$(FIRMWARE_BUILD)/firmware_tests
	firmware/tools/cross_size.sh $(FIRMWARE_BUILD)/cortex-m7 $(FIRMWARE_BUILD)/generated/mavlink
	@if command -v cppcheck > /dev/null; then \
	  cppcheck --error-exitcode=1 --enable=warning,style,performance,portability --std=c++17 -q \
	    --suppress=missingIncludeSystem -I firmware/core -I firmware/host \
	    firmware/core firmware/host firmware/teensy && echo "firmware: cppcheck clean"; \
	else echo "firmware: SKIPPED cppcheck: not installed (apt-get install cppcheck)"; fi

test: lint typecheck firmware-test pytest

# Issue 14 item 7: 24 h of vehicle time in lockstep, a ground station connected, a mission
# repeating (SOAK_ARGS=--minutes 10 for a short one).
soak: $(VENV)/.installed-test
	$(BIN)/python bench/soak.py $(or $(SOAK_ARGS),--hours 24)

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
