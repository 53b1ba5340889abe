"""Geometry parameters without gmsh: the builders' defaults, their resolution for a
spec (defaults × the unit system's length scale), the x-extent of a body, and the
validation of the values every builder receives, in the message format and error type
of the spec reader (:mod:`fxcb.tomlread`: ``key: message``, a ``ValueError``), so that a
builder called directly reports like a spec.

The defaults are in metres; a spec in another unit system gets them scaled by
:data:`fxcb.vocabulary.LENGTH_SCALE`, so that a builder always receives lengths in the
spec's length unit.
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from types import MappingProxyType

from fxcb.tomlread import error, suggest
from fxcb.vocabulary import LENGTH_SCALE

ROD2D_DEFAULTS: Mapping[str, float] = MappingProxyType(
    {
        "length": 0.4572,  # L [m]
        # h = sqrt(12 I / A) [m], t = A / h [m]: the reference beam's A = 3.167e-5 m²
        # and I = 7.981e-11 m⁴ (fxcb/data/paper_beam.json)
        "height": 5.499e-3,
        "thickness": 5.759e-3,  # carried for plane stress only
    }
)
"""rod2d: rectangle [0, L] × [−h/2, h/2] with out-of-plane thickness t."""

ROD3D_DEFAULTS: Mapping[str, float] = MappingProxyType(
    {
        "length": 0.4572,  # L [m]
        "radius": 3.175e-3,  # r [m]
    }
)
"""rod3d: solid circular cylinder of radius r along x, length L."""


CONROD_DEFAULTS: Mapping[str, float] = MappingProxyType(
    {
        "centre_distance": 0.15,  # c [m], small-end to big-end centre
        "small_hole_radius": 0.011,  # r_s [m]
        "small_boss_radius": 0.02,  # R_s [m]
        "big_hole_radius": 0.025,  # r_b [m]
        "big_boss_radius": 0.042,  # R_b [m]
        "shank_width": 0.018,  # w [m]
        "thickness": 0.02,  # t [m]: extrusion (3D) or plane-stress thickness (2D)
    }
)
"""conrod2d and conrod3d parameters (same keys for both)."""

CONROD2D_DEFAULTS: Mapping[str, float] = CONROD_DEFAULTS
CONROD3D_DEFAULTS: Mapping[str, float] = CONROD_DEFAULTS

DEFAULTS: Mapping[str, Mapping[str, float]] = MappingProxyType({
    "rod2d": ROD2D_DEFAULTS,
    "rod3d": ROD3D_DEFAULTS,
    "conrod2d": CONROD2D_DEFAULTS,
    "conrod3d": CONROD3D_DEFAULTS,
    "file": MappingProxyType({}),
})
"""Builder defaults per kind [m]."""


def scaled_defaults(kind: str, system: str) -> dict[str, float]:
    """The defaults of ``kind`` in the length unit of the unit ``system``."""
    scale = LENGTH_SCALE[system]
    return {k: v * scale for k, v in DEFAULTS[kind].items()}


def spec_params(kind: str, given: Mapping[str, float | str], system: str) -> dict[str, float | str]:
    """The parameters passed to the builder of ``kind``: ``given`` (spec units), with
    the missing defaults scaled to ``system`` when its length unit is not the metre
    (in SI the builder fills them in itself).  A user file (``kind = "file"``) gets
    ``length_unit``, the spec's length unit, into which a STEP file is converted.
    """
    params = dict(given)
    if kind == "file":
        params["length_unit"] = "mm" if LENGTH_SCALE[system] == 1e3 else "m"
    if LENGTH_SCALE[system] != 1.0 and kind != "file":
        for key, value in scaled_defaults(kind, system).items():
            params.setdefault(key, value)
    return params


def resolved(kind: str, given: Mapping[str, float | str], system: str) -> dict[str, float]:
    """Every parameter of ``kind`` in spec units: defaults (scaled) overridden by
    ``given``.
    """
    return {k: float(given.get(k, v)) for k, v in scaled_defaults(kind, system).items()}


def check_mesh_size(mesh_size: float) -> float:
    """mesh_size [length unit] as float; ValueError naming ``mesh.size`` unless finite and > 0."""
    value = as_float(mesh_size, "mesh.size")
    if not value > 0.0:
        raise error("mesh.size", f"must be positive, got {mesh_size!r}")
    return value


def check_order(order: int) -> int:
    """Order as int; ValueError naming ``mesh.order`` unless it is 1 or 2."""
    if isinstance(order, bool) or order not in (1, 2):
        raise error("mesh.order", f"must be 1 or 2, got {order!r}")
    return int(order)


def resolve_params(
    kind: str, params: Mapping[str, float | str], defaults: Mapping[str, float]
) -> dict[str, float]:
    """Fill in defaults and convert to float; reject unknown keys and non-finite values.

    Raises:
        ValueError: naming ``geometry.<key>`` (for unknown keys the message lists the
            valid keys).
    """
    unknown = [key for key in params if key not in defaults]
    if unknown:
        raise error(f"geometry.{unknown[0]}", f"not a parameter of {kind}"
                    + suggest(unknown[0], defaults, list_all=False)
                    + f"; valid keys: {', '.join(defaults)}")
    resolved = dict(defaults)
    for key, value in params.items():
        resolved[key] = as_float(value, f"geometry.{key}")
    return resolved


def check_positive(values: Mapping[str, float], keys: Iterable[str] | None = None) -> None:
    """ValueError naming ``geometry.<key>`` for the first value that is not > 0."""
    for key in values if keys is None else keys:
        if not values[key] > 0.0:
            raise error(f"geometry.{key}", f"must be positive, got {values[key]!r}")


def as_float(value: object, name: str) -> float:
    """``value`` as a finite float; ValueError naming ``name`` otherwise."""
    if isinstance(value, bool):
        raise error(name, f"must be a number, got {value!r}")
    try:
        result = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise error(name, f"must be a number, got {value!r}") from None
    if not math.isfinite(result):
        raise error(name, f"must be finite, got {value!r}")
    return result


def cut_group_name(x: float) -> str:
    """Name of the section group at x = c [length unit]: ``f"x={c:g}"`` (e.g. "x=0.3048")."""
    return f"x={x + 0.0:g}"
