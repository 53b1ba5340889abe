"""The numpy/scipy backend of :class:`fxcb.reduce.backend.Backend`: SuperLU, ARPACK
and LAPACK (serial; small problems, tests and the 1D beam).
"""
from __future__ import annotations

from typing import cast

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from fxcb import timing
from fxcb.arrays import FloatArray
from fxcb.constrain import ConstraintBasis, Partition
from fxcb.reduce.backend import (
    COARSE_SHIFT_RTOL,
    DEFLATED_SHIFT_RTOL,
    DenseModes,
    EigenPairs,
    Factor,
    StaticAndFixed,
    _m_orthonormalize,
    check_count,
    dense_modes,
    eigen_scale,
    free_free_shift,
    kept_count,
)
from fxcb.reduce.verify import ModeCheck, check_modes, dense_count_below


def _lapack_gep(a: FloatArray, b: FloatArray, lo: int, hi: int) -> tuple[FloatArray, FloatArray]:
    return cast(tuple[FloatArray, FloatArray], sla.eigh(a, b, subset_by_index=[lo, hi]))


class _SuperLU:
    def __init__(self, a: sp.spmatrix) -> None:
        self._lu = spla.splu(sp.csc_matrix(a))

    def solve(self, rhs: FloatArray) -> FloatArray:
        return cast(FloatArray, self._lu.solve(np.asarray(rhs, dtype=float)))


