"""``fxcb fatigue``: Palmgren–Miner damage per node from stress shapes and a modal history.

Inputs:

* MODEL.h5: a reduced-model file with stress shapes (``output.stress = true``);
* HISTORY: the generalized-coordinate history q(t), either a CSV file — an optional
  header line, then one row per time step: the time [s] and the r coordinates in the
  model's order (``coordinate_labels``), comma-separated — or an HDF5 file with a
  dataset ``q`` (n_steps × r; ``--dataset`` names another) and optionally ``time``;
* SN.toml: an ``[sn]`` table (:func:`fxcb.durability.sn.from_table`: unit, measure,
  slope, reference point, knee, endurance limit, mean-stress correction), optionally
  ``[fatigue]`` with ``quantity`` (scalar stress counted, default abs-max principal),
  ``residue`` ("repeat": the history is one block of a repeated load; "half") and
  ``hot_spots`` (rows of the table, default 10).

σ(t) = Σ_j q_j(t) σ_j is formed node block by node block (bounded memory), reduced to
the scalar, rainflow-counted (fatpack) and summed with Miner's rule
(:func:`fxcb.durability.fatigue.modal_damage`).  Outputs beside ``--out`` (default
``<model stem>_damage``): ``.xdmf``/``.h5`` (nodal fields ``damage``, ``peak_stress``,
``cycles``), ``.png`` (the damage field, log scale) and ``_hotspots.csv``; each written
atomically after every input has been read and checked.

``--zone NAME`` (repeatable; the zones of the model's spec, ``[zones.NAME]``, stored in
the model file) evaluates only the nodes of the zones (their union): the damage at
those nodes is the same as without ``--zone`` (each node's history is counted alone),
the fields are NaN at the other nodes, the maximum damage, its node and position are
printed per zone, and the hot-spot table gives the ``hot_spots`` worst nodes of each
zone (a last column ``zone``).
"""
from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fxcb.arrays import FloatArray, IndexArray


def add_parser(sub: Any) -> None:
    """Register ``fxcb fatigue``."""
    p = sub.add_parser(
        "fatigue",
        help="fatigue damage per node from a model's stress shapes and a modal history",
        description=("Rainflow counting and Palmgren-Miner damage per node of "
                     "sigma(t) = sum_j q_j(t) sigma_j: the stress shapes of MODEL.h5, the "
                     "history q(t) of HISTORY (CSV: time, q_1 ... q_r per row; or HDF5 "
                     "dataset 'q'), the S-N curve of SN.toml ([sn])."),
    )
    p.add_argument("model", type=Path, metavar="MODEL.h5")
    p.add_argument("history", type=Path, metavar="HISTORY")
    p.add_argument("--sn", type=Path, required=True, metavar="SN.toml",
                   help="S-N curve and counting options ([sn], optional [fatigue])")
    p.add_argument("--dataset", default="q", help="HDF5 dataset of q (default: q)")
    p.add_argument("--out", type=Path, metavar="STEM",
                   help="output stem (default: <model stem>_damage beside the model)")
    p.add_argument("--zone", action="append", default=[], metavar="NAME",
                   help="limit the damage evaluation and outputs to the nodes of the "
                        "model's zone NAME ([zones.NAME] of its spec); repeatable: the "
                        "union is evaluated, maxima and hot spots are given per zone")
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    p.set_defaults(func=run)


def zone_nodes(body: Any, names: list[str], model: Path) -> tuple[IndexArray | None,
                                                                    dict[str, IndexArray]]:
    """(the sorted union of the nodes of the zones ``names`` (None: no zone given, all
    nodes), name → its nodes), each zone once in the order given.

    Raises:
        ValueError: one line naming an unknown zone and listing the model's zones.
    """
    if not names:
        return None, {}
    zones: dict[str, IndexArray] = {}
    for name in names:
        if name not in body.zones:
            have = ", ".join(sorted(body.zones)) or "none (its spec has no [zones])"
            raise ValueError(f"--zone: {model}: no zone {name!r} (the model's zones: {have})")
        zones[name] = np.asarray(body.zones[name], dtype=np.int64)
    return np.unique(np.concatenate(list(zones.values()))), zones


@dataclass(frozen=True)
class Options:
    """The counting options of ``[fatigue]``."""

    quantity: str
    residue: str
    hot_spots: int


def read_sn(path: Path) -> tuple[Any, str, Options]:
    """(curve, correction, options) from an S-N TOML file (errors name key and file)."""
    from fxcb.durability.fatigue import RESIDUES
    from fxcb.durability.sn import from_table
    from fxcb.durability.stress import DEFAULT_QUANTITY, QUANTITIES
    from fxcb.tomlread import Table, read_toml

    top = Table(read_toml(path, "S-N curve"), "", str(path))
    if not top.has("sn"):
        raise top.fail("sn", "required: the S-N curve table [sn]")
    curve, correction = from_table(top.table("sn"))
    fat = top.table("fatigue")
    opts = Options(quantity=fat.string("quantity", DEFAULT_QUANTITY, QUANTITIES),
                   residue=fat.string("residue", "repeat", RESIDUES),
                   hot_spots=fat.integer("hot_spots", 10, minimum=1))
    fat.finish()
    top.finish()
    return curve, correction, opts


