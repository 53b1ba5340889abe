"""Local mesh refinement (``[[mesh.refine]]``): a smaller element size in a region.

Each :class:`Refinement` is an element size s and one region:

* ``box``: the axis-aligned box [min, max], size s inside;
* ``ball``: the ball |x − c| ≤ r, size s inside;
* ``cylinder``: |(x − c) − ((x − c)·a) a| ≤ r with |(x − c)·a| ≤ length / 2 (a the
  unit axis; without ``length`` the cylinder is unbounded along a), size s inside;
* ``near``: within ``distance`` d of the boundary entities of a physical group (or of
  the faces a shape query chose): the size grows linearly from s at distance 0 to
  ``mesh.size`` H at distance d, h(δ) = s + (H − s) δ / d.

gmsh builds them as fields (Box, Ball, Cylinder; Distance + Threshold) combined with
``mesh.size`` by a Min field set as the background mesh, in the process that meshes
(:mod:`geometry.confine_child`).  Only data crosses to that process: the refinements
as JSON records (:meth:`Refinement.record`), in the gmsh model's length unit (a STEP
file is meshed in metres: lengths are divided by the spec units per model unit).

Element-count estimate (:func:`refined_cells`), checked before meshing against the
memory (:func:`fxcb.budget.check_cells`): a mesh of size h has about 1/h^g cells per
unit measure (g = 2, 3); a refinement adds, over the part of its region inside the
body, (1/s^g − 1/H^g) per unit measure.  The region's share of the body's bounding box
is sampled on a grid (:data:`SAMPLES` points per direction) and multiplied by the
body's fill of its box; a ``near`` region is the group's boundary measure A times the
graded layer, ∫₀^d (h(δ)^-g − H^-g) dδ (one side: the body's).  Like every estimate of
:mod:`fxcb.budget` it is on the low side, so only a mesh that cannot fit is refused;
the real node count is checked after meshing (:func:`fxcb.budget.check_dofs`).
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["KEYS", "REGIONS", "Refinement", "add_fields", "refined_cells"]

REGIONS = ("box", "ball", "cylinder", "near")
"""The region keys of one ``[[mesh.refine]]`` entry (exactly one of them)."""

KEYS = ("size", *REGIONS, "distance")
"""Every key of one ``[[mesh.refine]]`` entry."""

SAMPLES = 48
"""Grid points per direction of the region-volume sampling of :func:`refined_cells`."""

DISTANCE_SAMPLING = 100
"""Points per curve of gmsh's Distance field (``NNodesByEdge``)."""

WARNINGS: list[str] = []
"""The warnings of the last :func:`prepare` in a meshing child process, handed back
with its result (:mod:`geometry.confine` prints them); empty in any other process,
where they are printed at once."""

IN_CHILD: list[bool] = [False]
"""Set by :mod:`geometry.confine_child`: this process is a meshing child."""


