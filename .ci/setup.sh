#!/usr/bin/env bash
# Idempotent set-up on Debian 12: install the missing system packages (calculix-ccx: the
# independent FE code of tests/modelio/test_calculix.py and benchmarks/calculix_peer.py), create .venv
# from Debian's python3 with the system site-packages, install fxcb into it (editable).
# A second run installs nothing and takes about a second.
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  python3-dolfinx-real python3-petsc4py-real python3-slepc4py-real python3-gmsh
  python3-meshio python3-scipy python3-h5py python3-matplotlib openmpi-bin
  libopenblas0-pthread python3-venv python3-pytest python3-hypothesis
  python3-sphinx python3-myst-parser python3-sphinx-gallery
  calculix-ccx
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

VENV=.venv
if [ ! -x "$VENV/bin/python" ]; then
  echo "setup: creating $VENV"
  /usr/bin/python3 -m venv --system-site-packages "$VENV"
fi
STAMP="$VENV/.fxcb-installed"
if [ ! -f "$STAMP" ] || [ pyproject.toml -nt "$STAMP" ]; then
  echo "setup: installing fxcb (editable) into $VENV"
  "$VENV/bin/python" -m pip install --quiet --no-deps --no-build-isolation -e .
  touch "$STAMP"
fi
# The checks of `make test` (ruff: lint and docstring style; mypy: types), from PyPI,
# pinned so that every machine judges the code alike (see pyproject.toml).
LINT_PINS=(ruff==0.17.7 mypy==2.4.1)
if ! "$VENV/bin/python" - "${LINT_PINS[@]}" <<'PY'
import sys
from importlib.metadata import PackageNotFoundError, version
try:
    ok = all(version(p.split("==")[0]) == p.split("==")[1] for p in sys.argv[1:])
except PackageNotFoundError:
    ok = False
sys.exit(0 if ok else 1)
PY
then
  echo "setup: installing ${LINT_PINS[*]} into $VENV"
  "$VENV/bin/python" -m pip install --quiet "${LINT_PINS[@]}"
fi
# pyNastran from PyPI: the Nastran OP4 and bulk-data (DMIG, GRID) reader/writer of
# fxcb.assemble.matrices (numpy and scipy come from Debian and satisfy its requirements).
if ! "$VENV/bin/python" -c "import importlib.util as u, sys; sys.exit(u.find_spec('pyNastran') is None)"; then
  echo "setup: installing pyNastran into $VENV"
  "$VENV/bin/python" -m pip install --quiet "pyNastran==1.4.1"
fi
# Optional: Exudyn from PyPI, the live client of `fxcb export --to exudyn`
# (tests/modelio/test_exudyn.py, marker exudyn; under CI=true that test fails if it is missing).
if ! "$VENV/bin/python" -c "import importlib.util as u, sys; sys.exit(u.find_spec('exudyn') is None)"; then
  echo "setup: installing exudyn (optional) into $VENV"
  "$VENV/bin/python" -m pip install --quiet --no-deps exudyn \
    || echo "setup: exudyn could not be installed; the exudyn-marked test will fail under CI=true"
fi
# Required: fatpack from PyPI (rainflow counting and S-N endurance curves of
# fxcb.durability); setup fails if it cannot be installed. Its only dependency, numpy,
# comes from Debian (--no-deps keeps pip from fetching another numpy build).
if ! "$VENV/bin/python" -c "import importlib.util as u, sys; sys.exit(u.find_spec('fatpack') is None)"; then
  echo "setup: installing fatpack into $VENV"
  "$VENV/bin/python" -m pip install --quiet --no-deps "fatpack>=0.7.8,<0.8"
  "$VENV/bin/python" -c "import fatpack"
fi
