"""PETSc objects are released when the pipeline is done with them.

petsc4py 3.18 only queues an object whose last reference Python drops (delayed
destruction until ``PETSc.garbage_cleanup``): a solver left to Python keeps its operator
referenced and its factor allocated.  The reference counts of the operator are the
observable: PETSc's own count, 1 when only this test holds the matrix.
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

pytest.importorskip("petsc4py")

from petsc4py import PETSc  # noqa: E402

from fxcb.la_petsc import from_scipy, release_garbage  # noqa: E402
from fxcb.reduce.petsc import PetscBackend  # noqa: E402


def _spd(n: int = 200) -> PETSc.Mat:
    """A 1D Laplacian plus identity: SPD, so Cholesky applies."""
    return from_scipy(sp.diags([-1.0, 3.0, -1.0], [-1, 0, 1], shape=(n, n)).tocsr())


def _factorised_and_dropped(a: PETSc.Mat) -> None:
    ksp = PETSc.KSP().create(comm=a.getComm())
    ksp.setOperators(a)
    ksp.setType("preonly")
    pc = ksp.getPC()
    pc.setType("cholesky")
    pc.setFactorSolverType("mumps")
    ksp.setUp()                      # then dropped without destroy()


def test_release_garbage_destroys_a_solver_left_to_python():
    a = _spd()
    alone = a.getRefCount()
    _factorised_and_dropped(a)
    assert a.getRefCount() > alone             # queued, still holding a (and its factor)
    release_garbage(a.getComm())
    assert a.getRefCount() == alone


def test_sturm_count_releases_its_factorisation_at_once():
    """The inertia of K − σM by LDLᵀ: afterwards nothing references the operator.
    Reference: K = tridiag(−1, 3, −1) has eigenvalues 3 − 2 cos(jπ/(n+1)) in (1, 5), so
    with M = I no eigenvalue lies below σ = 1 and all n lie below σ = 5."""
    n = 200
    a = _spd(n)
    backend = PetscBackend("mumps-cholesky")
    alone = a.getRefCount()
    neg, _zero, _pos = backend._inertia(a)
    assert neg == 0
    assert a.getRefCount() == alone
    shifted = from_scipy((sp.diags([-1.0, 3.0, -1.0], [-1, 0, 1], shape=(n, n))
                          - 5.0 * sp.identity(n)).tocsr())
    assert backend._inertia(shifted)[0] == n
    assert shifted.getRefCount() == 1


def test_shift_invert_eps_is_destroyed_and_a_callers_solver_survives():
    """The Krylov–Schur EPS does not outlive the solve, and a factorisation passed in
    (as a study keeps for reuse) still solves afterwards.  Reference: the lowest
    eigenvalue of tridiag(−1, 3, −1) (n = 200) is 3 − 2 cos(π/201)."""
    n = 200
    k, m = _spd(n), from_scipy(sp.identity(n, format="csr"))
    backend = PetscBackend("mumps-cholesky")
    ksp = backend.factorize(k, prefix="fxcb_kii_")
    before = k.getRefCount()
    pairs = backend._eps(k, m, 3, 0.0, ksp)
    # relative 1e-10: the pairs converge to 1e-12 and more (eigenvalue error ~ residual²)
    assert pairs.omega2[0] == pytest.approx(3.0 - 2.0 * np.cos(np.pi / (n + 1)), rel=1e-10)
    assert k.getRefCount() == before           # no EPS left holding K
    x, b = k.createVecRight(), k.createVecLeft()
    b.set(1.0)
    ksp.solve(b, x)                            # the factor is still there
    r = k.createVecLeft()
    k.mult(x, r)
    r.axpy(-1.0, b)
    assert r.norm() <= 1e-12 * b.norm()


def test_freed_heap_returns_to_the_system():
    """What PETSc and MUMPS free with ``free`` stays in the C heap, counted in the
    resident set, until it is trimmed (:func:`fxcb.budget.return_freed_memory`, which
    :func:`release_garbage` calls).  Observable: 200 MB of small ``malloc`` blocks
    (below glibc's mmap threshold, as a sparse matrix's pieces are), freed and then
    trimmed, leave the resident set; without the trim most of it stays."""
    import ctypes
    import ctypes.util

    from fxcb.budget import resident_bytes, return_freed_memory

    libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
    libc.malloc.restype, libc.malloc.argtypes = ctypes.c_void_p, [ctypes.c_size_t]
    libc.free.argtypes = [ctypes.c_void_p]
    block, count = 64 * 1024 - 64, 3200                 # ~200 MB
    ptrs = [libc.malloc(block) for _ in range(count)]
    assert all(ptrs)
    for p in ptrs:
        ctypes.memset(p, 1, block)                      # touched: resident
    keep = libc.malloc(100_000)          # above them on the heap: free alone cannot
    ctypes.memset(keep, 1, 100_000)      # shrink the heap past this (measured: it does not)
    for p in ptrs:
        libc.free(p)
    freed = resident_bytes()
    assert return_freed_memory()
    trimmed = resident_bytes()
    libc.free(keep)
    assert freed - trimmed > 0.5 * block * count, (freed, trimmed)
