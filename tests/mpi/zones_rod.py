"""The zones of the test strip (tests/pipeline/test_zones.py) on as many processes as mpirun
gives: rank 0 writes the model file named by argv[1]."""
import sys
from pathlib import Path

from mpi4py import MPI

_TESTS = Path(__file__).resolve().parents[1]
# tests/ for the shared helpers (paths), tests/pipeline/ for the suite whose strip this is
sys.path[:0] = [str(_TESTS), str(_TESTS / "pipeline")]

from test_zones import _rod2d, _with_zones  # noqa: E402

from fxcb import modelio  # noqa: E402
from fxcb import spec as S  # noqa: E402
from fxcb.pipeline.component import build_component, to_body  # noqa: E402

body = to_body(build_component(S.parse(_with_zones(_rod2d()))))
if MPI.COMM_WORLD.rank == 0:
    modelio.write(body, sys.argv[1])
