"""The PETSc backend's shared part: the reuse table, :class:`Restricted` submatrices,
the backend's state and the operations every solver path uses (sizes, projections,
SLEPc Krylov–Schur, M-orthonormalisation, the dense second stage).
"""
from __future__ import annotations

import hashlib
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc
from slepc4py import SLEPc

from fxcb import budget, timing
from fxcb.arrays import FloatArray, IndexArray
from fxcb.la_petsc import (
    FACTORISATIONS,
    allsum,
    comm_of,
    factorize,
    iterative_solver,
    matmul,
    owned_is,
    rigid_nullspace,
)
from fxcb.reduce.backend import (
    DenseModes,
    EigenPairs,
    dense_modes,
)
from fxcb.reduce.petsc.settings import SETTINGS, PetscSettings
from fxcb.reduce.verify import EigenCheckError
from fxcb.vocabulary import EIGENSOLVERS, ITERATIVE, SOLVERS

if TYPE_CHECKING:
    from fxcb.constrain import ConstraintBasis, Partition

#: A CB reduction's K_ii solver as :attr:`PetscBackend.on_static` receives it: (the
#: K it reduced, its partition, the K_ii factor matrix or iterative KSP, the local rows
#: of Φ_c = −K_ii⁻¹ K_ib (n_i_local × n_b)).
StaticSolver = tuple[Any, "Partition", Any, FloatArray]
#: Work of the block eigensolver in this process (right-hand sides, blocked solves, M
#: products, restarts, SLEPc fallbacks, and the entries of the last normal-mode
#: factor); read by benchmarks and tests.
BLOCK_STATS: Counter[str] = Counter()


_reuse: ContextVar[dict[tuple[Any, ...], Any] | None] = ContextVar("fxcb_reuse_factorisations", default=None)


@contextmanager
def reuse_factorisations() -> Iterator[dict[tuple[Any, ...], Any]]:
    """Inside this block, reductions of the *same* K and M objects (e.g. the cached
    coupled operators of a sweep over the mode count) reuse the constrained
    submatrices, the K_ii factorisation and the static constraint modes of the first
    one; each point still runs and verifies its own fixed-interface eigen solve.  The
    factorisations are released when the block ends.
    """
    table: dict[tuple[Any, ...], Any] = {}
    token = _reuse.set(table)
    try:
        yield table
    finally:
        _reuse.reset(token)
        table.clear()


class Restricted:
    """A_ii of a parent matrix A, for the owned indices ``iset`` (never formed as a
    matrix, except by :meth:`form`): products embed the local rows into A's layout,
    multiply by A and keep the rows of ``iset``.
    """

    def __init__(self, parent: Any, iset: Any) -> None:
        self.parent = parent
        self.iset = iset
        lo, _ = parent.getOwnershipRange()
        self.local = np.asarray(iset.getIndices(), dtype=np.int64) - lo

    def getSize(self) -> tuple[int, int]:  # noqa: N802 (the PETSc name)
        """Global size (n_i, n_i)."""
        n = self.iset.getSize()
        return n, n

    def getLocalSize(self) -> tuple[int, int]:  # noqa: N802
        """Local size (n_i_local, n_i_local)."""
        n = self.iset.getLocalSize()
        return n, n

    def getComm(self) -> Any:  # noqa: N802
        """The PETSc communicator."""
        return self.parent.getComm()

    def global_rows(self) -> IndexArray:
        """The global indices (in the parent) of the local rows."""
        return cast(IndexArray, self.local + self.parent.getOwnershipRange()[0])

    def embed(self, x: FloatArray) -> FloatArray:
        """Local rows of x placed at their rows of the parent's layout (zeros elsewhere)."""
        rows = self.parent.getLocalSize()[0]
        out = np.zeros((rows, x.shape[1]))
        out[self.local] = x
        return out

    def mult(self, x: FloatArray) -> FloatArray:
        """A_ii X for local rows X (n_i_local × m): rows of A (embedded X)."""
        return cast(FloatArray, matmul(self.parent, self.embed(x))[self.local])

    def form(self) -> Any:
        """A_ii as a PETSc matrix (a copy)."""
        return self.parent.createSubMatrix(self.iset, self.iset)


