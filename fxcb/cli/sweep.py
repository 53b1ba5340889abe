"""``fxcb sweep``: a parametric study of one spec key, regenerating the mesh at each
point.

Per point the CSV holds (columns in this order; one frozen
:class:`fxcb.study.sweep_rows.SweepRow` per point, whose fields give the header):
the swept value (``<key>``), the DOFs (``dofs``), the time (``t_total_s``), the first
frequencies (``f<i>_hz``, sorted at that point), the mass (``mass_<unit>``), the static
compliance of the coupled (full) model at each interface DOF
(``compliance_<I>.<dof>_<unit>``: length/N for translations, rad/(N·length) for
rotations; 0 at a DOF held by a reference condition; none for a free-free model;
:func:`fxcb.pipeline.completeness.interface_compliance`), the model file (``model``, with
``--save-models``), the in-plane modes against the embedded 1D beam
(``in_plane<i>_hz``, ``ref1d_<i>_hz``, where it applies) and the mode families tracked
by MAC (``families_by``, the correspondence between the two points' nodes, then
``family<k>_hz``, the frequency of the mode that continues family k,
``family<k>_mode`` its index, ``family<k>_mac`` the MAC against the previous point;
:mod:`fxcb.study.families`; a warning below a MAC of 0.8; rigid-body modes, at
round-off frequencies in any basis of their space, are not tracked).
Integer keys (``mesh.order``, ``reduction.modes``, ``reduction.fixed_interface_modes``)
take integer points.
"""
from __future__ import annotations

import argparse
import csv
import io
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from fxcb.arrays import FloatArray

if TYPE_CHECKING:
    from fxcb.study.sweep_rows import SweepRow

DEFAULT_OUT = Path("results")
N_REPORTED = 6          # curves drawn (fxcb.study.sweep.N_REPORTED: frequencies kept)


def _range(text: str) -> tuple[str, FloatArray]:
    key, sep, rng = text.partition("=")
    parts = rng.split(":")
    if not sep or not key or len(parts) != 3:
        raise ValueError(f"--set: expected KEY=START:STOP:N, got {text!r}")
    try:
        start, stop, n = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise ValueError(f"--set: START and STOP must be numbers and N an "
                                         f"integer, got {rng!r}") from None
    if not (np.isfinite(start) and np.isfinite(stop)):
        raise ValueError(f"--set: START and STOP must be finite numbers, got {rng!r}")
    if n < 2:
        raise ValueError(f"--set: N must be at least 2, got {n}")
    from fxcb.budget import check_points

    check_points(n, "--set")      # before allocating the points
    values = np.array([float(f"{v:.12g}") for v in np.linspace(start, stop, n)])
    from fxcb.study.sweep import INTEGER_KEYS

    if key in INTEGER_KEYS:
        if np.any(values != np.round(values)) or len(set(values.tolist())) != n:
            raise ValueError(
                f"--set: {key} is an integer key; START:STOP:N must give {n} distinct "
                f"integers, got {', '.join(f'{v:g}' for v in values)}")
        values = values.astype(np.int64)
    return key, values


