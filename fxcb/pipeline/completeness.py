"""Stage residual: the static completeness of a reduced basis at the interface-node
DOFs and the output points, the residual vectors that restore it, and the full
model's interface compliance.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from fxcb.arrays import FloatArray, IndexArray
from fxcb.constrain import Partition
from fxcb.pipeline.prechecks import residual_vectors_allowed
from fxcb.reduce import ReducedModel
from fxcb.reduce.residual import Completeness
from fxcb.spec import ComponentSpec
from fxcb.timing import Clock
from fxcb.vocabulary import NODE_DOFS, point_name

if TYPE_CHECKING:
    from fxcb.pipeline.types import ComponentModel, Coupled
    from fxcb.reduce.petsc import StaticSolver

__all__ = ["COMPLIANCE_WARNING", "StaticLoads", "complete_component", "condensed_responses",
           "inertia_fields", "inertia_loads", "interface_compliance", "reference_point",
           "static_loads"]

#: A reduced model whose static compliance at a load falls more than this below the
#: full one gets a warning (issue 12: "warn above 1 %").
COMPLIANCE_WARNING = 0.01


def _point_load_nodes(coupled: Coupled, points: FloatArray,
                      comm: Any) -> tuple[IndexArray, IndexArray, FloatArray]:
    """For each output point, the mesh node (DOF point of V) nearest to it: (global
    node index (p,), owning rank (p,), node position (p, gdim)), replicated.
    """
    from mpi4py import MPI

    space = coupled.assembled.operators.space
    imap = space.dofmap.index_map
    n_own = imap.size_local
    gdim = coupled.assembled.mesh_data.gdim
    xyz = space.tabulate_dof_coordinates()[:n_own, :gdim]
    idx = np.zeros(len(points), dtype=np.int64)
    owner = np.zeros(len(points), dtype=np.int64)
    where = np.zeros((len(points), gdim))
    for j, p in enumerate(points):
        d = np.linalg.norm(xyz - p, axis=1) if n_own else np.array([np.inf])
        i = int(np.argmin(d))
        best = comm.allreduce((float(d[i]), comm.rank), op=MPI.MINLOC)
        owner[j] = best[1]
        payload = (int(imap.local_range[0] + i), xyz[i].copy()) if comm.rank == best[1] else None
        idx[j], where[j] = comm.bcast(payload, root=int(best[1]))
    return idx, owner, where


def _unit_loads(coupled: Coupled, spec: ComponentSpec, comm: Any) -> tuple[FloatArray,
                                                                          tuple[str, ...],
                                                                          FloatArray]:
    """The unit loads of the completeness check, local rows of the coupled space:
    one per free interface-node DOF, one per direction at the node nearest each
    output point (mapped through Tᵀ) and the inertia loads (:func:`inertia_loads`);
    with their labels and the loaded nodes.
    """
    from fxcb.la_petsc import matmul_transpose

    k_hat, t_mat = coupled.k_hat, coupled.t_mat
    lo, hi = k_hat.getOwnershipRange()
    gdim = coupled.assembled.mesh_data.gdim
    if_idx, if_labels = coupled.coupling.interface_dofs()
    fixed = set(coupled.reference.fixed) if coupled.reference is not None else set()
    cols = [(int(i), lab) for i, lab in zip(if_idx, if_labels, strict=True)
            if int(i) not in fixed]
    f_if = np.zeros((hi - lo, len(cols)))
    for j, (i, _lab) in enumerate(cols):
        if lo <= i < hi:
            f_if[i - lo, j] = 1.0
    pts = np.asarray(spec.output.points, float).reshape(-1, gdim) if spec.output.points \
        else np.zeros((0, gdim))
    nodes, _owner, where = _point_load_nodes(coupled, pts, comm)
    f_lo, f_hi = t_mat.getOwnershipRange()
    f_pt = np.zeros((f_hi - f_lo, gdim * len(pts)))
    names = NODE_DOFS[gdim][:gdim]
    labels = [lab for _i, lab in cols]
    for j, node in enumerate(nodes):
        for d in range(gdim):
            row = int(node) * gdim + d
            if f_lo <= row < f_hi:
                f_pt[row - f_lo, j * gdim + d] = 1.0
            labels.append(f"{point_name(j)}.{names[d]}")
    f = np.hstack([f_if, matmul_transpose(t_mat, f_pt)]) if pts.size else f_if
    f_in, in_labels = inertia_loads(coupled, spec)
    return np.hstack([f, f_in]), (*labels, *in_labels), where


def reference_point(coupled: Coupled) -> FloatArray:
    """The point the angular-acceleration loads turn about: the node of the first
    interface the reference conditions name (the body's reference frame origin), else
    that of the first interface, else the origin (gdim,) [length].
    """
    gdim = coupled.assembled.mesh_data.gdim
    ref = coupled.reference
    names = [lab.split(".", 1)[0] for lab in (ref.labels if ref is not None else ())]
    for name in [*names, *(i.name for i in coupled.interfaces)]:
        for info in coupled.interfaces:
            if info.name == name:
                return np.asarray(info.position, float).reshape(gdim)
    return np.zeros(gdim)


def inertia_fields(xyz: FloatArray, origin: FloatArray,
                   centrifugal: bool) -> tuple[FloatArray, tuple[str, ...]]:
    """The body-force fields per unit mass of the inertia loads at nodes ``xyz``.

    A rigid body accelerating with a (translation) and α (angular acceleration about
    ``origin`` = c) has the acceleration field r(x) = a + α × (x − c); the d'Alembert
    load of a unit component is the body force ρ r_k(x), so the load vector is
    f_k = M r_k (the consistent mass times the rigid motion).  A rotating body
    (``centrifugal``) also carries b(x) = B x with B = |ω|² I − ω ωᵀ symmetric: its
    unit fields b = E_ab x (:func:`fxcb.modelio.prestress.unit_load`) span every
    centrifugal field together with the translations.

    Args:
        xyz: (n, gdim) node coordinates [length].
        origin: (gdim,) the point c of the angular accelerations [length].
        centrifugal: add the gdim(gdim+1)/2 unit centrifugal fields.

    Returns:
        (n, gdim, p) the fields [per m/s², rad/s² or (rad/s)²], and their labels
        ('inertia.ux' … 'inertia.rz', 'centrifugal.xx', 'centrifugal.xy', …): p = 6
        (3D) or 3 (2D), plus 6 or 3 with ``centrifugal``.
    """
    from fxcb.modelio.prestress import unit_loads as body_states

    xyz = np.asarray(xyz, float)
    n, gdim = xyz.shape
    rel = xyz - np.asarray(origin, float).reshape(gdim)
    names = NODE_DOFS[gdim]
    fields: list[FloatArray] = []
    labels: list[str] = []
    for d in range(gdim):
        e = np.zeros((n, gdim))
        e[:, d] = 1.0
        fields.append(e)
        labels.append(f"inertia.{names[d]}")
    axes = range(3) if gdim == 3 else (2,)
    for a in axes:
        if gdim == 3:
            w = np.zeros(3)
            w[a] = 1.0
            fields.append(np.cross(w, rel))
        else:
            fields.append(np.column_stack([-rel[:, 1], rel[:, 0]]))
        labels.append(f"inertia.{names[gdim + (a if gdim == 3 else 0)]}")
    if centrifugal:
        for key, e_mat, _c in body_states(gdim):
            if key.startswith("rotation_"):
                fields.append(xyz @ e_mat.T)
                labels.append("centrifugal." + key.split("_", 1)[1])
    return np.stack(fields, axis=-1), tuple(labels)


def inertia_loads(coupled: Coupled, spec: ComponentSpec) -> tuple[FloatArray, tuple[str, ...]]:
    """The inertia loads of the completeness check in K̂'s layout: F̂ = Tᵀ M R with R
    the fields of :func:`inertia_fields` at the owned nodes (rigid-body accelerations
    about :func:`reference_point`; the centrifugal fields when the spec asks for the
    prestress states, i.e. the part rotates).  Local rows (n_local, p) [N per unit
    field]; collective.
    """
    from fxcb.la_petsc import matmul, matmul_transpose

    ops = coupled.assembled.operators
    space = ops.space
    gdim = coupled.assembled.mesh_data.gdim
    n_own = space.dofmap.index_map.size_local
    xyz = space.tabulate_dof_coordinates()[:n_own, :gdim]
    fields, labels = inertia_fields(xyz, reference_point(coupled), spec.output.prestress)
    local = fields.reshape(n_own * gdim, -1)
    return matmul_transpose(coupled.t_mat, matmul(ops.mass, local)), labels


@dataclass(frozen=True)
class StaticLoads:
    """The unit loads of the static completeness check.

    Attributes:
        f: (n_local, p) local rows of K̂'s layout, one column per load [N, or N·m for a
            unit moment at a rotation DOF].
        labels: (p,) one name per load ('big.rz', 'point0.ux', …; :func:`fxcb.vocabulary.point_name`).
        where: (n_points, gdim) the mesh node each output point is loaded at [m].
    """

    f: FloatArray
    labels: tuple[str, ...]
    where: FloatArray


def static_loads(coupled: Coupled, spec: ComponentSpec, comm: Any) -> StaticLoads:
    """The completeness loads of ``coupled``: one unit load per free interface-node DOF
    and one per direction at the node nearest each output point (collective).
    """
    return StaticLoads(*_unit_loads(coupled, spec, comm))


def condensed_responses(coupled: Coupled, loads: StaticLoads, comm: Any
                        ) -> Callable[[StaticSolver], FloatArray | None]:
    """The :attr:`fxcb.reduce.petsc.PetscBackend.on_static` of an improved-cb-2
    reduction: given its K_ii solver (K, partition, factor or KSP, Φ_c), the static
    responses X = K̂_ff⁻¹ F to ``loads`` on the local kept rows (n_kept_local × p), by
    static condensation with one refinement step (:func:`_refined_condensed_solve`);
    None when the reduced K is neither K̂_ff nor K̂ with the constrained DOFs in
    neither set (the completeness stage then factorises K̂_ff).  Collective.
    """
    from fxcb.la_petsc import allsum

    assert coupled.reference is not None
    k_hat, f = coupled.k_hat, loads.f
    kept = coupled.reference.basis().kept
    lo, hi = k_hat.getOwnershipRange()
    rows = kept[(kept >= lo) & (kept < hi)] - lo

    def gram(a: FloatArray, b: FloatArray) -> FloatArray:
        return allsum(comm, np.ascontiguousarray(a.T @ b))

    def respond(cb: StaticSolver) -> FloatArray | None:
        n_cb = cb[0].getSize()[0]
        if n_cb == kept.size:               # the reduction ran on K̂_ff
            return _refined_condensed_solve(cb, f[rows], gram, np.arange(rows.size))
        if n_cb == k_hat.getSize()[0] and \
                cb[1].interior.size + cb[1].boundary.size == kept.size:
            # the reduction ran on K̂ itself, the constrained DOFs in neither set: the
            # same condensation, with zero load (and response) on the constrained rows
            f_kept = np.zeros_like(f)
            f_kept[rows] = f[rows]
            return cast(FloatArray | None, _refined_condensed_solve(cb, f_kept, gram, rows)[rows])
        return None

    return respond


def direct_responses(coupled: Coupled, loads: StaticLoads
                     ) -> Callable[[tuple[Any, Any]], FloatArray | None]:
    """The :attr:`fxcb.reduce.petsc.PetscBackend.on_factor` of a normal-mode reduction:
    given (K, the KSP holding a factorisation of K) while the eigen solve's factor
    lives, the static responses X = K̂_ff⁻¹ F to ``loads`` on the local kept rows
    (n_kept_local × p), one blocked solve; None when K is not K̂_ff (the completeness
    stage then factorises K̂_ff itself).  Collective.
    """
    from fxcb.la_petsc import factor_solve

    assert coupled.reference is not None
    f = loads.f
    kept = coupled.reference.basis().kept
    lo, hi = coupled.k_hat.getOwnershipRange()
    rows = kept[(kept >= lo) & (kept < hi)] - lo

    def respond(held: tuple[Any, Any]) -> FloatArray | None:
        k, ksp = held
        if k.getSize()[0] != kept.size:
            return None
        return factor_solve(ksp, f[rows])

    return respond


def complete_component(coupled: Coupled, model: ReducedModel, spec: ComponentSpec, comm: Any,
                       say: Callable[[str], None] = lambda _m: None, backend: Any = None,
                       loads: StaticLoads | None = None
                       ) -> tuple[ReducedModel, Completeness | None, dict[str, float]]:
    """Stage residual: static completeness of the reduced basis and, when the spec
    asks (:attr:`fxcb.spec.ComponentSpec.residual_vectors`), residual vectors.

    Not split: the stage's steps (unit-load responses, the report, residual vectors, re-
    verification of the augmented basis) share one factorisation and one partition; the
    steps are each a call.

    For unit loads F at the free interface-node DOFs and at the nodes nearest the output
    points, the static responses X = K̂_ff⁻¹ F (supports: the reference conditions) are
    solved on the PETSc backend, distributed, all columns in one blocked solve.  For
    improved-cb-2 the reduction's own K_ii solver serves: ``backend``, the one that
    reduced the model, solved ``loads`` with it while it lived
    (:func:`condensed_responses`, its :attr:`~fxcb.reduce.petsc.PetscBackend.on_static`;
    its factorisation, or on the iterative path its CG + GAMG; for normal-modes the
    eigen solve's factor of K̂_ff, :func:`direct_responses`): with
    Φ_c = −K_ii⁻¹K_ib and S = K_bb + K_bi Φ_c (the condensed boundary stiffness),
    x_b = S⁻¹(f_b + Φ_cᵀ f_i) and x_i = K_ii⁻¹ f_i + Φ_c x_b (static condensation,
    exact); otherwise one MUMPS factorisation of the constrained K̂_ff (iterative path:
    CG + GAMG on K̂_ff).  The full compliance is C = diag FᵀX, the reduced
    one C̄ = diag (ΦᵀF)ᵀ(ΦᵀK̂Φ)⁻¹(ΦᵀF).  Residual vectors (:mod:`fxcb.reduce.residual`)
    are X made M-orthogonal to Φ; the augmented basis [Φ R] is re-diagonalised
    (Rayleigh–Ritz, checked like every eigen solve) and replaces Φ, so the model stays
    orthogonal (stiffness diag ω², mass I) and C̄ = C at every load.

    Free-free bases (mean-axis, and cb / cb-orthogonal, which do not impose the
    reference conditions) have no supports (K̂ is singular): no completeness, and
    residual vectors are refused when asked for explicitly.  Residual vectors need an orthogonal
    method (cb and improved-cb-1 keep physical boundary coordinates).
    """
    from mpi4py import MPI

    from fxcb.la_petsc import allsum, destroy, factor_solve, matmul
    from fxcb.reduce.petsc import PetscBackend
    from fxcb.reduce.residual import from_responses, rayleigh_ritz, reduced_compliance
    from fxcb.reduce.verify import check_modes

    explicit = spec.reduction.residual_vectors
    want = spec.residual_vectors
    if explicit:
        residual_vectors_allowed(model.method, model.reference is None)
    if model.reference is None or coupled.reference is None:
        return model, None, {}
    if want and not model.method.orthogonal:
        want = False
    say("residual vectors" if want else "static completeness")
    clock = Clock()
    k_hat, m_hat = coupled.k_hat, coupled.m_hat
    mpicomm = comm

    def gram(a: FloatArray, b: FloatArray) -> FloatArray:
        return allsum(mpicomm, np.ascontiguousarray(a.T @ b))

    def kmul(x: FloatArray) -> FloatArray:
        return matmul(k_hat, x)

    def mmul(x: FloatArray) -> FloatArray:
        return matmul(m_hat, x)

    with clock.stage("residual"):
        if loads is None:
            loads = static_loads(coupled, spec, comm)
        f, labels, where = loads.f, loads.labels, loads.where
        x_n = getattr(backend, "static_responses", None) if backend is not None else None
        if model.method.value not in ("improved-cb-2", "normal-modes"):
            x_n = None
        backend = backend or PetscBackend(model.solver_used(spec.reduction.solver), comm=comm)
        basis = coupled.reference.basis()
        lo, hi = k_hat.getOwnershipRange()
        kept = basis.kept
        rows = kept[(kept >= lo) & (kept < hi)] - lo
        # the reduction's answer, if it gave one on every process (a collective choice)
        ok = x_n is not None and x_n.shape == (rows.size, f.shape[1])
        if not mpicomm.allreduce(int(ok), op=MPI.MIN):
            k_ff = backend.project(k_hat, basis)
            ksp = backend.factorize(k_ff, prefix="fxcb_static_")
            x_n = factor_solve(ksp, f[rows])
            destroy(ksp)    # k_ff may be shared (reuse_factorisations): not destroyed here
        x = backend.expand(basis, x_n, k_hat)
        full = np.einsum("ii->i", gram(f, x)).copy()
        phi = model.transform
        before = reduced_compliance(phi, kmul, f, gram)
        n_res = 0
        if want:
            res = from_responses(x, phi, kmul, mmul, gram)
            n_res = res.vectors.shape[1]
            b = np.hstack([phi, res.vectors])
            y, lam, kb, mb = rayleigh_ritz(b, kmul, mmul, gram)
            check = check_modes(kb, mb, y, lam, "residual-augmented")
            psi = b @ y
            r = lam.size
            model = replace(model, transform=psi, modes=psi, omega2=lam,
                            stiffness=np.diag(lam), mass=np.eye(r),
                            coordinate_labels=_augmented_labels(r, n_res),
                            checks=(*model.checks, check))
        reduced = reduced_compliance(model.transform, kmul, f, gram) if n_res else before
    comp = Completeness(labels=labels, full=full, reduced=reduced, before=before,
                        residual_vectors=n_res, point_nodes=where)
    return model, comp, dict(clock.t)


def _augmented_labels(r: int, n_res: int) -> tuple[str, ...]:
    """Coordinate names of a residual-augmented basis of r coordinates, ascending ω²:
    'mode 1' … for the modes, 'residual 1' … for the top ``n_res`` (static corrections,
    whose ω² are Rayleigh quotients, not natural frequencies).
    """
    n_modes = r - n_res
    return (tuple(f"mode {j + 1}" for j in range(n_modes))
            + tuple(f"residual {k + 1}" for k in range(n_res)))


def _refined_condensed_solve(cb: tuple[Any, Partition, Any, FloatArray], f: FloatArray,
                             gram: Callable[[FloatArray, FloatArray], FloatArray],
                             rows: IndexArray) -> FloatArray:
    """:func:`_condensed_solve` with one step of iterative refinement,
    x = x₀ + K⁻¹(f − K x₀) on the local ``rows`` of the unconstrained DOFs: the dense
    condensed system S amplifies round-off by its condition (~1e-9 relative seen on
    the 2D rod), the refinement brings it back to that of the factorisation.
    """
    from fxcb.la_petsc import matmul

    x = _condensed_solve(cb, f, gram)
    r = np.zeros_like(f)
    r[rows] = (f - matmul(cb[0], x))[rows]
    return x + _condensed_solve(cb, r, gram)


def _condensed_solve(cb: tuple[Any, Partition, Any, FloatArray], f: FloatArray,
                     gram: Callable[[FloatArray, FloatArray], FloatArray]) -> FloatArray:
    """K⁻¹ F by static condensation on a CB factorisation (K, partition, KSP of K_ii,
    Φ_c): local rows of K in, local rows out (:func:`complete_component`).
    """
    from fxcb.la_petsc import factor_solve, matmul

    k, part, ksp, static = cb
    lo, hi = k.getOwnershipRange()
    imask = (part.interior >= lo) & (part.interior < hi)
    i_rows = part.interior[imask] - lo
    bmask = (part.boundary >= lo) & (part.boundary < hi)
    b_rows = part.boundary[bmask] - lo
    nb = part.n_boundary
    phi_cb = np.zeros((hi - lo, nb))                    # [I_b; Φ_c] (Eq. 24, static part)
    phi_cb[b_rows, np.flatnonzero(bmask)] = 1.0
    phi_cb[i_rows] = static
    y = np.zeros_like(f)
    y[i_rows] = factor_solve(ksp, f[i_rows])            # K_ii⁻¹ f_i
    g = gram(phi_cb, f)                                 # f_b + Φ_cᵀ f_i
    s = gram(phi_cb, matmul(k, phi_cb))                 # K_bb + K_bi Φ_c
    return phi_cb @ np.linalg.solve(0.5 * (s + s.T), g) + y



def interface_compliance(cm: ComponentModel) -> FloatArray | None:
    """Static compliance of the coupled model at each interface-node DOF under the
    reference conditions: u_i / f_i for a unit load at DOF i, (K̂_kk⁻¹)_ii with the
    reference-held DOFs removed (0 at those).  Not the reduced model's: a truncated
    basis (``reduction.modes``) loses static completeness, the full model does not.

    Returns:
        (n_if·nd,) in ``interface_dofs`` order [length/force for translations,
        rad/(force·length) for rotations], or None for a mean-axis (free-free) model.
        Collective.
    """
    from fxcb.la_petsc import restricted_inverse_diagonal

    coupled = cm.coupled
    if coupled.reference is None:
        return None
    kept = np.asarray(coupled.reference.basis().kept, dtype=np.int64)
    idx, _ = coupled.coupling.interface_dofs()
    free = np.isin(idx, kept)
    out = np.zeros(idx.size)
    out[free] = restricted_inverse_diagonal(coupled.k_hat, kept, idx[free],
                                            cm.reduced.solver_used(cm.spec.reduction.solver))
    return out
