"""K_t of a strip in tension with a central hole, converging under ``[[mesh.refine]]``.

The part is ``examples/parts/plate_hole.geo`` (W = 50 mm, d = 25 mm, d/W = 0.5, L = 8 W,
plane stress), loaded as ``examples/plate_hole.toml`` says: the left end clamped, a
force F on the rigidly coupled right end.  Each level runs ``fxcb static --json`` with
``mesh.size`` 10 mm (W/5) and the size at the hole's edge h_hole (``near = {group =
"hole"}``, growing to mesh.size over ``distance`` = d/2), and reads the hole's largest
principal stress σ_max from the maxima table (of the reduced model; ``--check`` solves
the same load on the full FE model and the table gives their largest stress
difference); the first row is the same ``mesh.size`` without refinement.
K_tn = σ_max / σ_n with the net-section stress σ_n = F / ((W − d) t).

Reference (the handbook value, not this code's output): Pilkey & Pilkey, *Peterson's
Stress Concentration Factors*, 3rd ed. (2008), chart 4.1, eq. (4.1), a fit of Howland's
(1930) series solution for a circular hole in a finite-width strip in tension:

    K_tn = 2 + 0.284 (1 − d/W) − 0.600 (1 − d/W)² + 1.32 (1 − d/W)³     (0 < d/W < 1)

(2.1570 at d/W = 0.5; it tends to 3 as d/W → 0, Kirsch's infinite plate).  Two checks
of it: Howland's own tabulated gross value at d/W = 0.5, K_tg = 4.32, i.e. K_tn =
K_tg (1 − d/W) = 2.160; and Roark's Formulas for Stress and Strain, table 17.1 case 1a,
K_tn = 3 − 3.13 (d/W) + 3.66 (d/W)² − 1.53 (d/W)³ = 2.1589.  The three agree to 0.14 %,
which is the handbook's own spread at this d/W.

Run: ``OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/kt_refine.py --levels 6 --save
results/benchmarks/kt_refine`` (writes ``kt_refine.txt`` and ``kt_refine.json``).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GEO = ROOT / "examples" / "parts" / "plate_hole.geo"
WIDTH, HOLE, THICKNESS = 0.05, 0.025, 0.005     # [m], as in plate_hole.geo / .toml
FORCE = 25000.0                                 # [N]
MESH_SIZE = 0.01                                # [m]


def peterson_ktn(ratio: float) -> float:
    """Pilkey & Pilkey, Peterson's SCF 3rd ed., eq. (4.1): net-section K_t of a
    central circular hole of diameter d in a strip of width W in tension, ratio = d/W.
    """
    r = 1.0 - ratio
    return 2.0 + 0.284 * r - 0.600 * r ** 2 + 1.32 * r ** 3


HOWLAND_KTN = 4.32 * (1.0 - HOLE / WIDTH)
"""Howland (1930), d/W = 0.5: K_tg = 4.32 on the gross section, times (1 − d/W)."""


def spec_text(size: float, hole_size: float | None, distance: float) -> str:
    """The spec of one level (examples/plate_hole.toml with the sizes set)."""
    refine = "" if hole_size is None else (
        f"[[mesh.refine]]\nsize = {hole_size!r}\nnear = {{ group = \"hole\" }}\n"
        f"distance = {distance!r}\n")
    return f"""name = "plate_hole"
[geometry]
kind = "file"
path = "{GEO}"
thickness = {THICKNESS!r}
[mesh]
size = {size!r}
order = 2
{refine}
[material]
youngs_modulus = 2.1e11
poissons_ratio = 0.3
density = 7850
[interfaces.left]
group = "left"
[interfaces.right]
group = "right"
[reference]
conditions = ["left.ux", "left.uy", "left.rz"]
[reduction]
method = "improved-cb-2"
fixed_interface_modes = 6
[output]
xdmf = false
[[load_cases]]
name = "tension"
[[load_cases.forces]]
interface = "right"
force = [{FORCE!r}, 0.0]
"""


def run_level(size: float, hole_size: float | None, distance: float, tmp: Path) -> dict:
    """One ``fxcb static --json`` run: K_tn, nodes and elements."""
    import h5py

    spec = tmp / "plate.toml"
    spec.write_text(spec_text(size, hole_size, distance))
    stem = tmp / "out"
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "fxcb", "static", str(spec), "--json",
                        "--check", "--out", str(stem)], capture_output=True, text=True, env=env,
                       cwd=ROOT, check=False)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"fxcb static failed ({r.returncode}): {r.stderr.strip()[-400:]}")
    result = json.loads(r.stdout)
    rows = {row["group"]: row for row in result["cases"][0]["groups"]}
    with h5py.File(stem.with_suffix(".h5"), "r") as f:
        elements = int(f["topology"].shape[0])
        nodes = int(f["geometry"].shape[0])
    sigma_n = FORCE / ((WIDTH - HOLE) * THICKNESS)
    kt = rows["hole"]["max_principal"] / sigma_n
    return {"mesh_size": size, "hole_size": hole_size, "distance": distance,
            "elements": elements, "nodes": nodes, "dofs": 2 * nodes, "kt": kt,
            "at": rows["hole"]["at"], "wall_s": wall,
            "check_stress": result["cases"][0]["check"]["stress"]}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--save", type=Path, help="write <stem>.txt and <stem>.json")
    p.add_argument("--levels", type=int, default=5, help="refinement levels (h_hole = d/8 …)")
    args = p.parse_args()
    ref = peterson_ktn(HOLE / WIDTH)
    rows = []
    with tempfile.TemporaryDirectory(prefix="fxcb-kt-") as tmp:
        rows.append(run_level(MESH_SIZE, None, 0.0, Path(tmp)))
        for k in range(args.levels):
            rows.append(run_level(MESH_SIZE, HOLE / 2 ** (3 + k), HOLE / 2, Path(tmp)))
    lines = [f"K_tn of a strip in tension with a central hole, d/W = {HOLE / WIDTH:g}, "
             f"mesh.size = {MESH_SIZE * 1e3:g} mm, P2 triangles, plane stress",
             f"reference: Peterson (Pilkey & Pilkey 3rd ed., eq. 4.1) K_tn = {ref:.4f}; "
             f"Howland (1930) 4.32 x (1 - d/W) = {HOWLAND_KTN:.4f}",
             "",
             "(reduced vs full: max |σ_reduced − σ_full| / max |σ_full| of fxcb static --check)",
             "",
             "| h at the hole [mm] | elements | DOFs | K_tn | vs Peterson | vs Howland | "
             "reduced vs full | wall [s] |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for row in rows:
        h = "none (mesh.size)" if row["hole_size"] is None else f"{row['hole_size'] * 1e3:.4g}"
        row["error_peterson"] = row["kt"] / ref - 1.0
        row["error_howland"] = row["kt"] / HOWLAND_KTN - 1.0
        lines.append(f"| {h} | {row['elements']} | {row['dofs']} | {row['kt']:.4f} | "
                     f"{100 * row['error_peterson']:+.2f} % | {100 * row['error_howland']:+.2f} % | "
                     f"{row['check_stress']:.1e} | {row['wall_s']:.1f} |")
    text = "\n".join(lines)
    print(text)
    if args.save:
        args.save.parent.mkdir(parents=True, exist_ok=True)
        args.save.with_suffix(".txt").write_text(text + "\n")
        args.save.with_suffix(".json").write_text(json.dumps(
            {"reference_peterson": ref, "reference_howland": HOWLAND_KTN,
             "width": WIDTH, "hole": HOLE, "levels": rows}, indent=2) + "\n")


if __name__ == "__main__":
    main()
