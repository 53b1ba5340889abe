# fxcb — the commands of the README:
#   make demo       set up (once) and run the main job on the embedded default
#   make test       set up (once), run the checks (ruff, mypy on fxcb/ and geometry/, mypy
#                   on tests/), then the full test suite
#   make test-fast  the same checks, then the fast tier (no slow, MPI, Exudyn,
#                   adversarial-suite or generated-suite tests)
#   make docs       the documentation site under docs/_build/html (warnings are errors;
#                   the gallery's examples run and check their numbers)
VENV := .venv
SETUP := $(VENV)/.fxcb-installed

PYTEST := OPENBLAS_NUM_THREADS=1 $(VENV)/bin/python -m pytest -q --durations=15

.PHONY: setup demo check test test-fast paper docs clean

setup:
	@bash .ci/setup.sh

demo: setup
	$(VENV)/bin/fxcb reduce --plot

paper: setup
	$(VENV)/bin/fxcb paper

check: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy
	$(VENV)/bin/mypy --config-file tests/mypy.ini

test: check
	$(PYTEST)

test-fast: check
	$(PYTEST) -m "not slow and not mpi and not exudyn and not adversarial and not valid"

docs: setup
	OPENBLAS_NUM_THREADS=1 $(VENV)/bin/python -m sphinx -W --keep-going -E -q -b html docs docs/_build/html
	@echo "docs: docs/_build/html/index.html"

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache docs/_build docs/gallery
