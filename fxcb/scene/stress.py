"""Stress outputs of a scene over surface groups and zones: the largest von Mises and
principal stress on the nodes of a named facet group or ``[zones.NAME]`` zone of the
model, per recorded step.

For the modal coordinates p(t) of the body, σ(x, t) = Σ_j p_j(t) σ_j(x) is formed on the
group's nodes only (:attr:`fxcb.modelio.FlexibleBody.surface_groups`, stored by schema
version 3, or :attr:`~fxcb.modelio.FlexibleBody.zones`, version 4), block by block
(:func:`fxcb.durability.stress.history_chunks`), and reduced to

* ``<group>.max_von_mises``: max over the group's nodes of σ_vM (≥ 0);
* ``<group>.max_principal``: max over the group's nodes of σ₁, the largest principal
  stress (signed: negative where the whole group is in compression; in 2D plane
  stress the out-of-plane σ_zz = 0 is a principal stress, so σ₁ ≥ 0),

both in the stress unit of the model (its ``units['stress']``, Pa for SI, MPa for
mm-t-s).  Von Mises and σ₁ are not linear in p: they are formed from the tensor at each
node and step, never combined from modal values.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from fxcb.arrays import FloatArray, IndexArray
from fxcb.durability.stress import history_chunks, scalar_stress, von_mises
from fxcb.modelio import FlexibleBody

#: Column suffixes of each group, in order.
GROUP_COLUMNS: tuple[str, ...] = ("max_von_mises", "max_principal")


def group_nodes(body: FlexibleBody, name: str, key: str = "output.groups") -> IndexArray:
    """The node indices of zone or surface group ``name`` of ``body`` (one name space:
    :meth:`fxcb.modelio.FlexibleBody.region_nodes`).

    Raises:
        ValueError: naming ``key`` when the model holds no such zone or group (the
            message lists the stored ones, or says that the file predates them).
    """
    if not body.surface_groups and not body.zones:
        raise ValueError(f"{key}: {body.name} stores no surface groups (a model file before "
                         "schema version 3: reduce it again)")
    if name not in body.surface_groups and name not in body.zones:
        zones = f"; zones: {', '.join(sorted(body.zones))}" if body.zones else ""
        raise ValueError(f"{key}: no surface group {name!r} in {body.name} (it has "
                         f"{', '.join(sorted(body.surface_groups))}{zones})")
    nodes = body.region_nodes(name)
    if nodes.size == 0:
        raise ValueError(f"{key}: surface group {name!r} of {body.name} has no nodes")
    return nodes


def group_maxima(body: FlexibleBody, groups: tuple[str, ...], p: FloatArray,
                 key: str = "output.groups") -> tuple[list[str], FloatArray]:
    """Per step, the maximum von Mises and maximum principal stress over each group.

    Args:
        body: the model, with stress shapes and surface groups.
        groups: surface-group names.
        p: (n_steps, r) the body's generalized coordinates.
        key: the spec key named in errors.

    Returns:
        (columns ``<group>.max_von_mises``, ``<group>.max_principal`` for each group,
        values (n_steps, 2 · len(groups))) [stress unit of the model].

    Raises:
        ValueError: no stress shapes, or an unknown group (naming ``key``).
    """
    if body.stress_shapes is None:
        raise ValueError(f"{key}: the maximum stress over a group needs a model with stress "
                         f"shapes ({body.name} has none; reduce it with output.stress = true)")
    pp = np.atleast_2d(np.asarray(p, float))
    cols: list[str] = []
    vals: list[FloatArray] = []
    for name in groups:
        nodes = group_nodes(body, name, key)
        vm = np.full(pp.shape[0], -np.inf)
        s1 = np.full(pp.shape[0], -np.inf)
        for _sel, block in history_chunks(body.stress_shapes, pp, nodes):
            vm = np.maximum(vm, von_mises(block).max(axis=1))
            s1 = np.maximum(s1, scalar_stress(block, "max-principal").max(axis=1))
        cols += [f"{name}.{c}" for c in GROUP_COLUMNS]
        vals += [vm, s1]
    if not vals:
        return cols, np.zeros((pp.shape[0], 0))
    return cols, np.column_stack(vals)


def point_stresses(body: FlexibleBody, points: tuple[str, ...], p: FloatArray,
                   system: Any) -> tuple[list[str], FloatArray]:
    """σ(t) = Σ_j p_j(t) σ_j at the mesh node nearest each output point (Voigt
    components and von Mises, named ``<point>.s<ij>``, ``<point>.von_mises``) and the
    maximum von Mises over all nodes (``max_von_mises``) [stress unit of the model].
    """
    if body.stress_shapes is None:
        how = ("a matrix model has no elements to recover stress in" if body.cell_type == "none"
               else "reduce it with output.stress = true")
        raise ValueError(f"output.quantities: stress needs a model with stress shapes "
                         f"({body.name} has none; {how})")
    cols: list[str] = []
    vals: list[FloatArray] = []
    for name in points:
        loc = system.location(name, "output.points")
        if loc.interface:
            raise ValueError(f"output.points: {name!r} is an interface node; stress is "
                             "recovered at material points (output points) only")
        node = int(np.argmin(np.linalg.norm(body.node_coordinates - loc.position, axis=1)))
        s = body.stress(p, nodes=np.array([node]))[:, 0, :]
        cols += [f"{name}.s{c}" for c in body.stress_components] + [f"{name}.von_mises"]
        vals += [s, von_mises(s)[:, None]]
    peak = np.zeros(p.shape[0])
    for _sel, block in history_chunks(body.stress_shapes, p):
        peak = np.maximum(peak, von_mises(block).max(axis=1))
    cols.append("max_von_mises")
    vals.append(peak[:, None])
    return cols, np.hstack(vals)
