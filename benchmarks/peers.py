"""The peers side by side: one Craig–Bampton reduction of the same K, M and boundary,
solved three ways, at several sizes.

    benchmarks/peers.py [--spec SPEC.toml] [--dofs N ...] [--k K] [--json] [--save DIR]

The problem: the 3D connecting rod (``examples/conrod3d.toml``, P2, curved tetrahedra)
with both bores tied rigidly (RBE2) to an interface node each; the big-end node is
clamped (all six DOFs; this is what Exudyn's ``excludeRigidBodyMotion`` does), the
small-end node's six DOFs are the boundary, and K fixed-interface modes are kept.  All
three solvers build the same Craig–Bampton space: six static modes of the small-end
rigid motions and the K lowest modes with both bores fixed.  Each one then solves the
reduced (6 + K) eigenproblem.

* fxcb: ``couple_operators`` (Tᵀ (A T)) + ``improved_cb_2`` with the PETSc/SLEPc backend
  (MUMPS, Krylov–Schur), *including* its verification (residuals, M-orthonormality,
  Sturm counts), which the others do not do;
* scipy: ``splu`` of K_ii for the static modes and the same factor as ``OPinv`` of
  ``eigsh`` (shift-invert about 0), Galerkin projection, ``eigh``: what a Python user
  would write;
* Exudyn: ``FEMinterface.ComputeHurtyCraigBamptonModes`` (RBE2) on the same scipy K, M
  and surface node lists, then the same Galerkin projection and ``eigh``.

K and M are assembled once by DOLFINx and saved; each solver runs in its own process
(so that its peak RSS is its own) and is timed from the loaded matrices to the reduced
frequencies.  The frequencies (K fixed-interface and 6 + K reduced ones) must agree to
1e-6 (relative).  Requires ``pip install exudyn`` in the venv (benchmark only).
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SPEC = ROOT / "examples" / "conrod3d.toml"
# DOFs ≈ N0 (H0 / h)^P for the P2 conrod (measured: 0.005 → 31.7k, 0.004 → 54.2k,
# 0.003 → 115.6k); used only to pick h for a requested --dofs, the actual count is printed.
H0, N0, P = 0.004, 54150, 2.7
AGREE_RTOL = 1e-6


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


# -- the problem ---------------------------------------------------------------------
def build_problem(spec_path: Path, h: float, path: Path) -> dict:
    """Mesh and assemble the spec at size h (P2), save K, M, node coordinates and the
    two bore surfaces to ``path`` (npz)."""
    import logging

    logging.disable(logging.INFO)
    from mpi4py import MPI

    from fxcb import spec as specmod
    from fxcb.pipeline.component import assemble_component, couple_component

    data = tomllib.loads(spec_path.read_text())
    spec = specmod.parse(specmod.with_overrides(data, {"mesh.size": h, "mesh.order": 2}),
                         source=str(spec_path))
    asm = assemble_component(spec, MPI.COMM_WORLD)
    cpl = couple_component(asm, spec)
    k, m = asm.operators.stiffness, asm.operators.mass
    ki, kj, kv = k.getValuesCSR()
    mi, mj, mv = m.getValuesCSR()
    coords = asm.operators.space.tabulate_dof_coordinates()
    surf = {s.name: s for s in cpl.coupling.interfaces}
    names = list(surf)
    np.savez(path, k_indptr=ki, k_indices=kj, k_data=kv, m_indptr=mi, m_indices=mj, m_data=mv,
             coords=coords, names=np.array(names),
             **{f"nodes_{n}": surf[n].nodes for n in names},
             **{f"position_{n}": surf[n].position for n in names})
    return {"dofs": int(k.getSize()[0]), "h": h, "interfaces": names,
            "surface_nodes": {n: int(surf[n].nodes.size) for n in names}}


def _load(path: Path) -> dict:
    import scipy.sparse as sp

    z = np.load(path)
    n = z["k_indptr"].size - 1
    out = {
        "K": sp.csr_matrix((z["k_data"], z["k_indices"], z["k_indptr"]), shape=(n, n)),
        "M": sp.csr_matrix((z["m_data"], z["m_indices"], z["m_indptr"]), shape=(n, n)),
        "coords": z["coords"],
        "names": [str(s) for s in z["names"]],
    }
    out["nodes"] = [z[f"nodes_{s}"] for s in out["names"]]
    out["positions"] = [z[f"position_{s}"] for s in out["names"]]
    return out


def _clamped_first(names: list[str]) -> tuple[int, int]:
    """Index of the clamped (big end) and the boundary (small end) interface."""
    return names.index("big"), names.index("small")


def _reduced_hz(k, m, phi: np.ndarray) -> np.ndarray:
    import scipy.linalg as sla

    kr = phi.T @ np.asarray(k @ phi)
    mr = phi.T @ np.asarray(m @ phi)
    lam = sla.eigh(0.5 * (kr + kr.T), 0.5 * (mr + mr.T), eigvals_only=True)
    return np.sqrt(np.clip(lam, 0, None)) / (2 * np.pi)


def _hz(omega2: np.ndarray) -> np.ndarray:
    return np.sqrt(np.clip(np.sort(np.asarray(omega2)), 0, None)) / (2 * np.pi)


# -- the three solvers -----------------------------------------------------------------
def run_fxcb(p: dict, k: int) -> dict:
    from fxcb import timing
    from fxcb.constrain import Partition, fixed_dofs
    from fxcb.constrain.interfaces import NODE_DOFS, InterfaceSurface, couple
    from fxcb.constrain.petsc import couple_operators
    from fxcb.reduce import improved_cb_2
    from fxcb.reduce.petsc import PetscBackend, from_scipy

    kmat, mmat = from_scipy(p["K"]), from_scipy(p["M"])
    n = p["K"].shape[0]
    xyz = p["coords"][: n // 3]
    base = _rss_mb()
    t0 = time.perf_counter()
    surfaces = [InterfaceSurface(name, "rigid", nodes, xyz[nodes], pos)
                for name, nodes, pos in zip(p["names"], p["nodes"], p["positions"], strict=False)]
    coupling = couple(n, 3, surfaces)
    k_hat, m_hat, _t = couple_operators(kmat, mmat, coupling)
    if_idx, labels = coupling.interface_dofs()
    part = Partition.from_boundary(coupling.n_reduced, if_idx, labels)
    conds = [f"big.{c}" for c in NODE_DOFS[3]]
    ref = fixed_dofs(coupling.n_reduced, [coupling.label_index(c) for c in conds], conds)
    t_couple = time.perf_counter() - t0
    with timing.collect() as stages:
        model = improved_cb_2(k_hat, m_hat, part, k, ref, None, backend=PetscBackend())
    t = time.perf_counter() - t0
    return {"seconds": t, "couple_s": t_couple, "stages_s": stages,
            "fixed_hz": _hz(model.fixed_interface_omega2)[:k].tolist(),
            "reduced_hz": model.frequencies_hz[: 6 + k].tolist(),
            "peak_rss_mb": _rss_mb(), "baseline_rss_mb": base}


def _rigid_map(coords: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """(3 n_s × 6) nodal displacements of the six unit rigid motions about ``centre``."""
    r = coords - centre
    t = np.zeros((r.shape[0], 3, 6))
    t[:, :, :3] = np.eye(3)
    # rotation θ: u = θ × r
    t[:, 0, 4], t[:, 0, 5] = r[:, 2], -r[:, 1]
    t[:, 1, 3], t[:, 1, 5] = -r[:, 2], r[:, 0]
    t[:, 2, 3], t[:, 2, 4] = r[:, 1], -r[:, 0]
    return t.reshape(-1, 6)


def run_scipy(p: dict, k: int) -> dict:
    import scipy.sparse.linalg as spla

    K, M = p["K"], p["M"]
    n = K.shape[0]
    xyz = p["coords"][: n // 3]
    base = _rss_mb()
    t0 = time.perf_counter()
    i_clamp, i_bnd = _clamped_first(p["names"])
    dofs = [(nd[:, None] * 3 + np.arange(3)).ravel() for nd in p["nodes"]]
    dof_b = np.concatenate(dofs)
    dof_i = np.setdiff1d(np.arange(n), dof_b)
    t2 = _rigid_map(xyz[p["nodes"][i_bnd]], xyz[p["nodes"][i_bnd]].mean(axis=0))
    k_rows = K[dof_i]
    kii = k_rows[:, dof_i].tocsc()
    mii = M[dof_i][:, dof_i].tocsc()
    kib = k_rows[:, dofs[i_bnd]]
    t_a = time.perf_counter()
    lu = spla.splu(kii)
    t_f = time.perf_counter()
    static = -lu.solve(np.asarray(kib @ t2))
    t_s = time.perf_counter()
    op = spla.LinearOperator(kii.shape, matvec=lu.solve, dtype=float)
    lam, vec = spla.eigsh(kii, k=k, M=mii, sigma=0.0, which="LM", OPinv=op)
    t_e = time.perf_counter()
    phi = np.zeros((n, 6 + k))
    phi[dof_i, :6] = static
    phi[dofs[i_bnd], :6] = t2
    phi[dof_i, 6:] = vec
    reduced = _reduced_hz(K, M, phi)
    t = time.perf_counter() - t0
    return {"seconds": t, "stages_s": {"submatrices": t_a - t0, "splu": t_f - t_a,
                                       "static": t_s - t_f, "eigsh": t_e - t_s,
                                       "second stage": time.perf_counter() - t_e},
            "fixed_hz": _hz(lam).tolist(), "reduced_hz": reduced.tolist(),
            "peak_rss_mb": _rss_mb(), "baseline_rss_mb": base}


def run_exudyn(p: dict, k: int) -> dict:
    import exudyn  # noqa: F401  (the C++ module)
    from exudyn.FEM import FEMinterface, HCBstaticModeSelection

    K, M = p["K"], p["M"]
    n = K.shape[0]
    fem = FEMinterface()
    fem.nodes = {"Position": np.ascontiguousarray(p["coords"][: n // 3])}
    fem.stiffnessMatrix = K.tocsr()
    fem.massMatrix = M.tocsr()
    i_clamp, i_bnd = _clamped_first(p["names"])
    lists = [list(map(int, p["nodes"][i_clamp])), list(map(int, p["nodes"][i_bnd]))]
    base = _rss_mb()
    t0 = time.perf_counter()
    fem.ComputeHurtyCraigBamptonModes(boundaryNodesList=lists, nEigenModes=k,
                                      useSparseSolver=True,
                                      computationMode=HCBstaticModeSelection.RBE2,
                                      excludeRigidBodyMotion=True)
    t_hcb = time.perf_counter() - t0
    reduced = _reduced_hz(K, M, fem.modeBasis["matrix"])
    t = time.perf_counter() - t0
    return {"seconds": t, "stages_s": {"ComputeHurtyCraigBamptonModes": t_hcb,
                                       "second stage": t - t_hcb},
            "fixed_hz": _hz(fem.eigenValues).tolist(), "reduced_hz": reduced.tolist(),
            "peak_rss_mb": _rss_mb(), "baseline_rss_mb": base}


SOLVERS = {"fxcb": run_fxcb, "scipy": run_scipy, "exudyn": run_exudyn}


def _worker(solver: str, problem: Path, k: int) -> None:
    import logging

    logging.disable(logging.INFO)
    if solver == "fxcb":
        import fxcb.reduce.petsc  # noqa: F401  (PETSc before the RSS baseline)
    p = _load(problem)
    print("RESULT " + json.dumps(SOLVERS[solver](p, k)), flush=True)


def _spawn(solver: str, problem: Path, k: int) -> dict:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", solver,
           "--problem", str(problem), "--k", str(k)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    for line in proc.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    raise RuntimeError(f"{solver} worker failed (exit {proc.returncode}):\n{proc.stderr[-3000:]}")


def _rel(a: list[float], b: list[float]) -> float:
    a, b = np.asarray(a), np.asarray(b)
    m = min(a.size, b.size)
    return float(np.max(np.abs(a[:m] - b[:m]) / np.abs(b[:m])))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--spec", type=Path, default=DEFAULT_SPEC)
    ap.add_argument("--dofs", type=int, nargs="+", default=[50_000, 100_000, 200_000],
                    help="target full DOF counts (the mesh size is chosen to approach them)")
    ap.add_argument("--k", type=int, default=20, help="fixed-interface modes")
    ap.add_argument("--solvers", nargs="+", default=list(SOLVERS), choices=list(SOLVERS))
    ap.add_argument("--json", action="store_true", help="print the JSON summary only")
    ap.add_argument("--save", type=Path, metavar="DIR",
                    help="also write DIR/peers.json (all figures) and DIR/peers.md")
    ap.add_argument("--worker", choices=list(SOLVERS), help=argparse.SUPPRESS)
    ap.add_argument("--problem", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        _worker(args.worker, args.problem, args.k)
        return 0
    say = (lambda *a: print(*a, file=sys.stderr, flush=True)) if args.json else print
    rows = []
    with tempfile.TemporaryDirectory(prefix="fxcb_peers_") as tmp:
        for target in args.dofs:
            h = H0 * (N0 / target) ** (1.0 / P)
            path = Path(tmp) / f"problem_{target}.npz"
            info = build_problem(args.spec, h, path)
            say(f"# {info['dofs']} DOFs (h = {h * 1e3:.3f} mm; surface nodes "
                f"{info['surface_nodes']})")
            row = {"dofs": info["dofs"], "h": h, "k": args.k}
            for s in args.solvers:
                r = _spawn(s, path, args.k)
                row[s] = r
                say(f"  {s:7s} {r['seconds']:8.2f} s  peak RSS {r['peak_rss_mb']:7.0f} MB  "
                    + ", ".join(f"{a} {b:.2f}" for a, b in r["stages_s"].items()))
            diffs = {}
            if "fxcb" in row:
                for s in args.solvers:
                    if s != "fxcb":
                        diffs[s] = max(_rel(row[s]["fixed_hz"], row["fxcb"]["fixed_hz"]),
                                       _rel(row[s]["reduced_hz"], row["fxcb"]["reduced_hz"]))
            row["max_rel_freq_diff"] = diffs
            for s, d in diffs.items():
                ratio = row[s]["seconds"] / row["fxcb"]["seconds"]
                say(f"  {s} / fxcb = {ratio:.2f}×   max rel. freq. diff {d:.1e}"
                    f" {'(agree to 1e-6)' if d < AGREE_RTOL else '(DISAGREE)'}")
            rows.append(row)
            os.unlink(path)
    summary = {"sizes": [r["dofs"] for r in rows], "k": args.k,
               "load_average": os.getloadavg()}
    for s in args.solvers:
        summary[f"{s}_s"] = [round(r[s]["seconds"], 3) for r in rows]
    summary["max_rel_freq_diff"] = max((d for r in rows for d in r["max_rel_freq_diff"].values()),
                                       default=0.0)
    for s in args.solvers:
        if s != "fxcb" and "fxcb" in args.solvers:
            summary[f"{s}_over_fxcb"] = [round(r[s]["seconds"] / r["fxcb"]["seconds"], 2)
                                         for r in rows]
    if args.json:
        print(json.dumps(summary))
    else:
        print(json.dumps(summary, indent=1))
    if args.save:
        args.save.mkdir(parents=True, exist_ok=True)
        (args.save / "peers.json").write_text(json.dumps({"summary": summary, "rows": rows},
                                                         indent=1))
        (args.save / "peers.md").write_text(_markdown(summary, rows, args.solvers))
    ok = summary["max_rel_freq_diff"] < AGREE_RTOL
    return 0 if ok else 1


def _markdown(summary: dict, rows: list[dict], solvers: list[str]) -> str:
    head = "| DOFs | " + " | ".join(f"{s} [s]" for s in solvers)
    head += "".join(f" | {s}/fxcb" for s in solvers if s != "fxcb") + " | max rel. Δf |"
    lines = [head, "|" + "---:|" * (len(solvers) * 2) + "---:|"]
    for r in rows:
        cells = [f"{r['dofs']}"] + [f"{r[s]['seconds']:.2f}" for s in solvers]
        cells += [f"{r[s]['seconds'] / r['fxcb']['seconds']:.2f}×" for s in solvers if s != "fxcb"]
        cells.append(f"{max(r['max_rel_freq_diff'].values(), default=0):.1e}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
