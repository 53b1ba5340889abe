"""The PETSc backend's direct path: one MUMPS factorisation of K_ii for the static
constraint modes and the fixed-interface eigen solve (block or SLEPc), and the
normal-mode solves (block on one LDLᵀ factor, or SLEPc with its coarse pass).
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc

from fxcb import budget, timing
from fxcb.arrays import FloatArray
from fxcb.la_petsc import (
    dense,
    owned_is,
)
from fxcb.reduce.backend import (
    COARSE_SHIFT_RTOL,
    DEFLATED_SHIFT_RTOL,
    EigenPairs,
    StaticAndFixed,
    check_count,
    free_free_shift,
    kept_count,
)
from fxcb.reduce.petsc.block import BlockPath
from fxcb.reduce.petsc.common import Restricted, _index_key, _reuse
from fxcb.vocabulary import ITERATIVE

if TYPE_CHECKING:
    from fxcb.constrain import Partition


class DirectPath(BlockPath):
    """Factorisations and the solves built on them."""

    def lowest_modes(self, k: Any, m: Any, count: int, shift: float | None = 0.0,
                     factor: Any | None = None, *,
                     rigid: FloatArray | None = None,
                     accurate: int | None = None) -> EigenPairs:
        """The ``count`` lowest pairs by shift-invert (see the protocol): with the block
        eigensolver (the default, :meth:`_block_lowest`) on one MUMPS factor that then
        also serves :attr:`on_factor` and the Sturm count; else SLEPc Krylov–Schur.
        ``accurate``: the block solver converges only the first
        :func:`~fxcb.reduce.backend.kept_count` pairs with their vectors, the rest
        (a look-ahead) to their eigenvalues.

        With ``rigid`` (local rows of a free body's rigid motions, ``shift=None``) the
        rigid modes come first (ω² = 0, M-orthonormalised) and Krylov–Schur runs with
        them as its deflation space about σ = −DEFLATED_SHIFT_RTOL max_i K_ii/M_ii:
        one pass, no coarse estimate of λ_e.
        """
        if self.solver == ITERATIVE:
            raise ValueError('reduction.solver: "iterative" solves K_ii of the Craig–Bampton '
                             "methods; normal-modes needs a factorisation (mumps-cholesky "
                             "or mumps-lu)")
        n = self.size(k)
        check_count(count, n)
        self._drop_held()
        cfg = self.settings
        if self.eigensolver == "block" and n >= max(cfg.block_min_dofs, count + 8 * cfg.block_size):
            pairs = self._block_lowest(k, m, count, shift, rigid, accurate)
            if pairs is not None:
                return pairs
        if shift is None and rigid is not None and rigid.shape[1]:
            n_r = rigid.shape[1]
            p = self._m_orthonormalize(rigid, m)
            dk, dm = k.getDiagonal(), m.getDiagonal()
            ratio = dk.getArray() / dm.getArray()
            lam_max = self.comm.allreduce(float(ratio.max()) if ratio.size else 0.0, op=MPI.MAX)
            elastic = self._eps(k, m, count - n_r, -DEFLATED_SHIFT_RTOL * lam_max, None,
                                deflate=p)
            vec = self._m_orthonormalize(np.hstack([p, elastic.vectors]), m)
            return EigenPairs(np.concatenate([np.zeros(n_r), elastic.omega2]), vec, n_r)
        if shift is None:
            if self._positive_definite(k):
                shift = 0.0                     # no rigid motion: plain shift-invert
            else:
                # Free-free: a coarse pass at σ₀ locates λ_e, then the accurate pass.
                scale = k.norm(PETSc.NormType.NORM_1) / m.norm(PETSc.NormType.NORM_1)
                coarse = self._eps(k, m, count, -COARSE_SHIFT_RTOL * scale, None, tol=1e-6)
                shift, factor = free_free_shift(coarse.omega2, scale), None
        return self._eps(k, m, count, shift, factor)

    def static_and_fixed_modes(self, k: Any, m: Any, partition: Partition,
                               n_fixed: int, rigid: FloatArray | None = None,
                               accurate: int | None = None) -> StaticAndFixed:
        """Φ_c and the fixed-interface pairs from one MUMPS factorisation of K_ii.

        Pairs beyond the :func:`fxcb.reduce.backend.kept_count` (``accurate``) kept
        ones are converged by the block eigensolver to their eigenvalues only
        (:data:`fxcb.reduce.blockeig.VALUE_RTOL`); the check covers the kept ones.

        With the block eigensolver K_ii lives only for its factorisation; the pairs'
        products with K_ii and M_ii go through K and M (:class:`Restricted`), and the
        returned ``k_ii``/``m_ii`` are such restrictions, formed again only for the
        Sturm count (after this factor is released).

        With ``solver = "iterative"``, or when the factor of K_ii would not fit in
        memory (:func:`fxcb.budget.direct_fits`, one line on stderr says so), no
        factorisation: :meth:`_iterative_static_and_fixed`; ``rigid`` (local rows of
        K's coordinates, n × n_r) are then GAMG's near-nullspace.
        """
        self.used_solver = self.solver
        if self.solver != ITERATIVE:
            reason = self._factor_too_large(k, partition.n_interior)
            if reason:
                if self.comm.rank == 0:
                    import sys
                    print(f"fxcb: note: reduction.solver: the iterative path (CG + GAMG) "
                          f"is used instead of {self.solver}: {reason}",
                          file=sys.stderr, flush=True)
                self.used_solver = ITERATIVE
        if self.used_solver == ITERATIVE:
            return self._iterative_static_and_fixed(k, m, partition, n_fixed, rigid,
                                                    accurate)
        table = _reuse.get()
        # the block solver wants a Krylov space of several blocks; small problems take
        # SLEPc's (memory does not matter there)
        width = self.settings.block_size
        block = self.eigensolver == "block" and \
            partition.n_interior >= max(self.settings.block_min_dofs, n_fixed + 8 * width)
        key = ("cb", id(k), id(m), self.solver, block,
               _index_key(partition.interior, partition.boundary))
        is_i = owned_is(k, partition.interior)
        k_r, m_r = Restricted(k, is_i), Restricted(m, is_i)
        if table is not None and key in table:
            _k, _m, held, static = table[key]
        else:
            is_b = owned_is(k, partition.boundary, columns=True)
            k_ii = k.createSubMatrix(is_i, is_i)
            with timing.stage("factorise"):
                ksp = self.factorize(k_ii, prefix="fxcb_kii_")
            with timing.stage("static modes"):
                static = self._static_modes(k, ksp.getPC().getFactorMatrix(), is_i, is_b,
                                            partition.n_boundary)
            if block:
                held = ksp.getPC().getFactorMatrix()    # the factor outlives K_ii, KSP
                ksp.destroy()
                k_ii.destroy()
                budget.return_freed_memory()        # K_ii's copy, before the basis
            else:
                held = (ksp, k_ii, m.createSubMatrix(is_i, is_i))
            del ksp, k_ii
            if table is not None:
                table[key] = (k, m, held, static)
        with timing.stage("fixed-interface eigen"):
            if block:
                pairs = self._block_eigen(held, k_r, m_r, n_fixed, accurate)
            else:
                ksp, k_ii, m_ii = held
                pairs = self._eps(k_ii, m_ii, n_fixed, 0.0, ksp)
        if self.on_static is not None:
            self._respond(k, partition, held if block else held[0], static)
        del held
        keep = kept_count(pairs.omega2, accurate)
        check = self.check(k_r, m_r, pairs.vectors[:, :keep], pairs.omega2[:keep],
                           "fixed-interface")
        return StaticAndFixed(static, pairs, check, k.getOwnershipRange(), k_r, m_r)

    def _static_modes(self, k: Any, factor: Any, is_i: Any, is_b: Any, nb: int) -> FloatArray:
        """Φ_c = −K_ii⁻¹ K_ib: the n_b right-hand sides in one blocked MUMPS solve
        (MatMatSolve on the factor); n_i_local × n_b.
        """
        n_i_local, n_i = is_i.getLocalSize(), is_i.getSize()
        if not nb:
            return np.zeros((n_i_local, 0))
        import scipy.sparse as sp

        k_ib = k.createSubMatrix(is_i, is_b)
        ai, aj, av = k_ib.getValuesCSR()          # local rows, global columns 0..nb-1
        rhs = -sp.csr_matrix((av, aj, ai), shape=(n_i_local, nb)).toarray()
        k_ib.destroy()
        comm = k.getComm()
        size = (n_i_local, n_i)
        b = dense(comm, rhs, size)
        x = dense(comm, np.zeros_like(rhs), size)
        factor.matSolve(b, x)
        static = np.array(x.getDenseArray(), copy=True)
        b.destroy()
        x.destroy()
        return static
