"""Execution of the accuracy/time study: the grids, the points of one mesh
(:func:`run_group`) and the reference solution; the records are
:mod:`fxcb.study.rows`, the report :mod:`fxcb.study.report`.
"""
from __future__ import annotations

import math
import resource
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from fxcb.arrays import FloatArray
from fxcb.study.rows import (
    N_FREQ,
    SHARED_STAGES,
    STAGES,
    SUB_STAGES,
    TOP_STAGES,
    StudyReference,
    StudyRow,
)
from fxcb.vocabulary import Method


@dataclass(frozen=True)
class Grid:
    """A study grid, as factors of the spec's ``mesh.size``.

    Attributes:
        sizes: element order → mesh-size factors (coarse to fine).
        k_modes: numbers of fixed-interface modes.
        reference: mesh-size factor of the P2 normal-mode reference (finer than every
            P2 grid point; a P1 mesh of the same size is far less accurate).
    """

    sizes: dict[int, tuple[float, ...]]
    k_modes: tuple[int, ...]
    reference: float

    def describe(self, base: float) -> str:
        """The grid in words, with h₀ = ``base``."""
        parts = [f"P{o}: h = " + ", ".join(f"{f:g}" for f in fs) + " × h₀"
                 for o, fs in sorted(self.sizes.items())]
        return (f"{'; '.join(parts)} (h₀ = {base:g}); k = "
                f"{', '.join(map(str, self.k_modes))}; reference: P2 normal modes at "
                f"{self.reference:g} × h₀")


# Grids per geometry kind.  h₀ is the spec's mesh.size: the rod radius (3.175 mm) for
# the rod, 4 mm for the connecting rod.  The full grids keep the whole study (both
# components) within ~20 min on a 2-core machine; the quick ones within a minute.  The
# conrod needs k = 80 for 0.1 % (its CB truncation error dominates from h₀ on).
GRIDS: dict[tuple[str, str], Grid] = {
    ("rod3d", "full"): Grid({1: (1.0, 0.7, 0.5, 0.35), 2: (2.0, 1.4, 1.0, 0.7, 0.5)},
                            (2, 5, 10, 20, 40), 0.4),
    ("rod3d", "quick"): Grid({1: (1.4, 1.0), 2: (2.0, 1.4)}, (2, 5, 10), 1.0),
    ("conrod3d", "full"): Grid({1: (1.0, 0.7, 0.5, 0.4), 2: (2.0, 1.5, 1.0, 0.75)},
                               (2, 5, 10, 20, 40, 80), 0.625),
    ("conrod3d", "quick"): Grid({1: (2.0, 1.5), 2: (3.0, 2.0)}, (2, 5, 10), 1.25),
}


def grid_for(spec: Any, quick: bool = False) -> Grid:
    """The study grid of the spec's geometry kind (full or quick)."""
    kind = spec.geometry.kind
    key = (kind, "quick" if quick else "full")
    if key in GRIDS:
        return GRIDS[key]
    return GRIDS[("conrod3d", key[1])]          # a generic 3D grid for other kinds


def point_spec(spec: Any, order: int, size: float, k: int | None,
               method: Method | None = None) -> Any:
    """``spec`` at element order, absolute mesh size and k (all modes retained)."""
    from fxcb import spec as specmod

    data = specmod.to_dict(spec)
    over: dict[str, Any] = {"mesh.size": float(size), "mesh.order": int(order),
                            "reduction.modes": None, "output.xdmf": False}
    if k is not None:
        over["reduction.fixed_interface_modes"] = int(k)
    if method is not None:
        over["reduction.method"] = method.value
        if method is Method.NORMAL_MODES:
            over["reduction.modes"] = N_FREQ
    return specmod.parse(specmod.with_overrides(data, over), source=spec.source)


def peak_rss_mb() -> float:
    """This process's peak resident set size (high-water mark, VmHWM) [MB]."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def reference_solution(spec: Any, factor: float, comm: Any = None) -> StudyReference:
    """The P2 normal-mode solution at ``factor`` × mesh.size: the study's reference."""
    from fxcb.pipeline import reference1d
    from fxcb.pipeline.component import build_component
    from fxcb.pipeline.gather import to_body

    s = point_spec(spec, 2, factor * spec.mesh.size, None, method=Method.NORMAL_MODES)
    t0 = time.perf_counter()
    cm = build_component(s, comm)
    t = time.perf_counter() - t0
    f = np.asarray(cm.frequencies_hz[:N_FREQ])
    ref = StudyReference(geometry=spec.name, order=2, mesh_factor=factor,
                         mesh_size=s.mesh.size, dofs=cm.full_dofs,
                         frequencies_hz=tuple(float(x) for x in f), t_total_s=t,
                         timings_s=dict(cm.timings_s), peak_rss_mb=peak_rss_mb(),
                         unit_system=spec.units.system)
    body = to_body(cm) if reference1d.applies(spec) else None
    if body is not None:                      # rank 0 holds the gathered body
        beam = reference1d.compare_to_beam(s, np.asarray(cm.frequencies_hz),
                                           body.node_basis, count=3)
        ref = replace(ref, reference_1d_hz=tuple(beam.reference_hz.tolist()),
                      in_plane_hz=tuple(beam.model_hz.tolist()),
                      max_rel_err_1d=beam.max_relative_error)
    return ref


