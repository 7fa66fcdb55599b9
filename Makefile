# solartrack: the README's two commands are `make demo` and `make test`. Both run the set-up
# first; it is idempotent and takes about a second when nothing changed.

SHELL := /bin/bash
.DEFAULT_GOAL := help
export SOLARTRACK_VENV ?= $(CURDIR)/.venv
VENV := $(SOLARTRACK_VENV)

.PHONY: help setup demo test test-fast lint freeze firmware clean

help:  ## List the targets.
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | sed -E 's/:.*## /\t/' | expand -t 12

setup:  ## Create .venv, install pinned deps, build solartrack_msgs, install the packages.
	@scripts/setup.sh

demo: setup  ## Run the main job: a simulated tracking run and its report (scripts/demo.sh).
	@scripts/demo.sh

test: setup  ## Lint and run the whole test suite (what CI runs, via .ci/run).
	@scripts/run_tests.sh

test-fast: setup  ## The test suite without the slow tests (colcon build from a clean copy).
	@scripts/run_tests.sh -m 'not slow'

lint: setup  ## Only the linters: ruff, then ament_flake8 and ament_pep257.
	@scripts/run_tests.sh test/infra/test_lint.py

freeze:  ## Rewrite requirements/constraints.txt from the venv (after changing requirements).
	@$(VENV)/bin/python scripts/freeze_constraints.py

firmware:  ## Build both firmware images (Nucleo-F411RE, QEMU) into firmware/build/ (arm-none-eabi-gcc).
	@$(MAKE) --no-print-directory -C firmware -j2 nucleo qemu

clean:  ## Remove colcon's build/, install/ and log/ trees (never the venv).
	rm -rf build install log
