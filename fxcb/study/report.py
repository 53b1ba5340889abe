"""Reporting of the accuracy/time study: the Pareto front, the cheapest setting per
accuracy level, ``study.csv``, ``summary.md`` and the Pareto plot (no solves).
"""
from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Sequence
from dataclasses import replace
from typing import Any

from fxcb.study.rows import CSV_COLUMNS, N_FREQ, THRESHOLDS, StudyReference, StudyRow
from fxcb.vocabulary import LENGTH_SCALE


def pareto(points: Sequence[tuple[float, float]]) -> list[int]:
    """Indices of the Pareto-optimal points of (time, error), both minimised: no other
    point is at least as good in both and better in one.  NaN/inf points are never
    optimal.  Ordered by time.
    """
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


def cheapest(rows: Sequence[StudyRow], threshold: float,
             key: str = "max_rel_err") -> StudyRow | None:
    """The row of least ``t_total_s`` whose ``key`` is at most ``threshold``."""
    ok = [r for r in rows if _finite(getattr(r, key)) and getattr(r, key) <= threshold
          and _finite(r.t_total_s)]
    return min(ok, key=lambda r: float(r.t_total_s)) if ok else None


def _finite(x: Any) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


def mark_pareto(rows: Sequence[StudyRow]) -> list[StudyRow]:
    """The rows with ``pareto`` set, per geometry."""
    flags: dict[int, bool] = {}
    for geom in dict.fromkeys(r.geometry for r in rows):
        sub = [j for j, r in enumerate(rows) if r.geometry == geom]
        pts = [(_num(rows[j].t_total_s), _num(rows[j].max_rel_err)) for j in sub]
        front = set(pareto(pts))
        flags.update({j: n in front for n, j in enumerate(sub)})
    return [replace(r, pareto=flags[j]) for j, r in enumerate(rows)]


def _num(x: float | None) -> float:
    return math.nan if x is None else float(x)


