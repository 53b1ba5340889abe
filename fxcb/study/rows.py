"""The records of the accuracy/time study: one frozen row per grid point and the
reference solution of each geometry.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

N_FREQ = 6
THRESHOLDS = (1e-2, 1e-3, 1e-4)
#: top-level stages of one point, in pipeline order (``reduce`` holds the sub-stages).
TOP_STAGES = ("mesh", "assemble", "interfaces", "reduce", "outputs", "prestress", "write")
#: sub-stages of ``reduce`` reported by the backend.
SUB_STAGES = ("factorise", "static modes", "fixed-interface eigen", "second stage",
              "verification")
#: stages with a ``t_<stage>_s`` column.
STAGES = ("mesh", "assemble", "interfaces", *SUB_STAGES, "outputs", "prestress", "write")
#: stages a point can take from an earlier point of the same mesh.
SHARED_STAGES = ("mesh", "assemble", "interfaces", "factorise", "static modes")


def column(stage: str) -> str:
    """CSV column of a stage: ``t_<stage>_s`` with spaces and dashes as underscores."""
    return "t_" + stage.replace(" ", "_").replace("-", "_") + "_s"


CSV_COLUMNS = (
    "geometry", "order", "mesh_size", "dofs", "k_modes", "t_total_s",
    *(column(st) for st in STAGES if st != "prestress" and st != "write"),
    "t_reduce_other_s", "t_outputs_s", "t_prestress_s", "t_write_s", "peak_rss_mb",
    "max_rel_err", "max_rel_err_1d", "t_wall_s", "reused", "mesh_factor",
    "fixed_modes_kept", "coordinates", "verified", "rss_scope", "pareto",
    *(f"f{j + 1}_hz" for j in range(N_FREQ)), "error",
)
CSV_COLUMNS = tuple(dict.fromkeys(CSV_COLUMNS))


@dataclass(frozen=True)
class StudyRow:
    """One grid point of the study.

    Attributes:
        geometry: the spec's name.
        order: element order (1, 2).
        mesh_size: h [spec length unit].
        mesh_factor: h / h₀ (h₀ the spec's mesh.size).
        k_modes: fixed-interface modes requested.
        rss_scope: what ``peak_rss_mb`` covers.
        unit_system: the spec's unit system (the length unit of ``mesh_size``).
        dofs: full FE DOFs (None when the point failed).
        coordinates: reduced coordinates r.
        fixed_modes_kept: fixed-interface modes kept (a cluster may add some).
        verified: every eigen check passed.
        stage_s: wall time per stage of :data:`STAGES` [s], reused stages charged at
            their measured time.
        t_reduce_other_s: the part of ``reduce`` outside its sub-stages [s].
        t_total_s: the cost of the setting on its own [s].
        t_wall_s: what the point took inside the sweep [s].
        reused: the reused stages, joined by '+'.
        peak_rss_mb: peak resident set size [MB].
        frequencies_hz: the first :data:`N_FREQ` frequencies (NaN-padded) [Hz].
        max_rel_err: max relative error of them against the reference.
        max_rel_err_1d: the same of the in-plane modes against the 1D beam.
        pareto: on the Pareto front of (t_total_s, max_rel_err) of its geometry.
        error: why the point failed (None: it did not).

    Times, memory and errors are NaN where not measured (a failed point).
        cache_hits: the stages taken from an earlier point (not stored).
    """

    geometry: str
    order: int
    mesh_size: float
    mesh_factor: float
    k_modes: int
    rss_scope: str = "process"
    unit_system: str = "SI"
    dofs: int | None = None
    coordinates: int | None = None
    fixed_modes_kept: int | None = None
    verified: bool | None = None
    stage_s: Mapping[str, float] | None = None
    t_reduce_other_s: float = math.nan
    t_total_s: float = math.nan
    t_wall_s: float = math.nan
    reused: str | None = None
    peak_rss_mb: float = math.nan
    frequencies_hz: tuple[float, ...] | None = None
    max_rel_err: float = math.nan
    max_rel_err_1d: float = math.nan
    pareto: bool | None = None
    error: str | None = None
    cache_hits: tuple[str, ...] = field(default=(), compare=False)

    def t(self, stage: str) -> float:
        """Time of ``stage`` [s] (0 when not recorded)."""
        return float((self.stage_s or {}).get(stage, 0.0))

    def as_dict(self) -> dict[str, Any]:
        """The flat record of the CSV and JSON files (fields that are None omitted)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "cache_hits" or v is None:
                continue
            if f.name == "stage_s":
                out.update({column(st): float(v.get(st, 0.0)) for st in STAGES})
            elif f.name == "frequencies_hz":
                out.update({f"f{j + 1}_hz": float(x) for j, x in enumerate(v)})
            else:
                out[f.name] = v
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> StudyRow:
        """The row of a record of :meth:`as_dict` (non-finite floats may be None)."""
        names = {f.name for f in fields(cls)} - {"stage_s", "frequencies_hz", "cache_hits"}
        kw: dict[str, Any] = {k: d[k] for k in names if k in d}
        for f in fields(cls):
            if f.default is math.nan and f.name in kw and kw[f.name] is None:
                kw[f.name] = math.nan
        if any(column(st) in d for st in STAGES):
            kw["stage_s"] = {st: float(d.get(column(st)) or 0.0) for st in STAGES}
        if "f1_hz" in d:
            kw["frequencies_hz"] = tuple(math.nan if d.get(f"f{j + 1}_hz") is None
                                         else float(d[f"f{j + 1}_hz"]) for j in range(N_FREQ))
        return cls(**kw)


@dataclass(frozen=True)
class StudyReference:
    """The finer P2 normal-mode solution a geometry's points are compared with.

    Attributes:
        geometry: the spec's name.
        order: 2.
        mesh_factor: h / h₀.
        mesh_size: h [spec length unit].
        dofs: full FE DOFs.
        frequencies_hz: its first :data:`N_FREQ` frequencies [Hz].
        t_total_s: its wall time [s].
        timings_s: its stages [s].
        peak_rss_mb: peak resident set size [MB].
        reference_1d_hz: the 1D beam's first frequencies (rods; else None) [Hz].
        in_plane_hz: the reference's in-plane frequencies beside them [Hz].
        max_rel_err_1d: max relative difference of those to the 1D beam.
        unit_system: the spec's unit system (the length unit of ``mesh_size``).
    """

    geometry: str
    order: int
    mesh_factor: float
    mesh_size: float
    dofs: int
    frequencies_hz: tuple[float, ...]
    t_total_s: float
    timings_s: Mapping[str, float]
    peak_rss_mb: float
    reference_1d_hz: tuple[float, ...] | None = None
    in_plane_hz: tuple[float, ...] | None = None
    max_rel_err_1d: float | None = None
    unit_system: str = "SI"

    def as_dict(self) -> dict[str, Any]:
        """The JSON record (fields that are None omitted)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if v is not None:
                out[f.name] = list(v) if isinstance(v, tuple) else (
                    dict(v) if isinstance(v, Mapping) else v)
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> StudyReference:
        """The reference of a record of :meth:`as_dict`."""
        kw = {f.name: d[f.name] for f in fields(cls) if f.name in d}
        for k in ("frequencies_hz", "reference_1d_hz", "in_plane_hz"):
            if kw.get(k) is not None:
                kw[k] = tuple(float(x) for x in kw[k])
        return cls(**kw)
