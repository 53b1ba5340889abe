"""The recorded outputs of a scene run: point displacements and velocities, modal
coordinates, stresses, strain energy and joint reactions.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from fxcb.modelio import FlexibleBody
from fxcb.scene import system as sysmod
from fxcb.scene.spec import Scene

__all__ = ["outputs", "reaction_conditions", "stress_outputs"]


def reaction_conditions(system: Any) -> tuple[str, ...]:
    """The nodal reference conditions the joint reactions act through; ValueError
    naming ``output.quantities`` unless they are statically determinate.
    """
    conds = tuple(c for c in system.body.reference_conditions
                  if c in system.body.interface_dof_labels)
    n_rig = 3 if system.gdim == 2 else 6
    if len(conds) != n_rig:
        raise ValueError(f"output.quantities: interface_forces need {n_rig} nodal reference "
                         f"conditions (statically determinate); model "
                         f"{system.body.name} has {len(conds) or 'none'}")
    return conds


def outputs(scene: Scene, system: Any, t: np.ndarray, eta: np.ndarray, eta_t: np.ndarray,
             g_modal: np.ndarray, rig_load: np.ndarray, rotating: bool
             ) -> tuple[tuple[str, ...], np.ndarray]:
    """The output histories the scene asks for, from the modal state η(t), η̇(t) (n + 1, r):
    displacements and velocities at the output points, the modal coordinates
    p = T η, stresses (:func:`stress_outputs`; with ``output.groups`` the maxima over
    surface groups, :func:`fxcb.scene.stress.group_maxima`), the strain energy ½ Σ ω² η², and the
    joint reactions (fixed frames; module docstring of :mod:`fxcb.scene.run`).

    Returns:
        The column names and the (n + 1, n_columns) values.
    """
    cols: list[str] = []
    vals: list[np.ndarray] = []
    qs = scene.output.quantities
    tm = system.transform
    for name in scene.output.points:
        loc = system.location(name, "output.points")
        rows = system.rows_modal(loc.rows)
        if "displacement" in qs:
            cols += [f"{name}.{d}" for d in loc.dofs]
            vals.append(eta @ rows.T)
        if "velocity" in qs:
            cols += [f"{name}.{d}_t" for d in loc.dofs]
            vals.append(eta_t @ rows.T)
    if "modal" in qs:
        labels = system.body.coordinate_labels
        cols += [f"p{k + 1}" for k in range(len(labels))]
        vals.append(eta @ tm.T)
    if "stress" in qs:
        c, v = stress_outputs(system.body, scene.output.points, eta @ tm.T, system)
        cols += c
        vals.append(v)
        if scene.output.groups:
            from fxcb.scene.stress import group_maxima

            c, v = group_maxima(system.body, scene.output.groups, eta @ tm.T)
            cols += c
            vals.append(v)
    if "strain_energy" in qs:
        cols.append("strain_energy")
        vals.append((0.5 * np.sum(system.omega2 * eta**2, axis=1))[:, None])
    if "interface_forces" in qs:
        if rotating:
            raise ValueError("output.quantities: interface_forces are computed for fixed or "
                             "translating frames only")
        conds = reaction_conditions(system)
        psi_c = sysmod.rigid_rows(system, conds)
        a_eta = sysmod.rigid_inertia(system) @ tm                  # (n_rig, r')
        rhs = (g_modal - eta * system.omega2) @ a_eta.T - rig_load  # (n, n_rig)
        react = np.linalg.solve(psi_c.T, rhs.T).T
        cols += [f"{c.split('.')[0]}.{'F' if c.split('.')[1][0] == 'u' else 'M'}"
                 f"{c.split('.')[1][1]}" for c in conds]
        vals.append(react)
    if not vals:
        return (), np.zeros((t.size, 0))
    return tuple(cols), np.hstack(vals)


def stress_outputs(body: FlexibleBody, points: tuple[str, ...], p: np.ndarray,
                    system: sysmod.ModalSystem) -> tuple[list[str], np.ndarray]:
    """σ(t) = Σ_j p_j(t) σ_j at the mesh node nearest each output point (Voigt
    components and von Mises, named ``<point>.s<ij>``, ``<point>.von_mises``) and the
    maximum von Mises over all nodes (``max_von_mises``) [stress unit of the model].
    """
    from fxcb.durability.stress import history_chunks, von_mises

    if body.stress_shapes is None:
        how = ("a matrix model has no elements to recover stress in" if body.cell_type == "none"
               else "reduce it with output.stress = true")
        raise ValueError(f"output.quantities: stress needs a model with stress shapes "
                         f"({body.name} has none; {how})")
    cols: list[str] = []
    vals: list[np.ndarray] = []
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