BYTES_PER_VALUE = 8
"""Memory per history value once read (float64) [bytes]."""


def _history_budget(path: Path, values: float) -> None:
    """Refuse a history of ``values`` numbers that this machine cannot hold (before it
    is read), naming the file.
    """
    from fxcb.budget import ENV, memory_bytes

    need = values * BYTES_PER_VALUE * 4          # the array, its copies while forming σ
    have = memory_bytes()
    if not need <= have:
        raise ValueError(f"{path}: a history of {values:.3g} values needs about "
                         f"{need / 1e9:.3g} GB or more, beyond this machine's "
                         f"{have / 1e9:.3g} GB (set {ENV} on a bigger machine)")


def _h5_dataset(f: Any, path: Path, name: str) -> Any:
    import h5py

    if name not in f:
        raise ValueError(f"{path}: no dataset {name!r} (have {', '.join(sorted(f)) or 'none'})")
    ds = f[name]
    if not isinstance(ds, h5py.Dataset):
        raise ValueError(f"{path}: {name!r} is a group, not a dataset of numbers")
    if ds.dtype.kind == "c":
        raise ValueError(f"{path}: dataset {name!r} is complex; a history is real")
    if ds.dtype.kind not in "fiu":
        raise ValueError(f"{path}: dataset {name!r} holds {ds.dtype} values, not numbers")
    _history_budget(path, float(np.prod(ds.shape, dtype=float)))
    return ds


def read_history(path: Path, r: int, dataset: str = "q") -> tuple[FloatArray, FloatArray]:
    """(time (n,), q (n, r)) from a CSV or HDF5 history (module docstring).

    A CSV may start with a UTF-8 byte-order mark; its first row is a header only when
    every cell of it is non-numeric text.  Every other row must parse.

    Raises:
        ValueError: naming the file (and line) of a malformed or oversized history.
    """
    if not path.is_file():
        raise ValueError(f"{path}: no such history file")
    if path.suffix in (".h5", ".hdf5"):
        import h5py

        try:
            with h5py.File(path, "r") as f:
                ds = _h5_dataset(f, path, dataset)
                q = np.asarray(ds[()], dtype=float)
                if "time" in f:
                    t = np.asarray(_h5_dataset(f, path, "time")[()], float)
                else:
                    t = np.arange(len(q), dtype=float)
        except OSError as exc:
            raise ValueError(f"{path}: not a readable HDF5 file ({exc})") from None
        if q.ndim == 1 and r == 1:
            q = q[:, None]
        if q.ndim != 2 or q.shape[1] != r:
            raise ValueError(f"{path}: dataset {dataset!r} has shape {q.shape}; the model has "
                             f"{r} coordinates (expected n_steps × {r})")
    else:
        # each row holds r + 1 numbers of at least 2 bytes ("0,"): a size guard first
        _history_budget(path, path.stat().st_size / 2.0)
        try:
            lines = path.read_text(encoding="utf-8-sig").splitlines()   # Excel's BOM
        except (OSError, UnicodeDecodeError) as exc:
            raise ValueError(f"{path}: cannot read the history ({exc})") from None
        rows = [(number, ln) for number, ln in enumerate(lines, start=1)
                if ln.strip() and not ln.lstrip().startswith("#")]
        if rows and _header(rows[0][1]):
            rows = rows[1:]                                 # header line
        data = []
        for number, ln in rows:
            cells = ln.split(",")
            if len(cells) != r + 1:
                raise ValueError(f"{path}: line {number} has {len(cells)} columns; expected "
                                 f"{r + 1} (time, then the model's {r} coordinates)")
            try:
                data.append([float(c) for c in cells])
            except ValueError:
                bad = next(c for c in cells if not _is_number(c))
                raise ValueError(f"{path}: line {number}: {bad.strip()[:40]!r} is not a "
                                 "number") from None
        if not data:
            raise ValueError(f"{path}: no data rows")
        arr = np.asarray(data)
        t, q = arr[:, 0], arr[:, 1:]
    if q.shape[0] < 2:
        raise ValueError(f"{path}: a history needs at least two time steps")
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(t))):
        raise ValueError(f"{path}: the history holds non-finite values")
    if t.shape != (q.shape[0],) or np.any(np.diff(t) <= 0):
        raise ValueError(f"{path}: the times must increase strictly, one per step")
    return t, q


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _header(line: str) -> bool:
    """A header row: every cell is non-empty text, not a number and not starting like
    one (``time,q_1``; not ``0.0;1e-3``, a row in another delimiter).
    """
    cells = [c.strip() for c in line.split(",")]
    return all(c and not _is_number(c) and c[0] not in "0123456789+-." for c in cells)


