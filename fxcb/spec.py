"""The component spec: a TOML file parsed and validated into frozen dataclasses.

A spec describes one flexible component: its geometry, mesh, material, the interfaces
(joints) where it connects to the multibody model, the reference conditions that
remove rigid-body motion from the deformation (paper Eq. 6), the reduction method
and the output. Layout (every table but ``[geometry]``, ``[mesh]``, ``[material]``,
``[reference]`` and, usually, ``[interfaces.*]`` is optional)::

    name = "extended_rod3d"            # default: the file stem

    [units]
    system = "SI"                      # "SI" (default) or "mm-t-s"

    [geometry]
    kind = "rod3d"                     # rod2d | rod3d | conrod2d | conrod3d | file
    length = 0.4572                    # every other key is a parameter of the kind
    radius = "3.175 mm"

    [mesh]
    size = 3.175e-3                    # target element size (length, > 0)
    order = 2                          # 1 or 2 (default 2)

    [material]
    youngs_modulus = "206.8 GPa"
    poissons_ratio = 0.3               # strictly inside (-1, 0.5)
    density = "7840 kg/m^3"

    [interfaces.O]                     # one sub-table per interface
    at = [0.0, 0.0, 0.0]               # a point ... or group = "physical_group", or
                                       # (kind file) a shape: cylinder = {radius = r,
                                       # axis = [0, 0, 1], centre|near = [x, y, z]} or
                                       # nearest = [x, y, z]; (kind matrices) the grid
                                       # ids of the surface: grids = [11, 12, 13]
    coupling = "rigid"                 # rigid (default) | averaging
    # node = [0, 0, 0]                 # interface node; default: surface centroid

    [reference]
    conditions = ["O.ux", "O.uy"]      # <INTERFACE>.<DOF>, or the string "mean-axis"

    [reduction]
    method = "improved-cb-2"           # normal-modes | cb | cb-orthogonal |
                                       # improved-cb-1 | improved-cb-2 (default)
    fixed_interface_modes = 20         # >= 0 (default 20)
    modes = 12                         # retained modes, > 0 (default: see below)
    solver = "mumps-cholesky"          # or "mumps-lu", or "iterative" (CG + GAMG, no
                                       # factor; taken when the factor would not fit)
    residual_vectors = true            # static correction modes for the interface DOFs
                                       # and output points (default: = output.stress)

    [damping]                          # optional, stored with the model
    modal_ratio = 0.02                 # ζ of every mode, or modal_ratios = [ζ1, ζ2, …]
                                       # (one per retained mode), or rayleigh = [α, β]
                                       # (C = α M + β K; α [1/s], β [s])
    eigensolver = "block"              # fixed-interface modes: "block" (blocked MUMPS
                                       # solves) or SLEPc's "krylov-schur"

    [output]
    file = "results/extended_rod3d.h5" # default results/<name>.h5
    points = [[0.1524, 0, 0]]          # output points (default none); a matrix
                                       # model: grid ids, points = [57, 103]
    xdmf = true                        # also write XDMF for ParaView (default true)
    stress = false                     # stage "stress": modal stress shapes in the
                                       # model file and the XDMF (default false)
    prestress = false                  # also the centrifugal/body-force prestress
                                       # stiffness K̄_G, needed by rotating scenes
                                       # (default false; `fxcb simulate` sets it for a
                                       # rotating scene on a component spec)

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

and the unit systems are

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
mean-axis frame). At least one interface is required, except for ``normal-modes`` with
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
"""
from __future__ import annotations

import copy
import math
import os
import re
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from decimal import Decimal
from pathlib import Path
from typing import Any

from fxcb.tomlread import SpecError, error, read_toml, show, suggest, type_name
from fxcb.vocabulary import (
    COUPLINGS,
    DOFS_2D,
    DOFS_3D,
    EIGENSOLVERS,
    GEOMETRY_DIM,
    GEOMETRY_KINDS,
    MATRICES_KIND,
    MEAN_AXIS,
    SOLVERS,
    UNIT_SYSTEMS,
    Method,
)
from geometry.select import CylinderQuery, NearestQuery, Query, parse_query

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

# --------------------------------------------------------------------------- schema

_CONROD_PARAMS = (
    "centre_distance",
    "small_hole_radius",
    "small_boss_radius",
    "big_hole_radius",
    "big_boss_radius",
    "shank_width",
    "thickness",
)
GEOMETRY_PARAMS: dict[str, tuple[str, ...]] = {
    "rod2d": ("length", "height", "thickness"),
    "rod3d": ("length", "radius"),
    "conrod2d": _CONROD_PARAMS,
    "conrod3d": _CONROD_PARAMS,
    "file": ("path", "thickness", "parameters", "trust_geo_code"),
    "matrices": ("stiffness", "mass", "nodes", "stiffness_name", "mass_name",
                 "dofs_per_node"),
}
assert tuple(GEOMETRY_PARAMS) == GEOMETRY_KINDS
_GEOMETRY_DIM = GEOMETRY_DIM
_REQUIRED_PARAMS: dict[str, tuple[str, ...]] = {"file": ("path",), "matrices": ("stiffness",)}
_PATH_PARAMS = ("path", "stiffness", "mass", "nodes")

METHODS: tuple[str, ...] = tuple(m.value for m in Method)
NORMAL_MODES_DEFAULT_MODES = 10
INTERFACE_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")

_TOP_KEYS = ("name", "units", "geometry", "mesh", "material", "interfaces",
             "reference", "reduction", "damping", "output")
