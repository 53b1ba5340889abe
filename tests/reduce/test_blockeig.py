"""The block shift-invert Krylov–Schur solver (fxcb.reduce.blockeig) on problems whose
eigenvalues are known independently.

* the 5-point Laplacian on an nx × ny grid (Dirichlet, spacing h): closed form
  λ_ij = (4/h²) (sin²(iπ/(2(nx+1))) + sin²(jπ/(2(ny+1)))); nx, ny coprime so that the
  low eigenvalues are simple;
* the paper's Euler–Bernoulli beam (fxcb.beam1d, a consistent mass M ≠ I), clamped at
  node 1: ARPACK's shift-invert Lanczos (scipy eigsh, an independent solve) as the
  reference (a dense solver resolves the low λ of this stiff pencil only to ~ε λ_max;
  60 elements keep it mild: at 400 both solvers' pairs are rounding-limited to ~1e-9).

Tolerances: the solver converges to ‖T x − θ x‖_M ≤ 1e-12 θ, so eigenvalues agree to
~1e-12 relative (quadratic in the vector error); 1e-10 is asserted.
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from fxcb.reduce.blockeig import BlockEigenError, lowest_pairs, start_block


def _laplacian(nx: int, ny: int, h: float) -> sp.csc_matrix:
    def d1(n: int) -> sp.spmatrix:
        return sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(n, n)) / h**2

    return sp.csc_matrix(sp.kron(sp.identity(ny), d1(nx)) + sp.kron(d1(ny), sp.identity(nx)))


def _closed_form(nx: int, ny: int, h: float, count: int) -> np.ndarray:
    i = np.arange(1, nx + 1)[:, None]
    j = np.arange(1, ny + 1)[None, :]
    lam = 4.0 / h**2 * (np.sin(i * np.pi / (2 * (nx + 1)))**2 +
                        np.sin(j * np.pi / (2 * (ny + 1)))**2)
    return np.sort(lam.ravel())[:count]


def _solve(k: sp.spmatrix, m: sp.spmatrix, count: int, width: int, **kw):
    lu = spla.splu(sp.csc_matrix(k))
    return lowest_pairs(lu.solve, lambda x: m @ x, lambda a: a,
                        start_block(np.arange(k.shape[0]), width), count, **kw)


@pytest.mark.parametrize("width,keep_m", [(8, False), (24, False), (12, True)])
def test_laplacian_matches_the_closed_form(width, keep_m):
    nx, ny, h = 61, 47, 0.01
    k = _laplacian(nx, ny, h)
    m = sp.identity(nx * ny, format="csc")
    res = _solve(k, m, 24, width, keep_m=keep_m)
    exact = _closed_form(nx, ny, h, 24)
    assert np.max(np.abs(res.omega2 / exact - 1)) < 1e-10
    x = res.vectors
    assert np.max(np.abs(x.T @ x - np.eye(24))) < 1e-12
    r = np.linalg.norm(k @ x - x * res.omega2, axis=0) / (res.omega2 * np.linalg.norm(x, axis=0))
    assert r.max() < 1e-8
    assert res.solves >= 24 and res.blocks * width >= res.solves - 24


def test_beam_with_consistent_mass_matches_lapack():
    from fxcb.beam1d import BeamSection, assemble, paper_beam

    s = BeamSection(**{**paper_beam().__dict__, "elements": 60})
    b = assemble(s)
    free = np.arange(3, s.dofs)                     # node 1 clamped (u, v, θ)
    k = sp.csc_matrix(b.stiffness)[free][:, free]
    m = sp.csc_matrix(b.mass)[free][:, free]
    res = _solve(k, m, 12, 16, keep_m=True)
    ref = np.sort(spla.eigsh(k, k=12, M=m, sigma=0.0, tol=1e-14, return_eigenvectors=False))
    assert np.max(np.abs(res.omega2 / ref - 1)) < 1e-10
    gram = res.vectors.T @ (m @ res.vectors)
    assert np.max(np.abs(gram - np.eye(12))) < 1e-12


def test_start_block_does_not_depend_on_the_partition():
    rows = np.arange(1000)
    whole = start_block(rows, 5)
    parts = np.vstack([start_block(rows[:300], 5), start_block(rows[300:], 5)])
    assert np.array_equal(whole, parts)
    assert np.linalg.matrix_rank(whole) == 5


def test_too_few_restarts_is_an_error():
    k = _laplacian(61, 47, 0.01)
    with pytest.raises(BlockEigenError, match="converged after 0 restarts"):
        _solve(k, sp.identity(k.shape[0], format="csc"), 24, 8, max_basis=48, max_restarts=0)


def test_look_ahead_pairs_converge_to_their_eigenvalues_only():
    """``accurate``: the first 20 of 24 pairs with their vectors, the last 4 for their
    eigenvalues (VALUE_RTOL = 1e-10 by the Kato–Temple bound); all 24 against the
    closed form, the vectors' residuals of the 20 kept ones < 1e-8."""
    nx, ny, h = 61, 47, 0.01
    k = _laplacian(nx, ny, h)
    m = sp.identity(nx * ny, format="csc")
    exact = _closed_form(nx, ny, h, 24)
    full = _solve(k, m, 24, 8)
    res = _solve(k, m, 24, 8, accurate=lambda lam: 20)
    assert np.max(np.abs(res.omega2 / exact - 1)) < 1e-9
    x = res.vectors[:, :20]
    r = np.linalg.norm(k @ x - x * res.omega2[:20], axis=0) / res.omega2[:20]
    assert r.max() < 1e-8
    assert np.max(np.abs(x.T @ x - np.eye(20))) < 1e-12
    assert res.solves < full.solves          # the point of it: less work
    # and the look-ahead vectors really were left unconverged (measured: 5e-6 for #24)
    y = res.vectors[:, 20:]
    assert (np.linalg.norm(k @ y - y * res.omega2[20:], axis=0) / res.omega2[20:]).max() > 1e-8


