"""Hot-spot stress error against the number of retained modes, with and without
residual vectors, on the 3D connecting rod (examples/conrod3d.toml, improved-cb-2).

Load cases at the small end (supports: the spec's reference conditions), each a unit
force on the interface node: ``axial`` (small.ux, the rod's axis) and ``out-of-plane``
(small.uz), solved

* statically: full FE x = K̂_ff⁻¹ f (PETSc/MUMPS) against the reduced q = K̄⁻¹ Ψᵀf;
* harmonically at 0.5 f₁ (f₁ the model's first frequency): full (K̂ − ω²M̂)_ff x = f
  against (K̄ − ω² M̄) q = Ψᵀ f.

The stresses σ(x) of the full solutions and σ(q) = Σ q_j σ_j of the reduced ones come
from the same recovery (:mod:`fxcb.assemble.stress`); the hot spot is the node of
largest von Mises stress of the full solution, and the error is
|σ_vM,red − σ_vM,full| / σ_vM,full there.  One reduction keeps all 26 CB coordinates;
each truncation to k modes is the same improved-cb-2 basis cut after k modes, made
statically complete (or not) by the pipeline's own stage
(:func:`fxcb.pipeline.completeness.complete_component`).

    .venv/bin/python benchmarks/hotspot_residual.py [--size 0.004] [--out results/benchmarks]
"""
from __future__ import annotations

