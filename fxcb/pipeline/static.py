"""Static load cases on a component: the reduced solution, the full FE one for
comparison, and the maxima per face group (``fxcb static``).

For a load case (:class:`fxcb.spec.loads.LoadCase`) the load vector in the coupled
coordinates q̂ (K̂ = Tᵀ K T) is

    f̂ = Σ (F, M) at the interface nodes  +  Tᵀ [ M b  +  h ∫_Γ (t − p n) · v dΓ ],

with b(x) the body force per unit mass (gravity g; −a for an acceleration a of the
body; B (x − c) with B = |ω|² I − ω ωᵀ for a spin ω about the axis through c, the
centrifugal load), interpolated exactly on the nodes (it is linear in x) and M the
consistent mass; the surface loads are :func:`fxcb.assemble.loads.surface_load`.
Loads on the reference-held DOFs are taken by the supports (the reactions).

Reduced solution (the model's basis Ψ, its reduced stiffness K̄ = ΨᵀK̂Ψ):
q = K̄⁻¹ Ψᵀ f̂, displacement u = T Ψ q, stress σ = Σ_j q_j σ_j (the stress shapes),
strain ε = C⁻¹ σ.  Full solution (``check``): K̂_ff x = f̂_f on the kept DOFs (one
factorisation for every case), u = T x, σ by the same L2 recovery
(:mod:`fxcb.assemble.stress`).  With residual vectors the basis spans the static
response to every interface load and every inertia load (:mod:`fxcb.pipeline.completeness`),
so those cases agree to round-off; a pressure or a traction is spanned only as far as
the modes and residual vectors reach.

Units: those of the spec (SI: N, N·m, Pa, m/s², rad/s).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from fxcb.arrays import FloatArray, IndexArray
from fxcb.spec import ComponentSpec
from fxcb.spec.loads import LoadCase, check_dimension
from fxcb.tomlread import error
from fxcb.vocabulary import NODE_DOFS

if TYPE_CHECKING:
    from fxcb.pipeline.types import ComponentModel

__all__ = ["StaticSolution", "body_force", "group_maxima", "load_vector", "solve_full",
           "solve_reduced", "static_spec"]


@dataclass(frozen=True)
class StaticSolution:
    """The static response to one load case on this process's owned nodes.

    Attributes:
        name: the load case.
        q: (r,) the reduced coordinates (the model's own, replicated), or () for a
            full solution.
        displacement: (n_own, gdim) u [length].
        stress: (n_own, n_v) σ, Voigt (:data:`fxcb.durability.stress.VOIGT_3D`) [stress].
        strain: (n_own, n_e) ε, tensor components [-].
    """

    name: str
    q: FloatArray
    displacement: FloatArray
    stress: FloatArray
    strain: FloatArray


def static_spec(spec: ComponentSpec, cases: Sequence[LoadCase]) -> ComponentSpec:
    """The spec as ``fxcb static`` reduces it for ``cases``: with its stress shapes
    (``output.stress``, which turns the residual vectors on unless the spec turns them
    off) and, when a case spins the body, with the centrifugal residual vectors of a
    rotating part (``output.prestress``, :func:`fxcb.pipeline.completeness.inertia_loads`;
    the prestress stage itself is not run by ``fxcb static``).
    """
    spins = any(c.rotation is not None for c in cases)
    return replace(spec, output=replace(spec.output, stress=True,
                                        prestress=spec.output.prestress or spins))


def body_force(case: LoadCase, xyz: FloatArray) -> FloatArray | None:
    """The body force per unit mass of ``case`` at nodes ``xyz`` (n, gdim), or None
    when it has none: b = g − a + B (x − c), B = |ω|² I − ω ωᵀ [length/time²].
    """
    n, gdim = xyz.shape
    if case.gravity is None and case.acceleration is None and case.rotation is None:
        return None
    b = np.zeros((n, gdim))
    if case.gravity is not None:
        b += np.asarray(case.gravity, float)
    if case.acceleration is not None:
        b -= np.asarray(case.acceleration, float)
    if case.rotation is not None:
        w = np.asarray(case.rotation.omega, float)
        bmat = ((w @ w) * np.eye(3) - np.outer(w, w))[:gdim, :gdim]
        c = np.zeros(gdim) if case.rotation.centre is None else \
            np.asarray(case.rotation.centre, float)
        b += (xyz - c) @ bmat.T
    return b


def load_vector(cm: ComponentModel, case: LoadCase, source: str = "<spec>") -> FloatArray:
    """f̂ of ``case``: local rows of K̂'s layout (n_local,) [force, moment]; zero at
    the reference-held DOFs (collective).

    Raises:
        SpecError: naming the key of a face group that the mesh does not have or that
            has no exterior facet, or a vector of the wrong size.
    """
    from fxcb.assemble.loads import surface_load
    from fxcb.la_petsc import matmul, matmul_transpose

    coupled = cm.coupled
    gdim = cm.gdim
    check_dimension(case, gdim, source)
    space = cm.space
    ops = coupled.assembled.operators
    md = cm.mesh_data
    n_own = space.dofmap.index_map.size_local
    xyz = space.tabulate_dof_coordinates()[:n_own, :gdim]
    full = np.zeros(n_own * gdim)
    b = body_force(case, xyz)
    if b is not None:
        full += matmul(ops.mass, b.reshape(-1, 1))[:, 0]
    for s in case.surfaces:
        try:
            tag = md.facet_tag(s.group)
        except ValueError as exc:
            raise error(f"{s.key}.group", str(exc), source) from None
        try:
            full += surface_load(space, md.facet_tags, tag, coupled.assembled.thickness,
                                 traction=None if s.traction is None else np.asarray(s.traction),
                                 pressure=s.pressure)
        except ValueError as exc:
            raise error(f"{s.key}.group", f"{s.group!r}: {exc}", source) from None
    f = matmul_transpose(coupled.t_mat, full[:, None])[:, 0]
    lo, hi = coupled.k_hat.getOwnershipRange()
    names = NODE_DOFS[gdim]
    for load in case.forces:
        values = list(zip(names[:gdim], load.force, strict=False)) + \
            list(zip(names[gdim:], load.moment, strict=False))
        for dof, value in values:
            i = coupled.coupling.label_index(f"{load.interface}.{dof}")
            if lo <= i < hi:
                f[i - lo] += value
    if coupled.reference is not None:
        fixed = np.asarray(coupled.reference.fixed, dtype=np.int64)
        mine = fixed[(fixed >= lo) & (fixed < hi)] - lo
        f[mine] = 0.0
    return f


def _recovery(cm: ComponentModel) -> Any:
    from fxcb.assemble.stress import StressRecovery
    from fxcb.pipeline.types import material_of

    return StressRecovery(cm.space, material_of(cm.spec), strain=True)


def solve_reduced(cm: ComponentModel, loads: list[tuple[str, FloatArray]]
                  ) -> list[StaticSolution]:
    """The reduced solution of each (name, f̂): q = K̄⁻¹ Ψᵀ f̂, u = T Ψ q, σ = Σ q_j σ_j
    (the model's stress shapes; without them they are recovered here from T Ψ).

    Raises:
        ValueError: naming ``reference.conditions`` for a free-free (mean-axis) model,
            whose static problem has no supports.
    """
    from fxcb.durability.stress import combine, compliance
    from fxcb.la_petsc import allsum
    from fxcb.pipeline.types import material_of

    if cm.coupled.reference is None:
        raise ValueError("reference.conditions: a static load case needs supports; a "
                         "free-free (mean-axis, or no conditions) model has none")
    comm = cm.space.mesh.comm
    psi = cm.reduced.transform
    k_bar = np.asarray(cm.reduced.stiffness, float)
    shapes = cm.stress_shapes
    if shapes is None:
        rec = _recovery(cm)
        try:
            shapes = rec.recover(cm.full_modes).stress
        finally:
            rec.destroy()
    mat = material_of(cm.spec)
    out = []
    for name, f in loads:
        g = allsum(comm, np.ascontiguousarray(psi.T @ f))
        q = np.linalg.solve(0.5 * (k_bar + k_bar.T), g) if g.size else np.zeros(0)
        u = (cm.full_modes @ q).reshape(-1, cm.gdim)
        sigma = combine(shapes, q) if q.size else np.zeros(shapes.shape[:2])
        out.append(StaticSolution(name, q, u, sigma,
                                  compliance(sigma, mat.youngs_modulus, mat.poissons_ratio)))
    return out


def solve_full(cm: ComponentModel, loads: list[tuple[str, FloatArray]]
               ) -> list[StaticSolution]:
    """The full FE solution of each (name, f̂): K̂_ff x = f̂_f with the reference
    conditions as supports (one factorisation, all cases in one blocked solve),
    u = T x, σ and ε by the L2 recovery.  Collective.
    """
    from fxcb.la_petsc import destroy, factor_solve, matmul
    from fxcb.reduce.petsc import PetscBackend

    coupled = cm.coupled
    if coupled.reference is None:
        raise ValueError("reference.conditions: a static load case needs supports; a "
                         "free-free (mean-axis, or no conditions) model has none")
    if not loads:
        return []
    k_hat = coupled.k_hat
    backend = PetscBackend(cm.reduced.solver_used(cm.spec.reduction.solver),
                           comm=cm.space.mesh.comm)
    basis = coupled.reference.basis()
    lo, hi = k_hat.getOwnershipRange()
    kept = basis.kept
    rows = kept[(kept >= lo) & (kept < hi)] - lo
    f = np.column_stack([v for _n, v in loads])
    k_ff = backend.project(k_hat, basis)
    ksp = backend.factorize(k_ff, prefix="fxcb_static_case_")
    try:
        x_n = factor_solve(ksp, np.ascontiguousarray(f[rows]))
    finally:
        destroy(ksp)
    x = backend.expand(basis, x_n, k_hat)
    u = matmul(coupled.t_mat, x)
    rec = _recovery(cm)
    try:
        shapes = rec.recover(u)
    finally:
        rec.destroy()
    assert shapes.strain is not None
    return [StaticSolution(name, np.zeros(0), u[:, j].reshape(-1, cm.gdim),
                           shapes.stress[:, :, j], shapes.strain[:, :, j])
            for j, (name, _f) in enumerate(loads)]


def group_maxima(stress: FloatArray, displacement: FloatArray, coordinates: FloatArray,
                 groups: dict[str, IndexArray]) -> list[dict[str, Any]]:
    """The maxima of one solution over the whole body and each face group or zone: the
    largest von Mises stress (and where), the largest and smallest principal stress
    and the largest displacement magnitude.

    Args:
        stress: (N, n_v) Voigt stress at the nodes [stress].
        displacement: (N, gdim) [length].
        coordinates: (N, gdim) the nodes [length].
        groups: name → node indices (e.g. ``FlexibleBody.surface_groups`` and
            ``FlexibleBody.zones``, whose names never coincide).

    Returns:
        One row per group ("body" first): {group, nodes, von_mises, at,
        max_principal, min_principal, displacement}.
    """
    from fxcb.durability.stress import principal, von_mises

    vm = von_mises(stress)
    pr = principal(stress)
    mag = np.linalg.norm(displacement, axis=1)
    rows = []
    for name, idx in [("body", np.arange(stress.shape[0])), *sorted(groups.items())]:
        idx = np.asarray(idx, dtype=np.int64)
        if idx.size == 0:
            rows.append({"group": name, "nodes": 0, "von_mises": 0.0, "at": [],
                         "max_principal": 0.0, "min_principal": 0.0, "displacement": 0.0})
            continue
        j = idx[int(np.argmax(vm[idx]))]
        rows.append({"group": name, "nodes": int(idx.size), "von_mises": float(vm[j]),
                     "at": [float(c) for c in coordinates[j]],
                     "max_principal": float(pr[idx].max()),
                     "min_principal": float(pr[idx].min()),
                     "displacement": float(mag[idx].max())})
    return rows
