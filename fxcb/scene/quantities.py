"""The output quantities of a scene (``[output] quantities``), registered in one place.

Each :class:`Quantity` has every part a quantity needs: its name (the spec's word), its
docs entry, its builder (the history columns it records from the modal state) and its
plot entry (the figure's axis label and which history columns belong to it).  The
scene spec accepts exactly the names of :data:`QUANTITIES`, the recorder
(:func:`fxcb.scene.outputs.outputs`) and the figures (:func:`fxcb.scene.plots.
history_figures`) iterate over it, and :func:`check_registry` refuses, at import, a
member that lacks a part.  A new quantity is one entry here (plus its test).

Column order is the registry's: first, for each output point in turn, the per-point
quantities (displacement, velocity); then the others in registry order.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from fxcb.arrays import FloatArray
from fxcb.scene import system as sysmod
from fxcb.vocabulary import UNITS

__all__ = ["QUANTITIES", "QUANTITY_NAMES", "Quantity", "Record", "check_registry"]

Columns = tuple[list[str], list[FloatArray]]


@dataclass(frozen=True)
class Record:
    """What every builder records from: the scene's output keys and the modal state.

    Attributes:
        points: ``output.points`` names.
        groups: ``output.groups`` names.
        system: the modal system (:class:`fxcb.scene.system.ModalSystem`).
        t: (n + 1,) times [s].
        eta: (n + 1, r) modal coordinates η.
        eta_t: (n + 1, r) their rates η̇.
        g_modal: (n + 1, r) modal loads.
        rig_load: (n + 1, n_rig) loads on the rigid motions.
        rotating: whether the frame rotates.
    """

    points: tuple[str, ...]
    groups: tuple[str, ...]
    system: Any
    t: FloatArray
    eta: FloatArray
    eta_t: FloatArray
    g_modal: FloatArray
    rig_load: FloatArray
    rotating: bool

    @property
    def p(self) -> FloatArray:
        """(n + 1, r') the model's coordinates p = T η."""
        return np.asarray(self.eta @ self.system.transform.T)


@dataclass(frozen=True)
class Quantity:
    """One output quantity with all its parts.

    Attributes:
        name: the word of ``output.quantities``.
        doc: its docs entry (one sentence: what the columns hold, their names, units).
        axis: plot entry: the y-axis label of its figure, with the model's unit names as
            ``str.format`` fields ({length}, {time}, {force}, {stress}).
        column: plot entry: whether a history column belongs to it.
        at_point: builder of a per-point quantity: (record, point name, its rows of
            the modal basis, its DOF names) → columns; None for the others.
        record: builder of the others: record → columns; None for per-point ones.
    """

    name: str
    doc: str
    axis: str
    column: Callable[[str], bool]
    at_point: Callable[[Record, str, FloatArray, tuple[str, ...]], Columns] | None = None
    record: Callable[[Record], Columns] | None = None


def _displacement(rec: Record, name: str, rows: FloatArray, dofs: tuple[str, ...]) -> Columns:
    return [f"{name}.{d}" for d in dofs], [rec.eta @ rows.T]


def _velocity(rec: Record, name: str, rows: FloatArray, dofs: tuple[str, ...]) -> Columns:
    return [f"{name}.{d}_t" for d in dofs], [rec.eta_t @ rows.T]


def _modal(rec: Record) -> Columns:
    labels = rec.system.body.coordinate_labels
    return [f"p{k + 1}" for k in range(len(labels))], [rec.p]


def _stress(rec: Record) -> Columns:
    from fxcb.scene.stress import group_maxima, point_stresses

    c, v = point_stresses(rec.system.body, rec.points, rec.p, rec.system)
    cols, vals = list(c), [v]
    if rec.groups:
        c, v = group_maxima(rec.system.body, rec.groups, rec.p)
        cols += c
        vals.append(v)
    return cols, vals


def _strain_energy(rec: Record) -> Columns:
    return ["strain_energy"], [(0.5 * np.sum(rec.system.omega2 * rec.eta**2, axis=1))[:, None]]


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


def _interface_forces(rec: Record) -> Columns:
    if rec.rotating:
        raise ValueError("output.quantities: interface_forces are computed for fixed or "
                         "translating frames only")
    system = rec.system
    tm = system.transform
    conds = reaction_conditions(system)
    psi_c = sysmod.rigid_rows(system, conds)
    a_eta = sysmod.rigid_inertia(system) @ tm                            # (n_rig, r')
    rhs = (rec.g_modal - rec.eta * system.omega2) @ a_eta.T - rec.rig_load  # (n, n_rig)
    react = np.linalg.solve(psi_c.T, rhs.T).T
    cols = [f"{c.split('.')[0]}.{'F' if c.split('.')[1][0] == 'u' else 'M'}"
            f"{c.split('.')[1][1]}" for c in conds]
    return cols, [react]


def _dof_of(c: str) -> str:
    return c.split(".", 1)[1] if "." in c else ""


def _is_stress(c: str) -> bool:
    from fxcb.scene.stress import GROUP_COLUMNS

    tail = c.rsplit(".", 1)[-1]
    return c == "max_von_mises" or tail == "von_mises" or tail in GROUP_COLUMNS or (
        "." in c and tail.startswith("s") and tail[1:].isalpha() and len(tail) == 3)


_ENTRIES: tuple[Quantity, ...] = (
    Quantity("displacement",
             "displacements and rotations of each output point (<point>.ux, …, <point>.rz) "
             "[length, rad]",
             "displacement [{length}, rad]",
             lambda c: "." in c and not c.endswith("_t") and _dof_of(c)[:1] in ("u", "r")
             and _dof_of(c)[1:] in ("x", "y", "z"),
             at_point=_displacement),
    Quantity("velocity",
             "their rates (<point>.ux_t, …) [length/s, rad/s]",
             "velocity [{length}/{time}, rad/{time}]",
             lambda c: c.endswith("_t"),
             at_point=_velocity),
    Quantity("modal",
             "the model's coordinates p = T η (p1, p2, …)",
             "generalized coordinate p",
             lambda c: c.startswith("p") and c[1:].isdigit(),
             record=_modal),
    Quantity("stress",
             "needs stress shapes: at the mesh node nearest each point the Voigt "
             "components and von Mises (<point>.sxx, …, <point>.von_mises), the maximum von "
             "Mises over all nodes (max_von_mises) and, with output.groups, the maxima over "
             "each group [stress unit of the model]",
             "stress [{stress}]",
             _is_stress,
             record=_stress),
    Quantity("strain_energy",
             "½ Σ ω² η² (strain_energy) [energy]",
             "strain energy [{force} {length}]",
             lambda c: c == "strain_energy",
             record=_strain_energy),
    Quantity("interface_forces",
             "the joint reactions of a fixed or translating frame through statically "
             "determinate nodal reference conditions (<node>.Fx, …, <node>.Mz) [force, "
             "force·length]",
             "reaction [{force}, {force} {length}]",
             lambda c: "." in c and _dof_of(c)[:1] in ("F", "M") and len(_dof_of(c)) == 2,
             record=_interface_forces),
)


def check_registry(entries: tuple[Quantity, ...]) -> MappingProxyType[str, Quantity]:
    """The registry of ``entries`` by name, after checking that each has every part.

    Raises:
        RuntimeError: naming the quantity and the part it lacks, or a name given twice.
    """
    out: dict[str, Quantity] = {}
    for q in entries:
        if not q.name or q.name in out:
            raise RuntimeError(f"scene quantity {q.name!r}: empty or registered twice")
        for part in ("doc", "axis"):
            if not getattr(q, part).strip():
                raise RuntimeError(f"scene quantity {q.name!r} has no {part}")
        try:
            q.axis.format(**UNITS["SI"])
        except (KeyError, IndexError, ValueError):
            raise RuntimeError(f"scene quantity {q.name!r}: its axis label names a unit "
                               "the model does not have") from None
        if not callable(q.column):
            raise RuntimeError(f"scene quantity {q.name!r} has no plot entry (column)")
        if (q.at_point is None) == (q.record is None):
            raise RuntimeError(f"scene quantity {q.name!r} needs exactly one builder "
                               "(at_point or record)")
        out[q.name] = q
    return MappingProxyType(out)


#: The quantities by name, in column order.
QUANTITIES: MappingProxyType[str, Quantity] = check_registry(_ENTRIES)
QUANTITY_NAMES: tuple[str, ...] = tuple(QUANTITIES)
