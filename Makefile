# zero2robot: two commands for everyone (`make book`, `make test`), a few for learners and authors.
# Every target that needs Python first makes sure .venv exists and matches requirements.lock.

SHELL := /bin/bash
.DEFAULT_GOAL := help

VENV   := .venv
PY     := $(VENV)/bin/python
# The install stamp is keyed on the lock's content: edit the lock and the next make reinstalls.
LOCK_HASH := $(shell sha256sum requirements.lock 2>/dev/null | cut -c1-16)
STAMP  := $(VENV)/.installed-$(LOCK_HASH)

# Tests and builds never write outside the repo or a temp dir.
export HF_HUB_OFFLINE := 1

# The Debian packages the project needs, in one place: OSMesa renders demo videos and
# env.render() offscreen; chromium runs the playground's browser test and benchmark.
# `make book` and `make test` install missing ones first.
SYSTEM_PACKAGES := libosmesa6 chromium

# The playground's npm packages (web/package-lock.json), installed by `npm ci`; npm writes
# this file last, so it stamps a complete install.
WEB_STAMP := web/node_modules/.package-lock.json

# A Python 3.12 interpreter that really runs (a pyenv shim may exist and be broken).
define find_python312
for c in "$$PYTHON312" python3.12 $$(ls -d $${PYENV_ROOT:-$$HOME/.pyenv}/versions/3.12.*/bin/python3.12 2>/dev/null | sort -V -r) /usr/local/bin/python3.12 /usr/bin/python3.12; do \
  [ -n "$$c" ] && "$$c" -c 'import sys, venv; assert sys.version_info[:2] == (3, 12)' >/dev/null 2>&1 && { command -v "$$c" || echo "$$c"; } && exit 0; \
done; exit 1
endef

.PHONY: help system venv web book test test-fast test-cost lint tangle check demos results bench clean

help:
	@echo "make book     build the site into _build/html (offline)"
	@echo "make test     run the whole test suite"
	@echo "make test-fast  everything but the tests marked slow (the edit loop)"
	@echo "make test-cost  the last make test's time by area and chapter, its slowest tests"
	@echo "make demos    the scripted expert on 500 starts -> outputs/pusht-demos"
	@echo "make tangle   regenerate the tangled files from the chapters"
	@echo "make check    drift checker: chapters, tangled files, built pages, results agree"
	@echo "make results  rerun the chapters' reference runs into results/"
	@echo "make bench    speed and memory benchmarks (ratios measured in one run)"
	@echo "make lint     ruff: lint and format check"

system:
	@setup/system-packages.sh $(SYSTEM_PACKAGES)

venv: $(STAMP)

$(STAMP): requirements.lock | system
	@py=$$( $(find_python312) ) || { echo "error: no working Python 3.12 found (tried \$$PYTHON312, python3.12, pyenv versions/3.12.*, /usr/bin); install one or set PYTHON312=/path/to/python3.12" >&2; exit 1; }; \
	 if [ ! -x $(PY) ]; then echo "creating $(VENV) with $$py"; "$$py" -m venv $(VENV); fi
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.lock
	$(PY) -m pip check
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	@rm -f $(VENV)/.installed-*; touch $@

web: $(WEB_STAMP)

$(WEB_STAMP): web/package.json web/package-lock.json
	@setup/web-deps.sh

book: system $(STAMP) $(WEB_STAMP)
	$(PY) -m tools book

# Everything, one worker per core (pytest-xdist): what CI runs. `--dist loadgroup` keeps a
# file on one worker, so its module fixtures are built once, and the files that share a heavy
# session fixture (the built book) on one worker, so it is built once (tests/conftest.py).
# The cost of each test goes to _build/test-artifacts/test-cost.json: `make test-cost`.
test: system $(STAMP) $(WEB_STAMP) lint
	$(PY) -m pytest -n auto --dist loadgroup --cost-report=$(TEST_COST)

# The edit loop: every test not marked slow (training, book builds, browsers), grouped as
# `make test` groups them.
test-fast: system $(STAMP) $(WEB_STAMP) lint
	$(PY) -m pytest -m "not slow" -n auto --dist loadgroup

# The last `make test`'s time by area (tests/tools, tests/web, ...) and by chapter, and its
# 10 slowest tests (tests/cost_report.py; any `pytest --cost-report=PATH` writes one too:
# with `=`, since pytest would read a separate PATH that exists as a test path).
TEST_COST := _build/test-artifacts/test-cost.json
test-cost: $(STAMP)
	$(PY) tests/cost_report.py $(TEST_COST)

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

demos: $(STAMP)
	$(PY) curriculum/common/envs/pusht/gen_demos.py --episodes 500 --seed 0 --out outputs/pusht-demos --no-video

tangle: $(STAMP)
	$(PY) -m tools tangle

check: $(STAMP)
	$(PY) -m tools tangle --check
	$(PY) -m tools notebooks --check
	$(PY) -m tools check --html _build/html

# Reference runs train on freshly generated demos, so a result never rests on a stale dataset.
results: $(STAMP)
	$(PY) curriculum/common/envs/pusht/gen_demos.py --episodes 500 --seed 0 --out outputs/pusht-demos --no-video --force
	$(PY) curriculum/common/envs/pusht/gen_two_mode_demos.py --episodes 500 --seed 0 --out outputs/pusht-two-mode-demos --force
	$(PY) -m tools results $(RESULTS_FLAGS)
	$(PY) -m tools notebooks  # notebooks show result values too

# Each benchmark is a script that prints what it measured, with the ratio to its target.
bench: system $(STAMP) $(WEB_STAMP)
	@for b in benchmarks/bench_*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

clean:
	rm -rf _build
