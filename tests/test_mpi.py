"""Serial = MPI: the PETSc backend on 2 processes gives the serial frequencies and an
M-orthonormal gathered basis (invariant tier)."""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fxcb import paper
from fxcb.beam1d import BeamSection, assemble, paper_beam
from fxcb.reduce import Method, reduce

HERE = Path(__file__).parent
pytestmark = pytest.mark.mpi


def mpirun(n: int, script: Path, *args: str, timeout: float = 300) -> str:
    exe = shutil.which("mpirun")
    if exe is None:
        pytest.skip("mpirun is not installed")
    cmd = [exe, "-n", str(n)]
    if os.geteuid() == 0:
        cmd.append("--allow-run-as-root")
    cmd += ["--oversubscribe", sys.executable, str(script), *args]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout


@pytest.mark.parametrize("elements", [12, 60])
def test_two_ranks_match_serial(elements):
    out = json.loads(mpirun(2, HERE / "mpi" / "beam_petsc.py", str(elements)).strip().splitlines()[-1])
    assert out["ranks"] == 2
    s = BeamSection(**{**paper_beam().__dict__, "elements": elements})
    beam = assemble(s)
    n = s.dofs
    part, ref = paper.EXTENDED.partition(n), paper.EXTENDED.reference(n)
    for method in Method:
        serial = reduce(beam.stiffness, beam.mass, method, partition=part, reference=ref,
                        n_fixed=12, n_modes=6 if method is Method.NORMAL_MODES else None)
        lam = np.array(out[method.value]["omega2"])
        elastic = serial.omega2 > 1e-6 * serial.omega2.max()
        np.testing.assert_allclose(lam[elastic], serial.omega2[elastic], rtol=1e-6)
        assert out[method.value]["orth"] < 1e-10
