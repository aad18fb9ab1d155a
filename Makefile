# Two commands do all the set-up on a fresh machine: `make demo` and `make test`.
# Another interpreter gets its own venv: `make test PYTHON=python3.10 VENV=.venv310`.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
DOCS_STAMP := $(VENV)/.docs-stamp

.PHONY: demo test test-fast test-versions fuzz lint typecheck docs bench clean browser

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

# Reinstall when the project's dependencies change.
$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,urdf,bags]'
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

# The CLI fuzz suite with many more examples than make test's (random draws, not derandomized).
FUZZ_EXAMPLES ?= 5000
fuzz: $(STAMP)
	HANDEYE_FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) $(BIN)/python -m pytest -q tests/cli/test_fuzz.py

# The quick loop while editing: all but the tests marked `slow` (end-to-end runs, real images).
test-fast: $(STAMP)
	$(PYTEST) -m "not slow"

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
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff format --check src tests benchmarks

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
	$(BIN)/python -m pip install --quiet -e '.[docs]'
	touch $(DOCS_STAMP)

docs: $(DOCS_STAMP)
	rm -rf docs/api
	$(BIN)/pdoc --docformat numpy -o docs/api $(API_MODULES)

# mealpy 3.0 (the refinement speed reference) pins numpy <= 1.26, which would break OpenCV 5:
# install it without its pins, and its own dependencies separately.
bench: $(STAMP)
	$(BIN)/python -m pip install --quiet pandas opfunu
	$(BIN)/python -m pip install --quiet --no-deps 'mealpy==3.0.*'
	$(BIN)/python benchmarks/bench_closed_forms.py
	$(BIN)/python benchmarks/bench_refine.py speed
	$(BIN)/python benchmarks/bench_refine.py quality --seeds 30 --budget 60000

clean:
	rm -rf $(VENV) .venv310 .venv312 .pytest_cache .ruff_cache .mypy_cache