class ScipyBackend:
    """numpy/scipy backend: SuperLU factorisation, ARPACK (``eigsh``) shift-invert, and
    LAPACK for problems small enough to solve densely (n ≤ ``dense_limit``).
    """

    name = "scipy"

    def __init__(self, dense_limit: int = 1500) -> None:
        self.dense_limit = dense_limit

    def factorize(self, a: sp.spmatrix) -> Factor:
        """A SuperLU factorisation of ``a``."""
        return _SuperLU(a)

    def size(self, a: sp.spmatrix) -> int:
        """Number of rows of a square matrix."""
        if a.shape[0] != a.shape[1]:
            raise ValueError(f"matrix of shape {a.shape} is not square")
        return int(a.shape[0])

    def project(self, a: sp.spmatrix, basis: ConstraintBasis) -> sp.csr_matrix:
        """B_rᵀ A B_r (Eq. 6)."""
        return basis.project(a)

    def expand(self, basis: ConstraintBasis, x: FloatArray, full: sp.spmatrix) -> FloatArray:
        """B_r x."""
        return basis.expand(x)

    def static_and_fixed_modes(self, k: sp.spmatrix, m: sp.spmatrix, partition: Partition,
                               n_fixed: int, rigid: FloatArray | None = None,
                               accurate: int | None = None) -> StaticAndFixed:
        """Φ_c = −K_ii⁻¹ K_ib and the fixed-interface pairs from one SuperLU factorisation
        (``rigid`` is not needed by a factorisation and is ignored); every pair is
        converged, the check covers the :func:`kept_count` (``accurate``) kept ones.
        """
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
        keep = kept_count(pairs.omega2, accurate)
        check = self.check(k_ii, m_ii, pairs.vectors[:, :keep], pairs.omega2[:keep],
                           "fixed-interface")
        return StaticAndFixed(static.reshape(i.size, b.size), pairs, check, (0, partition.n),
                              k_ii, m_ii)

    def dense_modes(self, k: FloatArray, m: FloatArray, count: int,
                    rigid: FloatArray | None = None) -> DenseModes:
        """The lowest pairs of a small dense pencil (LAPACK; see
        :func:`fxcb.reduce.backend.dense_modes`).
        """
        return dense_modes(np.asarray(k), np.asarray(m), count, _lapack_gep, rigid)

    def allsum(self, x: FloatArray) -> FloatArray:
        """``x`` itself (one process)."""
        return x

    def galerkin(self, a: sp.spmatrix, phi: FloatArray) -> FloatArray:
        """Φᵀ A Φ, symmetrised."""
        r = phi.T @ np.asarray(a @ phi)
        return cast(FloatArray, 0.5 * (r + r.T))

    def check(self, k: sp.spmatrix, m: sp.spmatrix, vectors: FloatArray, omega2: FloatArray,
              stage: str) -> ModeCheck:
        """Verify eigenpairs (see :mod:`fxcb.reduce.verify`)."""
        with timing.stage("verification"):
            return check_modes(k, m, vectors, omega2, stage)

    def count_below(self, k: sp.spmatrix, m: sp.spmatrix, shift: float) -> int | None:
        """Eigenvalues below σ by Sylvester's law of inertia: dense up to
        ``dense_limit`` DOFs; above, the sign of the pivots of a SuperLU factorisation
        of K − σM with symmetric (diagonal-only) pivoting, A = Pᵀ L U P, whose U diagonal
        is the D of an LDLᵀ.  When SuperLU had to pivot off the diagonal (row and column
        permutations differ) the count is unknown: None (recorded, not a failure).
        """
        if k.shape[0] <= self.dense_limit:
            with timing.stage("verification"):
                return dense_count_below(k.toarray(), m.toarray(), shift)
        with timing.stage("verification"):
            a = sp.csc_matrix(k - shift * m)
            try:
                lu = spla.splu(a, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                               options={"SymmetricMode": True})
            except RuntimeError:          # an exactly singular pivot: σ is an eigenvalue
                return None
            if not np.array_equal(lu.perm_r, lu.perm_c):
                return None
            return int(np.count_nonzero(lu.U.diagonal() < 0.0))

    def lowest_modes(self, k: sp.spmatrix, m: sp.spmatrix, count: int,
                     shift: float | None = 0.0, factor: Factor | None = None, *,
                     rigid: FloatArray | None = None,
                     accurate: int | None = None) -> EigenPairs:
        """The ``count`` lowest pairs: LAPACK when small, else ARPACK shift-invert;
        with ``rigid`` (a free body's rigid motions) those come first, ω² = 0, and the
        elastic pairs are found in their M-orthogonal complement.  ``accurate`` is
        not used (every pair is converged with its vector).
        """
        n = k.shape[0]
        check_count(count, n)
        if n <= self.dense_limit or count >= n // 2:
            return self.dense_modes(k.toarray(), m.toarray(), count, rigid).pairs
        if shift is None and rigid is not None and rigid.shape[1]:
            return self._deflated(k, m, count, rigid)
        if shift is None:
            # Free-free: a coarse pass at σ₀ locates λ_e, then the accurate pass.
            scale = eigen_scale(k, m)
            coarse = self._arpack(k, m, count, -COARSE_SHIFT_RTOL * scale, None, tol=1e-6)
            shift, factor = free_free_shift(coarse.omega2, scale), None
        return self._arpack(k, m, count, shift, factor, tol=1e-13)

    def _deflated(self, k: sp.spmatrix, m: sp.spmatrix, count: int,
                  rigid: FloatArray) -> EigenPairs:
        """Rigid motions P (M-orthonormal) first, then ARPACK on the deflated
        operator (I − P Pᵀ M)(K − σM)⁻¹ about σ = −DEFLATED_SHIFT_RTOL λ̂_max.
        """
        n_r = rigid.shape[1]
        p = _m_orthonormalize(rigid, m)
        lam_max = float(np.max(k.diagonal() / m.diagonal()))
        shift = -DEFLATED_SHIFT_RTOL * lam_max
        elastic = self._arpack(k, m, count - n_r, shift, None, tol=1e-13, deflate=p)
        vec = _m_orthonormalize(np.hstack([p, elastic.vectors]), m)
        return EigenPairs(np.concatenate([np.zeros(n_r), elastic.omega2]), vec, n_r)

    def _arpack(self, k: sp.spmatrix, m: sp.spmatrix, count: int, shift: float,
                factor: Factor | None, tol: float,
                deflate: FloatArray | None = None) -> EigenPairs:
        n = k.shape[0]
        if count == 0:
            return EigenPairs(np.zeros(0), np.zeros((n, 0)))
        if factor is None:
            factor = self.factorize(sp.csr_matrix(k - shift * m))
        mp = None if deflate is None else np.asarray(m @ deflate)

        def apply(x: FloatArray, _f: Factor = factor) -> FloatArray:
            y = _f.solve(x)
            if deflate is None or mp is None:
                return y
            return y - deflate @ (mp.T @ y)     # (I − P Pᵀ M)(K − σM)⁻¹
        op = spla.LinearOperator((n, n), matvec=apply, dtype=float)
        v0 = np.random.default_rng(0).standard_normal(n)
        if deflate is not None and mp is not None:
            v0 = v0 - deflate @ (mp.T @ v0)
        lam, vec = spla.eigsh(sp.csr_matrix(k), k=count, M=sp.csr_matrix(m), sigma=shift,
                              which="LM", OPinv=op, tol=tol, v0=v0)
        order = np.argsort(lam)
        return EigenPairs(lam[order], _m_orthonormalize(vec[:, order], m))


SCIPY = ScipyBackend()