def test_a_double_eigenvalue_across_the_accurate_count_converges_with_vectors():
    """On a square grid λ_12 = λ_21 (closed form).  Three pairs asked, two wanted with
    their vectors: the third, the other half of the double eigenvalue, has no
    Kato–Temple gap (see the next test), so it converges with its vector (residual
    < 1e-9 for the default tol 1e-12), and the cluster rule of
    fxcb.reduce.backend.kept_count keeps all three."""
    from fxcb.reduce.backend import kept_count

    n, h = 41, 0.01
    k = _laplacian(n, n, h)
    m = sp.identity(n * n, format="csc")
    exact = _closed_form(n, n, h, 3)
    assert abs(exact[1] / exact[2] - 1) < 1e-12          # the double eigenvalue
    res = _solve(k, m, 3, 2, accurate=lambda lam: 2)
    assert kept_count(res.omega2, 2) == 3
    x = res.vectors
    r = np.linalg.norm(k @ x - x * res.omega2, axis=0) / res.omega2
    assert r.max() < 1e-9
    assert np.max(np.abs(res.omega2 / exact - 1)) < 1e-10


def test_an_eigenvalue_without_a_gap_is_not_converged_by_its_value():
    """The Kato–Temple test |θ − θ*| ≤ ‖r‖²/δ: θ = (1, 0.5, 0.5 + 1e-9) with residuals
    1e-6: for θ = 0.5 the gap to the other Ritz values is 1e-9, less the residual
    negative — no bound, not converged; θ = 1 with gap 0.5: 1e-12/0.5 = 2e-12 ≤ 1e-10."""
    from fxcb.reduce.blockeig import _value_converged

    theta = np.array([1.0, 0.5, 0.5 + 1e-9])
    res = np.full(3, 1e-6)
    assert list(_value_converged(theta, res, 0, 3)) == [True, False, False]
    # the same residual and a gap of 1e-3: bound 1e-9 > 1e-10 θ → not yet
    assert not _value_converged(np.array([1.0, 1.0 - 1e-3]), np.full(2, 1e-6), 0, 1)[0]
