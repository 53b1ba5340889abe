"""What a geometry or mesh file holds: physical groups, faces by shape, volumes.

:func:`inspect_file` reads a ``.step``/``.stp`` (lengths converted to the length unit
asked for, metres by default, as ``geometry.build("file", ...)`` converts them to the
spec's), a ``.geo`` (after a refusal of the directives that reach outside the model, see
:func:`geometry.filecheck.check_geo`) or a ``.msh`` into a fresh gmsh model and
describes it.  A ``.geo`` or ``.msh`` is unitless: its coordinates are reported as they
stand, in the unit asked for (the spec's, in which the builder takes them).  Every
length below is in :attr:`FileReport.unit` ("m" or "mm"; written [m] for short):

* the physical groups: dimension, name, tag and number of entities;
* every boundary entity of the CAD (faces of a 3D model, curves of a 2D one): its
  gmsh type (Plane, Cylinder, Cone, Sphere, Torus, BSpline surface, …; Line, Circle,
  …), its measure (area [m²], length [m]), centre of mass [m], bounding box [m], and
  for a cylinder (circle) its axis and radius;
* every cell entity (volume, or face of a 2D model): measure (volume [m³], area [m²]),
  centre of mass [m] and the geometric matrix of inertia ∫ (|x|² I − x xᵀ) dV [m⁵]
  about the origin (multiply by a density for kg m²).

Measures of CAD entities come from OpenCASCADE (``gmsh.model.occ.getMass``: exact for
the B-rep).  A ``.msh`` has no CAD: its measures are integrated over its elements with
their own (possibly curved) geometry, and no axis or radius is fitted.

Cylinder axis and radius: OpenCASCADE's cylinder is parametrised by the angle u and the
axial position v; at a grid of (u, v) samples the points x_i and unit normals n_i are
evaluated.  The axis a is the unit vector orthogonal to every normal (the right singular
vector of [n_i] with the smallest singular value).  With P = I − a aᵀ, each sample obeys
P x_i = c + ρ P n_i for the axis point c (c · a = 0) and the signed radius ρ: a linear
least-squares problem, exact (to round-off) for a true cylinder; r = |ρ|.  Circles of a
2D model are fitted algebraically (x² + y² + D x + E y + F = 0).  The fit residual
(max distance of a sample from the fitted surface, relative to r) is reported.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from fxcb.arrays import FloatArray, IndexArray

SUFFIXES = (".step", ".stp", ".geo", ".msh")
"""File types :func:`inspect_file` reads."""

LENGTH_UNITS = ("m", "mm")
"""Length units a report can be in (those of the spec's unit systems)."""

FIT_SAMPLES = 9
"""Samples per parametric direction for the cylinder / circle fits."""

SHAPE_RTOL = 1e-8
"""A face (curve) of another gmsh type (OpenCASCADE's "Unknown" trimmed surfaces,
BSplines, a Disk's "Ellipse" of equal radii) is reported as a cylinder (circle) when
every fit sample lies on the fitted cylinder (circle) to this fraction of its radius:
far above round-off (~1e-15), far below any real deviation from a cylinder."""

NEAREST_SAMPLES_PER_SIZE = 40
"""Surface-mesh resolution used for the ``samples`` of each face: element size = model
size (bounding-box diagonal) / this number."""



@dataclass(frozen=True)
class PhysicalGroup:
    """A physical group of the file.

    Attributes:
        dim: Dimension of its entities (0–3).
        tag: Physical tag.
        name: Its name ("" if unnamed).
        entities: Number of gmsh entities in it.
    """

    dim: int
    tag: int
    name: str
    entities: int


@dataclass(frozen=True)
class Shape:
    """A boundary entity: a face of a 3D model or a curve of a 2D model.

    Attributes:
        dim: 2 (face) or 1 (curve).
        tag: gmsh entity tag.
        type: gmsh's ``getType`` ("Plane", "Cylinder", "Circle", "Line", …).
        measure: Area [m²] (dim 2) or length [m] (dim 1); None if unknown.
        centre: Centre of mass (3,) [m] of the entity (its area / length); None if
            unknown.
        bbox: (xmin, ymin, zmin, xmax, ymax, zmax) [m].
        axis: Unit axis (3,) of a cylinder or circle, sign-normalised (its largest
            component positive); the normal of a plane; else None.
        radius: Radius [m] of a cylinder or circle (any type whose fit passes
            :data:`SHAPE_RTOL`), else None.
        axis_point: The point of the axis nearest ``centre`` [m] (cylinder / circle).
        fit_residual: Max distance of the fit samples from the fitted cylinder or
            circle relative to the radius (for a cylinder also the max |n · a| of the
            sampled normals).
        groups: Names of the physical groups that hold this entity.
        samples: (n, 3) points on the entity [m] (its surface-mesh nodes), used by the
            ``nearest`` query of :mod:`geometry.select`.
        facets: (m, dim + 1) rows of ``samples`` spanning the entity's surface-mesh
            elements (triangles of a face, segments of a curve; corner nodes only): the
            ``nearest`` query measures the distance to these, so a point on the entity
            is at distance 0 however coarse the sample mesh is against the entity.
    """

    dim: int
    tag: int
    type: str
    measure: float | None
    centre: tuple[float, float, float] | None
    bbox: tuple[float, float, float, float, float, float]
    axis: tuple[float, float, float] | None = None
    radius: float | None = None
    axis_point: tuple[float, float, float] | None = None
    fit_residual: float | None = None
    groups: tuple[str, ...] = ()
    samples: FloatArray = field(default_factory=lambda: np.zeros((0, 3)), compare=False,
                                repr=False)
    facets: IndexArray = field(default_factory=lambda: np.zeros((0, 3), dtype=np.int64),
                               compare=False, repr=False)

    @property
    def kind(self) -> str:
        """"cylinder" (3D) / "circle" (2D) when an axis and radius were fitted."""
        if self.radius is None:
            return self.type.lower()
        return "cylinder" if self.dim == 2 else "circle"

    def as_dict(self) -> dict[str, object]:
        """The record as plain JSON types."""
        out: dict[str, object] = {
            "dim": self.dim, "tag": self.tag, "type": self.type, "measure": self.measure,
            "centre": _list(self.centre), "bbox": list(self.bbox), "groups": list(self.groups),
        }
        if self.radius is not None:
            out.update(radius=self.radius, axis=_list(self.axis),
                       axis_point=_list(self.axis_point), fit_residual=self.fit_residual)
        elif self.axis is not None:
            out["normal"] = _list(self.axis)
        return out


@dataclass(frozen=True)
class Cell:
    """A cell entity: a volume of a 3D model, a face of a 2D model.

    Attributes:
        dim: 3 or 2.
        tag: gmsh entity tag.
        measure: Volume [m³] (area [m²] in 2D); None if unknown.
        centre: Centre of mass (3,) [m] (uniform density); None if unknown.
        inertia: (3, 3) ∫ (|x|² I − x xᵀ) dV [m⁵] about the origin; None if unknown.
    """

    dim: int
    tag: int
    measure: float | None
    centre: tuple[float, float, float] | None
    inertia: tuple[tuple[float, float, float], ...] | None

    def as_dict(self) -> dict[str, object]:
        """The record as plain JSON types."""
        return {"dim": self.dim, "tag": self.tag, "measure": self.measure,
                "centre": _list(self.centre),
                "inertia": None if self.inertia is None else [list(r) for r in self.inertia]}


@dataclass(frozen=True)
class FileReport:
    """Everything :func:`inspect_file` found.

    Attributes:
        path: The file (absolute).
        format: "step", "geo" or "msh".
        dimension: Model dimension (2 or 3).
        unit: Length unit of every number: "m" or "mm" (the ``length_unit`` of
            :func:`inspect_file`; the [m] of the other docstrings stands for it).
        groups: The physical groups, by (dim, tag).
        shapes: The boundary entities (faces in 3D, curves in 2D), by tag.
        cells: The cell entities, by tag.
        bbox: Bounding box of the model [m].
        parameters: A ``.geo``'s ``DefineConstant`` numbers with the values used
            (:class:`geometry.parameters.GeoParameter`, ``default`` = value used).
    """

    path: str
    format: str
    dimension: int
    unit: str
    groups: tuple[PhysicalGroup, ...]
    shapes: tuple[Shape, ...]
    cells: tuple[Cell, ...]
    bbox: tuple[float, float, float, float, float, float]
    parameters: tuple[Any, ...] = ()

    @property
    def size(self) -> float:
        """Diagonal of the bounding box [m] (the scale of geometric tolerances)."""
        b = self.bbox
        return float(math.dist(b[:3], b[3:]))

    def as_record(self) -> dict[str, object]:
        """Every field as plain JSON types, the shapes' samples included (what the gmsh
        child hands back; :meth:`from_record` reads it).
        """
        return {
            "path": self.path, "format": self.format, "dimension": self.dimension,
            "unit": self.unit, "bbox": list(self.bbox),
            "groups": [g.__dict__ for g in self.groups],
            "shapes": [{**{k: (list(v) if isinstance(v, tuple) else v)
                           for k, v in s.__dict__.items() if k not in ("samples", "facets")},
                        "samples": np.asarray(s.samples, float).tolist(),
                        "facets": np.asarray(s.facets, np.int64).tolist(),
                        "facet_nodes": int(np.asarray(s.facets).shape[1])}
                       for s in self.shapes],
            "cells": [c.as_dict() for c in self.cells],
            "parameters": [q.as_dict() for q in self.parameters],
        }

    @staticmethod
    def from_record(rec: dict[str, Any]) -> FileReport:
        """The report of :meth:`as_record` (types checked: the record comes from
        another process).

        Raises:
            ValueError, TypeError, KeyError: a record that is not one.
        """
        from .parameters import GeoParameter

        def floats(v: Any, n: int | None = None) -> tuple[float, ...]:
            out = tuple(float(x) for x in v)
            if n is not None and len(out) != n:
                raise ValueError("wrong length")
            return out

        def opt(v: Any, n: int | None = None) -> Any:
            return None if v is None else floats(v, n)

        def num(v: Any) -> float | None:
            return None if v is None else float(v)

        shapes = []
        for s in rec["shapes"]:
            samples = np.asarray(s["samples"], float).reshape(-1, 3)
            shapes.append(Shape(
                dim=int(s["dim"]), tag=int(s["tag"]), type=str(s["type"]),
                measure=num(s["measure"]), centre=opt(s["centre"], 3),
                bbox=floats(s["bbox"], 6),  # type: ignore[arg-type]
                axis=opt(s["axis"], 3), radius=num(s["radius"]),
                axis_point=opt(s["axis_point"], 3), fit_residual=num(s["fit_residual"]),
                groups=tuple(str(g) for g in s["groups"]), samples=samples,
                facets=np.asarray(s.get("facets", []), np.int64).reshape(
                    -1, int(s.get("facet_nodes", 3)))))
        cells = [Cell(dim=int(c["dim"]), tag=int(c["tag"]), measure=num(c["measure"]),
                      centre=opt(c["centre"], 3),
                      inertia=None if c["inertia"] is None else
                      tuple(floats(r, 3) for r in c["inertia"]))  # type: ignore[misc]
                 for c in rec["cells"]]
        params = [GeoParameter(name=str(q["name"]), key=str(q["key"]),
                               default=float(q["default"]), minimum=num(q["min"]),
                               maximum=num(q["max"]),
                               choices=tuple(float(x) for x in q["choices"]))
                  for q in rec["parameters"]]
        fmt = str(rec["format"])
        if fmt not in ("step", "geo", "msh") or str(rec["unit"]) not in LENGTH_UNITS:
            raise ValueError("bad format or unit")
        return FileReport(
            path=str(rec["path"]), format=fmt, dimension=int(rec["dimension"]),
            unit=str(rec["unit"]),
            groups=tuple(PhysicalGroup(int(g["dim"]), int(g["tag"]), str(g["name"]),
                                       int(g["entities"])) for g in rec["groups"]),
            shapes=tuple(shapes), cells=tuple(cells), bbox=floats(rec["bbox"], 6),  # type: ignore[arg-type]
            parameters=tuple(params))

    def as_dict(self) -> dict[str, object]:
        """The record as plain JSON types."""
        return {
            "path": self.path, "format": self.format, "dimension": self.dimension,
            "unit": self.unit, "bbox": list(self.bbox),
            "groups": [g.__dict__ for g in self.groups],
            "shapes": [s.as_dict() for s in self.shapes],
            "cells": [c.as_dict() for c in self.cells],
            "parameters": [q.as_dict() for q in self.parameters],
        }


def _list(v: Any) -> list[float] | None:
    return None if v is None else [float(x) for x in v]


# ------------------------------------------------------------------------------ .geo


# --------------------------------------------------------------------------- reading


def inspect_file(path: str | Path, parameters: dict[str, float] | None = None,
                 length_unit: str = "m", trust: bool = False) -> FileReport:
    """Read ``path`` and describe it (see the module docstring).

    A ``.geo`` (after :func:`geometry.filecheck.check_geo`) or a STEP file is read by
    gmsh in a confined child process (:mod:`geometry.confine`) that hands back the
    report; a ``.msh`` is read in this process.

    Args:
        path: A ``.step``/``.stp``, ``.geo`` or ``.msh`` file.
        parameters: For a ``.geo``: values of its ``DefineConstant`` parameters (see
            :func:`geometry.parameters.set_parameters`).
        length_unit: "m" or "mm": the unit a STEP file is converted to (the spec's
            length unit, ``geometry.build("file", ...)``'s ``length_unit``), and the
            unit the report states for the unitless ``.geo``/``.msh``.
        trust: The spec's ``geometry.trust_geo_code``: a ``.geo`` may use the whole
            language (it still runs in the child).

    Returns:
        The report (for a ``.msh``, gmsh's current model is left holding the file).

    Raises:
        FileNotFoundError: the file does not exist (message names it).
        ValueError: an unsupported suffix, a refused ``.geo`` directive, or a file gmsh
            cannot read (one line naming the file).
    """
    if length_unit not in LENGTH_UNITS:
        raise ValueError(f"length unit must be one of {', '.join(LENGTH_UNITS)}, got "
                         f"{length_unit!r}")
    p = Path(path).expanduser().absolute()
    suffix = p.suffix.lower()
    if suffix not in SUFFIXES:
        from .fromfile import unsupported

        raise ValueError(unsupported(p) or f"{p}: unsupported file type {p.suffix!r}")
    if not p.is_file():
        raise FileNotFoundError(f"{p}: no such file")
    if suffix == ".msh":
        return inspect_here(p, None, length_unit)
    if suffix == ".geo":
        from .filecheck import check_geo

        check_geo(p, trust=trust)        # a .geo is a program: the reader's own refusal
    from .confine import run

    result, _ = run("inspect", p, trust, values=dict(parameters or {}),
                    length_unit=length_unit)
    try:
        report = FileReport.from_record(result["report"])
    except (KeyError, TypeError, ValueError, IndexError):
        raise ValueError(f"{p}: the gmsh process handed back an unreadable report") from None
    return replace(report, path=str(p))


def inspect_here(p: Path, parameters: dict[str, float] | None, length_unit: str) -> FileReport:
    """:func:`inspect_file` in this process (the child's part for a ``.geo`` or STEP).

    gmsh's current model is left holding the file.
    """
    import gmsh

    from .common import ensure_session, run_gmsh

    fmt = {".stp": "step"}.get(p.suffix.lower(), p.suffix.lower()[1:])
    from .parameters import onelab_values, read_onelab, resolve

    values = resolve(p, parameters) if parameters else {}
    ensure_session()
    gmsh.clear()
    gmsh.model.add(p.stem or "file")
    try:
        with onelab_values(p, values):
            if fmt == "step":
                gmsh.option.setString("Geometry.OCCTargetUnit", length_unit.upper())
            try:
                errors = run_gmsh(lambda: gmsh.merge(str(p)))
            finally:
                gmsh.option.setString("Geometry.OCCTargetUnit", "")
            geo_parameters = read_onelab() if fmt == "geo" else ()
    except ValueError:
        raise
    except Exception as exc:  # gmsh raises plain Exception
        raise ValueError(f"{p}: gmsh could not read the file: {exc}") from None
    if errors:
        raise ValueError(f"{p}: gmsh could not read the file: {errors[0]}")
    dimension = gmsh.model.getDimension()
    if dimension not in (2, 3):
        raise ValueError(f"{p}: expected a 2D or 3D model, got dimension {dimension}")
    try:
        return _describe(p, fmt, dimension, geo_parameters, length_unit)
    except Exception as exc:
        raise ValueError(f"{p}: could not describe the model: {exc}") from None


def _describe(p: Path, fmt: str, dimension: int, parameters: tuple[Any, ...],
              unit: str) -> FileReport:
    import gmsh

    groups = []
    names_of: dict[tuple[int, int], list[str]] = {}
    for dim, tag in gmsh.model.getPhysicalGroups():
        name = gmsh.model.getPhysicalName(dim, tag)
        ents = [int(e) for e in gmsh.model.getEntitiesForPhysicalGroup(dim, tag)]
        groups.append(PhysicalGroup(int(dim), int(tag), name, len(ents)))
        for e in ents:
            names_of.setdefault((dim, e), []).append(name or f"group_{dim}_{tag}")
    cad = fmt != "msh" and _has_occ(dimension)
    box = _bbox(-1, -1, fmt == "msh")
    size = math.dist(box[:3], box[3:])
    samples = _surface_samples(dimension - 1, size) if fmt != "msh" else _mesh_nodes(dimension - 1)
    shapes = []
    none = (np.zeros((0, 3)), np.zeros((0, dimension), dtype=np.int64))
    for _, tag in gmsh.model.getEntities(dimension - 1):
        shapes.append(_shape(dimension - 1, int(tag), cad, tuple(names_of.get((dimension - 1, tag), ())),
                             samples.get(int(tag), none), fmt == "msh"))
    cells = [_cell(dimension, int(tag), cad) for _, tag in gmsh.model.getEntities(dimension)]
    return FileReport(path=str(p), format=fmt, dimension=dimension, unit=unit,
                      groups=tuple(groups), shapes=tuple(shapes), cells=tuple(cells),
                      bbox=box, parameters=parameters)  # type: ignore[arg-type]


def _has_occ(dimension: int) -> bool:
    """True if the model's entities live in the OpenCASCADE kernel (getMass works)."""
    import gmsh

    ents = gmsh.model.getEntities(dimension)
    if not ents:
        return False
    try:
        gmsh.model.occ.getMass(*ents[0])
        return True
    except Exception:
        return False


def _surface_samples(dim: int, size: float) -> dict[int, tuple[FloatArray, IndexArray]]:
    """Mesh the model up to ``dim`` coarsely and return each entity's node coordinates
    (boundary included) and elements (:func:`_mesh_nodes`); the mesh is cleared
    afterwards.
    """
    import gmsh

    from .common import run_gmsh

    gmsh.option.setNumber("Mesh.MeshSizeMax", size / NEAREST_SAMPLES_PER_SIZE)
    gmsh.option.setNumber("Mesh.MeshSizeMin", 0.0)
    errors = run_gmsh(lambda: gmsh.model.mesh.generate(dim))
    out = {} if errors else _mesh_nodes(dim)
    gmsh.model.mesh.clear()
    return out


def _mesh_nodes(dim: int) -> dict[int, tuple[FloatArray, IndexArray]]:
    """Per entity of dimension ``dim``: its mesh nodes (n, 3) [m], boundary included,
    and its elements as rows of corner-node indices into them (m, dim + 1); a
    quadrangle is split into two triangles, higher-order nodes are left out.
    """
    import gmsh

    out = {}
    for _, tag in gmsh.model.getEntities(dim):
        node_tags, xyz, _ = gmsh.model.mesh.getNodes(dim, tag, includeBoundary=True)
        tags = np.asarray(node_tags, dtype=np.int64)
        order = np.argsort(tags)
        rows: list[IndexArray] = []
        types, _, enodes = gmsh.model.mesh.getElements(dim, tag)
        for etype, nodes in zip(types, enodes, strict=True):
            props = gmsh.model.mesh.getElementProperties(int(etype))
            edim, n_nodes, n_corner = int(props[1]), int(props[3]), int(props[5])
            if edim != dim or n_corner not in (2, 3, 4):
                continue
            conn = np.asarray(nodes, dtype=np.int64).reshape(-1, n_nodes)[:, :n_corner]
            at = np.clip(np.searchsorted(tags[order], conn), 0, max(tags.size - 1, 0))
            ids = np.where(tags[order][at] == conn, order[at], -1) if tags.size else conn * 0 - 1
            if n_corner == 4:                       # quadrangle → two triangles
                ids = np.vstack([ids[:, [0, 1, 2]], ids[:, [0, 2, 3]]])
            rows.append(ids[np.all(ids >= 0, axis=1)])
        facets = np.vstack(rows) if rows else np.zeros((0, dim + 1), dtype=np.int64)
        out[int(tag)] = (np.asarray(xyz, float).reshape(-1, 3), facets)
    return out


def _bbox(dim: int, tag: int, from_mesh: bool) -> tuple[float, ...]:
    """Bounding box of an entity (-1, -1: the model) from the CAD or the mesh nodes."""
    import gmsh

    if not from_mesh:
        return tuple(float(v) for v in gmsh.model.getBoundingBox(dim, tag))
    _, xyz, _ = gmsh.model.mesh.getNodes(dim, tag, includeBoundary=True, returnParametricCoord=False)
    x = np.asarray(xyz, float).reshape(-1, 3)
    if not len(x):
        return (0.0,) * 6
    return tuple(float(v) for v in (*x.min(axis=0), *x.max(axis=0)))


def _shape(dim: int, tag: int, cad: bool, groups: tuple[str, ...],
           mesh: tuple[FloatArray, IndexArray], from_mesh: bool) -> Shape:
    import gmsh

    kind = gmsh.model.getType(dim, tag)
    bbox = _bbox(dim, tag, from_mesh)
    measure: float | None
    centre: tuple[float, ...] | None
    if cad:
        measure = float(gmsh.model.occ.getMass(dim, tag))
        centre = tuple(float(v) for v in gmsh.model.occ.getCenterOfMass(dim, tag))
    else:
        measure, centre, _ = _integrate_mesh(dim, tag)
    axis = radius = axis_point = residual = None
    if cad and dim == 2 and kind not in ("Plane", "Sphere", "Cone", "Torus"):
        fit = _fit_cylinder(tag, centre)
        if kind == "Cylinder" or fit[3] <= SHAPE_RTOL:
            axis, radius, axis_point, residual = fit
    elif cad and dim == 1 and kind != "Line":
        fit = _fit_circle(tag)
        if kind == "Circle" or fit[3] <= SHAPE_RTOL:
            axis, radius, axis_point, residual = fit
    elif kind == "Plane" and dim == 2:
        lo, hi = gmsh.model.getParametrizationBounds(2, tag)
        n = np.asarray(gmsh.model.getNormal(tag, [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2]))
        axis = _sign_free(n / np.linalg.norm(n))
    return Shape(dim=dim, tag=tag, type=kind, measure=measure, centre=centre,  # type: ignore[arg-type]
                 bbox=bbox, axis=axis, radius=radius, axis_point=axis_point,  # type: ignore[arg-type]
                 fit_residual=residual, groups=groups, samples=mesh[0], facets=mesh[1])


def _cell(dim: int, tag: int, cad: bool) -> Cell:
    import gmsh

    measure: float | None
    centre: tuple[float, ...] | None
    inertia: FloatArray | None
    if cad:
        measure = float(gmsh.model.occ.getMass(dim, tag))
        centre = tuple(float(v) for v in gmsh.model.occ.getCenterOfMass(dim, tag))
        inertia = np.asarray(gmsh.model.occ.getMatrixOfInertia(dim, tag), float).reshape(3, 3)
    else:
        measure, centre, inertia = _integrate_mesh(dim, tag)
    rows = None if inertia is None else tuple(
        (float(r[0]), float(r[1]), float(r[2])) for r in inertia)
    return Cell(dim=dim, tag=tag, measure=measure, centre=centre,  # type: ignore[arg-type]
                inertia=rows)


def _integrate_mesh(dim: int, tag: int) -> tuple[float | None, tuple[float, ...] | None, FloatArray | None]:
    """∫ 1, ∫ x / ∫ 1 and ∫ (|x|² I − x xᵀ) over the entity's elements (Gauss rule of
    order 4 on each element's own geometry); None if it has no elements.
    """
    import gmsh

    total, first, second = 0.0, np.zeros(3), np.zeros((3, 3))
    types = gmsh.model.mesh.getElementTypes(dim, tag)
    for etype in types:
        local, weights = gmsh.model.mesh.getIntegrationPoints(etype, "Gauss4")
        _, det, coord = gmsh.model.mesh.getJacobians(etype, local, tag)
        w = np.abs(np.asarray(det)).reshape(-1, len(weights)) * np.asarray(weights)[None, :]
        x = np.asarray(coord).reshape(-1, len(weights), 3)
        total += float(w.sum())
        first += np.einsum("eq,eqi->i", w, x)
        second += np.einsum("eq,eqi,eqj->ij", w, x, x)
    if not len(types) or total <= 0.0:
        return None, None, None
    inertia = np.trace(second) * np.eye(3) - second
    return total, tuple(float(v) for v in first / total), inertia


def _sign_free(a: FloatArray) -> tuple[float, float, float]:
    """The unit vector with its largest-magnitude component made positive (exact zeros
    for components below 1e-14).
    """
    a = np.where(np.abs(a) < 1e-14, 0.0, a)
    a = a / np.linalg.norm(a)
    k = int(np.argmax(np.abs(a)))
    return tuple(float(v) for v in (a if a[k] > 0 else -a))  # type: ignore[return-value]


def _grid(dim: int, tag: int) -> list[float]:
    import gmsh

    lo, hi = gmsh.model.getParametrizationBounds(dim, tag)
    steps = (np.arange(FIT_SAMPLES) + 0.5) / FIT_SAMPLES
    if dim == 1:
        return list(lo[0] + steps * (hi[0] - lo[0]))
    return [float(v) for su in steps for sv in steps
            for v in (lo[0] + su * (hi[0] - lo[0]), lo[1] + sv * (hi[1] - lo[1]))]


def _fit_cylinder(tag: int, centre: tuple[float, ...] | None
                  ) -> tuple[tuple[float, ...], float, tuple[float, ...], float]:
    import gmsh

    uv = _grid(2, tag)
    x = np.asarray(gmsh.model.getValue(2, tag, uv)).reshape(-1, 3)
    n = np.asarray(gmsh.model.getNormal(tag, uv)).reshape(-1, 3)
    n /= np.linalg.norm(n, axis=1)[:, None]
    axis = np.linalg.svd(n)[2][-1]
    proj = np.eye(3) - np.outer(axis, axis)
    q, m = x @ proj, n @ proj
    rows = np.zeros((3 * len(x), 4))
    rows[:, :3] = np.tile(np.eye(3), (len(x), 1))
    rows[:, 3] = m.ravel()
    sol = np.linalg.lstsq(rows, q.ravel(), rcond=None)[0]
    c, rho = sol[:3], float(sol[3])
    radius = abs(rho)
    dist = np.linalg.norm(q - c[None, :], axis=1)
    # distance from the cylinder, and normals that are not radial (a cone, a torus)
    residual = float(max(np.max(np.abs(dist - radius)) / radius, np.max(np.abs(n @ axis))))
    ref = np.asarray(centre if centre is not None else x.mean(axis=0))
    point = c + axis * float((ref - c) @ axis)
    return _sign_free(axis), radius, tuple(float(v) for v in point), residual


def _fit_circle(tag: int) -> tuple[tuple[float, ...], float, tuple[float, ...], float]:
    import gmsh

    x = np.asarray(gmsh.model.getValue(1, tag, _grid(1, tag))).reshape(-1, 3)
    a = np.column_stack([x[:, 0], x[:, 1], np.ones(len(x))])
    d, e, f = np.linalg.lstsq(a, -(x[:, 0] ** 2 + x[:, 1] ** 2), rcond=None)[0]
    c = np.array([-d / 2, -e / 2])
    radius = float(math.sqrt(max(c @ c - f, 0.0)))
    residual = float(np.max(np.abs(np.linalg.norm(x[:, :2] - c, axis=1) - radius)) / radius)
    return (0.0, 0.0, 1.0), radius, (float(c[0]), float(c[1]), 0.0), residual


# ---------------------------------------------------------------------------- output


def format_report(report: FileReport) -> str:
    """A plain-text table of the report for people (lengths in the report's unit)."""
    u = report.unit
    lines = [f"{report.path}: {report.format.upper()}, {report.dimension}D, lengths in {u} "
             f"(bounding box {_fmt(report.bbox[:3])} – {_fmt(report.bbox[3:])})", ""]
    if report.parameters:
        lines.append("parameters (DefineConstant; set with geometry.parameters.<key>):")
        for q in report.parameters:
            bounds = "" if q.minimum is None and q.maximum is None else \
                f"  [{_num(q.minimum)}, {_num(q.maximum)}]"
            lines.append(f"  {q.key} = {q.default:.9g}{bounds}  ({q.name})")
        lines.append("")
    lines.append("physical groups:")
    if report.groups:
        lines.append(f"  {'dim':>3}  {'tag':>4}  {'entities':>8}  name")
        for g in report.groups:
            lines.append(f"  {g.dim:>3}  {g.tag:>4}  {g.entities:>8}  {g.name or '(unnamed)'}")
    else:
        lines.append("  none")
    word = "faces" if report.dimension == 3 else "curves"
    munit = f"{u}²" if report.dimension == 3 else u
    lines += ["", f"{word} ({'area' if report.dimension == 3 else 'length'} [{munit}], "
                  f"centre [{u}]; cylinders/circles: radius [{u}], axis):"]
    lines.append(f"  {'tag':>4}  {'type':<16} {'measure':>12}  {'centre':<34} shape")
    for s in report.shapes:
        if s.radius is not None:
            extra = (f"r = {s.radius:.6g}, axis {_fmt(s.axis)} through {_fmt(s.axis_point)}")
        elif s.axis is not None:
            extra = f"normal {_fmt(s.axis)}"
        else:
            extra = ""
        if s.groups:
            extra += ("; " if extra else "") + "groups " + ", ".join(s.groups)
        lines.append(f"  {s.tag:>4}  {s.type:<16} {_num(s.measure):>12}  "
                     f"{_fmt(s.centre):<34} {extra}".rstrip())
    cw = "volumes" if report.dimension == 3 else "surfaces"
    cu = f"{u}³" if report.dimension == 3 else f"{u}²"
    lines += ["", f"{cw} (measure [{cu}], centre of mass [{u}]):"]
    for c in report.cells:
        lines.append(f"  {c.tag:>4}  {_num(c.measure):>12}  {_fmt(c.centre)}")
    if report.cells and all(c.measure is not None for c in report.cells):
        lines.append(f"  total {sum(c.measure for c in report.cells):.9g} {cu}")  # type: ignore[misc]
    return "\n".join(lines)


def _num(v: float | None) -> str:
    return "-" if v is None else f"{v:.6g}"


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    return "(" + ", ".join(f"{(0.0 if abs(x) < 1e-15 else x):.6g}" for x in v) + ")"