@dataclass(frozen=True)
class Refinement:
    """One local element size and its region, lengths in one unit (the spec's, or the
    gmsh model's after :meth:`scaled`).

    Attributes:
        size: Element size s in the region [length], 0 < s ≤ ``mesh.size``.
        region: One of :data:`REGIONS`.
        lo: ``box``: the corner of smallest coordinates (3 values; a 2D point has z 0).
        hi: ``box``: the opposite corner.
        centre: ``ball``, ``cylinder``: the centre (3 values).
        radius: ``ball``, ``cylinder``: the radius [length].
        axis: ``cylinder``: the unit axis (3 values).
        length: ``cylinder``: its length along the axis; 0 for unbounded.
        group: ``near``: the physical group whose boundary is the distance's origin.
        shape: ``near`` on a file part: the shape query (a :data:`geometry.select.Query`,
            which stands above this module) whose faces are the distance's origin (None
            with ``group``).
        faces: ``near`` with ``shape``: the faces (entity tags, dimension gdim − 1) the
            query chose, resolved before meshing (:func:`fxcb.pipeline.prechecks.file_faces`).
        distance: ``near``: the distance d over which the size grows to ``mesh.size``.
        key: The spec key, e.g. ``mesh.refine[0]`` (for messages).
    """

    size: float
    region: str
    lo: tuple[float, ...] = ()
    hi: tuple[float, ...] = ()
    centre: tuple[float, ...] = ()
    radius: float = 0.0
    axis: tuple[float, ...] = ()
    length: float = 0.0
    group: str = ""
    shape: object | None = None
    faces: tuple[int, ...] = ()
    distance: float = 0.0
    key: str = "mesh.refine"

    def scaled(self, factor: float) -> Refinement:
        """The same refinement with every length multiplied by ``factor``."""
        def pts(p: tuple[float, ...]) -> tuple[float, ...]:
            return tuple(factor * v for v in p)

        return Refinement(size=self.size * factor, region=self.region, lo=pts(self.lo),
                          hi=pts(self.hi), centre=pts(self.centre),
                          radius=self.radius * factor, axis=self.axis,
                          length=self.length * factor, group=self.group, shape=self.shape,
                          faces=self.faces,
                          distance=self.distance * factor, key=self.key)

    def record(self) -> dict[str, Any]:
        """The refinement as JSON types (what crosses to the meshing process), points
        with 3 coordinates (a 2D point gets z = 0).
        """
        return {"size": self.size, "region": self.region, "lo": _pad3(self.lo),
                "hi": _pad3(self.hi), "centre": _pad3(self.centre), "radius": self.radius,
                "axis": _pad3(self.axis), "length": self.length, "group": self.group,
                "faces": list(self.faces), "distance": self.distance, "key": self.key}

    @staticmethod
    def from_record(rec: Mapping[str, Any]) -> Refinement:
        """Inverse of :meth:`record`.

        Raises:
            ValueError: for a record that is not one.
        """
        try:
            out = Refinement(
                size=float(rec["size"]), region=str(rec["region"]),
                lo=tuple(float(v) for v in rec["lo"]), hi=tuple(float(v) for v in rec["hi"]),
                centre=tuple(float(v) for v in rec["centre"]), radius=float(rec["radius"]),
                axis=tuple(float(v) for v in rec["axis"]), length=float(rec["length"]),
                group=str(rec["group"]), faces=tuple(int(t) for t in rec["faces"]),
                distance=float(rec["distance"]), key=str(rec["key"]))
        except (KeyError, TypeError, ValueError):
            raise ValueError("mesh.refine: an unreadable refinement record") from None
        if out.region not in REGIONS or not out.size > 0:
            raise ValueError(f"{out.key}: an unreadable refinement record")
        return out

    def inside(self, x: Any) -> Any:
        """Whether the points ``x`` (n, 3) lie in a box, ball or cylinder region
        (boolean (n,)); never called for ``near``.
        """
        import numpy as np

        x = np.asarray(x, float)
        if self.region == "box":
            lo, hi = np.asarray(_pad3(self.lo)), np.asarray(_pad3(self.hi))
            if len(self.lo) == 2:           # a 2D box holds every z
                lo[2], hi[2] = -np.inf, np.inf
            return np.all((x >= lo) & (x <= hi), axis=1)
        d = x - np.asarray(_pad3(self.centre))
        if self.region == "ball":
            return np.einsum("ij,ij->i", d, d) <= self.radius ** 2
        a = np.asarray(_pad3(self.axis))
        along = d @ a
        radial = d - np.outer(along, a)
        ok = np.einsum("ij,ij->i", radial, radial) <= self.radius ** 2
        if self.length > 0:
            ok &= np.abs(along) <= self.length / 2
        return ok

    def bounds(self) -> tuple[tuple[float, ...], tuple[float, ...]] | None:
        """The region's bounding box (None for ``near`` and an unbounded cylinder)."""
        if self.region == "box":
            return tuple(_pad3(self.lo)), tuple(_pad3(self.hi))
        centre = _pad3(self.centre)
        if self.region == "ball":
            return (tuple(c - self.radius for c in centre),
                    tuple(c + self.radius for c in centre))
        if self.region == "cylinder" and self.length > 0:
            half = [abs(a) * self.length / 2 + self.radius * math.sqrt(max(0.0, 1 - a * a))
                    for a in _pad3(self.axis)]
            return (tuple(c - h for c, h in zip(centre, half, strict=True)),
                    tuple(c + h for c, h in zip(centre, half, strict=True)))
        return None


