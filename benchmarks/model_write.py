"""Size and write time of the model file under its HDF5 filters and stress precision.

fxcb's pipeline on the 3D connecting rod with stress shapes
(examples/conrod3d_stress.toml; ``--size`` sets mesh.size, the spec's 0.004 m by
default), reduced once; the same body is then written to bytes (the model file's
``to_bytes``, what ``fxcb reduce`` writes) under each variant, best of ``--repeat``
writes each:

- ``before``: gzip without the shuffle filter, float64 stress and strain shapes (the
  writer before the filters were selectable);
- ``gzip+shuffle``: the default writer (``Filters()``), float64;
- ``lzf+shuffle``: h5py's LZF filter, float64;
- ``gzip+shuffle f32`` / ``lzf+shuffle f32``: with ``output.stress_precision = "float32"``;
- ``xdmf before`` / ``xdmf gzip+shuffle``: the ParaView pair (``<model>_modes.xdmf`` +
  ``.h5``: per mode the shape, stress and strain tensors and von Mises), its fields
  uncompressed (the writer before) and with the default filters; time = building it in
  memory, fields computed included;
- ``xdmf by reference``: what ``fxcb reduce`` writes now — the .xdmf points into the
  model file for the mesh and the modes (HyperSlabs of /modes/node_basis) and the .h5
  holds only the stress/strain tensors and von Mises (uncompressed); bytes of the
  .xdmf + .h5 (the model file, written anyway, not counted).

Printed and written to ``--out``/model_write.json: DOFs, per variant the bytes, the
write time and the ratios to ``before`` (resp. ``xdmf before``; one run, the same process).

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/model_write.py [--size 0.004]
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
    ap.add_argument("--size", type=float, default=None, help="mesh.size [m] (spec's default)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "benchmarks")
    args = ap.parse_args()

    from fxcb import spec as S
    from fxcb.modelio.files import atomic_write_set
    from fxcb.modelio.hdf5 import Filters, to_bytes
    from fxcb.modelio.xdmf import modes_members
    from fxcb.pipeline.component import build_component, to_body

    data = tomllib.loads((ROOT / "examples" / "conrod3d_stress.toml").read_text())
    if args.size is not None:
        data = S.with_overrides(data, {"mesh.size": args.size})
    data = S.with_overrides(data, {"output.xdmf": False})
    cm = build_component(S.parse(data), prestress=False)
    b64 = to_body(cm)
    out32 = dataclasses.replace(cm.spec.output, stress_precision="float32")
    b32 = to_body(dataclasses.replace(cm, spec=dataclasses.replace(cm.spec, output=out32)))
    dofs = int(b64.node_coordinates.shape[0] * 3)
    variants = [("before", b64, Filters(shuffle=False)),
                ("gzip+shuffle", b64, Filters()),
                ("lzf+shuffle", b64, Filters(compression="lzf")),
                ("gzip+shuffle f32", b32, Filters()),
                ("lzf+shuffle f32", b32, Filters(compression="lzf"))]
    rows = []
    for name, body, filters in variants:
        best, size = float("inf"), 0
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            size = len(to_bytes(body, filters))
            best = min(best, time.perf_counter() - t0)
        rows.append({"variant": name, "bytes": size, "write_s": best})
    with tempfile.TemporaryDirectory() as tmp:
        for name, filters in (("xdmf before", Filters(compression=None)),
                              ("xdmf gzip+shuffle", Filters())):
            best, size = float("inf"), 0
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                members = modes_members(b64, Path(tmp) / "m_modes.xdmf", filters)
                best = min(best, time.perf_counter() - t0)
                size = sum(p.stat().st_size for p in atomic_write_set(members))
            rows.append({"variant": name, "bytes": size, "write_s": best})
        model = Path(tmp) / "m.h5"
        model.write_bytes(to_bytes(b64))
        best, size = float("inf"), 0
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            members = modes_members(b64, Path(tmp) / "r_modes.xdmf", model=model)
            best = min(best, time.perf_counter() - t0)
            size = sum(p.stat().st_size for p in atomic_write_set(members))
        rows.append({"variant": "xdmf by reference", "bytes": size, "write_s": best})
    base = rows[0]
    for r in rows:
        ref = rows[5] if r["variant"].startswith("xdmf") else base
        r["size_ratio"] = r["bytes"] / ref["bytes"]
        r["time_ratio"] = r["write_s"] / ref["write_s"]
    result = {"spec": "examples/conrod3d_stress.toml", "mesh_size": args.size or
              data["mesh"]["size"], "dofs": dofs, "modes": int(b64.stiffness.shape[0]),
              "repeat": args.repeat, "variants": rows}
    print(f"conrod3d_stress: {dofs} DOFs, {result['modes']} coordinates "
          f"(mesh.size {result['mesh_size']} m), best of {args.repeat} writes")
    print(f"{'variant':18s} {'MB':>8s} {'write s':>8s} {'size/before':>12s} {'time/before':>12s}")
    for r in rows:
        print(f"{r['variant']:18s} {r['bytes'] / 1e6:8.2f} {r['write_s']:8.2f} "
              f"{r['size_ratio']:12.3f} {r['time_ratio']:12.3f}")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "model_write.json").write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
