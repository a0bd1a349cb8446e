# make demo : check (and install) what the system must provide, install into .venv if needed, then run the main
#             job on the embedded default contest.
# make test : the same checks (and chromium), install into .venv if needed, then run the test suite.
# make test-fast : the same, but only the tests not marked slow: the quick loop while working.
# make test-floors : the tests not marked slow, in .venv-floors where every dependency of pyproject.toml (and of
#             its test extra) is installed at exactly its floor (tools/floors.py writes the constraints), in one
#             process. That subset (about 500 tests, a few minutes) is the quick loop's: it holds every module's own
#             tests, and tools/modules_seen.py fails the run if a module of harness/ or solvers/ was never imported
#             by it; the slow tests are larger runs of the same code (longer videos, whole contests), left out to
#             keep CI within its time.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
DEMO   ?= demo
# Test processes (pytest-xdist; 0: all in this one): a test file at a time each, so its module fixtures are made once,
# in the order tests/conftest.py gives (longest first), not xdist's (most tests first), so both finish together.
PYTEST_JOBS ?= 2
# pytest keeps each test module as rewritten for its assertions in tests/__pycache__ (git ignores it); where
# PYTHONDONTWRITEBYTECODE is set, as in some containers, it cannot, and each process rewrites every test module at
# each collection again (about 9 CPU-s a process, each xdist worker collecting). The test targets let it write.
KEEP_PYC := PYTHONDONTWRITEBYTECODE=
PYTEST := $(KEEP_PYC) $(BIN)/python -m pytest -q -n $(PYTEST_JOBS) --dist loadfile --no-loadscope-reorder

FLOORS_VENV := .venv-floors
FLOORS_STAMP := $(FLOORS_VENV)/.installed

.PHONY: demo test test-fast test-floors install clean system-demo system-test
# Prerequisites are made in the order written, even under -j: the system check comes before anything else.
.NOTPARALLEL:

install: $(STAMP)

# Re-installs only when pyproject.toml changes: a few seconds otherwise.
$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]' --config-settings editable_mode=compat
	touch $(STAMP)

demo: system-demo $(STAMP)
	$(BIN)/harness demo $(DEMO)

test: system-test $(STAMP)
	$(PYTEST)

test-fast: system-test $(STAMP)
	$(PYTEST) -m "not slow"

# Re-installs only when pyproject.toml changes. --only-binary: the floors are proved as users get them, from wheels.
$(FLOORS_STAMP): pyproject.toml tools/floors.py
	test -x $(FLOORS_VENV)/bin/python || $(PYTHON) -m venv $(FLOORS_VENV)
	$(FLOORS_VENV)/bin/python -m pip install -q --upgrade pip
	$(FLOORS_VENV)/bin/python tools/floors.py --extras test > $(FLOORS_VENV)/floors.txt
	$(FLOORS_VENV)/bin/python -m pip install -q --only-binary=:all: -r $(FLOORS_VENV)/floors.txt
	$(FLOORS_VENV)/bin/python -m pip install -q --no-deps -e . --config-settings editable_mode=compat
	$(FLOORS_VENV)/bin/python -m pip check
	touch $(FLOORS_STAMP)

test-floors: system-test $(FLOORS_STAMP)
	$(KEEP_PYC) PYTHONPATH=tools $(FLOORS_VENV)/bin/python -m pytest -q -n 0 -p modules_seen -m "not slow"

# bubblewrap (and chromium for the tests) from the system package manager when root or passwordless sudo allows it;
# else one line saying what to run, and make stops.
system-demo system-test:
	@PYTHON='$(PYTHON)' VENV='$(VENV)' $(SHELL) tools/system-deps.sh $(@:system-%=%)

clean:
	rm -rf $(VENV) $(FLOORS_VENV) $(DEMO) .pytest_cache
