# Two commands for a fresh machine (Debian 12, Python 3.11, package registries only):
#   make run    set up (if needed) and fly the default scenario: python bringup/run_all.py
#   make test   set up (if needed) and run the whole test suite
# Set-up is idempotent: with nothing changed a second call installs nothing.

PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
INSTALLED := $(VENV)/.lander-installed
ARGS ?=
PYTEST_ARGS ?=

.PHONY: setup run test lint bench clean-runs

setup: $(INSTALLED)
	@$(PY) tools/build_interfaces.py

$(INSTALLED): requirements.txt constraints.txt pyproject.toml
	@echo "setup: creating $(VENV) and installing the pinned dependencies (ROS 2 Jazzy wheels,"
	@echo "setup: pybullet, cvxpy, ...: about 1 GB; 1-3 minutes on a fresh machine)"
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --progress-bar on --disable-pip-version-check -r requirements.txt -c constraints.txt
	@echo "setup: installing the project itself (editable)"
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	@echo "setup: dependencies in place; next, the lander_msgs interfaces (about 20 s to 2 minutes the first time)"
	@touch $@

run: setup
	$(PY) bringup/run_all.py $(ARGS)

test: setup
	$(PY) -m pytest $(PYTEST_ARGS)

lint: setup
	$(VENV)/bin/ruff check .

bench: setup
	$(PY) bench/bench_guidance.py
	$(PY) bench/bench_sim.py
	$(PY) bench/bench_control.py

clean-runs:
	rm -rf runs
