"""The schema of a component spec: the keys of each table and the frozen dataclasses
a parsed spec is made of (:mod:`fxcb.spec` parses into them).
"""
from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, cast

from fxcb.spec.loads import LoadCase
from fxcb.tomlread import suggest
from fxcb.vocabulary import DEFAULT_METHOD, MEAN_AXIS, Method
from geometry.kinds import KINDS
from geometry.refine import Refinement
from geometry.select import NearestQuery, Query

__all__ = [
    "ComponentSpec", "DampingSpec", "GeometrySpec", "INTERFACE_KEYS", "INTERFACE_NAME",
    "InterfaceSpec", "MaterialSpec", "MeshSpec", "METHODS", "NORMAL_MODES_DEFAULT_MODES",
    "OutputSpec", "ReductionSpec", "ReferenceSpec", "SURFACE_KEYS", "SURFACE_WHAT",
    "TABLE_KEYS", "TOP_KEYS", "UnitsSpec", "ZONE_KEYS", "ZONE_NAME", "ZONE_SELECTORS",
    "ZoneSpec",
]

METHODS: tuple[str, ...] = tuple(m.value for m in Method)
NORMAL_MODES_DEFAULT_MODES = 10
INTERFACE_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")

TOP_KEYS = ("name", "units", "geometry", "mesh", "material", "interfaces",
             "reference", "reduction", "damping", "output", "load_cases", "zones")
TABLE_KEYS: dict[str, tuple[str, ...]] = {
    "units": ("system",),
    "mesh": ("size", "order", "refine"),
    "material": ("youngs_modulus", "poissons_ratio", "density"),
    "reference": ("conditions",),
    "reduction": ("method", "fixed_interface_modes", "modes", "solver", "residual_vectors",
                  "eigensolver"),
    "output": ("file", "points", "xdmf", "stress", "stress_precision", "prestress", "loads"),
    "damping": ("modal_ratio", "modal_ratios", "rayleigh"),
}
INTERFACE_KEYS = ("group", "at", "cylinder", "nearest", "grids", "coupling", "node")
SURFACE_KEYS = ("group", "at", "cylinder", "nearest", "grids")   # exactly one of them
#: A zone name: letters, digits, "_" and "-" (an HDF5 dataset name and a CSV cell).
ZONE_NAME = re.compile(r"^[A-Za-z0-9_-]+$")
ZONE_SELECTORS = ("group", "cylinder", "nearest", "box", "surface")   # exactly one
ZONE_KEYS = ZONE_SELECTORS
SURFACE_WHAT = {"group": "a physical group", "at": "a point", "cylinder": "a shape query",
                 "nearest": "the face nearest a point", "grids": "grid ids"}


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
            return cast(float | str, default)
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
        return KINDS[self.kind].gdim


@dataclass(frozen=True)
class MeshSpec:
    """Element size [length], element order (1 or 2) and the local refinements
    (``[[mesh.refine]]``, lengths in the spec's units).
    """
    size: float
    order: int = 2
    refine: tuple[Refinement, ...] = ()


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
class ZoneSpec:
    """A stress zone ``[zones.NAME]``: a set of mesh nodes chosen by one selector.

    Exactly one of:

    * ``group``: the nodes of a physical group of the mesh (a facet group: the nodes on
      its facets; a cell group: the nodes of its cells);
    * ``shape`` (kind file): the nodes on the faces a ``cylinder`` or ``nearest`` query
      selects (:mod:`geometry.select`, as for an interface);
    * ``box``: (min, max) corners [length of the spec's unit system]: the nodes x with
      min − τ ≤ x ≤ max + τ in every coordinate, τ = 1e-9 × the mesh's bounding-box
      diagonal (a node on a face of the box is inside whatever the round-off);
    * ``surface``: every node on the boundary of the body (its exterior facets).
    """

    name: str
    group: str | None = None
    shape: Query | None = None
    box: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    surface: bool = False

    @property
    def selector(self) -> str:
        """The selector's key: group, cylinder, nearest, box or surface."""
        if self.group is not None:
            return "group"
        if self.shape is not None:
            return "nearest" if isinstance(self.shape, NearestQuery) else "cylinder"
        return "box" if self.box is not None else "surface"


@dataclass(frozen=True)
class ReferenceSpec:
    """Reference conditions: a tuple of ``"<INTERFACE>.<DOF>"`` strings, the string
    ``"mean-axis"`` (free-free, mean-axis frame), or the empty tuple (none: plain
    Craig–Bampton, method cb only, whose basis keeps every interface DOF physical and
    needs no reference condition).
    """

    conditions: tuple[str, ...] | str

    @property
    def mean_axis(self) -> bool:
        """Whether the conditions are the mean-axis (free-free) frame."""
        return self.conditions == MEAN_AXIS

    @property
    def none(self) -> bool:
        """Whether there are no reference conditions at all (``conditions = []``)."""
        return self.conditions == ()

    @property
    def supported(self) -> bool:
        """Whether the conditions support the body (nodal conditions): neither
        mean-axis nor none.
        """
        return not (self.mean_axis or self.none)

    def nodal(self) -> tuple[tuple[str, str], ...]:
        """((interface, dof), ...) for nodal conditions; () for mean-axis."""
        if self.mean_axis:
            return ()
        return tuple(tuple(c.split(".", 1)) for c in self.conditions)  # type: ignore[misc]


@dataclass(frozen=True)
class ReductionSpec:
    """The reduction method and its sizes and factorisation."""
    method: Method = DEFAULT_METHOD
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


#: ``output.stress_precision`` values: numpy dtype names.
STRESS_PRECISIONS: tuple[str, ...] = ("float64", "float32")


@dataclass(frozen=True)
class OutputSpec:
    """The model file, output points, whether XDMF is written and whether the
    prestress stage (geometric stiffness of unit body-force states) runs.
    """
    file: str
    points: tuple[tuple[float, ...], ...] = ()
    xdmf: bool = True
    stress: bool = False
    #: the floating-point type the stress and strain shapes are stored in
    #: (:data:`STRESS_PRECISIONS`); float32 halves their share of the model file
    stress_precision: str = "float64"
    prestress: bool = False
    grids: tuple[int, ...] = ()       # a matrix model's output points, by grid id
    #: the unit loads the model is meant to carry, '<interface>.<dof>' or
    #: 'point<j>.<u>' (completeness labels); None: every free interface DOF and every
    #: output-point direction.  A completeness deficit at one of them is a warning, at
    #: any other load a line of the report.
    loads: tuple[str, ...] | None = None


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
    #: ``[[load_cases]]`` for ``fxcb static`` (:mod:`fxcb.spec.loads`); not part of the
    #: reduced model (nothing of the reduction depends on them, nor do the cache keys)
    load_cases: tuple[LoadCase, ...] = ()
    #: ``[zones.NAME]``: named node sets for stress output, maxima tables and fatigue
    #: (resolved after meshing, stored in the model file; nothing of the reduction
    #: depends on them)
    zones: tuple[ZoneSpec, ...] = ()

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
                       + suggest(name, [i.name for i in self.interfaces]))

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
