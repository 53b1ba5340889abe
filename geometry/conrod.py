"""Connecting rods: two pin bosses joined by a straight shank, with a hole in each boss.

The profile in the xy plane is the union of the small boss (disc of radius R_s centred
at (0, 0)), the big boss (disc of radius R_b centred at (c, 0)) and the shank (rectangle
[0, c] × [−w/2, w/2]), minus the holes (discs of radius r_s at (0, 0) and r_b at
(c, 0)).  conrod2d meshes the profile (plane stress, thickness t carried); conrod3d
extrudes it along z from −t/2 to t/2.

Physical groups: "body" (cells), "small_end" (hole boundary at x = 0: a circle in 2D,
the cylindrical surface in 3D), "big_end" (hole boundary at x = c) and one section group
``f"x={c:g}"`` per cut.  The hole boundaries are resolved by curvature-based sizing
(:data:`~geometry.common.CURVATURE_ELEMENTS` elements per 2π) on top of mesh_size.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import cast

import gmsh

from fxcb.tomlread import error

from .common import (
    CURVATURE_ELEMENTS,
    Frame,
    GeometryResult,
    GroupRegistry,
    check_cuts,
    check_positive,
    entities_on_cylinder,
    finish_body,
    fragment_at_cuts,
    resolve_params,
    start_model,
)
from .params import CONROD_DEFAULTS
from .refine import Refinement


def check_conrod(p: Mapping[str, float]) -> None:
    """Validate a resolved conrod parameter set.

    Raises:
        ValueError: naming ``geometry.<key>`` if a dimension is not positive, a hole is
            not smaller than its boss, the shank is not narrower than both bosses, or the
            bosses overlap (R_s + R_b must be < c).
    """
    check_positive(p)
    for end in ("small", "big"):
        hole, boss = p[f"{end}_hole_radius"], p[f"{end}_boss_radius"]
        if not hole < boss:
            raise error(f"geometry.{end}_hole_radius",
                        f"must be smaller than geometry.{end}_boss_radius, got {hole!r} >= "
                        f"{boss!r}")
    narrowest = 2.0 * min(p["small_boss_radius"], p["big_boss_radius"])
    if not p["shank_width"] < narrowest:
        raise error("geometry.shank_width",
                    f"must be smaller than 2 * min(boss radii) = {narrowest!r}, "
                    f"got {p['shank_width']!r}")
    bosses = p["small_boss_radius"] + p["big_boss_radius"]
    if not bosses < p["centre_distance"]:
        raise error("geometry.centre_distance",
                    f"must exceed small_boss_radius + big_boss_radius = {bosses!r} (the "
                    f"bosses would merge), got {p['centre_distance']!r}")


def build_conrod2d(
    params: Mapping[str, float | str], mesh_size: float, order: int, cuts: Sequence[float],
    refine: Sequence[Refinement] = (),
) -> GeometryResult:
    """Mesh the conrod profile with triangles (gdim = 2); thickness is only carried.

    Args:
        params: Keys of :data:`CONROD_DEFAULTS` [L].
        mesh_size: Characteristic element size [L], already validated.
        order: 1 or 2, already validated.
        cuts: x positions [L] strictly inside (−R_s, c + R_b).
        refine: Local sizes (:mod:`geometry.refine`) [L].
    """
    return _build("conrod2d", 2, params, mesh_size, order, cuts, refine)


def build_conrod3d(
    params: Mapping[str, float | str], mesh_size: float, order: int, cuts: Sequence[float],
    refine: Sequence[Refinement] = (),
) -> GeometryResult:
    """Mesh the conrod profile extruded over z ∈ [−t/2, t/2] with tetrahedra (gdim = 3).

    Args:
        params: Keys of :data:`CONROD_DEFAULTS` [L].
        mesh_size: Characteristic element size [L], already validated.
        order: 1 or 2, already validated.
        cuts: x positions [L] strictly inside (−R_s, c + R_b).
        refine: Local sizes (:mod:`geometry.refine`) [L].
    """
    return _build("conrod3d", 3, params, mesh_size, order, cuts, refine)


def _profile(p: Mapping[str, float], z: float, n: Frame) -> list[tuple[int, int]]:
    """OCC surface(s) of the profile in the plane at height z [L], in the normalised
    coordinates ``n``.
    """
    occ = gmsh.model.occ
    q = {k: n(v) for k, v in p.items()}
    c, z = q["centre_distance"], n(z)
    small = occ.addDisk(0.0, 0.0, z, q["small_boss_radius"], q["small_boss_radius"])
    big = occ.addDisk(c, 0.0, z, q["big_boss_radius"], q["big_boss_radius"])
    shank = occ.addRectangle(0.0, -q["shank_width"] / 2, z, c, q["shank_width"])
    solid, _ = occ.fuse([(2, small)], [(2, big), (2, shank)])
    holes = [
        (2, occ.addDisk(0.0, 0.0, z, q["small_hole_radius"], q["small_hole_radius"])),
        (2, occ.addDisk(c, 0.0, z, q["big_hole_radius"], q["big_hole_radius"])),
    ]
    profile, _ = occ.cut(solid, holes)
    return cast(list[tuple[int, int]], profile)


def _build(
    kind: str,
    gdim: int,
    params: Mapping[str, float | str],
    mesh_size: float,
    order: int,
    cuts: Sequence[float],
    refine: Sequence[Refinement] = (),
) -> GeometryResult:
    p = resolve_params(kind, params, CONROD_DEFAULTS)
    check_conrod(p)
    c, t = p["centre_distance"], p["thickness"]
    extent = (-p["small_boss_radius"], c + p["big_boss_radius"])
    size = max(extent[1] - extent[0], 2 * p["big_boss_radius"], t)
    n = Frame.of(size)
    axis_cuts = check_cuts(cuts, extent, n.tol, ends_are_faces=False)

    # the CAD and the mesh in the normalised coordinates of n (the body's size is their
    # unit); finish_body scales the mesh back
    start_model(kind, n(mesh_size), CURVATURE_ELEMENTS)
    occ = gmsh.model.occ
    if gdim == 2:
        body = _profile(p, 0.0, n)
    else:
        faces = _profile(p, -t / 2, n)
        extruded = occ.extrude(faces, 0.0, 0.0, n(t))
        body = [dt for dt in extruded if dt[0] == 3]
    tol = n(n.tol)
    fragment_at_cuts(gdim, body, [n(x) for x in axis_cuts], (n(extent[0]), n(extent[1])), tol)

    half = n(t / 2) if gdim == 3 else 0.0
    registry = GroupRegistry()
    registry.add_body(gdim)
    for name, x, r in (
        ("small_end", 0.0, p["small_hole_radius"]),
        ("big_end", c, p["big_hole_radius"]),
    ):
        registry.add(name, gdim - 1, entities_on_cylinder(gdim - 1, (n(x), 0.0), n(r),
                                                          (-half, half), tol))
    return finish_body(kind, gdim, registry, axis_cuts, dict(p), mesh_size, order, extent, n,
                       refine)
