"""Figures of scene histories and of the paper's dynamic responses (matplotlib, Agg).
The functions return figures; the CLI writes them.
"""
from __future__ import annotations

from typing import Any


def _figure(width: float = 7.0, height: float = 4.0) -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.figure(figsize=(width, height))


def history_figures(result: Any) -> dict[str, Any]:
    """One figure per requested quantity: every column its plot entry claims
    (:data:`fxcb.scene.quantities.QUANTITIES`) against time.
    """
    from fxcb.scene.quantities import QUANTITIES
    from fxcb.vocabulary import UNITS

    figs = {}
    for q in result.scene.output.quantities:
        entry = QUANTITIES[q]
        cols = [c for c in result.columns if entry.column(c)]
        if not cols:
            continue
        fig = _figure()
        ax = fig.add_subplot(111)
        for c in cols:
            ax.plot(result.time, result.column(c), label=c, lw=1.0)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(entry.axis.format(**{**UNITS["SI"], **result.units}))
        ax.set_title(f"{result.scene.name}: {q} ({result.model['name']}, "
                     f"{result.model['method']})", fontsize=9)
        ax.grid(True, alpha=0.3)
        if len(cols) <= 12:
            ax.legend(fontsize=7, ncol=2)
        fig.tight_layout()
        figs[q] = fig
    return figs


def paper_figure(case: dict[str, Any]) -> Any:
    """A response of the paper's Figs 8–9 (and the simply supported mid-node of Fig. 3):
    every basis, 1D beam (solid) and FEniCSx rod (dashed), with the paper's static
    value.
    """
    fig = _figure(7.5, 4.5)
    ax = fig.add_subplot(111)
    styles = {"normal-modes": "C2", "improved-cb-1": "C0", "improved-cb-2": "C9",
              "cb": "C1", "cb-frame-only": "C3"}
    for model, ls in (("beam1d", "-"), ("rod3d", "--")):
        for key, run in case.get(model, {}).items():
            ax.plot(run["time"], run["v"], ls, color=styles.get(key, "k"), lw=1.0,
                    label=f"{run['label']} ({'1D beam' if model == 'beam1d' else '3D rod'})")
    ax.axhline(case["paper_static"], color="k", lw=0.8, ls=":",
               label=f"paper, converged static value {case['paper_static']:+.3g} m")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("transverse displacement v [m]")
    ax.set_title(case["title"], fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=6.5, loc="lower right" if case["paper_static"] < 0 else "upper right")
    fig.tight_layout()
    return fig
