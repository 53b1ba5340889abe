"""What the iterative path would need per rank for 10M and 100M DOFs on 8 or 64 ranks:
an estimate from the measured points of ``benchmarks/scale.py``, with its model stated.

Model (per rank r of p, N DOFs of a P2 tetrahedral mesh, r_c reduced coordinates):

    M_rank(N, p) = b + a · N / p                                 (distributed part)
    M_rank0     += g · (3 + 3 r_c [+ 12 r_c with stress]) · 8 B · N / 3   (the gather)

* ``a`` [bytes/DOF]: the distributed operators, K, M, K̂, the coupling T, GAMG's
  hierarchy, the eigen basis; from the 2-rank 1 015 047-DOF point (the sum over the
  ranks, less ``b`` per rank) — the iterative path has no factor, so memory is linear
  in N (the serial P1 points at 2.49M and 3.11M DOFs give the exponent 0.99).
* ``b`` [bytes/rank]: one process's fixed share (Python, DOLFINx, PETSc, the mesh's
  serial pieces); the intercept of the two P1 points.
* the gather (``fxcb.pipeline.gather.to_body``): rank 0 receives every rank's node
  coordinates (3), mode shapes (3 r_c) and, with ``output.stress``, stress shapes
  (6 r_c, plus the strain shapes formed from them, 6 r_c) through ``comm.gather``
  (pickled: received bytes, the unpickled arrays, the stacked and the reordered copy:
  ``g`` = 3 copies at once).  N / 3 nodes (P2: 3 DOFs per node).

Nothing is run here: it reads ``results/benchmarks/scale/scale.json`` and prints the
table.  ``.venv/bin/python benchmarks/memory_estimate.py`` (written to
``results/benchmarks/memory_estimate.txt``).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GB = 1e9
COPIES = 3            # received bytes + unpickled + stacked/reordered (see the docstring)


def main() -> None:
    """Print the fitted constants and the estimate table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scale", type=Path, default=ROOT / "results/benchmarks/scale/scale.json")
    ap.add_argument("--coordinates", type=int, default=24,
                    help="reduced coordinates r_c (default 24: 12 modes + 2 interfaces × 6)")
    args = ap.parse_args()
    pts = json.loads(args.scale.read_text())["points"]
    ok = [p for p in pts if p.get("verified") and p.get("path") == "iterative"]
    p1 = sorted((p for p in ok if p["order"] == 1 and p["ranks"] == 1), key=lambda p: p["dofs"])
    p2 = [p for p in ok if p["order"] == 2 and p["ranks"] == 2]
    if len(p1) < 2 or not p2:
        raise SystemExit(f"{args.scale}: needs two serial P1 and one 2-rank P2 iterative point")
    (n1, m1), (n2, m2) = ((p["dofs"], p["peak_gb"] * GB) for p in p1[-2:])
    slope_p1 = (m2 - m1) / (n2 - n1)
    b = m1 - slope_p1 * n1
    big = max(p2, key=lambda p: p["dofs"])
    n, m, ranks = big["dofs"], big["peak_gb"] * GB, big["ranks"]
    a = (m - ranks * b) / n
    print("measured (results/benchmarks/scale/scale.json):")
    for p in p1[-2:] + [big]:
        print(f"  P{p['order']} {p['ranks']} rank(s) {p['dofs']:>9,d} DOFs: peak {p['peak_gb']:.2f} GB "
              f"summed over the ranks, {p['peak_gb'] / p['ranks']:.2f} GB per rank on average")
    print(f"fit: b = {b / GB:.2f} GB per process (P1 intercept), P1 slope "
          f"{slope_p1 / 1e3:.2f} kB/DOF; P2 a = {a / 1e3:.2f} kB/DOF (2-rank 1M point less 2b)")
    rc = args.coordinates
    print(f"\nper-rank estimate, P2, iterative path, r_c = {rc} (GB):")
    print(f"{'DOFs':>12} {'ranks':>5} {'each rank':>10} {'rank 0, no stress':>18} "
          f"{'rank 0, stress':>15} {'total':>9}")
    for dofs, p in ((1.015e6, 2), (1e7, 8), (1e7, 64), (1e8, 8), (1e8, 64)):
        each = b + a * dofs / p
        nodes = dofs / 3
        gather = COPIES * 8 * nodes * (3 + 3 * rc)
        gather_s = COPIES * 8 * nodes * (3 + 15 * rc)
        print(f"{dofs:>12,.0f} {p:>5d} {each / GB:>10.1f} {(each + gather) / GB:>18.1f} "
              f"{(each + gather_s) / GB:>15.1f} {(p * each + gather) / GB:>9.0f}")
    print("\nReading: the distributed part divides by the ranks; the gather onto rank 0 (the "
          "model file is written by one process) does not, and at 100M DOFs it is the "
          "largest single demand: write the model from the ranks (parallel HDF5) before "
          "going there.")


if __name__ == "__main__":
    main()
