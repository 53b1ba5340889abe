"""General PETSc helpers shared by the layers: distributed products with dense blocks,
sums over processes, owned index sets, factorisations and conversions.

The PETSc-specific code of each layer lives in one module of it: this one (linear
algebra used everywhere), :mod:`fxcb.constrain.petsc` (the interface coupling T and
Tᵀ K T) and :mod:`fxcb.reduce.petsc` (the PETSc/SLEPc backend); the assemble layer's
DOLFINx forms reach PETSc only through these helpers.

Dense blocks are numpy arrays of the rows this process owns; index sets hold owned
indices only (ghost indices would enlarge submatrices).
"""
from __future__ import annotations

from collections import Counter
from typing import Any, cast

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc

from fxcb.arrays import FloatArray, IndexArray
from fxcb.errors import NumericalFailure
from fxcb.vocabulary import ITERATIVE, SOLVERS

#: Numeric factorisations done in this process, by kind ("kii" for the K_ii of the CB
#: methods, "shift" for a shifted operator of an eigen solve, "sturm" for the LDLᵀ of a
#: Sturm count, or the options prefix of another caller); read by sweeps and tests.
FACTORISATIONS: Counter[str] = Counter()
_KINDS = {"fxcb_kii_": "kii", "fxcb_shift_": "shift", "fxcb_sturm_": "sturm"}
#: Krylov solves of the iterative path, by options prefix: right-hand sides and the
#: conjugate-gradient iterations they took; read by benchmarks and tests.
KRYLOV: Counter[str] = Counter()
# Conjugate gradients stop at ‖r‖₂ ≤ ITERATIVE_RTOL ‖b‖₂ (relative, so scale-free).  The
# error in energy norm is then ≤ √cond · 1e-10 relative and a Galerkin (Rayleigh–Ritz)
# product of the static modes is off by its square: K̂ and the frequencies equal the
# direct path's to ~1e-9 on the conrod at 10⁵ DOFs (tests/reduce/test_iterative.py); the
# verification checks every eigenpair independently.
ITERATIVE_RTOL = 1e-10
# A solve that has not converged in this many iterations is a failure (exit 3), not a
# result.  GAMG with the rigid-body near-nullspace takes 30–80 here; PETSc's options
# (``-<prefix>ksp_max_it``, ``-<prefix>ksp_rtol``; e.g. the environment variable
# PETSC_OPTIONS="-fxcb_kii_ksp_max_it 5") override both.
ITERATIVE_MAX_IT = 2000


def comm_of(a: Any) -> MPI.Comm:
    """The mpi4py communicator of a PETSc object."""
    return cast(MPI.Comm, a.getComm().tompi4py())


def allsum(comm: MPI.Comm, x: FloatArray) -> FloatArray:
    """Σ over the processes of ``comm`` of the same-shaped arrays ``x`` (replicated)."""
    out = np.empty_like(x)
    comm.Allreduce(np.ascontiguousarray(x), out, op=MPI.SUM)
    return out


def owned_is(a: Any, indices: IndexArray, columns: bool = False) -> Any:
    """IS of the global ``indices`` that lie in this process's row (or column) range."""
    lo, hi = a.getOwnershipRangeColumn() if columns else a.getOwnershipRange()
    idx = np.asarray(indices, dtype=PETSc.IntType)
    local = idx[(idx >= lo) & (idx < hi)]
    return PETSc.IS().createGeneral(local, comm=a.getComm())


def from_scipy(a: Any, comm: MPI.Comm = MPI.COMM_WORLD) -> Any:
    """A PETSc AIJ matrix from a scipy sparse matrix held on every process (tests and
    small problems): each process inserts its block of rows.
    """
    import scipy.sparse as sp

    csr = sp.csr_matrix(a)
    n = csr.shape[0]
    mat = PETSc.Mat().createAIJ(size=((PETSc.DECIDE, n), (PETSc.DECIDE, n)), comm=comm)
    mat.setPreallocationNNZ(int(np.diff(csr.indptr).max()) if n else 1)
    lo, hi = mat.getOwnershipRange()
    block = csr[lo:hi]
    mat.setValuesCSR(block.indptr.astype(PETSc.IntType), block.indices.astype(PETSc.IntType),
                     block.data)
    mat.assemble()
    return mat


