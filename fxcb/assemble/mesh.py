"""From a meshed gmsh model to a distributed DOLFINx mesh with named facet groups."""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from fxcb.arrays import FloatArray


@dataclass(frozen=True)
class MeshData:
    """A DOLFINx mesh with its tags and the physical-group names.

    Attributes:
        mesh: the distributed DOLFINx mesh.
        cell_tags, facet_tags: DOLFINx MeshTags (physical tags of gmsh).
        groups: physical group name → (dim, tag), identical on every process.
        geometry: the builder's result (kind, parameters, cuts), for provenance.
        geometry_order: the degree of the coordinate element (2: curved).
    """

    mesh: Any
    cell_tags: Any
    facet_tags: Any
    groups: dict[str, tuple[int, int]]
    geometry: Any
    geometry_order: int

    @property
    def gdim(self) -> int:
        """Spatial dimension of the mesh (2 or 3)."""
        return int(self.mesh.geometry.dim)

    def facet_tag(self, name: str) -> int:
        """The facet tag of a physical group, by name."""
        if name not in self.groups:
            raise ValueError(f"no physical group {name!r}; the mesh has "
                             f"{', '.join(sorted(self.groups))}")
        dim, tag = self.groups[name]
        if dim != self.gdim - 1:
            raise ValueError(f"physical group {name!r} has dimension {dim}, an interface "
                             f"needs a facet group (dimension {self.gdim - 1})")
        return tag

    def statistics(self) -> dict[str, int]:
        """Global cell, node and facet counts and the geometric order, for provenance."""
        tdim = self.mesh.topology.dim
        return {
            "cells": int(self.mesh.topology.index_map(tdim).size_global),
            "vertices": int(self.mesh.topology.index_map(0).size_global),
            "geometry_nodes": int(self.mesh.geometry.index_map().size_global),
            "geometry_order": self.geometry_order,
        }


def from_gmsh(build: Callable[[], Any], comm: Any) -> MeshData:
    """Run the gmsh ``build`` callable on rank 0 and distribute its mesh.

    ``build`` returns a ``geometry.GeometryResult`` and leaves the meshed model as
    gmsh's current model; the model is cleared once distributed (its mesh is not
    needed after ``model_to_mesh``; ONELAB values outlive the clear).
    """
    import gmsh
    from dolfinx.io import gmshio

    geo = build() if comm.rank == 0 else None
    error = None
    if comm.rank == 0 and geo is None:
        error = "geometry: the builder returned nothing"
    error = comm.bcast(error, root=0)
    if error:
        raise ValueError(error)
    geo = comm.bcast(geo, root=0)
    mesh, cells, facets = gmshio.model_to_mesh(gmsh.model, comm, 0, gdim=geo.gdim)
    if comm.rank == 0:
        gmsh.clear()          # nothing reads the gmsh model after this: free its mesh
    order = int(mesh.geometry.cmap.degree)
    return MeshData(mesh=mesh, cell_tags=cells, facet_tags=facets,
                    groups=dict(geo.groups), geometry=geo, geometry_order=order)


def bounding_box(mesh: Any, comm: Any) -> tuple[FloatArray, FloatArray]:
    """(lower, upper) corners of the mesh [its length unit], gdim each."""
    gdim = mesh.geometry.dim
    x = mesh.geometry.x[:, :gdim]
    lo = x.min(axis=0) if x.size else np.full(gdim, np.inf)
    hi = x.max(axis=0) if x.size else np.full(gdim, -np.inf)
    from mpi4py import MPI

    glo, ghi = np.empty(gdim), np.empty(gdim)
    comm.Allreduce(np.ascontiguousarray(lo, dtype=float), glo, op=MPI.MIN)
    comm.Allreduce(np.ascontiguousarray(hi, dtype=float), ghi, op=MPI.MAX)
    return glo, ghi