_TABLE_KEYS: dict[str, tuple[str, ...]] = {
    "units": ("system",),
    "mesh": ("size", "order"),
    "material": ("youngs_modulus", "poissons_ratio", "density"),
    "reference": ("conditions",),
    "reduction": ("method", "fixed_interface_modes", "modes", "solver", "residual_vectors",
                  "eigensolver"),
    "output": ("file", "points", "xdmf", "stress", "prestress"),
    "damping": ("modal_ratio", "modal_ratios", "rayleigh"),
}
_INTERFACE_KEYS = ("group", "at", "cylinder", "nearest", "grids", "coupling", "node")
_SURFACE_KEYS = ("group", "at", "cylinder", "nearest", "grids")   # exactly one of them
_SURFACE_WHAT = {"group": "a physical group", "at": "a point", "cylinder": "a shape query",
                 "nearest": "the face nearest a point", "grids": "grid ids"}

# unit -> (dimension, power of ten of the unit in SI)
_UNITS: dict[str, tuple[str, int]] = {
    "m": ("length", 0),
    "cm": ("length", -2),
    "mm": ("length", -3),
    "um": ("length", -6),
    "Pa": ("pressure", 0),
    "kPa": ("pressure", 3),
    "MPa": ("pressure", 6),
    "GPa": ("pressure", 9),
    "N/mm^2": ("pressure", 6),
    "kg/m^3": ("density", 0),
    "g/cm^3": ("density", 3),
    "t/mm^3": ("density", 12),
}
# unit system -> dimension -> power of ten of the system's unit in SI
_SYSTEM_EXP: dict[str, dict[str, int]] = {
    "SI": {"length": 0, "pressure": 0, "density": 0},
    "mm-t-s": {"length": -3, "pressure": 6, "density": 12},
}
_EXAMPLE = {"length": "3 mm", "pressure": "206.8 GPa", "density": "7840 kg/m^3"}
_QUANTITY = re.compile(
    r"\s*([+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)\s*(.*?)\s*")


# --------------------------------------------------------------------------- errors

_suggest = suggest
_tname = type_name
_show = show


def _is_array(v: Any) -> bool:
    return isinstance(v, (list, tuple))


# --------------------------------------------------------------------------- dataclasses

@dataclass(frozen=True)
class GeometrySpec:
    """Geometry kind and its parameters (lengths in the spec's unit system; ``path``
    of a ``file`` geometry absolute).
    """

    kind: str
    params: tuple[tuple[str, float | str], ...] = ()
    parameters: tuple[tuple[str, float], ...] = ()

    _MISSING = object()

    def param(self, name: str, default: Any = _MISSING) -> float | str:
        """Value of parameter ``name``; ``default`` (or KeyError) when not given."""
        for key, value in self.params:
            if key == name:
                return value
        if default is not GeometrySpec._MISSING:
            return default
        raise KeyError(f"geometry.{name}: not given for kind {self.kind!r} "
                       f"(given: {', '.join(k for k, _ in self.params) or 'none'})")

    def as_dict(self) -> dict[str, float | str]:
        """The builder's parameters as a dict (without ``parameters``, the .geo's)."""
        return dict(self.params)

    @property
    def file_parameters(self) -> dict[str, float]:
        """``[geometry.parameters]``: DefineConstant values of a .geo file."""
        return dict(self.parameters)

    @property
    def dim(self) -> int | None:
        """2 or 3; None for ``file`` (not known before the mesh is read)."""
        return _GEOMETRY_DIM[self.kind]


@dataclass(frozen=True)
class MeshSpec:
    """Element size [length] and element order (1 or 2)."""
    size: float
    order: int = 2


@dataclass(frozen=True)
class MaterialSpec:
    """Isotropic linear-elastic material in the spec's units."""
    youngs_modulus: float
    poissons_ratio: float
    density: float


@dataclass(frozen=True)
class InterfaceSpec:
    """A joint: the surface of physical group ``group``, the cut/surface at point
    ``at``, the faces a shape query selects (``shape``, kind file:
    :mod:`geometry.select`), or the grid points ``grids`` (kind matrices); coupled to
    one interface node (``node``, default the surface centroid).
    """

    name: str
    group: str | None = None
    at: tuple[float, ...] | None = None
    coupling: str = "rigid"
    node: tuple[float, ...] | None = None
    shape: Query | None = None
    grids: tuple[int, ...] | None = None


@dataclass(frozen=True)
class ReferenceSpec:
    """Reference conditions: a tuple of ``"<INTERFACE>.<DOF>"`` strings, or the string
    ``"mean-axis"`` (free-free, mean-axis frame).
    """

    conditions: tuple[str, ...] | str

    @property
    def mean_axis(self) -> bool:
        """Whether the conditions are the mean-axis (free-free) frame."""
        return self.conditions == MEAN_AXIS

    def nodal(self) -> tuple[tuple[str, str], ...]:
        """((interface, dof), ...) for nodal conditions; () for mean-axis."""
        if self.mean_axis:
            return ()
        return tuple(tuple(c.split(".", 1)) for c in self.conditions)  # type: ignore[misc]


@dataclass(frozen=True)
class ReductionSpec:
    """The reduction method and its sizes and factorisation."""
    method: Method = Method.IMPROVED_CB_2
    fixed_interface_modes: int = 20
    modes: int | None = None
    solver: str = "mumps-cholesky"
    residual_vectors: bool | None = None     # None: on when output.stress is
    eigensolver: str = "block"

    def __post_init__(self) -> None:
        # A method given by name (``replace(r, method="cb")``) becomes the enum; an
        # unknown name is an error naming reduction.method.
        object.__setattr__(self, "method", Method.parse(self.method))

    @property
    def retained_modes(self) -> int | None:
        """``modes``, or 10 for normal-modes when not given (None: CB keeps all)."""
        if self.modes is None and self.method is Method.NORMAL_MODES:
            return NORMAL_MODES_DEFAULT_MODES
        return self.modes