def dense(comm: Any, x: FloatArray, rows: tuple[int, int]) -> Any:
    """A dense PETSc matrix over the local rows ``x`` (rows = (local, global))."""
    arr = np.asfortranarray(x, dtype=float)
    d = PETSc.Mat().createDense((rows, (PETSc.DECIDE, arr.shape[1])), array=arr, comm=comm)
    d.assemble()
    return d


def matmul(a: Any, x: FloatArray) -> FloatArray:
    """A X for local rows X (n_local × m) → local rows of A X.  Several columns are one
    MatMatMult with a dense matrix (A is read once for all of them).
    """
    x = np.asarray(x, dtype=float)
    rows, cols = a.getLocalSize()
    m = x.shape[1]
    if m <= 1:
        xv, yv = a.createVecRight(), a.createVecLeft()
        out = np.empty((rows, m))
        for j in range(m):
            xv.setArray(np.ascontiguousarray(x[:, j]))
            a.mult(xv, yv)
            out[:, j] = yv.getArray()
        return out
    xd = dense(a.getComm(), x, (cols, a.getSize()[1]))
    yd = a.matMult(xd)
    out = np.array(yd.getDenseArray(), copy=True)
    xd.destroy()
    yd.destroy()
    return out


def matmul_transpose(a: Any, x: FloatArray) -> FloatArray:
    """Aᵀ X for local rows X of A's row layout (n_local_rows × m) → local rows of Aᵀ X
    (A's column layout), one MatMultTranspose per column.
    """
    x = np.asarray(x, dtype=float)
    xv, yv = a.createVecLeft(), a.createVecRight()
    out = np.empty((a.getLocalSize()[1], x.shape[1]))
    for j in range(x.shape[1]):
        xv.setArray(np.ascontiguousarray(x[:, j]))
        a.multTranspose(xv, yv)
        out[:, j] = yv.getArray()
    xv.destroy()
    yv.destroy()
    return out


def abs_product(a: Any, x: FloatArray) -> tuple[FloatArray, int]:
    """(|A| X for local rows X, the largest number of nonzeros in a local row of A);
    the |A| copy lives only for the product.
    """
    ai, aj, av = a.getValuesCSR()
    np.abs(av, out=av)
    b = PETSc.Mat().createAIJ(size=a.getSizes(), csr=(ai, aj, av), comm=a.getComm())
    b.assemble()
    row_nnz = int(np.diff(ai).max()) if ai.size > 1 else 1
    del ai, aj, av
    out = matmul(b, x)
    b.destroy()
    return out, row_nnz


def rigid_nullspace(a: Any, vectors: FloatArray) -> Any:
    """Attach the near-nullspace spanned by the columns of ``vectors`` (local rows of
    ``a``, n_local × n_r: the rigid-body motions, 6 in 3D and 3 in 2D) to ``a``
    (MatSetNearNullSpace), orthonormalised as PETSc requires (Cholesky-QR, summed over
    the processes).  GAMG builds its coarse spaces from them.  Returns the NullSpace.
    """
    import scipy.linalg as sla

    v = np.asarray(vectors, dtype=float)
    comm = comm_of(a)
    gram = allsum(comm, v.T @ v)
    scale = np.sqrt(np.maximum(np.diag(gram), 1e-300))
    v = v / scale
    gram = gram / np.outer(scale, scale)
    chol = np.linalg.cholesky(0.5 * (gram + gram.T))
    q = sla.solve_triangular(chol, v.T, lower=True).T
    vecs = []
    for j in range(q.shape[1]):
        x = a.createVecRight()
        x.setArray(np.ascontiguousarray(q[:, j]))
        vecs.append(x)
    null = PETSc.NullSpace().create(vectors=vecs, comm=a.getComm())
    a.setNearNullSpace(null)
    return null


