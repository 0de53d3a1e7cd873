# npulse — top-level targets. `make demo` and `make test` work on a fresh machine: they create .venv
# and install what they need first.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
NPULSE := $(VENV)/bin/npulse
STAMP  := $(VENV)/.installed
CODEBOOKS := $(wildcard codebooks/*.yaml codebooks/examples/*.yaml codebooks/fast/*.yaml)
FIRMWARE_CODEBOOK := codebooks/paper-90.yaml
# extras installed into .venv (live: ROS 2 bags, dv://; gcs: MAVProxy for its test); CI adds `learn` (torch, CPU) so the learned detector's torch tests run
EXTRAS ?= test,live,gcs

.PHONY: all venv demo test test-python test-firmware-builds generate check-generated clean

all: venv

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[$(EXTRAS)]'
	touch $(STAMP)

venv: $(STAMP)

generate: $(STAMP)
	$(NPULSE) codegen --firmware-codebook $(FIRMWARE_CODEBOOK) $(CODEBOOKS)

check-generated: $(STAMP)
	$(NPULSE) codegen --check --firmware-codebook $(FIRMWARE_CODEBOOK) $(CODEBOOKS)

demo: $(STAMP)
	$(NPULSE) demo

# pytest-xdist workers for `make test` (auto: one per CPU; TEST_JOBS=0 runs serially). --dist loadfile:
# each test file runs whole in one worker, so its module fixtures (builds into its own build/ folder,
# a Dask cluster, the wheel) run once; builds shared across files take tests/firmware/fwsim.py's lock
TEST_JOBS ?= auto
PYTEST_JOBS := $(if $(filter 0,$(TEST_JOBS)),,-n $(TEST_JOBS) --dist loadfile)

test-python: $(STAMP)
	$(PY) -m pytest $(PYTEST_JOBS)

# the firmware builds the tests of many files share, made once before pytest (with both cores);
# the tests' own `make` then finds them up to date
test-firmware-builds: firmware-toolchain
	$(MAKE) -s -j2 $(FW_HEX) $(FW_HARNESS) $(FW_NATIVE)/run_tests $(FW_FLOAT5_CLI) $(FW_REPLAY)

# the firmware tests need the AVR toolchain and simavr: firmware-toolchain installs them when missing
test: firmware-toolchain check-generated test-firmware-builds test-python

clean:
	rm -rf build out .pytest_cache .hypothesis

include firmware/firmware.mk
