"""The PETSc/SLEPc backend of :class:`fxcb.reduce.backend.Backend` (the reduce layer's
only PETSc module; general helpers are in :mod:`fxcb.la_petsc`).

* factorisations: MUMPS Cholesky (default) or LU through a KSP of type ``preonly``;
  the K_ii factorisation serves the static constraint modes and, through
  ``ST.setKSP``, the shift-invert fixed-interface eigen solve (factorise once);
* eigen solves: the fixed-interface modes by block shift-invert Krylov–Schur
  (:mod:`fxcb.reduce.blockeig`) on blocked MUMPS solves (MatMatSolve), or SLEPc
  Krylov–Schur (``eigensolver="krylov-schur"``); other eigen solves SLEPc
  Krylov–Schur, shift-and-invert; free-free problems about a small negative shift
  (never MUMPS null-pivot detection);
* memory (fixed-interface path): K_ii is formed only for its factorisation and
  released after it (the MUMPS factor is kept); M_ii and K_ii products go through
  the parent K̂, M̂ (:class:`Restricted`); the checks form |K||φ| from row blocks of
  K's CSR arrays (serial) instead of an |K| copy; the Sturm count factorises after
  the first factor is released (inside :func:`reuse_factorisations` the first factor
  is kept for the next point);
* second stage: SLEPc's LAPACK solver on the replicated reduced pencil;
* index sets hold owned indices only (ghost indices would enlarge submatrices);
* dense blocks are numpy arrays of the locally owned rows;
* products with several columns are one MatMatMult (the sparse matrix is streamed once,
  not once per column), static modes one blocked MatMatSolve;
* :func:`reuse_factorisations` lets a sweep over the mode count alone factorise K_ii
  (and solve the static modes) once; :data:`FACTORISATIONS` counts factorisations.
"""
from __future__ import annotations

import hashlib
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from typing import TYPE_CHECKING, Any

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc
from slepc4py import SLEPc

from fxcb import budget, timing
from fxcb.la_petsc import (
    FACTORISATIONS,
    KRYLOV,
    abs_product,
    allsum,
    comm_of,
    dense,
    factorize,
    from_scipy,
    iterative_solver,
    krylov_solve,
    matmul,
    owned_is,
    release_garbage,
    rigid_nullspace,
)
from fxcb.reduce.backend import (
    COARSE_SHIFT_RTOL,
    DEFLATED_SHIFT_RTOL,
    DenseModes,
    EigenPairs,
    StaticAndFixed,
    check_count,
    dense_modes,
    free_free_shift,
    kept_count,
)
from fxcb.reduce.blockeig import BlockEigenError, lowest_pairs, start_block
from fxcb.reduce.verify import EigenCheckError, ModeCheck, PairMeasures, judge
from fxcb.vocabulary import EIGENSOLVERS, ITERATIVE, SOLVERS

if TYPE_CHECKING:
    from fxcb.constrain import ConstraintBasis, Partition

__all__ = ["BLOCK_STATS", "FACTORISATIONS", "KRYLOV", "PetscBackend", "StaticSolver",
           "from_scipy", "reuse_factorisations"]
