"""The performance levers of fxcb's reduction, each measured on the same K, M.

    benchmarks/levers.py [--spec SPEC.toml] [--dofs N] [--k K] [--only NAME ...]
                         [--json] [--save DIR]

One problem (default: the P2 connecting rod at ~200k DOFs, both bores rigid, the big
end clamped, the small end the boundary; as in peers.py) is assembled once and saved
as PETSc binary matrices; every configuration then runs ``improved_cb_2`` with the
PETSc/SLEPc backend in a fresh process (or two, under mpirun), from the coupled
operators K̂, M̂ to the verified reduced model.  Measured per run: wall time, the
backend's stage times, PETSc's log events (factorisations, MatSolve, MatMatSolve),
the MUMPS factor (INFOG(29) entries, INFOG(22) MB) and the peak RSS of the reduction
(VmHWM reset just before it, minus the process's RSS before K̂, M̂ existed).

Configurations (``--only`` selects):
  baseline      MUMPS Cholesky, one K_ii factorisation for the static modes and the
                shift-invert, OpenBLAS (2 threads), 1 process;
  before        the same with fxcb/reduce/petsc.py and methods.py of commit BEFORE_REV
                (before the block eigensolver and the memory levers: SLEPc
                Krylov–Schur, constrained and interior copies of K and M, |K| |M|
                copies in the checks);
  krylov-schur  the current code with SLEPc Krylov–Schur for the fixed-interface
                modes (reduction.eigensolver = "krylov-schur", the fallback);
  two-factors   the eigen solve factorises K_ii − 0·M_ii again (no reuse);
  lu            MUMPS LU instead of Cholesky;
  refblas       reference BLAS (LD_PRELOAD of Debian's libblas.so.3 for this process
                only; the system's libblas.so.3 alternative is not touched);
  1thread       OPENBLAS_NUM_THREADS=1, 1 process;
  2ranks        mpirun -n 2, OPENBLAS_NUM_THREADS=1;
  memory        the baseline with each backend phase (project, factorise, static modes,
                eigen solve, checks, Sturm count, Galerkin) wrapped: RSS after it and its
                own high-water mark (VmHWM reset at its start), above the process
                before K̂, M̂ existed (freed heap returned by malloc_trim first);
  memory-before the same phases with the BEFORE_REV modules;
  blocked       not a reduction: single-RHS solves against MatMatSolve blocks of 6, 8,
                12, 24, 48 right-hand sides on the K_ii factor, and the static modes as
                the old column loop against one blocked solve;
  widths        not a reduction: the fixed-interface eigen solve alone (the backend's
                block Krylov–Schur, k + look-ahead pairs, k kept) at block widths
                6, 8, 12, 24 on one K_ii factor: right-hand sides, blocked solves, M
                products, seconds, and eigen / factorisation.
"""
from __future__ import annotations

import argparse
import gc
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SPEC = ROOT / "examples" / "conrod3d.toml"
H0, N0, P = 0.004, 54150, 2.7       # as in peers.py: DOFs ≈ N0 (H0 / h)^P
REF_BLAS = "/usr/lib/x86_64-linux-gnu/blas/libblas.so.3"
CONFIGS = ("baseline", "before", "krylov-schur", "two-factors", "lu", "refblas", "1thread",
           "2ranks", "blocked", "widths", "memory", "memory-before")
WIDTHS = (6, 8, 12, 24)
#: the reduce layer before the block eigensolver and the memory levers (its
#: fxcb/reduce/petsc.py and methods.py; the rest of the package is the current one).
BEFORE_REV = "c89bdf9"


def _trim() -> None:
    """Return freed heap to the system (glibc), so that RSS shows live memory."""
    import ctypes

    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except OSError:
        pass


