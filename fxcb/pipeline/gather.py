"""The gather of a component model into its stored form, :class:`FlexibleBody`:
replicated, in a partition-independent order, with the provenance of the run.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any, cast

import numpy as np

from fxcb.arrays import FloatArray, IndexArray
from fxcb.durability.stress import compliance, components, strain_components
from fxcb.modelio import SCHEMA_VERSION, UNITS, FlexibleBody
from fxcb.modelio.prestress import with_signs
from fxcb.spec import to_dict
from fxcb.vocabulary import MEAN_AXIS, Method

if TYPE_CHECKING:
    from fxcb.pipeline.matrix_component import MatrixComponent
    from fxcb.pipeline.types import ComponentModel
    from fxcb.reduce import ReducedModel
    from fxcb.spec import ComponentSpec

# Basix Lagrange node order → XDMF/VTK order (vertices, then edges (0,1), (1,2), …).
_XDMF_ORDER = {(2, 3): [0, 1, 2], (2, 6): [0, 1, 2, 5, 3, 4],
               (3, 4): [0, 1, 2, 3], (3, 10): [0, 1, 2, 3, 9, 6, 8, 7, 5, 4]}


def software_versions() -> dict[str, str]:
    """Versions of fxcb and the libraries it ran with (for provenance)."""
    import importlib

    out = {}
    for mod in ("fxcb", "dolfinx", "petsc4py", "slepc4py", "gmsh", "numpy", "scipy", "h5py",
                "mpi4py"):
        try:
            m = importlib.import_module(mod)
            out[mod] = str(getattr(m, "__version__", "?"))
        except ImportError:
            out[mod] = "absent"
    try:
        from petsc4py import PETSc
        from slepc4py import SLEPc

        out["PETSc"] = ".".join(map(str, PETSc.Sys.getVersion()))
        out["SLEPc"] = ".".join(map(str, SLEPc.Sys.getVersion()))
    except ImportError:
        pass
    return out


def stored_frequencies(cm: ComponentModel) -> FloatArray:
    """The frequencies stored and reported [Hz]: every one of the reduced problem, but
    for ``cb`` with ``reduction.modes`` given its rigid modes and the first ``modes``
    elastic ones (the CB basis keeps all its coordinates; ``modes`` says how many of
    its modes are wanted).
    """
    f = cm.reduced.frequencies_hz
    modes = cm.spec.reduction.modes
    if cm.reduced.method is Method.CB and modes is not None:
        return f[:cm.reduced.rigid_modes + modes]
    return f


def stored_damping(spec: ComponentSpec, modes: int) -> dict[str, Any]:
    """The spec's ``[damping]`` as the model file stores it (empty: none).

    Raises:
        ValueError: naming ``damping.modal_ratios`` when their count is not ``modes``.
    """
    d = spec.damping
    if d.kind == "modal":
        return {"kind": "modal", "modal_ratios": np.array(d.ratios(modes), float)}
    if d.kind == "rayleigh" and d.rayleigh is not None:
        return {"kind": "rayleigh", "rayleigh_alpha": float(d.rayleigh[0]),
                "rayleigh_beta": float(d.rayleigh[1])}
    return {}


def to_body(cm: ComponentModel) -> FlexibleBody | None:
    """Gather ``cm`` into the stored form (rank 0 returns it, the others None).

    Collective; it solves nothing: the prestress states are those of the
    ``prestress`` stage (:func:`fxcb.pipeline.component.prestress_component`), stored with the
    modes' signs.  Nodes are sorted by their coordinates (x, then y, then z), which does not depend
    on the partition; each orthogonal mode is signed so that its largest nodal
    component is positive.
    """
    space = cm.space
    mesh = space.mesh
    comm = mesh.comm
    gdim, tdim = cm.gdim, mesh.topology.dim
    imap = space.dofmap.index_map
    n_own = imap.size_local
    xyz = space.tabulate_dof_coordinates()[:n_own, :gdim]
    owned_global = np.arange(n_own, dtype=np.int64) + imap.local_range[0]
    n_cells = mesh.topology.index_map(tdim).size_local
    dofs_per_cell = space.dofmap.dof_layout.num_dofs
    cells_local = space.dofmap.list.array.reshape(-1, dofs_per_cell)[:n_cells]
    cells_global = np.asarray(imap.local_to_global(cells_local.ravel().astype(np.int32)),
                              dtype=np.int64).reshape(cells_local.shape)
    full = cm.full_modes
    stress = cm.stress_shapes
    groups = facet_group_nodes(cm)                      # collective
    parts = comm.gather((owned_global, xyz, full, cells_global, stress), root=0)
    if comm.rank != 0:
        return None
    glob = np.concatenate([p[0] for p in parts])
    xyz_all = np.vstack([p[1] for p in parts])
    r = cm.reduced.size
    basis_all = np.vstack([p[2].reshape(-1, gdim, r) for p in parts])
    order = _node_order(xyz_all)
    xyz_all, basis_all = xyz_all[order], basis_all[order]
    stress_all = np.vstack([p[4] for p in parts])[order] if stress is not None else None
    material = cm.spec.meshed[1]
    # ε_j = C⁻¹ σ_j node by node: the L2 projection of the element strains, as the
    # projection is the same for every component and C is constant (one material).
    strain_all = compliance(stress_all, material.youngs_modulus, material.poissons_ratio) \
        if stress_all is not None else None
    position = np.empty(glob.max() + 1 if glob.size else 0, dtype=np.int64)
    position[glob[order]] = np.arange(order.size)
    cells = position[np.vstack([p[3] for p in parts])][:, _XDMF_ORDER[(tdim, dofs_per_cell)]]
    ckey = np.sort(cells, axis=1)        # a partition-independent cell order
    cells = cells[np.lexsort(tuple(ckey[:, d] for d in reversed(range(ckey.shape[1]))))]
    sign = _mode_signs(cm.reduced, basis_all)
    precision = np.dtype(cm.spec.output.stress_precision)   # output.stress_precision
    where = {"mesh": cm.mesh_statistics,
             "element": {"family": "Lagrange", "order": cm.order,
                         "geometry_order": cm.mesh_statistics.get("geometry_order")}}
    return FlexibleBody(
        **_common(cm, sign, gdim, stored_frequencies(cm), comm.size, where),
        output_points=cm.points, point_basis=cm.point_modes * sign,
        node_coordinates=xyz_all, node_basis=basis_all * sign,
        cell_type="triangle" if tdim == 2 else "tetrahedron", cells=cells,
        geometric_stiffness=with_signs(dict(cm.prestress), sign),
        interface_surfaces={  # nodes: indices, weights: floats
            surf.name: {"nodes": position[surf.nodes], "weights": surf.node_weights()}
            for surf in cm.coupling.interfaces},
        stress_shapes=(stress_all * sign).astype(precision) if stress_all is not None else None,
        stress_components=components(gdim) if stress_all is not None else (),
        static_completeness=cm.completeness,
        strain_shapes=(strain_all * sign).astype(precision) if strain_all is not None else None,
        strain_components=strain_components(gdim) if strain_all is not None else (),
        material={"youngs_modulus": float(material.youngs_modulus),
                  "poissons_ratio": float(material.poissons_ratio)}
        if strain_all is not None else {},
        surface_groups={name: np.unique(position[nodes]) for name, nodes in groups.items()},
        zones={name: np.unique(position[nodes]) for name, nodes in cm.zones},
    )


def _node_order(xyz_all: FloatArray) -> FloatArray:
    """The stored node order of the gathered nodes (N, gdim): sorted by x, then y,
    then z.  Coordinates differ by round-off between partitions: sorted on a 1e-9 grid.
    """
    gdim = xyz_all.shape[1]
    extent = float(np.ptp(xyz_all, axis=0).max()) if xyz_all.size else 1.0
    keys = np.round(xyz_all / (1e-9 * (extent or 1.0))).astype(np.int64)
    return cast(FloatArray, np.lexsort(tuple(keys[:, d] for d in reversed(range(gdim)))))


def node_fields(cm: ComponentModel, fields: dict[str, FloatArray]
                ) -> dict[str, FloatArray] | None:
    """Nodal fields given on this process's owned nodes (each (n_own, …), V's local
    node order, e.g. the rows of ``full_modes`` reshaped per node) gathered in the
    stored node order of :func:`to_body`: rank 0 returns them, (N, …) each, the
    others None.  Collective.
    """
    space = cm.space
    comm = space.mesh.comm
    n_own = space.dofmap.index_map.size_local
    xyz = space.tabulate_dof_coordinates()[:n_own, :cm.gdim]
    names = sorted(fields)
    parts = comm.gather((xyz, [np.asarray(fields[k]) for k in names]), root=0)
    if comm.rank != 0:
        return None
    order = _node_order(np.vstack([p[0] for p in parts]))
    return {k: np.concatenate([p[1][i] for p in parts])[order] for i, k in enumerate(names)}


def facet_group_nodes(cm: ComponentModel) -> dict[str, IndexArray]:
    """Every facet physical group of the mesh (dimension gdim − 1: surfaces in 3D,
    curves in 2D, the builders' cut sections included) → the global node (block)
    indices of the displacement space on its facets, the same on every process
    (collective).
    """
    from fxcb.assemble.surfaces import surface_nodes

    md = cm.mesh_data
    fdim = cm.gdim - 1
    return {name: surface_nodes(cm.space, md.facet_tags, tag)[0]
            for name, (dim, tag) in sorted(md.groups.items()) if dim == fdim}


def matrices_to_body(mc: MatrixComponent) -> FlexibleBody:
    """The stored form of a matrix model's reduction (serial).

    The "nodes" are the grid points in the order of the nodes file (or GRID cards),
    with the translations of each grid in each mode; the output points are the grids
    of ``output.points`` (named ``grid<id>`` for scenes, their rows of the node
    basis exactly, as a grid's translations are DOFs of K); the file has no cells
    (``cell_type`` "none", ``cells`` of shape (0, 1)), hence no XDMF.  Orthogonal
    modes are signed as for a mesh (largest nodal translation positive).
    """
    r = mc.reduced.size
    basis = mc.node_basis
    sign = _mode_signs(mc.reduced, basis)
    matrices = mc.reduction.coupled.model
    grids = mc.spec.output.grids             # output points by grid id: their rows
    at = matrices.grid_index(np.array(grids, dtype=np.int64), "output.points") \
        if grids else np.zeros(0, dtype=np.int64)
    where = {"matrices": {"source": matrices.source, "grids": int(matrices.grid_ids.size),
                          "grid_ids": [int(i) for i in matrices.grid_ids]},
             "point_names": [f"grid{g}" for g in grids]}
    return FlexibleBody(
        **_common(mc, sign, 3, mc.reduced.frequencies_hz, 1, where),
        output_points=np.asarray(matrices.coordinates, float)[at].reshape(-1, 3),
        point_basis=(basis * sign)[at].reshape(-1, 3, r),
        node_coordinates=np.asarray(matrices.coordinates, float), node_basis=basis * sign,
        cell_type="none", cells=np.zeros((0, 1), dtype=np.int64),
    )


def _mode_signs(model: ReducedModel, basis: FloatArray) -> FloatArray:
    """(r,) ±1: each orthogonal mode signed so that its largest nodal component in
    ``basis`` (n, d, r) is positive; all 1 for a basis of physical coordinates.
    """
    r = model.size
    sign = np.ones(r)
    if model.method.orthogonal and r:
        flat = basis.reshape(-1, r)
        sign = np.sign(flat[np.argmax(np.abs(flat), axis=0), np.arange(r)])
        sign[sign == 0] = 1.0
    return sign


def eigensolver_note(spec: ComponentSpec) -> str:
    """How the eigen problems of ``spec``'s reduction are solved (for provenance)."""
    if spec.reduction.eigensolver == "block":
        fixed = ("block shift-invert Krylov-Schur on blocked MUMPS solves (SLEPc "
                 "Krylov-Schur for small interiors)")
    else:
        fixed = "SLEPc Krylov-Schur, shift-and-invert (sigma = 0)"
    return (f"fixed-interface: {fixed}; other eigen problems: SLEPc Krylov-Schur, "
            "shift-and-invert (-lambda_e/100 free-free)")


def _common(cm: ComponentModel | MatrixComponent, sign: FloatArray, gdim: int,
            frequencies_hz: FloatArray, processes: int,
            where: dict[str, Any]) -> dict[str, Any]:
    """The fields of the stored form that a mesh model and a matrix model share: the
    reduced matrices, interfaces, inertia invariants and verification with the modes'
    ``sign``, damping, and the provenance (``where``: what the model came from).
    """
    model = cm.reduced
    r = model.size
    s_mat = np.diag(sign)
    inv = cm.invariants
    spec = cm.spec
    return dict(
        schema_version=SCHEMA_VERSION, name=spec.name, method=model.method.value,
        units=dict(UNITS[spec.units.system]), gdim=gdim,
        stiffness=s_mat @ model.stiffness @ s_mat, mass=s_mat @ model.mass @ s_mat,
        frequencies_hz=frequencies_hz, coordinate_labels=model.coordinate_labels,
        interface_names=tuple(i.name for i in cm.interfaces),
        interface_positions=np.array([i.position for i in cm.interfaces]),
        interface_couplings=tuple(i.coupling for i in cm.interfaces),
        interface_dof_labels=tuple(lab for i in cm.interfaces for lab in i.dof_labels),
        interface_basis=cm.interface_modes * sign,
        reference_conditions=(MEAN_AXIS,) if spec.reference.mean_axis
        else tuple(spec.reference.conditions),
        inertia={
            "mass": inv.mass, "centre_of_mass": inv.centre_of_mass, "inertia": inv.inertia,
            "modal_translation": inv.modal_translation * sign,
            "modal_rotation": inv.modal_rotation * sign,
            "modal_products": inv.modal_products * np.multiply.outer(sign, sign),
            "position_modal": inv.position_modal * sign,
        },
        verification=tuple(c.as_dict() for c in model.checks),
        provenance={
            "spec": to_dict(spec),
            **where,
            "dofs": {"full": cm.full_dofs, "coupled": cm.coupled_dofs, "reduced": r},
            # the K_ii solver used: the spec's, or "iterative" where the factor did not fit
            "solver": {"factorisation": model.solver_used(spec.reduction.solver),
                       "requested": spec.reduction.solver,
                       "eigensolver": eigensolver_note(spec), "second_stage": "SLEPc LAPACK",
                       "fixed_interface_modes": int(model.fixed_interface_omega2.size)},
            "processes": processes,
            "software": software_versions(),
            "timings_s": dict(cm.timings_s),
            "rigid_modes": cm.rigid_modes,
            "verified": all(not c.failures for c in model.checks),
        },
        damping=stored_damping(spec, r),
    )
