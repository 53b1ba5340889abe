"""``fxcb export``: write a reduced model in another program's format."""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def add_parser(sub: Any) -> None:
    """Register ``fxcb export`` with the targets of :data:`fxcb.modelio.exporters.EXPORTERS`."""
    from fxcb.modelio.exporters import EXPORTERS

    p = sub.add_parser(
        "export",
        help="export a reduced model for a multibody code (Exudyn)",
        description=(
            "Export a reduced-model file (<stem>: the model file's name without .h5).  "
            + "  ".join(f"--to {e.name} writes {e.doc}." for e in EXPORTERS.values())
        ),
    )
    p.add_argument("model", type=Path, metavar="MODEL.h5", help="reduced-model file")
    p.add_argument("--to", required=True, choices=tuple(EXPORTERS), help="target program")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="output directory (default: the model file's directory)")
    p.add_argument("--json", action="store_true", help="print the manifest on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """``fxcb export``: write the model file in another tool's format."""
    from fxcb import modelio
    from fxcb.modelio.exporters import EXPORTERS

    exporter = EXPORTERS[args.to]
    body = modelio.load(args.model)
    out = args.out if args.out is not None else args.model.resolve().parent
    files = exporter.write(body, out, args.model.stem)
    if args.json:
        print(exporter.manifest(files))
        return 0
    for line in exporter.report(body, files):
        print(line)
    return 0
