"""The PETSc backend's checks: residuals and M-orthonormality of eigenpairs
(:mod:`fxcb.reduce.verify` judges them), the Sturm count (inertia of a MUMPS LDLᵀ
factorisation; on a held normal-mode factor, a numeric refactorisation) and the
positive-definiteness test.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc

from fxcb import timing
from fxcb.arrays import FloatArray, IndexArray
from fxcb.la_petsc import (
    FACTORISATIONS,
    abs_product,
    allsum,
    comm_of,
    matmul,
    release_garbage,
)
from fxcb.reduce.petsc.common import PetscCore, Restricted, _ldlt, _shifted
from fxcb.reduce.verify import ModeCheck, PairMeasures, judge

if TYPE_CHECKING:
    pass


class Checks(PetscCore):
    """Verification of eigenpairs and Sturm counts."""

    def check(self, k: Any, m: Any, vectors: FloatArray, omega2: FloatArray,
              stage: str) -> ModeCheck:
        """Verify eigenpairs with distributed residuals and Gram matrix."""
        with timing.stage("verification"):
            return self._check(k, m, vectors, omega2, stage)

    def _check(self, k: Any, m: Any, vectors: FloatArray, omega2: FloatArray,
               stage: str) -> ModeCheck:
        comm = comm_of(k)
        lam = np.asarray(omega2)
        aphi = np.abs(vectors)
        if isinstance(k, Restricted):
            kphi, mphi = k.mult(vectors), m.mult(vectors)
            if comm.size == 1:
                akphi, k_row_nnz, k_norm = _abs_rows(k.parent, k.local, aphi, self.settings.abs_rows)
                amphi, _, m_norm = _abs_rows(m.parent, m.local, aphi, self.settings.abs_rows)
            else:       # |A| products need the ghost columns: a formed |A_ii| (below)
                kk, mm = k.form(), m.form()
                akphi, k_row_nnz = abs_product(kk, aphi)
                amphi, _ = abs_product(mm, aphi)
                k_norm, m_norm = kk.norm(PETSc.NormType.NORM_1), mm.norm(PETSc.NormType.NORM_1)
                kk.destroy()
                mm.destroy()
        elif comm.size == 1:
            # rows of K's CSR arrays in blocks (no |K| copy beside a held factor)
            kphi, mphi = matmul(k, vectors), matmul(m, vectors)
            every = np.arange(k.getSize()[0], dtype=np.int64)
            akphi, k_row_nnz, k_norm = _abs_rows(k, every, aphi, self.settings.abs_rows)
            amphi, _, m_norm = _abs_rows(m, every, aphi, self.settings.abs_rows)
        else:
            kphi, mphi = matmul(k, vectors), matmul(m, vectors)
            # |K||φ| and |M||φ| one at a time, each |A| copy released at once (memory)
            akphi, k_row_nnz = abs_product(k, aphi)
            amphi, _ = abs_product(m, aphi)
            k_norm, m_norm = k.norm(PETSc.NormType.NORM_1), m.norm(PETSc.NormType.NORM_1)
        row_nnz = comm.allreduce(k_row_nnz, op=MPI.MAX)
        gamma = row_nnz * np.finfo(float).eps
        sq = np.vstack([
            ((kphi - mphi * lam) ** 2).sum(axis=0),
            (vectors**2).sum(axis=0),
            (mphi**2).sum(axis=0),
            ((akphi + amphi * lam) ** 2).sum(axis=0),
        ])
        sq = np.sqrt(allsum(comm, sq))
        gram = allsum(comm, vectors.T @ mphi)
        return judge(stage, PairMeasures(
            omega2=lam, residual=sq[0], phi_norm=sq[1], m_phi_norm=sq[2],
            rounding=gamma * sq[3], gram=gram, k_norm=float(k_norm), m_norm=float(m_norm)))

    def count_below(self, k: Any, m: Any, shift: float) -> int | None:
        """Sturm count: negative inertia of K − σM from a MUMPS LDLᵀ factorisation
        of its own (ICNTL(13) = 1 keeps the root node out of ScaLAPACK so that MUMPS
        can count).
        """
        self.sturm_skipped = self.sturm_skip_reason(k)
        if self.sturm_skipped:
            return None
        with timing.stage("verification"):
            held = self._held_sturm(k, m, shift)
        self._drop_held()
        if held is not None:
            return held
        # what the eigen solve left (its EPS, Krylov basis), before a new factor
        release_garbage(self.comm, k.getComm())
        with timing.stage("verification"):
            if isinstance(k, Restricted):
                a = k.form()
                if shift != 0.0:
                    mm = m.form()
                    a.axpy(-shift, mm, structure=PETSc.Mat.Structure.UNKNOWN_NONZERO_PATTERN)
                    mm.destroy()
            else:
                a = _shifted(k, m, shift)
            count = self._inertia(a)[0]
            a.destroy()
            return count

    def _inertia(self, a: Any) -> tuple[int, int, int]:
        """(negative, null, positive) pivots of a MUMPS LDLᵀ factorisation of ``a``."""
        # PETSc requires null-pivot detection before it reports MUMPS's inertia.  It
        # is confined to these counts (Sturm: σ lies between eigenvalues, so K − σM is
        # regular; definiteness test): this factor serves no solve.
        ksp = _ldlt(a, detect_null=True, prefix="fxcb_sturm_", count="sturm")
        pc = ksp.getPC()
        f = pc.getFactorMatrix()
        nneg, nzero, npos = f.getInertia()
        # destroyed here: an object whose last reference Python drops is only queued
        # (release_garbage), and this factor is as large as K_ii's
        f.destroy()
        pc.destroy()
        ksp.destroy()
        return int(nneg), int(nzero), int(npos)

    def _held_sturm(self, k: Any, m: Any, shift: float) -> int | None:
        """The Sturm count of K − shift·M on the factor :meth:`_block_lowest` kept for
        this K and M: A = K − σM becomes K − shift·M in place (A −= (shift − σ) M) and
        MUMPS refactorises it numerically on its symbolic analysis (same pattern; a
        different one is analysed again), with null-pivot detection on for the
        inertia.  None when no such factor is held (LU, or another K).
        """
        held = self._held
        if held is None or held[0] is not k or held[1] is not m or \
                self.solver != "mumps-cholesky":
            return None
        _k, _m, a, ksp, sigma = held
        self._held = None
        # SUBSET: A's pattern holds M's by construction, and stays A's
        a.axpy(sigma - shift, m, structure=PETSc.Mat.Structure.SUBSET_NONZERO_PATTERN)
        before = ksp.getPC().getFactorMatrix()
        before.setMumpsIcntl(24, 1)
        # should PETSc see a new pattern (M reaching outside A's, or the off-process
        # columns of a distributed A merged anew), it makes a new factor from the
        # options database: the same settings there
        opts = PETSc.Options()
        names = [f"{ksp.getOptionsPrefix()}mat_mumps_icntl_{i}" for i in (13, 24)]
        for name in names:
            opts.setValue(name, 1)
        try:
            ksp.setOperators(a)
            ksp.setUp()
        finally:
            for name in names:
                opts.delValue(name)
        after = ksp.getPC().getFactorMatrix()
        # a numeric refactorisation on the held symbolic analysis, or a new one
        FACTORISATIONS["sturm_numeric" if after.handle == before.handle else "sturm"] += 1
        nneg = int(after.getInertia()[0])
        ksp.destroy()
        a.destroy()
        return nneg

    def _drop_held(self) -> None:
        """Destroy the factor :meth:`_block_lowest` kept (if any)."""
        if self._held is not None:
            _k, _m, a, ksp, _s = self._held
            self._held = None
            ksp.destroy()
            a.destroy()

    def _positive_definite(self, k: Any) -> bool:
        """Inertia of K (MUMPS LDLᵀ with null-pivot detection, used only to decide):
        no negative and no null pivot means K is SPD and σ = 0 is safe.  A shift
        relative to ‖K‖ would sit far below the wanted eigenvalues of a body with a
        large stiffness contrast, and Krylov–Schur would stall there.
        """
        with timing.stage("verification"):
            nneg, nzero, _ = self._inertia(k)
        return nneg == 0 and nzero == 0


def _abs_rows(a: Any, rows: IndexArray, x: FloatArray,
              abs_rows: int) -> tuple[FloatArray, int, float]:
    """For the serial matrix A and the index set ``rows`` (sorted), with A_rr its
    restriction: (|A_rr| X, the largest number of nonzeros in a row of A_rr, ‖A_rr‖₁).

    Formed from the CSR arrays of blocks of ``abs_rows`` rows of A (each block a copy of
    those rows only), so neither |A| nor A_rr is ever formed.  A_rr is symmetric, so
    its largest absolute column sum is its largest absolute row sum.
    """
    import scipy.sparse as sp

    n = a.getSize()[0]
    where = np.full(n, -1, dtype=np.int64)        # parent index → restricted index
    where[rows] = np.arange(rows.size)
    out = np.zeros((rows.size, x.shape[1]))
    row_nnz, norm = 0, 0.0
    cols = PETSc.IS().createStride(n, 0, 1, comm=PETSc.COMM_SELF)
    for lo in range(0, rows.size, abs_rows):
        chunk = rows[lo:lo + abs_rows]
        ris = PETSc.IS().createGeneral(chunk.astype(PETSc.IntType), comm=PETSc.COMM_SELF)
        sub = a.createSubMatrix(ris, cols)
        ai, aj, av = sub.getValuesCSR()
        sub.destroy()
        ris.destroy()
        keep = where[aj] >= 0
        block = sp.csr_matrix((np.abs(av) * keep, np.where(keep, where[aj], 0), ai),
                              shape=(chunk.size, rows.size))
        block.eliminate_zeros()
        out[lo:lo + chunk.size] = block @ x
        if block.nnz:
            row_nnz = max(row_nnz, int(np.diff(block.indptr).max()))
            norm = max(norm, float(np.asarray(block.sum(axis=1)).max()))
    cols.destroy()
    return out, max(row_nnz, 1), norm