def _pad3(p: tuple[float, ...]) -> list[float]:
    return [float(v) for v in p] + [0.0] * (3 - len(p)) if p else []


def outside_box(ref: Refinement, box: Sequence[float], gdim: int) -> bool:
    """Whether a box, ball or bounded-cylinder region misses the body's bounding box
    ``box`` (xmin, ymin, zmin, xmax, ymax, zmax) entirely (relative tolerance 1e-9).
    """
    b = ref.bounds()
    if b is None:
        return False
    span = max(box[3 + d] - box[d] for d in range(3))
    tol = 1e-9 * span
    return any(b[1][d] < box[d] - tol or b[0][d] > box[3 + d] + tol for d in range(gdim))


def refined_cells(refs: Sequence[Refinement], box: Sequence[float], gdim: int, fill: float,
                  mesh_size: float, measures: Sequence[float]) -> list[float]:
    """The cells each refinement adds to a mesh of size ``mesh_size`` (module docstring).

    Args:
        refs: The refinements [length].
        box: The body's bounding box (xmin, ymin, zmin, xmax, ymax, zmax) [length].
        gdim: 2 or 3.
        fill: The fraction of its box the body fills.
        mesh_size: H [length].
        measures: Per refinement, the boundary measure A of a ``near`` region (area in
            3D, length in 2D) [length^(g−1)]; ignored for the others.

    Returns:
        The added cells per refinement (≥ 0).
    """
    import numpy as np

    lo = np.asarray(box[:3], float)
    hi = np.asarray(box[3:], float)
    span = hi - lo
    axes = [np.linspace(lo[d], hi[d], SAMPLES) if d < gdim and span[d] > 0
            else np.array([(lo[d] + hi[d]) / 2]) for d in range(3)]
    grid = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)
    volume = float(np.prod([span[d] for d in range(gdim)]))
    out = []
    for ref, area in zip(refs, measures, strict=True):
        s, big = ref.size, mesh_size
        if ref.region == "near":
            d = ref.distance
            if big <= s or d <= 0:
                out.append(0.0)
                continue
            # ∫₀^d h^-g dδ with h = s + (H − s) δ / d, less the H^-g of that layer
            if gdim == 2:
                layer = d / (big - s) * (1.0 / s - 1.0 / big)
            else:
                layer = d / (big - s) * (0.5 / s ** 2 - 0.5 / big ** 2)
            out.append(max(0.0, float(area) * (layer - d / big ** gdim)))
            continue
        share = float(np.mean(ref.inside(grid))) if grid.size else 0.0
        out.append(fill * share * volume * (s ** -gdim - big ** -gdim))
    return out


