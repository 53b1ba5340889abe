"""``fxcb static``: static load cases solved on the reduced model (and, with
``--check``, on the full FE model for comparison).

The load cases are the spec's ``[[load_cases]]`` or those of ``--loads FILE`` (a TOML
file of ``[[load_cases]]`` only; :mod:`fxcb.spec.loads`).  The spec is reduced as by
``fxcb reduce`` with its stress shapes (``output.stress`` on, so residual vectors on
unless the spec turns them off), then each case is solved on the reduced model
(:mod:`fxcb.pipeline.static`).  Outputs, one set (written to temporaries, then all
renamed): ``<stem>.xdmf`` + ``<stem>.h5`` (one step per case: ``displacement``,
``stress`` (3 × 3 tensor), ``von_mises``, ``strain``; with ``--check`` also the full
model's ``full_displacement``, ``full_stress``, ``full_von_mises``) and
``<stem>_maxima.csv`` (per case and face group or ``[zones.NAME]`` zone, one name
space: the largest von Mises stress and where,
the extreme principal stresses, the largest displacement).  ``<stem>`` defaults to
the spec's ``output.file`` stem with ``_static`` (results/conrod3d_static).
"""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from fxcb.arrays import FloatArray


def add_parser(sub: Any) -> None:
    """Register ``fxcb static``."""
    p = sub.add_parser(
        "static",
        help="static load cases (forces, pressures, gravity, rotation) on the reduced model",
        description=("Reduce the spec's component with its stress shapes, solve each load "
                     "case of [[load_cases]] (or of --loads FILE) on the reduced model and "
                     "write the displacement, stress and strain (XDMF for ParaView) and "
                     "the maxima per face group and zone (CSV, table on stdout, --json).  --check "
                     "solves the same loads on the full FE model and prints the relative "
                     "difference."),
    )
    p.add_argument("spec", type=Path, metavar="SPEC.toml", help="component spec")
    p.add_argument("--loads", type=Path, metavar="FILE",
                   help="a TOML file of [[load_cases]] (replaces the spec's)")
    p.add_argument("--out", type=Path, metavar="STEM",
                   help="output stem (default: <output.file stem>_static beside it)")
    p.add_argument("--check", action="store_true",
                   help="also solve on the full FE model and print the relative difference")
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    p.set_defaults(func=run)


def _cases(args: argparse.Namespace, spec: Any) -> tuple[Any, ...]:
    from fxcb.spec.loads import cases_of
    from fxcb.tomlread import error, read_toml

    if args.loads is not None:
        data = read_toml(args.loads, "load-case")
        extra = sorted(set(data) - {"load_cases"})
        if extra:
            raise error(extra[0], "unknown key (a load-case file holds [[load_cases]] only)",
                        str(args.loads))
        return cases_of(data, [i.name for i in spec.interfaces], spec.dim, str(args.loads))
    if not spec.load_cases:
        raise error("load_cases", "the spec has no [[load_cases]]; add them or give --loads "
                                  "FILE", spec.source)
    return tuple(spec.load_cases)


def _stem(args: argparse.Namespace, spec: Any) -> Path:
    if args.out is not None:
        out = Path(args.out)
        if out.suffix in (".xdmf", ".h5", ".csv"):
            out = out.with_suffix("")
        if not out.name or out.is_dir():
            raise ValueError(f"--out: {args.out}: give a file stem, not a directory")
        return out
    model = Path(spec.output.file)
    return model.with_name(model.stem + "_static")


