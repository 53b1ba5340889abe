"""Interface surfaces and points on a DOLFINx mesh: the mesh nodes of a facet group,
its centroid, and point evaluation of displacement fields.
"""
from __future__ import annotations

from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from fxcb.arrays import FloatArray, IndexArray


def _facets(facet_tags: Any, tag: int) -> NDArray[np.int32]:
    return cast(NDArray[np.int32], facet_tags.indices[facet_tags.values == tag])


def surface_nodes(space: Any, facet_tags: Any, tag: int) -> tuple[IndexArray, FloatArray]:
    """Global node (block) indices on the facets tagged ``tag`` and their
    coordinates [length unit of the mesh], gathered on every process and sorted by index.

    Returns:
        (nodes (n_s,), coords (n_s, gdim)).
    """
    from dolfinx import fem

    mesh = space.mesh
    comm = mesh.comm
    tdim, gdim = mesh.topology.dim, mesh.geometry.dim
    mesh.topology.create_connectivity(tdim - 1, tdim)
    blocks = fem.locate_dofs_topological(space, tdim - 1, _facets(facet_tags, tag))
    imap = space.dofmap.index_map
    owned = blocks[blocks < imap.size_local]
    glob = owned.astype(np.int64) + imap.local_range[0]
    xyz = space.tabulate_dof_coordinates()[owned, :gdim]
    all_nodes = np.concatenate(comm.allgather(glob))
    all_xyz = np.vstack(comm.allgather(xyz)) if all_nodes.size else np.zeros((0, gdim))
    order = np.argsort(all_nodes)
    return all_nodes[order], all_xyz[order]


def surface_weights(space: Any, facet_tags: Any, tag: int, nodes: IndexArray) -> FloatArray:
    """The consistent nodal weights of a facet group: w_s = ∫_Γ N_s dΓ / |Γ| for the
    mesh nodes ``nodes`` (global block indices, as :func:`surface_nodes` gives them),
    with N_s the Lagrange basis function of node s (boundary facets ∫ ds, interior
    ones ∫ avg dS).  Σ w_s = 1 and, the geometry being interpolated by the same basis,
    Σ w_s x_s = ∫_Γ x dΓ / |Γ|, the centroid of :func:`surface_centroid`.  P2
    triangles give their corner nodes zero weight.

    Returns:
        (n_s,) weights, the same on every process.
    """
    import ufl
    from dolfinx import fem, la

    mesh = space.mesh
    comm = mesh.comm
    ds = ufl.Measure("ds", domain=mesh, subdomain_data=facet_tags)(tag)
    dS = ufl.Measure("dS", domain=mesh, subdomain_data=facet_tags)(tag)
    v = ufl.TestFunction(space)
    vec = fem.assemble_vector(fem.form(v[0] * ds + ufl.avg(v[0]) * dS))
    vec.scatter_reverse(la.ScatterMode.add)
    imap = space.dofmap.index_map
    bs = space.dofmap.index_map_bs
    n_own = imap.size_local
    local = np.asarray(vec.array[:n_own * bs]).reshape(n_own, bs)[:, 0]
    glob = np.arange(n_own, dtype=np.int64) + imap.local_range[0]
    all_glob = np.concatenate(comm.allgather(glob))
    all_w = np.concatenate(comm.allgather(local))
    lookup = np.zeros(int(all_glob.max()) + 1 if all_glob.size else 0)
    lookup[all_glob] = all_w
    w = lookup[np.asarray(nodes, dtype=np.int64)]
    total = float(w.sum())
    if not total > 0:
        raise ValueError(f"facet group with tag {tag} has no area on this mesh")
    return w / total


def surface_centroid(mesh: Any, facet_tags: Any, tag: int) -> tuple[FloatArray, float]:
    """Area-weighted centroid [length] and area [length²] (length in 2D) of a facet group,
    boundary or interior (∫ x ds + ∫ x dS over the tagged facets).
    """
    import ufl
    from dolfinx import fem
    from mpi4py import MPI

    gdim = mesh.geometry.dim
    ds = ufl.Measure("ds", domain=mesh, subdomain_data=facet_tags)(tag)
    dS = ufl.Measure("dS", domain=mesh, subdomain_data=facet_tags)(tag)
    x = ufl.SpatialCoordinate(mesh)
    one = fem.Constant(mesh, 1.0)

    def integral(expr: Any) -> float:
        local = fem.assemble_scalar(fem.form(expr * ds)) + fem.assemble_scalar(
            fem.form(ufl.avg(expr) * dS))
        return float(mesh.comm.allreduce(local, op=MPI.SUM))

    area = integral(one)
    if area <= 0:
        raise ValueError(f"facet group with tag {tag} has no area on this mesh")
    return np.array([integral(x[i]) / area for i in range(gdim)]), area


def locate_points(space: Any, points: FloatArray) -> list[tuple[int, int]]:
    """For each point, (owning process, local cell) of a cell that contains it; the
    process is −1 for points outside the body.
    """
    return locate_in_mesh(space.mesh, points)


