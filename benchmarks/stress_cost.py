"""What stress shapes (and the static-completeness stage) cost in a reduction, and in
the model file.

fxcb's pipeline on the 3D connecting rod (examples/conrod3d.toml, improved-cb-2,
``--size`` sets mesh.size; 0.0031 m gives ~100k DOFs), with ``output.stress = true``:
the stage times (``timings_s``), the share of the ``stress`` stage in the reduction
(stages mesh … outputs: without writing files and without the optional prestress
stage), and the size of the model file written without its stress and strain shapes,
with the stress shapes only, and with both (the same body; the strain shapes are
C⁻¹σ_j, formed when the body is gathered, not in the stage).

    .venv/bin/python benchmarks/stress_cost.py --size 0.0031 [--out results/benchmarks]
    .venv/bin/python benchmarks/stress_cost.py --size 0.0031 --residual-vectors
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=float, default=0.0031, help="mesh.size [m]")
    ap.add_argument("--modes", type=int, default=12)
    ap.add_argument("--residual-vectors", action="store_true")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "benchmarks")
    args = ap.parse_args()

    from fxcb import modelio
    from fxcb import spec as S
    from fxcb.pipeline.component import build_component, to_body

    data = tomllib.loads((ROOT / "examples" / "conrod3d.toml").read_text())
    data = S.with_overrides(data, {"mesh.size": args.size, "reduction.modes": args.modes,
                                   "output.stress": True,
                                   "reduction.residual_vectors": args.residual_vectors})
    t0 = time.perf_counter()
    cm = build_component(S.parse(data), prestress=False)
    wall = time.perf_counter() - t0
    t = dict(cm.timings_s)
    top = ("mesh", "assemble", "interfaces", "reduce", "residual", "outputs")
    reduction = sum(t.get(k, 0.0) for k in top)
    body = to_body(cm)
    with tempfile.TemporaryDirectory() as tmp:
        with_both = modelio.write(body, Path(tmp) / "with.h5").stat().st_size
        stress_only = dataclasses.replace(body, strain_shapes=None, strain_components=(),
                                          material={})
        with_s = modelio.write(stress_only, Path(tmp) / "stress.h5").stat().st_size
        bare = dataclasses.replace(stress_only, stress_shapes=None, stress_components=())
        without = modelio.write(bare, Path(tmp) / "without.h5").stat().st_size
    out = {"dofs": cm.full_dofs, "nodes": int(body.node_coordinates.shape[0]),
           "coordinates": cm.reduced.size, "mesh_size_m": args.size,
           "residual_vectors": args.residual_vectors, "timings_s": t,
           "reduction_s": reduction, "stress_s": t["stress"],
           "stress_share": t["stress"] / reduction,
           "residual_share": t.get("residual", 0.0) / reduction, "wall_s": wall,
           "file_bytes_with_stress": with_s, "file_bytes_without_stress": without,
           "file_bytes_with_stress_and_strain": with_both}
    print(json.dumps(out, indent=1))
    res = t.get("residual", 0.0)
    print(f"{cm.full_dofs} DOFs, {cm.reduced.size} coordinates: reduction {reduction:.1f} s, "
          f"stress shapes {t['stress']:.1f} s (+{t['stress'] / reduction:.0%}), static "
          f"completeness {res:.1f} s (+{res / reduction:.0%}); model file "
          f"{without / 1e6:.1f} MB -> {with_s / 1e6:.1f} MB with stress shapes "
          f"(x{with_s / without:.2f}) -> {with_both / 1e6:.1f} MB with stress and strain "
          f"shapes (x{with_both / without:.2f})")
    args.out.mkdir(parents=True, exist_ok=True)
    name = "stress_cost_rv.json" if args.residual_vectors else "stress_cost.json"
    (args.out / name).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
