# Entry points for a newcomer: `make demo` (set up, then the main job) and `make test` (set up, then the
# whole test suite). `make setup` alone creates/updates .venv/ (Python 3.12); it is a no-op when up to date.
# Pass PYTHON=/path/to/python3.12 to choose the interpreter.
SHELL := /bin/bash
VENV := .venv
PY := $(VENV)/bin/python

.PHONY: help setup test demo bench

help:
	@echo "make setup   create/update the Python 3.12 venv at $(VENV)/ (pinned requirements + this package)"
	@echo "make demo    setup, then the main job"
	@echo "make test    setup, then the full test suite"
	@echo "make bench   setup, then every bench/*.py"

setup:
	@bash scripts/setup_env.sh

# The suite runs the node functions on CasADi's SX virtual machine (the same values to the bit as the compiled
# ones, which test_codegen.py checks): its many subjects and settings would each compile for minutes.
test: setup
	JOG_PREDICTION_COMPILE=0 $(PY) -m pytest test -q --durations=25

# The main job: the thesis's straight one-stride jog (config/tasks/straight_stride.yaml) solved end to end into
# bags/straight_stride/ (rosbag2 MCAP), then audited and plotted into bags/figures/straight_stride/.
demo: setup
	@mkdir -p bags
	$(VENV)/bin/jog-predict solve config/tasks/straight_stride.yaml --out bags --overwrite
	$(VENV)/bin/jog-analyze bags/straight_stride --plots bags/figures/straight_stride

bench: setup
	@set -e; found=0; for f in bench/*.py; do \
	    [ -e "$$f" ] || continue; found=1; echo "== $$f"; $(PY) "$$f"; \
	done; [ $$found = 1 ] || echo "no bench/*.py scripts yet"
