"""The PETSc backend's tuning constants, in one frozen object (each with the
measurement it rests on).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PetscSettings:
    """Tuning constants of :class:`fxcb.reduce.petsc.PetscBackend`.

    Attributes:
        eps_tol: SLEPc Krylov–Schur convergence tolerance (relative to |θ|, SLEPc's
            default measure); the residual checks of :mod:`fxcb.reduce.verify` judge
            the result independently.
        block_size: block eigensolver, right-hand sides per blocked solve.  MUMPS
            MatMatSolve costs 165 ms single, 45.7 ms/RHS at 6 RHS, 36.8 at 8, 32.4 at
            12, 24.0 at 24, 21.3 at 48 at 204k DOFs (benchmarks/levers.py --only
            blocked); wider blocks need more RHS in all (conrod, 24 pairs of which 20
            kept: 116 RHS at width 6, 140 at 8, 176 at 12, 260 at 24; --only widths):
            1.32, 1.39, 1.66, 2.19 factorisations, so 6 and 8 are within the
            run-to-run spread of each other and 8 keeps the fewer blocks
            (results/benchmarks/levers_lookahead).
        basis_blocks: basis size before a thick restart, in blocks beyond the wanted
            count.
        block_tol: convergence ‖T x − θ x‖_M ≤ block_tol θ (T = K⁻¹ M): the eigenvalue
            error is quadratic in it (~1e-16 relative), and a final
            subspace-iteration step smooths the vectors; the checks (residuals,
            orthonormality, Sturm) then judge the pairs.  Measured against SLEPc at
            1e-12: frequencies equal to 6e-15 (conrod, 194k DOFs).
        block_keep_m: keep M V beside V: one M product per block instead of two or
            three (194k DOFs: 17 instead of 44 blocked M products, each costing about
            a third of a blocked solve), for a second basis-sized array (+0.3 GB
            there).
        block_min_dofs: below this many DOFs the eigen solve is SLEPc's (a block
            Krylov space of several blocks would span too much of a small problem;
            memory and blocked solves do not matter there).
        abs_rows: rows per block of the CSR pass that forms |A||x| for the checks
            (bounds its copy).
        iterative_eigen: iterative path (reduction.solver = "iterative", or chosen
            when the factor would not fit): the fixed-interface pairs by Krylov–Schur
            shift-invert about 0 whose inner solves are CG + GAMG to ITERATIVE_RTOL
            ("sinvert", inexact shift-invert), or SLEPc LOBPCG preconditioned by the
            same GAMG ("lobpcg").  Measured on this machine: on the conrod (31 713
            DOFs, 24 pairs) shift-invert converged all 24 in 23 s (residuals 6e-14);
            LOBPCG reached 12 of 24 in 5000 iterations (673 s) at tolerance 1e-7, and
            at 1e-9 stopped in a LAPACK failure (sygvd) on the 3D rod: "sinvert" it
            is.
        lobpcg_tol: LOBPCG stops at ‖K x − λ M x‖ ≤ lobpcg_tol |λ| (SLEPc's relative
            test, x of unit M-norm); the eigenvalue error is quadratic in it, and the
            checks of verify.py (backward residual < 1e-8, mode-relative residual
            < 1e-6) judge the pairs after.
        lobpcg_max_it: LOBPCG's iteration limit.
    """

    eps_tol: float = 1e-12
    block_size: int = 8
    basis_blocks: int = 16
    block_tol: float = 1e-8
    block_keep_m: bool = True
    block_min_dofs: int = 2000
    abs_rows: int = 16384
    iterative_eigen: str = "sinvert"
    lobpcg_tol: float = 1e-9
    lobpcg_max_it: int = 5000


#: The settings every backend uses unless given others.
SETTINGS = PetscSettings()
