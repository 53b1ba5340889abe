"""The component spec: a TOML file parsed and validated into frozen dataclasses.

A spec describes one flexible component: its geometry, mesh, material, the interfaces
(joints) where it connects to the multibody model, the reference conditions that
remove rigid-body motion from the deformation (paper Eq. 6), the reduction method
and the output. Layout (every table but ``[geometry]``, ``[mesh]``, ``[material]``,
``[reference]`` and, usually, ``[interfaces.*]`` is optional)::

    name = "extended_rod3d"            # default: the file stem; the static load
                                       # cases of `fxcb static` are [[load_cases]]
                                       # tables (:mod:`fxcb.spec.loads`)

    [units]
    system = "SI"                      # "SI" (default) or "mm-t-s"

    [geometry]
    kind = "rod3d"                     # rod2d | rod3d | conrod2d | conrod3d | file
    length = 0.4572                    # every other key is a parameter of the kind
    radius = "3.175 mm"

    [mesh]
    size = 3.175e-3                    # target element size (length, > 0)
    order = 2                          # 1 or 2 (default 2)
    refine = []                        # local sizes, [[mesh.refine]] tables (default
                                       # none), each a size (0 < size <= mesh.size)
                                       # and one region: box = {min = [..], max =
                                       # [..]}, ball = {centre = [..], radius = r},
                                       # cylinder = {centre = [..], axis = [..],
                                       # radius = r, length = l (default unbounded)},
                                       # or near = {group = "hole"} (kind file also
                                       # near = {cylinder = {...}} or {nearest =
                                       # [..]}, the interfaces' shape queries) with
                                       # distance = d: the size grows linearly from
                                       # size at the boundary to mesh.size at d

    [material]
    youngs_modulus = "206.8 GPa"       # E (pressure), within 1 kPa … 1e13 Pa
    poissons_ratio = 0.3               # strictly inside (-1, 0.5)
    density = "7840 kg/m^3"            # ρ, within 0.1 … 1e5 kg/m^3

    [interfaces.O]                     # one sub-table per interface
    at = [0.0, 0.0, 0.0]               # a point ... or group = "physical_group", or
                                       # (kind file) a shape: cylinder = {radius = r,
                                       # axis = [0, 0, 1], centre|near = [x, y, z]} or
                                       # nearest = [x, y, z]; (kind matrices) the grid
                                       # ids of the surface: grids = [11, 12, 13]
    coupling = "rigid"                 # rigid (default) | averaging
    # node = [0, 0, 0]                 # interface node; default: surface centroid

    [reference]
    conditions = ["O.ux", "O.uy"]      # <INTERFACE>.<DOF>, or the string "mean-axis",
                                       # or [] (none; method cb only)

    [reduction]
    method = "improved-cb-2"           # normal-modes | cb | cb-orthogonal |
                                       # improved-cb-1 | improved-cb-2 (default)
    fixed_interface_modes = 20         # >= 0 (default 20)
    modes = 12                         # retained modes, > 0 (default: see below)
    solver = "mumps-cholesky"          # or "mumps-lu", or "iterative" (CG + GAMG, no
                                       # factor; taken when the factor would not fit)
    residual_vectors = true            # static correction modes for the interface DOFs
                                       # and output points (default: = output.stress)
    eigensolver = "block"              # fixed-interface modes: "block" (blocked MUMPS
                                       # solves) or SLEPc's "krylov-schur"

    [damping]                          # optional, stored with the model
    modal_ratio = 0.02                 # ζ of every mode, or modal_ratios = [ζ1, ζ2, …]
                                       # (one per retained mode), or rayleigh = [α, β]
                                       # (C = α M + β K; α [1/s], β [s])

    [output]
    file = "results/extended_rod3d.h5" # default results/<name>.h5
    points = [[0.1524, 0, 0]]          # output points (default none); a matrix
                                       # model: grid ids, points = [57, 103]
    xdmf = true                        # also write XDMF for ParaView (default true)
    stress = false                     # stage "stress": modal stress shapes in the
                                       # model file and the XDMF (default false)
    stress_precision = "float64"       # float64 | float32: the stored stress and
                                       # strain shapes (float32: half their size,
                                       # 6e-8 relative rounding; default float64)
    prestress = false                  # also the centrifugal/body-force prestress
                                       # stiffness K̄_G, needed by rotating scenes
                                       # (default false; `fxcb simulate` sets it for a
                                       # rotating scene on a component spec)
    loads = ["point0.uy", "A.ux"]      # the loads the model is meant to carry:
                                       # <interface>.<dof> or point<j>.<u>; static
                                       # completeness below 99 % is a warning at
                                       # these, a report line at the other unit loads
                                       # (default: every unit load is such a load)

    [zones.shank]                      # a stress zone: a named set of mesh nodes for a
                                       # scene's output.groups, the maxima table of
                                       # `fxcb static` and `fxcb fatigue --zone`; one
                                       # selector each; names of letters, digits, _
                                       # and -, never a physical group's name
    box = {min = [0.1, -1, -1], max = [0.2, 1, 1]}   # the nodes inside the box
                                       # (lengths in the spec's units; its faces
                                       # included, 1e-9 of the body's size) ... or
                                       # group = "name" (a facet or cell physical
                                       # group: the nodes of its facets or cells),
                                       # surface = true (every node on the boundary)
                                       # or, kind file, cylinder = {radius, axis, ...}
                                       # or nearest = [x, y, z] (the nodes on the faces
                                       # chosen as for an interface)

Geometry parameters per kind (all lengths; omitted ones take the geometry builder's
defaults, except ``path``, which ``file`` requires)::

    rod2d     length, height, thickness
    rod3d     length, radius
    conrod2d  centre_distance, small_hole_radius, small_boss_radius,
    conrod3d  big_hole_radius, big_boss_radius, shank_width, thickness
    file      path   (a mesh/CAD file; relative paths are resolved against the spec
                      file's directory and stored absolute), thickness (2D);
                      [geometry.parameters] name = value: DefineConstant values of a
                      .geo (plain numbers in the file's own units, names checked
                      against the file before meshing)
    matrices  stiffness, mass, nodes (files; see :mod:`fxcb.assemble.matrices`),
              stiffness_name, mass_name (OP4/DMIG matrix names), dofs_per_node (3|6).
              A matrix model has no [mesh] and no [material] table: K and M are
              taken as given, in the spec's unit system.

Units and their conversion
--------------------------
A dimensional quantity (geometry lengths, ``mesh.size``, coordinates of ``at``,
``node`` and ``output.points``, ``youngs_modulus``, ``density``) is either a plain
number, taken to be in the spec's unit system, or a string ``"<number> <unit>"``
converted into that system. The unit table is small and explicit (case-sensitive)::

    length    m = 1, cm = 1e-2, mm = 1e-3, um = 1e-6                   [m]
    pressure  Pa = 1, kPa = 1e3, MPa = 1e6, GPa = 1e9, N/mm^2 = 1e6   [Pa]
    density   kg/m^3 = 1, g/cm^3 = 1e3, t/mm^3 = 1e12                 [kg/m^3]

and the unit systems are::

    SI        m,  Pa,  kg/m^3   (and N, kg, s)
    mm-t-s    mm, MPa, t/mm^3   (and N, tonne, s: 1 mm = 1e-3 m, 1 MPa = 1e6 Pa,
                                 1 t/mm^3 = 1e12 kg/m^3)

so a string value is ``number × 10^(e_unit − e_system)``, e.g. ``"457.2 mm"`` is
0.4572 in SI and 457.2 in mm-t-s, ``"206.8 GPa"`` is 2.068e11 in SI and 206800 in
mm-t-s, ``"7840 kg/m^3"`` is 7840 in SI and 7.84e-9 in mm-t-s. All factors are powers
of ten and the scaling is done in decimal arithmetic, so ``"457.2 mm"`` gives exactly
the float ``0.4572``. A unit of the wrong dimension, an unknown unit or a number
without a unit in a string is an error ("wrong units"). Poisson's ratio, integers and
flags are plain values only. Parsed values are stored in the spec's unit system.

Reference conditions
--------------------
``"<INTERFACE>.<DOF>"`` with DOF in ux, uy, uz, rx, ry, rz (2D kinds: ux, uy, rz; the
dimension of a ``file`` geometry is not known here, so all six are accepted), naming
an existing interface, without duplicates; or ``conditions = "mean-axis"`` (free-free,
mean-axis frame); or, for ``method = "cb"`` only, the empty list ``conditions = []``
(none: plain Craig–Bampton, whose basis keeps every interface DOF physical and is the
same whatever conditions are given, since cb applies none; the model file then records
no condition, and a scene or multibody code supports the body through its interface
DOFs). The key itself stays required: an empty list says "no conditions" explicitly.
The empty list is refused, with the reason, for normal-modes and cb-orthogonal (their
free-free model is written ``"mean-axis"``) and the improved methods (they impose nodal
conditions), and with ``output.prestress`` or ``reduction.residual_vectors`` (no
supports). At least one interface is required, except for ``normal-modes`` with
``"mean-axis"``.

``reduction.modes`` is optional: ``None`` means ``normal-modes`` computes
:data:`NORMAL_MODES_DEFAULT_MODES` (10) modes and the CB methods keep all of theirs;
:attr:`ReductionSpec.retained_modes` applies that rule.

Errors
------
Every problem raises :class:`SpecError`, a ``ValueError`` whose one-line message starts
with the dotted key (``material.poissons_ratio: must lie strictly between -1 and 0.5,
got 0.5``; array elements as ``output.points[1][0]``, conditions as
``reference.conditions[2]``) or, for unreadable files, with the file name. Unknown keys
and names get a suggestion from :func:`difflib.get_close_matches`. When the spec came
from a file, the message ends with ``[<file>]``.

Modules
-------
This module holds the parser of the sections and the public API; beside it are
:mod:`fxcb.spec.types` (the keys of each table and the frozen dataclasses),
:mod:`fxcb.spec.values` (numbers with units, points and the other typed values),
:mod:`fxcb.spec.geometry` (the parameters of each geometry kind and the checks that
need the kind) and :mod:`fxcb.spec.data` (:func:`to_dict`, :func:`with_overrides`).
"""
from __future__ import annotations

