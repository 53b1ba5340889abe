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

The backend is split by solver path, each a class above the one before:
:mod:`~fxcb.reduce.petsc.common` (state, projections, SLEPc) →
:mod:`~fxcb.reduce.petsc.checks` (residuals, Sturm counts) →
:mod:`~fxcb.reduce.petsc.iterative` (CG + GAMG) → :mod:`~fxcb.reduce.petsc.block`
(block eigensolver) → :mod:`~fxcb.reduce.petsc.direct` (factorisations, the
entry points) → :class:`PetscBackend`; its tuning constants are one
:class:`~fxcb.reduce.petsc.settings.PetscSettings`.
"""
from __future__ import annotations

from fxcb.la_petsc import FACTORISATIONS, KRYLOV, from_scipy, owned_is
from fxcb.reduce.petsc.common import BLOCK_STATS, Restricted, StaticSolver, reuse_factorisations
from fxcb.reduce.petsc.direct import DirectPath
from fxcb.reduce.petsc.settings import SETTINGS, PetscSettings

__all__ = ["BLOCK_STATS", "FACTORISATIONS", "KRYLOV", "SETTINGS", "PetscBackend",
           "PetscSettings", "Restricted", "StaticSolver", "from_scipy", "owned_is",
           "reuse_factorisations"]


class PetscBackend(DirectPath):
    """Distributed PETSc/SLEPc implementation of :class:`fxcb.reduce.backend.Backend`."""

    name = "petsc"
