"""Linear-algebra backends behind the reduction methods.

A backend factorises sparse symmetric matrices and solves the generalized symmetric
eigenproblem K φ = λ M φ for its lowest eigenpairs in shift-invert form about σ ≤ 0:

    (K − σ M)⁻¹ M φ = μ φ,    λ = σ + 1/μ

The factorisation of K − σ M can be passed in, so that the one used for the static
constraint modes serves the eigen solve too (factorise once).  This module holds the
numpy/scipy backend; the PETSc/SLEPc backend implements the same protocol in its own
bindings module.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Protocol

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from fxcb import timing
from fxcb.reduce.verify import ModeCheck, check_modes, dense_count_below, norm1

if TYPE_CHECKING:
    from fxcb.constrain import ConstraintBasis, Partition
    from fxcb.reduce.methods import CBParts

#: A sparse symmetric matrix of some backend (scipy.sparse, or a PETSc Mat).
Matrix = Any
#: gep(A, B, lo, hi) → eigenpairs lo..hi (ascending, 0-based) of A x = λ B x, B SPD.
DenseGEP = Callable[[np.ndarray, np.ndarray, int, int], tuple[np.ndarray, np.ndarray]]

# Spectrum thresholds, relative to the eigenvalue scale ‖K‖₁/‖M‖₁ (≈ λ_max), so that
# they do not depend on units.  Below RIGID_RTOL a standard-form eigenvalue is
# round-off of a rigid-body mode (LAPACK resolves λ to ~ε λ_max).
RIGID_RTOL = 1e-8
# Free-free shift: σ = −SHIFT_FRACTION λ_e, λ_e the lowest elastic eigenvalue, so that
# K − σM is SPD and the wanted pairs are well separated in μ; before λ_e is known,
# σ₀ = −COARSE_SHIFT_RTOL ‖K‖₁/‖M‖₁.
SHIFT_FRACTION = 1e-2
COARSE_SHIFT_RTOL = 1e-4
# Eigenvalues closer than this (relative) form one repeated eigenvalue: a truncation
# never splits such a cluster, since any basis of it is an equally valid answer and a
# split one would differ between solvers, runs and process counts.
CLUSTER_RTOL = 1e-6
# Extra pairs computed beyond a requested count, to see whether a cluster is split.
CLUSTER_LOOKAHEAD = 4


def complete_cluster(omega2: np.ndarray, count: int, scale: float) -> int:
    """The smallest n ≥ ``count`` such that pairs n−1 and n are not one repeated
    eigenvalue (|Δλ| > CLUSTER_RTOL · max(|λ|, RIGID_RTOL · scale)).

    Raises:
        ValueError: the cluster runs to the end of the computed pairs although more
            exist (the caller computed too few).
    """
    lam = np.asarray(omega2)
    n = count
    while 0 < n < lam.size:
        ref = max(abs(lam[n - 1]), abs(lam[n]), RIGID_RTOL * scale)
        if lam[n] - lam[n - 1] > CLUSTER_RTOL * ref:
            return n
        n += 1
    return n


class Factor(Protocol):
    """A factorisation of a sparse symmetric matrix A."""

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """A⁻¹ rhs for rhs of shape (n,) or (n, m)."""


@dataclass(frozen=True)
class EigenPairs:
    """Lowest eigenpairs: ``omega2`` (m,) ascending [rad²/s²] and M-orthonormal
    ``vectors`` (n × m)."""

    omega2: np.ndarray
    vectors: np.ndarray


@dataclass(frozen=True)
class StaticAndFixed:
    """Φ_c (local interior rows × n_b), the fixed-interface pairs (local rows), their
    verification, and the global row range [lo, hi) this process owns of K."""

    static: np.ndarray
    pairs: EigenPairs
    check: ModeCheck
    row_range: tuple[int, int]
    k_ii: Any = None
    m_ii: Any = None


class Backend(Protocol):
    """What the reduction methods need from a linear-algebra backend.

    Dense blocks (bases, mode vectors) are numpy arrays of the rows this process
    owns, in the backend's global order (all rows in serial); small reduced matrices
    (r × r) are replicated on every process.
    """

    name: str

    def size(self, a: Matrix) -> int:
        """Global number of rows of ``a``."""

    def project(self, a: Matrix, basis: "ConstraintBasis") -> Matrix:
        """B_rᵀ A B_r (Eq. 6)."""

    def expand(self, basis: "ConstraintBasis", x: np.ndarray, full: Matrix) -> np.ndarray:
        """B_r x for local rows x (n_r_local × m) → local rows of the space of ``full``
        (the matrix B_r was applied to)."""

    def static_and_fixed_modes(self, k: Matrix, m: Matrix, partition: "Partition",
                               n_fixed: int) -> "StaticAndFixed":
        """Φ_c = −K_ii⁻¹ K_ib (local interior rows × n_b) and the ``n_fixed`` lowest
        fixed-interface pairs of (K_ii, M_ii), from one factorisation of K_ii;
        verified."""

    def ritz(self, parts: "CBParts") -> np.ndarray:
        """Local rows of Φ_CB = [[I, 0], [Φ_c, Φ_f]] (Eq. 24) in the global order."""

    def galerkin(self, a: Matrix, phi: np.ndarray) -> np.ndarray:
        """Φᵀ A Φ (replicated, symmetrised)."""

    def lowest_modes(self, k: Matrix, m: Matrix, count: int,
                     shift: float | None = 0.0) -> EigenPairs:
        """The ``count`` lowest eigenpairs by shift-invert about ``shift``;
        ``shift=None`` means K may be singular (free-free): the backend picks a small
        negative shift itself."""

    def dense_modes(self, k: np.ndarray, m: np.ndarray, count: int) -> EigenPairs:
        """The same for small replicated dense matrices (second stage); K may be
        singular."""

    def check(self, k: Matrix, m: Matrix, vectors: np.ndarray, omega2: np.ndarray,
              stage: str) -> ModeCheck:
        """Verify eigenpairs (see :mod:`fxcb.reduce.verify`)."""

    def count_below(self, k: Matrix, m: Matrix, shift: float) -> int | None:
        """Number of eigenvalues of (K, M) below ``shift`` from the inertia of
        K − shift·M (Sturm sequence); None when the backend cannot factor it so."""


def eigen_scale(k: sp.spmatrix | np.ndarray, m: sp.spmatrix | np.ndarray) -> float:
    """‖K‖₁/‖M‖₁ [rad²/s²], a unit-consistent proxy for λ_max."""
    return norm1(k) / norm1(m)


def free_free_shift(omega2: np.ndarray, scale: float) -> float:
    """σ = −SHIFT_FRACTION λ_e from estimated eigenvalues (λ_e the lowest above the
    rigid threshold); −COARSE_SHIFT_RTOL · scale when all of them are rigid."""
    elastic = omega2[omega2 > RIGID_RTOL * scale]
    if elastic.size == 0:
        return -COARSE_SHIFT_RTOL * scale
    return -SHIFT_FRACTION * float(elastic.min())


def _m_orthonormalize(vectors: np.ndarray, m: sp.spmatrix | np.ndarray) -> np.ndarray:
    """V L⁻ᵀ with L Lᵀ = Vᵀ M V: Gram–Schmidt in the M inner product, in eigenvalue
    order.  Shift-invert vectors are (K − σM)-orthogonal; when K − σM is ill-conditioned
    their M-orthogonality is only ~ε cond, and this restores it to ε."""
    gram = vectors.T @ np.asarray(m @ vectors)
    chol = np.linalg.cholesky(0.5 * (gram + gram.T))
    return sla.solve_triangular(chol, vectors.T, lower=True).T


def hybrid_dense_modes(k: np.ndarray, m: np.ndarray, count: int, gep: DenseGEP) -> EigenPairs:
    """The ``count`` lowest pairs of a small dense pencil, K possibly singular, by a
    dense generalized symmetric solver ``gep`` used in two forms joined at
    λ_split = √(λ_e ‖K‖₁/‖M‖₁):

    * the standard form K φ = λ M φ resolves every λ to ~ε λ_max: right for the
      upper part;
    * the inverse form M φ = μ (K − σM) φ, σ = −λ_e/100, resolves the low part (rigid
      and first elastic modes) to ~ε |λ − σ| instead.

    The union is M-orthonormalised in eigenvalue order.
    """
    n = k.shape[0]
    _check_count(count, n)
    if count == 0:
        return EigenPairs(np.zeros(0), np.zeros((n, 0)))
    lam, vec = gep(k, m, 0, count - 1)
    scale = eigen_scale(k, m)
    sigma = free_free_shift(lam, scale)
    split = np.sqrt(-sigma / SHIFT_FRACTION * scale)
    n_low = int(np.count_nonzero(lam < split))
    if n_low:
        mu, low = gep(m, k - sigma * m, n - n_low, n - 1)
        order = np.argsort(-mu)
        lam, vec = lam.copy(), vec.copy()
        lam[:n_low] = sigma + 1.0 / mu[order]
        vec[:, :n_low] = low[:, order]
    return EigenPairs(lam, _m_orthonormalize(vec, m))


def ritz_rows(parts: "CBParts") -> np.ndarray:
    """Rows [lo, hi) of Φ_CB = [[I, 0], [Φ_c, Φ_f]] (Eq. 24) in the global order, from
    the locally owned interior rows of Φ_c and Φ_f."""
    p = parts.partition
    lo, hi = parts.row_range
    nb, k = p.n_boundary, parts.fixed.shape[1]
    phi = np.zeros((hi - lo, nb + k))
    bmask = (p.boundary >= lo) & (p.boundary < hi)
    phi[p.boundary[bmask] - lo, np.flatnonzero(bmask)] = 1.0
    imask = (p.interior >= lo) & (p.interior < hi)
    rows = p.interior[imask] - lo
    phi[rows, :nb] = parts.static
    phi[rows, nb:] = parts.fixed
    return phi


def _lapack_gep(a: np.ndarray, b: np.ndarray, lo: int, hi: int) -> tuple[np.ndarray, np.ndarray]:
    return sla.eigh(a, b, subset_by_index=[lo, hi])


class _SuperLU:
    def __init__(self, a: sp.spmatrix) -> None:
        self._lu = spla.splu(sp.csc_matrix(a))

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        return self._lu.solve(np.asarray(rhs, dtype=float))


class ScipyBackend:
    """numpy/scipy backend: SuperLU factorisation, ARPACK (``eigsh``) shift-invert, and
    LAPACK for problems small enough to solve densely (n ≤ ``dense_limit``)."""

    name = "scipy"

    def __init__(self, dense_limit: int = 1500) -> None:
        self.dense_limit = dense_limit

    def factorize(self, a: sp.spmatrix) -> Factor:
        return _SuperLU(a)

    def size(self, a: sp.spmatrix) -> int:
        if a.shape[0] != a.shape[1]:
            raise ValueError(f"matrix of shape {a.shape} is not square")
        return int(a.shape[0])

    def project(self, a: sp.spmatrix, basis: "ConstraintBasis") -> sp.csr_matrix:
        return basis.project(a)

    def expand(self, basis: "ConstraintBasis", x: np.ndarray, full: sp.spmatrix) -> np.ndarray:
        return basis.expand(x)

    def static_and_fixed_modes(self, k: sp.spmatrix, m: sp.spmatrix, partition: "Partition",
                               n_fixed: int) -> "StaticAndFixed":
        kc, mc = sp.csr_matrix(k), sp.csr_matrix(m)
        if mc.shape != kc.shape:
            raise ValueError(f"K {kc.shape} and M {mc.shape} differ in size")
        i, b = partition.interior, partition.boundary
        k_ii, m_ii = kc[i][:, i], mc[i][:, i]
        with timing.stage("factorise"):
            factor = self.factorize(k_ii)
        with timing.stage("static modes"):
            static = -factor.solve(kc[i][:, b].toarray()) if b.size else np.zeros((i.size, 0))
        with timing.stage("fixed-interface eigen"):
            pairs = self.lowest_modes(k_ii, m_ii, n_fixed, shift=0.0, factor=factor)
        check = self.check(k_ii, m_ii, pairs.vectors, pairs.omega2, "fixed-interface")
        return StaticAndFixed(static.reshape(i.size, b.size), pairs, check, (0, partition.n),
                              k_ii, m_ii)

    def ritz(self, parts: "CBParts") -> np.ndarray:
        return ritz_rows(parts)

    def dense_modes(self, k: np.ndarray, m: np.ndarray, count: int) -> EigenPairs:
        return hybrid_dense_modes(np.asarray(k), np.asarray(m), count, _lapack_gep)

    def galerkin(self, a: sp.spmatrix, phi: np.ndarray) -> np.ndarray:
        r = phi.T @ np.asarray(a @ phi)
        return 0.5 * (r + r.T)

    def check(self, k: sp.spmatrix, m: sp.spmatrix, vectors: np.ndarray, omega2: np.ndarray,
              stage: str) -> ModeCheck:
        with timing.stage("verification"):
            return check_modes(k, m, vectors, omega2, stage)

    def count_below(self, k: sp.spmatrix, m: sp.spmatrix, shift: float) -> int | None:
        """Dense inertia up to ``dense_limit`` DOFs; scipy has no sparse LDLᵀ, so larger
        problems report None (use the PETSc backend for a counted Sturm check)."""
        if k.shape[0] > self.dense_limit:
            return None
        with timing.stage("verification"):
            return dense_count_below(k.toarray(), m.toarray(), shift)

    def lowest_modes(self, k: sp.spmatrix, m: sp.spmatrix, count: int,
                     shift: float | None = 0.0, factor: Factor | None = None) -> EigenPairs:
        n = k.shape[0]
        _check_count(count, n)
        if n <= self.dense_limit or count >= n // 2:
            return self.dense_modes(k.toarray(), m.toarray(), count)
        if shift is None:
            # Free-free: a coarse pass at σ₀ locates λ_e, then the accurate pass.
            scale = eigen_scale(k, m)
            coarse = self._arpack(k, m, count, -COARSE_SHIFT_RTOL * scale, None, tol=1e-6)
            shift, factor = free_free_shift(coarse.omega2, scale), None
        return self._arpack(k, m, count, shift, factor, tol=1e-13)

    def _arpack(self, k: sp.spmatrix, m: sp.spmatrix, count: int, shift: float,
                factor: Factor | None, tol: float) -> EigenPairs:
        n = k.shape[0]
        if factor is None:
            factor = self.factorize(sp.csr_matrix(k - shift * m))
        op = spla.LinearOperator((n, n), matvec=factor.solve, dtype=float)
        v0 = np.random.default_rng(0).standard_normal(n)
        lam, vec = spla.eigsh(sp.csr_matrix(k), k=count, M=sp.csr_matrix(m), sigma=shift,
                              which="LM", OPinv=op, tol=tol, v0=v0)
        order = np.argsort(lam)
        return EigenPairs(lam[order], _m_orthonormalize(vec[:, order], m))


def _check_count(count: int, n: int) -> None:
    if count < 0 or count > n:
        raise ValueError(f"modes: {count} requested, but the problem has {n} DOFs")


SCIPY = ScipyBackend()
