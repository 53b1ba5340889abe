"""A parametric sweep of one spec key (``fxcb sweep``), on every rank of the launcher.

Under ``mpirun -n N`` the N ranks are split (MPI ``Comm.Split``) into N / R groups of
R ranks (``ranks_per_point``, default 1): group g runs points g, g + N/R, g + 2N/R, …
one after the other on its own sub-communicator (each point's mesh, operators and
reduction distributed over its R ranks, or serial for R = 1), with its own cache.
Every point's result is what a run of that point alone on R ranks gives, so with
R = 1 the rows equal the serial sweep's.  Rank 0 of each group gathers its point's
model (:func:`fxcb.pipeline.gather.to_body`); rank 0 of the world gathers every
group's points, tracks the mode families over all of them in point order and alone
returns the rows (the caller writes them once).  A point that fails makes the whole
sweep fail on every rank with the error of the first failing point (in point order).

No files are written here except the optional per-point model files
(``save_models``), each by the rank 0 of the group that ran the point.
"""
from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from fxcb.arrays import FloatArray, IndexArray
from fxcb.study.families import LOW_MAC, track
from fxcb.study.ranks import run_on_groups
from fxcb.study.sweep_rows import Family, SweepRow

#: First frequencies reported per point.
N_REPORTED = 6
#: Keys whose points are integers.
INTEGER_KEYS = ("mesh.order", "reduction.modes", "reduction.fixed_interface_modes")


def point_value(key: str, v: Any) -> int | float:
    """A point's value as the spec wants it: int for :data:`INTEGER_KEYS`, else float."""
    return int(v) if key in INTEGER_KEYS else float(v)


@dataclass(frozen=True)
class PointResult:
    """What one point gives the sweep (on the rank 0 of the group that ran it).

    Attributes:
        index: the point's position in the sweep (0-based).
        row: its row, without the mode families.
        nodes: (n_nodes, gdim) node coordinates [length].
        modes: (n_nodes, gdim, n_elastic) elastic modes at the nodes.
        hz: (n_elastic,) their frequencies [Hz].
        cells: the mesh cells (node indices), for the MAC's volume weights.
        n_rigid: the rigid-body modes before the elastic ones (not tracked).
        note: why the 1D beam comparison does not apply (None when it does, or
            for kinds other than rods).
    """

    index: int
    row: SweepRow
    nodes: FloatArray
    modes: FloatArray
    hz: FloatArray
    cells: IndexArray
    n_rigid: int
    note: str | None


def run_point(index: int, spec: Any, key: str, value: int | float, comm: Any,
              cache: dict[str, Any], save_models: Path | None) -> PointResult | None:
    """Build, reduce and verify one point on ``comm`` (collective); its result on the
    communicator's rank 0, None on the others.  ``save_models``: the directory the
    point's model file is written to (with its prestress terms), or None.
    """
    from fxcb import modelio
    from fxcb.modelio.xdmf import mode_shapes
    from fxcb.pipeline import reference1d
    from fxcb.pipeline.completeness import interface_compliance
    from fxcb.pipeline.component import build_component
    from fxcb.pipeline.gather import to_body
    from geometry.kinds import BEAM_KINDS

    t = time.perf_counter()
    cm = build_component(spec, comm, cache=cache, prestress=save_models is not None)
    f = cm.frequencies_hz
    row = SweepRow(key=key, value=value, dofs=cm.full_dofs, t_total_s=time.perf_counter() - t,
                   frequencies_hz=tuple(float(x) for x in f[:N_REPORTED]))
    comp = interface_compliance(cm)           # collective
    body = to_body(cm)
    if body is None:                          # not the group's rank 0
        return None
    units = body.units
    compliance: list[tuple[str, float]] = []
    if comp is not None:
        for label, c in zip(body.interface_dof_labels, comp, strict=True):
            unit = f"{units['length']}_per_N" if label[-2] == "u" \
                else f"rad_per_N{units['length']}"
            compliance.append((f"{label}_{unit}", float(c)))
    row = replace(row, mass_unit=units["mass"], mass=float(body.inertia["mass"]),
                  compliance=tuple(compliance))
    # the natural modes at the nodes (for cb / improved-cb-1 node_basis holds CB
    # coordinates), with the cells for the volume weights of the MAC
    modes_at_nodes, f_body = mode_shapes(body)
    n_rigid = int(cm.rigid_modes)              # families follow the elastic modes only
    if save_models is not None:
        model = save_models / f"{spec.name}_{key.replace('.', '_')}_{index + 1}.h5"
        modelio.write(body, model)
        row = replace(row, model=str(model))
    reason = reference1d.why_not(spec)
    if not reason:                            # a rod with its joints on the 1D grid
        beam = reference1d.compare_to_beam(spec, f, modes_at_nodes)
        reason = beam.reason
        n_beam = min(N_REPORTED, beam.model_hz.size)
        row = replace(row, beam_hz=tuple((float(beam.model_hz[i]), float(beam.reference_hz[i]))
                                         for i in range(n_beam)))
    note = reason if reason and spec.geometry.kind in BEAM_KINDS else None
    return PointResult(index, row, body.node_coordinates, modes_at_nodes[..., n_rigid:],
                       f_body[n_rigid:], body.cells, n_rigid, note)