def _index_key(*arrays: IndexArray) -> str:
    h = hashlib.sha1()
    for a in arrays:
        h.update(np.ascontiguousarray(a, dtype=np.int64).tobytes())
        h.update(b"|")
    return h.hexdigest()


class PetscCore:
    """The backend's state and the operations shared by its solver paths."""

    name = "petsc"

    def __init__(self, solver: str = "mumps-cholesky", comm: MPI.Comm = MPI.COMM_WORLD,
                 eigensolver: str = "block",
                 on_static: Callable[[StaticSolver], FloatArray | None] | None = None,
                 on_factor: Callable[[tuple[Any, Any]], FloatArray | None] | None = None,
                 settings: PetscSettings = SETTINGS) -> None:
        if solver not in SOLVERS:
            raise ValueError(f"reduction.solver: {solver!r} is not one of {', '.join(SOLVERS)}")
        if eigensolver not in EIGENSOLVERS:
            raise ValueError(f"reduction.eigensolver: {eigensolver!r} is not one of "
                             f"{', '.join(EIGENSOLVERS)}")
        self.solver = solver
        #: The tuning constants (:class:`fxcb.reduce.petsc.settings.PetscSettings`).
        self.settings = settings
        self.eigensolver = eigensolver
        self.comm = comm
        #: Called by a CB reduction while its K_ii solver lives, after the
        #: fixed-interface eigen solve and before the Sturm count factorises again:
        #: ``on_static((K, partition, the K_ii factor matrix — on the iterative path its
        #: CG + GAMG KSP —, Φ_c))`` → static responses, kept in
        #: :attr:`static_responses` (:func:`fxcb.pipeline.completeness.condensed_responses`: the
        #: completeness stage's loads, by static condensation, one blocked solve).  So the
        #: K_ii factor never coexists with the Sturm count's, nor the GAMG hierarchy
        #: with a second one.
        self.on_static = on_static
        #: Called by a normal-mode solve on the block path while the factor of K (σ = 0,
        #: a positive definite K) lives, after the eigen solve and before the Sturm
        #: count: ``on_factor((K, the KSP holding its factor))`` → static responses,
        #: kept in :attr:`static_responses` (:func:`fxcb.pipeline.completeness.direct_responses`).
        self.on_factor = on_factor
        # (K, M, A = K − σM, its factor's KSP, σ) of the last block normal-mode solve,
        # kept for on_factor and the Sturm count
        self._held: tuple[Any, Any, Any, Any, float] | None = None
        #: What the last :attr:`on_static` call returned (None: not called, or no answer).
        self.static_responses: FloatArray | None = None
        #: The K_ii solver the last CB reduction used: the spec's, or "iterative" when
        #: the estimated factor did not fit (:meth:`static_and_fixed_modes`).
        self.used_solver = solver
        #: Why the last Sturm count was skipped (None: it ran).
        self.sturm_skipped: str | None = None
        # (K, its rigid motions' local rows) of the last iterative reduction
        self._rigid: tuple[Any, FloatArray] | None = None
        # (K, K_P): the sparse operator GAMG is built on for CG solves with K's
        # submatrices (:meth:`precondition_with`)
        self._pmat: tuple[Any, Any] | None = None
        # (K_ff, K_P,ff) of the last :meth:`project` of that K on the iterative path
        self._psub: tuple[Any, Any] | None = None

    def precondition_with(self, k: Any, k_p: Any) -> None:
        """Build the iterative solver's GAMG for K's submatrices on the same
        submatrices of ``k_p`` (same size and layout as K) instead of K's own: CG
        still solves with K.  For the coupled stiffness of an averaging coupling,
        whose dense surface blocks GAMG coarsens badly
        (:func:`fxcb.constrain.petsc.preconditioning_stiffness`).
        """
        if k_p.getSize() != k.getSize() or \
                k_p.getOwnershipRange() != k.getOwnershipRange():
            raise ValueError("internal: the preconditioning operator's layout differs from K's")
        self._pmat = (k, k_p)

    def preconditioning_submatrix(self, k: Any, rows: Any) -> Any | None:
        """K_P[rows, rows] when :meth:`precondition_with` gave a K_P for this K, else None."""
        held = self._pmat
        if held is None or held[0] is not k:
            return None
        return held[1].createSubMatrix(rows, rows)

    def size(self, a: Any) -> int:
        """Global number of rows of a square matrix."""
        rows, cols = a.getSize()
        if rows != cols:
            raise ValueError(f"matrix of size {rows} × {cols} is not square")
        return int(rows)

    def project(self, a: Any, basis: ConstraintBasis) -> Any:
        """B_rᵀ A B_r for a selection B_r (a submatrix of the owned kept indices; A
        itself when every row is kept, so the caller must not destroy the result).
        """
        if not basis.is_selection:
            raise ValueError("reference: general linear conditions are not supported by the "
                             "PETSc backend; use named interface DOFs or mean-axis")
        if basis.kept.size == self.size(a) and self.used_solver != ITERATIVE:
            return a        # every row kept (free-free): B_r = I, no copy
        table = _reuse.get()
        key = ("project", id(a), _index_key(basis.kept))
        if table is not None and key in table:
            return table[key][1]
        iset = owned_is(a, basis.kept)
        sub = a.createSubMatrix(iset, iset)
        held = self._rigid
        if self.used_solver == ITERATIVE and held is not None and held[0] is a:
            # the body's rigid motions on the kept rows: GAMG's near-nullspace for
            # solves with this submatrix (static completeness)
            lo, _ = a.getOwnershipRange()
            near = held[1][np.asarray(iset.getIndices(), dtype=np.int64) - lo]
            rigid_nullspace(sub, near)
            p_sub = self.preconditioning_submatrix(a, iset)
            if p_sub is not None:
                # an averaging coupling's dense surface blocks: GAMG on K_P's rows
                rigid_nullspace(p_sub, near)
                self._psub = (sub, p_sub)
        if table is not None:
            table[key] = (a, sub)       # holding ``a`` keeps its id unique
        return sub

    def expand(self, basis: ConstraintBasis, x: FloatArray, full: Any) -> FloatArray:
        """B_r x: local rows of x placed at the kept rows of ``full``'s layout."""
        lo, hi = full.getOwnershipRange()
        kept = basis.kept
        local = kept[(kept >= lo) & (kept < hi)] - lo
        out = np.zeros((hi - lo, x.shape[1]))
        out[local] = x
        return out

    def factorize(self, a: Any, prefix: str = "fxcb_") -> Any:
        """A KSP (preonly + MUMPS) holding the factorisation of ``a``
        (:func:`fxcb.la_petsc.factorize`); on the iterative path (chosen or taken) a
        CG + GAMG solver instead, with the near-nullspace :meth:`project` attached
        (and, for a projection of a K given a K_P by :meth:`precondition_with`, GAMG
        built on K_P's rows, :func:`fxcb.la_petsc.iterative_solver`).
        """
        held = self._psub
        if self.used_solver == ITERATIVE and held is not None and held[0] is a:
            return iterative_solver(a, prefix, pmat=held[1])
        return factorize(a, self.used_solver, prefix)

    def _eps(self, k: Any, m: Any, count: int, shift: float, ksp: Any | None,
             tol: float | None = None, deflate: FloatArray | None = None) -> EigenPairs:
        n_local = k.getLocalSize()[0]
        if count == 0:
            return EigenPairs(np.zeros(0), np.zeros((n_local, 0)))
        eps = SLEPc.EPS().create(comm=k.getComm())
        eps.setOperators(k, m)
        eps.setProblemType(SLEPc.EPS.ProblemType.GHEP)
        eps.setType(SLEPc.EPS.Type.KRYLOVSCHUR)
        eps.setDimensions(count, PETSc.DECIDE)
        eps.setTarget(shift)
        eps.setWhichEigenpairs(SLEPc.EPS.Which.TARGET_REAL)
        eps.setTolerances(self.settings.eps_tol if tol is None else tol, 2000)
        # M is SPD: purification (one more operator application per converged vector,
        # meant for singular M) is not needed; the checks judge the vectors.
        eps.setPurify(False)
        st = eps.getST()
        st.setType(SLEPc.ST.Type.SINVERT)
        st.setShift(shift)
        st.setKSP(ksp if ksp is not None else self.factorize(
            _shifted(k, m, shift), prefix="fxcb_shift_"))
        if deflate is not None:
            # SLEPc keeps the Krylov basis B-orthogonal (B = M) to these vectors
            space = []
            for j in range(deflate.shape[1]):
                v = k.createVecRight()
                v.setArray(np.ascontiguousarray(deflate[:, j]))
                space.append(v)
            eps.setDeflationSpace(space)
        eps.solve()
        lam, vecs = _converged_pairs(eps, k, count, "SLEPc Krylov–Schur")
        # destroyed here, not queued (release_garbage): it holds its Krylov basis and
        # references to K, M and the solver, which the callers release after this.  A
        # caller's solver is detached first (destroying an ST resets its KSP, which
        # would free a factorisation kept for reuse)
        if ksp is not None:
            st.setKSP(PETSc.KSP().create(comm=k.getComm()))
        eps.destroy()
        order = np.argsort(lam)[:count]
        return EigenPairs(lam[order], self._m_orthonormalize(vecs[:, order], m))

    def _m_orthonormalize(self, v: FloatArray, m: Any) -> FloatArray:
        import scipy.linalg as sla

        gram = allsum(comm_of(m), v.T @ matmul(m, v))
        chol = np.linalg.cholesky(0.5 * (gram + gram.T))
        return cast(FloatArray, sla.solve_triangular(chol, v.T, lower=True).T)

    def galerkin(self, a: Any, phi: FloatArray) -> FloatArray:
        """Φᵀ A Φ summed over the processes (replicated, symmetrised)."""
        r = allsum(comm_of(a), phi.T @ matmul(a, phi))
        return 0.5 * (r + r.T)

    def dense_modes(self, k: FloatArray, m: FloatArray, count: int,
                    rigid: FloatArray | None = None) -> DenseModes:
        """SLEPc's LAPACK solver on the replicated pencil
        (:func:`fxcb.reduce.backend.dense_modes`), solved on rank 0 and broadcast so
        that every process holds the same N; an error there is raised on every rank.
        """
        out: DenseModes | Exception | None = None
        if self.comm.rank == 0:
            try:
                out = dense_modes(np.asarray(k), np.asarray(m), count, _slepc_gep, rigid)
            except Exception as exc:  # re-raised on every rank below
                out = exc
        out = self.comm.bcast(out, root=0)
        if isinstance(out, Exception):
            raise out
        assert out is not None
        return out

    def allsum(self, x: FloatArray) -> FloatArray:
        """The sum of ``x`` over the processes of this backend's communicator."""
        return allsum(self.comm, np.asarray(x, dtype=float))

    def _factor_too_large(self, k: Any, n_rows: int) -> str | None:
        """Why a MUMPS factor of K restricted to ``n_rows`` of its rows would not fit
        in memory (:func:`fxcb.budget.factor_overflow`: the estimated factor and its
        workspace against the memory left beside what the processes hold now), or
        None when it fits.  Collective; the same answer on every process.
        """
        nnz = self.comm.allreduce(float(k.getInfo()["nz_used"]), op=MPI.SUM)
        nnz_rows = nnz * n_rows / max(float(k.getSize()[0]), 1.0)   # K_ii's share
        held = self.comm.allreduce(budget.resident_bytes(), op=MPI.SUM)
        return budget.factor_overflow(n_rows, nnz_rows, held)

    def sturm_skip_reason(self, k: Any) -> str | None:
        """Why the Sturm count of ``k`` (a :class:`Restricted` K_ii or a matrix) is not
        run on the iterative path: its LDLᵀ factor would not fit; None when it fits
        (and always on the direct path, whose factor was made anyway).
        """
        if self.used_solver != ITERATIVE:
            return None
        parent = k.parent if isinstance(k, Restricted) else k
        return self._factor_too_large(parent, int(k.getSize()[0]))

    def _respond(self, k: Any, partition: Partition, solver: Any, static: FloatArray) -> None:
        """:attr:`static_responses` = :attr:`on_static` of this reduction's K_ii solver."""
        assert self.on_static is not None
        with timing.stage("static responses"):
            self.static_responses = self.on_static((k, partition, solver, static))


