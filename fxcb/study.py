"""The accuracy/time study: what each digit of the first frequencies costs.

For a component spec it sweeps the mesh size, the element order (P1, P2) and the
number k of fixed-interface modes, and records per point the wall time of every stage,
the DOFs, the peak memory and the relative error of the first six frequencies against
a finer normal-mode solution (and, for rods, against the embedded 1D beam).

Points that share a mesh run together (:func:`run_group`): the mesh, the operators and
the couplings come from :func:`fxcb.component.build_component`'s cache, and inside
:func:`fxcb.reduce.petsc_backend.reuse_factorisations` the sweep over k factorises
K_ii and solves the static modes once; each point still runs and verifies its own
fixed-interface eigen solve.  Reused stages are *attributed* to every point at the
time measured when they were computed, so that ``t_total_s`` is the cost of that
setting on its own; ``t_wall_s`` is what the point took inside the sweep.

This module writes no files: it returns rows, text and figures; ``fxcb study``
(:mod:`fxcb.cli.study`) writes them and times the model write through a callback.
"""
from __future__ import annotations

import csv
import io
import math
import resource
import time
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Sequence

import numpy as np

N_FREQ = 6
THRESHOLDS = (1e-2, 1e-3, 1e-4)
#: top-level stages of one point, in pipeline order (``reduce`` holds the sub-stages).
TOP_STAGES = ("mesh", "assemble", "interfaces", "reduce", "outputs", "write")
#: sub-stages of ``reduce`` reported by the backend.
SUB_STAGES = ("factorise", "static modes", "fixed-interface eigen", "second stage",
              "verification")
#: stages a point can take from an earlier point of the same mesh.
SHARED_STAGES = ("mesh", "assemble", "interfaces", "factorise", "static modes")
CSV_COLUMNS = (
    "geometry", "order", "mesh_size", "dofs", "k_modes", "t_total_s",
    "t_mesh_s", "t_assemble_s", "t_interfaces_s", "t_factorise_s", "t_static_modes_s",
    "t_fixed_interface_eigen_s", "t_second_stage_s", "t_verification_s",
    "t_reduce_other_s", "t_outputs_s", "t_write_s", "peak_rss_mb", "max_rel_err",
    "max_rel_err_1d", "t_wall_s", "reused", "mesh_factor", "fixed_modes_kept",
    "coordinates", "verified", "rss_scope", "pareto",
    *(f"f{j + 1}_hz" for j in range(N_FREQ)), "error",
)


def column(stage: str) -> str:
    """CSV column of a stage: ``t_<stage>_s`` with spaces and dashes as underscores."""
    return "t_" + stage.replace(" ", "_").replace("-", "_") + "_s"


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
    kind = spec.geometry.kind
    key = (kind, "quick" if quick else "full")
    if key in GRIDS:
        return GRIDS[key]
    return GRIDS[("conrod3d", key[1])]          # a generic 3D grid for other kinds


def point_spec(spec: Any, order: int, size: float, k: int | None,
               method: str | None = None) -> Any:
    """``spec`` at element order, absolute mesh size and k (all modes retained)."""
    from fxcb import spec as specmod

    data = specmod.to_dict(spec)
    over: dict[str, Any] = {"mesh.size": float(size), "mesh.order": int(order),
                            "reduction.modes": None, "output.xdmf": False}
    if k is not None:
        over["reduction.fixed_interface_modes"] = int(k)
    if method is not None:
        over["reduction.method"] = method
        if method == "normal-modes":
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


def _in_plane(spec: Any, body: Any, freqs: np.ndarray) -> np.ndarray | None:
    from fxcb import reference1d

    if body is None or not reference1d.applies(spec):
        return None
    return reference1d.in_plane_modes(freqs, body.node_basis)


def reference_1d(spec: Any, count: int = 3) -> np.ndarray | None:
    """The embedded 1D beam's first ``count`` frequencies [Hz] (rods only)."""
    from fxcb import reference1d

    if not reference1d.applies(spec):
        return None
    return np.asarray(reference1d.beam_reference(spec, count).frequencies_hz[:count])


