"""Stress under uniform accelerations: the reduced model against the direct FE solve,
with and without the inertia residual vectors.

For each unit rigid-body acceleration field r_k (three translations, three angular
accelerations about the reference point) the load is f = Tᵀ M r_k and the direct
static FE solution x = K̂_ff⁻¹ f (scipy, the reference conditions as supports).  Two
bases of the same spec (output.stress on, no output points: the default coordinates):

* ``before``: the retained modes plus the residual vectors of the interface-DOF loads
  only (what fxcb built before the inertia loads joined the completeness loads), built
  here with :func:`fxcb.reduce.residual.from_responses` on the modes of a
  ``residual_vectors = false`` model;
* ``after``: the pipeline's basis (interface and inertia residual vectors).

Each basis's Galerkin solution q = (ΨᵀK̂Ψ)⁻¹Ψᵀf gives u = TΨq and its stress (the same
L2 recovery as the direct one).  Reported per load: the error of the largest |σ_xx| on
the mid-shank section (nodes with |x − x_mid| < 3 mm), the largest error on that
section and over the body, each relative to the largest direct stress there.

Run: ``OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/inertia_completeness.py
--spec examples/conrod3d.toml --size 0.004 --mid 0.075 --save
results/benchmarks/inertia_completeness_conrod3d``.
"""
from __future__ import annotations

import argparse
import json
import tomllib
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla


def _scipy(a):
    ai, aj, av = a.getValuesCSR()
    n, m = a.getSize()
    return sp.csr_matrix((av, aj, ai), shape=(n, m))


def main() -> None:
    from fxcb import spec as S
    from fxcb.assemble.stress import recover
    from fxcb.la_petsc import matmul
    from fxcb.pipeline.completeness import inertia_loads, static_loads
    from fxcb.pipeline.component import build_component
    from fxcb.pipeline.types import material_of
    from fxcb.reduce.residual import from_responses, rayleigh_ritz

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--spec", type=Path, default=Path("examples/conrod3d.toml"))
    p.add_argument("--size", type=float, default=0.004)
    p.add_argument("--mid", type=float, default=0.075, help="x of the mid-shank section [m]")
    p.add_argument("--save", type=Path, help="write <stem>.json")
    args = p.parse_args()

    data = tomllib.loads(args.spec.read_text())
    over = {"mesh.size": args.size, "output.stress": True, "output.xdmf": False,
            "output.points": []}
    spec = S.parse(S.with_overrides(data, over), source=str(args.spec))
    spec0 = S.parse(S.with_overrides(data, {**over, "reduction.residual_vectors": False}),
                    source=str(args.spec))
    cm = build_component(spec)
    cm0 = build_component(spec0)
    coupled = cm.coupled
    comm = coupled.k_hat.getComm().tompi4py()
    k = _scipy(coupled.k_hat)
    m = _scipy(coupled.m_hat)
    free = np.setdiff1d(np.arange(k.shape[0]), np.asarray(coupled.reference.fixed))
    lu = spla.splu(sp.csc_matrix(k[free][:, free]))

    def solve(f: np.ndarray) -> np.ndarray:
        x = np.zeros_like(f)
        x[free] = lu.solve(f[free])
        return x

    loads = static_loads(coupled, spec, comm)
    keep = [j for j, lab in enumerate(loads.labels) if not lab.startswith(("inertia.",
                                                                           "centrifugal."))]
    phi = cm0.reduced.transform
    res = from_responses(solve(loads.f[:, keep]), phi, lambda v: k @ v, lambda v: m @ v)
    b = np.hstack([phi, res.vectors])
    y, _lam, _kb, _mb = rayleigh_ritz(b, lambda v: k @ v, lambda v: m @ v)
    bases = {"before": b @ y, "after": cm.reduced.transform}

    f_in, labels = inertia_loads(coupled, spec)
    x = solve(f_in)
    mat = material_of(spec)
    direct = recover(cm.space, mat, matmul(coupled.t_mat, x), strain=False).stress
    n_own = direct.shape[0]
    xyz = cm.space.tabulate_dof_coordinates()[:n_own, :cm.gdim]
    section = np.abs(xyz[:, 0] - args.mid) < 3e-3
    out = {"spec": str(args.spec), "size": args.size, "dofs": int(cm.full_dofs),
           "section_nodes": int(section.sum()), "coordinates": {}, "loads": {}}
    for name, psi in bases.items():
        out["coordinates"][name] = int(psi.shape[1])
        q = np.linalg.solve(psi.T @ (k @ psi), psi.T @ f_in)
        red = recover(cm.space, mat, matmul(coupled.t_mat, psi @ q), strain=False).stress
        for j, lab in enumerate(labels):
            d, r = direct[:, 0, j], red[:, 0, j]
            ds, rs = d[section], r[section]
            i = int(np.argmax(np.abs(ds)))
            row = out["loads"].setdefault(lab, {})
            row[name] = {"mid_shank_max_sxx_error": float((rs[i] - ds[i]) / ds[i]),
                         "section_max_error": float(np.abs(rs - ds).max() / np.abs(ds).max()),
                         "body_max_error": float(np.abs(red[:, :, j] - direct[:, :, j]).max()
                                                 / np.abs(direct[:, :, j]).max())}
    print(f"{args.spec} at mesh.size {args.size}: {out['dofs']} DOFs; coordinates before "
          f"{out['coordinates']['before']}, after {out['coordinates']['after']}; "
          f"mid-shank section x = {args.mid} ± 0.003 ({out['section_nodes']} nodes)")
    print("| load | mid-shank max σ_xx error (before → after) | section max error | "
          "body max error |")
    print("|:---|---:|---:|---:|")
    for lab, row in out["loads"].items():
        b0, a0 = row["before"], row["after"]
        print(f"| {lab} | {b0['mid_shank_max_sxx_error']:+.3%} → "
              f"{a0['mid_shank_max_sxx_error']:+.1e} | {b0['section_max_error']:.2%} → "
              f"{a0['section_max_error']:.1e} | {b0['body_max_error']:.2%} → "
              f"{a0['body_max_error']:.1e} |")
    if args.save:
        args.save.parent.mkdir(parents=True, exist_ok=True)
        args.save.with_suffix(".json").write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