def iterative_solver(a: Any, prefix: str = "fxcb_", rtol: float = ITERATIVE_RTOL,
                     near_null: FloatArray | None = None, pmat: Any = None) -> Any:
    """A KSP of conjugate gradients preconditioned by GAMG (smoothed aggregation) on
    the SPD ``a``, stopping at ‖r‖₂ ≤ ``rtol`` ‖b‖₂; ``near_null`` (local rows,
    n_local × n_r) are the rigid-body motions given to GAMG (:func:`rigid_nullspace`;
    without them a near-nullspace already attached to ``a`` is used).  ``pmat``: an
    SPD matrix of ``a``'s layout GAMG is built on instead of ``a`` (CG still solves
    with ``a``).  PETSc options with ``prefix`` apply (``-<prefix>ksp_max_it``,
    ``-<prefix>pc_gamg_threshold``).
    """
    p = a if pmat is None else pmat
    if near_null is not None and near_null.shape[1]:
        rigid_nullspace(p, near_null)
    a.setOption(PETSc.Mat.Option.SPD, True)
    ksp = PETSc.KSP().create(comm=a.getComm())
    ksp.setOptionsPrefix(prefix)
    ksp.setOperators(a)
    ksp.setType(PETSc.KSP.Type.CG)
    ksp.setNormType(PETSc.KSP.NormType.UNPRECONDITIONED)
    ksp.setTolerances(rtol=rtol, atol=0.0, max_it=ITERATIVE_MAX_IT)
    pc = ksp.getPC()
    pc.setType("gamg")
    ksp.setFromOptions()
    if pmat is not None:
        shell = LowRankCorrected.build(a, pmat, prefix)
        if shell is not None:
            pc.setType(PETSc.PC.Type.PYTHON)
            pc.setPythonContext(shell)
    ksp.setUp()
    return ksp


#: Randomised range finder of A − P (:meth:`LowRankCorrected.build`): the first sample
#: width, the columns kept spare to tell a complete range from a truncated one, and the
#: largest rank handled (beyond it the difference is not low-rank: plain GAMG on A).
LOW_RANK_START = 32
LOW_RANK_SPARE = 8
LOW_RANK_MAX = 512
# Singular values of the sample below this (relative to the largest) are round-off of
# A − P: the Gram-matrix orthonormalisation resolves them to ~1e-8 only.
LOW_RANK_RTOL = 1e-7


class LowRankCorrected:
    """A PETSc Python PC: GAMG of a sparse P, corrected by Woodbury for A = P + Q B Qᵀ.

    The preconditioner is

        M⁻¹ = G − G Q B (I + Qᵀ G Q B)⁻¹ Qᵀ G,     G = GAMG(P) ≈ P⁻¹,

    the exact inverse of G⁻¹ + Q B Qᵀ, so that M⁻¹A has the spectrum of G P however
    large the low-rank part is.  Q (n × r, orthonormal, local rows) and B (r × r,
    replicated) factor A − P.  Used for the coupled stiffness of an averaging coupling
    (:func:`fxcb.constrain.petsc.preconditioning_stiffness`: A − P has rank ≤ 2 nd per
    surface, 24 for two 3D interfaces).  Measured on the K_ii of a P1 conrod3d with two
    averaging bores (1044 DOFs, a random right-hand side, rtol 1e-10): GAMG on A 202
    CG iterations, GAMG on P alone 433 (the large outlying eigenvalues of G A stall CG
    in floating point), this 18; GAMG on P solving P itself 31.
    """

    def __init__(self, comm: MPI.Comm, g: Any, q: FloatArray, b: FloatArray) -> None:
        """``g``: the set-up GAMG PC of P; ``q``, ``b``: A − P = Q B Qᵀ."""
        self.comm, self.g, self.q, self.b = comm, g, q, b
        self._x, self._y = g.getOperators()[1].createVecs()
        self.gq = np.column_stack([self.apply_g(q[:, j]) for j in range(q.shape[1])]) \
            if q.shape[1] else np.zeros_like(q)
        self.core = np.eye(b.shape[0]) + allsum(comm, q.T @ self.gq) @ b

    @classmethod
    def build(cls, a: Any, p: Any, prefix: str) -> LowRankCorrected | None:
        """GAMG on ``p`` (options ``prefix``) and the low-rank factors of A − P, or None
        when A − P is not of low rank (≥ :data:`LOW_RANK_MAX`).
        """
        comm = comm_of(a)
        factors = low_rank_difference(a, p, comm)
        if factors is None:
            return None
        q, b = factors
        g = PETSc.PC().create(comm=a.getComm())
        g.setOptionsPrefix(prefix)
        g.setOperators(p, p)
        g.setType("gamg")
        g.setFromOptions()
        g.setUp()
        return cls(comm, g, q, b)

    def apply_g(self, v: FloatArray) -> FloatArray:
        """G v (local rows): one GAMG cycle on P."""
        self._x.setArray(np.ascontiguousarray(v))
        self.g.apply(self._x, self._y)
        return np.array(self._y.getArray(), copy=True)

    def apply(self, _pc: Any, x: Any, y: Any) -> None:
        """Y = M⁻¹ x (the PC's action)."""
        g = self.apply_g(x.getArray(readonly=True))
        if self.q.shape[1]:
            t = np.linalg.solve(self.core, allsum(self.comm, self.q.T @ g))
            g = g - self.gq @ (self.b @ t)
        y.setArray(g)

    def destroy(self, _pc: Any) -> None:
        """Release the GAMG hierarchy and the work vectors with the PC."""
        for obj in (self.g, self._x, self._y):
            obj.destroy()


