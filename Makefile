# Two commands do all the set-up on a fresh machine: `make demo` and `make test`.
# Another interpreter gets its own venv: `make test PYTHON=python3.10 VENV=.venv310`.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
DOCS_STAMP := $(VENV)/.docs-stamp
# Every package of a development install pinned (tools and libraries), so that lint, typecheck
# and test give the same result on any day; `make lock` rewrites it, `make test-latest` runs
# the suite on today's releases instead and names what moved.
CONSTRAINTS := requirements/constraints.txt
PIP_INSTALL = $(BIN)/python -m pip install --quiet -c $(CONSTRAINTS)

.PHONY: demo test test-fast test-versions test-latest test-oldest lock fuzz lint typecheck docs \
  bench clean browser

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

# Reinstall when the project's dependencies or their pins change.
$(STAMP): pyproject.toml $(CONSTRAINTS) | $(BIN)/python
	$(PIP_INSTALL) --upgrade pip
	$(PIP_INSTALL) -e '.[test,reference]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/handeye demo --overwrite

# The suite runs on TEST_WORKERS processes (pytest-xdist; default one per core, `auto`;
# TEST_WORKERS=0 runs it in this process). --dist loadgroup keeps the tests of each expensive
# session fixture on one worker (tests/conftest.py), so the fixture is computed once.
TEST_WORKERS ?= auto
PYTEST := $(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadgroup

# The whole suite, as CI runs it.
test: $(STAMP) browser
	$(PYTEST)

# The whole suite on each other supported Python (the oldest, 3.10, and 3.12), each in its own
# venv (.venv310, .venv312); the interpreter is pyenv's (`pyenv prefix 3.10`) or the first
# python3.10 / python3.12 on the PATH. A missing one fails, naming it.
TEST_VERSIONS ?= 3.10 3.12
test-versions:
	@set -e; for v in $(TEST_VERSIONS); do \
	  py=$$( { pyenv prefix $$v 2>/dev/null | sed 's|$$|/bin/python'$$v'|'; command -v python$$v; } \
	    | while read -r c; do [ -x "$$c" ] && { echo "$$c"; break; }; done ); \
	  [ -n "$$py" ] || { echo "test-versions: no Python $$v found (pyenv prefix $$v, python$$v on the PATH); install it, e.g. pyenv install $$v" >&2; exit 1; }; \
	  echo "== Python $$v: $$py"; \
	  $(MAKE) --no-print-directory test PYTHON=$$py VENV=.venv$$(echo $$v | tr -d .); \
	done

# The suite on today's newest releases (a new venv each time, nothing pinned): the first lines
# name every package that moved from requirements/constraints.txt, so a red result says which
# release to look at; the pinned gates above are unaffected.
LATEST_VENV ?= .venv-latest
test-latest: browser
	rm -rf $(LATEST_VENV)
	$(PYTHON) -m venv $(LATEST_VENV)
	$(LATEST_VENV)/bin/python -m pip install --quiet --upgrade pip
	$(LATEST_VENV)/bin/python -m pip install --quiet --upgrade -e '.[test,reference]'
	$(LATEST_VENV)/bin/python -m pip freeze --all --exclude-editable > $(LATEST_VENV)/freeze.txt
	$(LATEST_VENV)/bin/python requirements/lock.py moved $(LATEST_VENV)/freeze.txt
	$(LATEST_VENV)/bin/python -m pytest -q -n $(TEST_WORKERS) --dist loadgroup; status=$$?; \
	  $(LATEST_VENV)/bin/python requirements/lock.py moved $(LATEST_VENV)/freeze.txt; exit $$status

# The suite with the lowest releases of the runtime dependencies that pyproject.toml admits
# (requirements/oldest.txt) on the oldest supported Python: the lower bounds are tested. The
# other packages are resolved freely (today's pins would contradict the old releases'). Then
# the reference extra's lowest release (requirements/oldest-urdf.txt; it needs a newer numpy) and
# the tests that use it.
OLDEST_PYTHON ?= 3.10
OLDEST_VENV ?= .venv-oldest
test-oldest: browser
	@py=$$( { pyenv prefix $(OLDEST_PYTHON) 2>/dev/null | sed 's|$$|/bin/python$(OLDEST_PYTHON)|'; \
	  command -v python$(OLDEST_PYTHON); } | while read -r c; do [ -x "$$c" ] && { echo "$$c"; break; }; done ); \
	  [ -n "$$py" ] || { echo "test-oldest: no Python $(OLDEST_PYTHON) found" >&2; exit 1; }; \
	  rm -rf $(OLDEST_VENV) && $$py -m venv $(OLDEST_VENV)
	$(OLDEST_VENV)/bin/python -m pip install --quiet --upgrade pip
	$(OLDEST_VENV)/bin/python -m pip install --quiet -c requirements/oldest.txt -e '.[test]'
	$(OLDEST_VENV)/bin/python -m pip freeze | grep -iE "^($$(sed -n 's/==.*//p' requirements/oldest.txt | paste -sd'|'))=="
	$(OLDEST_VENV)/bin/python -m pytest -q -n $(TEST_WORKERS) --dist loadgroup
	$(OLDEST_VENV)/bin/python -m pip install --quiet -c requirements/oldest-urdf.txt pin
	$(OLDEST_VENV)/bin/python -m pytest -q tests/kinematics/test_urdf.py tests/cli/test_plan.py

# Rewrite requirements/constraints.txt from one fresh, unconstrained install per supported
# Python (LOCK_VERSIONS), each frozen; review the diff before committing it.
LOCK_VERSIONS ?= 3.10 3.11 3.12
LOCK_DIR ?= .lock
lock:
	@set -e; rm -rf $(LOCK_DIR); mkdir -p $(LOCK_DIR); args=; for v in $(LOCK_VERSIONS); do \
	  py=$$( { pyenv prefix $$v 2>/dev/null | sed 's|$$|/bin/python'$$v'|'; command -v python$$v; } \
	    | while read -r c; do [ -x "$$c" ] && { echo "$$c"; break; }; done ); \
	  [ -n "$$py" ] || { echo "lock: no Python $$v found" >&2; exit 1; }; \
	  echo "== Python $$v: $$py"; $$py -m venv $(LOCK_DIR)/$$v; \
	  $(LOCK_DIR)/$$v/bin/python -m pip install --quiet --upgrade pip; \
	  $(LOCK_DIR)/$$v/bin/python -m pip install --quiet -e '.[test,reference,docs,bench]'; \
	  $(LOCK_DIR)/$$v/bin/python -m pip freeze --all --exclude-editable > $(LOCK_DIR)/$$v.txt; \
	  args="$$args $$v=$(LOCK_DIR)/$$v.txt"; done; \
	  $(PYTHON) requirements/lock.py write $$args; rm -rf $(LOCK_DIR)

# The CLI fuzz suite with many more examples than make test's (random draws, not derandomized).
FUZZ_EXAMPLES ?= 5000
fuzz: $(STAMP)
	HANDEYE_FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) $(BIN)/python -m pytest -q tests/cli/test_fuzz.py

