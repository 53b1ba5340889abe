"""The ``[geometry]`` table of a spec: the parameters of each kind, and the checks
that need the kind (paths, the .geo/.msh file check, conrod radii, output points
inside a rod or a conrod's extent, the mesh budget), all before any meshing.
"""
from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from fxcb.spec.types import GeometrySpec, MeshSpec
from fxcb.spec.values import ValueReader
from fxcb.tomlread import show, suggest
from geometry.kinds import GEOMETRY_KINDS, KINDS

__all__ = ["GEOMETRY_PARAMS", "GeometryReader", "is_msh"]

GEOMETRY_PARAMS: dict[str, tuple[str, ...]] = {n: k.params for n, k in KINDS.items()}
REQUIRED_PARAMS: dict[str, tuple[str, ...]] = {n: k.required for n, k in KINDS.items()}
PATH_PARAMS = ("path", "stiffness", "mass", "nodes")


def is_msh(geometry: GeometrySpec) -> bool:
    """Whether the geometry is a ``file`` whose path is a gmsh .msh (its own mesh)."""
    return geometry.kind == "file" and str(geometry.as_dict().get("path", "")).lower().endswith(".msh")


class GeometryReader(ValueReader):
    """:class:`fxcb.spec.values.ValueReader` with the ``[geometry]`` table and the
    kind-specific checks of points and mesh size.
    """

    def geometry(self, value: Any) -> GeometrySpec:
        """``[geometry]``: the kind and its parameters (lengths positive, paths
        absolute and existing, a ``file`` checked by :func:`geometry.filecheck.check_file`).
        """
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
                                 + suggest(k, ("kind",) + allowed))
            if k in PATH_PARAMS:
                params[k] = self.path(v, key)
            elif k == "trust_geo_code":
                if not isinstance(v, bool):
                    raise self.error(key, f"must be true or false, got {show(v)}")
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
        file_parameters: dict[str, float] = {}
        if "parameters" in tbl:
            ptbl = self.table(tbl["parameters"], "geometry.parameters")
            if not str(params.get("path", "")).lower().endswith(".geo"):
                raise self.error("geometry.parameters", "only a .geo file has parameters "
                                 f"(DefineConstant); geometry.path is {params.get('path')!r}")
            for name, v in ptbl.items():
                file_parameters[name] = self.quantity(v, f"geometry.parameters.{name}", None)
        for k in REQUIRED_PARAMS.get(kind, ()):
            if k not in params:
                raise self.error(f"geometry.{k}", f"required for kind {kind!r}")
        fault = KINDS[kind].check(params)      # the kind's own rules (geometry.kinds)
        if fault is not None:
            raise self.error(*fault)
        return GeometrySpec(kind=kind, params=tuple(sorted(params.items())),
                            parameters=tuple(sorted(file_parameters.items())))

    def path(self, value: Any, key: str) -> str:
        """An existing file; a relative path is taken from the spec file's directory
        (the working directory for a spec not from a file).  Returned absolute.
        """
        text = self.string(value, key, "a file path string")
        p = Path(text).expanduser()
        if not p.is_absolute():
            base = Path(self.source).parent if self.from_file else Path.cwd()
            p = base / p
        p = Path(os.path.abspath(p))
        if not p.is_file():
            raise self.error(key, f"file not found: {p}")
        return str(p)

    def points_inside(self, geometry: GeometrySpec, points: Sequence[tuple[float, ...]]) -> None:
        """Refuse, before meshing, an output point outside a rod (exact: the section is
        known) or outside a conrod's x-extent (12.: checked before the expensive part).
        """
        from geometry.kinds import x_extent
        from geometry.params import resolved

        kind = geometry.kind
        entry = KINDS[kind]
        if entry.extent is None or not points:
            return
        par = resolved(kind, geometry.as_dict(), self.system)
        lo, hi = x_extent(kind, geometry.as_dict(), self.system) or (0.0, 0.0)
        tol = 1e-9 * (hi - lo)
        for j, p in enumerate(points):
            inside = lo - tol <= p[0] <= hi + tol
            if inside and entry.inside is not None:
                inside = entry.inside(par, p, tol)
            if not inside:
                raise self.error(f"output.points[{j}]", f"point {tuple(p)} lies outside the "
                                 f"body ({kind}, x from {lo:g} to {hi:g})")

    def budget(self, geometry: GeometrySpec, mesh: MeshSpec) -> None:
        """Refuse, before any meshing, a generated body that this machine cannot mesh
        (:func:`fxcb.budget.check_mesh`; a user file is judged by its reader).
        """
        from fxcb import budget
        from geometry.kinds import x_extent
        from geometry.params import resolved

        kind = geometry.kind
        entry = KINDS[kind]
        if entry.budget is None or entry.gdim is None:
            return
        par = resolved(kind, geometry.as_dict(), self.system)
        extents, fill = entry.budget(par, x_extent(kind, geometry.as_dict(), self.system)
                                     or (0.0, 0.0))
        gdim = entry.gdim
        try:
            budget.check_mesh(extents, fill, mesh.size, gdim, mesh.order,
                              coarsest=entry.coarsest(par) if entry.coarsest else None,
                              along=entry.along(par) if entry.along else None)
        except ValueError as exc:
            text = str(exc).replace("geometry.radius ", "geometry.radius")
            key, _, detail = text.partition(": ")
            raise self.error(key, detail) from None