import argparse
import json
import time
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=float, default=0.004, help="mesh.size [m]")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "benchmarks")
    args = ap.parse_args()

    from mpi4py import MPI

    from fxcb import spec as S
    from fxcb.assemble.stress import StressRecovery
    from fxcb.durability.stress import von_mises
    from fxcb.la_petsc import allsum, destroy, factor_solve, matmul
    from fxcb.pipeline.completeness import complete_component
    from fxcb.pipeline.component import build_component, material_of
    from fxcb.reduce.petsc import PetscBackend

    comm = MPI.COMM_WORLD
    data = tomllib.loads((ROOT / "examples" / "conrod3d.toml").read_text())
    data = S.with_overrides(data, {"mesh.size": args.size, "reduction.modes": 26,
                                   "reduction.residual_vectors": False})
    spec = S.parse(data)
    t0 = time.perf_counter()
    cm = build_component(spec, comm, prestress=False)
    t_build = time.perf_counter() - t0
    coupled, model = cm.coupled, cm.reduced
    k_hat, m_hat, t_mat = coupled.k_hat, coupled.m_hat, coupled.t_mat
    lo, hi = k_hat.getOwnershipRange()
    labels = coupled.coupling.interface_dofs()[1]
    idx = coupled.coupling.interface_dofs()[0]
    cases = {"axial": "small.ux", "out-of-plane": "small.uz"}
    f = np.zeros((hi - lo, len(cases)))
    for j, lab in enumerate(cases.values()):
        i = int(idx[labels.index(lab)])
        if lo <= i < hi:
            f[i - lo, j] = 1.0
    f1 = float(model.frequencies_hz[0])
    omega2 = (2 * np.pi * 0.5 * f1) ** 2
    backend = PetscBackend(spec.reduction.solver, comm=comm)
    basis = coupled.reference.basis()
    kept = basis.kept
    rows = kept[(kept >= lo) & (kept < hi)] - lo

    def full_solution(a):
        sub = backend.project(a, basis)
        ksp = backend.factorize(sub, prefix="fxcb_bench_")
        x = backend.expand(basis, factor_solve(ksp, f[rows]), k_hat)
        destroy(ksp, sub)
        return x

    x_static = full_solution(k_hat)
    shifted = k_hat.copy()
    shifted.axpy(-omega2, m_hat)
    x_dyn = full_solution(shifted)
    shifted.destroy()
    rec = StressRecovery(cm.space, material_of(spec), strain=False)

    def vm_of(x):
        return von_mises(np.moveaxis(rec.recover(matmul(t_mat, x)).stress, 2, 0))  # (2, N)

    full = {"static": vm_of(x_static), "harmonic": vm_of(x_dyn)}
    hot = {kind: np.argmax(v, axis=1) for kind, v in full.items()}

    def gram(a, b):
        return allsum(comm, np.ascontiguousarray(a.T @ b))

    rows_out = []
    ks = [2, 3, 4, 5, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26]
    for k in ks:
        trunc = replace(model, transform=model.transform[:, :k], modes=model.modes[:, :k],
                        omega2=model.omega2[:k], stiffness=np.diag(model.omega2[:k]),
                        mass=np.eye(k), coordinate_labels=model.coordinate_labels[:k])
        for rv in (False, True):
            s = replace(spec, reduction=replace(spec.reduction, residual_vectors=rv))
            red, comp, _ = complete_component(coupled, trunc, s, comm)
            psi = red.transform
            kr, mr = gram(psi, matmul(k_hat, psi)), gram(psi, matmul(m_hat, psi))
            fr = gram(psi, f)
            sig = rec.recover(matmul(t_mat, psi)).stress       # (N, 6, r)
            for kind, a in (("static", kr), ("harmonic", kr - omega2 * mr)):
                q = np.linalg.solve(a, fr)                     # (r, 2)
                s_red = np.einsum("ncr,rl->lnc", sig, q)        # (2, N, 6)
                v = von_mises(s_red)
                for j, case in enumerate(cases):
                    h = int(hot[kind][j])
                    err = abs(v[j, h] - full[kind][j, h]) / full[kind][j, h]
                    rows_out.append({"modes": k, "residual_vectors": rv, "coordinates": psi.shape[1],
                                     "load": case, "solution": kind, "hot_spot_error": err,
                                     "max_error": float(np.abs(v[j] - full[kind][j]).max()
                                                        / full[kind][j].max()),
                                     "compliance_ratio_min": float(comp.ratio.min())})
        print(f"k = {k:2d} done", flush=True)
    rec.destroy()
    args.out.mkdir(parents=True, exist_ok=True)
    meta = {"spec": "examples/conrod3d.toml", "mesh_size_m": args.size, "dofs": cm.full_dofs,
            "first_frequency_hz": f1, "harmonic_hz": 0.5 * f1, "build_s": t_build,
            "hot_spot_nodes": {k: v.tolist() for k, v in hot.items()}}
    (args.out / "hotspot_residual.json").write_text(json.dumps({"meta": meta, "rows": rows_out},
                                                               indent=1))
    lines = [f"conrod3d, mesh.size = {args.size} m, {cm.full_dofs} DOFs, f1 = {f1:.1f} Hz, "
             f"harmonic at {0.5 * f1:.1f} Hz", "",
             "| k | load | solution | error without RV | error with RV | min C̄/C without |",
             "|---:|---|---|---:|---:|---:|"]
    for k in ks:
        for case in cases:
            for kind in ("static", "harmonic"):
                sel = [r for r in rows_out if r["modes"] == k and r["load"] == case
                       and r["solution"] == kind]
                a = next(r for r in sel if not r["residual_vectors"])
                b = next(r for r in sel if r["residual_vectors"])
                lines.append(f"| {k} | {case} | {kind} | {a['hot_spot_error']:.2e} | "
                             f"{b['hot_spot_error']:.2e} | {a['compliance_ratio_min']:.4f} |")
    (args.out / "hotspot_residual.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    _plot(rows_out, ks, cases, args.out / "hotspot_residual.png", meta)


def _plot(rows, ks, cases, path, meta):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, kind in zip(axes, ("static", "harmonic"), strict=True):
        for case, colour in zip(cases, ("tab:blue", "tab:red"), strict=True):
            for rv, style in ((False, "--o"), (True, "-s")):
                e = [next(r["hot_spot_error"] for r in rows if r["modes"] == k
                          and r["load"] == case and r["solution"] == kind
                          and r["residual_vectors"] == rv) for k in ks]
                ax.semilogy(ks, np.maximum(e, 1e-16), style, color=colour, ms=4,
                            label=f"{case}, {'with' if rv else 'without'} residual vectors")
        title = "static" if kind == "static" else f"harmonic, {meta['harmonic_hz']:.0f} Hz"
        ax.set_title(f"conrod3d ({meta['dofs']} DOFs): {title}", fontsize=9)
        ax.set_xlabel("retained modes k")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("hot-spot von Mises error (relative)")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