import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from fxcb.spec.data import to_dict, with_overrides
from fxcb.spec.geometry import GEOMETRY_PARAMS, GeometryReader, is_msh
from fxcb.spec.loads import LoadCase, parse_cases
from fxcb.spec.refine import parse_refine
from fxcb.spec.types import (
    INTERFACE_KEYS,
    INTERFACE_NAME,
    METHODS,
    NORMAL_MODES_DEFAULT_MODES,
    STRESS_PRECISIONS,
    SURFACE_KEYS,
    SURFACE_WHAT,
    TABLE_KEYS,
    TOP_KEYS,
    ZONE_NAME,
    ZONE_SELECTORS,
    ComponentSpec,
    DampingSpec,
    GeometrySpec,
    InterfaceSpec,
    MaterialSpec,
    MeshSpec,
    OutputSpec,
    ReductionSpec,
    ReferenceSpec,
    UnitsSpec,
    ZoneSpec,
)
from fxcb.spec.values import SYSTEM_EXP, is_array, path_problem
from fxcb.tomlread import SpecError, read_toml, show, suggest
from fxcb.vocabulary import (
    COUPLINGS,
    DEFAULT_METHOD,
    DOFS_2D,
    DOFS_3D,
    EIGENSOLVERS,
    MATRICES_KIND,
    MEAN_AXIS,
    NODE_DOFS,
    SOLVERS,
    UNIT_SYSTEMS,
    Method,
    point_index,
    point_name,
)
from geometry.kinds import GEOMETRY_KINDS
from geometry.select import Query

