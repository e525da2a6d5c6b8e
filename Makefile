# Two commands for a fresh machine; each does its own set-up first.
#   make demo   the whole deployment in the simulator, end to end, with a report (runs/demo-<time>)
#   make test   lint, format check and the whole test suite
#   make rooms  renders every room with both robots into runs/rooms/ (contact_sheet.png)
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.camservo-installed

.PHONY: demo rooms test test-fast bench bench-detector setup clean

setup: $(STAMP)

# torch first, from this machine's disk (DESIGN.md section 9); then the laptop side and
# the dev tools, pinned in pyproject.toml (the robot's own computer needs only
# `pip install "camservo[agent]"`).
$(STAMP): pyproject.toml Makefile
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet torch==2.14.1 torchvision==0.29.1
	# A venv made before this has Ultralytics' opencv-python build, installed with
	# --no-deps: the very files of ultralytics-opencv-headless under another name. Gone
	# first, so one distribution owns them (on a fresh venv this only warns).
	$(BIN)/pip uninstall --quiet --yes ultralytics
	$(BIN)/pip install --quiet -e ".[laptop,dev]"
	# The GUI's browser tests drive Debian's chromium (Playwright's own download fails here).
	test -x /usr/bin/chromium || (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium)
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/camservo demo --out runs/demo-$$(date +%Y%m%d-%H%M%S)

rooms: $(STAMP)
	$(BIN)/camservo sim snapshot --all --out runs/rooms

# Three workers on the two cores, a test file each at a time (a file's tests share its
# fixtures): many tests wait in real time (served simulators, signals, browsers), and a
# third worker fills those waits (the whole suite in 670.6 s of pytest on three, 774.0 s
# on two with a demo 30 s shorter; docs/results/architecture.md). The longest files go first
# (tests/conftest.py): two workers start the end-to-end demo and the benchmarks' tiny runs
# at once, and the third runs the rest beside them.
PYTEST := $(BIN)/python -m pytest -n 3 --dist loadfile --no-loadscope-reorder

# Bytecode caches on for the tests, where a machine turns them off: without them every
# run, and every camservo process a test starts, compiles the sources again (and pytest
# rewrites every test module's asserts again: 6 of the fast lane's 13 s of collection).
test test-fast: export PYTHONDONTWRITEBYTECODE =

test: $(STAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff format --check src tests benchmarks
	$(PYTEST)

# The inner loop, at most 2 minutes on 2 cores: the same checks without the tests marked
# slow (those train real networks or run for seconds in real time; make test runs them),
# and half as many fuzz cases (make test tries them all).
test-fast: export CAMSERVO_FUZZ_SCALE = 0.5
test-fast: $(STAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff format --check src tests benchmarks
	$(PYTEST) -m "not slow" -q --durations=10

bench: $(STAMP)
	$(BIN)/python -m benchmarks run sim_render --force

# Hours on 2 cores: every room with both robots (docs/results/detector.md).
bench-detector: $(STAMP)
	$(BIN)/python -m benchmarks run detector --force

clean:
	rm -rf $(VENV) runs test-artifacts
