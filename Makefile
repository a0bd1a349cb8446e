# make demo : check (and install) what the system must provide, install into .venv if needed, then run the main
#             job on the embedded default contest.
# make test : the same checks (and chromium), install into .venv if needed, then run the test suite.
# make test-fast : the same, but only the tests not marked slow: the quick loop while working.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
DEMO   ?= demo
# Test processes (pytest-xdist; 0: all in this one): a test file at a time each, so its module fixtures are made once,
# in the order tests/conftest.py gives (longest first), not xdist's (most tests first), so both finish together.
PYTEST_JOBS ?= 2
PYTEST := $(BIN)/python -m pytest -q -n $(PYTEST_JOBS) --dist loadfile --no-loadscope-reorder

.PHONY: demo test test-fast install clean system-demo system-test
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

# bubblewrap (and chromium for the tests) from the system package manager when root or passwordless sudo allows it;
# else one line saying what to run, and make stops.
system-demo system-test:
	@PYTHON='$(PYTHON)' VENV='$(VENV)' $(SHELL) tools/system-deps.sh $(@:system-%=%)

clean:
	rm -rf $(VENV) $(DEMO) .pytest_cache
