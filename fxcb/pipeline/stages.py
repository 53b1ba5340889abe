"""The stages of the component pipeline, each a function of the results before it
(:mod:`fxcb.pipeline.types`): ``mesh`` and ``assemble`` (:func:`assemble_component`),
``interfaces`` (:func:`couple_component`), ``zones`` (:func:`zone_stage`), ``reduce``
(:func:`reduce_component`), ``outputs`` (:func:`finish_component`) and ``prestress``
(:func:`prestress_component`); the orchestration that runs them in order is
:func:`fxcb.pipeline.component.build_component`.
"""
from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from fxcb import timing
from fxcb.arrays import FloatArray, IndexArray
from fxcb.constrain import Partition, ReferenceConditions
from fxcb.constrain.interfaces import (
    Coupling,
    InterfaceSurface,
    couple,
    coupled_rigid_motions,
    nodal_reference,
)
from fxcb.pipeline.prechecks import (
    add_groups,
    check_at_inside,
    cuts_and_groups,
    file_faces,
    refinements,
)
from fxcb.pipeline.types import (
    Assembled,
    ComponentModel,
    Coupled,
    InterfaceInfo,
    material_of,
    without_rigid_modes,
)
from fxcb.pipeline.zones import ZoneNodes, resolve_zones
from fxcb.reduce import ReducedModel, reduce
from fxcb.spec import ComponentSpec
from fxcb.timing import Clock
from fxcb.vocabulary import ITERATIVE, NODE_DOFS, RIGID_MOTIONS

#: How often each optional stage has run in this process (``prestress``), so that a
#: caller or a test can see that a stage nobody asked for was skipped.
STAGE_RUNS: Counter[str] = Counter()


def assemble_component(spec: ComponentSpec, comm: Any,
                       say: Callable[[str], None] = lambda _m: None) -> Assembled:
    """Stages mesh and assemble: gmsh geometry → DOLFINx mesh → K, M (PETSc)."""
    import geometry
    from fxcb.assemble.elasticity import assemble
    from fxcb.assemble.mesh import bounding_box, from_gmsh
    from geometry.params import spec_params

    clock = Clock()
    cuts, _ = cuts_and_groups(spec)
    from geometry.parameters import onelab_values

    params = spec_params(spec.geometry.kind, spec.geometry.as_dict(), spec.units.system)
    mesh_spec = spec.meshed[0]
    faces = file_faces(spec)
    refine = refinements(spec)

    def build() -> Any:
        # gmsh meshes in a child process (geometry.confine): a file in the confined one
        # of the file reader, fxcb's own kinds in one of their own; this process waits
        # in Python, so a signal ends the run at once (the child is killed)
        if spec.geometry.kind != "file":
            from geometry.confine import build as build_in_child

            return build_in_child(spec.geometry.kind, params, mesh_spec.size,
                                  mesh_spec.order, cuts, {}, refine)
        path = Path(str(params.get("path", "")))
        with onelab_values(path, dict(faces.parameters)):
            result = geometry.build(spec.geometry.kind, params, mesh_spec.size,
                                    mesh_spec.order, cuts, refine)
        return add_groups(result, faces.new_groups)

    say("mesh")
    with clock.stage("mesh"):
        md = from_gmsh(build, comm)
    gdim = md.gdim
    lo, hi = bounding_box(md.mesh, comm)
    check_at_inside(spec, lo, hi, gdim)
    check_points_inside(spec, md.mesh, gdim)
    thickness = 1.0
    if gdim == 2:
        if "thickness" not in md.geometry.parameters:
            raise ValueError("geometry.thickness: a 2D (plane-stress) body needs its thickness")
        thickness = float(md.geometry.parameters["thickness"])
    say("assemble")
    with clock.stage("assemble"):
        mat = material_of(spec)
        ops = assemble(md.mesh, mat, mesh_spec.order, thickness=thickness)
    return Assembled(md, ops, thickness, dict(clock.t))

