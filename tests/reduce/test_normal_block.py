"""Normal modes on the block eigensolver (one MUMPS LDLᵀ factor for the eigen solve,
the completeness responses and, refactorised numerically, the Sturm count) against
the SLEPc Krylov–Schur path on the same matrices.

Reference: SLEPc Krylov–Schur shift-invert (``reduction.eigensolver =
"krylov-schur"``), an independent eigensolver on its own factorisations, converged to
1e-12 (relative to |θ|).  The block solver converges its kept pairs to ‖Tx − θx‖_M ≤
1e-8 θ and smooths them once: both eigenvalue errors are ~1e-15 relative (quadratic
in the residual); asserted to 1e-10, the tolerance of the CB path's block test
(tests/reduce/test_block_petsc.py), far below any modelling difference and far above
round-off.  Measured: 1e-13 (conrod, 7.6k DOFs).
"""
from __future__ import annotations

import json
import sys

import numpy as np
import pytest
import scipy.sparse as sp
from paths import MPI_SCRIPTS

pytest.importorskip("petsc4py")
pytest.importorskip("slepc4py")

from fxcb.la_petsc import FACTORISATIONS, factor_solve, factorize  # noqa: E402
from fxcb.reduce import petsc as pb  # noqa: E402
from fxcb.reduce.petsc import PetscBackend, from_scipy  # noqa: E402

RTOL = 1e-10


def _grid(shift: float) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """A 3D 7-point Laplacian + shift·I on a 14 × 13 × 12 grid (Neumann ends: with
    shift 0 its null space is the constant vector, a "rigid" motion) and the
    consistent 1D mass tensor product (SPD)."""
    def lap(n: int) -> sp.spmatrix:
        d = np.full(n, 2.0)
        d[[0, -1]] = 1.0                          # Neumann: rows sum to zero
        return sp.diags([-np.ones(n - 1), d, -np.ones(n - 1)], [-1, 0, 1])

    def mass(n: int) -> sp.spmatrix:
        return sp.diags([1 / 6, 2 / 3, 1 / 6], [-1, 0, 1], shape=(n, n))

    dims = (14, 13, 12)
    eye = [sp.identity(n) for n in dims]
    k = sp.kron(sp.kron(lap(dims[2]), eye[1]), eye[0]) + \
        sp.kron(sp.kron(eye[2], lap(dims[1])), eye[0]) + \
        sp.kron(sp.kron(eye[2], eye[1]), lap(dims[0])) + shift * sp.identity(np.prod(dims))
    m = sp.kron(sp.kron(mass(dims[2]), mass(dims[1])), mass(dims[0]))
    return sp.csr_matrix(k), sp.csr_matrix(m)


@pytest.mark.parametrize("free", [False, True])
def test_block_lowest_modes_equal_slepc(free):
    """σ = 0 on an SPD K (the inertia of the factor says so), or a free K whose
    null vector (the constant) is given as its rigid motion and deflated."""
    k, m = _grid(0.0 if free else 0.05)
    rigid = np.ones((k.shape[0], 1)) if free else None
    pairs = {}
    for es in ("block", "krylov-schur"):
        be = PetscBackend(eigensolver=es)
        pb.BLOCK_STATS.clear()
        pairs[es] = be.lowest_modes(from_scipy(k), from_scipy(m), 12, shift=None, rigid=rigid)
        assert (pb.BLOCK_STATS["solves"] > 0) == (es == "block")
        assert pb.BLOCK_STATS["fallbacks"] == 0
    a, b = pairs["block"], pairs["krylov-schur"]
    assert a.n_rigid == b.n_rigid == (1 if free else 0)
    lo = 1 if free else 0
    np.testing.assert_allclose(a.omega2[lo:], b.omega2[lo:], rtol=RTOL)
    assert np.all(a.omega2[:lo] == 0.0)
    gram = a.vectors.T @ (m @ a.vectors)
    assert np.abs(gram - np.eye(12)).max() < 1e-12


@pytest.mark.parametrize("same_pattern", [True, False])
def test_block_normal_modes_one_factor_and_sturm_on_it(same_pattern):
    """normal_modes on the block path: one factorisation, and the Sturm count a
    numeric refactorisation of the same factor ("sturm_numeric"), with K on M's
    pattern (as in FE) or not (the 7-point K and 27-point M here), which agrees
    with the number of computed eigenvalues below its shift."""
    from fxcb.reduce import normal_modes

    k, m = _grid(0.05)
    if same_pattern:             # K stored on M's pattern (explicit zeros), as in FE
        rows, cols = (abs(m) + abs(k)).nonzero()
        k = sp.csr_matrix((np.asarray(k[rows, cols]).ravel(), (rows, cols)), shape=k.shape)
        assert k.nnz == m.nnz
    before = dict(FACTORISATIONS)
    model = normal_modes(from_scipy(k), from_scipy(m), 10, backend=PetscBackend())
    grew = {n: FACTORISATIONS[n] - before.get(n, 0) for n in FACTORISATIONS}
    assert grew.get("shift") == 1 and not grew.get("kii")
    # the Sturm count: numeric only, also where M reaches outside K's pattern (the
    # factored A holds M's pattern by construction)
    assert (grew.get("sturm_numeric", 0), grew.get("sturm", 0)) == (1, 0)
    check = model.checks[0]
    assert check.verified and check.sturm_count == check.sturm_expected == 10


def test_factor_solve_with_no_column():
    """Zero loads (a body whose every interface DOF is held and no output point): an
    empty solve, not a MUMPS error (NRHS = 0 is refused by MUMPS)."""
    k, _ = _grid(0.05)
    ksp = factorize(from_scipy(k))
    out = factor_solve(ksp, np.zeros((k.shape[0], 0)))
    assert out.shape == (k.shape[0], 0)
    ksp.destroy()


def _compare(res: dict) -> None:
    for case in ("clamped", "free"):
        a, b = res[case]["block"], res[case]["krylov-schur"]
        np.testing.assert_allclose(a["omega2"], b["omega2"], rtol=RTOL)
        for side in (a, b):
            assert all(not c["failures"] for c in side["checks"])
            assert all(c["sturm_count"] == c["sturm_expected"] for c in side["checks"])
        # block: one factor for eigen + completeness, its refactorisation for Sturm
        assert a["factorisations"] == {"shift": 1, "sturm_numeric": 1}
        if case == "clamped":
            # the completeness responses on the eigen factor equal those of a
            # factorisation of K̂_ff of their own (round-off of two factorisations)
            np.testing.assert_allclose(a["compliance"], b["compliance"], rtol=1e-9)


@pytest.mark.slow
def test_conrod_block_equals_slepc_serial():
    sys.path.insert(0, str(MPI_SCRIPTS))
    from normal_block import solve

    _compare(solve())


@pytest.mark.slow
@pytest.mark.mpi
def test_conrod_block_equals_slepc_on_two_ranks():
    """Under mpirun -n 2: the block path equals SLEPc's there, and the serial block
    path (1e-10: the partition changes only round-off and the start block is
    partition-independent)."""
    from mpirun import mpirun

    res = json.loads(mpirun(2, MPI_SCRIPTS / "normal_block.py").strip().splitlines()[-1])
    assert res["ranks"] == 2
    _compare(res)
    sys.path.insert(0, str(MPI_SCRIPTS))
    from normal_block import solve

    serial = solve()
    for case in ("clamped", "free"):
        np.testing.assert_allclose(res[case]["block"]["omega2"], serial[case]["block"]["omega2"],
                                   rtol=RTOL)
