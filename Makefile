# One-command set-up, test and run for isac-uav. Needs Python >= 3.11 with venv (Debian/Ubuntu:
# apt-get install python3-venv). Everything else comes from PyPI, pinned in requirements.txt.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
ENV := scripts/isac-env
OUT ?= runs/demo
PYTEST_ARGS ?=
VENV_STAMP := $(VENV)/.requirements-installed
BUILD_STAMP := ros_ws/install/.isac-built
# The real ros2 CLI, launch and launch_ros (from their public sources), for the tests of what the
# README promises on a ROS install; installed into the venv where this folder exists (a machine
# with a ROS 2 install has them already, and without either those tests skip, saying why).
ROS2TOOLS ?= ../shared/ros2tools
ROS2_STAMP := $(VENV)/.ros2-tools-installed
SOURCES := $(shell find ros_ws/src -type f \( -name '*.py' -o -name '*.xml' -o -name '*.cfg' -o -name '*.yaml' -o -name '*.launch.py' \) -not -path '*/__pycache__/*') $(wildcard ros_ws/src/*/resource/*)

.PHONY: setup ros2-tools test test-unit test-browser browser-setup lint typecheck colcon-test mutate docs demo figures bench clean

setup: $(BUILD_STAMP)

$(VENV_STAMP): requirements.txt
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "error: Python >= 3.11 is needed, found " + sys.version.split()[0])'
	@test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --disable-pip-version-check -q -r requirements.txt
	@touch $@

# colcon puts each package's executables into ros_ws/install/<pkg>/lib/<pkg>/, where ros2 run looks.
$(BUILD_STAMP): $(VENV_STAMP) $(SOURCES)
	source $(VENV)/bin/activate && cd ros_ws && colcon build --event-handlers console_direct-
	@touch $@

ros2-tools: $(VENV_STAMP)
	@if [ -f $(ROS2TOOLS)/install.sh ] && [ ! -f $(ROS2_STAMP) ]; then \
	  bash $(ROS2TOOLS)/install.sh $(VENV) && touch $(ROS2_STAMP); \
	elif [ ! -f $(ROS2TOOLS)/install.sh ]; then \
	  echo "note: no $(ROS2TOOLS)/install.sh: the tests of ros2 launch and the ros2 CLI use a ROS install, or skip"; \
	fi

# The whole suite, in parallel: a test file's tests stay on one worker (they share its fixtures),
# and each worker has a DDS domain of its own. TEST_WORKERS=0 runs it in this process alone.
TEST_WORKERS ?= 3
test: setup ros2-tools
	$(ENV) python -m pytest tests -m 'not browser' $(if $(filter 0,$(TEST_WORKERS)),,-n $(TEST_WORKERS) --dist loadfile) $(PYTEST_ARGS)

# The live view in a real browser (tests/test_browser.py): Foxglove Studio 1.48's web app from npm
# (tests/browser/package-lock.json pins it, React and puppeteer-core) in Debian's Chromium, which is
# installed by name (Debian's archive keeps only its newest security build of Chromium; the test
# records the version it ran). Screenshots in build/browser/.
BROWSER_STAMP := tests/browser/node_modules/.isac-installed
browser-setup: $(BROWSER_STAMP)
	@command -v chromium >/dev/null || { \
	  if [ "$$(id -u)" = 0 ]; then \
	    DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium >/dev/null || \
	    { apt-get update -q >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium >/dev/null; }; \
	  else echo "error: Chromium is missing: sudo apt-get install chromium" >&2; exit 1; fi; }
	@chromium --version

$(BROWSER_STAMP): tests/browser/package.json tests/browser/package-lock.json
	cd tests/browser && npm ci --no-audit --no-fund
	@touch $@

test-browser: setup browser-setup
	ISAC_BROWSER_REQUIRED=1 $(ENV) python -m pytest tests -m browser $(PYTEST_ARGS)

# The tests that need no rclpy context and no process (tests/conftest.py holds each to its tier).
# The unit tier is CPU alone: one worker per core. UNIT_WORKERS=0 runs it in this process alone.
UNIT_WORKERS ?= 2
test-unit: setup
	$(ENV) python -m pytest tests --tier unit $(if $(filter 0,$(UNIT_WORKERS)),,-n $(UNIT_WORKERS) --dist loadfile) $(PYTEST_ARGS)

demo: setup
	$(ENV) python -m isac_bringup.run --out $(OUT)

figures: setup
	$(ENV) isac-reproduce --out runs/figures

# ruff, configured once in ruff.toml: the linter, and the formatter's check (ruff format to apply).
lint: $(VENV_STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

# mypy over the core modules (mypy.ini lists them).
typecheck: $(VENV_STAMP)
	$(VENV)/bin/mypy

# What colcon test runs on a ROS install: each package's test/ (its manifest names what it imports,
# its console scripts resolve; tests/package_checks.py). The behaviour suite is make test.
colcon-test: setup
	$(ENV) bash -c 'cd ros_ws && colcon test --event-handlers console_direct- --return-code-on-test-failure && colcon test-result --verbose'

# Mutation testing of the core modules against the unit tier (cosmic-ray; not in CI: minutes per
# module). Writes docs/mutation.md. MUTATE_MODULES='slots model' for some of them.
MUTATE_MODULES ?=
mutate: setup
	$(VENV)/bin/python -m pip install --disable-pip-version-check -q -r requirements-mutate.txt
	$(ENV) python scripts/mutate.py $(MUTATE_MODULES)

# The docs as a site in site/ (mkdocs, README.md as the home page); a broken link fails it.
docs: $(VENV_STAMP)
	$(VENV)/bin/python scripts/build_docs.py

bench: setup
	$(ENV) python -m bench

clean:
	rm -rf ros_ws/build ros_ws/install ros_ws/log $(VENV) build site