def _status(key: str) -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(key + ":"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def _reset_hwm() -> None:
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
    except OSError:
        pass


# -- problem -----------------------------------------------------------------------
def build(spec_path: Path, h: float, folder: Path) -> dict:
    import logging

    logging.disable(logging.INFO)
    from mpi4py import MPI
    from petsc4py import PETSc

    from fxcb import spec as specmod
    from fxcb.pipeline.component import assemble_component, couple_component

    data = tomllib.loads(spec_path.read_text())
    spec = specmod.parse(specmod.with_overrides(data, {"mesh.size": h, "mesh.order": 2}),
                         source=str(spec_path))
    asm = assemble_component(spec, MPI.COMM_WORLD)
    cpl = couple_component(asm, spec)
    for name, mat in (("K", asm.operators.stiffness), ("M", asm.operators.mass)):
        v = PETSc.Viewer().createBinary(str(folder / f"{name}.bin"), "w")
        mat.view(v)
        v.destroy()
    coords = asm.operators.space.tabulate_dof_coordinates()
    surf = cpl.coupling.interfaces
    np.savez(folder / "meta.npz", coords=coords, names=np.array([s.name for s in surf]),
             **{f"nodes_{s.name}": s.nodes for s in surf},
             **{f"position_{s.name}": s.position for s in surf})
    return {"dofs": int(asm.operators.stiffness.getSize()[0]), "h": h}


def _mat_bytes(a) -> float:
    info = a.getInfo()
    rows = a.getLocalSize()[0]
    return info["nz_allocated"] * 12.0 + (rows + 1) * 4.0


# -- one configuration ---------------------------------------------------------------
def _old_module(path: str, name: str):
    import types

    src = subprocess.run(["git", "-C", str(ROOT), "show", f"{BEFORE_REV}:{path}"],
                         capture_output=True, text=True, check=True).stdout
    mod = types.ModuleType(name)
    mod.__file__ = f"{BEFORE_REV}:{path}"
    sys.modules[name] = mod             # dataclasses look their module up
    exec(compile(src, mod.__file__, "exec"), mod.__dict__)
    return mod


def _backend_module(config: str):
    """(the PETSc backend module, improved_cb_2) of the configuration."""
    from fxcb.reduce import improved_cb_2
    from fxcb.reduce import petsc as pb

    if config not in ("before", "memory-before"):
        return pb, improved_cb_2
    old_pb = _old_module("fxcb/reduce/petsc.py", "fxcb_petsc_before")
    old_methods = _old_module("fxcb/reduce/methods.py", "fxcb_methods_before")
    return old_pb, old_methods.improved_cb_2


def worker(folder: Path, config: str, k: int) -> dict:
    import logging

    from fxcb.constrain.petsc import couple_operators

    logging.disable(logging.INFO)
    from mpi4py import MPI
    from petsc4py import PETSc

    from fxcb import timing
    from fxcb.constrain import Partition, fixed_dofs
    from fxcb.constrain.interfaces import NODE_DOFS, InterfaceSurface, couple
    pb, improved_cb_2 = _backend_module(config)
    comm = MPI.COMM_WORLD
    PETSc.Log.begin()
    r_base = _status("VmRSS")
    mats = {}
    for name in ("K", "M"):
        v = PETSc.Viewer().createBinary(str(folder / f"{name}.bin"), "r", comm=comm)
        a = PETSc.Mat().create(comm=comm)
        a.setType(PETSc.Mat.Type.AIJ)
        a.load(v)
        v.destroy()
        mats[name] = a
    z = np.load(folder / "meta.npz")
    n = mats["K"].getSize()[0]
    xyz = z["coords"][: n // 3]
    names = [str(s) for s in z["names"]]
    surfaces = [InterfaceSurface(s, "rigid", z[f"nodes_{s}"], xyz[z[f"nodes_{s}"]],
                                 z[f"position_{s}"]) for s in names]
    coupling = couple(n, 3, surfaces)
    k_hat, m_hat, t_mat = couple_operators(mats["K"], mats["M"], coupling)
    for a in (mats["K"], mats["M"], t_mat):
        a.destroy()
    del mats, t_mat
    gc.collect()
    _trim()
    if_idx, labels = coupling.interface_dofs()
    part = Partition.from_boundary(coupling.n_reduced, if_idx, labels)
    conds = [f"big.{c}" for c in NODE_DOFS[3]]
    ref = fixed_dofs(coupling.n_reduced, [coupling.label_index(c) for c in conds], conds)
    solver = "mumps-lu" if config == "lu" else "mumps-cholesky"
    factors: list[dict] = []
    orig_factorize = pb.PetscBackend.factorize

    def factorize(self, a, prefix="fxcb_"):
        ksp = orig_factorize(self, a, prefix)
        f = ksp.getPC().getFactorMatrix()
        factors.append({"prefix": prefix, "entries": float(f.getMumpsInfog(29)),
                        "mumps_mb": float(f.getMumpsInfog(22))})
        return ksp

    pb.PetscBackend.factorize = factorize

    class TwoFactors(pb.PetscBackend):
        """The eigen solve ignores the K_ii factor and factorises K_ii − 0·M_ii again."""

        def _eps(self, kk, mm, count, shift, ksp, tol=None):
            return super()._eps(kk, mm, count, shift, None, tol)

    cls = TwoFactors if config == "two-factors" else pb.PetscBackend
    if config == "krylov-schur":
        backend = cls(solver, comm=comm, eigensolver="krylov-schur")
    else:
        backend = cls(solver, comm=comm)
    phases: list[dict] = []
    if config in ("memory", "memory-before"):
        def wrap(name):
            fn = getattr(pb.PetscBackend, name)

            def inner(self, *a, **kw):
                _reset_hwm()
                out = fn(self, *a, **kw)
                phases.append({"phase": name, "hwm_mb": _status("VmHWM") - r_base,
                               "rss_after_mb": _status("VmRSS") - r_base})
                return out
            setattr(pb.PetscBackend, name, inner)

        for name in ("project", "factorize", "_static_modes", "_eps", "_block_eigen",
                     "_check", "count_below", "galerkin", "dense_modes"):
            if hasattr(pb.PetscBackend, name):
                wrap(name)
    if config == "blocked":
        return _blocked(backend, k_hat, part, comm)
    if config == "widths":
        return _widths(backend, pb, k_hat, m_hat, part, comm, k)
    need_km = comm.allreduce(_mat_bytes(k_hat) + _mat_bytes(m_hat))
    r0 = comm.allreduce(_status("VmRSS"))
    ev = ("MatCholFctrNum", "MatCholFctrSym", "MatLUFactorNum", "MatLUFactorSym", "MatSolve",
          "MatMatSolve", "MatMult", "MatMatMultNum")
    e0 = {e: PETSc.Log.Event(e).getPerfInfo() for e in ev}
    comm.barrier()
    _reset_hwm()
    t0 = time.perf_counter()
    with timing.collect() as stages:
        model = improved_cb_2(k_hat, m_hat, part, k, ref, None, backend=backend)
    comm.barrier()
    t = time.perf_counter() - t0
    hwm = comm.allreduce(_status("VmHWM"))
    events = {}
    for e in ev:
        info = PETSc.Log.Event(e).getPerfInfo()
        cnt = info["count"] - e0[e]["count"]
        if cnt:
            events[e] = {"count": int(cnt), "s": comm.allreduce(info["time"] - e0[e]["time"],
                                                                op=MPI.MAX)}
    basis = comm.allreduce(model.transform.nbytes)
    kii = [f for f in factors if f["prefix"] == "fxcb_kii_"]
    factor_mb = kii[0]["entries"] * 8 / 2**20 if kii else float("nan")
    need_mb = (need_km + basis) / 2**20 + factor_mb
    solves = sum(events.get(e, {}).get("s", 0.0) for e in ("MatSolve", "MatMatSolve"))
    t_fact = stages.get("factorise", 0.0)
    out = {
        "config": config, "processes": comm.size, "seconds": t,
        "stages_s": {a: comm.allreduce(b, op=MPI.MAX) for a, b in stages.items()},
        "events": events, "factors": factors,
        "frequencies_hz": model.frequencies_hz[:6].tolist(),
        "fixed_hz": (np.sqrt(model.fixed_interface_omega2[:k]) / 2 / np.pi).tolist(),
        "memory_mb": {"K_hat+M_hat": need_km / 2**20, "factor_Kii": factor_mb,
                      "mumps_workspace_Kii": kii[0]["mumps_mb"] if kii else None,
                      "basis": basis / 2**20, "need": need_mb,
                      "reduction_peak": hwm - r0 + need_km / 2**20,
                      "rss_before_operators": comm.allreduce(r_base)},
        "ratio_total_over_factor_and_solves": t / (t_fact + solves) if t_fact + solves else None,
        "ratio_without_verification": (t - stages.get("verification", 0.0)) / (t_fact + solves)
        if t_fact + solves else None,
        "blas": _blas(),
        "block_eigensolver": dict(getattr(pb, "BLOCK_STATS", {})),
    }
    out["memory_ratio"] = out["memory_mb"]["reduction_peak"] / need_mb
    if phases:
        out["phases"] = phases
        out["memory_mb"]["reduction_peak"] = max(p["hwm_mb"] for p in phases)
        out["memory_mb"]["rss_before_reduction"] = r0 - r_base
        out["memory_ratio"] = out["memory_mb"]["reduction_peak"] / need_mb
    return out


def _blas() -> str:
    """Which BLAS this process resolved: Debian's reference libblas (LD_PRELOAD) or
    OpenBLAS (the libblas.so.3 alternative in auto mode)."""
    libs = set()
    with open("/proc/self/maps") as f:
        for line in f:
            p = line.split()[-1]
            if "blas" in p:
                libs.add(p)
    if REF_BLAS in os.environ.get("LD_PRELOAD", "") and any("/blas/libblas" in p for p in libs):
        return "reference BLAS (LD_PRELOAD)"
    threads = os.environ.get("OPENBLAS_NUM_THREADS", "default")
    names = sorted(os.path.basename(p) for p in libs if "openblas" in p)
    return f"OpenBLAS {names[0] if names else '?'} (threads: {threads})"


def _blocked(backend, k_hat, part, comm) -> dict:
    """Single against blocked solves on the K_ii factor."""

    from fxcb.la_petsc import dense
    from fxcb.reduce import petsc as pb

    is_i = pb.owned_is(k_hat, part.interior)
    is_b = pb.owned_is(k_hat, part.boundary, columns=True)
    k_ii = k_hat.createSubMatrix(is_i, is_i)
    ksp = backend.factorize(k_ii, prefix="fxcb_kii_")
    f = ksp.getPC().getFactorMatrix()
    n_loc, n = k_ii.getLocalSize()[0], k_ii.getSize()[0]
    x, b = k_ii.createVecs()
    b.setRandom()
    out: dict = {"config": "blocked", "processes": comm.size, "n_interior": n}

    def best(fn, r=3):
        ts = []
        for _ in range(r):
            comm.barrier()
            t = time.perf_counter()
            fn()
            comm.barrier()
            ts.append(time.perf_counter() - t)
        return min(ts)

    out["single_ms_per_rhs"] = 1e3 * best(lambda: ksp.solve(b, x), 5)
    rng = np.random.default_rng(0)
    for m in (6, 8, 12, 24, 48):
        bm = dense(k_ii.getComm(), rng.standard_normal((n_loc, m)), (n_loc, n))
        xm = dense(k_ii.getComm(), np.zeros((n_loc, m)), (n_loc, n))
        out[f"block{m}_ms_per_rhs"] = 1e3 * best(lambda bm=bm, xm=xm: f.matSolve(bm, xm)) / m
    # the static modes: the old loop (getColumnVector + one solve per column) and the
    # blocked solve that the backend now does
    k_ib = k_hat.createSubMatrix(is_i, is_b)
    nb = part.n_boundary

    def loop():
        xx, rhs = k_ii.createVecRight(), k_ii.createVecLeft()
        col = k_ib.createVecLeft()
        res = np.zeros((n_loc, nb))
        for j in range(nb):
            k_ib.getColumnVector(j, col)
            rhs.setArray(-col.getArray())
            ksp.solve(rhs, xx)
            res[:, j] = xx.getArray()
        return res

    holder = {}
    out["static_loop_s"] = best(lambda: holder.__setitem__("a", loop()))
    out["static_blocked_s"] = best(lambda: holder.__setitem__(
        "b", backend._static_modes(k_hat, f, is_i, is_b, nb)))
    diff = np.abs(holder["a"] - holder["b"]).max() / np.abs(holder["a"]).max()
    out["static_max_rel_diff"] = float(comm.allreduce(diff, op=__import__("mpi4py").MPI.MAX))
    out["n_boundary"] = nb
    return out


def _widths(backend, pb, k_hat, m_hat, part, comm, k: int) -> dict:
    """The block eigen solve alone at several widths, on one K_ii factorisation."""
    from fxcb.reduce.backend import CLUSTER_LOOKAHEAD

    is_i = pb.owned_is(k_hat, part.interior)
    k_ii = k_hat.createSubMatrix(is_i, is_i)
    comm.barrier()
    t = time.perf_counter()
    ksp = backend.factorize(k_ii, prefix="fxcb_kii_")
    t_f = time.perf_counter() - t
    f = ksp.getPC().getFactorMatrix()
    k_r, m_r = pb.Restricted(k_hat, is_i), pb.Restricted(m_hat, is_i)
    count = k + CLUSTER_LOOKAHEAD
    out: dict = {"config": "widths", "processes": comm.size, "factorise_s": t_f,
                 "count": count, "kept": k, "widths": {}}
    saved = backend.settings
    # each width with the look-ahead pairs converged to their eigenvalues only (the
    # backend's way), and the backend's width with all pairs to the vector tolerance
    runs = [(str(w), w, k) for w in WIDTHS] + \
        [(f"{saved.block_size}, all accurate", saved.block_size, None)]
    try:
        for name, w, accurate in runs:
            backend.settings = replace(saved, block_size=w)
            pb.BLOCK_STATS.clear()
            comm.barrier()
            t = time.perf_counter()
            pairs = backend._block_eigen(f, k_r, m_r, count, accurate)
            comm.barrier()
            te = time.perf_counter() - t
            out["widths"][name] = {"seconds": te, "eigen_over_factorise": te / t_f,
                                   **{a: int(b) for a, b in pb.BLOCK_STATS.items()},
                                   "omega2": pairs.omega2[:k].tolist()}
    finally:
        backend.settings = saved
    ref = np.array(out["widths"][str(WIDTHS[0])]["omega2"])
    for r in out["widths"].values():
        r["max_rel_diff"] = float(np.max(np.abs(np.array(r.pop("omega2")) / ref - 1)))
    return out


def _spawn(folder: Path, config: str, k: int) -> dict:
    env = dict(os.environ)
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", config,
           "--folder", str(folder), "--k", str(k)]
    if config == "refblas":
        env["LD_PRELOAD"] = REF_BLAS
    if config in ("1thread", "2ranks"):
        env["OPENBLAS_NUM_THREADS"] = "1"
    if config == "2ranks":
        mpirun = shutil.which("mpirun")
        cmd = [mpirun, "--allow-run-as-root", "-n", "2", "-x", "OPENBLAS_NUM_THREADS"] + cmd
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    for line in proc.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    raise RuntimeError(f"{config} failed (exit {proc.returncode}):\n{proc.stderr[-3000:]}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--spec", type=Path, default=DEFAULT_SPEC)
    ap.add_argument("--dofs", type=int, default=210_000)
    ap.add_argument("--k", type=int, default=20)
    ap.add_argument("--only", nargs="+", choices=CONFIGS, default=list(CONFIGS))
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--save", type=Path, metavar="DIR")
    ap.add_argument("--worker", choices=CONFIGS, help=argparse.SUPPRESS)
    ap.add_argument("--folder", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        res = worker(args.folder, args.worker, args.k)
        from mpi4py import MPI

        if MPI.COMM_WORLD.rank == 0:
            print("RESULT " + json.dumps(res), flush=True)
        return 0
    say = (lambda *a: print(*a, file=sys.stderr, flush=True)) if args.json else print
    results = {}
    with tempfile.TemporaryDirectory(prefix="fxcb_levers_") as tmp:
        h = H0 * (N0 / args.dofs) ** (1.0 / P)
        info = build(args.spec, h, Path(tmp))
        say(f"# {info['dofs']} DOFs (conrod P2, h = {h * 1e3:.3f} mm), k = {args.k}; "
            f"load average {os.getloadavg()[0]:.2f} "
            f"(uptime: {subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip()})")
        for cfg in args.only:
            r = _spawn(Path(tmp), cfg, args.k)
            results[cfg] = r
            if cfg == "blocked":
                say(f"  blocked  single solve {r['single_ms_per_rhs']:.1f} ms/RHS; MatMatSolve "
                    + ", ".join(f"{m} RHS {r[f'block{m}_ms_per_rhs']:.1f} ms/RHS"
                                for m in (6, 8, 12, 24, 48))
                    + f"; static modes ({r['n_boundary']} RHS): loop {r['static_loop_s']:.3f} s,"
                      f" blocked {r['static_blocked_s']:.3f} s "
                      f"(max rel. diff {r['static_max_rel_diff']:.1e})")
                continue
            if cfg == "widths":
                say(f"  widths   factorise {r['factorise_s']:.2f} s; {r['count']} pairs, "
                    f"{r['kept']} kept:")
                for w, x in r["widths"].items():
                    say(f"    width {w:>2s}: {x.get('solves', 0)} RHS in "
                        f"{x.get('blocks', 0)} blocked solves, "
                        f"{x.get('products', 0)} M products, {x.get('restarts', 0)} restarts, "
                        f"{x['seconds']:.2f} s = {x['eigen_over_factorise']:.2f} factorisations"
                        f" (max rel. diff {x['max_rel_diff']:.1e})")
                continue
            for ph in r.get("phases", []):
                say(f"    {ph['phase']:14s} peak {ph['hwm_mb']:7.0f} MB, after {ph['rss_after_mb']:7.0f} MB"
                    " (above the process before K̂, M̂)")
            mem = r["memory_mb"]
            say(f"  {cfg:11s} {r['seconds']:7.2f} s  ("
                + ", ".join(f"{a} {b:.2f}" for a, b in r["stages_s"].items())
                + f")  total/(factor+solves) {r['ratio_total_over_factor_and_solves']:.2f}, "
                  f"w/o verification {r['ratio_without_verification']:.2f}; "
                  f"memory {mem['reduction_peak']:.0f} MB / need {mem['need']:.0f} MB "
                  f"= {r['memory_ratio']:.2f}; {r['blas']}"
                + (f"; block eigensolver {r['block_eigensolver']}" if r.get("block_eigensolver")
                   else ""))
        info["load_average_end"] = os.getloadavg()
        say(f"# load average at the end {info['load_average_end'][0]:.2f}")
    base = results.get("baseline")
    ratios = {}
    if base:
        for cfg, r in results.items():
            if cfg not in ("baseline", "blocked", "widths"):
                ratios[f"{cfg}_over_baseline"] = round(r["seconds"] / base["seconds"], 3)
                f0, f1 = np.array(base["frequencies_hz"]), np.array(r["frequencies_hz"])
                ratios[f"{cfg}_max_rel_freq_diff"] = float(np.max(np.abs(f1 / f0 - 1)))
        if "2ranks" in results and "1thread" in results:
            ratios["speedup_2ranks_vs_1rank_1thread"] = round(
                results["1thread"]["seconds"] / results["2ranks"]["seconds"], 3)
        if "2ranks" in results:
            ratios["speedup_2ranks_vs_baseline"] = round(
                base["seconds"] / results["2ranks"]["seconds"], 3)
    blk = results.get("blocked")
    limits = {}
    if blk:
        # the limit: one factorisation of K_ii + (n_b + 2k) right-hand sides at the
        # blocked rate (48 RHS per MatMatSolve); + one more factorisation (the Sturm
        # count's LDLᵀ of K_ii − σM_ii, taken as costing the same) with verification
        rate = blk["block48_ms_per_rhs"] / 1e3
        for cfg, r in results.items():
            st = r.get("stages_s")
            if not st or "factorise" not in st:
                continue
            t_f = st["factorise"]
            lim = t_f + (blk["n_boundary"] + 2 * args.k) * rate
            limits[cfg] = {
                "limit_s": round(lim, 3), "limit_with_sturm_s": round(lim + t_f, 3),
                "without_verification_over_limit": round(
                    (r["seconds"] - st.get("verification", 0.0)) / lim, 3),
                "with_verification_over_limit": round(r["seconds"] / (lim + t_f), 3),
                "eigen_over_factorise": round(st.get("fixed-interface eigen", 0.0) / t_f, 3)}
            say(f"  {cfg:11s} limit {lim:.2f} s (+ Sturm {lim + t_f:.2f} s): total w/o "
                f"verification / limit {limits[cfg]['without_verification_over_limit']:.2f}, "
                f"with / limit {limits[cfg]['with_verification_over_limit']:.2f}; "
                f"eigen / factorise {limits[cfg]['eigen_over_factorise']:.2f}")
    summary = {"problem": info, "ratios": ratios, "limits": limits,
               "seconds": {c: round(r["seconds"], 3) for c, r in results.items()
                           if "seconds" in r}}
    if base:
        summary["baseline_ratio_total_over_factor_and_solves"] = round(
            base["ratio_total_over_factor_and_solves"], 3)
        summary["baseline_ratio_without_verification"] = round(
            base["ratio_without_verification"], 3)
        summary["baseline_memory_ratio"] = round(base["memory_ratio"], 3)
    print(json.dumps(summary, indent=None if args.json else 1))
    if args.save:
        args.save.mkdir(parents=True, exist_ok=True)
        (args.save / "levers.json").write_text(json.dumps({"summary": summary,
                                                            "runs": results}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
