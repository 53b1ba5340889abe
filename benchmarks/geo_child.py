"""The cost of meshing a part file in the confined gmsh child process.

For each example spec (a ``kind = "file"`` part), the mesh step in one run, repeated:

* ``in-process``: :func:`geometry.fromfile.mesh_here` in this process (read, size guard,
  mesh, write the ``.msh``: the child's own work, without a child);
* ``child``: :func:`geometry.confine.run` ("mesh") and reading its ``.msh`` back
  (:func:`geometry.confine.read_mesh`): what ``fxcb`` does;
* ``child start``: a child that reads nothing but a one-point ``.geo`` ("parameters"):
  the fixed cost of a child (interpreter, numpy and gmsh start-up, namespaces).

Prints the medians [s] and the overhead child − in-process; ``--save`` writes them as
JSON.  Run: ``OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/geo_child.py --save
results/benchmarks/geo_child.json``.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ("bar_geo.toml", "isection_conrod.toml")


def _case(name: str) -> tuple[Path, float, int, dict[str, float]]:
    spec = tomllib.loads((ROOT / "examples" / name).read_text())
    g = spec["geometry"]
    path = (ROOT / "examples" / g["path"]).resolve()
    return path, float(spec["mesh"]["size"]), int(spec["mesh"].get("order", 2)), \
        {f"Parameters/{k}": float(v) for k, v in g.get("parameters", {}).items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--save", type=Path)
    args = ap.parse_args()

    from geometry.confine import LAST, read_mesh, run
    from geometry.fromfile import mesh_here
    from geometry.parameters import onelab_values
    from geometry.session import ensure_session

    ensure_session()
    out: dict[str, object] = {"load_average": os.getloadavg(), "repeat": args.repeat}
    with tempfile.TemporaryDirectory() as tmp:
        point = Path(tmp) / "point.geo"
        point.write_text("Point(1) = {0, 0, 0};\n")
        start = []
        for _ in range(args.repeat):
            t = time.perf_counter()
            run("parameters", point, False, values={})
            start.append(time.perf_counter() - t)
        out["child_start_s"] = statistics.median(start)
        out["confinement"] = LAST[0].__dict__ if LAST else None
        print(f"child start (one-point .geo): {out['child_start_s']:.3f} s; "
              f"confinement {out['confinement']}")
        for name in EXAMPLES:
            path, size, order, values = _case(name)
            here, child = [], []
            for _ in range(args.repeat):
                t = time.perf_counter()
                with onelab_values(path, values):
                    mesh_here(path, Path(tmp) / "m.msh", values, size, order, 1.0)
                here.append(time.perf_counter() - t)
                t = time.perf_counter()
                result, data = run("mesh", path, False, values=values, mesh_size=size,
                                   order=order, scale=1.0)
                assert data is not None
                read_mesh(path, data)
                child.append(time.perf_counter() - t)
            row = {"in_process_s": statistics.median(here), "child_s": statistics.median(child),
                   "mesh_size": size, "order": order}
            row["overhead_s"] = row["child_s"] - row["in_process_s"]
            row["ratio"] = row["child_s"] / row["in_process_s"]
            out[name] = row
            print(f"{name}: in-process {row['in_process_s']:.3f} s, child "
                  f"{row['child_s']:.3f} s, overhead {row['overhead_s']:+.3f} s "
                  f"(x{row['ratio']:.2f})")
    print(f"load average {out['load_average']}")
    if args.save:
        args.save.parent.mkdir(parents=True, exist_ok=True)
        args.save.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