@dataclass(frozen=True)
class DampingSpec:
    """Damping stored with the model: ``kind`` "none", "modal" (``modal_ratios``: one
    ζ for every mode, or one per retained mode) or "rayleigh" (C = α M + β K,
    ``rayleigh`` = (α [1/s], β [s])).
    """
    kind: str = "none"
    modal_ratios: tuple[float, ...] = ()
    rayleigh: tuple[float, float] | None = None

    def ratios(self, count: int) -> tuple[float, ...]:
        """ζ of each of ``count`` modes (a single ratio applies to all).

        Raises:
            ValueError: naming ``damping.modal_ratios`` when the count differs.
        """
        if len(self.modal_ratios) == 1:
            return self.modal_ratios * count
        if len(self.modal_ratios) != count:
            raise ValueError(f"damping.modal_ratios: {len(self.modal_ratios)} ratios for a "
                             f"model of {count} modes")
        return self.modal_ratios


@dataclass(frozen=True)
class OutputSpec:
    """The model file, output points, whether XDMF is written and whether the
    prestress stage (geometric stiffness of unit body-force states) runs.
    """
    file: str
    points: tuple[tuple[float, ...], ...] = ()
    xdmf: bool = True
    stress: bool = False
    prestress: bool = False
    grids: tuple[int, ...] = ()       # a matrix model's output points, by grid id


@dataclass(frozen=True)
class UnitsSpec:
    """The unit system of every value of the spec."""
    system: str = "SI"


@dataclass(frozen=True)
class ComponentSpec:
    """A validated component spec (frozen).  ``mesh`` and ``material`` are None for a
    matrix model (geometry.kind = "matrices"), whose K and M are given.
    """
    name: str
    geometry: GeometrySpec
    mesh: MeshSpec | None
    material: MaterialSpec | None
    interfaces: tuple[InterfaceSpec, ...]
    reference: ReferenceSpec
    reduction: ReductionSpec
    output: OutputSpec
    units: UnitsSpec
    source: str = "<spec>"
    damping: DampingSpec = DampingSpec()

    @property
    def meshed(self) -> tuple[MeshSpec, MaterialSpec]:
        """``(mesh, material)`` of a meshed kind (ValueError for a matrix model)."""
        if self.mesh is None or self.material is None:
            raise ValueError(f"geometry.kind: {self.geometry.kind!r} has no mesh and no "
                             "material (K and M are given)")
        return self.mesh, self.material

    @property
    def residual_vectors(self) -> bool:
        """Whether the reduction adds residual vectors: ``reduction.residual_vectors``,
        by default on exactly when stress shapes are asked for (``output.stress``).
        """
        rv = self.reduction.residual_vectors
        return self.output.stress if rv is None else rv

    def interface(self, name: str) -> InterfaceSpec:
        """The interface called ``name`` (KeyError with a suggestion if none)."""
        for i in self.interfaces:
            if i.name == name:
                return i
        raise KeyError(f"interfaces.{name}: no such interface"
                       + _suggest(name, [i.name for i in self.interfaces]))

    @property
    def dim(self) -> int | None:
        """Spatial dimension: from the geometry kind, or for ``file`` from the points
        given in the spec (None when there are none).
        """
        if self.geometry.dim is not None:
            return self.geometry.dim
        for p in self._points():
            return len(p)
        return None

    def _points(self) -> Iterator[tuple[float, ...]]:
        for i in self.interfaces:
            if i.at is not None:
                yield i.at
            if i.node is not None:
                yield i.node
        yield from self.output.points


# --------------------------------------------------------------------------- parser

