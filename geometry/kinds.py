"""The geometry kinds (``geometry.kind``), registered in one place, without gmsh.

Each :class:`Kind` has every part a kind needs: its dimension, its ``[geometry]``
parameters (with the required ones and the builder's defaults), its builder (a gmsh
function of this package; none for ``matrices``, a user's own K and M), what can be
checked before meshing (the body's x-extent, whether a point lies inside its section,
the extents and fill of the mesh budget, its own parameter rules) and its docs entry.
The spec reader, the pre-checks and :func:`geometry.build` take all of it from
:data:`KINDS`; :func:`check_kinds` refuses, at import, a kind that lacks a part or a
registry that does not match the vocabulary's list of kinds
(:data:`KINDS`, the one list of the kinds).  A new kind is its builder module plus one
entry here and its test.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

from fxcb.vocabulary import MATRICES_KIND

from .params import DEFAULTS, scaled_defaults

__all__ = ["KINDS", "Kind", "check_kinds", "x_extent"]

Params = Mapping[str, Any]
#: (resolved parameters, x-extent) → (extent per spec key, fill ratio) of the budget
Budget = Callable[[Mapping[str, float], tuple[float, float]], tuple[dict[str, float], float]]


@dataclass(frozen=True)
class Kind:
    """One geometry kind with all its parts.

    Attributes:
        name: the word of ``geometry.kind``.
        gdim: spatial dimension (None: read from the file).
        params: the keys ``[geometry]`` accepts besides ``kind``.
        required: the keys it must give.
        defaults: the builder's defaults [m] (empty: nothing generated).
        builder: (module of this package, function) of the gmsh builder; None for a
            kind that gmsh does not build (``matrices``).
        extent: resolved parameters → the body's x-extent [spec length], or None when
            it is not known before meshing.
        inside: (resolved parameters, point, tolerance) → whether a point within the
            x-extent lies inside the section (None: the x-extent is all that is known).
        budget: the extents and fill of :func:`fxcb.budget.check_mesh`, or None when the
            body is judged by its reader (a user file) or not meshed.
        check: the kind's own rules on the given parameters → (key, message) of the
            first fault, or None.
        doc: its docs entry.
        depth: resolved parameters → the thinnest section depth [spec length] (the
            advice on slenderness and mesh layers), or None when not known before meshing.
        coarsest: resolved parameters → (the key that bounds it, the coarsest
            ``mesh.size`` [spec length] gmsh meshes the body with), or None when any
            size within the budget meshes.
        along: resolved parameters → (its key, the length of the cylinder the body is
            [spec length]), whose elements along it gmsh meshes in bounded time only up
            to :data:`fxcb.budget.MAX_ELEMENTS_ALONG`; None for other bodies.
    """

    name: str
    gdim: int | None
    params: tuple[str, ...]
    required: tuple[str, ...]
    defaults: Mapping[str, float]
    builder: tuple[str, str] | None
    extent: Callable[[Mapping[str, float]], tuple[float, float]] | None
    inside: Callable[[Mapping[str, float], tuple[float, ...], float], bool] | None
    budget: Budget | None
    check: Callable[[Params], tuple[str, str] | None]
    doc: str
    depth: Callable[[Mapping[str, float]], float] | None = None
    coarsest: Callable[[Mapping[str, float]], tuple[str, float]] | None = None
    along: Callable[[Mapping[str, float]], tuple[str, float]] | None = None
    beam_1d: bool = False


def _no_rules(_params: Params) -> None:
    return None


def _rod_extent(p: Mapping[str, float]) -> tuple[float, float]:
    return 0.0, float(p["length"])


def _conrod_extent(p: Mapping[str, float]) -> tuple[float, float]:
    return -float(p["small_boss_radius"]), float(p["centre_distance"]) + float(p["big_boss_radius"])


def _rod2d_inside(p: Mapping[str, float], x: tuple[float, ...], tol: float) -> bool:
    return abs(x[1]) <= p["height"] / 2 + tol


def _rod3d_inside(p: Mapping[str, float], x: tuple[float, ...], tol: float) -> bool:
    return math.hypot(x[1], x[2] if len(x) > 2 else 0.0) <= p["radius"] + tol


def _rod3d_coarsest(p: Mapping[str, float]) -> tuple[str, float]:
    """The rod's diameter: gmsh needs about four elements around the cylinder.
    Measured on this stack (gmsh 4.8, the default rod, L/r = 144, P1): h = 2r meshes
    cleanly (453 nodes); from h = 3r on, the cylinder's surface mesher fails to project
    points and refines by itself (931 nodes at 3r, 4880 at 32r, more than at h = 2r);
    on a slender rod (r = 1e-5 m, L/r = 45 720) at h = 317 r it did not finish in
    150 s.
    """
    return "geometry.radius", 2.0 * p["radius"]


def _rod2d_budget(p: Mapping[str, float], _ext: tuple[float, float]
                  ) -> tuple[dict[str, float], float]:
    return {"geometry.length": p["length"], "geometry.height": p["height"]}, 1.0


def _rod3d_budget(p: Mapping[str, float], _ext: tuple[float, float]
                  ) -> tuple[dict[str, float], float]:
    d = 2.0 * p["radius"]
    # the section's second extent under a key of its own, mapped back in the message
    return {"geometry.length": p["length"], "geometry.radius": d, "geometry.radius ": d}, \
        math.pi / 4.0


def _conrod_budget(three_d: bool) -> Budget:
    def budget(p: Mapping[str, float], ext: tuple[float, float]
               ) -> tuple[dict[str, float], float]:
        lo, hi = ext
        extents = {"geometry.centre_distance": hi - lo,
                   "geometry.big_boss_radius": 2.0 * p["big_boss_radius"]}
        if three_d:
            extents["geometry.thickness"] = p["thickness"]
        return extents, 0.3                          # bosses and shank: a low estimate
    return budget


def _conrod_rules(params: Params) -> tuple[str, str] | None:
    for end in ("small", "big"):
        hole, boss = f"{end}_hole_radius", f"{end}_boss_radius"
        if hole in params and boss in params and float(params[hole]) >= float(params[boss]):
            return (f"geometry.{hole}",
                    f"must be smaller than geometry.{boss} ({params[hole]} >= {params[boss]})")
    return None


def _file_rules(params: Params) -> tuple[str, str] | None:
    """A script or an unknown file type, then the size limits, the .msh header and the
    .geo code (:mod:`geometry.filecheck`), all before any meshing.
    """
    if "path" not in params:
        return None
    from geometry.filecheck import check_file
    from geometry.fromfile import unsupported

    path = Path(str(params["path"]))
    problem = unsupported(path)
    if problem:
        return "geometry.path", problem
    try:
        check_file(path, bool(params.get("trust_geo_code", False)), allow_empty=True)
    except ValueError as exc:
        return "geometry.path", str(exc)
    return None


CONROD_PARAMS = ("centre_distance", "small_hole_radius", "small_boss_radius",
                 "big_hole_radius", "big_boss_radius", "shank_width", "thickness")


def check_kinds(entries: tuple[Kind, ...]) -> MappingProxyType[str, Kind]:
    """The registry of ``entries`` by name, after checking that each has every part and
    that the matrix kind (:data:`fxcb.vocabulary.MATRICES_KIND`) is among them.

    Raises:
        RuntimeError: naming the kind that lacks a part, is doubled, or is missing.
    """
    out: dict[str, Kind] = {}
    for k in entries:
        if k.name in out:
            raise RuntimeError(f"geometry kind {k.name!r} is registered twice")
        if not k.doc.strip() or not callable(k.check) or not set(k.required) <= set(k.params):
            raise RuntimeError(f"geometry kind {k.name!r} lacks a part (doc, rules, or a "
                               "required key that is not a parameter)")
        if k.defaults and (k.builder is None or k.extent is None or k.budget is None
                           or k.depth is None):
            raise RuntimeError(f"geometry kind {k.name!r}: a generated body needs its builder, "
                               "x-extent, mesh budget and section depth")
        if not set(k.defaults) <= set(k.params):
            raise RuntimeError(f"geometry kind {k.name!r}: defaults for unknown parameters")
        out[k.name] = k
    if MATRICES_KIND not in out:
        raise RuntimeError(f"geometry kind {MATRICES_KIND!r} (fxcb.vocabulary.MATRICES_KIND) "
                           "is not registered")
    return MappingProxyType(out)


#: The geometry kinds by name: the one list of them (``geometry.kind``).
KINDS: MappingProxyType[str, Kind] = check_kinds((
    Kind("rod2d", 2, ("length", "height", "thickness"), (), DEFAULTS["rod2d"],
         ("rod", "build_rod2d"), _rod_extent, _rod2d_inside, _rod2d_budget, _no_rules,
         "a plane-stress strip [0, L] × [−h/2, h/2] of thickness t",
         lambda p: p["height"], beam_1d=True),
    Kind("rod3d", 3, ("length", "radius"), (), DEFAULTS["rod3d"],
         ("rod", "build_rod3d"), _rod_extent, _rod3d_inside, _rod3d_budget, _no_rules,
         "a solid circular cylinder of radius r along x, length L",
         lambda p: 2.0 * p["radius"], _rod3d_coarsest,
         lambda p: ("geometry.length", p["length"]), beam_1d=True),
    Kind("conrod2d", 2, CONROD_PARAMS, (), DEFAULTS["conrod2d"],
         ("conrod", "build_conrod2d"), _conrod_extent, None, _conrod_budget(False),
         _conrod_rules, "a plane-stress connecting rod: two bosses with holes and a shank",
         lambda p: p["shank_width"]),
    Kind("conrod3d", 3, CONROD_PARAMS, (), DEFAULTS["conrod3d"],
         ("conrod", "build_conrod3d"), _conrod_extent, None, _conrod_budget(True),
         _conrod_rules, "the connecting rod extruded to thickness t",
         lambda p: min(p["shank_width"], p["thickness"])),
    Kind("file", None, ("path", "thickness", "parameters", "trust_geo_code"), ("path",),
         DEFAULTS["file"], ("fromfile", "build_file"), None, None, None, _file_rules,
         "a user's .step/.stp, .geo or .msh file"),
    Kind("matrices", 3, ("stiffness", "mass", "nodes", "stiffness_name", "mass_name",
                         "dofs_per_node"), ("stiffness",), MappingProxyType({}), None,
         None, None, None, _no_rules,
         "a user's own K and M (OP4, Matrix Market or DMIG) with grid points"),
))


#: The words of ``geometry.kind``, in registry order.
GEOMETRY_KINDS: tuple[str, ...] = tuple(KINDS)
#: The kinds that gmsh builds and meshes (or reads: ``file``): those with a builder.
MESHED_KINDS: tuple[str, ...] = tuple(k for k, e in KINDS.items() if e.builder is not None)
#: The kinds compared with the embedded 1D beam (``Kind.beam_1d``: the rods).
BEAM_KINDS: tuple[str, ...] = tuple(k for k, e in KINDS.items() if e.beam_1d)


def x_extent(kind: str, given: Mapping[str, float | str], system: str
             ) -> tuple[float, float] | None:
    """The body's x-extent [spec length unit] from its parameters (None when the kind
    does not know it before meshing: files and matrix models): [0, L] for a rod,
    [−R_s, c + R_b] for a conrod.
    """
    entry = KINDS[kind]
    if entry.extent is None:
        return None
    return entry.extent({**scaled_defaults(kind, system), **given})   # type: ignore[dict-item]
