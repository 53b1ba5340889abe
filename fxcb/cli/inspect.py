"""``fxcb inspect``: the physical groups, faces (by shape) and volumes of a geometry or
mesh file, so that interfaces can be chosen without writing a gmsh script.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from fxcb.vocabulary import UNIT_SYSTEMS, UNITS


def add_parser(sub: Any) -> None:
    """Register ``fxcb inspect`` on the sub-command parser ``sub``."""
    p = sub.add_parser(
        "inspect",
        help="list the groups, faces and volumes of a .step/.stp, .geo or .msh file",
        description=(
            "Read a geometry or mesh file as 'geometry.kind = \"file\"' would and print "
            "its physical groups (dimension, tag, entity count), every face (curve in 2D) "
            "with its type, area (length), centre and, for cylinders (circles), radius "
            "and axis, and every volume (surface in 2D) with its measure and centre of "
            "mass.  For a .geo, also its DefineConstant parameters.  Lengths are in the "
            "length unit of --units (metres for SI, the default; millimetres for "
            "mm-t-s), the unit the spec's shape queries are written in: a STEP file is "
            "converted to it, a .geo or .msh (unitless) is read as it stands.  The text "
            "names the unit in its first line, the JSON in \"unit\" and \"units\".  "
            "A .geo is a gmsh program: gmsh reads it in a confined child process, and a "
            ".geo that uses more than the geometry subset of the language (System, "
            "file output, Include or Merge of other files, ...) is refused unless "
            "--trust-geo-code."
        ),
    )
    p.add_argument("path", type=Path, metavar="PATH", help="a .step/.stp, .geo or .msh file")
    p.add_argument("--json", action="store_true", help="print the report as JSON on stdout")
    p.add_argument("--units", choices=UNIT_SYSTEMS, default=UNIT_SYSTEMS[0],
                   help="the spec's unit system, whose length unit the report is in "
                        f"(default {UNIT_SYSTEMS[0]})")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="a .geo parameter value (DefineConstant), repeatable")
    p.add_argument("--trust-geo-code", action="store_true",
                   help="trust a .geo as the spec key geometry.trust_geo_code = true does: "
                        "the file is then run as a program outside the confinement, with "
                        "your rights (System commands run, files are read and written "
                        "where you can, the network is reachable; only the time and "
                        "memory limits remain); Exit and Abort are refused even so")
    p.set_defaults(func=run)


def _parse_set(items: list[str]) -> dict[str, float]:
    out: dict[str, float] = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip().removeprefix("geometry.parameters.")
        if not sep or not key:
            raise ValueError(f"--set {item!r}: expected KEY=VALUE")
        try:
            out[key] = float(value)
        except ValueError:
            raise ValueError(f"--set {key}: {value!r} is not a number") from None
    return out


def run(args: argparse.Namespace) -> int:
    """Print the report of ``args.path`` (text or ``--json``); returns the exit code."""
    from geometry.filecheck import TRUST_HINT, check_file
    from geometry.inspect import format_report, inspect_file

    if args.path.is_file() and args.path.suffix.lower() != ".geo":
        check_file(args.path)     # the size and header checks that reduce makes
    try:
        report = inspect_file(args.path, _parse_set(args.set), UNITS[args.units]["length"],
                              trust=args.trust_geo_code)
    except ValueError as exc:     # no spec here: name the option that trusts the file
        text = str(exc)
        if TRUST_HINT not in text:
            raise
        raise ValueError(text.replace(TRUST_HINT, "pass --trust-geo-code to run it")) from None
    if args.json:
        print(json.dumps({"units": args.units, **report.as_dict()}, indent=1,
                         allow_nan=False))
    else:
        print(format_report(report))
    return 0