def check_points_inside(spec: ComponentSpec, mesh: Any, gdim: int) -> None:
    """Refuse, right after meshing and before any solve, an output point that no cell
    of the mesh contains (a bounding box, the spec-level check, cannot see a hole or a
    re-entrant corner of a file part).

    Raises:
        ValueError: naming ``output.points[j]``.
    """
    from fxcb.assemble.surfaces import locate_in_mesh

    if not spec.output.points:
        return
    pts = np.asarray(spec.output.points, float).reshape(-1, gdim)
    for j, (owner, _cell) in enumerate(locate_in_mesh(mesh, pts)):
        if owner < 0:
            raise ValueError(f"output.points[{j}]: point {tuple(pts[j])} lies outside the "
                             "mesh of the body")

def couple_component(assembled: Assembled, spec: ComponentSpec,
                     say: Callable[[str], None] = lambda _m: None) -> Coupled:
    """Stage interfaces: surfaces → interface nodes → T → K̂ = Tᵀ K T, M̂ = Tᵀ M T, and
    the nodal reference conditions on the coupled coordinates.
    """
    from fxcb.assemble.surfaces import surface_centroid, surface_nodes, surface_weights
    from fxcb.constrain.petsc import couple_operators, preconditioning_stiffness

    clock = Clock()
    md, ops = assembled.mesh_data, assembled.operators
    gdim = md.gdim
    _, group_of = cuts_and_groups(spec)
    space = ops.space
    n_full = ops.stiffness.getSize()[0]
    say("interfaces")
    with clock.stage("interfaces"):
        surfaces, infos = [], []
        chosen = dict(file_faces(spec).surfaces)
        for iface in spec.interfaces:
            names = chosen.get(iface.name) or (group_of[iface.name],)
            group = "+".join(names)
            parts = []
            for name in names:
                try:
                    tag = md.facet_tag(name)
                except ValueError as exc:
                    key = "group" if iface.group is not None else \
                        "at" if iface.at is not None else "cylinder/nearest"
                    raise ValueError(f"interfaces.{iface.name}.{key}: {exc}") from None
                parts.append((*surface_nodes(space, md.facet_tags, tag),
                              *surface_centroid(md.mesh, md.facet_tags, tag)))
            nodes, xyz, centroid, area = _union(parts)
            pos = np.asarray(iface.node, float) if iface.node is not None else centroid
            weights = surface_weights(space, md.facet_tags, tag, nodes)
            surfaces.append(InterfaceSurface(iface.name, iface.coupling, nodes, xyz, pos,
                                             weights))
            infos.append(InterfaceInfo(iface.name, group, iface.coupling, pos, int(nodes.size),
                                       area, tuple(f"{iface.name}.{c}" for c in NODE_DOFS[gdim])))
        coupling = couple(n_full, gdim, surfaces)
        k_hat, m_hat, t_mat = couple_operators(ops.stiffness, ops.mass, coupling)
        k_precond = preconditioning_stiffness(ops.stiffness, coupling) \
            if spec.reduction.solver == ITERATIVE else None
    if_idx, if_labels = coupling.interface_dofs()
    partition = Partition.from_boundary(coupling.n_reduced, if_idx, if_labels)
    infos_t = tuple(infos)
    reference = nodal_conditions(coupling, infos_t, spec)
    rigid = _rigid_motions(coupling, space, k_hat, ops.stiffness, md.mesh.comm)
    return Coupled(assembled, coupling, infos_t, k_hat, m_hat, t_mat, partition, reference,
                   dict(clock.t), rigid, k_precond)

