"""What is resolved and checked from a spec before meshing: the faces and .geo
parameters of a ``file`` geometry (on the merged file), the interface cuts and groups,
interface points inside the body, and reference conditions that fit the method and hold
every rigid motion.  Errors name the spec key (``ValueError``), before any mesh exists.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from fxcb.arrays import FloatArray
from fxcb.constrain.interfaces import unconstrained_rigid_motions
from fxcb.spec import ComponentSpec
from fxcb.vocabulary import ITERATIVE, UNITS, Method

__all__ = [
    "FileFaces", "add_groups", "check_at_inside", "cuts_and_groups", "early_reference_check",
    "file_faces", "refinements", "residual_vectors_allowed",
]


@dataclass(frozen=True)
class FileFaces:
    """The faces of a ``file`` geometry that shape queries chose, resolved before
    meshing (on the merged file: CAD faces are known then).

    Attributes:
        parameters: The .geo's parameters, ONELAB name → value (validated).
        surfaces: Interface name → the physical groups whose facets form its surface.
        zones: Zone name → the physical groups whose facets hold its nodes (the
            ``cylinder``/``nearest`` zones; the faces are chosen as for an interface,
            but a zone may take faces an interface or another zone took too).
        new_groups: Groups to add to the gmsh model before the mesh is distributed:
            name → (dim, entity tag), one per chosen face that is in no facet group.
    """

    parameters: tuple[tuple[str, float], ...] = ()
    surfaces: tuple[tuple[str, tuple[str, ...]], ...] = ()
    new_groups: tuple[tuple[str, tuple[int, int]], ...] = ()
    zones: tuple[tuple[str, tuple[str, ...]], ...] = ()


def file_faces(spec: ComponentSpec) -> FileFaces:
    """Resolve and check, before meshing, the .geo parameters and the shape queries of
    a ``file`` geometry (:mod:`geometry.select`).  A chosen face that a physical
    group of the file holds alone is taken by that group (for a STEP file without
    groups, the ``surface_<tag>`` group the reader makes for each face); a face in no
    facet group gets a new group ``face_<tag>``; a face that shares a group with faces
    not chosen is an error (the mesh cannot tell them apart).  The interfaces'
    ``group`` names (and their dimension) and the output points (inside the file's
    bounding box) are checked on the same merged file.  Every length is compared in the
    spec's unit system: a STEP file is read in its length unit (as the builder converts
    it), a ``.geo``/``.msh`` as it stands (the builder takes its coordinates as spec
    units); the tolerances are relative.

    Raises:
        ValueError: naming ``geometry.parameters.<name>``, ``interfaces.<name>.*``,
            ``output.points[<j>]`` or ``zones.<name>`` (a name that is a group of the
            file, a ``group`` it does not have; :func:`_check_zones`).
    """
    if spec.geometry.kind != "file":
        return FileFaces()
    queries = tuple((i.name, i.shape) for i in spec.interfaces if i.shape is not None)
    groups = tuple((i.name, i.group) for i in spec.interfaces if i.group is not None)
    zone_queries = tuple((z.name, z.shape) for z in spec.zones if z.shape is not None)
    zone_groups = tuple((z.name, z.group) for z in spec.zones)
    path = str(spec.geometry.param("path"))
    values = spec.geometry.file_parameters
    if not queries and not values and not groups and not spec.output.points \
            and not zone_groups:
        return FileFaces()
    trust = dict(spec.geometry.params).get("trust_geo_code", False) is True
    return _file_faces(path, Path(path).stat().st_mtime_ns, tuple(sorted(values.items())),
                       queries, groups, spec.output.points, UNITS[spec.units.system]["length"],
                       trust, zone_queries, zone_groups)


def _check_zones(report: Any, zones: tuple[tuple[str, str | None], ...]) -> None:
    """Before meshing, on the merged file: no zone has the name of a physical group, and
    each zone's ``group`` is a facet or cell group of the file ("body", the cells'
    group every mesh of a file gets, included).  The zones stage checks the same on the
    mesh (:mod:`fxcb.pipeline.zones`); here a large part fails before it is meshed.
    """
    from fxcb.tomlread import suggest

    dims = {g.name: g.dim for g in report.groups if g.name}
    if report.format == "step" and not report.groups:
        prefix = "surface" if report.dimension == 3 else "curve"
        dims = {f"{prefix}_{s.tag}": report.dimension - 1 for s in report.shapes}
    dims.setdefault("body", report.dimension)
    for zname, group in zones:
        if zname in dims:
            raise ValueError(f"zones.{zname}: the name is a physical group of {report.path} "
                             "too (zones and groups share one name space); rename the zone")
        if group is None:
            continue
        key = f"zones.{zname}.group"
        if group not in dims:
            raise ValueError(f"{key}: no physical group {group!r} in {report.path}"
                             + suggest(group, sorted(dims)))
        if dims[group] not in (report.dimension - 1, report.dimension):
            raise ValueError(f"{key}: physical group {group!r} has dimension {dims[group]}; "
                             f"a zone takes a facet ({report.dimension - 1}) or a cell "
                             f"({report.dimension}) group")


def _check_groups_and_points(report: Any, groups: tuple[tuple[str, str], ...],
                             points: tuple[tuple[float, ...], ...]) -> None:
    """The interface groups exist as facet groups; the output points lie in the box."""
    from fxcb.tomlread import suggest

    fdim = report.dimension - 1
    dims = {g.name: g.dim for g in report.groups if g.name}
    if report.format == "step" and not report.groups:
        prefix = "surface" if report.dimension == 3 else "curve"
        dims = {f"{prefix}_{s.tag}": fdim for s in report.shapes}
    for iname, group in groups:
        key = f"interfaces.{iname}.group"
        if group not in dims:
            raise ValueError(f"{key}: no physical group {group!r} in {report.path}"
                             + suggest(group, [n for n, d in dims.items() if d == fdim]))
        if dims[group] != fdim:
            raise ValueError(f"{key}: physical group {group!r} has dimension {dims[group]}, "
                             f"an interface needs a facet group (dimension {fdim})")
    box = np.asarray(report.bbox, float)
    lo, hi = box[:3], box[3:]
    tol = 1e-6 * float(np.linalg.norm(hi - lo))
    for j, pt in enumerate(points):
        x = np.zeros(3)
        x[:len(pt)] = pt
        if np.any(x < lo - tol) or np.any(x > hi + tol):
            raise ValueError(f"output.points[{j}]: point {tuple(pt)} lies outside the body "
                             f"(bounding box {tuple(lo)} – {tuple(hi)})")


@functools.lru_cache(maxsize=8)
def _file_faces(path: str, _mtime: int, values: tuple[tuple[str, float], ...],
                queries: tuple[tuple[str, Any], ...], groups: tuple[tuple[str, str], ...] = (),
                points: tuple[tuple[float, ...], ...] = (), length_unit: str = "m",
                trust: bool = False,
                zone_queries: tuple[tuple[str, Any], ...] = (),
                zone_groups: tuple[tuple[str, str | None], ...] = ()) -> FileFaces:
    from geometry.inspect import inspect_file
    from geometry.parameters import resolve
    from geometry.select import select_faces

    if not queries and not groups and not points and not zone_groups:
        resolved = resolve(path, dict(values), trust=trust) if values else {}
        return FileFaces(parameters=tuple(sorted(resolved.items())))
    # the report's parameters are the values used: the validated ones of the spec's keys
    report = inspect_file(path, dict(values) if values else None, length_unit, trust)
    resolved = _resolved(report, values)
    _check_groups_and_points(report, groups, points)
    _check_zones(report, zone_groups)
    if not queries and not zone_queries:
        return FileFaces(parameters=tuple(sorted(resolved.items())))
    fdim = report.dimension - 1
    alone: dict[int, str] = {}           # face → a group that holds it alone
    shared: dict[int, list[str]] = {}    # face → groups that hold it with others
    group_faces: dict[str, set[int]] = {}
    for shape in report.shapes:
        for name in shape.groups:
            group_faces.setdefault(name, set()).add(shape.tag)
    if report.format == "step" and not report.groups:
        # geometry.fromfile names each boundary face of a STEP without groups
        # "surface_<tag>" ("curve_<tag>" in 2D): the chosen faces are those groups
        prefix = "surface" if report.dimension == 3 else "curve"
        group_faces = {f"{prefix}_{shape.tag}": {shape.tag} for shape in report.shapes}
    for name, faces in group_faces.items():
        for f in faces:
            if len(faces) == 1:
                alone[f] = name
            else:
                shared.setdefault(f, []).append(name)
    new_groups: dict[str, tuple[int, int]] = {}

    def groups_of(key: str, tags: tuple[int, ...]) -> tuple[str, ...]:
        """The physical groups whose facets are exactly the faces ``tags``."""
        whole = [g for g, faces in group_faces.items() if faces == set(tags)]
        if whole:
            return (whole[0],)
        names = []
        for t in tags:
            if t in alone:
                names.append(alone[t])
            elif t in shared:
                raise ValueError(f"{key}: face {t} is in physical group "
                                 f"{shared[t][0]!r} with faces not chosen; choose that "
                                 f"group (group = {shared[t][0]!r}) or split it in the file")
            else:
                names.append(f"face_{t}")
                new_groups[f"face_{t}"] = (fdim, t)
        return tuple(names)

    surfaces: list[tuple[str, tuple[str, ...]]] = []
    taken: dict[int, str] = {}
    for iname, query in queries:
        key = f"interfaces.{iname}"
        tags = select_faces(report.shapes, query, key)
        for t in tags:
            if t in taken:
                raise ValueError(f"{key}: face {t} is already chosen by interface "
                                 f"{taken[t]!r}")
            taken[t] = iname
        surfaces.append((iname, groups_of(key, tags)))
    # a zone only reads nodes: it may share faces with an interface or another zone
    zones = tuple((zname, groups_of(f"zones.{zname}",
                                    select_faces(report.shapes, query, f"zones.{zname}")))
                  for zname, query in zone_queries)
    return FileFaces(parameters=tuple(sorted(resolved.items())), surfaces=tuple(surfaces),
                     new_groups=tuple(new_groups.items()), zones=zones)


def refinements(spec: ComponentSpec) -> tuple[Any, ...]:
    """``mesh.refine`` with the faces of each ``near`` shape query resolved on the
    merged file (:func:`geometry.select.select_faces`, as the interfaces' queries), in
    the spec's units.

    Raises:
        ValueError: naming ``mesh.refine[i].near`` when a query chooses no face.
    """
    if spec.mesh is None or not spec.mesh.refine:
        return ()
    refs = spec.mesh.refine
    if not any(r.shape is not None for r in refs):
        return refs
    path = str(spec.geometry.param("path"))
    trust = dict(spec.geometry.params).get("trust_geo_code", False) is True
    faces = _refine_faces(path, Path(path).stat().st_mtime_ns,
                          tuple(sorted(spec.geometry.file_parameters.items())),
                          tuple((r.key, r.shape) for r in refs if r.shape is not None),
                          UNITS[spec.units.system]["length"], trust)
    return tuple(replace(r, faces=faces[r.key]) if r.shape is not None else r for r in refs)


@functools.lru_cache(maxsize=8)
def _refine_faces(path: str, _mtime: int, values: tuple[tuple[str, float], ...],
                  queries: tuple[tuple[str, Any], ...], length_unit: str,
                  trust: bool) -> dict[str, tuple[int, ...]]:
    from geometry.inspect import inspect_file
    from geometry.select import select_faces

    report = inspect_file(path, dict(values) if values else None, length_unit, trust)
    return {key: tuple(int(t) for t in select_faces(report.shapes, query, f"{key}.near"))
            for key, query in queries}


def _resolved(report: Any, values: tuple[tuple[str, float], ...]) -> dict[str, float]:
    """ONELAB name → value of the spec's parameter keys, from a report read with them
    (the child resolved and checked each key against the file's parameters).
    """
    out: dict[str, float] = {}
    for key, _value in values:
        match = [q for q in report.parameters if q.name == key] or \
            [q for q in report.parameters if q.key == key]
        if len(match) == 1:
            out[match[0].name] = float(match[0].default)
    return out


def add_groups(result: Any, new_groups: tuple[tuple[str, tuple[int, int]], ...]) -> Any:
    """Physical groups for chosen faces that had none (gmsh model of ``result``)."""
    import gmsh

    if not new_groups:
        return result
    groups = dict(result.groups)
    for name, (dim, tag) in new_groups:
        ptag = gmsh.model.addPhysicalGroup(dim, [tag])
        gmsh.model.setPhysicalName(dim, ptag, name)
        groups[name] = (dim, ptag)
    return replace(result, groups=groups)


def cuts_and_groups(spec: ComponentSpec) -> tuple[list[float], dict[str, str]]:
    """The x positions of the ``at`` cuts (sorted, unique) and the facet group of each
    interface given by ``group`` or ``at`` (name → group).
    """
    from geometry.params import cut_group_name

    cuts: list[float] = []
    groups: dict[str, str] = {}
    for iface in spec.interfaces:
        if iface.group is not None:
            groups[iface.name] = iface.group
        elif iface.shape is not None or iface.grids is not None:
            continue
        else:
            assert iface.at is not None
            x = float(iface.at[0])
            if x not in cuts:
                cuts.append(x)
            groups[iface.name] = cut_group_name(x)
    return sorted(cuts), groups


def check_at_inside(spec: ComponentSpec, lo: FloatArray, hi: FloatArray, gdim: int) -> None:
    """Each interface's ``at`` and ``node`` has ``gdim`` coordinates inside the mesh's
    bounding box [lo, hi] (relative tolerance 1e-9 of its largest side).
    """
    span = hi - lo
    for iface in spec.interfaces:
        for key, pt in (("at", iface.at), ("node", iface.node)):
            if pt is None:
                continue
            p = np.asarray(pt, float)
            if p.size != gdim:
                raise ValueError(f"interfaces.{iface.name}.{key}: {p.size} coordinates for a "
                                 f"{gdim}D body")
            if np.any(p < lo - 1e-9 * span.max()) or np.any(p > hi + 1e-9 * span.max()):
                raise ValueError(f"interfaces.{iface.name}.{key}: point {tuple(p)} lies outside "
                                 f"the body (bounding box {tuple(lo)} – {tuple(hi)})")


def early_reference_check(spec: ComponentSpec) -> None:
    """Checks that need no mesh, done before meshing: interface cuts inside the body,
    reference conditions that fit the method, and (when every interface position is
    known from the spec, ``node`` or ``at``) conditions that leave rigid motion.
    """
    from geometry.kinds import x_extent

    extent = x_extent(spec.geometry.kind, spec.geometry.as_dict(), spec.units.system)
    if extent is not None:
        lo, hi = extent
        tol = 1e-9 * (hi - lo)
        for iface in spec.interfaces:
            if iface.at is not None and not lo - tol <= iface.at[0] <= hi + tol:
                raise ValueError(f"interfaces.{iface.name}.at: x = {iface.at[0]:g} lies outside "
                                 f"the body (x from {lo:g} to {hi:g})")
    method = spec.reduction.method
    if spec.reduction.solver == ITERATIVE and method is Method.NORMAL_MODES:
        raise ValueError('reduction.solver: "iterative" solves K_ii of the Craig–Bampton '
                         "methods; normal-modes needs a factorisation (mumps-cholesky "
                         "or mumps-lu)")
    if spec.reference.mean_axis and method.needs_nodal_reference:
        raise ValueError(f"reference.conditions: {method.value} needs nodal reference "
                         "conditions; mean-axis (free-free) goes with cb, cb-orthogonal or "
                         "normal-modes")
    if spec.reduction.residual_vectors:
        residual_vectors_allowed(method, not spec.reference.supported)
    if spec.output.prestress and not spec.reference.supported:
        # the prestress states are static solutions under the supports: none exist for
        # a free-free model, and asking for them must not pass silently
        what = "a mean-axis (free-free) model" if spec.reference.mean_axis else \
            "a model without reference conditions (reference.conditions = [])"
        raise ValueError(f"output.prestress: {what} has no supports for the static "
                         "problem of the prestress states; give nodal reference conditions")
    if not spec.reference.supported or spec.dim is None:
        return
    pos = {}
    for iface in spec.interfaces:
        p = iface.node if iface.node is not None else iface.at
        if p is None:
            return
        pos[iface.name] = np.asarray(p, float)
    free = unconstrained_rigid_motions(pos, list(spec.reference.conditions), spec.dim)
    if free:
        raise ValueError(f"reference.conditions: {'; '.join(free)} is unconstrained")


def _a(word: str) -> str:
    """``word`` with its indefinite article."""
    return f"{'an' if word[0] in 'aeiou' else 'a'} {word}"


def residual_vectors_allowed(method: Any, free_free: bool) -> None:
    """Raise (naming reduction.residual_vectors) where residual vectors cannot apply."""
    from fxcb.reduce.methods import METHODS

    if free_free or METHODS[method].reference == "kept":     # a free-free basis
        raise ValueError(f"reduction.residual_vectors: {_a(method.value)} model with these "
                         "reference conditions has a free-free basis, without supports for "
                         "the static corrections; use improved-cb-2 or normal-modes with "
                         "nodal reference conditions")
    if not method.orthogonal:
        raise ValueError(f"reduction.residual_vectors: {method.value} keeps physical boundary "
                         "coordinates; residual vectors need an orthogonal method "
                         "(improved-cb-2, normal-modes)")
