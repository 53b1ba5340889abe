"""A spec as plain data: :func:`to_dict` (the inverse of :func:`fxcb.spec.parse`) and
:func:`with_overrides` (dotted-key edits of the spec data, for parametric sweeps).
"""
from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

from fxcb.spec.geometry import GEOMETRY_PARAMS
from fxcb.spec.loads import case_records
from fxcb.spec.types import INTERFACE_KEYS, TABLE_KEYS, TOP_KEYS, ComponentSpec
from fxcb.spec.values import is_array
from fxcb.tomlread import SpecError, show, suggest
from fxcb.vocabulary import MATRICES_KIND
from geometry.select import CylinderQuery, NearestQuery

__all__ = ["to_dict", "with_overrides"]


def plain(obj: Any) -> Any:
    """A deep copy of TOML data with every table a dict and every array a list."""
    if isinstance(obj, Mapping):
        return {k: plain(v) for k, v in obj.items()}
    if is_array(obj):
        return [plain(v) for v in obj]
    return copy.deepcopy(obj)


def with_overrides(spec_data: Mapping[str, Any], overrides: Mapping[str, object]) -> dict[str, Any]:
    """A new nested dict: ``spec_data`` (not modified) with dotted-key overrides, e.g.
    ``{"geometry.length": 0.5, "interfaces.A.at": [0.3, 0, 0]}``, for parametric
    sweeps. A value of ``None`` removes the key (TOML has no null). A whole table can be
    replaced (``"mesh": {...}``), and a new interface added as a table
    (``"interfaces.C": {"at": [...]}``). Keys are checked against the schema (geometry
    keys against the final kind; interface names against the existing ones); unknown
    ones raise SpecError with a suggestion. Values are validated by :func:`parse`.

    Not split: one walk down each dotted key, with the checks (unknown key, not a table,
    type) at the step where they apply.
    """
    data = plain(spec_data)
    if not isinstance(data, dict):
        raise SpecError(f"<spec>: a spec must be a table, got {show(spec_data)}")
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
        if top not in TOP_KEYS:
            raise fail(dotted, f"unknown key {top!r}" + suggest(top, TOP_KEYS))
        depth = 1  # number of parts the schema allows
        if top == "geometry":
            # geometry.parameters.<name>: a .geo's DefineConstant (names checked against
            # the file by the pipeline, before meshing)
            depth = 3 if len(parts) >= 2 and parts[1] == "parameters" else 2
            # removing (None) a parameter of another kind is allowed when switching kind
            keys = geometry_keys if value is not None else all_geometry_keys
            if len(parts) >= 2 and parts[1] not in keys:
                raise fail(dotted, f"unknown key {parts[1]!r}{geometry_what}"
                           + suggest(parts[1], geometry_keys))
        elif top == "interfaces":
            depth = 3
            if len(parts) >= 2 and parts[1] not in names:
                adding = len(parts) == 2 and isinstance(value, Mapping)
                if not adding:
                    raise fail(dotted, f"unknown interface {parts[1]!r}"
                               + suggest(parts[1], names))
            if len(parts) >= 3 and parts[2] not in INTERFACE_KEYS:
                raise fail(dotted, f"unknown key {parts[2]!r}"
                           + suggest(parts[2], INTERFACE_KEYS))
        elif top in TABLE_KEYS:
            depth = 2
            if len(parts) >= 2 and parts[1] not in TABLE_KEYS[top]:
                raise fail(dotted, f"unknown key {parts[1]!r}"
                           + suggest(parts[1], TABLE_KEYS[top]))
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
                node[parts[-1]] = plain(value)
    return data


def _query(shape: Any) -> dict[str, Any]:
    """A shape query as its spec keys (``nearest`` or ``cylinder``; {} for None)."""
    if isinstance(shape, NearestQuery):                # as many coordinates as given
        return {"nearest": list(shape.point[:shape.given])}
    if isinstance(shape, CylinderQuery):
        cyl: dict[str, Any] = {"radius": shape.radius, "axis": list(shape.axis),
                               "tolerance": shape.tolerance}
        if shape.centre is not None:
            cyl["centre"] = list(shape.centre)
        if shape.near is not None:
            cyl["near"] = list(shape.near)
        return {"cylinder": cyl}
    return {}


def _zones(spec: ComponentSpec) -> dict[str, Any]:
    """``{"zones": {...}}`` of a spec with zones, else {}."""
    out: dict[str, dict[str, Any]] = {}
    for z in spec.zones:
        if z.group is not None:
            out[z.name] = {"group": z.group}
        elif z.shape is not None:
            out[z.name] = _query(z.shape)
        elif z.box is not None:
            out[z.name] = {"box": {"min": list(z.box[0]), "max": list(z.box[1])}}
        else:
            out[z.name] = {"surface": True}
    return {"zones": out} if out else {}


def to_dict(spec: ComponentSpec) -> dict[str, Any]:
    """Plain nested dict (JSON- and TOML-serialisable; ``None`` fields omitted), in the
    spec's unit system; ``parse(to_dict(s), s.source) == s``. ``source`` is not a spec
    key and is not included.
    """
    interfaces: dict[str, dict[str, Any]] = {}
    for i in spec.interfaces:
        body: dict[str, Any] = {}
        if i.group is not None:
            body["group"] = i.group
        if i.at is not None:
            body["at"] = list(i.at)
        body.update(_query(i.shape))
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
        if spec.mesh.refine:
            from fxcb.spec.refine import refine_record

            out["mesh"]["refine"] = [refine_record(r) for r in spec.mesh.refine]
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
            **({"stress_precision": spec.output.stress_precision}
               if spec.output.stress_precision != "float64" else {}),
            "prestress": spec.output.prestress,
            **({"loads": list(spec.output.loads)} if spec.output.loads is not None else {}),
        },
        **_zones(spec),
    })
    if spec.load_cases:
        out["load_cases"] = case_records(spec.load_cases)
    return out
