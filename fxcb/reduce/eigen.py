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
from typing import Protocol

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from fxcb.reduce.verify import norm1

# Spectrum thresholds, relative to the eigenvalue scale ‖K‖₁/‖M‖₁ (≈ λ_max), so that
# they do not depend on units.  Below RIGID_RTOL a standard-form eigenvalue is
# round-off of a rigid-body mode (LAPACK resolves λ to ~ε λ_max).
RIGID_RTOL = 1e-8
# Free-free shift: σ = −SHIFT_FRACTION λ_e, λ_e the lowest elastic eigenvalue, so that
# K − σM is SPD and the wanted pairs are well separated in μ; before λ_e is known,
# σ₀ = −COARSE_SHIFT_RTOL ‖K‖₁/‖M‖₁.
SHIFT_FRACTION = 1e-2
COARSE_SHIFT_RTOL = 1e-4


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


class Backend(Protocol):
    """What the reduction methods need from a linear-algebra backend."""

    name: str

    def factorize(self, a: sp.spmatrix) -> Factor:
        """Factorise the sparse symmetric matrix ``a``."""

    def lowest_modes(self, k: sp.spmatrix, m: sp.spmatrix, count: int,
                     shift: float | None = 0.0, factor: Factor | None = None) -> EigenPairs:
        """The ``count`` lowest eigenpairs by shift-invert about ``shift``; ``factor``
        factorises K − shift·M when given.  ``shift=None`` means K may be singular
        (free-free): the backend picks a small negative shift itself."""

    def dense_modes(self, k: np.ndarray, m: np.ndarray, count: int) -> EigenPairs:
        """The same for small dense matrices (second-stage problem); K may be
        singular."""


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

    def dense_modes(self, k: np.ndarray, m: np.ndarray, count: int) -> EigenPairs:
        """LAPACK, in two forms joined at λ_split = √(λ_e ‖K‖₁/‖M‖₁).

        The standard form K φ = λ M φ resolves every λ to ~ε λ_max: right for the
        upper part.  The inverse form M φ = μ (K − σM) φ, σ = −λ_e/100, resolves the
        low part (rigid and first elastic modes) to ~ε |λ − σ| instead.  The union is
        M-orthonormalised in eigenvalue order.
        """
        n = k.shape[0]
        _check_count(count, n)
        if count == 0:
            return EigenPairs(np.zeros(0), np.zeros((n, 0)))
        k, m = np.asarray(k), np.asarray(m)
        lam, vec = sla.eigh(k, m, subset_by_index=[0, count - 1])
        scale = eigen_scale(k, m)
        sigma = free_free_shift(lam, scale)
        split = np.sqrt(-sigma / SHIFT_FRACTION * scale)
        n_low = int(np.count_nonzero(lam < split))
        if n_low:
            mu, low = sla.eigh(m, k - sigma * m, subset_by_index=[n - n_low, n - 1])
            order = np.argsort(-mu)
            lam, vec = lam.copy(), vec.copy()
            lam[:n_low] = sigma + 1.0 / mu[order]
            vec[:, :n_low] = low[:, order]
        return EigenPairs(lam, _m_orthonormalize(vec, m))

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