def low_rank_difference(a: Any, p: Any, comm: MPI.Comm) -> tuple[FloatArray, FloatArray] | None:
    """(Q, B) with A − P = Q B Qᵀ (Q local rows, orthonormal; B replicated, symmetric)
    by a randomised range finder: Y = (A − P) Ω for Gaussian Ω of growing width until
    the numerical rank of Y leaves :data:`LOW_RANK_SPARE` columns unused (then range(Y)
    = range(A − P) with probability one), Q = orth(Y), B = Qᵀ (A − P) Q.  None when
    the rank reaches :data:`LOW_RANK_MAX`.  Ω's rows are seeded by the row range, so
    a run is reproducible for a given process count.
    """
    lo, hi = a.getOwnershipRange()
    width = LOW_RANK_START
    while True:
        omega = np.random.default_rng([lo, hi, width]).standard_normal((hi - lo, width))
        q = _orthonormal(comm, matmul(a, omega) - matmul(p, omega))
        if q.shape[1] <= width - LOW_RANK_SPARE:
            break
        if width >= LOW_RANK_MAX:
            return None
        width *= 2
    b = allsum(comm, q.T @ (matmul(a, q) - matmul(p, q)))
    return q, 0.5 * (b + b.T)


def _orthonormal(comm: MPI.Comm, y: FloatArray) -> FloatArray:
    """An orthonormal basis (local rows) of the numerical range of the distributed Y:
    the eigenvectors of the Gram matrix above LOW_RANK_RTOL of its largest singular
    value, then once more Cholesky-orthonormalised (the Gram step loses half the
    digits).
    """
    w, v = np.linalg.eigh(allsum(comm, y.T @ y))
    if w.size == 0 or w[-1] <= 0:
        return np.zeros((y.shape[0], 0))
    keep = w > (LOW_RANK_RTOL ** 2) * w[-1]
    q = y @ (v[:, keep] / np.sqrt(w[keep]))
    chol = np.linalg.cholesky(allsum(comm, q.T @ q))
    return np.linalg.solve(chol, q.T).T


def is_iterative(ksp: Any) -> bool:
    """Whether ``ksp`` solves iteratively (not a ``preonly`` factorisation)."""
    return isinstance(ksp, PETSc.KSP) and ksp.getType() != PETSc.KSP.Type.PREONLY