def reference_solution(spec: Any, factor: float, comm: Any = None) -> dict[str, Any]:
    """The P2 normal-mode solution at ``factor`` × mesh.size: the study's reference."""
    from fxcb.component import build_component, to_body

    s = point_spec(spec, 2, factor * spec.mesh.size, None, method="normal-modes")
    t0 = time.perf_counter()
    cm = build_component(s, comm)
    t = time.perf_counter() - t0
    f = np.asarray(cm.frequencies_hz[:N_FREQ])
    out = {"geometry": spec.name, "order": 2, "mesh_factor": factor,
           "mesh_size": s.mesh.size, "dofs": cm.full_dofs, "frequencies_hz": f.tolist(),
           "t_total_s": t, "timings_s": dict(cm.timings_s), "peak_rss_mb": peak_rss_mb()}
    ref1d = reference_1d(spec)
    if ref1d is not None:
        idx = _in_plane(s, to_body(cm), np.asarray(cm.frequencies_hz))
        n = min(idx.size, ref1d.size)
        out["reference_1d_hz"] = ref1d.tolist()
        out["in_plane_hz"] = [float(cm.frequencies_hz[i]) for i in idx[:n]]
        out["max_rel_err_1d"] = float(np.max(np.abs(np.asarray(out["in_plane_hz"])
                                                    / ref1d[:n] - 1))) if n else math.nan
    return out


def run_group(spec: Any, order: int, factor: float, ks: Sequence[int],
              reference_hz: Sequence[float] | None = None,
              write: Callable[[Any], None] | None = None, comm: Any = None,
              rss_scope: str = "process") -> list[dict[str, Any]]:
    """All k of one mesh (order, factor × mesh.size), in increasing k, reusing the mesh,
    the operators and the K_ii factorisation; one row per point.

    ``write(body)`` (optional) stores the gathered model; its time is the ``write``
    stage, together with gathering the model (:func:`fxcb.component.to_body`).
    """
    from fxcb.component import build_component, to_body
    from fxcb.reduce.petsc_backend import FACTORISATIONS, reuse_factorisations
    from fxcb.reduce.verify import EigenCheckError

    size = factor * spec.mesh.size
    ref = np.asarray(reference_hz, float) if reference_hz is not None else None
    ref1d = reference_1d(spec)
    cache: dict[str, Any] = {}
    rows: list[dict[str, Any]] = []
    shared: dict[str, float] = {}
    with reuse_factorisations():
        for k in sorted(ks):
            s = point_spec(spec, order, size, k)
            row: dict[str, Any] = {"geometry": spec.name, "order": order, "mesh_size": size,
                                   "mesh_factor": factor, "k_modes": k,
                                   "rss_scope": rss_scope}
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
                row.update({"error": f"{type(exc).__name__}: {exc}", "verified": False,
                            "t_wall_s": time.perf_counter() - t0,
                            "peak_rss_mb": peak_rss_mb()})
                rows.append(row)
                continue
            t = dict(cm.timings_s)
            t["write"] = t_write
            hits = list(cm.handles.get("cache_hits", []))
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
            for st in ("mesh", "assemble", "interfaces", *SUB_STAGES, "outputs", "write"):
                row[column(st)] = t.get(st, 0.0)
            row["t_reduce_other_s"] = max(other, 0.0)
            row["t_total_s"] = sum(t.get(st, 0.0) for st in TOP_STAGES if st != "reduce") \
                + reduce_s
            row["t_wall_s"] = t_build + t_write
            row["reused"] = "+".join(h.replace(" ", "_") for h in hits)
            row["dofs"] = cm.full_dofs
            row["coordinates"] = cm.reduced.size
            row["fixed_modes_kept"] = int(cm.reduced.fixed_interface_omega2.size)
            row["verified"] = all(not c.failures for c in cm.reduced.checks)
            f = np.asarray(cm.frequencies_hz)
            for j in range(N_FREQ):
                row[f"f{j + 1}_hz"] = float(f[j]) if j < f.size else math.nan
            row["max_rel_err"] = relative_error(f, ref) if ref is not None else math.nan
            row["max_rel_err_1d"] = math.nan
            if ref1d is not None:
                idx = _in_plane(s, body, f)
                n = min(idx.size, ref1d.size) if idx is not None else 0
                if n:
                    row["max_rel_err_1d"] = float(np.max(np.abs(f[idx[:n]] / ref1d[:n] - 1)))
            row["peak_rss_mb"] = peak_rss_mb()
            row["_cache_hits"] = hits
            rows.append(row)
            del cm, body
    return rows


