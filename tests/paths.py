"""The repository's directories as the tests see them, computed once here so that a
test file may sit at any depth under tests/ (``from paths import ROOT``)."""
from pathlib import Path

#: tests/
TESTS = Path(__file__).resolve().parent
#: the repository root (the directory of pyproject.toml)
ROOT = TESTS.parent
#: the shipped examples
EXAMPLES = ROOT / "examples"
#: the tests' own input files
DATA = TESTS / "data"
#: the scripts the MPI tests run under mpirun
MPI_SCRIPTS = TESTS / "mpi"