#: A CB reduction's K_ii solver as :attr:`PetscBackend.on_static` receives it: (the
#: K it reduced, its partition, the K_ii factor matrix or iterative KSP, the local rows
#: of Φ_c = −K_ii⁻¹ K_ib (n_i_local × n_b)).
StaticSolver = tuple[Any, "Partition", Any, np.ndarray]
#: Work of the block eigensolver in this process (right-hand sides, blocked solves, M
#: products, restarts, and SLEPc fallbacks); read by benchmarks and tests.
BLOCK_STATS: Counter[str] = Counter()
# Krylov–Schur convergence tolerance (relative to |θ|, SLEPc's default measure); the
# residual checks of verify.py judge the result independently.
EPS_TOL = 1e-12
# Block eigensolver: right-hand sides per blocked solve and basis size before a thick
# restart, in blocks beyond the wanted count.  MUMPS MatMatSolve costs 165 ms single,
# 45.7 ms/RHS at 6 RHS, 36.8 at 8, 32.4 at 12, 24.0 at 24, 21.3 at 48 at 204k DOFs
# (benchmarks/levers.py --only blocked); wider blocks need more RHS in all (conrod,
# 24 pairs of which 20 kept: 116 RHS at width 6, 140 at 8, 176 at 12, 260 at 24;
# --only widths): 1.32, 1.39, 1.66, 2.19 factorisations, so 6 and 8 are within the
# run-to-run spread of each other and 8 keeps the fewer blocks
# (results/benchmarks/levers_lookahead).
BLOCK_SIZE = 8
BASIS_BLOCKS = 16
# Convergence ‖T x − θ x‖_M ≤ BLOCK_TOL θ (T = K_ii⁻¹ M_ii): the eigenvalue error is
# quadratic in it (~1e-16 relative), and a final subspace-iteration step smooths the
# vectors; the checks (residuals, orthonormality, Sturm) then judge the pairs.
# Measured against SLEPc at 1e-12: frequencies equal to 6e-15 (conrod, 194k DOFs).
BLOCK_TOL = 1e-8
# Keep M V beside V: one M product per block instead of two or three (194k DOFs: 17
# instead of 44 blocked M products, each costing about a third of a blocked solve),
# for a second basis-sized array (+0.3 GB there).
BLOCK_KEEP_M = True
# Below this many interior DOFs the fixed-interface solve is SLEPc's (a block Krylov
# space of several blocks would span too much of a small problem; memory and blocked
# solves do not matter there).
BLOCK_MIN_DOFS = 2000
# Rows per block of the CSR pass that forms |A||x| for the checks (bounds its copy).
ABS_ROWS = 16384
# Iterative path (reduction.solver = "iterative", or chosen when the factor would not
# fit): the fixed-interface pairs by Krylov–Schur shift-invert about 0 whose inner
# solves are CG + GAMG to ITERATIVE_RTOL ("sinvert", inexact shift-invert), or SLEPc
# LOBPCG preconditioned by the same GAMG ("lobpcg").  Measured on this machine: on
# the conrod (31 713 DOFs, 24 pairs) shift-invert converged all 24 in 23 s (residuals
# 6e-14); LOBPCG reached 12 of 24 in 5000 iterations (673 s) at tolerance 1e-7, and at
# 1e-9 stopped in a LAPACK failure (sygvd) on the 3D rod: "sinvert" it is.
ITERATIVE_EIGEN = "sinvert"
# LOBPCG stops at ‖K x − λ M x‖ ≤ LOBPCG_TOL |λ| (SLEPc's relative test, x of unit
# M-norm); the eigenvalue error is quadratic in it, and the checks of verify.py
# (backward residual < 1e-8, mode-relative residual < 1e-6) judge the pairs after.
LOBPCG_TOL = 1e-9
LOBPCG_MAX_IT = 5000


_reuse: ContextVar[dict | None] = ContextVar("fxcb_reuse_factorisations", default=None)


@contextmanager
def reuse_factorisations() -> Iterator[dict]:
    """Inside this block, reductions of the *same* K and M objects (e.g. the cached
    coupled operators of a sweep over the mode count) reuse the constrained
    submatrices, the K_ii factorisation and the static constraint modes of the first
    one; each point still runs and verifies its own fixed-interface eigen solve.  The
    factorisations are released when the block ends.
    """
    table: dict = {}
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

    def global_rows(self) -> np.ndarray:
        """The global indices (in the parent) of the local rows."""
        return self.local + self.parent.getOwnershipRange()[0]

    def embed(self, x: np.ndarray) -> np.ndarray:
        """Local rows of x placed at their rows of the parent's layout (zeros elsewhere)."""
        rows = self.parent.getLocalSize()[0]
        out = np.zeros((rows, x.shape[1]))
        out[self.local] = x
        return out

    def mult(self, x: np.ndarray) -> np.ndarray:
        """A_ii X for local rows X (n_i_local × m): rows of A (embedded X)."""
        return matmul(self.parent, self.embed(x))[self.local]

    def form(self) -> Any:
        """A_ii as a PETSc matrix (a copy)."""
        return self.parent.createSubMatrix(self.iset, self.iset)


def _index_key(*arrays: np.ndarray) -> str:
    h = hashlib.sha1()
    for a in arrays:
        h.update(np.ascontiguousarray(a, dtype=np.int64).tobytes())
        h.update(b"|")
    return h.hexdigest()


