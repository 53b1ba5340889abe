"""The PETSc backend's fixed-interface path with the block eigensolver against SLEPc
Krylov–Schur (the fallback) and the scipy backend (SuperLU + ARPACK, an independent
stack) on the same matrices.

Problem: a 3D 7-point Laplacian K on a 22 × 19 × 17 grid with the consistent 1D mass
tensor product M (both SPD), boundary = the 6 DOFs of one corner region.  Tolerance
1e-10 relative on the fixed-interface eigenvalues: each solver converges its pairs far
below that (eigenvalue error quadratic in the residual), and the pencil is mild
(κ ≈ 1e3).  The reduced model's eigenvalues are Rayleigh–Ritz values over the CB
basis, which is not an invariant subspace: they move with the kept vectors' own error
(the block solver converges them to ‖T x − θ x‖_M ≤ 1e-8 θ, then smooths them once),
1.3e-10 measured against SLEPc at 1e-12; asserted to 1e-9.
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from paths import EXAMPLES

pytest.importorskip("petsc4py")
pytest.importorskip("slepc4py")

from fxcb.constrain import Partition, fixed_dofs  # noqa: E402
from fxcb.la_petsc import FACTORISATIONS  # noqa: E402
from fxcb.reduce import craig_bampton, improved_cb_2  # noqa: E402
from fxcb.reduce import petsc as pb  # noqa: E402
from fxcb.reduce.petsc import PetscBackend, from_scipy  # noqa: E402


def _problem() -> tuple[sp.csr_matrix, sp.csr_matrix]:
    def lap(n: int) -> sp.spmatrix:
        return sp.diags([-1.0, 2.05, -1.0], [-1, 0, 1], shape=(n, n))

    def mass(n: int) -> sp.spmatrix:
        return sp.diags([1 / 6, 2 / 3, 1 / 6], [-1, 0, 1], shape=(n, n))

    nx, ny, nz = 22, 19, 17
    ix, iy, iz = (sp.identity(n) for n in (nx, ny, nz))
    k = sp.kron(sp.kron(lap(nz), iy), ix) + sp.kron(sp.kron(iz, lap(ny)), ix) + \
        sp.kron(sp.kron(iz, iy), lap(nx))
    m = sp.kron(sp.kron(mass(nz), mass(ny)), mass(nx))
    return sp.csr_matrix(k), sp.csr_matrix(m)


@pytest.fixture(scope="module")
def problem():
    k, m = _problem()
    part = Partition.from_boundary(k.shape[0], [0, 1, 2, 22, 23, 24])
    return k, m, part


@pytest.mark.slow
def test_block_path_equals_slepc_and_scipy(problem):
    k, m, part = problem
    ref = craig_bampton(k, m, part, 20)                          # scipy: SuperLU + ARPACK
    pb.BLOCK_STATS.clear()
    before = dict(FACTORISATIONS)
    blk = craig_bampton(from_scipy(k), from_scipy(m), part, 20, backend=PetscBackend())
    assert pb.BLOCK_STATS["solves"] > 0 and pb.BLOCK_STATS["fallbacks"] == 0
    # one K_ii factorisation (static modes + eigen) and one Sturm LDLᵀ, nothing else
    assert FACTORISATIONS["kii"] == before.get("kii", 0) + 1
    assert FACTORISATIONS["sturm"] == before.get("sturm", 0) + 1
    assert FACTORISATIONS["shift"] == before.get("shift", 0)
    ks = craig_bampton(from_scipy(k), from_scipy(m), part, 20,
                       backend=PetscBackend(eigensolver="krylov-schur"))
    for other in (ref, ks):
        np.testing.assert_allclose(blk.fixed_interface_omega2, other.fixed_interface_omega2,
                                   rtol=1e-10)
        elastic = other.omega2 > 1e-8 * other.omega2.max()
        np.testing.assert_allclose(blk.omega2[elastic], other.omega2[elastic], rtol=1e-9)
    check = blk.checks[0]
    assert check.stage == "fixed-interface" and check.verified
    assert check.sturm_count == check.sturm_expected
    assert check.max_orthonormality_error < 1e-12


@pytest.mark.slow   # > 1.3 s: keeps the fast tier under 90 s
def test_improved_cb_2_without_constrained_copies_equals_scipy(problem):
    """Method 2 on K, M directly (the constrained DOFs in neither set) gives the
    frequencies of the scipy backend, which projects B_rᵀ K B_r explicitly (to 1e-9:
    the reduced eigenvalues move with the kept vectors' own error, see the module
    docstring; 1.3e-10 measured)."""
    k, m, part = problem
    ref_conditions = fixed_dofs(k.shape[0], [0, 1, 2])
    ref = improved_cb_2(k, m, part, 20, ref_conditions)
    ours = improved_cb_2(from_scipy(k), from_scipy(m), part, 20, ref_conditions,
                         backend=PetscBackend())
    np.testing.assert_allclose(ours.omega2, ref.omega2, rtol=1e-9)
    assert ours.transform.shape == ref.transform.shape
    assert np.all(ours.transform[[0, 1, 2]] == 0.0)          # the fixed DOFs stay fixed


def test_unknown_eigensolver_names_the_key():
    with pytest.raises(ValueError, match="reduction.eigensolver"):
        PetscBackend(eigensolver="lobpcg")


def test_spec_selects_the_eigensolver():
    import tomllib

    from fxcb import spec as S

    data = tomllib.loads((EXAMPLES /
                          "extended_rod3d.toml").read_text())
    assert S.parse(data).reduction.eigensolver == "block"
    ks = S.parse(S.with_overrides(data, {"reduction.eigensolver": "krylov-schur"}))
    assert ks.reduction.eigensolver == "krylov-schur"
    assert S.parse(S.to_dict(ks)) == ks
    with pytest.raises(S.SpecError, match=r"^reduction\.eigensolver: unknown eigensolver"):
        S.parse(S.with_overrides(data, {"reduction.eigensolver": "krylov"}))
