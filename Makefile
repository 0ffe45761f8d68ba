# Two commands for a fresh machine (README):
#   make demo   - builds the Python 3.12 environment if needed, runs passive flexion, prints where its plots are
#   make test   - builds the environment if needed, runs the test suite (what CI runs)
#   make check  - the quick suite (laws, config, systems, short physics checks; < 2 min on 2 cores)
# Python >= 3.12 is needed for current Drake wheels; PYTHON may point at one explicitly.
PYTHON ?= $(shell for p in python3.13 python3.12 /root/.pyenv/versions/3.12*/bin/python3.12 /root/.pyenv/versions/3.13*/bin/python3.13 /usr/local/bin/python3.12 /usr/bin/python3.12; do \
             command -v $$p >/dev/null 2>&1 && $$p -c 'import sys; sys.exit(sys.version_info < (3, 12))' 2>/dev/null && { command -v $$p; break; }; done)
VENV ?= .venv
BIN := $(VENV)/bin

.PHONY: demo test check test-all env benchmark clean

$(VENV)/.installed: pyproject.toml
	@test -n "$(PYTHON)" || { echo "error: no Python >= 3.12 found; install one or run 'make PYTHON=/path/to/python3.12 ...'" >&2; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	@touch $@

env: $(VENV)/.installed

demo: $(VENV)/.installed
	$(BIN)/knee-drake run scenarios/passive_flexion.yaml --out runs/passive_flexion --force

test: $(VENV)/.installed
	$(BIN)/python -m pytest -q

# The quick inner-loop suite (tests marked quick by tests/conftest.py).
check: $(VENV)/.installed
	$(BIN)/python -m pytest -q -m quick -p no:cacheprovider

# Full-duration scenario runs too (marked slow).
test-all: $(VENV)/.installed
	$(BIN)/python -m pytest -q --run-slow

benchmark: $(VENV)/.installed
	$(BIN)/python benchmarks/run_benchmarks.py

clean:
	rm -rf $(VENV) runs