def run(args: argparse.Namespace) -> int:
    """``fxcb fatigue``: read and check everything, compute, then write.

    Not split: its order is the command's guarantee: every input read and checked, then
    the computation, then every target checked before the first write; one function
    keeps that order visible.
    """
    from mpi4py import MPI

    from fxcb import modelio
    from fxcb.durability.fatigue import modal_damage
    from fxcb.errors import NumericalFailure

    if MPI.COMM_WORLD.size > 1:
        raise ValueError("fxcb fatigue runs on one process: run it without mpirun")
    from fxcb.modelio.files import atomic_write_set, figure_writer, text_writer
    from fxcb.modelio.xdmf import node_fields_members

    try:
        body = modelio.load(args.model)
    except FileNotFoundError as exc:
        raise ValueError(str(exc)) from None
    if body.stress_shapes is None:
        raise ValueError(f"{args.model}: the model holds no stress shapes (reduce it with "
                         "output.stress = true)")
    nodes, zones = zone_nodes(body, list(args.zone), args.model)
    curve, correction, opts = read_sn(args.sn)
    r = body.stress_shapes.shape[2]
    t, q = read_history(args.history, r, args.dataset)
    stem = args.out if args.out else args.model.with_name(args.model.stem + "_damage")
    if stem.suffix in (".h5", ".xdmf", ".png"):
        stem = stem.with_suffix("")
    unit = body.stress_unit
    # |σ| ≤ Σ_j max|q_j| max|σ_j|: beyond ~1e150 the principal stresses' squares overflow
    bound = float(np.sum(np.max(np.abs(q), axis=0)
                         * np.max(np.abs(body.stress_shapes), axis=(0, 1))))
    if not bound < 1e150:
        raise ValueError(f"{args.history}: the stresses of this history are not finite "
                         f"(|σ| up to {bound:.3g} {unit}); nothing written")
    res = modal_damage(body.stress_shapes, q, curve, unit, quantity=opts.quantity,
                       correction=correction, residue=opts.residue, nodes=nodes)
    if not (np.all(np.isfinite(res.peak)) and not np.any(np.isnan(res.damage))):
        raise NumericalFailure(f"fatigue: {args.history}: non-finite stress or damage; "
                               "nothing written")
    xyz = body.node_coordinates
    # the fields on every node of the mesh: NaN where no damage was evaluated (--zone)
    full = {k: np.full(xyz.shape[0], np.nan) for k in ("damage", "peak_stress", "cycles")}
    for k, v in (("damage", res.damage), ("peak_stress", res.peak), ("cycles", res.cycles)):
        full[k][res.nodes] = v
    groups = zones or {"": res.nodes}
    rows = [{"rank": k + 1, "node": int(n), "position": xyz[n].tolist(),
             "damage": _damage(full["damage"][n]), "peak_stress": float(full["peak_stress"][n]),
             "cycles": float(full["cycles"][n]), **({"zone": name} if zones else {})}
            for name, idx in groups.items()
            for k, n in enumerate(_worst(full["damage"], idx, opts.hot_spots))]
    per_zone = [{"zone": name, "nodes": int(idx.size),
                 "max_damage": _damage(full["damage"][n]), "node": int(n),
                 "position": xyz[n].tolist()}
                for name, idx in zones.items() for n in _worst(full["damage"], idx, 1)]
    members = node_fields_members(body, full if zones else
                                  {"damage": res.damage, "peak_stress": res.peak,
                                   "cycles": res.cycles},
                                  stem.with_suffix(".xdmf"), title="fatigue damage")
    xdmf = members[1][0]
    png = stem.with_suffix(".png")
    fig = _plot(body, res.damage, res.nodes, res.hot_spots(3), curve, correction,
                opts.quantity)
    table = stem.with_name(stem.name + "_hotspots.csv")
    coord = ",".join("xyz"[: xyz.shape[1]])
    lines = [f"rank,node,{coord},damage,peak_stress_{unit},cycles" + (",zone" if zones else "")]
    lines += [f"{h['rank']},{h['node']},{','.join(f'{v:.6g}' for v in h['position'])},"
              f"{_text(h['damage'], '.6e')},{h['peak_stress']:.6g},{h['cycles']:g}"
              + (f",{h['zone']}" if zones else "")
              for h in rows]
    # the four files are one set: all of the new ones, or the old ones untouched
    atomic_write_set([*members, (png, figure_writer(fig, 110)),
                      (table, text_writer("\n".join(lines) + "\n"))])
    summary = {"model": str(args.model), "history": str(args.history), "steps": int(q.shape[0]),
               "duration_s": float(t[-1] - t[0]), "quantity": opts.quantity,
               "correction": correction, "residue": opts.residue, "stress_unit": unit,
               "max_damage": _damage(res.damage.max()) if res.damage.size else 0.0,
               "failed_nodes": int(np.count_nonzero(np.isinf(res.damage))),
               "evaluated_nodes": int(res.nodes.size), "zones": per_zone,
               "hot_spots": rows, "xdmf": str(xdmf), "png": str(png), "table": str(table)}
    if args.json:
        print(json.dumps(summary, indent=2, allow_nan=False))
        return 0
    print(f"{body.name}: {q.shape[0]} steps over {summary['duration_s']:.4g} s, "
          f"{opts.quantity}, mean-stress correction {correction}")
    if zones:
        print(f"\n{res.nodes.size} of {xyz.shape[0]} nodes evaluated (zones "
              f"{', '.join(zones)})\n\n| zone | nodes | max damage | node | position |"
              "\n|:---|---:|---:|---:|---|")
        for z in per_zone:
            pos = ", ".join(f"{v:.4g}" for v in z["position"])
            print(f"| {z['zone']} | {z['nodes']} | {_text(z['max_damage'], '.3e')} | "
                  f"{z['node']} | ({pos}) |")
    zcol, zsep = ("| zone ", "|:---") if zones else ("", "")
    print(f"\n{zcol}| rank | node | position | damage | peak [{unit}] | cycles |\n"
          f"{zsep}|---:|---:|---|---:|---:|---:|")
    for h in rows:
        pos = ", ".join(f"{v:.4g}" for v in h["position"])
        print((f"| {h['zone']} " if zones else "") +
              f"| {h['rank']} | {h['node']} | ({pos}) | {_text(h['damage'], '.3e')} | "
              f"{h['peak_stress']:.4g} | {h['cycles']:g} |")
    if summary["failed_nodes"]:
        print(f"\n{summary['failed_nodes']} node(s) fail in one cycle (damage inf: a mean "
              "stress at or beyond the ultimate strength)")
    print(f"\nwrote {xdmf}, {png} and {table}")
    return 0


