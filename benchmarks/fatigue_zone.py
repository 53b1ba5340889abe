"""``fxcb fatigue`` on the whole body against ``--zone``: wall time of the command, the
nodes evaluated, and the agreement of the damage on the zone's nodes.

The model: the extended rod (examples/extended_rod3d.toml, P2 at its default size)
with stress shapes and two zones, a box of length 2 d around joint A
(x = 0.3048 m, ``--half-width`` d) and the boundary (``surface = true``); the history:
``--steps`` samples of the r modal coordinates, each a sum of four harmonics with
random phases (seeded).  Both commands run in one session of this script, one after
the other, so the ratio is measured on the same machine load (each time includes the
command's start-up and the reading of the model, most of a small zone's).  Writes
``results/benchmarks/fatigue_zone.json`` and prints a table.

    .venv/bin/python benchmarks/fatigue_zone.py [--steps 4000] [--half-width 0.01]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SN = """[sn]
unit = "MPa"
slope = 5.0
reference_stress = 100.0
reference_cycles = 2e6
"""


def _run(args: list[str]) -> tuple[float, dict]:
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "fxcb", "fatigue", *args, "--json"],
                         capture_output=True, text=True, check=True,
                         env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})
    return time.perf_counter() - t0, json.loads(out.stdout)


def main() -> None:
    import h5py

    from fxcb import modelio
    from fxcb import spec as S
    from fxcb.pipeline.component import build_component, to_body

    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--half-width", type=float, default=0.01)
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "benchmarks")
    a = ap.parse_args()
    data = tomllib.loads((ROOT / "examples" / "extended_rod3d.toml").read_text())
    data = S.with_overrides(data, {"output.stress": True, "output.xdmf": False})
    d = a.half_width
    data["zones"] = {"joint_A": {"box": {"min": [0.3048 - d, -1.0, -1.0],
                                         "max": [0.3048 + d, 1.0, 1.0]}},
                     "skin": {"surface": True}}
    t0 = time.perf_counter()
    body = to_body(build_component(S.parse(data)))
    build_s = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        tdir = Path(tmp)
        model = modelio.write(body, tdir / "rod.h5")
        r = body.stress_shapes.shape[2]
        rng = np.random.default_rng(0)
        t = np.linspace(0.0, 10.0, a.steps)
        q = np.zeros((a.steps, r))
        for j in range(r):
            for k in range(1, 5):
                q[:, j] += 1e-5 / k * np.sin(2 * np.pi * k * t + rng.uniform(0, 6.3))
        hist = tdir / "q.csv"
        np.savetxt(hist, np.column_stack([t, q]), delimiter=",")
        (tdir / "sn.toml").write_text(SN)
        common = [str(model), str(hist), "--sn", str(tdir / "sn.toml")]
        full_s, full = _run([*common, "--out", str(tdir / "full" / "d")])
        zone_s, zone = _run([*common, "--out", str(tdir / "zone" / "d"), "--zone", "joint_A"])
        with h5py.File(tdir / "full" / "d.h5") as f:
            d_full = f["field_000"][()]
        with h5py.File(tdir / "zone" / "d.h5") as f:
            d_zone = f["field_000"][()]
    nodes = body.zones["joint_A"]
    diff = float(np.max(np.abs(d_zone[nodes] - d_full[nodes])) / np.max(np.abs(d_full[nodes])))
    row = {"nodes": int(body.node_coordinates.shape[0]), "zone_nodes": int(nodes.size),
           "coordinates": int(r), "steps": a.steps, "build_s": build_s,
           "fatigue_full_s": full_s, "fatigue_zone_s": zone_s, "speedup": full_s / zone_s,
           "max_damage_full_on_zone": float(d_full[nodes].max()),
           "max_damage_zone": zone["zones"][0]["max_damage"],
           "relative_difference_on_zone": diff, "load_average": os.getloadavg()[0],
           "command": "python benchmarks/fatigue_zone.py " + " ".join(sys.argv[1:])}
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "fatigue_zone.json").write_text(json.dumps(row, indent=2) + "\n")
    print(f"| nodes | zone nodes | steps | full [s] | --zone [s] | ratio | max rel. diff |\n"
          f"|---:|---:|---:|---:|---:|---:|---:|\n"
          f"| {row['nodes']} | {row['zone_nodes']} | {a.steps} | {full_s:.2f} | {zone_s:.2f} "
          f"| {full_s / zone_s:.2f} | {diff:.1e} |")


if __name__ == "__main__":
    main()
