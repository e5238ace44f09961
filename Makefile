# Two entry points: `make run` and `make test`. Each creates .venv when missing.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test test-fast venv bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

venv: $(STAMP)

run: $(STAMP)
	$(BIN)/xnav run

test: $(STAMP)
	$(BIN)/python -m pytest -q

# the developer's loop: everything but the tests marked `slow` (long consistency runs, whole-process
# HIL runs that wait on timeouts); CI runs those too
# one worker per core; whole files to a worker, so a module's fixtures are built once
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow" -n auto --dist loadfile

bench: $(STAMP)
	for b in benchmarks/*.py; do echo "== $$b"; $(BIN)/python $$b --json; done

clean:
	rm -rf $(VENV) build *.egg-info