def _worst(damage: FloatArray, nodes: IndexArray, count: int) -> IndexArray:
    """The ``count`` most damaged of ``nodes`` (indices into ``damage``), worst first
    (ties: the lower node first).
    """
    idx = np.asarray(nodes, dtype=np.int64)
    return idx[np.argsort(-damage[idx], kind="stable")][:count]


def _damage(d: float) -> float | str:
    """A damage for JSON: the number, or the string "inf" (failure in one cycle)."""
    return float(d) if np.isfinite(d) else "inf"


def _text(d: float | str, fmt: str) -> str:
    return d if isinstance(d, str) else format(d, fmt)


def _plot(body: Any, damage: FloatArray, nodes: IndexArray, order: IndexArray, curve: Any,
          correction: str, quantity: str) -> Any:
    """The damage at the evaluated ``nodes`` (``damage`` their rows; ``order`` the rows
    of the hot spots marked), log scale, on the x-y plane.
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 3.8))
    ax = fig.add_subplot(1, 1, 1)
    xyz = body.node_coordinates[np.asarray(nodes, dtype=np.int64)]
    d = np.asarray(damage, float)
    failed = np.isinf(d)                          # failure in one cycle: drawn apart
    finite = d[~failed]
    top = float(finite.max()) if finite.size and finite.max() > 0 else 1.0
    logd = np.log10(np.maximum(np.where(failed, top, d), top * 1e-6))   # six decades
    sel = np.argsort(logd)                      # most damaged drawn last (on top)
    sc = ax.scatter(xyz[sel, 0], xyz[sel, 1], c=logd[sel], s=4, cmap="inferno",
                    linewidths=0)
    if failed.any():
        ax.scatter(xyz[failed, 0], xyz[failed, 1], s=14, marker="x", color="tab:red",
                   label="failure in one cycle (damage inf)")
    ax.scatter(xyz[order[:3], 0], xyz[order[:3], 1], s=60, facecolors="none",
               edgecolors="tab:cyan", label="hot spots (top 3)")
    ax.set_aspect("equal")
    ax.set_xlabel(f"x [{body.units.get('length', 'm')}]")
    ax.set_ylabel(f"y [{body.units.get('length', 'm')}]")
    ax.set_title(f"{body.name}: Miner damage per node ({quantity}, {correction}; "
                 f"m = {curve.slope:g})", fontsize=9)
    ax.legend(loc="upper right", fontsize=8)
    fig.colorbar(sc, ax=ax, label="log10 damage (6 decades)")
    fig.tight_layout()
    return fig
