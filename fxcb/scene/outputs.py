"""The recorded outputs of a scene run: point displacements and velocities, modal
coordinates, stresses, strain energy and joint reactions, each built by its entry of
the quantity registry (:mod:`fxcb.scene.quantities`).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from fxcb.arrays import FloatArray
from fxcb.scene.quantities import QUANTITIES, Record, reaction_conditions
from fxcb.scene.spec import Scene
from fxcb.scene.stress import point_stresses as stress_outputs

__all__ = ["outputs", "reaction_conditions", "stress_outputs"]


def outputs(scene: Scene, system: Any, t: FloatArray, eta: FloatArray, eta_t: FloatArray,
            g_modal: FloatArray, rig_load: FloatArray, rotating: bool
            ) -> tuple[tuple[str, ...], FloatArray]:
    """The output histories the scene asks for, from the modal state η(t), η̇(t) (n + 1, r):
    for each output point its per-point quantities (displacements, velocities), then the
    others in registry order (modal coordinates p = T η, stresses, the strain energy
    ½ Σ ω² η², the joint reactions; module docstring of :mod:`fxcb.scene.run`).

    Returns:
        The column names and the (n + 1, n_columns) values.
    """
    cols: list[str] = []
    vals: list[FloatArray] = []
    wanted = [QUANTITIES[q] for q in QUANTITIES if q in scene.output.quantities]
    rec = Record(scene.output.points, scene.output.groups, system, t, eta, eta_t, g_modal,
                 rig_load, rotating)
    for name in scene.output.points:
        loc = system.location(name, "output.points")
        rows = system.rows_modal(loc.rows)
        for q in wanted:
            if q.at_point is not None:
                c, v = q.at_point(rec, name, rows, loc.dofs)
                cols += c
                vals += v
    for q in wanted:
        if q.record is not None:
            c, v = q.record(rec)
            cols += c
            vals += v
    if not vals:
        return (), np.zeros((t.size, 0))
    return tuple(cols), np.hstack(vals)
