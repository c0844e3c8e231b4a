# Two commands do all set-up on a fresh machine:
#   make run   - creates .venv, installs mmtele, runs the thesis experiment into runs/paper/
#   make test  - installs the test tools if missing, runs the whole suite
# (make run replaces its own previous runs/paper/, and only the files that run wrote)
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
SCENARIO ?= paper

.PHONY: run test test-busy test-long test-netns lint bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# the package with every extra that is a plain pip package, so that every command the README
# lists works after make run (pip install mmtele alone does the main job, mmtele run)
$(VENV)/.base: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[live,bag,view,mujoco,omega,franka,franka-sim,ros2,sweep,pandas]'
	touch $@

$(VENV)/.dev: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[live,bag,view,mujoco,omega,franka,franka-sim,ros2,sweep,pandas,dev]'
	touch $(VENV)/.base $@

run: $(VENV)/.base
	$(BIN)/mmtele run $(SCENARIO) --force

# the suite with two CPU-bound processes beside it, for the length of the suite
test-busy: $(VENV)/.dev
	$(BIN)/python tests/under_load.py -n 2 -- $(BIN)/python tests/suite.py

# the real-time tests one at a time, the rest on worker processes (tests/suite.py)
test: $(VENV)/.dev
	$(BIN)/python tests/suite.py

# the MuJoCo study's cases as tests (about 3 minutes on 2 cores)
test-long: $(VENV)/.dev
	$(BIN)/python -m pytest -m long

# two hosts on one machine: the sides and the relay in network namespaces, with TLS (root)
test-netns: $(VENV)/.dev
	$(BIN)/python -m pytest -m netns -p no:cacheprovider

lint: $(VENV)/.dev
	$(BIN)/ruff check src tests benchmarks examples
	$(BIN)/mypy
	$(BIN)/lint-imports

bench: $(VENV)/.dev
	$(BIN)/python benchmarks/run.py
	$(BIN)/python benchmarks/live_latency.py
	$(BIN)/python benchmarks/live_tick.py
	$(BIN)/python benchmarks/live_auth.py

clean:
	rm -rf $(VENV) runs build src/*.egg-info
	find src tests benchmarks examples -name __pycache__ -type d -prune -exec rm -rf {} +