def locate_in_mesh(mesh: Any, points: FloatArray) -> list[tuple[int, int]]:
    """:func:`locate_points` on a mesh (no function space needed): for each point
    (p, gdim) [length unit], (owning process, local cell), the process −1 for a point
    outside the body.  Collective.
    """
    from dolfinx import geometry as dgeo

    comm = mesh.comm
    pts = np.zeros((len(points), 3))
    pts[:, : points.shape[1]] = points
    tree = dgeo.BoundingBoxTree(mesh, mesh.topology.dim)
    candidates = dgeo.compute_collisions(tree, pts)
    colliding = dgeo.compute_colliding_cells(mesh, candidates, pts)
    n_local = mesh.topology.index_map(mesh.topology.dim).size_local
    found = []
    for i in range(len(points)):
        cells = [c for c in colliding.links(i) if c < n_local]
        found.append((comm.rank, int(cells[0])) if cells else (comm.size, -1))
    owners = [comm.allreduce(f[0], op=_min()) for f in found]
    lost = [i for i, o in enumerate(owners) if o >= comm.size]
    if lost:                        # on the boundary up to round-off: the nearest cell
        for i, (rank, cell) in zip(lost, _nearest_cells(mesh, pts[lost]), strict=True):
            owners[i] = rank
            found[i] = (rank, cell)
    return [(o if o < comm.size else -1, f[1] if o == comm.rank else -1)
            for o, f in zip(owners, found, strict=False)]


#: A point this close to a cell, relative to the body's bounding-box diagonal, is in it:
#: a point written on the surface (a fibre at y = h/2) lies outside the meshed surface
#: by the round-off of the node coordinates (~1e-12 relative after the scale-free
#: meshing of geometry.common), far below any element size.
ON_SURFACE_RTOL = 1e-9


def _nearest_cells(mesh: Any, pts: FloatArray) -> list[tuple[int, int]]:
    """(owning process or comm.size, local cell or −1) of each point's nearest owned
    cell, when within :data:`ON_SURFACE_RTOL` × the body's diagonal.  Collective.
    """
    from dolfinx import geometry as dgeo
    from mpi4py import MPI

    comm = mesh.comm
    tdim = mesh.topology.dim
    n_local = mesh.topology.index_map(tdim).size_local
    x = mesh.geometry.x
    lo = comm.allreduce(x.min(axis=0) if len(x) else np.full(3, np.inf), op=MPI.MIN)
    hi = comm.allreduce(x.max(axis=0) if len(x) else np.full(3, -np.inf), op=MPI.MAX)
    tol = ON_SURFACE_RTOL * float(np.linalg.norm(hi - lo))
    cells = np.arange(n_local, dtype=np.int32)
    out = []
    if n_local:                   # DOLFINx 0.5 leaves these two untyped
        tree = dgeo.BoundingBoxTree(mesh, tdim, cells)
        mid = dgeo.create_midpoint_tree(mesh, tdim, cells)  # type: ignore[no-untyped-call]
    for p in pts:
        d = np.inf
        cell = -1
        if n_local:
            c = int(dgeo.compute_closest_entity(  # type: ignore[no-untyped-call]
                tree, mid, mesh, p.reshape(1, 3))[0])
            if 0 <= c < n_local:
                d = float(np.sqrt(dgeo.squared_distance(mesh, tdim, [c], p.reshape(1, 3))[0]))
                cell = c
        best, rank = comm.allreduce((d, comm.rank), op=MPI.MINLOC)
        out.append((rank, cell if rank == comm.rank else -1) if best <= tol
                   else (comm.size, -1))
    return out


def _min() -> Any:
    from mpi4py import MPI

    return MPI.MIN


def point_values(space: Any, fields_local: FloatArray, points: FloatArray,
                 located: list[tuple[int, int]]) -> FloatArray:
    """Values of displacement fields at points, replicated on every process.

    Args:
        space: the vector function space.
        fields_local: (n_owned_dofs, r) owned DOF values of r fields.
        points: (p, gdim) points [length unit of the mesh].
        located: the result of :func:`locate_points` for ``points``.

    Returns:
        (p, gdim, r) array.
    """
    from dolfinx import fem
    from mpi4py import MPI

    mesh = space.mesh
    gdim = mesh.geometry.dim
    comm = mesh.comm
    u = fem.Function(space)
    n_owned = space.dofmap.index_map.size_local * space.dofmap.index_map_bs
    r = fields_local.shape[1]
    out = np.zeros((len(points), gdim, r))
    pts = np.zeros((len(points), 3))
    pts[:, :gdim] = points
    for j in range(r):
        u.x.array[:n_owned] = fields_local[:, j]
        u.x.scatter_forward()
        for i, (owner, cell) in enumerate(located):
            if owner == comm.rank and cell >= 0:
                value = u.eval(pts[i:i + 1], np.array([cell], dtype=np.int32))
                out[i, :, j] = np.asarray(value).reshape(-1, gdim)[0]
    return cast(FloatArray, comm.allreduce(out, op=MPI.SUM))
