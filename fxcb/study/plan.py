"""The jobs of the accuracy/time study (``fxcb study``): one per mesh (all its k) and
one reference solution per component, planned from the grids, and the rows collected
from their results in the study's order.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fxcb.study.report import mark_pareto
from fxcb.study.rows import StudyReference, StudyRow
from fxcb.study.run import Grid, grid_for, with_reference_error


@dataclass(frozen=True)
class StudyJob:
    """One job: a mesh of a component (``kind = "group"``: every k on it) or its
    reference solution (``kind = "reference"``: P2 normal modes).

    Attributes:
        kind: "group" or "reference".
        spec: the component spec's path.
        name: the component's name.
        factor: mesh size as a factor of the spec's ``mesh.size``.
        order: element order (2 for a reference).
        ks: the numbers of fixed-interface modes (empty for a reference).
        rss_scope: what the peak memory of its rows measures (``StudyRow.rss_scope``).
    """

    kind: str
    spec: str
    name: str
    factor: float
    order: int = 2
    ks: tuple[int, ...] = ()
    rss_scope: str = "study-process"

    @property
    def cost(self) -> float:
        """A relative estimate of its cost: (order / factor)³, the DOF count's scaling
        (a reference slightly above a P2 group of the same size).
        """
        if self.kind == "reference":
            return (2 / self.factor) ** 3 * 1.01
        return (self.order / self.factor) ** 3

    @property
    def label(self) -> str:
        """One line for the progress report."""
        stem = Path(self.spec).stem
        if self.kind == "reference":
            return f"reference {stem} x{self.factor:g}"
        return f"{stem} P{self.order} x{self.factor:g} k={list(self.ks)}"

    def as_worker(self) -> dict[str, Any]:
        """The job as the JSON a worker process reads (``fxcb study --worker``)."""
        if self.kind == "reference":
            return {"kind": "reference", "spec": self.spec, "factor": self.factor}
        return {"kind": "group", "spec": self.spec, "order": self.order,
                "factor": self.factor, "ks": list(self.ks), "rss_scope": self.rss_scope}


def plan_jobs(paths: Sequence[Path], specs: Sequence[Any], *, quick: bool,
              orders: Sequence[int] | None, sizes: Sequence[float] | None,
              k_modes: Sequence[int] | None, reference: float | None,
              rss_scope: str) -> tuple[list[StudyJob], dict[str, str]]:
    """The jobs of every component's grid (:func:`fxcb.study.run.grid_for`, the given
    options replacing its parts), in increasing cost, and each grid in words.

    Raises:
        ValueError: ``--reference`` coarser than the finest P2 point (names the option).
    """
    jobs: list[StudyJob] = []
    grids: dict[str, str] = {}
    for path, spec in zip(paths, specs, strict=True):
        g = grid_for(spec, quick)
        use = list(orders) if orders else sorted(g.sizes)
        per = {o: tuple(sizes) if sizes else g.sizes.get(o, g.sizes[2]) for o in use}
        ks = tuple(k_modes) if k_modes else g.k_modes
        ref = reference if reference is not None else g.reference
        finest = min(per.get(2, (math.inf,)))
        if ref > finest:
            raise ValueError(f"--reference: {ref:g} must not be coarser than the finest P2 "
                             f"grid point ({finest:g})")
        grids[spec.name] = Grid(per, ks, ref).describe(spec.meshed[0].size)
        jobs += [StudyJob("group", str(path), spec.name, f, o, ks, rss_scope)
                 for o, fs in per.items() for f in fs]
        jobs.append(StudyJob("reference", str(path), spec.name, ref))
    jobs.sort(key=lambda j: j.cost)          # increasing size (peak RSS in one process)
    return jobs, grids


def collect(jobs: Sequence[StudyJob], results: Sequence[Any], names: Sequence[str]
            ) -> tuple[list[StudyRow], dict[str, StudyReference]]:
    """The rows (errors against their component's reference, the Pareto front marked,
    in the study's order) and the references, from each job's result (as
    :meth:`StudyRow.as_dict` lists and :meth:`StudyReference.as_dict`).
    """
    rows: list[StudyRow] = []
    refs: dict[str, StudyReference] = {}
    for job, res in zip(jobs, results, strict=True):
        if job.kind == "reference":
            refs[res["geometry"]] = StudyReference.from_dict(res)
        else:
            rows.extend(StudyRow.from_dict(r) for r in res)
    order = {n: j for j, n in enumerate(names)}
    refs = dict(sorted(refs.items(), key=lambda kv: order[kv[0]]))
    for geom, ref in refs.items():
        rows = [r for r in rows if r.geometry != geom] + with_reference_error(
            [r for r in rows if r.geometry == geom], ref.frequencies_hz)
    rows.sort(key=lambda r: (order[r.geometry], r.order, -r.mesh_size, r.k_modes))
    return mark_pareto(rows), refs