def _ldlt(a: Any, detect_null: bool, prefix: str = "fxcb_shift_", count: str = "shift") -> Any:
    """A KSP (preonly) holding a MUMPS LDLᵀ factor of the symmetric ``a`` that can
    also report its inertia: ICNTL(13) = 1 (the root node off ScaLAPACK, so that MUMPS
    can count; a no-op on one process); ``detect_null`` switches on the null-pivot
    detection (ICNTL(24) = 1) that PETSc needs before it reports the inertia — only
    where the inertia is read from this very factor (its null pivots would otherwise
    perturb the solves).
    """
    a.setOption(PETSc.Mat.Option.SYMMETRIC, True)
    ksp = PETSc.KSP().create(comm=a.getComm())
    ksp.setOptionsPrefix(prefix)
    ksp.setOperators(a)
    ksp.setType(PETSc.KSP.Type.PREONLY)
    pc = ksp.getPC()
    pc.setType("cholesky")
    pc.setFactorSolverType("mumps")
    pc.setFactorSetUpSolverType()
    f = pc.getFactorMatrix()
    f.setMumpsIcntl(13, 1)
    if detect_null:
        f.setMumpsIcntl(24, 1)
    ksp.setFromOptions()
    ksp.setUp()
    FACTORISATIONS[count] += 1
    return ksp


