# quartercar: `make demo` sets everything up and runs the report's study; `make test` runs the tests.
SHELL := /bin/bash
.SHELLFLAGS := -o pipefail -c
PYTHON ?= python3.11
VENV   := $(CURDIR)/.venv
WS     := $(CURDIR)/ros2_ws
# Every recipe sees the venv first on PATH and, once built, the colcon overlay.
ENV    := PATH="$(VENV)/bin:$$PATH" ROS_AUTOMATIC_DISCOVERY_RANGE="$${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
SOURCE := . $(WS)/install/setup.sh
SOURCES := $(shell find src -name '*.py' -o -name 'package.xml' -o -name 'setup.cfg' -o -name '*.yaml' -o -name '*.md' \
	| grep -v /test/)

.PHONY: setup build demo test bench clean
.DEFAULT_GOAL := demo

setup: $(VENV)/.installed

$(VENV)/.installed: requirements.txt
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --disable-pip-version-check -r requirements.txt
	touch $@

build: $(WS)/install/.built

# --symlink-install: edits under src/ take effect without a rebuild.
$(WS)/install/.built: $(VENV)/.installed $(SOURCES)
	cd $(WS) && $(ENV) COLCON_DEFAULTS_FILE=$(WS)/colcon_defaults.yaml colcon build --symlink-install \
		--event-handlers console_direct- summary- 2>&1 | grep -v '^$$' | tail -n 3
	@cd $(WS) && $(ENV) colcon list --base-paths ../src | awk '{print}; $$3 != "(ros.ament_python)" {bad=1} END {if (bad) {print "not all packages are ros.ament_python"; exit 1}}'
	@# Byte-compiled once here: with PYTHONDONTWRITEBYTECODE set, every node process would compile them again.
	$(VENV)/bin/python -m compileall -q -j 0 src examples
	touch $@

demo: build
	$(ENV) sh -c '$(SOURCE) && quartercar study'

# One style, checked first: ruff (configured in pyproject.toml). Then the tests on TEST_WORKERS pytest-xdist
# workers, a module per worker at a time (each module leases its own ROS domain: conftest.py), the slowest
# modules first (conftest.py's SLOWEST_FIRST, in collection order).
TEST_WORKERS ?= 2
test: build
	$(VENV)/bin/ruff check --no-cache .
	$(ENV) sh -c '$(SOURCE) && python -m pytest -q -n $(TEST_WORKERS) --dist loadfile --no-loadscope-reorder'

bench: build
	$(ENV) sh -c '$(SOURCE) && python -m bench'

clean:
	rm -rf $(WS)/build $(WS)/install $(WS)/log