__all__ = [
    "SpecError",
    "ComponentSpec",
    "GeometrySpec",
    "MeshSpec",
    "MaterialSpec",
    "InterfaceSpec",
    "ReferenceSpec",
    "ReductionSpec",
    "OutputSpec",
    "UnitsSpec",
    "DampingSpec",
    "ZoneSpec",
    "load",
    "parse",
    "default_spec_path",
    "with_overrides",
    "to_dict",
    "GEOMETRY_KINDS",
    "GEOMETRY_PARAMS",
    "METHODS",
    "COUPLINGS",
    "SOLVERS",
    "UNIT_SYSTEMS",
    "DOFS_2D",
    "DOFS_3D",
    "MEAN_AXIS",
    "NORMAL_MODES_DEFAULT_MODES",
]

#: The inertia loads of the completeness check (:mod:`fxcb.pipeline.completeness`), by
#: label prefix: the rigid-body accelerations and the unit centrifugal states.
INERTIA_LOADS: dict[str, tuple[str, ...]] = {
    "inertia": ("ux", "uy", "uz", "rx", "ry", "rz"),
    "centrifugal": ("xx", "xy", "xz", "yy", "yz", "zz"),
}

# --------------------------------------------------------------------------- parser

class _Parser(GeometryReader):
    """The sections of a spec, in the order :meth:`component` reads them."""

    def component(self, data: Any) -> ComponentSpec:
        if not isinstance(data, Mapping):
            raise SpecError(f"{self.source}: a spec must be a table, got {show(data)}",
                            key=None, source=self.source)
        self.table(data, self.source)
        self.check_keys(data, TOP_KEYS, "")
        units = self.units(data.get("units", {}))
        self.system = units.system
        name = self.name(data)
        geometry = self.geometry(self.required(data, "geometry", ""))
        self.dim = geometry.dim
        self.kind = geometry.kind
        mesh: MeshSpec | None = None
        material: MaterialSpec | None = None
        if geometry.kind == MATRICES_KIND:
            for table in ("mesh", "material"):
                if table in data:
                    raise self.error(table, "not used by geometry.kind = \"matrices\" "
                                            "(K and M are taken as given)")
        else:
            mesh = self.mesh(data.get("mesh", {}) if is_msh(geometry) else
                             self.required(data, "mesh", ""), geometry)
            material = self.material(self.required(data, "material", ""))
            self.budget(geometry, mesh)
        interfaces = self.interfaces(data.get("interfaces", {}))
        reduction = self.reduction(data.get("reduction", {}))
        ref_table = self.table(self.required(data, "reference", ""), "reference")
        if not interfaces:
            free = (not reduction.method.uses_interfaces
                    and ref_table.get("conditions") == MEAN_AXIS)
            if not free:
                raise self.error("interfaces", "at least one interface is required "
                                 "(only normal-modes with reference.conditions = "
                                 "\"mean-axis\" needs none)")
        reference = self.reference(ref_table, interfaces, geometry, reduction.method)
        output = self.output(data.get("output", {}), name, interfaces)
        self.points_inside(geometry, output.points)
        damping = self.damping(data.get("damping", {}))
        load_cases: tuple[LoadCase, ...] = ()
        if "load_cases" in data:
            load_cases = parse_cases(data["load_cases"], [i.name for i in interfaces],
                                     geometry.dim, self.source)
        zones = self.zones(data["zones"]) if "zones" in data else ()
        return ComponentSpec(name=name, geometry=geometry, mesh=mesh, material=material,
                             interfaces=interfaces, reference=reference,
                             reduction=reduction, output=output, units=units,
                             source=self.source, damping=damping, load_cases=load_cases,
                             zones=zones)

    def zones(self, value: Any) -> tuple[ZoneSpec, ...]:
        """``[zones.NAME]`` tables: exactly one selector each (:class:`ZoneSpec`);
        ``cylinder``/``nearest`` through the interfaces' :meth:`shape_query`.
        """
        tbl = self.table(value, "zones")
        if self.kind == MATRICES_KIND and tbl:
            raise self.error("zones", "not used by geometry.kind = \"matrices\" (a matrix "
                                      "model has no stress shapes to limit to a zone)")
        out: list[ZoneSpec] = []
        for name, body in tbl.items():
            prefix = f"zones.{name}"
            if not ZONE_NAME.match(name):
                raise self.error(prefix, f"invalid zone name {name!r} (letters, digits, "
                                         f"'_' and '-' only)")
            if name == "body":
                raise self.error(prefix, "the name 'body' is the whole body's row of the "
                                         "maxima tables; choose another")
            body = self.table(body, prefix)
            self.check_keys(body, ZONE_SELECTORS, prefix)
            given = [k for k in ZONE_SELECTORS if k in body]
            if len(given) != 1:
                got = "none" if not given else ", ".join(given)
                raise self.error(prefix, f"give exactly one of {', '.join(ZONE_SELECTORS)}, "
                                         f"got {got}")
            key = given[0]
            if key in ("cylinder", "nearest") and self.kind != "file":
                raise self.error(f"{prefix}.{key}", f"a shape query needs CAD faces, "
                                 f"geometry.kind = \"file\" (here {self.kind!r}: give "
                                 f"group, box or surface)")
            if key == "group":
                out.append(ZoneSpec(name, group=self.string(
                    body["group"], f"{prefix}.group", "a physical group name (non-empty "
                                                      "string)")))
            elif key in ("cylinder", "nearest"):
                out.append(ZoneSpec(name, shape=self.shape_query(body, prefix)))
            elif key == "box":
                out.append(ZoneSpec(name, box=self.box(body["box"], f"{prefix}.box")))
            else:
                if body["surface"] is not True:
                    raise self.error(f"{prefix}.surface", f"expected true (every boundary "
                                     f"node), got {show(body['surface'])}")
                out.append(ZoneSpec(name, surface=True))
        return tuple(out)

    def box(self, value: Any, key: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """``{min = [..], max = [..]}`` [length], min ≤ max in every coordinate."""
        tbl = self.table(value, key)
        self.check_keys(tbl, ("min", "max"), key)
        lo = self.point(self.required(tbl, "min", key), f"{key}.min")
        hi = self.point(self.required(tbl, "max", key), f"{key}.max")
        for j, (a, b) in enumerate(zip(lo, hi, strict=True)):
            if not a <= b:
                raise self.error(f"{key}.max[{j}]", f"must not be below min[{j}] "
                                                    f"({b:g} < {a:g})")
        return lo, hi

    def damping(self, value: Any) -> DampingSpec:
        tbl = self.table(value, "damping")
        self.check_keys(tbl, TABLE_KEYS["damping"], "damping")
        if len(tbl) > 1:
            raise self.error("damping", f"give one of modal_ratio, modal_ratios, rayleigh, "
                                        f"got {', '.join(tbl)}")
        if "modal_ratio" in tbl:
            z = self.quantity(tbl["modal_ratio"], "damping.modal_ratio", None)
            return DampingSpec("modal", (self.ratio(z, "damping.modal_ratio"),))
        if "modal_ratios" in tbl:
            raw = tbl["modal_ratios"]
            if not is_array(raw) or not raw:
                raise self.error("damping.modal_ratios", f"expected a non-empty array of "
                                                         f"ratios, got {show(raw)}")
            zs = tuple(self.ratio(self.quantity(z, f"damping.modal_ratios[{j}]", None),
                                  f"damping.modal_ratios[{j}]") for j, z in enumerate(raw))
            return DampingSpec("modal", zs)
        if "rayleigh" in tbl:
            raw = tbl["rayleigh"]
            if not is_array(raw) or len(raw) != 2:
                raise self.error("damping.rayleigh", f"expected [alpha, beta] (C = alpha M + "
                                                     f"beta K), got {show(raw)}")
            a, b = (self.quantity(v, f"damping.rayleigh[{j}]", None) for j, v in enumerate(raw))
            if a < 0 or b < 0:
                raise self.error("damping.rayleigh", f"alpha and beta must be >= 0, got {raw}")
            return DampingSpec("rayleigh", rayleigh=(a, b))
        return DampingSpec()

    def ratio(self, z: float, key: str) -> float:
        if not 0.0 <= z < 1.0:
            raise self.error(key, f"a damping ratio lies in [0, 1), got {z}")
        return z

    def units(self, value: Any) -> UnitsSpec:
        tbl = self.table(value, "units")
        self.check_keys(tbl, TABLE_KEYS["units"], "units")
        system = self.choice(tbl.get("system", "SI"), "units.system", UNIT_SYSTEMS,
                             "unit system")
        return UnitsSpec(system=system)

    def name(self, data: Mapping[str, Any]) -> str:
        if "name" in data:
            name = self.string(data["name"], "name")
        elif self.from_file:
            name = Path(self.source).stem
        else:
            name = "component"
        if "/" in name or "\\" in name or name != name.strip() or not name:
            raise self.error("name", f"must be a plain name (no path separators or "
                                     f"surrounding blanks), got {name!r}")
        if any(ord(c) < 32 or ord(c) == 127 for c in name):
            raise self.error("name", f"must not hold control characters, got {name!r}")
        return name

    def mesh(self, value: Any, geometry: GeometrySpec) -> MeshSpec:
        tbl = self.table(value, "mesh")
        self.check_keys(tbl, TABLE_KEYS["mesh"], "mesh")
        if is_msh(geometry) and "size" not in tbl:
            size = 0.0            # the .msh's own mesh, used as it is
        else:
            size = self.quantity(self.required(tbl, "size", "mesh"), "mesh.size", "length",
                                 positive=True)
        order = self.integer(tbl.get("order", 2), "mesh.order")
        if order not in (1, 2):
            raise self.error("mesh.order", f"must be 1 or 2, got {order}")
        refine = parse_refine(self, tbl.get("refine", []), size, geometry.kind)
        return MeshSpec(size=size, order=order, refine=refine)

    def material(self, value: Any) -> MaterialSpec:
        tbl = self.table(value, "material")
        self.check_keys(tbl, TABLE_KEYS["material"], "material")
        e = self.quantity(self.required(tbl, "youngs_modulus", "material"),
                          "material.youngs_modulus", "pressure", positive=True)
        nu = self.quantity(self.required(tbl, "poissons_ratio", "material"),
                           "material.poissons_ratio", None)
        if not -1.0 < nu < 0.5:
            raise self.error("material.poissons_ratio",
                             f"must lie strictly between -1 and 0.5, got {nu}")
        rho = self.quantity(self.required(tbl, "density", "material"),
                            "material.density", "density", positive=True)
        for key, value, dim in (("youngs_modulus", e, "pressure"), ("density", rho, "density")):
            lo, hi, unit = PHYSICAL_RANGE[dim]
            si = value * 10.0 ** SYSTEM_EXP[self.system][dim]
            if not lo <= si <= hi:
                raise self.error(f"material.{key}", f"{value:g} ({si:g} {unit}) is outside the "
                                 f"range of solids, {lo:g} to {hi:g} {unit}")
        return MaterialSpec(youngs_modulus=e, poissons_ratio=nu, density=rho)

    def interfaces(self, value: Any) -> tuple[InterfaceSpec, ...]:
        tbl = self.table(value, "interfaces")
        out: list[InterfaceSpec] = []
        groups: dict[str, str] = {}
        points: dict[tuple[float, ...], str] = {}
        for name, body in tbl.items():
            prefix = f"interfaces.{name}"
            if not INTERFACE_NAME.match(name):
                raise self.error(prefix, f"invalid interface name {name!r} (must match "
                                         f"{INTERFACE_NAME.pattern})")
            body = self.table(body, prefix)
            self.check_keys(body, INTERFACE_KEYS, prefix)
            given = [k for k in SURFACE_KEYS if k in body]
            allowed = ("grids",) if self.kind == MATRICES_KIND else \
                ("group", "at", "cylinder", "nearest") if self.kind == "file" else ("group", "at")
            for k in given:
                if k not in allowed:
                    raise self.error(f"{prefix}.{k}", f"not used by geometry.kind = "
                                     f"{self.kind!r} (give {' or '.join(allowed)})")
            if len(given) != 1:
                what = [f"'{k}' ({SURFACE_WHAT[k]})" for k in allowed]
                listed = what[0] if len(what) == 1 else \
                    f"{', '.join(what[:-1])} and {what[-1]}"
                got = "neither" if not given else "both" if len(given) == 2 else \
                    ", ".join(given)
                raise self.error(prefix, f"give exactly one of {listed}, got {got}")
            has_group = given[0] == "group"
            group = at = node = None
            shape: Query | None = None
            grids: tuple[int, ...] | None = None
            if given[0] in ("cylinder", "nearest"):
                shape = self.shape_query(body, prefix)
            elif given[0] == "grids":
                grids = self.grid_ids(body["grids"], f"{prefix}.grids")
            elif has_group:
                group = self.string(body["group"], f"{prefix}.group",
                                    "a physical group name (non-empty string)")
                if group in groups:
                    raise self.error(f"{prefix}.group", f"physical group {group!r} is "
                                     f"already used by interface {groups[group]!r}")
                groups[group] = name
            elif given[0] == "at":
                at = self.point(body["at"], f"{prefix}.at")
                if at in points:
                    raise self.error(f"{prefix}.at", f"same point as interface "
                                                     f"{points[at]!r}")
                points[at] = name
            coupling = self.choice(body.get("coupling", "rigid"), f"{prefix}.coupling",
                                   COUPLINGS, "coupling")
            if "node" in body:
                node = self.point(body["node"], f"{prefix}.node")
            out.append(InterfaceSpec(name=name, group=group, at=at, coupling=coupling,
                                     node=node, shape=shape, grids=grids))
        return tuple(out)

    def grid_ids(self, value: Any, key: str) -> tuple[int, ...]:
        """A non-empty array of distinct integer grid ids."""
        if not is_array(value) or not value:
            raise self.error(key, f"expected a non-empty array of grid ids, got {show(value)}")
        ids = tuple(self.integer(v, f"{key}[{j}]") for j, v in enumerate(value))
        if len(set(ids)) != len(ids):
            dup = next(i for i in ids if ids.count(i) > 1)
            raise self.error(key, f"grid {dup} is listed twice")
        return ids

    def reference(self, tbl: Mapping[str, Any], interfaces: Sequence[InterfaceSpec],
                  geometry: GeometrySpec, method: Method = DEFAULT_METHOD) -> ReferenceSpec:
        self.check_keys(tbl, TABLE_KEYS["reference"], "reference")
        conds = self.required(tbl, "conditions", "reference")
        key = "reference.conditions"
        if isinstance(conds, str):
            if conds == MEAN_AXIS:
                return ReferenceSpec(conditions=MEAN_AXIS)
            raise self.error(key, f"expected an array of '<INTERFACE>.<DOF>' strings or "
                                  f"\"{MEAN_AXIS}\", got string {conds!r}"
                                  + suggest(conds, [MEAN_AXIS], list_all=False))
        if not is_array(conds):
            raise self.error(key, f"expected an array of '<INTERFACE>.<DOF>' strings or "
                                  f"\"{MEAN_AXIS}\", got {show(conds)}")
        if not conds:
            # none: plain Craig–Bampton, whose basis keeps every interface DOF physical
            # and is the same whatever conditions are given (they are not applied)
            if method is Method.CB:
                return ReferenceSpec(conditions=())
            raise self.error(key, f"must not be empty for {method.value}: "
                                  f"{NO_CONDITIONS_REASON[method]}")
        names = [i.name for i in interfaces]
        dofs = DOFS_2D if geometry.dim == 2 else DOFS_3D
        seen: set[str] = set()
        out: list[str] = []
        for j, c in enumerate(conds):
            k = f"{key}[{j}]"
            if not isinstance(c, str):
                raise self.error(k, f"expected a string '<INTERFACE>.<DOF>', "
                                    f"got {show(c)}")
            if c == MEAN_AXIS:
                raise self.error(k, f"\"{MEAN_AXIS}\" must be given alone: "
                                    f"conditions = \"{MEAN_AXIS}\"")
            m = re.fullmatch(r"([^.\s]+)\.([^.\s]+)", c)
            if m is None:
                raise self.error(k, f"expected '<INTERFACE>.<DOF>' such as 'O.ux', "
                                    f"got {c!r}")
            iface, dof = m.groups()
            if iface not in names:
                raise self.error(k, f"unknown interface {iface!r} in {c!r}"
                                 + suggest(iface, names))
            if dof not in dofs:
                if dof in DOFS_3D:
                    raise self.error(k, f"DOF {dof!r} in {c!r} does not exist for 2D "
                                        f"kind {geometry.kind!r} (valid: "
                                        f"{', '.join(DOFS_2D)})")
                raise self.error(k, f"unknown DOF {dof!r} in {c!r}" + suggest(dof, dofs))
            if c in seen:
                raise self.error(k, f"duplicate condition {c!r}")
            seen.add(c)
            out.append(c)
        return ReferenceSpec(conditions=tuple(out))

    def reduction(self, value: Any) -> ReductionSpec:
        tbl = self.table(value, "reduction")
        self.check_keys(tbl, TABLE_KEYS["reduction"], "reduction")
        method = Method(self.choice(tbl.get("method", DEFAULT_METHOD.value),
                                    "reduction.method", METHODS, "method"))
        n_fixed = self.integer(tbl.get("fixed_interface_modes", 20),
                               "reduction.fixed_interface_modes", minimum=0)
        modes = None
        if "modes" in tbl:
            modes = self.integer(tbl["modes"], "reduction.modes", minimum=1)
        solver = self.choice(tbl.get("solver", "mumps-cholesky"), "reduction.solver",
                             tuple(SOLVERS), "solver")
        residual = None
        if "residual_vectors" in tbl:
            residual = self.boolean(tbl["residual_vectors"], "reduction.residual_vectors")
            if residual and self.kind == MATRICES_KIND:
                # the matrix path computes no static completeness (no unit loads on
                # grids): asking for its residual vectors must not pass silently
                raise self.error("reduction.residual_vectors", "a matrix model "
                                 "(geometry.kind = \"matrices\") is reduced without static "
                                 "completeness or residual vectors; leave it false")
        eigensolver = self.choice(tbl.get("eigensolver", "block"), "reduction.eigensolver",
                                  EIGENSOLVERS, "eigensolver")
        return ReductionSpec(method=method, fixed_interface_modes=n_fixed, modes=modes,
                             solver=solver, residual_vectors=residual, eigensolver=eigensolver)

    def output(self, value: Any, name: str,
               interfaces: tuple[InterfaceSpec, ...] = ()) -> OutputSpec:
        tbl = self.table(value, "output")
        self.check_keys(tbl, TABLE_KEYS["output"], "output")
        file = self.string(tbl.get("file", f"results/{name}.h5"), "output.file",
                           "a file path string")
        problem = path_problem(file)
        if problem:
            raise self.error("output.file", problem)
        raw = tbl.get("points", [])
        if not is_array(raw):
            raise self.error("output.points", f"expected an array of points, "
                                              f"got {show(raw)}")
        xdmf = self.boolean(tbl.get("xdmf", True), "output.xdmf")
        stress = self.boolean(tbl.get("stress", False), "output.stress")
        precision = self.choice(tbl.get("stress_precision", "float64"),
                                "output.stress_precision", STRESS_PRECISIONS,
                                "a floating-point type")
        prestress = self.boolean(tbl.get("prestress", False), "output.prestress")
        if self.kind == MATRICES_KIND:
            return OutputSpec(file=file, xdmf=xdmf, grids=self.output_grids(raw),
                              stress=self.no_elements(stress, "output.stress",
                                                      "to recover stresses in"),
                              prestress=self.no_elements(prestress, "output.prestress",
                                                         "to assemble the geometric "
                                                         "stiffness of a prestress on"))
        points = tuple(self.point(p, f"output.points[{j}]") for j, p in enumerate(raw))
        loads = self.load_labels(tbl["loads"], interfaces, len(points)) if "loads" in tbl \
            else None
        return OutputSpec(file=file, points=points, xdmf=xdmf, stress=stress,
                          stress_precision=precision, prestress=prestress, loads=loads)

    def load_labels(self, raw: Any, interfaces: tuple[InterfaceSpec, ...],
                    n_points: int) -> tuple[str, ...]:
        """``output.loads``: '<interface>.<dof>' (dof of :data:`NODE_DOFS`),
        'point<j>.<u>' (u in ux, uy, uz; j < the number of output points), or an inertia
        load: 'inertia.<dof>' (a unit rigid-body acceleration, ux … rz) or
        'centrifugal.<ab>' (a unit centrifugal state, xx … zz; rotating parts).
        """
        if not is_array(raw):
            raise self.error("output.loads", f"expected an array of load names like "
                                             f"\"A.uy\" or \"point0.uy\", got {show(raw)}")
        names = {i.name for i in interfaces}
        out = []
        for j, lab in enumerate(raw):
            key = f"output.loads[{j}]"
            if not isinstance(lab, str) or lab.count(".") != 1:
                raise self.error(key, f"expected \"<interface>.<dof>\" or "
                                      f"\"point<j>.<u>\", got {show(lab)}")
            where, dof = lab.split(".")
            j_pt = point_index(where)
            if where in names:
                ok = dof in NODE_DOFS[3]
            elif j_pt is not None:
                # a point the spec does not have (output.points overridden, e.g. by a
                # sweep) matches no load: the name is kept, not refused
                ok = dof in NODE_DOFS[3][:3]
            elif where in INERTIA_LOADS:
                ok = dof in INERTIA_LOADS[where]
            else:
                have = sorted(names) + ([f"{point_name(0)}…{point_name(n_points - 1)}"]
                                        if n_points else [])
                raise self.error(key, f"{where!r} is neither an interface nor an output "
                                      f"point (have {', '.join(have) or 'none'})")
            if not ok:
                valid = NODE_DOFS[3] if where in names else INERTIA_LOADS[where] \
                    if where in INERTIA_LOADS else NODE_DOFS[3][:3]
                raise self.error(key, f"{dof!r} is not a DOF of {where} (valid: "
                                      f"{', '.join(valid)})")
            out.append(lab)
        return tuple(out)

    def output_grids(self, raw: Sequence[Any]) -> tuple[int, ...]:
        """A matrix model's output points: grid ids (positive integers, each once)."""
        grids = []
        for j, g in enumerate(raw):
            if isinstance(g, bool) or not isinstance(g, int) or g <= 0:
                raise self.error(f"output.points[{j}]", "a matrix model's output points are "
                                 f"grid ids (positive integers; it has no cells to locate "
                                 f"a point in), got {show(g)}")
            if g in grids:
                raise self.error(f"output.points[{j}]", f"grid {g} is listed twice")
            grids.append(int(g))
        return tuple(grids)

    def no_elements(self, flag: bool, key: str, what: str) -> bool:
        """``flag`` when false; a matrix model has no elements for what ``key`` asks."""
        if flag:
            raise self.error(key, f"a matrix model (geometry.kind = \"matrices\") has no "
                                  f"elements {what}; leave {key} false")
        return flag


PHYSICAL_RANGE: dict[str, tuple[float, float, str]] = {
    "pressure": (1e3, 1e13, "Pa"),
    "density": (1e-1, 1e5, "kg/m^3"),
}
"""Values a solid can have, in SI: E from soft gels (1 kPa) to ten times diamond
(1.2e12 Pa); ρ from aerogels (~1 kg/m³, one decade below) to ten times osmium
(22 590 kg/m³).  Outside, the spec is taken for a typing or unit slip."""

# --------------------------------------------------------------------------- public API


#: Why an empty ``reference.conditions`` (none) is refused for each method but cb.
NO_CONDITIONS_REASON: dict[Method, str] = {
    Method.NORMAL_MODES: "the modes of the free body are its free-free normal modes, "
                        f"written \"{MEAN_AXIS}\" (the rigid-body modes left out of the "
                        "coordinates, the mean-axis frame)",
    Method.CB_ORTHOGONAL: "its coordinates are modal amplitudes only, and the conditions "
                          "it keeps are what a scene imposes on them; give nodal "
                          f"conditions, or \"{MEAN_AXIS}\" for a free-free body",
    Method.IMPROVED_CB_1: "it imposes nodal reference conditions on the boundary "
                          "coordinates (paper Eq. 33); give them",
    Method.IMPROVED_CB_2: "it imposes nodal reference conditions on K and M (paper "
                          "Eq. 38); give them",
}


def parse(data: Mapping[str, Any], source: str = "<spec>") -> ComponentSpec:
    """Validate a spec mapping (as read from TOML) into a :class:`ComponentSpec`.

    ``source`` names the spec file: it is the default ``name`` (its stem), the base
    for a relative ``geometry.path``, and is appended to error messages; the default
    ``"<spec>"`` means "not from a file" (name "component", paths relative to the
    working directory). Raises :class:`SpecError`.
    """
    return _Parser(os.fspath(source)).component(data)


def load(path: str | os.PathLike[str]) -> ComponentSpec:
    """Read and validate a TOML spec file. SpecError naming the file when it cannot
    be read or is not valid TOML (with tomllib's line and column).
    """
    p = Path(path)
    return parse(read_toml(p, "spec"), source=str(p))


def default_spec_path() -> Path:
    """``examples/extended_rod3d.toml`` of the repository (editable installs)."""
    return Path(__file__).resolve().parents[2] / "examples" / "extended_rod3d.toml"


