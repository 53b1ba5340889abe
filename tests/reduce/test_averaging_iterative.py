"""The iterative solver (CG + GAMG) with averaging (RBE3-like) couplings (issue 19).

An averaging coupling makes each pivot DOF of a surface depend on every other DOF of
it, so K̂ = Tᵀ K T has a dense block per surface among the interior coordinates.
GAMG coarsened that badly: on a P1 conrod3d CG took ~150 iterations per K_ii solve
against ~18 with rigid couplings (a P2 conrod3d reduce 245 s against 15 s now, a P2
bar in mm-t-s over 10 min).  The fix builds GAMG on the sparse K̂_P (the pivots held
by the interface nodes) and adds the low-rank rest back exactly by Woodbury
(:class:`fxcb.la_petsc.LowRankCorrected`).

References: the unit tests build A = P + U S Uᵀ themselves (the exact difference is
known); the pipeline test compares with the direct path (MUMPS) on the same spec, an
independent solve, to 1e-6 as tests/reduce/test_iterative.py does (CG stops at 1e-10).  The
iteration counts are counted (PETSc's), not timed.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from paths import ROOT

pytest.importorskip("petsc4py")

from petsc4py import PETSc  # noqa: E402

from fxcb.la_petsc import (  # noqa: E402
    KRYLOV,
    from_scipy,
    iterative_solver,
    low_rank_difference,
)


def _pencil(n: int = 400, rank: int = 10, scale: float = 1e6):
    """P: a 1D Laplacian plus identity (sparse SPD); A = P + U S Uᵀ, U n × rank dense,
    S symmetric indefinite, ``scale`` ≫ ‖P‖ (the averaging surface blocks are so)."""
    rng = np.random.default_rng(3)
    p = sp.diags([-np.ones(n - 1), 3 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1]).tocsr()
    u = rng.standard_normal((n, rank))
    s = rng.standard_normal((rank, rank))
    s = scale * (s + s.T) / 2 + scale * rank * np.eye(rank)   # A stays SPD
    return p, sp.csr_matrix(p + u @ s @ u.T), rank


def test_low_rank_difference_recovers_a_known_difference():
    """Q B Qᵀ = A − P to round-off (1e-10 of ‖A − P‖; the Gram orthonormalisation
    resolves ~1e-8 of the largest singular value, far above what is left here), with
    the rank found exactly."""
    p, a, rank = _pencil()
    q, b = low_rank_difference(from_scipy(a), from_scipy(p), PETSc.COMM_WORLD.tompi4py())  # type: ignore[misc]  # this pencil has one; None fails the test
    assert q.shape[1] == rank
    np.testing.assert_allclose(q.T @ q, np.eye(rank), atol=1e-12)
    diff = (a - p).toarray()
    assert np.abs(q @ b @ q.T - diff).max() <= 1e-10 * np.abs(diff).max()


def test_woodbury_corrected_gamg_converges_as_on_the_sparse_part():
    """CG on A preconditioned by GAMG(P) + Woodbury needs about the iterations of CG on
    P with GAMG(P) (M⁻¹A = G⁻¹… has G P's spectrum; +5 for round-off), where GAMG(P)
    alone meets rank outlying eigenvalues 1e6 × larger; x solves A x = b to a backward
    error ‖A x − b‖ / (‖A‖₂ ‖x‖ + ‖b‖) of 1e-13 (‖A‖₂ ~ 4e9 here, so CG's 1e-10 ‖b‖
    on its recursive residual is below the round-off ε ‖A‖ ‖x‖ of forming A x; 1e-13
    is ~500 ε)."""
    p, a, _ = _pencil()
    b = np.random.default_rng(5).standard_normal(a.shape[0])

    def solve(mat, pmat=None):
        am = from_scipy(mat)
        ksp = iterative_solver(am, "fxcb_test_", near_null=None,
                               pmat=None if pmat is None else from_scipy(pmat))
        bv, xv = am.createVecLeft(), am.createVecRight()
        bv.setArray(b)
        ksp.solve(bv, xv)
        assert ksp.getConvergedReason() > 0
        return ksp.getIterationNumber(), xv.getArray().copy()

    its_p, _ = solve(p)
    its_a, x = solve(a, p)
    assert its_a <= its_p + 5, (its_a, its_p)
    a_norm = np.linalg.norm(a.toarray(), 2)
    backward = np.linalg.norm(a @ x - b) / (a_norm * np.linalg.norm(x) + np.linalg.norm(b))
    assert backward <= 1e-13, backward


def _reduce(tmp_path: Path, coupling: str, solver: str, capsys) -> tuple[dict, float]:
    """fxcb reduce of the P1 conrod3d (two bores), clamped, cb-orthogonal: its JSON
    summary and the mean CG iterations per K_ii solve."""
    from adversarial.helpers import dump_toml
    from valid.cases import Case, spec_of

    from fxcb.cli import main

    spec = spec_of(Case("conrod3d", 2, coupling, "clamped", "cb-orthogonal", 1, solver,
                        "none", "SI"), tmp_path)
    spec["output"] |= {"file": str(tmp_path / f"{coupling}-{solver}.h5"), "xdmf": False}
    spec["reduction"]["modes"] = 12        # the 6 rigid-body modes and 6 elastic ones
    path = tmp_path / f"{coupling}-{solver}.toml"
    path.write_text(dump_toml(spec))
    KRYLOV.clear()
    code = main(["reduce", str(path), "--json"])
    out = capsys.readouterr()
    assert code == 0, out.err[-2000:]
    solves = KRYLOV["fxcb_kii_solves"]
    per_solve = KRYLOV["fxcb_kii_iterations"] / solves if solves else 0.0
    return json.loads(out.out), per_solve


@pytest.mark.slow
def test_averaging_couplings_iterate_like_rigid_ones_and_match_the_direct_path(
        tmp_path, capsys):
    """Averaging couplings: the iterative frequencies equal MUMPS's to 1e-6, and CG
    takes at most 2× the iterations per K_ii solve of the same part with rigid
    couplings (measured 22 against 18; before the fix 148)."""
    direct, _ = _reduce(tmp_path, "averaging", "mumps-cholesky", capsys)
    avg, its_avg = _reduce(tmp_path, "averaging", "iterative", capsys)
    _, its_rigid = _reduce(tmp_path, "rigid", "iterative", capsys)
    np.testing.assert_allclose(avg["frequencies_hz"], direct["frequencies_hz"], rtol=1e-6)
    assert its_rigid > 0 and its_avg <= 2 * its_rigid, (its_avg, its_rigid)


@pytest.mark.mpi
@pytest.mark.slow
def test_averaging_couplings_iterate_on_two_ranks(tmp_path, capsys):
    """The low-rank correction is distributed (Q's rows on their ranks, Qᵀx summed):
    ``mpirun -n 2`` against the serial direct path on the same averaging-coupled spec,
    the same frequencies to 1e-6 (the iterative path's tolerance, tests/reduce/test_iterative.py;
    measured 1.5e-9)."""
    from adversarial.helpers import dump_toml
    from mpirun import mpirun
    from valid.cases import Case, spec_of

    direct, _ = _reduce(tmp_path, "averaging", "mumps-cholesky", capsys)
    spec = spec_of(Case("conrod3d", 2, "averaging", "clamped", "cb-orthogonal", 1,
                        "iterative", "none", "SI"), tmp_path)
    spec["output"]["xdmf"] = False
    spec["reduction"]["modes"] = 12
    path = tmp_path / "mpi.toml"
    path.write_text(dump_toml(spec))
    root = ROOT
    out = mpirun(2, root / "fxcb" / "__main__.py", "reduce", str(path), "--json", "--out",
                 str(tmp_path / "mpi.h5"))
    par = json.loads(out)
    np.testing.assert_allclose(par["frequencies_hz"], direct["frequencies_hz"], rtol=1e-6)
