"""Straight rods along x from 0 to L: a plane-stress strip (2D) and a circular cylinder (3D).

The section is centred on y = 0 (and z = 0).  Physical groups: "body" (cells), "end_x0"
(x = 0), "end_xL" (x = L) and one section group ``f"x={c:g}"`` per cut (a cut at an end
gives a group on the same facets as that end).
"""
from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import gmsh

from .common import (
    Frame,
    GeometryResult,
    GroupRegistry,
    check_cuts,
    check_positive,
    entities_on_plane,
    finish_body,
    fragment_at_cuts,
    resolve_params,
    start_model,
)
from .params import ROD2D_DEFAULTS, ROD3D_DEFAULTS
from .refine import Refinement


def build_rod2d(
    params: Mapping[str, float | str], mesh_size: float, order: int, cuts: Sequence[float],
    refine: Sequence[Refinement] = (),
) -> GeometryResult:
    """Mesh the rectangle [0, L] × [−h/2, h/2] with triangles (gdim = 2).

    Args:
        params: ``length`` L [L], ``height`` h [L], ``thickness`` t [L] (only carried
            into the result's parameters).
        mesh_size: Characteristic element size [L], already validated.
        order: 1 or 2, already validated.
        cuts: x positions [L] in [0, L].
        refine: Local sizes (:mod:`geometry.refine`) [L].
    """
    p = resolve_params("rod2d", params, ROD2D_DEFAULTS)
    check_positive(p)
    length, height = p["length"], p["height"]

    def shape(n: Frame) -> list[tuple[int, int]]:
        return [(2, gmsh.model.occ.addRectangle(0.0, -n(height / 2), 0.0, n(length),
                                                n(height)))]

    return _build("rod2d", 2, shape, p, length, max(length, height), mesh_size, order, cuts,
                  refine)


def build_rod3d(
    params: Mapping[str, float | str], mesh_size: float, order: int, cuts: Sequence[float],
    refine: Sequence[Refinement] = (),
) -> GeometryResult:
    """Mesh the cylinder of radius r on the x axis from 0 to L with tetrahedra (gdim = 3).

    Args:
        params: ``length`` L [L], ``radius`` r [L].
        mesh_size: Characteristic element size [L], already validated.
        order: 1 or 2, already validated.  Order 2 curves the nodes onto the cylinder:
            straight tetrahedra at h = r lose ~11 % of A and ~20 % of I.
        cuts: x positions [L] in [0, L].
        refine: Local sizes (:mod:`geometry.refine`) [L].
    """
    p = resolve_params("rod3d", params, ROD3D_DEFAULTS)
    check_positive(p)
    length, radius = p["length"], p["radius"]

    def shape(n: Frame) -> list[tuple[int, int]]:
        return [(3, gmsh.model.occ.addCylinder(0.0, 0.0, 0.0, n(length), 0.0, 0.0,
                                               n(radius)))]

    return _build("rod3d", 3, shape, p, length, max(length, 2 * radius), mesh_size, order, cuts,
                  refine)


def _build(
    kind: str,
    gdim: int,
    shape: Callable[[Frame], list[tuple[int, int]]],
    p: dict[str, float],
    length: float,
    size: float,
    mesh_size: float,
    order: int,
    cuts: Sequence[float],
    refine: Sequence[Refinement] = (),
) -> GeometryResult:
    """Shared rod pipeline: CAD from ``shape`` in the coordinates of
    :class:`geometry.common.Frame` (the rod's size is their unit;
    :func:`geometry.common.finish_body` scales the mesh back), cuts, groups, mesh.
    """
    extent = (0.0, length)
    n = Frame.of(size)
    axis_cuts = check_cuts(cuts, extent, n.tol, ends_are_faces=True)
    start_model(kind, n(mesh_size))
    body = shape(n)
    tol = n(n.tol)
    fragment_at_cuts(gdim, body, [n(c) for c in axis_cuts], (0.0, n(length)), tol)
    registry = GroupRegistry()
    registry.add_body(gdim)
    registry.add("end_x0", gdim - 1, entities_on_plane(gdim, 0.0, tol))
    registry.add("end_xL", gdim - 1, entities_on_plane(gdim, n(length), tol))
    return finish_body(kind, gdim, registry, axis_cuts, dict(p), mesh_size, order, extent, n,
                       refine)