def _shifted(k: Any, m: Any, shift: float) -> Any:
    a = k.duplicate(copy=True)
    if shift != 0.0:
        # UNKNOWN: PETSc compares the patterns and takes the fast path when they are
        # the same (K and M of one FE space); otherwise it merges them as DIFFERENT.
        a.axpy(-shift, m, structure=PETSc.Mat.Structure.UNKNOWN_NONZERO_PATTERN)
    return a


def _slepc_gep(a: FloatArray, b: FloatArray, lo: int, hi: int) -> tuple[FloatArray, FloatArray]:
    """Eigenpairs lo..hi of the dense pencil A x = λ B x (B SPD) with SLEPc's LAPACK
    solver on one process.
    """
    n = a.shape[0]
    am = PETSc.Mat().createDense((n, n), array=np.array(a, dtype=float, order="F"), comm=PETSc.COMM_SELF)
    bm = PETSc.Mat().createDense((n, n), array=np.array(b, dtype=float, order="F"), comm=PETSc.COMM_SELF)
    am.assemble()
    bm.assemble()
    eps = SLEPc.EPS().create(comm=PETSc.COMM_SELF)
    eps.setOperators(am, bm)
    eps.setProblemType(SLEPc.EPS.ProblemType.GHEP)
    eps.setType(SLEPc.EPS.Type.LAPACK)
    eps.setDimensions(n, PETSc.DECIDE)
    eps.solve()
    lam, vec = _converged_pairs(eps, am, n, "second stage: SLEPc LAPACK")
    order = np.argsort(lam)[lo:hi + 1]
    return lam[order], vec[:, order]


def _converged_pairs(eps: Any, like: Any, count: int, what: str) -> tuple[FloatArray, FloatArray]:
    """All converged (λ, local rows of x) of a solved EPS; an error if fewer than
    ``count`` converged.
    """
    nconv = eps.getConverged()
    if nconv < count:
        raise EigenCheckError(f"{what} converged {nconv} of {count} requested eigenpairs")
    vr = like.createVecRight()
    lam = np.empty(nconv)
    vecs = np.empty((vr.getLocalSize(), nconv))
    for j in range(nconv):
        lam[j] = eps.getEigenpair(j, vr).real
        vecs[:, j] = vr.getArray()
    return lam, vecs