class _Parser:
    def __init__(self, source: str) -> None:
        self.source = source
        self.from_file = not (source.startswith("<") and source.endswith(">"))
        self.system = "SI"
        self.dim: int | None = None
        self.dim_key: str | None = None  # where the dimension of a file geometry came from
        self.kind = ""

    # -- errors and helpers
    def error(self, key: str, detail: str) -> SpecError:
        return error(key, detail, self.source if self.from_file else None)

    def table(self, value: Any, key: str) -> Mapping:
        if not isinstance(value, Mapping):
            raise self.error(key, f"expected a table, got {_show(value)}")
        for k in value:
            if not isinstance(k, str):
                raise self.error(key, f"keys must be strings, got {_show(k)}")
        return value

    def check_keys(self, tbl: Mapping, allowed: Sequence[str], prefix: str,
                   what: str = "") -> None:
        for k in tbl:
            if k not in allowed:
                raise self.error(_join(prefix, k),
                                 f"unknown key{what}" + _suggest(k, allowed))

    def required(self, tbl: Mapping, key: str, prefix: str) -> Any:
        if key not in tbl:
            raise self.error(_join(prefix, key), "required key is missing")
        return tbl[key]

    def choice(self, value: Any, key: str, choices: Sequence[str], what: str) -> str:
        if not isinstance(value, str):
            raise self.error(key, f"expected a string ({what}), got {_show(value)}")
        if value not in choices:
            raise self.error(key, f"unknown {what} {value!r}" + _suggest(value, choices))
        return value

    def integer(self, value: Any, key: str, minimum: int | None = None) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f"expected an integer, got {_show(value)}")
        if minimum is not None and value < minimum:
            bound = "positive" if minimum == 1 else f">= {minimum}"
            raise self.error(key, f"must be {bound}, got {value}")
        return int(value)

    def boolean(self, value: Any, key: str) -> bool:
        if not isinstance(value, bool):
            raise self.error(key, f"expected a boolean (true/false), got {_show(value)}")
        return value

    def string(self, value: Any, key: str, what: str = "a non-empty string") -> str:
        if not isinstance(value, str) or not value.strip():
            raise self.error(key, f"expected {what}, got {_show(value)}")
        return value

    def quantity(self, value: Any, key: str, dimension: str | None,
                 positive: bool = False) -> float:
        """A finite number; with a dimension also a unit string, converted."""
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            try:
                x = float(value)
            except OverflowError:
                x = math.inf
        elif isinstance(value, str) and dimension is not None:
            x = self.unit_string(value, key, dimension)
        else:
            expected = "a number"
            if dimension is not None:
                expected += f" or a {dimension} string such as {_EXAMPLE[dimension]!r}"
            raise self.error(key, f"expected {expected}, got {_show(value)}")
        if not math.isfinite(x):
            raise self.error(key, f"must be a finite number, got {value!r}")
        if positive and x <= 0:
            raise self.error(key, f"must be positive, got {value!r}")
        return x

    def unit_string(self, text: str, key: str, dimension: str) -> float:
        m = _QUANTITY.fullmatch(text)
        if m is None:
            raise self.error(key, f"expected a number or a {dimension} string such as "
                                  f"{_EXAMPLE[dimension]!r}, got string {text!r}")
        number, unit = m.group(1), re.sub(r"\s+", "", m.group(2))
        valid = [u for u, (d, _) in _UNITS.items() if d == dimension]
        if not unit:
            raise self.error(key, f"wrong units: no unit in {text!r} (write a plain "
                                  f"number in the spec's unit system, or a unit: "
                                  f"{', '.join(valid)})")
        if unit not in _UNITS:
            raise self.error(key, f"wrong units: unknown unit {unit!r} in {text!r}"
                                  + _suggest(unit, valid))
        unit_dim, unit_exp = _UNITS[unit]
        if unit_dim != dimension:
            raise self.error(key, f"wrong units: {unit!r} is a {unit_dim} unit, expected "
                                  f"a {dimension} unit ({', '.join(valid)})")
        exp = unit_exp - _SYSTEM_EXP[self.system][dimension]
        try:
            return float(Decimal(number).scaleb(exp))
        except OverflowError:  # pragma: no cover - Decimal → float gives inf instead
            return math.inf

    def point(self, value: Any, key: str) -> tuple[float, ...]:
        if not _is_array(value):
            raise self.error(key, f"expected an array of 2 or 3 coordinates, "
                                  f"got {_show(value)}")
        n = len(value)
        if self.dim is not None:
            if n != self.dim:
                origin = (f"like {self.dim_key}" if self.dim_key
                          else f"the geometry is {self.dim}D")
                raise self.error(key, f"expected {self.dim} coordinates ({origin}), "
                                      f"got {n}")
        elif n not in (2, 3):
            raise self.error(key, f"expected 2 or 3 coordinates, got {n}")
        else:
            self.dim, self.dim_key = n, key
        return tuple(self.quantity(c, f"{key}[{j}]", "length")
                     for j, c in enumerate(value))

    # -- sections
    def component(self, data: Any) -> ComponentSpec:
        if not isinstance(data, Mapping):
            raise SpecError(f"{self.source}: a spec must be a table, got {_show(data)}",
                            key=None, source=self.source)
        self.table(data, self.source)
        self.check_keys(data, _TOP_KEYS, "")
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
            mesh = self.mesh(data.get("mesh", {}) if _is_msh(geometry) else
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
        reference = self.reference(ref_table, interfaces, geometry)
        output = self.output(data.get("output", {}), name)
        self.points_inside(geometry, output.points)
        damping = self.damping(data.get("damping", {}))
        return ComponentSpec(name=name, geometry=geometry, mesh=mesh, material=material,
                             interfaces=interfaces, reference=reference,
                             reduction=reduction, output=output, units=units,
                             source=self.source, damping=damping)

    def damping(self, value: Any) -> DampingSpec:
        tbl = self.table(value, "damping")
        self.check_keys(tbl, _TABLE_KEYS["damping"], "damping")
        if len(tbl) > 1:
            raise self.error("damping", f"give one of modal_ratio, modal_ratios, rayleigh, "
                                        f"got {', '.join(tbl)}")
        if "modal_ratio" in tbl:
            z = self.quantity(tbl["modal_ratio"], "damping.modal_ratio", None)
            return DampingSpec("modal", (self.ratio(z, "damping.modal_ratio"),))
        if "modal_ratios" in tbl:
            raw = tbl["modal_ratios"]
            if not _is_array(raw) or not raw:
                raise self.error("damping.modal_ratios", f"expected a non-empty array of "
                                                         f"ratios, got {_show(raw)}")
            zs = tuple(self.ratio(self.quantity(z, f"damping.modal_ratios[{j}]", None),
                                  f"damping.modal_ratios[{j}]") for j, z in enumerate(raw))
            return DampingSpec("modal", zs)
        if "rayleigh" in tbl:
            raw = tbl["rayleigh"]
            if not _is_array(raw) or len(raw) != 2:
                raise self.error("damping.rayleigh", f"expected [alpha, beta] (C = alpha M + "
                                                     f"beta K), got {_show(raw)}")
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
        self.check_keys(tbl, _TABLE_KEYS["units"], "units")
        system = self.choice(tbl.get("system", "SI"), "units.system", UNIT_SYSTEMS,
                             "unit system")
        return UnitsSpec(system=system)

    def name(self, data: Mapping) -> str:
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

    def geometry(self, value: Any) -> GeometrySpec:
        tbl = self.table(value, "geometry")
        kind = self.choice(self.required(tbl, "kind", "geometry"), "geometry.kind",
                           GEOMETRY_KINDS, "geometry kind")
        allowed = GEOMETRY_PARAMS[kind]
        params: dict[str, float | str] = {}
        for k, v in tbl.items():
            if k == "kind":
                continue
            key = f"geometry.{k}"
            if k not in allowed:
                if k == "cuts":
                    raise self.error(key, "not a spec key: cuts are made from the "
                                          "interfaces' 'at' points")
                raise self.error(key, f"unknown key for kind {kind!r}"
                                 + _suggest(k, ("kind",) + allowed))
            if k in _PATH_PARAMS:
                params[k] = self.path(v, key)
            elif k == "trust_geo_code":
                if not isinstance(v, bool):
                    raise self.error(key, f"must be true or false, got {_show(v)}")
                params[k] = v
            elif k in ("stiffness_name", "mass_name"):
                params[k] = self.string(v, key, "a matrix name")
            elif k == "dofs_per_node":
                n = self.integer(v, key)
                if n not in (3, 6):
                    raise self.error(key, f"must be 3 or 6, got {n}")
                params[k] = n
            elif k == "parameters":
                continue
            else:
                params[k] = self.quantity(v, key, "length", positive=True)
        if kind == "file" and "path" in params:     # a script or an unknown file type
            from geometry.fromfile import unsupported

            problem = unsupported(Path(str(params["path"])))
            if problem:
                raise self.error("geometry.path", problem)
        file_parameters: dict[str, float] = {}
        if "parameters" in tbl:
            ptbl = self.table(tbl["parameters"], "geometry.parameters")
            if not str(params.get("path", "")).lower().endswith(".geo"):
                raise self.error("geometry.parameters", "only a .geo file has parameters "
                                 f"(DefineConstant); geometry.path is {params.get('path')!r}")
            for name, v in ptbl.items():
                file_parameters[name] = self.quantity(v, f"geometry.parameters.{name}", None)
        for k in _REQUIRED_PARAMS.get(kind, ()):
            if k not in params:
                raise self.error(f"geometry.{k}", f"required for kind {kind!r}")
        if kind == "file":     # size limits, .msh header, .geo code (before any meshing)
            from geometry.filecheck import check_file

            try:
                check_file(Path(str(params["path"])), bool(params.get("trust_geo_code", False)),
                           allow_empty=True)
            except ValueError as exc:
                raise self.error("geometry.path", str(exc)) from None
        if kind.startswith("conrod"):
            for end in ("small", "big"):
                hole, boss = f"{end}_hole_radius", f"{end}_boss_radius"
                if hole in params and boss in params and \
                        float(params[hole]) >= float(params[boss]):
                    raise self.error(f"geometry.{hole}",
                                     f"must be smaller than geometry.{boss} "
                                     f"({params[hole]} >= {params[boss]})")
        return GeometrySpec(kind=kind, params=tuple(sorted(params.items())),
                            parameters=tuple(sorted(file_parameters.items())))

    def path(self, value: Any, key: str) -> str:
        text = self.string(value, key, "a file path string")
        p = Path(text).expanduser()
        if not p.is_absolute():
            base = Path(self.source).parent if self.from_file else Path.cwd()
            p = base / p
        p = Path(os.path.abspath(p))
        if not p.is_file():
            raise self.error(key, f"file not found: {p}")
        return str(p)

    def mesh(self, value: Any, geometry: GeometrySpec) -> MeshSpec:
        tbl = self.table(value, "mesh")
        self.check_keys(tbl, _TABLE_KEYS["mesh"], "mesh")
        if _is_msh(geometry) and "size" not in tbl:
            size = 0.0            # the .msh's own mesh, used as it is
        else:
            size = self.quantity(self.required(tbl, "size", "mesh"), "mesh.size", "length",
                                 positive=True)
        order = self.integer(tbl.get("order", 2), "mesh.order")
        if order not in (1, 2):
            raise self.error("mesh.order", f"must be 1 or 2, got {order}")
        return MeshSpec(size=size, order=order)

    def points_inside(self, geometry: GeometrySpec, points: Sequence[tuple[float, ...]]) -> None:
        """Refuse, before meshing, an output point outside a rod (exact: the section is
        known) or outside a conrod's x-extent (12.: checked before the expensive part).
        """
        from geometry.params import resolved, x_extent

        kind = geometry.kind
        if kind in ("file", MATRICES_KIND) or not points:
            return
        par = resolved(kind, geometry.as_dict(), self.system)
        lo, hi = x_extent(kind, geometry.as_dict(), self.system) or (0.0, 0.0)
        tol = 1e-9 * (hi - lo)
        for j, p in enumerate(points):
            x = p[0]
            inside = lo - tol <= x <= hi + tol
            if inside and kind == "rod2d":
                inside = abs(p[1]) <= par["height"] / 2 + tol
            elif inside and kind == "rod3d":
                inside = math.hypot(p[1], p[2] if len(p) > 2 else 0.0) <= par["radius"] + tol
            if not inside:
                raise self.error(f"output.points[{j}]", f"point {tuple(p)} lies outside the "
                                 f"body ({kind}, x from {lo:g} to {hi:g})")

    def budget(self, geometry: GeometrySpec, mesh: MeshSpec) -> None:
        """Refuse, before any meshing, a generated body that this machine cannot mesh
        (:func:`fxcb.budget.check_mesh`; a user file is judged by its reader).
        """
        from fxcb import budget
        from geometry.params import resolved, x_extent

        kind = geometry.kind
        if kind in ("file", MATRICES_KIND):
            return
        par = resolved(kind, geometry.as_dict(), self.system)
        fill = 1.0
        if kind == "rod2d":
            extents = {"geometry.length": par["length"], "geometry.height": par["height"]}
        elif kind == "rod3d":
            d = 2.0 * par["radius"]
            extents = {"geometry.length": par["length"], "geometry.radius": d}
            extents["geometry.radius "] = d          # the section's second extent
            fill = math.pi / 4.0
        else:
            lo, hi = x_extent(kind, geometry.as_dict(), self.system) or (0.0, 0.0)
            extents = {"geometry.centre_distance": hi - lo,
                       "geometry.big_boss_radius": 2.0 * par["big_boss_radius"]}
            if kind == "conrod3d":
                extents["geometry.thickness"] = par["thickness"]
            fill = 0.3                                  # bosses and shank: a low estimate
        gdim = 3 if kind.endswith("3d") else 2
        try:
            budget.check_mesh(extents, fill, mesh.size, gdim, mesh.order)
        except ValueError as exc:
            text = str(exc).replace("geometry.radius ", "geometry.radius")
            key, _, detail = text.partition(": ")
            raise self.error(key, detail) from None

    def material(self, value: Any) -> MaterialSpec:
        tbl = self.table(value, "material")
        self.check_keys(tbl, _TABLE_KEYS["material"], "material")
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
            si = value * 10.0 ** _SYSTEM_EXP[self.system][dim]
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
            self.check_keys(body, _INTERFACE_KEYS, prefix)
            given = [k for k in _SURFACE_KEYS if k in body]
            allowed = ("grids",) if self.kind == MATRICES_KIND else \
                ("group", "at", "cylinder", "nearest") if self.kind == "file" else ("group", "at")
            for k in given:
                if k not in allowed:
                    raise self.error(f"{prefix}.{k}", f"not used by geometry.kind = "
                                     f"{self.kind!r} (give {' or '.join(allowed)})")
            if len(given) != 1:
                what = [f"'{k}' ({_SURFACE_WHAT[k]})" for k in allowed]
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

    def shape_query(self, body: Mapping, prefix: str) -> Query:
        """``cylinder = {...}`` or ``nearest = [...]``, lengths in the spec's units
        (unit strings converted), checked by :func:`geometry.select.parse_query`.
        """
        table: dict[str, Any] = {}
        if "nearest" in body:
            table["nearest"] = list(self.point(body["nearest"], f"{prefix}.nearest"))
        else:
            cyl = self.table(body["cylinder"], f"{prefix}.cylinder")
            self.check_keys(cyl, ("radius", "axis", "centre", "near", "tolerance"),
                            f"{prefix}.cylinder")
            conv: dict[str, Any] = dict(cyl)
            if "radius" in cyl:
                conv["radius"] = self.quantity(cyl["radius"], f"{prefix}.cylinder.radius",
                                               "length", positive=True)
            for k in ("centre", "near"):
                if k in cyl:
                    conv[k] = list(self.point(cyl[k], f"{prefix}.cylinder.{k}"))
            table["cylinder"] = conv
        try:
            return parse_query(prefix, table)
        except ValueError as exc:        # "<key>: detail" or "<key> must ..."
            m = re.fullmatch(r"(\S+?):? (.*)", str(exc), flags=re.S)
            key, detail = (m.group(1), m.group(2)) if m else (prefix, str(exc))
            raise self.error(key, detail) from None

    def grid_ids(self, value: Any, key: str) -> tuple[int, ...]:
        """A non-empty array of distinct integer grid ids."""
        if not _is_array(value) or not value:
            raise self.error(key, f"expected a non-empty array of grid ids, got {_show(value)}")
        ids = tuple(self.integer(v, f"{key}[{j}]") for j, v in enumerate(value))
        if len(set(ids)) != len(ids):
            dup = next(i for i in ids if ids.count(i) > 1)
            raise self.error(key, f"grid {dup} is listed twice")
        return ids

    def reference(self, tbl: Mapping, interfaces: Sequence[InterfaceSpec],
                  geometry: GeometrySpec) -> ReferenceSpec:
        self.check_keys(tbl, _TABLE_KEYS["reference"], "reference")
        conds = self.required(tbl, "conditions", "reference")
        key = "reference.conditions"
        if isinstance(conds, str):
            if conds == MEAN_AXIS:
                return ReferenceSpec(conditions=MEAN_AXIS)
            raise self.error(key, f"expected an array of '<INTERFACE>.<DOF>' strings or "
                                  f"\"{MEAN_AXIS}\", got string {conds!r}"
                                  + _suggest(conds, [MEAN_AXIS], list_all=False))
        if not _is_array(conds):
            raise self.error(key, f"expected an array of '<INTERFACE>.<DOF>' strings or "
                                  f"\"{MEAN_AXIS}\", got {_show(conds)}")
        if not conds:
            raise self.error(key, f"must not be empty (use \"{MEAN_AXIS}\" for a "
                                  f"free-free body)")
        names = [i.name for i in interfaces]
        dofs = DOFS_2D if geometry.dim == 2 else DOFS_3D
        seen: set[str] = set()
        out: list[str] = []
        for j, c in enumerate(conds):
            k = f"{key}[{j}]"
            if not isinstance(c, str):
                raise self.error(k, f"expected a string '<INTERFACE>.<DOF>', "
                                    f"got {_show(c)}")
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
                                 + _suggest(iface, names))
            if dof not in dofs:
                if dof in DOFS_3D:
                    raise self.error(k, f"DOF {dof!r} in {c!r} does not exist for 2D "
                                        f"kind {geometry.kind!r} (valid: "
                                        f"{', '.join(DOFS_2D)})")
                raise self.error(k, f"unknown DOF {dof!r} in {c!r}" + _suggest(dof, dofs))
            if c in seen:
                raise self.error(k, f"duplicate condition {c!r}")
            seen.add(c)
            out.append(c)
        return ReferenceSpec(conditions=tuple(out))

    def reduction(self, value: Any) -> ReductionSpec:
        tbl = self.table(value, "reduction")
        self.check_keys(tbl, _TABLE_KEYS["reduction"], "reduction")
        method = Method(self.choice(tbl.get("method", Method.IMPROVED_CB_2.value),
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
        eigensolver = self.choice(tbl.get("eigensolver", "block"), "reduction.eigensolver",
                                  EIGENSOLVERS, "eigensolver")
        return ReductionSpec(method=method, fixed_interface_modes=n_fixed, modes=modes,
                             solver=solver, residual_vectors=residual, eigensolver=eigensolver)

    def output(self, value: Any, name: str) -> OutputSpec:
        tbl = self.table(value, "output")
        self.check_keys(tbl, _TABLE_KEYS["output"], "output")
        file = self.string(tbl.get("file", f"results/{name}.h5"), "output.file",
                           "a file path string")
        problem = path_problem(file)
        if problem:
            raise self.error("output.file", problem)
        raw = tbl.get("points", [])
        if not _is_array(raw):
            raise self.error("output.points", f"expected an array of points, "
                                              f"got {_show(raw)}")
        xdmf = self.boolean(tbl.get("xdmf", True), "output.xdmf")
        stress = self.boolean(tbl.get("stress", False), "output.stress")
        prestress = self.boolean(tbl.get("prestress", False), "output.prestress")
        if self.kind == MATRICES_KIND:
            return OutputSpec(file=file, xdmf=xdmf, grids=self.output_grids(raw),
                              stress=self.no_elements(stress, "output.stress",
                                                      "to recover stresses in"),
                              prestress=self.no_elements(prestress, "output.prestress",
                                                         "to assemble the geometric "
                                                         "stiffness of a prestress on"))
        points = tuple(self.point(p, f"output.points[{j}]") for j, p in enumerate(raw))
        return OutputSpec(file=file, points=points, xdmf=xdmf, stress=stress,
                          prestress=prestress)

    def output_grids(self, raw: Sequence[Any]) -> tuple[int, ...]:
        """A matrix model's output points: grid ids (positive integers, each once)."""
        grids = []
        for j, g in enumerate(raw):
            if isinstance(g, bool) or not isinstance(g, int) or g <= 0:
                raise self.error(f"output.points[{j}]", "a matrix model's output points are "
                                 f"grid ids (positive integers; it has no cells to locate "
                                 f"a point in), got {_show(g)}")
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

NAME_MAX = 255
PATH_MAX = 4096


def path_problem(path: str) -> str:
    """Why ``path`` cannot name an output file on this system ("" when it can): a NUL
    character, a component longer than NAME_MAX bytes or a path longer than PATH_MAX.
    """
    if "\0" in path:
        return "a path must not contain a NUL character"
    raw = os.fsencode(path)
    if len(raw) >= PATH_MAX:
        return f"the path is {len(raw)} bytes long (at most {PATH_MAX - 1})"
    longest = max((len(part) for part in raw.split(b"/")), default=0)
    if longest > NAME_MAX:
        return f"a path component is {longest} bytes long (at most {NAME_MAX})"
    return ""


def _is_msh(geometry: GeometrySpec) -> bool:
    return geometry.kind == "file" and str(geometry.as_dict().get("path", "")).lower().endswith(".msh")


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


# --------------------------------------------------------------------------- public API

def parse(data: Mapping, source: str = "<spec>") -> ComponentSpec:
    """Validate a spec mapping (as read from TOML) into a :class:`ComponentSpec`.

    ``source`` names the spec file: it is the default ``name`` (its stem), the base
    for a relative ``geometry.path``, and is appended to error messages; the default
    ``"<spec>"`` means "not from a file" (name "component", paths relative to the
    working directory). Raises :class:`SpecError`.
    """
    return _Parser(os.fspath(source)).component(data)


def load(path: str | os.PathLike) -> ComponentSpec:
    """Read and validate a TOML spec file. SpecError naming the file when it cannot
    be read or is not valid TOML (with tomllib's line and column).
    """
    p = Path(path)
    return parse(read_toml(p, "spec"), source=str(p))


def default_spec_path() -> Path:
    """``examples/extended_rod3d.toml`` of the repository (editable installs)."""
    return Path(__file__).resolve().parents[1] / "examples" / "extended_rod3d.toml"


def _plain(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {k: _plain(v) for k, v in obj.items()}
    if _is_array(obj):
        return [_plain(v) for v in obj]
    return copy.deepcopy(obj)


def with_overrides(spec_data: Mapping, overrides: Mapping[str, object]) -> dict:
    """A new nested dict: ``spec_data`` (not modified) with dotted-key overrides, e.g.
    ``{"geometry.length": 0.5, "interfaces.A.at": [0.3, 0, 0]}``, for parametric
    sweeps. A value of ``None`` removes the key (TOML has no null). A whole table can be
    replaced (``"mesh": {...}``), and a new interface added as a table
    (``"interfaces.C": {"at": [...]}``). Keys are checked against the schema (geometry
    keys against the final kind; interface names against the existing ones); unknown
    ones raise SpecError with a suggestion. Values are validated by :func:`parse`.
    """
    data = _plain(spec_data)
    if not isinstance(data, dict):
        raise SpecError(f"<spec>: a spec must be a table, got {_show(spec_data)}")
    geometry: Any = data.get("geometry")
    kind = geometry.get("kind") if isinstance(geometry, dict) else None
    over_geometry: Any = overrides.get("geometry")
    if isinstance(over_geometry, Mapping):
        kind = over_geometry.get("kind", kind)
    kind = overrides.get("geometry.kind", kind)
    all_geometry_keys = ("kind",) + tuple(dict.fromkeys(
        p for ps in GEOMETRY_PARAMS.values() for p in ps))
    if kind in GEOMETRY_PARAMS:
        geometry_keys = ("kind",) + GEOMETRY_PARAMS[kind]
        geometry_what = f" for geometry kind {kind!r}"
    else:
        geometry_keys, geometry_what = all_geometry_keys, ""
    existing = data.get("interfaces")
    names = [n for n in existing] if isinstance(existing, dict) else []

    def fail(key: str, detail: str) -> SpecError:
        return SpecError(f"{key}: {detail}", key=key)

    for dotted, value in overrides.items():
        if not isinstance(dotted, str) or not dotted or "" in dotted.split("."):
            raise fail(str(dotted), "override keys must be dotted names such as "
                                    "'geometry.length'")
        parts = dotted.split(".")
        top = parts[0]
        if top not in _TOP_KEYS:
            raise fail(dotted, f"unknown key {top!r}" + _suggest(top, _TOP_KEYS))
        depth = 1  # number of parts the schema allows
        if top == "geometry":
            # geometry.parameters.<name>: a .geo's DefineConstant (names checked against
            # the file by the pipeline, before meshing)
            depth = 3 if len(parts) >= 2 and parts[1] == "parameters" else 2
            # removing (None) a parameter of another kind is allowed when switching kind
            keys = geometry_keys if value is not None else all_geometry_keys
            if len(parts) >= 2 and parts[1] not in keys:
                raise fail(dotted, f"unknown key {parts[1]!r}{geometry_what}"
                           + _suggest(parts[1], geometry_keys))
        elif top == "interfaces":
            depth = 3
            if len(parts) >= 2 and parts[1] not in names:
                adding = len(parts) == 2 and isinstance(value, Mapping)
                if not adding:
                    raise fail(dotted, f"unknown interface {parts[1]!r}"
                               + _suggest(parts[1], names))
            if len(parts) >= 3 and parts[2] not in _INTERFACE_KEYS:
                raise fail(dotted, f"unknown key {parts[2]!r}"
                           + _suggest(parts[2], _INTERFACE_KEYS))
        elif top in _TABLE_KEYS:
            depth = 2
            if len(parts) >= 2 and parts[1] not in _TABLE_KEYS[top]:
                raise fail(dotted, f"unknown key {parts[1]!r}"
                           + _suggest(parts[1], _TABLE_KEYS[top]))
        if len(parts) > depth:
            raise fail(dotted, f"{'.'.join(parts[:depth])!r} is not a table")
        node = data
        for j, part in enumerate(parts[:-1]):
            child = node.get(part)
            if child is None:
                if value is None:
                    break
                child = node[part] = {}
            if not isinstance(child, dict):
                raise fail(dotted, f"{'.'.join(parts[:j + 1])!r} is not a table in the "
                                   f"spec data")
            node = child
        else:
            if value is None:
                node.pop(parts[-1], None)
            else:
                node[parts[-1]] = _plain(value)
    return data


def to_dict(spec: ComponentSpec) -> dict:
    """Plain nested dict (JSON- and TOML-serialisable; ``None`` fields omitted), in the
    spec's unit system; ``parse(to_dict(s), s.source) == s``. ``source`` is not a spec
    key and is not included.
    """
    interfaces: dict[str, dict] = {}
    for i in spec.interfaces:
        body: dict[str, Any] = {}
        if i.group is not None:
            body["group"] = i.group
        if i.at is not None:
            body["at"] = list(i.at)
        if isinstance(i.shape, NearestQuery):
            body["nearest"] = list(i.shape.point)
        elif isinstance(i.shape, CylinderQuery):
            q = i.shape
            cyl: dict[str, Any] = {"radius": q.radius, "axis": list(q.axis),
                                   "tolerance": q.tolerance}
            if q.centre is not None:
                cyl["centre"] = list(q.centre)
            if q.near is not None:
                cyl["near"] = list(q.near)
            body["cylinder"] = cyl
        if i.grids is not None:
            body["grids"] = list(i.grids)
        body["coupling"] = i.coupling
        if i.node is not None:
            body["node"] = list(i.node)
        interfaces[i.name] = body
    reduction: dict[str, Any] = {
        "method": spec.reduction.method.value,
        "fixed_interface_modes": spec.reduction.fixed_interface_modes,
    }
    if spec.reduction.modes is not None:
        reduction["modes"] = spec.reduction.modes
    reduction["solver"] = spec.reduction.solver
    if spec.reduction.residual_vectors is not None:
        reduction["residual_vectors"] = spec.reduction.residual_vectors
    if spec.reduction.eigensolver != "block":
        reduction["eigensolver"] = spec.reduction.eigensolver
    conditions = spec.reference.conditions
    geometry: dict[str, Any] = {"kind": spec.geometry.kind, **spec.geometry.as_dict()}
    if spec.geometry.parameters:
        geometry["parameters"] = spec.geometry.file_parameters
    out: dict[str, Any] = {
        "name": spec.name,
        "units": {"system": spec.units.system},
        "geometry": geometry,
    }
    if spec.mesh is not None:
        out["mesh"] = {"size": spec.mesh.size, "order": spec.mesh.order}
    if spec.material is not None:
        out["material"] = {
            "youngs_modulus": spec.material.youngs_modulus,
            "poissons_ratio": spec.material.poissons_ratio,
            "density": spec.material.density,
        }
    out.update({
        "interfaces": interfaces,
        "reference": {"conditions": conditions if isinstance(conditions, str)
                      else list(conditions)},
        "reduction": reduction,
        **({"damping": {"modal_ratios": list(spec.damping.modal_ratios)}
            if spec.damping.kind == "modal" else
            {"rayleigh": list(spec.damping.rayleigh or ())}}
           if spec.damping.kind != "none" else {}),
        "output": {
            "file": spec.output.file,
            "points": list(spec.output.grids) if spec.geometry.kind == MATRICES_KIND
            else [list(p) for p in spec.output.points],
            "xdmf": spec.output.xdmf,
            "stress": spec.output.stress,
            "prestress": spec.output.prestress,
        },
    })
    return out