def csv_text(rows: Iterable[StudyRow]) -> str:
    """``study.csv``: one line per row, the columns :data:`CSV_COLUMNS`."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(CSV_COLUMNS), extrasaction="ignore")
    w.writeheader()
    for r in rows:
        d = r.as_dict()
        w.writerow({c: _fmt(d.get(c, "")) for c in CSV_COLUMNS})
    return buf.getvalue()


def _fmt(v: Any) -> Any:
    if isinstance(v, float):
        return f"{v:.6g}" if math.isfinite(v) else ("" if math.isnan(v) else "inf")
    return v


def mesh_mm(size: float, unit_system: str) -> float:
    """A mesh size in the length unit of ``unit_system`` in millimetres: h / s · 1000,
    s the system's length unit per metre (:data:`fxcb.vocabulary.LENGTH_SCALE`).
    """
    return size / LENGTH_SCALE[unit_system] * 1e3


def _setting(r: StudyRow) -> str:
    return (f"P{r.order}, h = {mesh_mm(r.mesh_size, r.unit_system):.3g} mm "
            f"({r.mesh_factor:g} h₀), "
            f"k = {r.k_modes}")


def summary_markdown(rows: Sequence[StudyRow], references: dict[str, StudyReference],
                     meta: dict[str, Any]) -> str:
    """``summary.md``: the cheapest settings per accuracy level, the Pareto front, the
    references and how the figures were measured.

    Not split: the report's sections in reading order; each is a few lines of one table.
    """
    lines = [f"# Accuracy/time study ({meta.get('grid_name', 'full')} grid)", "",
             f"Command: `{meta.get('command', 'fxcb study')}`  ",
             f"Machine: {meta.get('machine', '?')}; study wall time "
             f"{meta.get('wall_s', math.nan):.0f} s; load average at the end "
             f"{meta.get('load', '?')}.", ""]
    for geom, ref in references.items():
        sub = [r for r in rows if r.geometry == geom]
        ok = [r for r in sub if not r.error]
        lines += [f"## {geom}", "", f"Grid: {meta.get('grids', {}).get(geom, '?')}.  "
                  f"{len(sub)} points ({len(sub) - len(ok)} failed), "
                  f"{min((r.dofs or 0 for r in ok), default=0)}–"
                  f"{max((r.dofs or 0 for r in ok), default=0)} DOFs.", "",
                  f"Reference: normal modes, P2, h = "
                  f"{mesh_mm(ref.mesh_size, ref.unit_system):.3g} mm, "
                  f"{ref.dofs} DOFs ({ref.t_total_s:.1f} s): first {N_FREQ} "
                  "frequencies " + ", ".join(f"{f:.2f}" for f in ref.frequencies_hz)
                  + " Hz."]
        if ref.reference_1d_hz and ref.max_rel_err_1d is not None:
            lines.append(
                "1D Euler–Bernoulli beam: " + ", ".join(f"{f:.2f}" for f in
                                                        ref.reference_1d_hz)
                + f" Hz; the reference's in-plane modes differ from it by up to "
                f"{100 * ref.max_rel_err_1d:.2f} % (shear, rotary inertia, 3D section), "
                "so no 3D setting comes closer to the beam than that.")
        lines += ["", "| target (max rel. error, first 6 f) | cheapest setting | DOFs | "
                  "t_total [s] | error | peak RSS [MB] |", "|---|---|---:|---:|---:|---:|"]
        for th in THRESHOLDS:
            best = cheapest(ok, th)
            if best is None:
                reached = min((r.max_rel_err for r in ok if _finite(r.max_rel_err)),
                              default=math.nan)
                lines.append(f"| {100 * th:g} % | not reached in this grid (best "
                             f"{100 * reached:.3g} %) | | | | |")
            else:
                lines.append(f"| {100 * th:g} % | {_setting(best)} | {best.dofs} | "
                             f"{best.t_total_s:.2f} | {100 * best.max_rel_err:.3g} % | "
                             f"{best.peak_rss_mb:.0f} |")
        front = [r for r in ok if r.pareto]
        front.sort(key=lambda r: r.t_total_s)
        lines += ["", "Pareto front (no point is both faster and more accurate):", "",
                  "| setting | DOFs | t_total [s] | factorise | eigen | verification | "
                  "error | vs 1D beam |", "|---|---:|---:|---:|---:|---:|---:|---:|"]
        for r in front:
            e1d = r.max_rel_err_1d
            lines.append(
                f"| {_setting(r)} | {r.dofs} | {r.t_total_s:.2f} | "
                f"{r.t('factorise'):.2f} | {r.t('fixed-interface eigen'):.2f} | "
                f"{r.t('verification'):.2f} | {100 * r.max_rel_err:.3g} % | "
                + (f"{100 * e1d:.3g} % |" if _finite(e1d) else "– |"))
        by_order = {}
        for o in sorted({r.order for r in ok}):
            best = min((r for r in ok if r.order == o), key=lambda r: r.max_rel_err,
                       default=None)
            if best is not None:
                by_order[o] = best
        if by_order:
            lines += ["", "Best of each order: " + "; ".join(
                f"P{o}: {100 * r.max_rel_err:.3g} % ({_setting(r)}, {r.t_total_s:.1f} s)"
                for o, r in by_order.items()) + "."]
        p2 = [r.mesh_factor for r in ok if r.order == 2]
        if p2 and ref.mesh_factor and min(p2) > ref.mesh_factor:
            q = (ref.mesh_factor / min(p2)) ** 4
            lines += ["", f"The reference has a discretisation error of its own: with P2's "
                      f"O(h⁴) eigenvalue convergence, a point at the finest P2 level "
                      f"(h = {min(p2):g} h₀, reference {ref.mesh_factor:g} h₀) is off the "
                      f"converged frequencies by about {1 / (1 - q):.2f}× its error in this "
                      "table; the coarser levels much less so."]
        failed = [r for r in sub if r.error]
        for r in failed:
            lines.append(f"- failed: {_setting(r)}: {r.error}")
        lines.append("")
    lines += [
        "## How the figures were measured", "",
        "- error: max over the first 6 frequencies of |f − f_ref| / f_ref, f_ref the "
        "reference above (a finer P2 normal-mode solution, not part of the grid); "
        "for the rod also against the 1D beam (`max_rel_err_1d`, in-plane modes).",
        "- `t_total_s`: the cost of the setting on its own: mesh + assemble + interfaces "
        "+ reduce (factorise, static modes, fixed-interface eigen, second stage, "
        "verification incl. the Sturm count, and the rest) + outputs + prestress "
        "(the centrifugal-stiffening states) + write (gather and write the HDF5 model "
        "file). Points sharing a mesh run in one sweep that "
        "reuses the mesh, the operators, the K_ii factorisation and the static modes "
        "(column `reused`); those stages are charged to every point at the time measured "
        "when they were computed. `t_wall_s` is the time the point took inside the sweep.",
        f"- `peak_rss_mb`: {meta.get('rss_note', 'process high-water mark (VmHWM)')}.",
        "- every eigen solve is verified (residuals, M-orthonormality, Sturm count); "
        "`verified` is true on every row that has no `error`.",
        "",
    ]
    return "\n".join(lines)


def plot(rows: Sequence[StudyRow], references: dict[str, StudyReference]) -> Any:
    """Pareto plot: error of the first 6 frequencies against t_total, one panel per
    geometry; colour = k, marker = order, the front as a step line.
    """
    from fxcb.plots import _figure

    geoms = list(references)
    fig = _figure(figsize=(6.2 * len(geoms), 4.8), layout="constrained")
    import matplotlib

    all_ks = sorted({r.k_modes for r in rows})
    cmap = matplotlib.colormaps["viridis"].resampled(max(len(all_ks), 2))
    colour = {k: cmap(i) for i, k in enumerate(all_ks)}
    marker = {1: "o", 2: "^"}
    for j, geom in enumerate(geoms):
        ax = fig.add_subplot(1, len(geoms), j + 1)
        sub = [r for r in rows if r.geometry == geom and _finite(r.max_rel_err)
               and not r.error]
        for r in sub:
            ax.loglog(r.t_total_s, 100 * max(r.max_rel_err, 1e-9),
                      marker=marker.get(r.order, "s"), ls="none", ms=4 + 6 * (
                          1.0 / max(r.mesh_factor, 0.3)) ** 0.5 / 2,
                      color=colour[r.k_modes], alpha=0.85, mec="k", mew=0.4)
        front = sorted((r for r in sub if r.pareto), key=lambda r: r.t_total_s)
        if front:
            ax.step([r.t_total_s for r in front],
                    [100 * max(r.max_rel_err, 1e-9) for r in front], where="post",
                    color="tab:red", lw=1.2, label="Pareto front")
        for th in THRESHOLDS:
            ax.axhline(100 * th, color="0.6", ls="--", lw=0.8)
        for k in sorted({r.k_modes for r in sub}):
            ax.plot([], [], "s", color=colour[k], label=f"k = {k}")
        for o, mk in marker.items():
            ax.plot([], [], mk, color="w", mec="k", label=f"P{o}")
        ax.set_xlabel("t_total [s] (mesh → written model, one setting on its own)")
        ax.set_ylabel("max rel. error of the first 6 frequencies [%]")
        ref = references[geom]
        ax.set_title(f"{geom}: reference P2 normal modes, {ref.dofs} DOFs", fontsize=10)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, ncol=2)
    return fig


