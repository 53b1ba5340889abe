"""External static loads on a DOLFINx displacement space: tractions and pressures on
a facet group, and body forces given per unit mass.

For a traction t (force per area, constant on the group Γ) the consistent load
vector is f_i = ∫_Γ t · v_i dΓ; a pressure p (positive pushing into the body, along
−n with n the outward normal) is the traction t = −p n.  In 2D (plane stress) Γ is
an edge and the integral is multiplied by the thickness h, as K and M are
(:mod:`fxcb.assemble.elasticity`), so that every load vector is in force units.
Only exterior facets carry a surface load (``ds``); an interior facet group (a cut
section) has no outward normal and is refused.

A body force b(x) per unit mass that is linear in x (gravity, a rigid-body
acceleration, a centrifugal field) is interpolated exactly by the Lagrange space, so
its consistent load f_i = ∫ ρ b · v_i dx is M b_h with b_h the nodal values: that
product is taken by the caller with the assembled M (no second assembly here).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from fxcb.arrays import FloatArray

__all__ = ["surface_load"]


def surface_load(space: Any, facet_tags: Any, tag: int, thickness: float = 1.0,
                 traction: FloatArray | None = None,
                 pressure: float | None = None) -> FloatArray:
    """The consistent load vector of a uniform traction and/or pressure on facet group
    ``tag``: f = h ∫_Γ (t − p n) · v dΓ.

    Args:
        space: the vector displacement space V (block size gdim).
        facet_tags: the mesh's facet tags.
        tag: the group's tag.
        thickness: h, 1 in 3D, the plane-stress thickness in 2D [length].
        traction: (gdim,) t [force/area].
        pressure: p [force/area], positive into the body.

    Returns:
        (n_own · gdim,) the owned rows, node-major [force].

    Raises:
        ValueError: the group has no exterior facet (nothing to load).
    """
    import ufl
    from dolfinx import fem, la

    mesh = space.mesh
    gdim = int(mesh.geometry.dim)
    tdim = mesh.topology.dim
    mesh.topology.create_connectivity(tdim - 1, tdim)
    ds = ufl.Measure("ds", domain=mesh, subdomain_data=facet_tags)(tag)
    v = ufl.TestFunction(space)
    n = ufl.FacetNormal(mesh)
    load = ufl.as_vector([0.0] * gdim)
    if traction is not None:
        load = load + ufl.as_vector([float(c) for c in np.asarray(traction, float)])
    if pressure is not None:
        load = load - float(pressure) * n
    one = fem.Constant(mesh, 1.0)
    area = mesh.comm.allreduce(fem.assemble_scalar(fem.form(one * ds)))
    if not area > 0.0:
        raise ValueError("the group has no exterior facet to load")
    vec = fem.assemble_vector(fem.form(float(thickness) * ufl.inner(load, v) * ds))
    vec.scatter_reverse(la.ScatterMode.add)
    n_own = space.dofmap.index_map.size_local
    return np.array(vec.array[:n_own * gdim], copy=True)
