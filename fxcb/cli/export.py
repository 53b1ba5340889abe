"""``fxcb export``: write a reduced model in another program's format."""
from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

TARGETS = ("exudyn",)


def add_parser(sub: Any) -> None:
    """Register ``fxcb export``."""
    p = sub.add_parser(
        "export",
        help="export a reduced model for a multibody code (Exudyn)",
        description=(
            "Export a reduced-model file.  --to exudyn writes DIR/<stem>.exudyn.hdf5 (<stem>: the "
            "model file's name without .h5), the "
            "data of Exudyn's FEM.ObjectFFRFreducedOrderInterface (load it with "
            "cms.LoadFromFile and add it with cms.AddObjectFFRFreducedOrder), computed from "
            "the model's inertia invariants, and DIR/<stem>.exudyn.json with the interface "
            "surface nodes, the axes the reference conditions constrain and the output "
            "points' nearest mesh nodes."
        ),
    )
    p.add_argument("model", type=Path, metavar="MODEL.h5", help="reduced-model file")
    p.add_argument("--to", required=True, choices=TARGETS, help="target program")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="output directory (default: the model file's directory)")
    p.add_argument("--json", action="store_true", help="print the manifest on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """``fxcb export``: write the model file in another tool's format."""
    from fxcb import modelio
    from fxcb.modelio.exudyn import export

    body = modelio.load(args.model)
    out = args.out if args.out is not None else args.model.resolve().parent
    h5, js = export(body, out, stem=args.model.stem)
    if args.json:
        print(js.read_text())
        return 0
    meta = json.loads(js.read_text())
    print(f"{body.name}: {meta['modes']} modes, {meta['nodes']} nodes → Exudyn "
          "ObjectFFRFreducedOrder")
    for name, i in meta["interfaces"].items():
        print(f"  interface {name}: {len(i['mesh_nodes'])} surface nodes, constrained axes "
              f"{i['constrained_axes']} (x y z rx ry rz)")
    print(f"wrote {h5} and {js}")
    return 0