def run(args: argparse.Namespace) -> int:
    """``fxcb static``: reduce, solve the load cases, write and report.

    Not split: its order is the command's guarantee: inputs checked, reduction, solves,
    every target checked before the first write; one function keeps that order visible.
    """
    from mpi4py import MPI

    from fxcb import spec as specmod
    from fxcb.cli.reduce import start_progress
    from fxcb.modelio.files import atomic_write_set, bytes_writer, strict_json
    from fxcb.modelio.xdmf import fields_members
    from fxcb.pipeline.body import pipeline_for
    from fxcb.pipeline.component import build_component
    from fxcb.pipeline.gather import node_fields, to_body
    from fxcb.pipeline.static import load_vector, solve_full, solve_reduced, static_spec

    comm = MPI.COMM_WORLD
    rank0 = comm.rank == 0
    spec = specmod.load(args.spec)
    if not pipeline_for(spec).has_elements:
        raise ValueError(f"geometry.kind: fxcb static needs a meshed part (a "
                         f"{spec.geometry.kind!r} model has no stress recovery)")
    if not spec.reference.supported:
        raise ValueError("reference.conditions: a static load case needs supports; a "
                         + ("mean-axis (free-free) model" if spec.reference.mean_axis else
                            "model without reference conditions") + " has none")
    cases = _cases(args, spec)
    spec = static_spec(spec, cases)
    stem = _stem(args, spec)
    progress = start_progress(stem, rank0)

    cm = build_component(spec, comm, progress=progress, prestress=False)
    progress("load cases")
    loads = [(c.name, load_vector(cm, c, str(args.loads or spec.source))) for c in cases]
    progress("static (reduced)")
    reduced = solve_reduced(cm, loads)
    full = []
    if args.check:
        progress("static (full FE model)")
        full = solve_full(cm, loads)
    diffs = [_difference(comm, r, f) for r, f in zip(reduced, full, strict=False)]
    progress("write")
    local: dict[str, FloatArray] = {}
    for j, sol in enumerate(reduced):
        local[f"u{j}"], local[f"s{j}"], local[f"e{j}"] = sol.displacement, sol.stress, sol.strain
    for j, sol in enumerate(full):
        local[f"fu{j}"], local[f"fs{j}"] = sol.displacement, sol.stress
    gathered = node_fields(cm, local)
    body = to_body(cm)
    if body is None or gathered is None:
        return 0
    from fxcb.durability.stress import von_mises
    from fxcb.pipeline.static import group_maxima

    steps = []
    table = []
    for j, case in enumerate(cases):
        fields = {"displacement": ("Vector", gathered[f"u{j}"]),
                  "stress": ("Tensor", gathered[f"s{j}"]),
                  "von_mises": ("Scalar", von_mises(gathered[f"s{j}"])),
                  "strain": ("Tensor", gathered[f"e{j}"])}
        if full:
            fields |= {"full_displacement": ("Vector", gathered[f"fu{j}"]),
                       "full_stress": ("Tensor", gathered[f"fs{j}"]),
                       "full_von_mises": ("Scalar", von_mises(gathered[f"fs{j}"]))}
        steps.append((case.name, fields))
        rows = group_maxima(gathered[f"s{j}"], gathered[f"u{j}"], body.node_coordinates,
                            {**body.surface_groups, **body.zones})
        table.append({"case": case.name, "groups": rows,
                      "check": diffs[j] if full else None})
    xdmf = stem.with_suffix(".xdmf")
    csv = stem.with_name(stem.name + "_maxima.csv")
    members = fields_members(body, steps, xdmf, title="static load cases")
    members.append((csv, bytes_writer(_csv(table).encode("utf-8"))))
    atomic_write_set(members)
    units = _units(spec)
    result = {"name": spec.name, "coordinates": int(cm.reduced.size),
              "residual_vectors": int(cm.completeness.residual_vectors)
              if cm.completeness is not None else 0,
              "units": units, "cases": table, "xdmf": str(xdmf), "maxima": str(csv)}
    if args.json:
        print(strict_json(result, "--json summary", indent=2))
        return 0
    print(_render(result))
    return 0


def _difference(comm: Any, red: Any, full: Any) -> dict[str, float]:
    """Max |x_reduced − x_full| / max |x_full| of the stress (Voigt components) and of
    the displacement, over the whole body (collective).
    """
    from mpi4py import MPI

    out = {}
    for key, a, b in (("stress", red.stress, full.stress),
                      ("displacement", red.displacement, full.displacement)):
        num = comm.allreduce(float(np.abs(a - b).max()) if a.size else 0.0, op=MPI.MAX)
        den = comm.allreduce(float(np.abs(b).max()) if b.size else 0.0, op=MPI.MAX)
        out[key] = num / den if den > 0 else 0.0
    return out


def _units(spec: Any) -> dict[str, str]:
    from fxcb.vocabulary import UNITS

    u = UNITS[spec.units.system]
    return {"stress": u["stress"], "length": u["length"]}


def _csv(table: list[dict[str, Any]]) -> str:
    lines = ["case,group,nodes,von_mises,x,y,z,max_principal,min_principal,displacement"]
    for case in table:
        for r in case["groups"]:
            at = (list(r["at"]) + [""] * 3)[:3]
            lines.append(",".join([case["case"], r["group"], str(r["nodes"]),
                                   f"{r['von_mises']:.9g}", *(f"{a:.9g}" if a != "" else ""
                                                              for a in at),
                                   f"{r['max_principal']:.9g}", f"{r['min_principal']:.9g}",
                                   f"{r['displacement']:.9g}"]))
    return "\n".join(lines) + "\n"


def _render(result: dict[str, Any]) -> str:
    s, length = result["units"]["stress"], result["units"]["length"]
    lines = [f"{result['name']}: {len(result['cases'])} static load case(s) on "
             f"{result['coordinates']} coordinates ({result['residual_vectors']} residual "
             "vectors)"]
    for case in result["cases"]:
        lines += ["", f"load case {case['case']}:",
                  f"| group | nodes | max von Mises [{s}] | at | max principal [{s}] | "
                  f"min principal [{s}] | max |u| [{length}] |",
                  "|:---|---:|---:|:---|---:|---:|---:|"]
        for r in case["groups"]:
            at = "(" + ", ".join(f"{c:.4g}" for c in r["at"]) + ")" if r["at"] else ""
            lines.append(f"| {r['group']} | {r['nodes']} | {r['von_mises']:.4g} | {at} | "
                         f"{r['max_principal']:.4g} | {r['min_principal']:.4g} | "
                         f"{r['displacement']:.4g} |")
        if case["check"] is not None:
            c = case["check"]
            lines.append(f"check against the full FE model: stress {c['stress']:.2e}, "
                         f"displacement {c['displacement']:.2e} (max difference / max value)")
    lines += ["", f"wrote {result['xdmf']} and {result['maxima']}"]
    return "\n".join(lines)
