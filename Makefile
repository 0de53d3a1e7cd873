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

.PHONY: all venv demo test test-python generate check-generated clean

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

test-python: $(STAMP)
	$(PY) -m pytest

# the firmware tests need the AVR toolchain and simavr: firmware-toolchain installs them when missing
test: firmware-toolchain check-generated test-python

clean:
	rm -rf build out .pytest_cache .hypothesis

include firmware/firmware.mk
