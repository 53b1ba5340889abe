"""Stress recovery on 2 processes equals serial: each process returns its owned nodes
only (together every node once), with the serial values (same mesh: gmsh meshes on
rank 0); 1e-8 relative covers the different MUMPS orderings (round-off only)."""
import subprocess
import sys

import numpy as np
import pytest
from mpirun import mpirun
from paths import MPI_SCRIPTS

pytestmark = pytest.mark.mpi


def _sorted(x, *fields):
    order = np.lexsort(tuple(np.round(x[:, d] / 1e-9).astype(np.int64) for d in (2, 1, 0)))
    return (x[order],) + tuple(f[order] for f in fields)


@pytest.mark.slow
def test_two_ranks_match_serial(tmp_path):
    mpirun(2, MPI_SCRIPTS / "stress_rod.py", str(tmp_path / "mpi.npz"))
    subprocess.run([sys.executable, str(MPI_SCRIPTS / "stress_rod.py"), str(tmp_path / "one.npz")],
                   check=True, capture_output=True, timeout=300)
    par, ser = np.load(tmp_path / "mpi.npz"), np.load(tmp_path / "one.npz")
    assert int(par["ranks"]) == 2 and int(ser["ranks"]) == 1
    assert par["sizes"].min() > 0 and par["sizes"].sum() == ser["x"].shape[0]   # owned only
    xp, sp, ep = _sorted(par["x"], par["stress"], par["strain"])
    xs, ss, es = _sorted(ser["x"], ser["stress"], ser["strain"])
    np.testing.assert_allclose(xp, xs, rtol=0, atol=1e-12)
    for a, b in ((sp, ss), (ep, es)):
        for j in range(a.shape[2]):
            scale = np.abs(b[:, :, j]).max()
            assert np.abs(a[:, :, j] - b[:, :, j]).max() < 1e-8 * scale
