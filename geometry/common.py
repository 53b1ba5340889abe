"""Shared types of the geometry builders: the result, the group registry and the names
every builder uses; the session, high-order meshing, cuts and parameter validation are
in :mod:`geometry.session`, :mod:`geometry.highorder`, :mod:`geometry.cuts` and
:mod:`geometry.params` (re-exported here for the builders).

Every builder follows the same sequence: :func:`start_model` (initialise gmsh if needed,
clear it, add a fresh model, reset the meshing options), build the CAD with the
OpenCASCADE kernel, :func:`fragment_at_cuts` so that the planes x = c are made of mesh
facets, define the physical groups with :class:`GroupRegistry`, and :func:`generate`
(mesh of dimension gdim, then curved second-order nodes for order 2; inverted curved
slivers are straightened).  gmsh steps that can fail mid-mesh go through
:func:`run_gmsh`, which keeps a failure from poisoning later builds in the process.

Lengths are in the length unit of the parameters the builder receives (the spec's;
the defaults are in metres).  The cell group is always named ``"body"``.

The builders are scale-free: gmsh and OpenCASCADE have absolute tolerances (the
OpenCASCADE shape tolerance 1e-7, ``Geometry.Tolerance`` 1e-8, the mesher's own), so a
body built in millimetres would get another mesh than the same body in metres.  Each
builder therefore models and meshes its body in coordinates divided by its size (the
unit of :class:`Frame`, so that the body spans about [0, 1]) and
:func:`finish_body` multiplies the mesh nodes back by it: the same body in any length
unit gets the same mesh, up to that unit and round-off.  Only the mesh is scaled back;
the CAD entities of the gmsh model stay in the normalised coordinates
(:attr:`GeometryResult.cad_unit`).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import gmsh

from .cuts import (
    check_cuts,
    entities_on_cylinder,
    entities_on_plane,
    fragment_at_cuts,
    geometric_tolerance,
)
from .highorder import generate, inverted_elements, mesh_order, scale_nodes, straighten_inverted
from .params import (
    as_float,
    check_mesh_size,
    check_order,
    check_positive,
    cut_group_name,
    resolve_params,
)
from .refine import Refinement
from .session import close_session, ensure_session, run_gmsh, set_mesh_options, start_model

__all__ = [
    "CELL_GROUP", "CURVATURE_ELEMENTS", "GeometryResult", "GroupRegistry", "as_float",
    "check_cuts", "check_mesh_size", "check_order", "check_positive", "close_session",
    "cut_group_name", "ensure_session", "entities_on_cylinder", "entities_on_plane",
    "fragment_at_cuts", "generate", "geometric_tolerance", "inverted_elements",
    "Frame", "mesh_order", "resolve_params", "run_gmsh", "scale_nodes",
    "set_mesh_options", "start_model", "straighten_inverted",
]

CELL_GROUP = "body"
"""Name of the physical group that holds every cell."""

CURVATURE_ELEMENTS = 12
"""Elements per 2π of boundary curvature used by builders with small holes."""

@dataclass(frozen=True)
class GeometryResult:
    """A meshed gmsh model, left as gmsh's current model.

    Attributes:
        gdim: Geometric (and topological) dimension, 2 or 3.
        groups: Physical group name -> (dim, physical tag).  Tags are unique across
            dimensions; names on the same entities share one tag (e.g. "x=0" and
            "end_x0"), and the gmsh model carries the first name only.
        cell_group: Name of the cell group, always ``"body"``.
        axis_cuts: Sorted x positions [length unit] where the mesh is conforming and which have a
            group ``f"x={c:g}"`` (see :func:`cut_group_name`).
        kind: Builder kind ("rod2d", "rod3d", "conrod2d", "conrod3d", "file").
        parameters: Resolved parameters (defaults filled in), for provenance.
            Dimensions in the length unit received; 2D kinds carry ``thickness`` for
            plane stress.
        mesh_size: Characteristic element size [length unit] requested.
        order: Geometric order of the mesh, 1 or 2.
        x_extent: (x_min, x_max) [length unit] of the body.
        subdomains: Only for kind "file": further cell-dimension physical groups of the
            file, name -> gmsh entity tags.  They are removed from the gmsh model's
            physical groups, because ``gmshio.model_to_mesh`` would take their cells a
            second time.
        straightened: Order 2 only: number of curved elements that came out inverted
            and were given straight sides (normally 0; see ``common.generate``).
        cad_unit: Length [length unit] of one unit of the coordinates in which the
            CAD entities of the gmsh model were built (a generated body is modelled
            in coordinates divided by its size, see the module docstring; 1 for a
            file): an entity's measure (``occ.getMass``) × cad_unit^dim is in the
            length unit.  The mesh nodes are always in the length unit.
    """

    gdim: int
    groups: dict[str, tuple[int, int]]
    cell_group: str
    axis_cuts: tuple[float, ...]
    kind: str = ""
    parameters: dict[str, float | str] = field(default_factory=dict)
    mesh_size: float = 0.0
    order: int = 1
    x_extent: tuple[float, float] = (0.0, 0.0)
    subdomains: dict[str, tuple[int, ...]] = field(default_factory=dict)
    straightened: int = 0
    cad_unit: float = 1.0

    def group(self, name: str) -> tuple[int, int]:
        """(dim, physical tag) of a group; ValueError listing the groups if unknown."""
        try:
            return self.groups[name]
        except KeyError:
            raise ValueError(
                f"no physical group {name!r}; groups are {', '.join(sorted(self.groups))}"
            ) from None


class GroupRegistry:
    """Defines physical groups with tags unique across dimensions (1, 2, 3, …).

    A group on exactly the same entities as an existing one (e.g. a cut at x = 0 and
    "end_x0") becomes an alias: same (dim, tag), no second gmsh physical group.  DOLFINx
    meshtags hold one value per facet, so a second group would be lost there anyway.
    """

    def __init__(self) -> None:
        self.groups: dict[str, tuple[int, int]] = {}
        self._by_entities: dict[tuple[int, frozenset[int]], tuple[int, int]] = {}

    def add(self, name: str, dim: int, tags: Sequence[int]) -> None:
        """Add physical group name on the dim-entities tags (raises if empty/duplicate)."""
        if not tags:
            raise ValueError(f"geometry: group {name!r} would be empty")
        if name in self.groups:
            raise ValueError(f"geometry: group {name!r} defined twice")
        key = (dim, frozenset(int(t) for t in tags))
        if key in self._by_entities:
            self.groups[name] = self._by_entities[key]
            return
        tag = 1 + max((t for _, t in self.groups.values()), default=0)
        gmsh.model.addPhysicalGroup(dim, sorted(key[1]), tag)
        gmsh.model.setPhysicalName(dim, tag, name)
        self.groups[name] = (dim, tag)
        self._by_entities[key] = (dim, tag)

    def add_body(self, gdim: int) -> None:
        """Group "body" on all gdim-entities of the current model."""
        self.add(CELL_GROUP, gdim, [tag for _, tag in gmsh.model.getEntities(gdim)])

    def add_cuts(self, gdim: int, cuts: Sequence[float], frame: Frame) -> None:
        """One group ``f"x={c:g}"`` per cut: the (gdim-1)-entities in the plane x = c.

        Args:
            gdim: the body's dimension.
            cuts: the x positions [length unit].
            frame: the normalised coordinates the CAD lies in.
        """
        for c in cuts:
            tags = entities_on_plane(gdim, frame(c), frame(frame.tol))
            if not tags:
                raise ValueError(f"geometry.cuts: the plane x = {c:g} does not intersect the body")
            self.add(cut_group_name(c), gdim - 1, tags)


@dataclass(frozen=True)
class Frame:
    """The normalised coordinates a generated body is modelled and meshed in.

    Attributes:
        unit: Length [length unit] of one normalised unit: the body's size, so that it
            spans about [0, 1].
        tol: Tolerance of "lies on a plane" [length unit], 1e-6 of the size.
    """

    unit: float
    tol: float

    @classmethod
    def of(cls, size: float) -> Frame:
        """The frame of a body of the given size [length unit]; unit and tolerance are
        proportional to it, so the same body in another length unit is modelled in the
        same normalised coordinates (see the module docstring).
        """
        unit = float(size)
        return cls(unit, geometric_tolerance((0.0, 1.0), 1.0) * unit)

    def __call__(self, x: float) -> float:
        """The length x [length unit] in normalised coordinates: x / unit, rounded to 12
        significant digits.  The mesher's decisions change with the last bit of its
        input (a length 1 ulp longer can give another node count), so the round-off
        of a unit conversion (0.15 m / 0.212 m against 150 mm / 212 mm) is rounded
        away before gmsh sees it.
        """
        return float(f"{x / self.unit:.12g}")

    def refinement(self, ref: Refinement) -> Refinement:
        """A local size (``[[mesh.refine]]``) with every length in normalised
        coordinates (each rounded as by :meth:`__call__`).
        """
        def pts(p: tuple[float, ...]) -> tuple[float, ...]:
            return tuple(self(v) for v in p)

        return replace(ref, size=self(ref.size), lo=pts(ref.lo), hi=pts(ref.hi),
                       centre=pts(ref.centre), radius=self(ref.radius),
                       length=self(ref.length), distance=self(ref.distance))


def finish_body(kind: str, gdim: int, registry: GroupRegistry, axis_cuts: tuple[float, ...],
                params: dict[str, float | str], mesh_size: float, order: int,
                extent: tuple[float, float], frame: Frame,
                refine: Sequence[Refinement] = ()) -> GeometryResult:
    """The tail every generated body shares: the cut groups, the local sizes of
    ``refine`` (:func:`geometry.refine.prepare`: budget, fields), the mesh of dimension
    ``gdim`` at ``order`` (:func:`geometry.highorder.generate`), the refined mesh's
    node count (:func:`geometry.refine.check_meshed`), the nodes scaled from the
    normalised coordinates back to the length unit (x ← unit · x), and the result.

    Args:
        kind: the builder's kind.
        gdim: the body's dimension.
        registry: the groups defined so far.
        axis_cuts: the cuts' x positions [length unit].
        params: the resolved parameters [length unit].
        mesh_size: the element size asked for [length unit].
        order: 1 or 2.
        extent: the body's x-extent [length unit].
        frame: the normalised coordinates the CAD was built in (:class:`Frame`).
        refine: the local sizes [length unit]; set in the normalised coordinates.
    """
    from .refine import check_meshed, prepare

    registry.add_cuts(gdim, axis_cuts, frame)
    prepare(tuple(frame.refinement(r) for r in refine), frame(mesh_size), gdim, 1.0, order)
    straightened = generate(gdim, order)
    check_meshed(refine, gdim, order)
    scale_nodes(frame.unit)
    return GeometryResult(gdim=gdim, groups=dict(registry.groups), cell_group="body",
                          axis_cuts=axis_cuts, kind=kind, parameters=params,
                          mesh_size=mesh_size, order=order, x_extent=extent,
                          straightened=straightened, cad_unit=frame.unit)