def _rigid_motions(coupling: Coupling, space: Any, k_hat: Any, k_full: Any,
                   comm: Any) -> FloatArray:
    """Local rows of R̂ (:func:`fxcb.constrain.interfaces.coupled_rigid_motions`) in
    the coupled operators' row layout: the kept full DOFs this process owns, ascending,
    then (last process) the interface-node DOFs; rotations about the centre of the
    body's bounding box.
    """
    gdim = coupling.gdim
    lo, hi = k_full.getOwnershipRange()
    kept = coupling.kept[(coupling.kept >= lo) & (coupling.kept < hi)]
    x = space.tabulate_dof_coordinates()[:, :gdim]
    n_own = space.dofmap.index_map.size_local
    own = x[:n_own]
    big = np.finfo(float).max
    box_lo = np.min(comm.allgather(own.min(axis=0) if n_own else np.full(gdim, big)), axis=0)
    box_hi = np.max(comm.allgather(own.max(axis=0) if n_own else np.full(gdim, -big)), axis=0)
    local = kept - lo
    rigid = coupled_rigid_motions(coupling, own[local // gdim], local % gdim,
                                  comm.rank == comm.size - 1, 0.5 * (box_lo + box_hi))
    n_rows = k_hat.getLocalSize()[0]
    if rigid.shape[0] != n_rows:
        raise RuntimeError(f"internal: {rigid.shape[0]} rigid-motion rows for {n_rows} "
                           "coupled rows")
    return rigid

def _union(parts: list[tuple[IndexArray, FloatArray, FloatArray, float]]
           ) -> tuple[IndexArray, FloatArray, FloatArray, float]:
    """One surface of several facet groups: nodes (sorted, unique), their coordinates,
    the area-weighted centroid and the total area.
    """
    if len(parts) == 1:
        return parts[0]
    nodes = np.concatenate([p[0] for p in parts])
    xyz = np.vstack([p[1] for p in parts])
    nodes, first = np.unique(nodes, return_index=True)
    area = float(sum(p[3] for p in parts))
    centroid = sum(p[2] * p[3] for p in parts) / area
    return nodes, xyz[first], np.asarray(centroid), area

def nodal_conditions(coupling: Coupling, interfaces: tuple[InterfaceInfo, ...],
                     spec: ComponentSpec) -> ReferenceConditions | None:
    """The spec's nodal reference conditions on the coupled coordinates (None for
    mean-axis and for none, ``conditions = []``); an error names any rigid motion they
    leave free.
    """
    if not spec.reference.supported:
        return None
    return nodal_reference(coupling, {i.name: i.position for i in interfaces},
                           spec.reference.conditions)

def reduce_component(coupled: Coupled, spec: ComponentSpec, comm: Any,
                     say: Callable[[str], None] = lambda _m: None,
                     backend: Any = None) -> tuple[ReducedModel, dict[str, float]]:
    """Stage reduce: the spec's method on (K̂, M̂) with the PETSc/SLEPc backend (a new
    :class:`fxcb.reduce.petsc.PetscBackend` unless given); returns the model and the
    timings of its sub-stages.
    """
    from fxcb.reduce.petsc import PetscBackend

    method = spec.reduction.method
    gdim = coupled.assembled.mesh_data.gdim
    n_modes = spec.reduction.retained_modes
    drop_rigid = spec.reference.mean_axis and not method.keeps_rigid_modes
    if n_modes is not None and drop_rigid:
        n_modes += RIGID_MOTIONS[gdim]
    backend = backend or PetscBackend(spec.reduction.solver, comm=comm,
                                      eigensolver=spec.reduction.eigensolver)
    if coupled.k_precond is not None:
        backend.precondition_with(coupled.k_hat, coupled.k_precond)
    say(f"reduce ({method.value})")
    clock = Clock()
    with clock.stage("reduce"), timing.collect() as inner:
        model = reduce(coupled.k_hat, coupled.m_hat, method, partition=coupled.partition,
                       reference=coupled.reference, n_fixed=spec.reduction.fixed_interface_modes,
                       n_modes=n_modes, backend=backend, rigid=coupled.rigid)
    if drop_rigid:
        model = without_rigid_modes(model)
    return model, {**clock.t, **inner}

def finish_component(coupled: Coupled, model: ReducedModel, spec: ComponentSpec, comm: Any,
                     timings: dict[str, float],
                     say: Callable[[str], None] = lambda _m: None) -> ComponentModel:
    """Stage outputs: full mode shapes, interface and point bases, inertia invariants."""
    from fxcb.assemble.inertia import invariants
    from fxcb.assemble.surfaces import locate_points, point_values
    from fxcb.la_petsc import matmul

    md, ops = coupled.assembled.mesh_data, coupled.assembled.operators
    gdim, space = md.gdim, ops.space
    clock = Clock()
    say("outputs")
    with clock.stage("outputs"):
        full_local = matmul(coupled.t_mat, model.transform)
        if_idx, _ = coupled.coupling.interface_dofs()
        last = comm.size - 1
        q_lo = coupled.k_hat.getOwnershipRange()[0]
        rows = model.transform[if_idx - q_lo] if comm.rank == last else None
        interface_modes = comm.bcast(rows, root=last)
        pts = np.asarray(spec.output.points, float).reshape(-1, gdim) if spec.output.points \
            else np.zeros((0, gdim))
        located = locate_points(space, pts) if pts.size else []
        for j, (owner, _cell) in enumerate(located):
            if owner < 0:
                raise ValueError(f"output.points[{j}]: point {tuple(pts[j])} lies outside the body")
        point_modes = point_values(space, full_local, pts, located) if pts.size \
            else np.zeros((0, gdim, model.size))
        inv = invariants(space, ops.mass, full_local)
    n_rigid = model.rigid_modes
    return ComponentModel(
        spec=spec, gdim=gdim, order=spec.meshed[0].order, reduced=model, coupling=coupled.coupling,
        interfaces=coupled.interfaces, interface_modes=interface_modes, points=pts,
        point_modes=point_modes, invariants=inv, full_dofs=int(coupled.coupling.n_full),
        coupled_dofs=int(coupled.coupling.n_reduced), mesh_statistics=md.statistics(),
        timings_s={**timings, **clock.t}, rigid_modes=n_rigid, coupled=coupled,
        full_modes=full_local,
    )

def prestress_component(cm: ComponentModel,
                        say: Callable[[str], None] = lambda _m: None) -> ComponentModel:
    """Stage prestress: K̄_G of the unit body-force states of
    :func:`fxcb.modelio.prestress.unit_loads`, solved with the reference conditions as
    supports (collective; nothing for a mean-axis model, whose static problem has no
    supports).
    """
    from fxcb.assemble.prestress import prestress_stiffness
    from fxcb.modelio.prestress import unit_loads

    coupled = cm.coupled
    if coupled.reference is None:
        return cm
    say("prestress")
    STAGE_RUNS["prestress"] += 1
    clock = Clock()
    with clock.stage("prestress"):
        states = prestress_stiffness(
            cm.space, material_of(cm.spec), coupled.assembled.thickness, coupled.k_hat,
            coupled.t_mat, coupled.reference.basis().kept, cm.full_modes,
            unit_loads(cm.gdim), cm.reduced.solver_used(cm.spec.reduction.solver),
            rigid=coupled.rigid, k_precond=coupled.k_precond)
    return replace(cm, prestress=states, timings_s={**cm.timings_s, **clock.t})

def zone_stage(coupled: Coupled, spec: ComponentSpec, say: Callable[[str], None],
               timings: dict[str, float]) -> ZoneNodes:
    """Stage zones (only when the spec has ``[zones]``): each zone's node set on the
    mesh (:func:`fxcb.pipeline.zones.resolve_zones`), its time added to ``timings``.
    Collective; run before the reduction, so that a bad zone fails at once.
    """
    if not spec.zones:
        return ()
    say("zones")
    clock = Clock()
    with clock.stage("zones"):
        zones = resolve_zones(spec, coupled.assembled.mesh_data,
                              coupled.assembled.operators.space)
    timings.update(clock.t)
    return zones

def without_full_stiffness(coupled: Coupled) -> Coupled:
    """A copy of ``coupled`` whose assembled operators no longer hold the full K
    (``operators.stiffness`` None): after the coupling only K̂ = Tᵀ K T is used, and K
    (n_full × n_full, as many entries as K̂) is freed once no other reference holds it.
    The full M stays (the inertia invariants need it).
    """
    ops = coupled.assembled.operators
    assembled = replace(coupled.assembled, operators=replace(ops, stiffness=None))
    return replace(coupled, assembled=assembled)