def add_parser(sub: Any) -> None:
    """Register ``fxcb sweep``."""
    p = sub.add_parser(
        "sweep",
        help="parametric study: reduce the component at each value of one spec key",
        description=(
            "Vary one spec key over START:STOP:N (e.g. --set geometry.length=0.3:0.6:7), "
            "regenerate the mesh and reduce at each point, and write "
            "DIR/sweep_<name>_<key>.csv and .png (frequency against the parameter, with "
            "the embedded 1D beam reference where it applies)."
        ),
    )
    p.add_argument("spec", type=Path, metavar="SPEC.toml", help="component spec")
    p.add_argument("--set", dest="sweep", required=True, metavar="KEY=START:STOP:N",
                   help="the dotted spec key and its range (N points, ends included)")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, metavar="DIR",
                   help=f"output directory (default: {DEFAULT_OUT})")
    p.add_argument("--json", action="store_true", help="print the rows as JSON on stdout")
    p.add_argument("--save-models", action="store_true",
                   help="also write the reduced-model file of every point, "
                        "DIR/<name>_<key>_<i>.h5 (with its prestress terms)")
    p.add_argument("--ranks-per-point", type=int, default=1, metavar="R",
                   help="under mpirun -n N: run N/R points at once, each on R ranks "
                        "(default 1: N points at once; N for one point at a time on all)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Reduce the component at each value of the swept key (on every rank:
    :func:`fxcb.study.sweep.run_sweep`); write the CSV and the plot once.
    """
    from fxcb import spec as specmod
    from fxcb.modelio.files import atomic_write_set, ensure_dir, figure_writer, text_writer
    from fxcb.pipeline.prechecks import file_faces
    from fxcb.study.sweep import point_value, run_sweep
    from fxcb.study.sweep_rows import csv_header
    from fxcb.tomlread import read_toml

    key, values = _range(args.sweep)      # parsed here: its errors are one line
    path = Path(args.spec)
    data = read_toml(path, "spec")
    specs = [specmod.parse(specmod.with_overrides(data, {key: point_value(key, v)}),
                           source=str(path))
             for v in values]                      # validate every point before any work
    from fxcb.pipeline.body import pipeline_for

    if not pipeline_for(specs[0]).has_elements:
        raise ValueError("geometry.kind: a sweep regenerates a mesh; a matrix model has none")
    for s in specs:                                # .geo parameters and shape queries
        file_faces(s)
    out = ensure_dir(args.out)
    from mpi4py import MPI

    from fxcb.pipeline.advice import spec_warnings

    if MPI.COMM_WORLD.rank == 0:
        for line in spec_warnings(specs[0]):  # the swept key rarely changes the advice
            print(f"fxcb: {line}", file=sys.stderr, flush=True)
    found = run_sweep(specs, key, list(values), ranks_per_point=args.ranks_per_point,
                      save_models=out if args.save_models else None,
                      say=lambda m: print(m, file=sys.stderr, flush=True))
    if not found:                             # ranks other than 0 write nothing
        return 0
    rows: list[SweepRow] = found
    name = f"sweep_{specs[0].name}_{key.replace('.', '_')}"
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=csv_header(rows))
    w.writeheader()
    w.writerows(r.as_dict() for r in rows)
    fig = _plot(rows, key, specs[0].name, axis_label(key, specs[0].units.system))
    atomic_write_set([(out / f"{name}.csv", text_writer(buf.getvalue())),   # one set
                      (out / f"{name}.png", figure_writer(fig, 120))])
    if args.json:
        from fxcb.modelio.files import strict_json

        print(strict_json({"key": key, "rows": [r.as_dict() for r in rows], "csv": str(out / f"{name}.csv"),
                           "png": str(out / f"{name}.png")}, "--json summary", indent=2))
    else:
        print(buf.getvalue())
        print(f"wrote {out / name}.csv and .png")
    return 0


def axis_label(key: str, system: str) -> str:
    """``key`` with the unit of its values in the spec's unit system (none for integer
    keys and Poisson's ratio; a .geo parameter is in the file's own units).
    """
    from fxcb.vocabulary import UNITS

    u = UNITS[system]
    if key.startswith("geometry.parameters."):
        return f"{key} [the .geo's units]"
    if key.startswith(("geometry.", "interfaces.")) or key == "mesh.size":
        return f"{key} [{u['length']}]"
    if key == "material.youngs_modulus":
        return f"{key} [{u['stress']}]"
    if key == "material.density":
        return f"{key} [{u['mass']}/{u['length']}^3]"
    return key


def _plot(rows: Sequence[SweepRow], key: str, name: str, label: str | None = None) -> Any:
    """The sweep's figure: the tracked mode families against the swept value, or, when
    the 1D beam comparison applies at some point, the in-plane modes beside the 1D
    frequencies and their difference (a gap at each point where it does not apply, or
    where fewer in-plane modes were found).
    """
    from fxcb.plots import _figure

    x = np.array([r.value for r in rows])
    plain = not any(r.beam_hz for r in rows)
    fig = _figure(figsize=(11.0 if not plain else 7.5, 4.5), layout="constrained")
    ax = fig.add_subplot(1, 1 if plain else 2, 1)
    bx = None if plain else fig.add_subplot(1, 2, 2, sharex=ax)
    curves = max(len(r.families) if plain else len(r.beam_hz) for r in rows)

    def at(r: SweepRow, i: int, j: int) -> float:
        """Family i's frequency, or in-plane mode i's (j = 0) / its 1D one (j = 1); NaN
        (a gap) where the row has none.
        """
        if plain:
            return r.families[i].hz if i < len(r.families) else np.nan
        return r.beam_hz[i][j] if i < len(r.beam_hz) else np.nan

    for i in range(min(N_REPORTED, curves)):
        f = np.array([at(r, i, 0) for r in rows])
        line, = ax.semilogy(x, f, marker="o",
                            label=f"{'family' if plain else 'in-plane mode'} {i + 1}")
        if bx is not None:
            fr = np.array([at(r, i, 1) for r in rows])
            ax.semilogy(x, fr, ls="--", marker="x", ms=4, color=line.get_color(), lw=1)
            bx.plot(x, 100 * (f / fr - 1), marker="o", color=line.get_color(),
                    label=f"in-plane mode {i + 1}")
    if bx is not None:
        ax.plot([], [], ls="--", marker="x", ms=4, color="k", lw=1,
                label="1D Euler–Bernoulli reference")
        if any(not r.beam_hz for r in rows):
            # where the comparison does not apply, the model's modes are still shown
            for i in range(min(N_REPORTED, max(len(r.families) for r in rows))):
                ax.semilogy(x, [r.families[i].hz if i < len(r.families) else np.nan
                                for r in rows], color="0.6", lw=0.8, marker=".",
                            zorder=1, label="mode families (every point)" if i == 0 else None)
        bx.axhline(0.0, color="0.6", lw=0.8)
        bx.set_xlabel(label or key)
        bx.set_ylabel("(f − f_1D) / f_1D  [%]")
        bx.set_title("difference to the embedded 1D beam")
        bx.grid(alpha=0.3)
        bx.legend(fontsize=8)
    ax.set_xlabel(label or key)
    ax.set_ylabel("frequency [Hz]")
    ax.set_title(f"{name}: sweep of {key}")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return fig
