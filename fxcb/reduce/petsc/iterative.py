"""The PETSc backend's iterative path (``reduction.solver = "iterative"``, or taken
when the factor would not fit): CG + GAMG solves of K_ii for the static modes and,
inside Krylov–Schur shift-invert (or LOBPCG), for the fixed-interface pairs.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from petsc4py import PETSc
from slepc4py import SLEPc

from fxcb import timing
from fxcb.arrays import FloatArray
from fxcb.la_petsc import (
    KRYLOV,
    iterative_solver,
    krylov_solve,
    owned_is,
)
from fxcb.reduce.backend import (
    EigenPairs,
    StaticAndFixed,
    kept_count,
)
from fxcb.reduce.petsc.checks import Checks
from fxcb.reduce.petsc.common import Restricted, _converged_pairs

if TYPE_CHECKING:
    from fxcb.constrain import Partition


class IterativePath(Checks):
    """Craig–Bampton's K_ii solves without a factorisation."""

    def _iterative_static_and_fixed(self, k: Any, m: Any, partition: Partition,
                                    n_fixed: int, rigid: FloatArray | None,
                                    accurate: int | None = None) -> StaticAndFixed:
        """Φ_c = −K_ii⁻¹ K_ib by conjugate gradients with GAMG, given the rigid-body
        motions of the interior rows as near-nullspace (MatSetNearNullSpace), each
        column to ‖r‖ ≤ ITERATIVE_RTOL ‖b‖; the fixed-interface pairs by Krylov–Schur
        shift-invert about 0 on the same CG solves (``settings.iterative_eigen`` = "sinvert"; or
        LOBPCG preconditioned by the same GAMG, "lobpcg", measured less reliable).  No
        factorisation; verified as the direct path is (residuals, orthonormality; the
        Sturm count where its factor fits).
        """
        is_i = owned_is(k, partition.interior)
        is_b = owned_is(k, partition.boundary, columns=True)
        k_r, m_r = Restricted(k, is_i), Restricted(m, is_i)
        near = None
        if rigid is not None and rigid.shape[1]:
            near = np.ascontiguousarray(np.asarray(rigid)[k_r.local])
            self._rigid = (k, np.asarray(rigid))
        k_ii = k.createSubMatrix(is_i, is_i)
        with timing.stage("preconditioner"):
            # an averaging coupling's dense surface blocks: GAMG on the sparse K_P
            p_ii = self.preconditioning_submatrix(k, is_i)
            ksp = iterative_solver(k_ii, "fxcb_kii_", near_null=near, pmat=p_ii)
        with timing.stage("static modes"):
            static = self._iterative_static(k, ksp, is_i, is_b, partition.n_boundary)
        m_ii = m.createSubMatrix(is_i, is_i)
        with timing.stage("fixed-interface eigen"):
            if self.settings.iterative_eigen == "sinvert":
                pairs = self._eps(k_ii, m_ii, n_fixed, 0.0, ksp)
            else:
                pairs = self._lobpcg(k_ii, m, is_i, n_fixed, ksp)
        # serial: the checks read K's rows in blocks (no copy); distributed they need
        # K_ii and M_ii formed, which are at hand here (no second copy)
        ck, cm = (k_r, m_r) if self.comm.size == 1 else (k_ii, m_ii)
        keep = kept_count(pairs.omega2, accurate)
        check = self.check(ck, cm, pairs.vectors[:, :keep], pairs.omega2[:keep],
                           "fixed-interface")
        m_ii.destroy()
        if self.on_static is not None:
            # the static completeness loads condense on these CG solves, as on the
            # direct path's factor: a CG + GAMG of its own on K_ff would build a second
            # hierarchy, on rows (the interface nodes') coupled to whole bore surfaces,
            # and on 2 ranks at 1M DOFs its set-up failed in PETSc's MIS-k coarsening
            self._respond(k, partition, ksp, static)
        ksp.destroy()
        k_ii.destroy()
        if p_ii is not None:
            p_ii.destroy()
        return StaticAndFixed(static, pairs, check, k.getOwnershipRange(), k_r, m_r)

    def _iterative_static(self, k: Any, ksp: Any, is_i: Any, is_b: Any, nb: int) -> FloatArray:
        """Φ_c = −K_ii⁻¹ K_ib by the iterative ``ksp``, one CG solve per boundary DOF."""
        n_i_local = is_i.getLocalSize()
        if not nb:
            return np.zeros((n_i_local, 0))
        import scipy.sparse as sp

        k_ib = k.createSubMatrix(is_i, is_b)
        ai, aj, av = k_ib.getValuesCSR()
        rhs = -sp.csr_matrix((av, aj, ai), shape=(n_i_local, nb)).toarray()
        k_ib.destroy()
        return krylov_solve(ksp, rhs)

    def _lobpcg(self, k_ii: Any, m: Any, is_i: Any, count: int, ksp: Any) -> EigenPairs:
        """The ``count`` lowest pairs of (K_ii, M_ii) by SLEPc LOBPCG (ST ``precond``),
        whose preconditioner is the GAMG of ``ksp`` (shared, not set up again).
        """
        n_local = k_ii.getLocalSize()[0]
        if count == 0:
            return EigenPairs(np.zeros(0), np.zeros((n_local, 0)))
        m_ii = m.createSubMatrix(is_i, is_i)
        eps = SLEPc.EPS().create(comm=k_ii.getComm())
        eps.setOptionsPrefix("fxcb_lobpcg_")
        eps.setOperators(k_ii, m_ii)
        eps.setProblemType(SLEPc.EPS.ProblemType.GHEP)
        eps.setType(SLEPc.EPS.Type.LOBPCG)
        eps.setWhichEigenpairs(SLEPc.EPS.Which.SMALLEST_REAL)
        eps.setDimensions(count, PETSc.DECIDE)
        eps.setTolerances(self.settings.lobpcg_tol, self.settings.lobpcg_max_it)
        eps.setConvergenceTest(SLEPc.EPS.Conv.REL)
        st = eps.getST()
        st.setType(SLEPc.ST.Type.PRECOND)
        inner = st.getKSP()
        inner.setType(PETSc.KSP.Type.PREONLY)
        inner.setPC(ksp.getPC())
        eps.setFromOptions()
        eps.solve()
        KRYLOV["lobpcg_iterations"] += eps.getIterationNumber()
        lam, vecs = _converged_pairs(eps, k_ii, count, "SLEPc LOBPCG")
        order = np.argsort(lam)[:count]
        out = EigenPairs(lam[order], self._m_orthonormalize(vecs[:, order], m_ii))
        eps.destroy()
        m_ii.destroy()
        return out