def run_group(spec: Any, order: int, factor: float, ks: Sequence[int],
              reference_hz: Sequence[float] | None = None,
              write: Callable[[Any], None] | None = None, comm: Any = None,
              rss_scope: str = "process") -> list[StudyRow]:
    """All k of one mesh (order, factor × mesh.size), in increasing k, reusing the mesh,
    the operators and the K_ii factorisation; one row per point.

    ``write(body)`` (optional) stores the gathered model; its time is the ``write``
    stage, together with gathering the model (:func:`fxcb.pipeline.gather.to_body`).
    """
    from fxcb.pipeline import reference1d
    from fxcb.pipeline.component import build_component
    from fxcb.pipeline.gather import to_body
    from fxcb.reduce.petsc import FACTORISATIONS, reuse_factorisations
    from fxcb.reduce.verify import EigenCheckError

    size = factor * spec.mesh.size
    ref = np.asarray(reference_hz, float) if reference_hz is not None else None
    has_1d = reference1d.applies(spec)
    cache: dict[str, Any] = {}
    rows: list[StudyRow] = []
    shared: dict[str, float] = {}
    with reuse_factorisations():
        for k in sorted(ks):
            s = point_spec(spec, order, size, k)
            row = StudyRow(geometry=spec.name, order=order, mesh_size=size,
                           mesh_factor=factor, k_modes=k, rss_scope=rss_scope,
                           unit_system=spec.units.system)
            kii_before = FACTORISATIONS["kii"]
            t0 = time.perf_counter()
            try:
                cm = build_component(s, comm, cache=cache)
                t_build = time.perf_counter() - t0
                tw = time.perf_counter()
                body = to_body(cm)
                if write is not None and body is not None:
                    write(body)
                t_write = time.perf_counter() - tw
            except (EigenCheckError, ValueError) as exc:
                rows.append(replace(row, error=f"{type(exc).__name__}: {exc}", verified=False,
                                    t_wall_s=time.perf_counter() - t0,
                                    peak_rss_mb=peak_rss_mb()))
                continue
            t = dict(cm.timings_s)
            t["write"] = t_write
            hits = list(cm.cache_hits)
            if FACTORISATIONS["kii"] == kii_before:
                hits += ["factorise", "static modes"]
            for st in SHARED_STAGES:
                if st in hits:
                    t[st] = shared.get(st, 0.0)
                else:
                    shared[st] = t.get(st, 0.0)
            reused_reduce = sum(t[st] for st in ("factorise", "static modes") if st in hits)
            reduce_s = t.get("reduce", 0.0) + reused_reduce
            other = reduce_s - sum(t.get(st, 0.0) for st in SUB_STAGES)
            f = np.asarray(cm.frequencies_hz)
            err_1d = math.nan
            if has_1d and body is not None:
                beam = reference1d.compare_to_beam(s, f, body.node_basis, count=3)
                if beam.model_hz.size:
                    err_1d = beam.max_relative_error
            rows.append(replace(
                row,
                stage_s={st: t.get(st, 0.0) for st in STAGES},
                t_reduce_other_s=max(other, 0.0),
                t_total_s=sum(t.get(st, 0.0) for st in TOP_STAGES if st != "reduce")
                + reduce_s,
                t_wall_s=t_build + t_write,
                reused="+".join(h.replace(" ", "_") for h in hits),
                dofs=cm.full_dofs, coordinates=cm.reduced.size,
                fixed_modes_kept=int(cm.reduced.fixed_interface_omega2.size),
                verified=all(not c.failures for c in cm.reduced.checks),
                frequencies_hz=tuple(float(f[j]) if j < f.size else math.nan
                                     for j in range(N_FREQ)),
                max_rel_err=relative_error(f, ref) if ref is not None else math.nan,
                max_rel_err_1d=err_1d, peak_rss_mb=peak_rss_mb(), cache_hits=tuple(hits)))
            del cm, body
    return rows


def relative_error(f: FloatArray, ref: FloatArray, count: int = N_FREQ) -> float:
    """max_j |f_j − f_ref,j| / f_ref,j over the first ``count`` frequencies (a model
    with fewer frequencies counts as infinitely wrong).
    """
    f, ref = np.asarray(f, float), np.asarray(ref, float)
    if f.size < count or ref.size < count:
        return math.inf
    return float(np.max(np.abs(f[:count] - ref[:count]) / ref[:count]))


def with_reference_error(rows: Sequence[StudyRow], ref_hz: Sequence[float]) -> list[StudyRow]:
    """The rows with ``max_rel_err`` (re)computed against ``ref_hz``."""
    ref = np.asarray(ref_hz, float)
    out = []
    for r in rows:
        if r.error:
            out.append(r)
            continue
        f = np.array(r.frequencies_hz or (), float)
        out.append(replace(r, max_rel_err=relative_error(f[np.isfinite(f)], ref)))
    return out
