"""Prestress (centrifugal stiffening) stiffness of body-force unit loads.

For a body force per unit mass b(x) = E x + c (a unit state of
:mod:`fxcb.modelio.prestress`) the static problem K̂_r û = Sᵀ Tᵀ f_b is solved on the
coupled coordinates with the reference conditions as supports (they remove all rigid
motion, so K̂_r is positive definite), u = T S û.  From the Cauchy stress
σ⁰ = λ tr ε(u) I + 2 μ ε(u) (plane stress in 2D: λ* = 2λμ/(λ + 2μ)) the geometric
stiffness

    k_G(w, v) = ∫ σ⁰_ij ∂_i w_k ∂_j v_k t dx     (t = thickness in 2D, 1 in 3D)

is assembled with DOLFINx and projected onto the modes, K̄_G = Φᵀ K_G Φ (r × r)
[force/length per unit of the load].
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from fxcb.arrays import FloatArray, IndexArray
from fxcb.assemble.elasticity import Material
from fxcb.la_petsc import (
    add_ghosts,
    allsum,
    factorize,
    iterative_solver,
    matmul,
    owned_is,
    solve_restricted,
)
from fxcb.vocabulary import ITERATIVE


def _restricted_solver(k_hat: Any, kept: IndexArray, solver: str, rigid: FloatArray | None,
                       k_precond: Any) -> tuple[Any, Any, Any]:
    """(index set of ``kept``, K̂_r, its solver): a factorisation, or CG + GAMG with the
    rigid motions' kept rows as near-nullspace and, for an averaging coupling, GAMG
    built on K̂_P's kept rows, corrected for K̂_r's dense surface blocks
    (:class:`fxcb.la_petsc.LowRankCorrected`).

    Without the near-nullspace GAMG coarsens elasticity as a scalar problem (its
    default near-nullspace is the constant vector) and CG stalls: on a clamped P1 rod3d
    2000 iterations left ‖r‖/‖b‖ above 1e-10.
    """
    iset = owned_is(k_hat, kept)
    k_r = k_hat.createSubMatrix(iset, iset)
    if solver != ITERATIVE:
        return iset, k_r, factorize(k_r, solver, prefix="fxcb_kg_")
    near = None
    if rigid is not None and rigid.shape[1]:
        lo = k_hat.getOwnershipRange()[0]
        near = np.ascontiguousarray(np.asarray(rigid)[iset.getIndices() - lo])
    p_r = None if k_precond is None else k_precond.createSubMatrix(iset, iset)
    ksp = iterative_solver(k_r, "fxcb_kg_", near_null=near, pmat=p_r)
    if p_r is not None:
        p_r.destroy()       # the PC holds its own reference
    return iset, k_r, ksp


def prestress_stiffness(space: Any, material: Material, thickness: float, k_hat: Any,
                        t_mat: Any, kept: IndexArray, modes: FloatArray,
                        loads: Sequence[tuple[str, FloatArray, FloatArray]],
                        solver: str = "mumps-cholesky",
                        rigid: FloatArray | None = None,
                        k_precond: Any = None) -> dict[str, FloatArray]:
    """K̄_G = Φᵀ K_G(σ⁰(u_b)) Φ for each unit body force of ``loads`` (collective under
    MPI; every process returns the same arrays).

    Args:
        space: the DOLFINx vector function space of K (gdim components).
        material: E [stress], ν, ρ [mass/length³] in the spec's units.
        thickness: t of a 2D (plane-stress) body [length]; ignored in 3D.
        k_hat: the coupled stiffness K̂ = Tᵀ K T (PETSc Mat).
        t_mat: T, full × coupled (PETSc Mat).
        kept: coupled indices left free by the reference conditions (the supports).
        modes: local rows of Φ in the full space (n_local × r).
        loads: (key, E (gdim × gdim), c (gdim,)) of each body force per unit mass
            b(x) = E x + c.
        solver: factorisation of K̂_r, one of :data:`fxcb.vocabulary.SOLVERS`.
        rigid: the body's rigid-body motions, local rows of K̂'s coordinates
            (n_local × n_r): the iterative solver's near-nullspace
            (:func:`_restricted_solver`).
        k_precond: K̂_P of an averaging coupling
            (:func:`fxcb.constrain.petsc.preconditioning_stiffness`), for the
            iterative solver's preconditioner.

    Returns:
        key → K̄_G (r × r), symmetric.
    """
    import ufl
    from dolfinx import fem
    from dolfinx.fem.petsc import assemble_matrix, assemble_vector

    mesh = space.mesh
    gdim = mesh.geometry.dim
    t = thickness if gdim == 2 else 1.0
    lam, mu = material.lame
    if gdim == 2:
        lam = 2 * lam * mu / (lam + 2 * mu)

    # Static solves on the coupled operator with the reference DOFs removed.
    iset, k_r, ksp = _restricted_solver(k_hat, kept, solver, rigid, k_precond)

    e_c = fem.Constant(mesh, np.zeros((gdim, gdim)))
    c_c = fem.Constant(mesh, np.zeros(gdim))
    x = ufl.SpatialCoordinate(mesh)
    v = ufl.TestFunction(space)
    load_form = fem.form(material.density * t * ufl.inner(ufl.dot(e_c, x) + c_c, v) * ufl.dx)
    u0 = fem.Function(space)

    def eps(w: Any) -> Any:
        return ufl.sym(ufl.grad(w))

    sigma0 = lam * ufl.tr(eps(u0)) * ufl.Identity(gdim) + 2 * mu * eps(u0)
    w = ufl.TrialFunction(space)
    kg_form = fem.form(t * ufl.inner(ufl.dot(ufl.grad(w), sigma0), ufl.grad(v)) * ufl.dx)

    out: dict[str, FloatArray] = {}
    for key, e, c in loads:
        e_c.value[...] = e
        c_c.value[...] = c
        b = assemble_vector(load_form)
        add_ghosts(b)
        u_full = solve_restricted(ksp, t_mat, iset, b)
        n_own = u_full.getLocalSize()
        u0.x.array[:n_own] = u_full.getArray()
        u0.x.scatter_forward()
        kg = assemble_matrix(kg_form)
        kg.assemble()
        out[key] = allsum(mesh.comm, modes.T @ matmul(kg, modes))   # symmetric: σ⁰ is
        b.destroy()
        u_full.destroy()
        kg.destroy()
    ksp.destroy()
    k_r.destroy()
    return out
