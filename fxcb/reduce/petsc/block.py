"""The PETSc backend's block eigen path: the lowest pairs by block shift-invert
Krylov–Schur (:mod:`fxcb.reduce.blockeig`) on blocked MUMPS solves, for the
fixed-interface modes of a CB reduction and for normal modes (free-free with the
rigid motions deflated).
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc

from fxcb import timing
from fxcb.arrays import FloatArray
from fxcb.la_petsc import (
    allsum,
    comm_of,
    dense,
    factorize,
    matmul,
)
from fxcb.reduce.backend import (
    DEFLATED_SHIFT_RTOL,
    EigenPairs,
    kept_count,
)
from fxcb.reduce.blockeig import BlockEigenError, lowest_pairs, start_block
from fxcb.reduce.petsc.common import BLOCK_STATS, Restricted, _ldlt, _shifted
from fxcb.reduce.petsc.iterative import IterativePath

if TYPE_CHECKING:
    pass


class BlockPath(IterativePath):
    """Eigen solves on blocks of right-hand sides."""

    def _block_eigen(self, factor: Any, k_r: Restricted, m_r: Restricted,
                     count: int, accurate: int | None = None) -> EigenPairs:
        """The ``count`` lowest pairs of (K_ii, M_ii) by block shift-invert Krylov–Schur
        (:func:`fxcb.reduce.blockeig.lowest_pairs`): K_ii⁻¹ applied to blocks of
        ``settings.block_size`` right-hand sides by MatMatSolve on the MUMPS factor; beyond the
        :func:`fxcb.reduce.backend.kept_count` (``accurate``) kept pairs, the
        eigenvalues only.
        """
        n_local, n = m_r.getLocalSize()[0], m_r.getSize()[0]
        if count == 0:
            return EigenPairs(np.zeros(0), np.zeros((n_local, 0)))
        comm = m_r.getComm()
        mcomm = comm.tompi4py()
        cfg = self.settings
        width = min(cfg.block_size, n)

        def solve(rhs: FloatArray) -> FloatArray:
            return _mat_solve(factor, comm, rhs, n_local, n)

        start = start_block(m_r.global_rows(), width)
        try:
            res = lowest_pairs(solve, m_r.mult, lambda a: allsum(mcomm, a), start, count,
                               tol=cfg.block_tol, max_basis=min(count + cfg.basis_blocks * width, n),
                               keep_m=cfg.block_keep_m,
                               accurate=None if accurate is None
                               else (lambda lam: kept_count(lam, accurate)))
        except BlockEigenError:
            BLOCK_STATS["fallbacks"] += 1
            # rare (a nearly invariant block): SLEPc on K_ii, M_ii formed again, with a
            # factorisation of its own; the checks judge either result
            k_ii, m_ii = k_r.form(), m_r.form()
            return self._eps(k_ii, m_ii, count, 0.0, None)
        for name in ("solves", "blocks", "products", "restarts"):
            BLOCK_STATS[name] += getattr(res, name)
        return EigenPairs(res.omega2, res.vectors)

    def _normal_shift(self, k: Any, m: Any, shift: float | None, rigid: FloatArray | None
                      ) -> tuple[float, FloatArray | None, bool]:
        """(σ, P, whether the factor's inertia must decide definiteness) of
        :meth:`_block_lowest`: for a free body with rigid motions R, σ =
        −DEFLATED_SHIFT_RTOL max_i K_ii/M_ii and P = R M-orthonormalised; without R
        and shift σ = 0 (K SPD or not: decided by the factor); else the given σ.
        """
        if shift is None and rigid is not None and rigid.shape[1]:
            p = self._m_orthonormalize(rigid, m)
            ratio = k.getDiagonal().getArray() / m.getDiagonal().getArray()
            lam_max = self.comm.allreduce(float(ratio.max()) if ratio.size else 0.0, op=MPI.MAX)
            return -DEFLATED_SHIFT_RTOL * lam_max, p, False
        return (0.0, None, True) if shift is None else (float(shift), None, False)

    def _block_lowest(self, k: Any, m: Any, count: int, shift: float | None,
                      rigid: FloatArray | None, accurate: int | None) -> EigenPairs | None:
        """The ``count`` lowest pairs of (K, M) by block shift-invert Krylov–Schur
        (:func:`fxcb.reduce.blockeig.lowest_pairs`) on one MUMPS LDLᵀ factor of
        A = K − σM, applied to blocks of ``settings.block_size`` right-hand sides (MatMatSolve).

        * free body with its rigid motions R (``shift=None``, ``rigid``): P = R
          M-orthonormalised are the first pairs (ω² = 0); σ = −DEFLATED_SHIFT_RTOL
          max_i K_ii/M_ii, and every solve is followed by the projection
          Π = I − P (M P)ᵀ, so that the Krylov space stays M-orthogonal to P (SLEPc's
          deflation space); λ = σ + 1/θ;
        * ``shift=None`` without R: σ = 0, and the factor's inertia (null-pivot
          detection on) decides whether K is positive definite; if not, None (the
          caller takes the SLEPc path with its coarse pass);
        * a given shift σ: that one.

        The factor is kept (:attr:`_held`) for :attr:`on_factor` (σ = 0: A = K, whose
        solves are the completeness stage's static responses) and for the Sturm count
        (:meth:`count_below`: A is shifted in place, so MUMPS refactorises numerically
        on the symbolic analysis of this factor).  A block that turns nearly invariant
        (BlockEigenError) falls back to SLEPc Krylov–Schur on the same factor.
        """
        n_local, n = k.getLocalSize()[0], self.size(k)
        comm, mcomm = k.getComm(), comm_of(k)
        sigma, p, detect = self._normal_shift(k, m, shift, rigid)
        n_r = 0 if p is None else p.shape[1]
        a = _factored_copy(k, m, sigma)
        cholesky = self.solver == "mumps-cholesky"
        with timing.stage("factorise"):
            ksp = _ldlt(a, detect_null=detect) if cholesky else \
                factorize(a, self.solver, prefix="fxcb_shift_")
        if detect:
            nneg, nzero, _ = (int(v) for v in ksp.getPC().getFactorMatrix().getInertia())
            if nneg or nzero:              # K is not SPD: σ = 0 is no shift for it
                ksp.destroy()
                a.destroy()
                return None
        factor = ksp.getPC().getFactorMatrix()
        if cholesky:                       # entries in the factor (MUMPS INFOG(29))
            BLOCK_STATS["factor_entries"] = int(factor.getMumpsInfog(29))
        mp = matmul(m, p) if p is not None else None
        cfg = self.settings
        width = min(cfg.block_size, n - n_r)

        def deflate(x: FloatArray) -> FloatArray:
            if p is None or mp is None:
                return x
            return x - p @ allsum(mcomm, mp.T @ x)

        def solve(rhs: FloatArray) -> FloatArray:
            return deflate(_mat_solve(factor, comm, rhs, n_local, n))

        lo, hi = k.getOwnershipRange()
        start = deflate(start_block(np.arange(lo, hi), width))
        want = count - n_r
        with timing.stage("block eigen"):
            try:
                res = lowest_pairs(
                    solve, lambda x: matmul(m, x), lambda x: allsum(mcomm, x), start, want,
                    tol=cfg.block_tol, max_basis=min(want + cfg.basis_blocks * width, n - n_r),
                    keep_m=cfg.block_keep_m,
                    accurate=None if accurate is None
                    else (lambda lam: kept_count(lam, max(accurate - n_r, 0))))
                for name in ("solves", "blocks", "products", "restarts"):
                    BLOCK_STATS[name] += getattr(res, name)
                lam, vec = sigma + res.omega2, res.vectors
            except BlockEigenError:
                BLOCK_STATS["fallbacks"] += 1
                fallback = self._eps(k, m, want, sigma, ksp, deflate=p)
                lam, vec = fallback.omega2, fallback.vectors
        self._held = (k, m, a, ksp, sigma)
        if self.on_factor is not None and sigma == 0.0:
            with timing.stage("static responses"):
                self.static_responses = self.on_factor((k, ksp))
        if p is None:
            return EigenPairs(lam, vec)
        vec = self._m_orthonormalize(np.hstack([p, vec]), m)
        return EigenPairs(np.concatenate([np.zeros(n_r), lam]), vec, n_r)


def _factored_copy(k: Any, m: Any, sigma: float) -> Any:
    """A = K − σM, a copy (K may be shared: reuse, completeness) whose pattern holds
    M's, so that the Sturm count's A − shift·M keeps it (``_held_sturm``): for σ = 0,
    M's pattern with zeros plus K (0 + K = K exactly).
    """
    if sigma != 0.0:
        return _shifted(k, m, sigma)
    a = m.duplicate(copy=False)
    a.axpy(1.0, k, structure=PETSc.Mat.Structure.UNKNOWN_NONZERO_PATTERN)
    return a


def _mat_solve(factor: Any, comm: Any, rhs: FloatArray, n_local: int, n: int) -> FloatArray:
    """A⁻¹ R by one MatMatSolve on ``factor`` for local rows R (n_local × b)."""
    b = dense(comm, rhs, (n_local, n))
    x = dense(comm, np.zeros_like(rhs), (n_local, n))
    factor.matSolve(b, x)
    out = np.array(x.getDenseArray(), copy=True)
    b.destroy()
    x.destroy()
    return out
