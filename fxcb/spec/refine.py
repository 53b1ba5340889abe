"""``[[mesh.refine]]``: local element sizes of a meshed part, read into
:class:`geometry.refine.Refinement` (lengths in the spec's units; unit strings
converted), every fault one line naming ``mesh.refine[i].<key>``.

Each entry is a ``size`` (0 < size ≤ ``mesh.size``) and exactly one region::

    box = { min = [x0, y0, z0], max = [x1, y1, z1] }
    ball = { centre = [x, y, z], radius = r }
    cylinder = { centre = [x, y, z], axis = [ax, ay, az], radius = r, length = l }
    near = { group = "hole" }                  # with distance = d
    near = { cylinder = { radius = r, axis = [..], near = [..] } }   # kind file
    near = { nearest = [x, y, z] }                                    # kind file

``cylinder`` takes the keys of the interfaces' cylinder selector (``centre``,
``axis``, ``radius``) and an optional ``length`` (default: unbounded along the axis);
``near`` measures from the boundary of a physical group or from the faces a shape
query chooses (:mod:`geometry.select`), and needs ``distance``.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from fxcb.spec.values import ValueReader, is_array
from fxcb.tomlread import show
from geometry.refine import KEYS, REGIONS, Refinement

__all__ = ["parse_refine", "refine_record"]

CYLINDER_KEYS = ("centre", "axis", "radius", "length")
NEAR_KEYS = ("group", "cylinder", "nearest")


def parse_refine(reader: ValueReader, value: Any, mesh_size: float,
                 kind: str) -> tuple[Refinement, ...]:
    """The entries of ``mesh.refine`` (an array of tables).

    Args:
        reader: The spec's value reader (unit system, point dimension, errors).
        value: The TOML value of ``mesh.refine``.
        mesh_size: ``mesh.size`` [spec length] (0: a ``.msh`` used as it is).
        kind: ``geometry.kind``.

    Raises:
        SpecError: naming ``mesh.refine[i].<key>``.
    """
    if not is_array(value):
        raise reader.error("mesh.refine", f"expected an array of tables ([[mesh.refine]]), "
                                          f"got {show(value)}")
    if value and not mesh_size > 0:
        raise reader.error("mesh.refine", "a .msh is used as it is: it cannot be refined "
                                          "(give mesh.size to mesh a .geo or STEP file)")
    out = []
    for i, entry in enumerate(value):
        key = f"mesh.refine[{i}]"
        tbl = reader.table(entry, key)
        reader.check_keys(tbl, KEYS, key)
        size = reader.quantity(reader.required(tbl, "size", key), f"{key}.size", "length",
                               positive=True)
        if size > mesh_size:
            raise reader.error(f"{key}.size", f"must not exceed mesh.size ({mesh_size:g}), "
                                              f"got {size:g}")
        given = [r for r in REGIONS if r in tbl]
        if len(given) != 1:
            raise reader.error(key, f"give exactly one region of {', '.join(REGIONS)}, got "
                                    f"{', '.join(given) or 'none'}")
        region = given[0]
        if region != "near" and "distance" in tbl:
            raise reader.error(f"{key}.distance", "only a near region has a distance")
        sub = f"{key}.{region}"
        body = reader.table(tbl[region], sub)
        if region == "box":
            reader.check_keys(body, ("min", "max"), sub)
            lo = reader.point(reader.required(body, "min", sub), f"{sub}.min")
            hi = reader.point(reader.required(body, "max", sub), f"{sub}.max")
            for d, (a, b) in enumerate(zip(lo, hi, strict=True)):
                if not a < b:
                    raise reader.error(f"{sub}.max[{d}]", f"must exceed min[{d}] ({a:g}), "
                                                          f"got {b:g}")
            out.append(Refinement(size=size, region=region, lo=lo, hi=hi, key=key))
        elif region == "ball":
            reader.check_keys(body, ("centre", "radius"), sub)
            centre = reader.point(reader.required(body, "centre", sub), f"{sub}.centre")
            radius = reader.quantity(reader.required(body, "radius", sub), f"{sub}.radius",
                                     "length", positive=True)
            out.append(Refinement(size=size, region=region, centre=centre, radius=radius,
                                  key=key))
        elif region == "cylinder":
            out.append(_cylinder(reader, body, sub, size, key))
        else:
            out.append(_near(reader, body, tbl, sub, size, key, kind))
    return tuple(out)


def _cylinder(reader: ValueReader, body: Mapping[str, Any], sub: str, size: float,
              key: str) -> Refinement:
    reader.check_keys(body, CYLINDER_KEYS, sub)
    centre = reader.point(reader.required(body, "centre", sub), f"{sub}.centre")
    axis = reader.point(reader.required(body, "axis", sub), f"{sub}.axis")
    norm = math.sqrt(sum(a * a for a in axis))
    if not norm > 0:
        raise reader.error(f"{sub}.axis", "must be a non-zero vector")
    radius = reader.quantity(reader.required(body, "radius", sub), f"{sub}.radius",
                             "length", positive=True)
    length = reader.quantity(body["length"], f"{sub}.length", "length", positive=True) \
        if "length" in body else 0.0
    return Refinement(size=size, region="cylinder", centre=centre,
                      axis=tuple(a / norm for a in axis), radius=radius, length=length,
                      key=key)


def _near(reader: ValueReader, body: Mapping[str, Any], tbl: Mapping[str, Any], sub: str, size: float,
          key: str, kind: str) -> Refinement:
    reader.check_keys(body, NEAR_KEYS, sub)
    given = [k for k in NEAR_KEYS if k in body]
    if len(given) != 1:
        raise reader.error(sub, f"give exactly one of {', '.join(NEAR_KEYS)}, got "
                                f"{', '.join(given) or 'none'}")
    distance = reader.quantity(reader.required(tbl, "distance", key), f"{key}.distance",
                               "length", positive=True)
    if given[0] == "group":
        group = reader.string(body["group"], f"{sub}.group",
                              "a physical group name (non-empty string)")
        return Refinement(size=size, region="near", group=group, distance=distance, key=key)
    if kind != "file":
        raise reader.error(f"{sub}.{given[0]}", "a shape query needs the CAD faces of a "
                                                "file part; give group = \"...\"")
    return Refinement(size=size, region="near", distance=distance, key=key,
                      shape=reader.shape_query(body, sub))


def refine_record(ref: Refinement) -> dict[str, Any]:
    """The spec form of one refinement (what :func:`parse_refine` reads back)."""
    out: dict[str, Any] = {"size": ref.size}
    if ref.region == "box":
        out["box"] = {"min": list(ref.lo), "max": list(ref.hi)}
    elif ref.region == "ball":
        out["ball"] = {"centre": list(ref.centre), "radius": ref.radius}
    elif ref.region == "cylinder":
        out["cylinder"] = {"centre": list(ref.centre), "axis": list(ref.axis),
                           "radius": ref.radius,
                           **({"length": ref.length} if ref.length > 0 else {})}
    else:
        from geometry.select import CylinderQuery, NearestQuery

        near: dict[str, Any] = {}
        if ref.group:
            near["group"] = ref.group
        elif isinstance(ref.shape, NearestQuery):
            near["nearest"] = list(ref.shape.point[:ref.shape.given])
        elif isinstance(ref.shape, CylinderQuery):
            q = ref.shape
            cyl: dict[str, Any] = {"radius": q.radius, "axis": list(q.axis),
                                   "tolerance": q.tolerance}
            if q.centre is not None:
                cyl["centre"] = list(q.centre)
            if q.near is not None:
                cyl["near"] = list(q.near)
            near["cylinder"] = cyl
        out["near"] = near
        out["distance"] = ref.distance
    return out