def run_sweep(specs: Sequence[Any], key: str, values: Sequence[Any], *, comm: Any = None,
              ranks_per_point: int = 1, save_models: Path | None = None,
              say: Callable[[str], None] | None = None,
              warn: Callable[[str], None] | None = None) -> list[SweepRow] | None:
    """Run every point of the sweep on groups of ``ranks_per_point`` ranks of ``comm``
    (default MPI.COMM_WORLD), see the module docstring; the rows with their mode
    families on the world's rank 0, None on the other ranks.  Collective.

    ``say`` reports progress (each group's rank 0: one line per point); ``warn``
    (world rank 0) the notes and warnings, once each.

    Raises:
        ValueError: ``ranks_per_point`` does not divide the ranks.
        Exception: the first failing point's error (in point order), on every rank.
    """
    from mpi4py import MPI

    world = comm if comm is not None else MPI.COMM_WORLD
    groups = world.size // ranks_per_point if ranks_per_point >= 1 else 1
    tell = say or (lambda _m: None)
    cache: dict[str, Any] = {}       # reuses mesh and operators when the key leaves them
    t0 = time.perf_counter()

    def run(spec: Any, sub: Any, j: int) -> PointResult | None:
        v = point_value(key, values[j])
        if sub.rank == 0:
            group = world.rank // ranks_per_point
            tell(f"[fxcb {time.perf_counter() - t0:6.1f} s] point {j + 1}/{len(specs)}: "
                 f"{key} = {v:g}" + (f" (ranks {group * ranks_per_point}–"
                                     f"{(group + 1) * ranks_per_point - 1})"
                                     if groups > 1 else ""))
        return run_point(j, spec, key, v, sub, cache, save_models)

    found = run_on_groups(specs, run, comm=world, ranks_per_point=ranks_per_point)
    if found is None:
        return None
    results = [r for r in found if r is not None]
    notes = warn or (lambda m: print(f"fxcb: {m}", file=sys.stderr, flush=True))
    said: set[str] = set()
    for r in results:
        if r.note and r.note not in said:
            said.add(r.note)              # once per reason, not at every point
            notes(f"note: {key} = {r.row.value:g}: no 1D beam comparison ({r.note})")
    return with_families(results, key, notes)


def with_families(results: Sequence[PointResult], key: str,
                  warn: Callable[[str], None]) -> list[SweepRow]:
    """The rows of ``results`` (in point order) with the mode families tracked by MAC
    over consecutive points (:func:`fxcb.study.families.track`); ``warn`` is told of a
    family whose MAC falls below LOW_MAC.
    """
    if not results:
        return []
    count = min(N_REPORTED, *(r.modes.shape[-1] for r in results))
    fam = track([r.nodes for r in results], [r.modes for r in results], count,
                [r.cells for r in results])
    fam_hz = fam.values([r.hz for r in results])
    low = [(j, k) for j in range(1, len(results)) for k in range(count)
           if fam.mac[j, k] < LOW_MAC]
    if low:
        j, k = low[0]
        warn(f"warning: mode family {k + 1} has MAC {fam.mac[j, k]:.2f} between "
             f"{key} = {results[j - 1].row.value:g} and {results[j].row.value:g} (below "
             f"{LOW_MAC}): its mode may have left the {results[j].modes.shape[-1]} elastic "
             "modes computed there (raise reduction.modes) or the points are too far "
             "apart (sweep with more)")
    return [replace(r.row, families_by=fam.correspondence[j],
                    families=tuple(Family(float(fam_hz[j, k]),
                                          int(fam.modes[j, k]) + 1 + r.n_rigid,
                                          float(fam.mac[j, k])) for k in range(count)))
            for j, r in enumerate(results)]
