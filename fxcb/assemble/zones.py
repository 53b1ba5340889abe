"""Node sets of a DOLFINx mesh for stress zones: the nodes (blocks of the vector
displacement space, i.e. its Lagrange nodes) of cells with a tag, of the boundary, or
inside a box.  Each function is collective and returns the same sorted global node
indices on every process (the owners' indices, so each node counts once).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from fxcb.arrays import FloatArray, IndexArray

__all__ = ["boundary_nodes", "box_nodes", "cell_group_nodes", "gather_owned"]


def gather_owned(space: Any, blocks: IndexArray) -> IndexArray:
    """The global indices of the process-local node ``blocks`` this process owns,
    gathered from every process, sorted and unique (collective).

    Args:
        space: the DOLFINx vector function space.
        blocks: (k,) local node (block) indices, owned or ghost.

    Returns:
        (n,) int64 global node indices, the same on every process.
    """
    imap = space.dofmap.index_map
    b = np.unique(np.asarray(blocks, dtype=np.int64))
    owned = b[b < imap.size_local] + imap.local_range[0]
    out: IndexArray = np.unique(np.concatenate(space.mesh.comm.allgather(owned)))
    return out.astype(np.int64)


def cell_group_nodes(space: Any, cell_tags: Any, tag: int) -> IndexArray:
    """The nodes of the cells tagged ``tag`` (a volume physical group in 3D, a surface
    group in 2D): every node of those cells, vertices and (P2) edge nodes.
    """
    cells = cell_tags.indices[cell_tags.values == tag]
    per_cell = space.dofmap.dof_layout.num_dofs
    dofs = space.dofmap.list.array.reshape(-1, per_cell)[np.asarray(cells, dtype=np.int64)]
    return gather_owned(space, dofs.ravel())


def boundary_nodes(space: Any) -> IndexArray:
    """Every node on the exterior facets of the mesh (its boundary surface in 3D, its
    outline in 2D).
    """
    from dolfinx import fem
    from dolfinx import mesh as dmesh

    topo = space.mesh.topology
    fdim = topo.dim - 1
    topo.create_connectivity(fdim, topo.dim)
    facets = dmesh.exterior_facet_indices(topo)
    return gather_owned(space, fem.locate_dofs_topological(space, fdim, facets))


def box_nodes(space: Any, lo: FloatArray, hi: FloatArray) -> IndexArray:
    """The nodes x with lo − τ ≤ x ≤ hi + τ in every coordinate, τ = 1e-9 × the
    diagonal of the mesh's bounding box [length unit of the mesh].

    Args:
        space: the DOLFINx vector function space.
        lo: (gdim,) the box's lower corner [length].
        hi: (gdim,) the box's upper corner [length].
    """
    gdim = space.mesh.geometry.dim
    n_own = space.dofmap.index_map.size_local
    x = space.tabulate_dof_coordinates()[:n_own, :gdim]
    comm = space.mesh.comm
    big = np.finfo(float).max
    x_lo = np.min(comm.allgather(x.min(axis=0) if n_own else np.full(gdim, big)), axis=0)
    x_hi = np.max(comm.allgather(x.max(axis=0) if n_own else np.full(gdim, -big)), axis=0)
    tol = 1e-9 * float(np.linalg.norm(x_hi - x_lo))
    inside = np.all((x >= np.asarray(lo, float) - tol) & (x <= np.asarray(hi, float) + tol),
                    axis=1)
    return gather_owned(space, np.flatnonzero(inside))
