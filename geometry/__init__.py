"""Geometry stage: gmsh (OpenCASCADE) builders of meshed bodies for fxcb's assemble stage.

``build(kind, params, mesh_size, order, cuts)`` leaves a meshed model as gmsh's current
model and returns a :class:`GeometryResult` (dimension, physical groups, cut positions).
Convert it on rank 0 with ``dolfinx.io.gmshio.model_to_mesh(gmsh.model, comm, 0,
gdim=result.gdim)``.  Lengths [L] are in the unit of the parameters given (the
spec's length unit; the defaults of :data:`DEFAULTS` are in metres, see
:mod:`geometry.params`).

Importing this package is cheap (the defaults and :mod:`geometry.params` need no
gmsh): gmsh is loaded on first use of ``build`` or of any
other exported name (PEP 562 module ``__getattr__``).
"""
from __future__ import annotations

import importlib
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from fxcb.tomlread import error, suggest

from .kinds import MESHED_KINDS
from .params import DEFAULTS

if TYPE_CHECKING:  # the lazy names of _LAZY, for type checkers
    from .common import CELL_GROUP, GeometryResult, close_session, cut_group_name
    from .params import (
        CONROD2D_DEFAULTS,
        CONROD3D_DEFAULTS,
        CONROD_DEFAULTS,
        ROD2D_DEFAULTS,
        ROD3D_DEFAULTS,
    )
    from .refine import Refinement

KINDS: tuple[str, ...] = MESHED_KINDS
"""Accepted values of ``kind``."""

_LAZY: dict[str, str] = {
    "GeometryResult": "common",
    "CELL_GROUP": "common",
    "cut_group_name": "common",
    "close_session": "common",
    "ROD2D_DEFAULTS": "params",
    "ROD3D_DEFAULTS": "params",
    "CONROD_DEFAULTS": "params",
    "CONROD2D_DEFAULTS": "params",
    "CONROD3D_DEFAULTS": "params",
}

__all__ = ["KINDS", "DEFAULTS", "build", *_LAZY]


def build(
    kind: str,
    params: Mapping[str, float | str],
    mesh_size: float,
    order: int,
    cuts: Sequence[float] = (),
    refine: Sequence[Refinement] = (),
) -> GeometryResult:
    """Build, group and mesh a body in a fresh gmsh model (left as the current model).

    Initialises gmsh if needed (terminal output off), clears it, builds the geometry
    with OpenCASCADE, fragments it with the planes x = c of ``cuts``, defines the
    physical groups, meshes in dimension gdim and, for order 2, curves the mesh onto the
    geometry with ``setOrder(2)``.  Safe to call repeatedly in one process.

    Args:
        kind: One of :data:`KINDS`.
        params: Dimensions [L] (missing keys take the defaults of :data:`DEFAULTS`);
            ``{"path": ...}`` for kind "file".
        mesh_size: Characteristic element size [L] (``Mesh.MeshSizeMax``), > 0.
        order: Geometric order of the mesh, 1 or 2.
        cuts: x positions [L] where the mesh must be conforming; each gets a group
            ``f"x={c:g}"`` of dimension gdim − 1.  Not supported for kind "file".
        refine: Local element sizes (``[[mesh.refine]]``, :mod:`geometry.refine`) [L].

    Returns:
        The dimension, the physical groups name -> (dim, tag) and the cut positions.

    Raises:
        ValueError: naming ``geometry.<key>``, ``mesh.size``/``mesh.order``, or the file.
        FileNotFoundError: for kind "file", naming the missing path.
    """
    from .kinds import KINDS as REGISTRY

    entry = REGISTRY.get(kind) if isinstance(kind, str) else None
    if entry is None or entry.builder is None:
        raise error("geometry.kind", f"{kind!r} is not one of {', '.join(KINDS)}"
                    + suggest(str(kind), KINDS, list_all=False))
    if not isinstance(params, Mapping):
        raise error("geometry", f"parameters must be a mapping, got {type(params).__name__}")
    params_mod = importlib.import_module(".params", __name__)
    # a .msh without mesh.size is used as it is (size 0: none given)
    size = 0.0 if kind == "file" and mesh_size == 0.0 else params_mod.check_mesh_size(mesh_size)
    geometric_order = params_mod.check_order(order)
    module, function = entry.builder
    builder = getattr(importlib.import_module(f".{module}", __name__), function)
    result: GeometryResult = builder(params, size, geometric_order, cuts, tuple(refine))
    return result


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