def require_converged(ksp: Any) -> None:
    """After ``ksp.solve``: count the solve of an iterative KSP in :data:`KRYLOV` and
    raise :class:`fxcb.errors.NumericalFailure` unless it converged (a factorisation's
    ``preonly`` KSP passes).
    """
    if not is_iterative(ksp):
        return
    prefix = ksp.getOptionsPrefix() or ""
    reason, its = ksp.getConvergedReason(), ksp.getIterationNumber()
    KRYLOV[prefix + "solves"] += 1
    KRYLOV[prefix + "iterations"] += its
    if reason <= 0:
        rtol, _atol, _dtol, max_it = ksp.getTolerances()
        raise NumericalFailure(
            f"iterative solve ({prefix.strip('_')}): conjugate gradients + GAMG did not "
            f"converge to rtol {rtol:.0e} (PETSc reason {reason}, {its} of {max_it} "
            "iterations)")


def krylov_solve(ksp: Any, x: FloatArray) -> FloatArray:
    """A⁻¹ X for local rows X (n_local × m) by the iterative ``ksp``, one column at a
    time, each from a zero initial guess.

    Raises:
        NumericalFailure: a column did not reach the KSP's tolerance (its reason and
            iteration count named): no unconverged solution is returned.
    """
    a = ksp.getOperators()[0]
    xin = np.asarray(x, dtype=float)
    out = np.empty_like(xin)
    b, y = a.createVecLeft(), a.createVecRight()
    for j in range(xin.shape[1]):
        b.setArray(np.ascontiguousarray(xin[:, j]))
        y.set(0.0)
        ksp.solve(b, y)
        require_converged(ksp)
        out[:, j] = y.getArray()
    b.destroy()
    y.destroy()
    return out


def factorize(a: Any, solver: str = "mumps-cholesky", prefix: str = "fxcb_") -> Any:
    """A KSP (preonly + MUMPS, Cholesky or LU by ``solver``, one of
    :data:`fxcb.vocabulary.SOLVERS`) holding the factorisation of ``a``; counted in
    :data:`FACTORISATIONS` under the kind of ``prefix``.  ``solver = "iterative"``
    gives the CG + GAMG solver of :func:`iterative_solver` instead (no factorisation;
    :func:`factor_solve` and ``KSP.solve`` accept either).
    """
    if solver == ITERATIVE:
        return iterative_solver(a, prefix)
    ksp = PETSc.KSP().create(comm=a.getComm())
    ksp.setOptionsPrefix(prefix)
    ksp.setOperators(a)
    ksp.setType(PETSc.KSP.Type.PREONLY)
    pc = ksp.getPC()
    pc.setType(SOLVERS[solver])
    pc.setFactorSolverType("mumps")
    ksp.setFromOptions()
    ksp.setUp()
    FACTORISATIONS[_KINDS.get(prefix, prefix)] += 1
    return ksp


def factor_solve(solver: Any, x: FloatArray) -> FloatArray:
    """A⁻¹ X for local rows X (n_local × m) with the factorisation held by ``solver``, a
    KSP of :func:`factorize` or its factor matrix: one blocked MatMatSolve for all m
    columns → local rows.
    """
    xin = np.asarray(x, dtype=float)
    if xin.shape[1] == 0:
        # no load (no free interface DOF, no output point): MUMPS refuses zero
        # right-hand sides (INFOG(1) = -45), and the answer is the empty block
        return np.zeros_like(xin)
    if is_iterative(solver):
        return krylov_solve(solver, xin)
    factor = solver.getPC().getFactorMatrix() if isinstance(solver, PETSc.KSP) else solver
    rows, glob = factor.getLocalSize()[0], factor.getSize()[0]
    b = dense(factor.getComm(), xin, (rows, glob))
    out = dense(factor.getComm(), np.zeros_like(xin), (rows, glob))
    factor.matSolve(b, out)
    res = np.array(out.getDenseArray(), copy=True)
    b.destroy()
    out.destroy()
    return res


def destroy(*objects: Any) -> None:
    """Release PETSc objects (KSP, Mat, Vec)."""
    for obj in objects:
        obj.destroy()