def relative_error(f: np.ndarray, ref: np.ndarray, count: int = N_FREQ) -> float:
    """max_j |f_j − f_ref,j| / f_ref,j over the first ``count`` frequencies (a model
    with fewer frequencies counts as infinitely wrong)."""
    f, ref = np.asarray(f, float), np.asarray(ref, float)
    if f.size < count or ref.size < count:
        return math.inf
    return float(np.max(np.abs(f[:count] - ref[:count]) / ref[:count]))


def pareto(points: Sequence[tuple[float, float]]) -> list[int]:
    """Indices of the Pareto-optimal points of (time, error), both minimised: no other
    point is at least as good in both and better in one.  NaN/inf points are never
    optimal.  Ordered by time."""
    ok = [i for i, (t, e) in enumerate(points) if math.isfinite(t) and math.isfinite(e)]
    ok.sort(key=lambda i: (points[i][0], points[i][1]))
    front: list[int] = []
    best = math.inf
    for i in ok:
        e = points[i][1]
        if e < best:
            front.append(i)
            best = e
    return front


def cheapest(rows: Sequence[dict[str, Any]], threshold: float,
             key: str = "max_rel_err") -> dict[str, Any] | None:
    """The row of least ``t_total_s`` whose ``key`` is at most ``threshold``."""
    ok = [r for r in rows if _finite(r.get(key)) and r[key] <= threshold
          and _finite(r.get("t_total_s"))]
    return min(ok, key=lambda r: r["t_total_s"]) if ok else None


def _finite(x: Any) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


def mark_pareto(rows: list[dict[str, Any]]) -> None:
    """Set ``pareto`` on each row, per geometry."""
    for geom in dict.fromkeys(r["geometry"] for r in rows):
        sub = [r for r in rows if r["geometry"] == geom]
        pts = [(r.get("t_total_s", math.nan), r.get("max_rel_err", math.nan)) for r in sub]
        front = set(pareto(pts))
        for j, r in enumerate(sub):
            r["pareto"] = j in front


