# fxcb — the two commands of the README:
#   make demo   set up (once) and run the main job on the embedded default
#   make test   set up (once) and run the test suite
VENV := .venv
SETUP := $(VENV)/.fxcb-installed

.PHONY: setup demo test paper clean

setup:
	@bash .ci/setup.sh

demo: setup
	$(VENV)/bin/fxcb reduce --plot

paper: setup
	$(VENV)/bin/fxcb paper

test: setup
	OPENBLAS_NUM_THREADS=1 $(VENV)/bin/python -m pytest -q

clean:
	rm -rf $(VENV) .pytest_cache
