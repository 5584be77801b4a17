# Two commands on a fresh clone: `make run` and `make test`. Both create .venv when missing.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup run test test-fast lint bench clean

setup: $(STAMP)

$(STAMP): setup.py setup.cfg package.xml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -qq --upgrade "pip>=23"
	$(BIN)/python -m pip install -qq -e ".[test,export]"
	touch $(STAMP)

# The graph on the sample at its flight point, with its ascent played as telemetry to the live
# flight margin (the report shows the envelope), then the whole ascent offline: the minimum
# margin, where it occurs and the paper's Table 1 there (the committed trajectory: no RocketPy).
run: setup
	$(BIN)/launchdiv run --trajectory config/sample_trajectory.csv
	$(BIN)/launchdiv envelope config/sample_vehicle.yaml --trajectory config/sample_trajectory.csv

test: setup
	$(BIN)/python -m pytest -q

# Everything that starts no ROS node and is not slow: the numerics, the bag, the CLI.
test-fast: setup
	$(BIN)/python -m pytest -q -m "not ros and not slow"

lint: setup
	$(BIN)/ruff check .

bench: setup
# Every benchmark runs and prints its figures; the exit status says whether any target was missed.
	status=0; for b in bench/bench_*.py; do $(BIN)/python $$b || status=1; done; exit $$status

clean:
	rm -rf $(VENV) build install log *.egg-info
