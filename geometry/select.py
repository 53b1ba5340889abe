"""Faces chosen by shape instead of by tag (pure functions on :mod:`geometry.inspect`
shapes, no gmsh).

STEP face numbers change when the CAD changes; a bore's radius and axis do not.  Two
queries, as an interface table of a spec would give them::

    cylinder = { radius = 0.011, axis = [0, 0, 1] }                  # + optional keys
    cylinder = { radius = 0.011, axis = [0, 0, 1], centre = [0, 0, 0] }
    cylinder = { radius = 0.011, axis = [0, 0, 1], near = [0.15, 0, 0], tolerance = 1e-3 }
    nearest = [0.15, 0.0, 0.01]

``cylinder`` matches faces of type Cylinder (circles in 2D) whose radius r satisfies
|r − radius| ≤ tolerance · radius and whose axis a satisfies |a × axis| ≤ tolerance
(sign-free: an axis and its opposite are the same).  ``centre`` keeps the cylinders
whose axis line passes within tolerance · (model size) of the point; ``near`` keeps the
one whose axis line passes nearest to the point.  Faces of one cylinder (same axis
line and radius; CAD often splits a bore into two half-faces) are returned together.

``nearest`` returns the face (curve in 2D) nearest the point, measured to the face's
surface-mesh elements (triangles, segments in 2D; spacing 1/40 of the model size): a
point on a planar face is at distance 0 from it however narrow the face, and its
neighbours at their true distance.

The default tolerance, 1e-3, absorbs CAD export and unit-conversion round-off
(~1e-9 relative) and a nominal radius written with four significant digits, and still
separates standard bore sizes (which differ by more than 1 %).
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np

from fxcb.arrays import FloatArray, IndexArray

from .inspect import Shape

DEFAULT_TOLERANCE = 1e-3
"""Relative tolerance of the ``cylinder`` query (radius: relative; axis: |a × b|)."""

CYLINDER_KEYS = ("radius", "axis", "centre", "near", "tolerance")
QUERY_KEYS = ("cylinder", "nearest")


@dataclass(frozen=True)
class CylinderQuery:
    """Faces on a cylinder of given radius [model length unit] and axis direction (see module doc)."""

    radius: float
    axis: tuple[float, float, float]
    centre: tuple[float, float, float] | None = None
    near: tuple[float, float, float] | None = None
    tolerance: float = DEFAULT_TOLERANCE


@dataclass(frozen=True)
class NearestQuery:
    """The face nearest a point [model length unit]; ``given``: the number of
    coordinates written (2 only on a 2D part, whose z is 0).
    """

    point: tuple[float, float, float]
    given: int = 3


Query = CylinderQuery | NearestQuery


def parse_query(key: str, table: Mapping[str, object]) -> Query:
    """The query of an interface table (``cylinder = {...}`` or ``nearest = [...]``).

    Args:
        key: The table's spec key, e.g. "interfaces.small" (for messages).
        table: The keys of the table that are queries (others are ignored).

    Raises:
        ValueError: naming ``{key}.cylinder.<k>`` or ``{key}.nearest``.
    """
    given = [k for k in QUERY_KEYS if k in table]
    if len(given) != 1:
        raise ValueError(f"{key}: give exactly one of cylinder, nearest (got "
                         f"{', '.join(given) or 'none'})")
    if given[0] == "nearest":
        value = table["nearest"]
        count = len(value) if isinstance(value, Sequence) and not isinstance(value, str) else 3
        return NearestQuery(_point(value, f"{key}.nearest"), given=count)
    cyl = table["cylinder"]
    if not isinstance(cyl, Mapping):
        raise ValueError(f"{key}.cylinder must be a table like {{ radius = 0.011, "
                         f"axis = [0, 0, 1] }}, got {cyl!r}")
    for k in cyl:
        if k not in CYLINDER_KEYS:
            raise ValueError(f"{key}.cylinder.{k}: unknown key (valid: {', '.join(CYLINDER_KEYS)})")
    for k in ("radius", "axis"):
        if k not in cyl:
            raise ValueError(f"{key}.cylinder.{k}: required")
    radius = _number(cyl["radius"], f"{key}.cylinder.radius")
    if not radius > 0:
        raise ValueError(f"{key}.cylinder.radius must be positive, got {cyl['radius']!r}")
    axis = np.asarray(_point(cyl["axis"], f"{key}.cylinder.axis"))
    if not np.linalg.norm(axis) > 0:
        raise ValueError(f"{key}.cylinder.axis must be a non-zero vector")
    tol = _number(cyl.get("tolerance", DEFAULT_TOLERANCE), f"{key}.cylinder.tolerance")
    if not 0 < tol < 0.5:
        raise ValueError(f"{key}.cylinder.tolerance must lie in (0, 0.5), got {tol!r}")
    if "centre" in cyl and "near" in cyl:
        raise ValueError(f"{key}.cylinder: give centre or near, not both")
    return CylinderQuery(
        radius=radius, axis=tuple(float(v) for v in axis / np.linalg.norm(axis)),  # type: ignore[arg-type]
        centre=_point(cyl["centre"], f"{key}.cylinder.centre") if "centre" in cyl else None,
        near=_point(cyl["near"], f"{key}.cylinder.near") if "near" in cyl else None,
        tolerance=tol)


def select_faces(shapes: Sequence[Shape], query: Query, key: str,
                 size: float | None = None) -> tuple[int, ...]:
    """The tags of the faces (curves in 2D) that ``query`` selects, sorted.

    Args:
        shapes: The boundary entities of :class:`geometry.inspect.FileReport`.
        query: From :func:`parse_query` (or built directly).
        key: The spec key of the query, e.g. "interfaces.small", for messages.
        size: Model size [model length unit] (scale of the point tolerances); default: the diagonal of
            the shapes' combined bounding box.

    Raises:
        ValueError: one line naming ``key`` when no face or faces of several cylinders
            match, listing the candidates.
    """
    if size is None:
        size = _size(shapes)
    if isinstance(query, NearestQuery):
        return _nearest(shapes, query, key, size)
    return _cylinder(shapes, query, key, size)


def _cylinder(shapes: Sequence[Shape], q: CylinderQuery, key: str, size: float) -> tuple[int, ...]:
    want = np.asarray(q.axis)
    cylinders = [s for s in shapes if s.radius is not None and s.axis is not None]
    what = f"{key}.cylinder"
    desc = f"radius {q.radius:g}, axis {_fmt(q.axis)}"

    def matches(s: Shape) -> bool:
        a = np.asarray(s.axis)
        return (abs(s.radius - q.radius) <= q.tolerance * q.radius  # type: ignore[operator]
                and float(np.linalg.norm(np.cross(a, want))) <= q.tolerance)

    found = [s for s in cylinders if matches(s)]
    if q.centre is not None:
        desc += f", axis through {_fmt(q.centre)}"
        found = [s for s in found if _axis_distance(s, q.centre) <= q.tolerance * size]
    if not found:
        raise ValueError(f"{what}: no face matches {desc} (tolerance {q.tolerance:g}); "
                         f"{_candidates(cylinders)}")
    families = _families(found, q.tolerance, size)
    if len(families) > 1 and q.near is not None:
        dist = [min(_axis_distance(s, q.near) for s in fam) for fam in families]
        order = np.argsort(dist)
        if dist[order[1]] - dist[order[0]] <= q.tolerance * size:
            raise ValueError(f"{what}: near = {_fmt(q.near)} is equally near several "
                             f"matching cylinders; {_candidates(found)}")
        families = [families[int(order[0])]]
    if len(families) > 1:
        raise ValueError(f"{what}: {len(families)} different cylinders match {desc}; add "
                         f"centre = [x, y, z] or near = [x, y, z]; {_candidates(found)}")
    return tuple(sorted(s.tag for s in families[0]))


def _nearest(shapes: Sequence[Shape], q: NearestQuery, key: str, size: float) -> tuple[int, ...]:
    p = np.asarray(q.point)
    if q.given == 2 and any(s.dim == 2 for s in shapes):      # faces: a 3D part
        raise ValueError(f"{key}.nearest: two coordinates {_fmt(q.point[:2])} on a 3D part; "
                         "give [x, y, z]")
    dist = []
    for s in shapes:
        if len(s.facets):
            dist.append(facet_distance(s.samples, s.facets, p))
            continue
        pts = s.samples if len(s.samples) else (np.asarray([s.centre]) if s.centre else None)
        dist.append(np.inf if pts is None else float(np.min(np.linalg.norm(pts - p, axis=1))))
    if not shapes or not np.isfinite(min(dist)):
        raise ValueError(f"{key}.nearest: the model has no faces to choose from")
    order = np.argsort(dist)
    best = shapes[int(order[0])]
    spacing = size / 40.0
    if len(order) > 1 and dist[order[1]] - dist[order[0]] <= 1e-9 * size:
        ties = [shapes[int(i)] for i in order if dist[i] - dist[order[0]] <= 1e-9 * size]
        raise ValueError(f"{key}.nearest: the point {_fmt(q.point)} is equally near faces "
                         f"{', '.join(str(s.tag) for s in ties)} (an edge between them?); "
                         "move it onto the face you mean")
    if dist[order[0]] > 0.1 * size + spacing:
        raise ValueError(f"{key}.nearest: the point {_fmt(q.point)} is {dist[order[0]]:.3g} "
                         f"from the nearest face ({best.tag}), far outside the body (size "
                         f"{size:.3g})")
    return (best.tag,)


def facet_distance(nodes: FloatArray, facets: IndexArray, p: FloatArray) -> float:
    """Distance [model length unit] from ``p`` (3,) to the union of mesh elements:
    segments (facets (m, 2)) or triangles (facets (m, 3)) with corners ``nodes`` (n, 3).

    A triangle's closest point is the projection of p on its plane when that lies
    inside (barycentric coordinates all ≥ 0), else the closest point of its three edges;
    a segment's is p's projection clamped to [0, 1] along it.
    """
    x = np.asarray(nodes, float)[np.asarray(facets, dtype=np.int64)]   # (m, c, 3)
    p = np.asarray(p, float)
    if x.shape[1] == 2:
        return float(_segment_distance(x[:, 0], x[:, 1], p).min())
    a, b, c = x[:, 0], x[:, 1], x[:, 2]
    edges = np.minimum(np.minimum(_segment_distance(a, b, p), _segment_distance(b, c, p)),
                       _segment_distance(c, a, p))
    n = np.cross(b - a, c - a)
    area2 = np.einsum("ij,ij->i", n, n)
    ok = area2 > 0
    inside = np.full(len(x), np.inf)
    if np.any(ok):
        nn = n[ok] / np.sqrt(area2[ok])[:, None]
        h = np.einsum("ij,ij->i", p - a[ok], nn)
        q = p - h[:, None] * nn                    # projection on the plane
        # barycentric signs: q on the inner side of each edge
        s1 = np.einsum("ij,ij->i", np.cross(b[ok] - a[ok], q - a[ok]), nn)
        s2 = np.einsum("ij,ij->i", np.cross(c[ok] - b[ok], q - b[ok]), nn)
        s3 = np.einsum("ij,ij->i", np.cross(a[ok] - c[ok], q - c[ok]), nn)
        hit = (s1 >= 0) & (s2 >= 0) & (s3 >= 0)
        inside[np.flatnonzero(ok)[hit]] = np.abs(h[hit])
    return float(np.minimum(edges, inside).min())


def _segment_distance(a: FloatArray, b: FloatArray, p: FloatArray) -> FloatArray:
    """Distances (m,) from p (3,) to the segments a→b (m, 3 each)."""
    d = b - a
    dd = np.einsum("ij,ij->i", d, d)
    t = np.where(dd > 0, np.einsum("ij,ij->i", p - a, d) / np.where(dd > 0, dd, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    return cast(FloatArray, np.linalg.norm(a + t[:, None] * d - p, axis=1))


def _families(found: Sequence[Shape], tol: float, size: float) -> list[list[Shape]]:
    """Group faces that lie on one cylinder (same radius, parallel axes, same line)."""
    families: list[list[Shape]] = []
    for s in found:
        for fam in families:
            f = fam[0]
            same = (abs(s.radius - f.radius) <= tol * f.radius  # type: ignore[operator]
                    and float(np.linalg.norm(np.cross(s.axis, f.axis))) <= tol  # type: ignore[arg-type]
                    and _axis_distance(s, f.axis_point) <= tol * size)  # type: ignore[arg-type]
            if same:
                fam.append(s)
                break
        else:
            families.append([s])
    return families


def _axis_distance(s: Shape, point: Sequence[float]) -> float:
    """Distance [model length unit] from ``point`` to the axis line of a cylinder face."""
    a = np.asarray(s.axis)
    d = np.asarray(point, float) - np.asarray(s.axis_point)
    return float(np.linalg.norm(d - a * (d @ a)))


def _candidates(cylinders: Sequence[Shape]) -> str:
    if not cylinders:
        return "the model has no cylindrical faces"
    items = [f"{s.tag}: r {s.radius:.6g}, axis {_fmt(s.axis)} through {_fmt(s.axis_point)}"
             for s in cylinders]
    return "cylindrical faces: " + "; ".join(items)


def _size(shapes: Sequence[Shape]) -> float:
    if not shapes:
        return 1.0
    b = np.array([s.bbox for s in shapes])
    return float(math.dist(b[:, :3].min(axis=0), b[:, 3:].max(axis=0))) or 1.0


def _number(value: object, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{key} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{key} must be finite, got {value!r}")
    return v


def _point(value: object, key: str) -> tuple[float, float, float]:
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or len(value) not in (2, 3):
        raise ValueError(f"{key} must be [x, y, z], got {value!r}")
    p = [_number(v, key) for v in value]
    return (p[0], p[1], p[2] if len(p) == 3 else 0.0)


def _fmt(v: Sequence[float] | None) -> str:
    if v is None:
        return "-"
    return "(" + ", ".join(f"{(0.0 if abs(x) < 1e-12 else x):.4g}" for x in v) + ")"