def add_fields(refs: Sequence[Refinement], mesh_size: float, gdim: int,
               groups: Mapping[str, tuple[int, Sequence[int]]]) -> None:
    """Set the refinements as gmsh's background mesh field: one field per refinement,
    their Min with ``mesh_size`` (the current gmsh model; lengths in its unit).

    Args:
        refs: The refinements, in the model's length unit.
        mesh_size: H, the size outside every region [model length].
        gdim: 2 or 3.
        groups: Physical group name → (dim, entity tags) of the model (for ``near``).

    Raises:
        ValueError: naming ``mesh.refine[i].near.group`` for a group the model lacks.
    """
    import gmsh

    if not refs:
        return
    field = gmsh.model.mesh.field
    ids = []
    big = 10.0 * mesh_size
    for ref in refs:
        if ref.region == "near":
            dim, tags = _near_entities(ref, gdim, groups)
            dist = field.add("Distance")
            if dim == 0:
                field.setNumbers(dist, "PointsList", list(tags))
            elif dim == 1:
                field.setNumbers(dist, "CurvesList", list(tags))
                field.setNumber(dist, "NNodesByEdge", DISTANCE_SAMPLING)
            else:
                field.setNumbers(dist, "SurfacesList", list(tags))
                field.setNumber(dist, "NNodesByEdge", DISTANCE_SAMPLING)
            f = field.add("Threshold")
            field.setNumber(f, "InField", dist)
            field.setNumber(f, "SizeMin", ref.size)
            field.setNumber(f, "SizeMax", mesh_size)
            field.setNumber(f, "DistMin", 0.0)
            field.setNumber(f, "DistMax", ref.distance)
        elif ref.region == "box":
            f = field.add("Box")
            lo, hi = list(ref.lo), list(ref.hi)
            if gdim == 2:                       # a 2D box holds the plane z = 0
                lo[2], hi[2] = -mesh_size, mesh_size
            for name, v in zip(("XMin", "YMin", "ZMin", "XMax", "YMax", "ZMax"),
                               lo + hi, strict=True):
                field.setNumber(f, name, v)
            field.setNumber(f, "VIn", ref.size)
            field.setNumber(f, "VOut", big)
        elif ref.region == "ball":
            f = field.add("Ball")
            for name, v in zip(("XCenter", "YCenter", "ZCenter"), ref.centre, strict=True):
                field.setNumber(f, name, v)
            field.setNumber(f, "Radius", ref.radius)
            field.setNumber(f, "VIn", ref.size)
            field.setNumber(f, "VOut", big)
        else:
            f = _cylinder_field(ref, big, groups)
        ids.append(f)
    both = field.add("Min")
    field.setNumbers(both, "FieldsList", ids)
    field.setAsBackgroundMesh(both)


def _cylinder_field(ref: Refinement, big: float,
                    groups: Mapping[str, tuple[int, Sequence[int]]]) -> int:
    """Gmsh's Cylinder field: inside when |(x − c)·A| ≤ |A|² and the distance to the
    axis ≤ r, so A is the unit axis times half the length (unbounded: a length far
    beyond the model).
    """
    import gmsh

    field = gmsh.model.mesh.field
    half = ref.length / 2
    if half <= 0:                  # beyond the model's box seen from the centre
        box = gmsh.model.getBoundingBox(-1, -1)
        half = 2.0 * math.dist(box[:3], box[3:]) + 2.0 * math.dist(
            ref.centre, [(box[d] + box[3 + d]) / 2 for d in range(3)])
    f = int(field.add("Cylinder"))
    for name, v in zip(("XCenter", "YCenter", "ZCenter"), ref.centre, strict=True):
        field.setNumber(f, name, v)
    for name, v in zip(("XAxis", "YAxis", "ZAxis"), ref.axis, strict=True):
        field.setNumber(f, name, v * half)
    field.setNumber(f, "Radius", ref.radius)
    field.setNumber(f, "VIn", ref.size)
    field.setNumber(f, "VOut", big)
    return f


def _near_entities(ref: Refinement, gdim: int,
                   groups: Mapping[str, tuple[int, Sequence[int]]]) -> tuple[int, list[int]]:
    """(dim, tags) of the entities a ``near`` region measures from: the chosen faces,
    or the group's entities (a cell group: its boundary).
    """
    import gmsh

    if ref.faces:
        return gdim - 1, list(ref.faces)
    if ref.group not in groups:
        from fxcb.tomlread import suggest

        raise ValueError(f"{ref.key}.near.group: no physical group {ref.group!r} in the "
                         f"model" + suggest(ref.group, list(groups)))
    dim, tags = groups[ref.group]
    if dim == gdim:
        bnd = gmsh.model.getBoundary([(dim, int(t)) for t in tags], combined=True,
                                     oriented=False)
        return gdim - 1, sorted({abs(t) for _, t in bnd})
    return int(dim), [int(t) for t in tags]


