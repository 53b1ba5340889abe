"""Figures (matplotlib, imported lazily with the Agg backend).  Functions return a
Figure; saving it is the caller's job.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from fxcb.arrays import FloatArray

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from fxcb.beam1d import BeamSection

_STYLE = {
    "normal_mode": dict(color="k", marker="o", ls="-", label="normal modes (simply supported)"),
    "improved_cb_method1": dict(color="tab:blue", marker="^", ls="-", label="improved CB, method 1"),
    "improved_cb_method2": dict(color="tab:cyan", marker="v", ls="--", label="improved CB, method 2"),
    "cb_free_free": dict(color="tab:red", marker="s", ls="-",
                         label="CB free-free, joints on modal coordinates"),
    "cb_free_free_reference_frame_only": dict(color="tab:orange", marker="D", ls="-",
                                              label="CB free-free, joints fix the frame only"),
}


def _figure(**kw: Any) -> Figure:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    return Figure(**kw)


def deformed_beam(section: BeamSection, fields: dict[str, FloatArray],
                  closed_form_nodes: dict[int, float], joints: tuple[int, ...],
                  title: str) -> Figure:
    """Deformed shape v(x) of the beam for each basis (cf. the paper's Fig. 10)."""
    from fxcb.beam1d import deflection_curve

    fig = _figure(figsize=(8.0, 4.5), layout="constrained")
    ax = fig.add_subplot()
    x_nodes = np.linspace(0.0, section.length, section.nodes)
    for key, q in fields.items():
        style = dict(_STYLE.get(key, dict(label=key)))
        marker = style.pop("marker", None)
        x, v = deflection_curve(section, q)
        line, = ax.plot(x, v * 1e3, **style)
        ax.plot(x_nodes, q[1::3] * 1e3, ls="none", marker=marker, color=line.get_color(), ms=4)
    for node, v_node in closed_form_nodes.items():
        ax.plot([x_nodes[node - 1]], [v_node * 1e3], marker="*", ms=14, color="gold", mec="k",
                ls="none", label=f"Euler–Bernoulli closed form, node {node}")
    for node in joints:
        ax.plot([x_nodes[node - 1]], [0.0], marker="^", ms=12, color="0.4", ls="none")
    ax.axhline(0.0, color="0.7", lw=0.8)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("transverse displacement v [mm]")
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def cb_convergence(conv: dict[str, Any]) -> Figure:
    """Relative error of the first CB frequencies against k (Rayleigh–Ritz from above)."""
    fig = _figure(figsize=(9.0, 4.0), layout="constrained")
    panels = (
        ("k_improved", "improved_cb_method2_hz", "normal_mode_simply_supported_hz",
         "improved CB (method 2), extended beam"),
        ("k_free_free", "cb_free_free_flexible_hz", "normal_mode_free_free_flexible_hz",
         "original CB, free-free flexible modes"),
    )
    for j, (kkey, fkey, refkey, title) in enumerate(panels):
        ax = fig.add_subplot(1, 2, j + 1)
        ks = np.asarray(conv[kkey])
        f = np.asarray(conv[fkey])
        ref = np.asarray(conv[refkey])
        err = (f - ref) / ref
        floor = 1e-15  # differences at round-off are drawn on this floor
        for mode in range(f.shape[1]):
            ax.semilogy(ks, np.maximum(err[:, mode], floor), marker=".", label=f"mode {mode + 1}")
        ax.axhline(floor, color="0.6", lw=0.8, ls=":")
        ax.set_xlabel("fixed-interface modes k")
        ax.set_ylabel("(f_CB − f_normal) / f_normal  (floor 1e-15)")
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    return fig


def mode_shapes(body: Any, count: int = 6) -> Figure:
    """The first ``count`` mode shapes of a stored body.

    2D: the deformed node cloud (coloured by |u|), scaled to 10 % of the length.
    3D: the nodal displacement components u_y and u_z against x, so that bending in
    both planes (and the mixing inside a repeated pair) is visible.
    """
    count = min(count, body.node_basis.shape[2])
    ncol = 2 if count > 1 else 1
    nrow = (count + ncol - 1) // ncol
    fig = _figure(figsize=(11.0, 1.7 * nrow + 0.6), layout="constrained")
    x = body.node_coordinates
    extent = float(np.ptp(x[:, 0])) or 1.0
    kinds = body.coordinate_kinds()
    n_modes = kinds.count("mode")
    for j in range(count):
        ax = fig.add_subplot(nrow, ncol, j + 1)
        u = body.node_basis[:, :, j]
        what = f"mode {j + 1}" if j >= len(kinds) or kinds[j] == "mode" else \
            f"residual vector {j + 1 - n_modes} (static correction)"
        ax.set_title(f"{what}: {body.frequencies_hz[j]:.2f} Hz", fontsize=9)
        ax.tick_params(labelsize=7)
        if body.gdim == 2:
            mag = np.linalg.norm(u, axis=1)
            s = 0.1 * extent / (mag.max() or 1.0)
            ax.scatter(x[:, 0], x[:, 1], s=0.3, color="0.85")
            ax.scatter(x[:, 0] + s * u[:, 0], x[:, 1] + s * u[:, 1], c=mag, s=0.6, cmap="viridis")
            ax.set_aspect("equal", adjustable="datalim")
        else:
            scale = np.abs(u).max() or 1.0
            for comp, name, color in ((0, "u_x", "tab:green"), (1, "u_y", "tab:blue"),
                                      (2, "u_z", "tab:red")):
                ax.scatter(x[:, 0], u[:, comp] / scale, s=0.4, color=color, label=name)
            ax.axhline(0.0, color="0.7", lw=0.6)
            ax.set_ylim(-1.1, 1.1)
            if j % ncol == 0:
                ax.set_ylabel("u / max |u|  [1]", fontsize=8)
            if j == 0:
                ax.legend(fontsize=7, markerscale=10, loc="upper left")
        if j >= count - ncol:
            ax.set_xlabel(f"x [{body.units.get('length', 'm')}]", fontsize=8)
    view = "x–y view" if body.gdim == 2 else "nodal u_x, u_y, u_z against x (normalised)"
    fig.suptitle(f"{body.name} ({body.method}): mode shapes, {view}", fontsize=10)
    return fig