def csv_text(rows: Iterable[dict[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(CSV_COLUMNS), extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({c: _fmt(r.get(c, "")) for c in CSV_COLUMNS})
    return buf.getvalue()


def _fmt(v: Any) -> Any:
    if isinstance(v, float):
        return f"{v:.6g}" if math.isfinite(v) else ("" if math.isnan(v) else "inf")
    return v


def _setting(r: dict[str, Any]) -> str:
    return (f"P{r['order']}, h = {r['mesh_size'] * 1e3:.3g} mm ({r['mesh_factor']:g} h₀), "
            f"k = {r['k_modes']}")


def summary_markdown(rows: Sequence[dict[str, Any]], references: dict[str, dict],
                     meta: dict[str, Any]) -> str:
    """``summary.md``: the cheapest settings per accuracy level, the Pareto front, the
    references and how the figures were measured."""
    lines = [f"# Accuracy/time study ({meta.get('grid_name', 'full')} grid)", "",
             f"Command: `{meta.get('command', 'fxcb study')}`  ",
             f"Machine: {meta.get('machine', '?')}; study wall time "
             f"{meta.get('wall_s', math.nan):.0f} s; load average at the end "
             f"{meta.get('load', '?')}.", ""]
    for geom, ref in references.items():
        sub = [r for r in rows if r["geometry"] == geom]
        ok = [r for r in sub if not r.get("error")]
        lines += [f"## {geom}", "", f"Grid: {meta.get('grids', {}).get(geom, '?')}.  "
                  f"{len(sub)} points ({len(sub) - len(ok)} failed), "
                  f"{min((r['dofs'] for r in ok), default=0)}–"
                  f"{max((r['dofs'] for r in ok), default=0)} DOFs.", "",
                  f"Reference: normal modes, P2, h = {ref['mesh_size'] * 1e3:.3g} mm, "
                  f"{ref['dofs']} DOFs ({ref['t_total_s']:.1f} s): first {N_FREQ} "
                  "frequencies " + ", ".join(f"{f:.2f}" for f in ref["frequencies_hz"])
                  + " Hz."]
        if ref.get("reference_1d_hz"):
            lines.append(
                "1D Euler–Bernoulli beam: " + ", ".join(f"{f:.2f}" for f in
                                                        ref["reference_1d_hz"])
                + f" Hz; the reference's in-plane modes differ from it by up to "
                f"{100 * ref['max_rel_err_1d']:.2f} % (shear, rotary inertia, 3D section), "
                "so no 3D setting comes closer to the beam than that.")
        lines += ["", "| target (max rel. error, first 6 f) | cheapest setting | DOFs | "
                  "t_total [s] | error | peak RSS [MB] |", "|---|---|---:|---:|---:|---:|"]
        for th in THRESHOLDS:
            best = cheapest(ok, th)
            if best is None:
                reached = min((r["max_rel_err"] for r in ok if _finite(r.get("max_rel_err"))),
                              default=math.nan)
                lines.append(f"| {100 * th:g} % | not reached in this grid (best "
                             f"{100 * reached:.3g} %) | | | | |")
            else:
                lines.append(f"| {100 * th:g} % | {_setting(best)} | {best['dofs']} | "
                             f"{best['t_total_s']:.2f} | {100 * best['max_rel_err']:.3g} % | "
                             f"{best['peak_rss_mb']:.0f} |")
        front = [r for r in ok if r.get("pareto")]
        front.sort(key=lambda r: r["t_total_s"])
        lines += ["", "Pareto front (no point is both faster and more accurate):", "",
                  "| setting | DOFs | t_total [s] | factorise | eigen | verification | "
                  "error | vs 1D beam |", "|---|---:|---:|---:|---:|---:|---:|---:|"]
        for r in front:
            e1d = r.get("max_rel_err_1d")
            lines.append(
                f"| {_setting(r)} | {r['dofs']} | {r['t_total_s']:.2f} | "
                f"{r['t_factorise_s']:.2f} | {r['t_fixed_interface_eigen_s']:.2f} | "
                f"{r['t_verification_s']:.2f} | {100 * r['max_rel_err']:.3g} % | "
                + (f"{100 * e1d:.3g} % |" if _finite(e1d) else "– |"))
        by_order = {}
        for o in sorted({r["order"] for r in ok}):
            best = min((r for r in ok if r["order"] == o), key=lambda r: r["max_rel_err"],
                       default=None)
            if best is not None:
                by_order[o] = best
        if by_order:
            lines += ["", "Best of each order: " + "; ".join(
                f"P{o}: {100 * r['max_rel_err']:.3g} % ({_setting(r)}, {r['t_total_s']:.1f} s)"
                for o, r in by_order.items()) + "."]
        p2 = [r["mesh_factor"] for r in ok if r["order"] == 2]
        if p2 and ref.get("mesh_factor") and min(p2) > ref["mesh_factor"]:
            q = (ref["mesh_factor"] / min(p2)) ** 4
            lines += ["", f"The reference has a discretisation error of its own: with P2's "
                      f"O(h⁴) eigenvalue convergence, a point at the finest P2 level "
                      f"(h = {min(p2):g} h₀, reference {ref['mesh_factor']:g} h₀) is off the "
                      f"converged frequencies by about {1 / (1 - q):.2f}× its error in this "
                      "table; the coarser levels much less so."]
        failed = [r for r in sub if r.get("error")]
        for r in failed:
            lines.append(f"- failed: {_setting(r)}: {r['error']}")
        lines.append("")
    lines += [
        "## How the figures were measured", "",
        "- error: max over the first 6 frequencies of |f − f_ref| / f_ref, f_ref the "
        "reference above (a finer P2 normal-mode solution, not part of the grid); "
        "for the rod also against the 1D beam (`max_rel_err_1d`, in-plane modes).",
        "- `t_total_s`: the cost of the setting on its own: mesh + assemble + interfaces "
        "+ reduce (factorise, static modes, fixed-interface eigen, second stage, "
        "verification incl. the Sturm count, and the rest) + outputs + write (gather "
        "and write the HDF5 model file). Points sharing a mesh run in one sweep that "
        "reuses the mesh, the operators, the K_ii factorisation and the static modes "
        "(column `reused`); those stages are charged to every point at the time measured "
        "when they were computed. `t_wall_s` is the time the point took inside the sweep.",
        f"- `peak_rss_mb`: {meta.get('rss_note', 'process high-water mark (VmHWM)')}.",
        "- every eigen solve is verified (residuals, M-orthonormality, Sturm count); "
        "`verified` is true on every row that has no `error`.",
        "",
    ]
    return "\n".join(lines)


def plot(rows: Sequence[dict[str, Any]], references: dict[str, dict]) -> Any:
    """Pareto plot: error of the first 6 frequencies against t_total, one panel per
    geometry; colour = k, marker = order, the front as a step line."""
    from fxcb.plots import _figure

    geoms = list(references)
    fig = _figure(figsize=(6.2 * len(geoms), 4.8), layout="constrained")
    import matplotlib.cm as mcm

    all_ks = sorted({r["k_modes"] for r in rows})
    cmap = mcm.get_cmap("viridis", max(len(all_ks), 2))
    colour = {k: cmap(i) for i, k in enumerate(all_ks)}
    marker = {1: "o", 2: "^"}
    for j, geom in enumerate(geoms):
        ax = fig.add_subplot(1, len(geoms), j + 1)
        sub = [r for r in rows if r["geometry"] == geom and _finite(r.get("max_rel_err"))
               and not r.get("error")]
        for r in sub:
            ax.loglog(r["t_total_s"], 100 * max(r["max_rel_err"], 1e-9),
                      marker=marker.get(r["order"], "s"), ls="none", ms=4 + 6 * (
                          1.0 / max(r["mesh_factor"], 0.3)) ** 0.5 / 2,
                      color=colour[r["k_modes"]], alpha=0.85, mec="k", mew=0.4)
        front = sorted((r for r in sub if r.get("pareto")), key=lambda r: r["t_total_s"])
        if front:
            ax.step([r["t_total_s"] for r in front],
                    [100 * max(r["max_rel_err"], 1e-9) for r in front], where="post",
                    color="tab:red", lw=1.2, label="Pareto front")
        for th in THRESHOLDS:
            ax.axhline(100 * th, color="0.6", ls="--", lw=0.8)
        for k in sorted({r["k_modes"] for r in sub}):
            ax.plot([], [], "s", color=colour[k], label=f"k = {k}")
        for o, mk in marker.items():
            ax.plot([], [], mk, color="w", mec="k", label=f"P{o}")
        ax.set_xlabel("t_total [s] (mesh → written model, one setting on its own)")
        ax.set_ylabel("max rel. error of the first 6 frequencies [%]")
        ref = references[geom]
        ax.set_title(f"{geom}: reference P2 normal modes, {ref['dofs']} DOFs", fontsize=10)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, ncol=2)
    return fig


def strip_private(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{k: v for k, v in r.items() if not k.startswith("_")} for r in rows]


def with_reference_error(rows: list[dict[str, Any]], ref_hz: Sequence[float]) -> None:
    """(Re)compute ``max_rel_err`` of rows against ``ref_hz``."""
    ref = np.asarray(ref_hz, float)
    for r in rows:
        if r.get("error"):
            continue
        f = np.array([r.get(f"f{j + 1}_hz", math.nan) for j in range(N_FREQ)], float)
        f = f[np.isfinite(f)]
        r["max_rel_err"] = relative_error(f, ref)


__all__ = ["CSV_COLUMNS", "GRIDS", "Grid", "cheapest", "csv_text", "grid_for", "mark_pareto",
           "pareto", "plot", "point_spec", "reference_solution", "relative_error",
           "run_group", "summary_markdown", "with_reference_error"]