class PetscBackend:
    """Distributed PETSc/SLEPc implementation of :class:`fxcb.reduce.backend.Backend`."""

    name = "petsc"

    def __init__(self, solver: str = "mumps-cholesky", comm: MPI.Comm = MPI.COMM_WORLD,
                 eigensolver: str = "block",
                 on_static: Callable[[StaticSolver], np.ndarray | None] | None = None
                 ) -> None:
        if solver not in SOLVERS:
            raise ValueError(f"reduction.solver: {solver!r} is not one of {', '.join(SOLVERS)}")
        if eigensolver not in EIGENSOLVERS:
            raise ValueError(f"reduction.eigensolver: {eigensolver!r} is not one of "
                             f"{', '.join(EIGENSOLVERS)}")
        self.solver = solver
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
        #: What the last :attr:`on_static` call returned (None: not called, or no answer).
        self.static_responses: np.ndarray | None = None
        #: The K_ii solver the last CB reduction used: the spec's, or "iterative" when
        #: the estimated factor did not fit (:meth:`static_and_fixed_modes`).
        self.used_solver = solver
        #: Why the last Sturm count was skipped (None: it ran).
        self.sturm_skipped: str | None = None
        # (K, its rigid motions' local rows) of the last iterative reduction
        self._rigid: tuple[Any, np.ndarray] | None = None

    # -- sizes and layouts -------------------------------------------------------
    def size(self, a: Any) -> int:
        """Global number of rows of a square matrix."""
        rows, cols = a.getSize()
        if rows != cols:
            raise ValueError(f"matrix of size {rows} × {cols} is not square")
        return int(rows)

    def project(self, a: Any, basis: ConstraintBasis) -> Any:
        """B_rᵀ A B_r for a selection B_r (a submatrix of the owned kept indices)."""
        if not basis.is_selection:
            raise ValueError("reference: general linear conditions are not supported by the "
                             "PETSc backend; use named interface DOFs or mean-axis")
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
            rigid_nullspace(sub, held[1][np.asarray(iset.getIndices(), dtype=np.int64) - lo])
        if table is not None:
            table[key] = (a, sub)       # holding ``a`` keeps its id unique
        return sub

    def expand(self, basis: ConstraintBasis, x: np.ndarray, full: Any) -> np.ndarray:
        """B_r x: local rows of x placed at the kept rows of ``full``'s layout."""
        lo, hi = full.getOwnershipRange()
        kept = basis.kept
        local = kept[(kept >= lo) & (kept < hi)] - lo
        out = np.zeros((hi - lo, x.shape[1]))
        out[local] = x
        return out

    # -- factorisation and eigen solves -------------------------------------------
    def factorize(self, a: Any, prefix: str = "fxcb_") -> Any:
        """A KSP (preonly + MUMPS) holding the factorisation of ``a``
        (:func:`fxcb.la_petsc.factorize`); on the iterative path (chosen or taken) a
        CG + GAMG solver instead, with the near-nullspace :meth:`project` attached.
        """
        return factorize(a, self.used_solver, prefix)

    def _eps(self, k: Any, m: Any, count: int, shift: float, ksp: Any | None,
             tol: float = EPS_TOL, deflate: np.ndarray | None = None) -> EigenPairs:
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
        eps.setTolerances(tol, 2000)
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

    def _m_orthonormalize(self, v: np.ndarray, m: Any) -> np.ndarray:
        import scipy.linalg as sla

        gram = allsum(comm_of(m), v.T @ matmul(m, v))
        chol = np.linalg.cholesky(0.5 * (gram + gram.T))
        return sla.solve_triangular(chol, v.T, lower=True).T

    def lowest_modes(self, k: Any, m: Any, count: int, shift: float | None = 0.0,
                     factor: Any | None = None, *,
                     rigid: np.ndarray | None = None) -> EigenPairs:
        """The ``count`` lowest pairs by SLEPc shift-invert (see the protocol).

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

    def _positive_definite(self, k: Any) -> bool:
        """Inertia of K (MUMPS LDLᵀ with null-pivot detection, used only to decide):
        no negative and no null pivot means K is SPD and σ = 0 is safe.  A shift
        relative to ‖K‖ would sit far below the wanted eigenvalues of a body with a
        large stiffness contrast, and Krylov–Schur would stall there.
        """
        with timing.stage("verification"):
            nneg, nzero, _ = self._inertia(k)
        return nneg == 0 and nzero == 0

    def static_and_fixed_modes(self, k: Any, m: Any, partition: Partition,
                               n_fixed: int, rigid: np.ndarray | None = None,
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
        width = BLOCK_SIZE
        block = self.eigensolver == "block" and \
            partition.n_interior >= max(BLOCK_MIN_DOFS, n_fixed + 8 * width)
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

    def _iterative_static_and_fixed(self, k: Any, m: Any, partition: Partition,
                                    n_fixed: int, rigid: np.ndarray | None,
                                    accurate: int | None = None) -> StaticAndFixed:
        """Φ_c = −K_ii⁻¹ K_ib by conjugate gradients with GAMG, given the rigid-body
        motions of the interior rows as near-nullspace (MatSetNearNullSpace), each
        column to ‖r‖ ≤ ITERATIVE_RTOL ‖b‖; the fixed-interface pairs by Krylov–Schur
        shift-invert about 0 on the same CG solves (ITERATIVE_EIGEN = "sinvert"; or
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
            ksp = iterative_solver(k_ii, "fxcb_kii_", near_null=near)
        with timing.stage("static modes"):
            static = self._iterative_static(k, ksp, is_i, is_b, partition.n_boundary)
        m_ii = m.createSubMatrix(is_i, is_i)
        with timing.stage("fixed-interface eigen"):
            if ITERATIVE_EIGEN == "sinvert":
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
        return StaticAndFixed(static, pairs, check, k.getOwnershipRange(), k_r, m_r)

    def _respond(self, k: Any, partition: Partition, solver: Any, static: np.ndarray) -> None:
        """:attr:`static_responses` = :attr:`on_static` of this reduction's K_ii solver."""
        assert self.on_static is not None
        with timing.stage("static responses"):
            self.static_responses = self.on_static((k, partition, solver, static))

    def _iterative_static(self, k: Any, ksp: Any, is_i: Any, is_b: Any, nb: int) -> np.ndarray:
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
        eps.setTolerances(LOBPCG_TOL, LOBPCG_MAX_IT)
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

    def _block_eigen(self, factor: Any, k_r: Restricted, m_r: Restricted,
                     count: int, accurate: int | None = None) -> EigenPairs:
        """The ``count`` lowest pairs of (K_ii, M_ii) by block shift-invert Krylov–Schur
        (:func:`fxcb.reduce.blockeig.lowest_pairs`): K_ii⁻¹ applied to blocks of
        BLOCK_SIZE right-hand sides by MatMatSolve on the MUMPS factor; beyond the
        :func:`fxcb.reduce.backend.kept_count` (``accurate``) kept pairs, the
        eigenvalues only.
        """
        n_local, n = m_r.getLocalSize()[0], m_r.getSize()[0]
        if count == 0:
            return EigenPairs(np.zeros(0), np.zeros((n_local, 0)))
        comm = m_r.getComm()
        mcomm = comm.tompi4py()
        width = min(BLOCK_SIZE, n)

        def solve(rhs: np.ndarray) -> np.ndarray:
            b = dense(comm, rhs, (n_local, n))
            x = dense(comm, np.zeros_like(rhs), (n_local, n))
            factor.matSolve(b, x)
            out = np.array(x.getDenseArray(), copy=True)
            b.destroy()
            x.destroy()
            return out

        start = start_block(m_r.global_rows(), width)
        try:
            res = lowest_pairs(solve, m_r.mult, lambda a: allsum(mcomm, a), start, count,
                               tol=BLOCK_TOL, max_basis=min(count + BASIS_BLOCKS * width, n),
                               keep_m=BLOCK_KEEP_M,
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

    def _static_modes(self, k: Any, factor: Any, is_i: Any, is_b: Any, nb: int) -> np.ndarray:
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

    def galerkin(self, a: Any, phi: np.ndarray) -> np.ndarray:
        """Φᵀ A Φ summed over the processes (replicated, symmetrised)."""
        r = allsum(comm_of(a), phi.T @ matmul(a, phi))
        return 0.5 * (r + r.T)

    def dense_modes(self, k: np.ndarray, m: np.ndarray, count: int,
                    rigid: np.ndarray | None = None) -> DenseModes:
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

    def allsum(self, x: np.ndarray) -> np.ndarray:
        """The sum of ``x`` over the processes of this backend's communicator."""
        return allsum(self.comm, np.asarray(x, dtype=float))

    def count_below(self, k: Any, m: Any, shift: float) -> int | None:
        """Sturm count: negative inertia of K − σM from a MUMPS LDLᵀ factorisation
        of its own (ICNTL(13) = 1 keeps the root node out of ScaLAPACK so that MUMPS
        can count).
        """
        self.sturm_skipped = self.sturm_skip_reason(k)
        if self.sturm_skipped:
            return None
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
        a.setOption(PETSc.Mat.Option.SYMMETRIC, True)
        ksp = PETSc.KSP().create(comm=a.getComm())
        ksp.setOptionsPrefix("fxcb_sturm_")
        ksp.setOperators(a)
        ksp.setType(PETSc.KSP.Type.PREONLY)
        pc = ksp.getPC()
        pc.setType("cholesky")
        pc.setFactorSolverType("mumps")
        pc.setFactorSetUpSolverType()
        f = pc.getFactorMatrix()
        f.setMumpsIcntl(13, 1)
        # PETSc requires null-pivot detection before it reports MUMPS's inertia.  It
        # is confined to these counts (Sturm: σ lies between eigenvalues, so K − σM is
        # regular; definiteness test): this factor serves no solve.
        f.setMumpsIcntl(24, 1)
        ksp.setFromOptions()
        ksp.setUp()
        FACTORISATIONS["sturm"] += 1
        nneg, nzero, npos = pc.getFactorMatrix().getInertia()
        # destroyed here: an object whose last reference Python drops is only queued
        # (release_garbage), and this factor is as large as K_ii's
        f.destroy()
        pc.destroy()
        ksp.destroy()
        return int(nneg), int(nzero), int(npos)

    def check(self, k: Any, m: Any, vectors: np.ndarray, omega2: np.ndarray,
              stage: str) -> ModeCheck:
        """Verify eigenpairs with distributed residuals and Gram matrix."""
        with timing.stage("verification"):
            return self._check(k, m, vectors, omega2, stage)

    def _check(self, k: Any, m: Any, vectors: np.ndarray, omega2: np.ndarray,
               stage: str) -> ModeCheck:
        comm = comm_of(k)
        lam = np.asarray(omega2)
        aphi = np.abs(vectors)
        if isinstance(k, Restricted):
            kphi, mphi = k.mult(vectors), m.mult(vectors)
            if comm.size == 1:
                akphi, k_row_nnz, k_norm = _abs_rows(k.parent, k.local, aphi)
                amphi, _, m_norm = _abs_rows(m.parent, m.local, aphi)
            else:       # |A| products need the ghost columns: a formed |A_ii| (below)
                kk, mm = k.form(), m.form()
                akphi, k_row_nnz = abs_product(kk, aphi)
                amphi, _ = abs_product(mm, aphi)
                k_norm, m_norm = kk.norm(PETSc.NormType.NORM_1), mm.norm(PETSc.NormType.NORM_1)
                kk.destroy()
                mm.destroy()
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


def _abs_rows(a: Any, rows: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, int, float]:
    """For the serial matrix A and the index set ``rows`` (sorted), with A_rr its
    restriction: (|A_rr| X, the largest number of nonzeros in a row of A_rr, ‖A_rr‖₁).

    Formed from the CSR arrays of blocks of ABS_ROWS rows of A (each block a copy of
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
    for lo in range(0, rows.size, ABS_ROWS):
        chunk = rows[lo:lo + ABS_ROWS]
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


def _shifted(k: Any, m: Any, shift: float) -> Any:
    a = k.duplicate(copy=True)
    if shift != 0.0:
        # UNKNOWN: PETSc compares the patterns and takes the fast path when they are
        # the same (K and M of one FE space); otherwise it merges them as DIFFERENT.
        a.axpy(-shift, m, structure=PETSc.Mat.Structure.UNKNOWN_NONZERO_PATTERN)
    return a


def _slepc_gep(a: np.ndarray, b: np.ndarray, lo: int, hi: int) -> tuple[np.ndarray, np.ndarray]:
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


def _converged_pairs(eps: Any, like: Any, count: int, what: str) -> tuple[np.ndarray, np.ndarray]:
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