def near_measure(ref: Refinement, gdim: int,
                 groups: Mapping[str, tuple[int, Sequence[int]]]) -> float:
    """The boundary measure A of a ``near`` region (area, 2D: length) of the current
    model [model length^(g−1)]; 0 when gmsh cannot tell (a built-in-kernel entity,
    a point group: then the estimate leaves it out, on the low side).
    """
    import gmsh

    if ref.region != "near":
        return 0.0
    try:
        dim, tags = _near_entities(ref, gdim, groups)
    except ValueError:
        return 0.0
    if dim != gdim - 1:
        return 0.0
    total = 0.0
    for t in tags:
        try:
            total += float(gmsh.model.occ.getMass(dim, int(t)))
        except Exception:                       # not an OpenCASCADE entity
            return 0.0
    return total


def model_groups() -> dict[str, tuple[int, list[int]]]:
    """Physical group name → (dim, entity tags) of the current gmsh model."""
    import gmsh

    out: dict[str, tuple[int, list[int]]] = {}
    for dim, tag in gmsh.model.getPhysicalGroups():
        name = gmsh.model.getPhysicalName(dim, tag) or f"group_{dim}_{tag}"
        out[name] = (int(dim), [int(t) for t in gmsh.model.getEntitiesForPhysicalGroup(dim, tag)])
    return out


def body_fill(gdim: int, box: Sequence[float], default: float) -> float:
    """The fraction of its bounding box the current model's body fills (its
    OpenCASCADE measure over the box's), or ``default`` when gmsh cannot measure it.
    """
    import gmsh

    volume = math.prod(box[3 + d] - box[d] for d in range(gdim))
    if not volume > 0:
        return default
    try:
        mass = sum(float(gmsh.model.occ.getMass(gdim, t))
                   for _, t in gmsh.model.getEntities(gdim))
    except Exception:
        return default
    return min(1.0, mass / volume) if mass > 0 else default


def prepare(refs: Sequence[Refinement], mesh_size: float, gdim: int, fill: float,
            order: int) -> None:
    """Before meshing the current model (lengths in its unit): warn of a region that
    misses the body's box (:data:`WARNINGS` in a child, else stderr), check
    the estimated element count against the memory (:func:`fxcb.budget.check_cells`),
    then set the fields (:func:`add_fields`).

    Raises:
        ValueError: naming ``mesh.refine[i].size`` (over budget) or a missing group.
    """
    import sys

    import gmsh

    from fxcb.budget import check_cells

    WARNINGS.clear()
    if not refs:
        return
    box = tuple(gmsh.model.getBoundingBox(-1, -1))
    groups = model_groups()
    for ref in refs:
        if ref.region == "near" and not ref.faces:
            _near_entities(ref, gdim, groups)            # the group exists
        if outside_box(ref, box, gdim):
            text = f"{ref.key}: the region lies outside the body's bounding box; it " \
                "refines nothing"
            if IN_CHILD[0]:
                WARNINGS.append(text)
            else:
                print(f"fxcb: warning: {text}", file=sys.stderr, flush=True)
    fill = body_fill(gdim, box, fill)
    measures = [near_measure(r, gdim, groups) for r in refs]
    extra = refined_cells(refs, box, gdim, fill, mesh_size, measures)
    base = fill * math.prod(max(box[3 + d] - box[d], 0.0) / mesh_size for d in range(gdim))
    worst = max(range(len(refs)), key=lambda i: extra[i])
    check_cells(base + sum(extra), gdim, order, f"{refs[worst].key}.size")
    add_fields(refs, mesh_size, gdim, groups)
    # a size field below the smallest size gmsh allows would be clamped
    smallest = min(r.size for r in refs)
    if gmsh.option.getNumber("Mesh.MeshSizeMin") > smallest:
        gmsh.option.setNumber("Mesh.MeshSizeMin", smallest)


def check_meshed(refs: Sequence[Refinement], gdim: int, order: int) -> None:
    """After meshing with refinements: the real node count against the memory
    (:func:`fxcb.budget.check_dofs`).

    Raises:
        ValueError: naming ``mesh.refine``.
    """
    import gmsh

    from fxcb.budget import check_dofs

    if not refs:
        return
    nodes = len(gmsh.model.mesh.getNodes()[0])
    check_dofs(gdim * nodes, gdim, order, "mesh.refine")