def release_garbage(*comms: Any) -> None:
    """Destroy the PETSc objects that Python has dropped on each of ``comms`` (mpi4py
    or petsc4py communicators; collective on each).

    petsc4py 3.18 does not destroy an object whose last reference was a Python one
    when Python frees it: it queues it (PetscObjectDelayedDestroy), and only
    ``PETSc.garbage_cleanup`` destroys the queue, collectively.  Without it a KSP left
    to Python keeps its PC and factor, an EPS its Krylov basis and operators, for the
    life of the process (a MUMPS factor of K_ii at 211k DOFs: ~0.5 GB each).  The
    queue is per communicator: DOLFINx's operators live on a duplicate of the world
    communicator, so pass the operators' own (``A.getComm()``).  The freed heap is
    then given back to the system (:func:`fxcb.budget.return_freed_memory`).
    """
    from fxcb.budget import return_freed_memory

    for comm in comms:
        PETSc.garbage_cleanup(comm)
    return_freed_memory()       # what was destroyed leaves the resident set


def add_ghosts(v: Any) -> None:
    """Add the ghost contributions of an assembled vector into their owners (reverse
    scatter), as after ``dolfinx.fem.petsc.assemble_vector``.
    """
    v.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)


def solve_restricted(ksp: Any, t_mat: Any, iset: Any, b_full: Any) -> Any:
    """U = T S K̂_rr⁻¹ Sᵀ Tᵀ b, S the selection of the coupled coordinates ``iset``:
    restrict Tᵀ b to them, solve with ``ksp`` (the factorised K̂_rr = Sᵀ K̂ S), extend
    by zero and map back through T.

    Args:
        ksp: factorisation of K̂_rr, the coupled stiffness on ``iset``.
        t_mat: T (n_full × n_coupled).
        iset: owned coupled indices kept (an IS).
        b_full: the assembled load vector (full space).

    Returns:
        The displacement vector u (full space, a new PETSc Vec).
    """
    rhs_hat = t_mat.createVecRight()
    u_hat = t_mat.createVecRight()
    u_full = t_mat.createVecLeft()
    k_r = ksp.getOperators()[0]
    x_r, b_r = k_r.createVecs()
    t_mat.multTranspose(b_full, rhs_hat)
    sub = rhs_hat.getSubVector(iset)
    sub.copy(b_r)
    rhs_hat.restoreSubVector(iset, sub)
    ksp.solve(b_r, x_r)
    require_converged(ksp)
    u_hat.set(0.0)
    sub = u_hat.getSubVector(iset)
    x_r.copy(sub)
    u_hat.restoreSubVector(iset, sub)
    t_mat.mult(u_hat, u_full)
    for v in (rhs_hat, u_hat, x_r, b_r):
        v.destroy()
    return u_full


def restricted_inverse_diagonal(a: Any, kept: IndexArray, dofs: IndexArray,
                                solver: str = "mumps-cholesky") -> FloatArray:
    """Entries (A_kk⁻¹)_dd of the inverse of A restricted to the sorted global indices
    ``kept``, at the global indices ``dofs`` (each in ``kept``): one factorisation of
    A_kk and one solve per entry.  Collective; the result is replicated.

    For a stiffness K and a DOF d this is the static compliance u_d / f_d with the DOFs
    outside ``kept`` held at zero.
    """
    iset = owned_is(a, kept)
    sub = a.createSubMatrix(iset, iset)
    ksp = factorize(sub, solver, prefix="fxcb_compliance_")
    pos = np.searchsorted(kept, dofs)
    x, b = sub.createVecs()
    lo, hi = sub.getOwnershipRange()
    out = np.zeros(len(dofs))
    for j, p in enumerate(pos):
        b.set(0.0)
        if lo <= p < hi:
            b.setValue(int(p), 1.0)
        b.assemble()
        ksp.solve(b, x)
        require_converged(ksp)
        mine = float(x.getArray()[p - lo]) if lo <= p < hi else 0.0
        out[j] = a.getComm().tompi4py().allreduce(mine)
    ksp.destroy()
    sub.destroy()
    iset.destroy()
    return out
