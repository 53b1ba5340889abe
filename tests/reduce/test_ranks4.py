"""More ranks, correct: ``mpirun -n 4`` (oversubscribed on this 2-core machine) gives
the serial results on the Craig–Bampton path, direct (MUMPS) and iterative (CG +
GAMG), and on the normal-mode path (block eigensolver and SLEPc Krylov–Schur; normal
modes refuse the iterative solver, tests/reduce/test_iterative.py), on a small connecting
rod (P2, 7.6k DOFs).

Reference: the same script run serially in this process.  The partition changes only
the order of floating-point sums (assembly, products, the distributed factorisation,
GAMG's aggregates): the direct results agree to ~1e-11 and the iterative ones to the
CG tolerance's effect on the eigenvalues (quadratic in it) and on the static responses
(linear: ITERATIVE_RTOL 1e-10 times the condensed system's amplification), both far
below the issue's bound of 1e-8, asserted relative (scale-free).
"""
from __future__ import annotations

import json
import sys

import numpy as np
import pytest
from paths import MPI_SCRIPTS

pytest.importorskip("dolfinx")

sys.path.insert(0, str(MPI_SCRIPTS))

import iterative_cases  # noqa: E402
import normal_block  # noqa: E402
from mpirun import mpirun  # noqa: E402

pytestmark = [pytest.mark.mpi, pytest.mark.slow]
RTOL = 1e-8
RANKS = 4


@pytest.mark.parametrize("solver", ["mumps-cholesky", "iterative"])
def test_four_ranks_equal_serial_on_the_cb_path(solver):
    out = json.loads(mpirun(RANKS, MPI_SCRIPTS / "iterative_cases.py", "completeness",
                            solver, timeout=900).strip().splitlines()[-1])
    assert out["ranks"] == RANKS
    serial = iterative_cases.completeness((solver,))[solver]
    par = out[solver]
    assert par["labels"] == serial["labels"]
    np.testing.assert_allclose(par["frequencies_hz"], serial["frequencies_hz"], rtol=RTOL)
    np.testing.assert_allclose(par["full"], serial["full"], rtol=RTOL)
    np.testing.assert_allclose(par["reduced"], serial["reduced"], rtol=RTOL)


def test_four_ranks_equal_serial_on_the_normal_mode_path():
    out = json.loads(mpirun(RANKS, MPI_SCRIPTS / "normal_block.py",
                            timeout=900).strip().splitlines()[-1])
    assert out["ranks"] == RANKS
    serial = normal_block.solve()
    for case in ("clamped", "free"):
        for es in ("block", "krylov-schur"):
            a, b = out[case][es], serial[case][es]
            np.testing.assert_allclose(a["omega2"], b["omega2"], rtol=RTOL)
            assert all(not c["failures"] for c in a["checks"])
            if b["compliance"] is not None:
                np.testing.assert_allclose(a["compliance"], b["compliance"], rtol=RTOL)