# The quick loop while editing: all but the tests marked `slow` (end-to-end runs, real images;
# tests/conftest.py refuses an unmarked test that uses an end-to-end fixture), the property
# tests with fewer hypothesis examples (HANDEYE_TEST_PROFILE=fast: tests/helpers.py).
test-fast: $(STAMP)
	HANDEYE_TEST_PROFILE=fast $(PYTEST) -m "not slow"

# The HTML report test renders the report in headless Chromium (Debian's package). Installed when
# missing and apt-get is usable (CI runs as root); otherwise that one test skips, saying why.
browser:
	@command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1 || \
	  { command -v apt-get >/dev/null 2>&1 && [ "$$(id -u)" = 0 ] && \
	    echo "installing chromium for the report test" && \
	    apt-get update -qq >/dev/null && \
	    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; } || \
	  echo "chromium unavailable: the report rendering test will be skipped"

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks requirements
	$(BIN)/ruff format --check src tests benchmarks requirements

# mypy with the configuration in pyproject.toml (which files, which modules are strict).
typecheck: $(STAMP)
	$(BIN)/mypy

# The API reference, generated from the numpydoc docstrings into docs/api/ (not committed; open
# docs/api/index.html). pdoc follows each package's __all__, which names objects, not submodules,
# so every subpackage and public module is named here; handeye.refine is already reached through
# handeye's own __all__ (the function and the package share the name).
API_MODULES = handeye $(filter-out handeye.refine,$(subst /,.,\
  $(patsubst src/%/__init__.py,%,$(wildcard src/handeye/*/__init__.py)) \
  $(patsubst src/%.py,%,$(wildcard src/handeye/[a-z]*.py))))

$(DOCS_STAMP): $(STAMP)
	$(PIP_INSTALL) -e '.[docs]'
	touch $(DOCS_STAMP)

docs: $(DOCS_STAMP)
	rm -rf docs/api
	$(BIN)/pdoc --docformat numpy -o docs/api $(API_MODULES)

# mealpy 3.0 (the refinement speed reference) pins numpy <= 1.26, which would break OpenCV 5:
# install it without its pins, and its own dependencies separately.
bench: $(STAMP)
	$(PIP_INSTALL) -e '.[bench]'
	$(PIP_INSTALL) --no-deps 'mealpy==3.0.3'
	$(BIN)/python benchmarks/bench_closed_forms.py
	$(BIN)/python benchmarks/bench_refine.py speed
	$(BIN)/python benchmarks/bench_refine.py quality --seeds 30 --budget 60000

clean:
	rm -rf $(VENV) .venv310 .venv312 $(LATEST_VENV) $(OLDEST_VENV) $(LOCK_DIR) .pytest_cache \
	  .ruff_cache .mypy_cache
