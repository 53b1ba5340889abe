"""Direct against iterative K_ii solves on the same connecting rod: equality, time and
peak memory by phase.

    benchmarks/iterative.py [--dofs 100000] [--k 20] [--ranks 1] [--out DIR]

The P2 connecting rod (examples/conrod3d.toml, mesh.size for the DOF count as in
benchmarks/scale.py) is reduced by improved CB method 2 (all n_b + k second-stage
pairs kept) twice, each in a fresh process (under ``nice``; ``mpirun -n R`` for
``--ranks R``): with ``reduction.solver = "mumps-cholesky"`` (MUMPS Cholesky, one
factorisation for the static modes and the block shift-invert eigen solve, the Sturm
count a second LDLᵀ) and with ``"iterative"`` (CG + GAMG with the rigid-body
near-nullspace; Krylov–Schur shift-invert on CG solves; the Sturm count where its
factor fits).  Recorded per run: the time of each phase (fxcb's stages) and its peak
resident memory (VmHWM reset at the phase's start, summed over the ranks), the peak
of the whole reduction, the Krylov iteration counts, and the verification; then the
largest relative difference of the fixed-interface eigenvalues and of all eigenvalues
of the reduced pencil (K̂, M̂) (its basis-independent form) between the two.  Writes
DIR/iterative.json and DIR/iterative.md.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from scale import SPEC, mesh_size  # noqa: E402


def _status(key: str) -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(key + ":"):
                return int(line.split()[1]) * 1024.0
    return float("nan")


def _reset_hwm() -> None:
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
    except OSError:
        pass


def child(solver: str, h: float, k: int, out: Path) -> None:
    import logging

    logging.disable(logging.INFO)
    import numpy as np
    from mpi4py import MPI

    from fxcb import la_petsc, timing
    from fxcb import spec as specmod
    from fxcb.pipeline.component import assemble_component, couple_component
    from fxcb.reduce import reduce
    from fxcb.reduce.petsc import PetscBackend

    comm = MPI.COMM_WORLD
    data = tomllib.loads(SPEC.read_text())
    spec = specmod.parse(specmod.with_overrides(data, {
        "mesh.size": h, "mesh.order": 2, "reduction.fixed_interface_modes": k,
        "reduction.solver": solver}), source=str(SPEC))
    t0 = time.perf_counter()
    cpl = couple_component(assemble_component(spec, comm), spec)
    t_build = time.perf_counter() - t0
    base = comm.allreduce(_status("VmRSS"))
    phases: dict[str, float] = {}
    original = timing.stage

    @contextmanager
    def stage(name: str):
        _reset_hwm()
        with original(name):
            yield
        phases[name] = max(phases.get(name, 0.0), _status("VmHWM"))

    timing.stage = stage
    _reset_hwm()
    t0 = time.perf_counter()
    with timing.collect() as times:
        model = reduce(cpl.k_hat, cpl.m_hat, "improved-cb-2", partition=cpl.partition,
                       reference=cpl.reference, n_fixed=k, n_modes=None,
                       backend=PetscBackend(solver, comm=comm), rigid=cpl.rigid)
    wall = time.perf_counter() - t0
    timing.stage = original
    peak = comm.allreduce(_status("VmHWM"))
    names = sorted(phases)
    per_phase = {n: comm.allreduce(phases.get(n, 0.0)) for n in names}
    if comm.rank == 0:
        out.write_text(json.dumps({
            "solver": solver, "ranks": comm.size, "dofs": int(cpl.k_hat.getSize()[0]),
            "build_s": t_build, "reduce_s": wall, "stages_s": dict(times),
            "rss_before_gb": base / 1e9, "peak_gb": peak / 1e9,
            "phase_peak_gb": {n: v / 1e9 for n, v in per_phase.items()},
            "krylov": dict(la_petsc.KRYLOV),
            "omega2": model.omega2.tolist(),
            "fixed_omega2": model.fixed_interface_omega2.tolist(),
            "frequencies_hz": model.frequencies_hz[:12].tolist(),
            "checks": [c.as_dict() for c in model.checks],
            "n_omega2": int(np.size(model.omega2)),
        }))


def run(solver: str, h: float, k: int, ranks: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "r.json"
        cmd = ["nice", "-n", "10"]
        if ranks > 1:
            cmd += [shutil.which("mpirun") or "mpirun", "-q", "-n", str(ranks)]
            if os.geteuid() == 0:
                cmd.append("--allow-run-as-root")
        cmd += [sys.executable, __file__, "--child", solver, "--h", repr(h), "--k", str(k),
                "--result", str(out)]
        env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
        r = subprocess.run(cmd, capture_output=True, text=True, env=env)
        if r.returncode != 0:
            raise SystemExit(f"{solver} run failed: {r.stderr[-2000:]}")
        return json.loads(out.read_text())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dofs", type=float, default=1e5)
    ap.add_argument("--k", type=int, default=20)
    ap.add_argument("--ranks", type=int, default=1)
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "benchmarks" / "iterative")
    ap.add_argument("--child")
    ap.add_argument("--h", type=float)
    ap.add_argument("--result", type=Path)
    args = ap.parse_args()
    if args.child:
        child(args.child, args.h, args.k, args.result)
        return
    import numpy as np

    h = mesh_size(args.dofs, 2)
    load0 = os.getloadavg()
    runs = {s: run(s, h, args.k, args.ranks) for s in ("mumps-cholesky", "iterative")}
    load1 = os.getloadavg()
    d, it = runs["mumps-cholesky"], runs["iterative"]
    diff_pencil = float(np.max(np.abs(np.array(it["omega2"]) / np.array(d["omega2"]) - 1)))
    diff_fixed = float(np.max(np.abs(np.array(it["fixed_omega2"]) / np.array(d["fixed_omega2"])
                                     - 1)))
    summary = {"dofs": d["dofs"], "h": h, "k": args.k, "ranks": args.ranks,
               "load_average_start": load0, "load_average_end": load1,
               "max_rel_diff_pencil_eigenvalues": diff_pencil,
               "max_rel_diff_fixed_interface": diff_fixed,
               "equal_to_1e-6": diff_pencil < 1e-6 and diff_fixed < 1e-6,
               "time_ratio_iterative_over_direct": it["reduce_s"] / d["reduce_s"],
               "peak_ratio_iterative_over_direct": (it["peak_gb"] - it["rss_before_gb"])
               / (d["peak_gb"] - d["rss_before_gb"])}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "iterative.json").write_text(json.dumps({"summary": summary, "runs": runs},
                                                        indent=1))
    phases = sorted(set(d["stages_s"]) | set(it["stages_s"]))
    lines = [f"# Direct against iterative K_ii solves: conrod P2, {d['dofs']} DOFs, k = {args.k}, "
             f"{args.ranks} rank(s)", "",
             f"`.venv/bin/python benchmarks/iterative.py {' '.join(sys.argv[1:])}`; load average "
             f"{load0[0]:.1f} at the start, {load1[0]:.1f} at the end (2 shared cores: only "
             "ratios within this run count).", "",
             f"Largest relative difference, iterative against direct: all {len(d['omega2'])} "
             f"eigenvalues of the reduced pencil (K̂, M̂) {diff_pencil:.1e}, the "
             f"{len(d['fixed_omega2'])} fixed-interface eigenvalues {diff_fixed:.1e}.", "",
             "| phase | direct [s] | direct peak [GB] | iterative [s] | iterative peak [GB] |",
             "|---|---:|---:|---:|---:|"]
    for p in phases:
        lines.append(f"| {p} | {d['stages_s'].get(p, 0.0):.2f} | "
                     f"{d['phase_peak_gb'].get(p, float('nan')):.2f} | "
                     f"{it['stages_s'].get(p, 0.0):.2f} | "
                     f"{it['phase_peak_gb'].get(p, float('nan')):.2f} |")
    lines.append(f"| **reduction** | {d['reduce_s']:.2f} | {d['peak_gb']:.2f} | "
                 f"{it['reduce_s']:.2f} | {it['peak_gb']:.2f} |")
    lines += ["", f"Resident before the reduction (mesh, K, M, K̂, M̂): {d['rss_before_gb']:.2f} GB "
              f"(direct run), {it['rss_before_gb']:.2f} GB (iterative run).  Peaks are the "
              "processes' (all ranks summed), each phase's from its own start.",
              f"Iterative: CG iterations {it['krylov']}; Sturm count "
              f"{it['checks'][0]['sturm_count']}/{it['checks'][0]['sturm_expected']} "
              f"(skipped: {it['checks'][0]['sturm_skipped']}).",
              f"Time iterative / direct {summary['time_ratio_iterative_over_direct']:.2f}; "
              f"memory above the operators, iterative / direct "
              f"{summary['peak_ratio_iterative_over_direct']:.2f}."]
    (args.out / "iterative.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
