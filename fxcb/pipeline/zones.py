"""Stage ``zones``: the ``[zones.NAME]`` of a spec resolved on the mesh into node sets.

Run once after meshing (only when the spec has zones), before any solve, so that a
zone that selects nothing or whose name is taken fails at once.  A zone is a set of
nodes of the displacement space (its Lagrange nodes, the nodes of the stored model):

* ``group``: a facet physical group → the nodes on its facets (as an interface
  surface, :func:`fxcb.assemble.surfaces.surface_nodes`); a cell group (volume in 3D,
  surface in 2D) → every node of its cells;
* ``cylinder``/``nearest`` (kind file): the nodes on the faces the query chose before
  meshing (:func:`fxcb.pipeline.prechecks.file_faces`, the interfaces' resolution);
* ``box``: the nodes inside the box (:func:`fxcb.assemble.zones.box_nodes`);
* ``surface = true``: the nodes on the exterior facets.

Zones and physical groups share one name space (``output.groups`` of a scene and the
maxima table of ``fxcb static`` take either): a zone named like a physical group of
the mesh is refused.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from fxcb.arrays import IndexArray
from fxcb.pipeline.prechecks import file_faces
from fxcb.spec import ComponentSpec, ZoneSpec

__all__ = ["ZoneNodes", "resolve_zones"]

#: Zone name → sorted global node indices of the displacement space (every process).
ZoneNodes = tuple[tuple[str, IndexArray], ...]


def resolve_zones(spec: ComponentSpec, mesh_data: Any, space: Any) -> ZoneNodes:
    """The node set of each zone of ``spec`` (collective; () without zones).

    Args:
        spec: the component spec (its ``zones``).
        mesh_data: :class:`fxcb.assemble.mesh.MeshData` of the mesh.
        space: the DOLFINx vector function space of K and M.

    Returns:
        ((name, (n_z,) int64 global node indices, sorted), ...) in the spec's order.

    Raises:
        ValueError: one line naming ``zones.<NAME>`` (or ``zones.<NAME>.group``): a name
            that is a physical group, an unknown group, or a zone without nodes.
    """
    if not spec.zones:
        return ()
    from fxcb.tomlread import suggest

    groups = mesh_data.groups
    chosen = dict(file_faces(spec).zones)
    out = []
    for zone in spec.zones:
        key = f"zones.{zone.name}"
        if zone.name in groups:
            raise ValueError(f"{key}: the name is a physical group of the mesh too "
                             f"(zones and groups share one name space); rename the zone")
        nodes = _nodes(zone, key, mesh_data, space, chosen, suggest)
        if nodes.size == 0:
            raise ValueError(f"{key}: the zone selects no node of the mesh "
                             f"({_describe(zone, spec)})")
        out.append((zone.name, nodes))
    return tuple(out)


def _nodes(zone: ZoneSpec, key: str, md: Any, space: Any,
           chosen: dict[str, tuple[str, ...]], suggest: Any) -> IndexArray:
    from fxcb.assemble.surfaces import surface_nodes
    from fxcb.assemble.zones import boundary_nodes, box_nodes, cell_group_nodes

    fdim, tdim = md.gdim - 1, md.mesh.topology.dim
    if zone.group is not None:
        if zone.group not in md.groups:
            raise ValueError(f"{key}.group: no physical group {zone.group!r} in the mesh"
                             + suggest(zone.group, sorted(md.groups)))
        dim, tag = md.groups[zone.group]
        if dim == fdim:
            return surface_nodes(space, md.facet_tags, tag)[0]
        if dim == tdim:
            return cell_group_nodes(space, md.cell_tags, tag)
        raise ValueError(f"{key}.group: physical group {zone.group!r} has dimension {dim}; "
                         f"a zone takes a facet ({fdim}) or a cell ({tdim}) group")
    if zone.shape is not None:
        parts = [surface_nodes(space, md.facet_tags, md.facet_tag(name))[0]
                 for name in chosen[zone.name]]
        union: IndexArray = np.unique(np.concatenate(parts)).astype(np.int64)
        return union
    if zone.box is not None:
        lo, hi = (np.asarray(c, float) for c in zone.box)
        if lo.size != md.gdim:
            raise ValueError(f"{key}.box: {lo.size} coordinates for a {md.gdim}D body")
        return box_nodes(space, lo, hi)
    return boundary_nodes(space)


def _describe(zone: ZoneSpec, spec: ComponentSpec) -> str:
    """The selector in words, for the empty-zone message."""
    from fxcb.vocabulary import UNITS

    if zone.box is not None:
        unit = UNITS[spec.units.system]["length"]
        return (f"box from {list(zone.box[0])} to {list(zone.box[1])} {unit}; no node "
                f"lies inside it")
    return f"{zone.selector} selects nothing"
