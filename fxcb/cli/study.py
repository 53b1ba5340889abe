"""``fxcb study``: the accuracy/time study (mesh size × element order × k)."""
from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from fxcb import scratch

DEFAULT_OUT = Path("results/study")
QUICK_OUT = Path("results/study_quick")


def add_parser(sub: Any) -> None:
    """Register ``fxcb study``."""
    p = sub.add_parser(
        "study",
        help="accuracy/time study: error of the first 6 frequencies against the cost",
        description=(
            "Sweep the mesh size, the element order (P1, P2) and the number of "
            "fixed-interface modes of each component; record per point the time of "
            "every stage, the DOFs, the peak memory and the error of the first 6 "
            "frequencies against a finer normal-mode solution (rods: and against the 1D "
            "beam). Writes DIR/study.csv, DIR/pareto.png, DIR/summary.md and "
            "DIR/study.json. Without SPEC: the 3D rod (extended configuration) and the "
            "3D connecting rod. Under mpirun -n N the meshes and references run N/R at "
            "a time, each on R ranks (--ranks-per-point R); the rows are those of a "
            "serial study, written once."
        ),
    )
    p.add_argument("specs", nargs="*", type=Path, metavar="SPEC.toml",
                   help="component specs (default: examples/extended_rod3d.toml and "
                        "examples/conrod3d.toml)")
    p.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help=f"output directory (default: {DEFAULT_OUT}, or {QUICK_OUT} with "
                        "--quick, so that a quick run never replaces the full study's results)")
    p.add_argument("--quick", action="store_true",
                   help="a reduced grid (about a minute for both components)")
    p.add_argument("--orders", type=int, nargs="+", choices=(1, 2), metavar="P",
                   help="element orders (default: those of the grid)")
    p.add_argument("--sizes", type=float, nargs="+", metavar="F",
                   help="mesh-size factors × the spec's mesh.size, for every order "
                        "(default: the grid's, per order)")
    p.add_argument("--k", type=int, nargs="+", metavar="K", dest="k_modes",
                   help="numbers of fixed-interface modes (default: 2 5 10 20 40; quick 2 5 10)")
    p.add_argument("--reference", type=float, metavar="F",
                   help="mesh-size factor of the P2 normal-mode reference")
    iso = p.add_mutually_exclusive_group()
    iso.add_argument("--isolate", dest="isolate", action="store_true", default=None,
                     help="run each mesh in its own process, so that the peak RSS is that "
                          "mesh's (default for the full grid)")
    iso.add_argument("--in-process", dest="isolate", action="store_false",
                     help="run everything in this process, meshes in increasing size "
                          "(default with --quick)")
    p.add_argument("--ranks-per-point", type=int, default=1, metavar="R",
                   help="under mpirun -n N: run N/R meshes (or references) at once, each "
                        "on R ranks (default 1; N for one at a time on all ranks); the "
                        "meshes then run in the ranks' own processes (no --isolate)")
    p.add_argument("--json", action="store_true", help="print the rows as JSON on stdout")
    p.add_argument("--worker", help=argparse.SUPPRESS)
    p.set_defaults(func=run)


def _default_specs() -> list[Path]:
    from fxcb import spec as specmod

    base = specmod.default_spec_path().parent
    return [base / "extended_rod3d.toml", base / "conrod3d.toml"]


def _writer(tmp: str | Path) -> Callable[[Any], None]:
    from fxcb import modelio

    def write(body: Any) -> None:
        modelio.write(body, Path(tmp) / f"{body.name}.h5")

    return write


def _warm_up() -> None:
    """Import what the stages load lazily (gmsh, DOLFINx, h5py, ...), so that the first
    point of a process is not charged with one-off import time.
    """
    import dolfinx.fem.petsc  # noqa: F401
    import gmsh  # noqa: F401
    import h5py  # noqa: F401

    import fxcb.assemble.elasticity  # noqa: F401
    import fxcb.modelio  # noqa: F401
    import fxcb.reduce.petsc  # noqa: F401


def _run_job(job: dict[str, Any], comm: Any = None) -> Any:
    """One mesh group (or the reference) in this process, on ``comm`` (default: all
    ranks of the launcher).
    """
    from fxcb import spec as specmod
    from fxcb import study

    _warm_up()

    spec = specmod.load(job["spec"])
    if job["kind"] == "reference":
        return study.reference_solution(spec, job["factor"], comm).as_dict()
    with scratch.directory("fxcb_study_") as tmp:
        rows = study.run_group(spec, job["order"], job["factor"], job["ks"],
                               write=_writer(tmp), comm=comm, rss_scope=job["rss_scope"])
    return [r.as_dict() for r in rows]


def _spawn(job: dict[str, Any]) -> Any:
    cmd = [sys.executable, "-m", "fxcb", "study", "--worker", json.dumps(job)]
    env = dict(os.environ)
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    for line in proc.stdout.splitlines():
        if line.startswith("FXCB_STUDY "):
            return json.loads(line[len("FXCB_STUDY "):])
    raise RuntimeError(f"study worker failed (exit {proc.returncode}): "
                       f"{proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else ''}")


def _machine(ranks_per_point: int = 1) -> str:
    mem = "?"
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemTotal:"):
                    mem = f"{int(line.split()[1]) / 2**20:.0f} GB"
    except OSError:
        pass
    from mpi4py import MPI

    n = MPI.COMM_WORLD.size
    if n == 1:
        return f"{os.cpu_count()} cores, {mem} RAM, serial (1 MPI process)"
    return (f"{os.cpu_count()} cores, {mem} RAM, {n} MPI processes, "
            f"{n // ranks_per_point} meshes at a time on {ranks_per_point} rank(s) each")


def run(args: argparse.Namespace) -> int:
    """Run the accuracy/time study (or one worker job) and write its files."""
    if args.worker:
        out = _run_job(json.loads(args.worker))
        print("FXCB_STUDY " + json.dumps(out, default=float), flush=True)
        return 0
    from fxcb import spec as specmod
    from fxcb import study
    from fxcb.modelio.files import atomic_write_set, ensure_dir, figure_writer, text_writer

    paths = list(args.specs) or _default_specs()
    specs = [specmod.load(p) for p in paths]            # validate before any work
    from mpi4py import MPI

    world = MPI.COMM_WORLD
    if world.size > 1 and args.isolate:
        raise ValueError("--isolate: under mpirun the meshes run in the ranks' own "
                         "processes; leave --isolate out (or run serially)")
    from fxcb.study.ranks import group_count, run_on_groups

    group_count(world.size, args.ranks_per_point)     # the option's error before any work
    isolate = False if world.size > 1 else (not args.quick) if args.isolate is None \
        else args.isolate
    rss_scope = ("mesh-process" if isolate else "group-process" if world.size > 1
                 else "study-process")
    from fxcb.study.plan import collect, plan_jobs

    jobs, grids = plan_jobs(paths, specs, quick=args.quick, orders=args.orders,
                            sizes=args.sizes, k_modes=args.k_modes,
                            reference=args.reference, rss_scope=rss_scope)
    if args.out is None:
        args.out = QUICK_OUT if args.quick else DEFAULT_OUT
    out = ensure_dir(args.out)
    t0 = time.perf_counter()
    rpp = args.ranks_per_point

    def one(job: Any, sub: Any, n: int) -> Any:
        where = (f" (ranks {world.rank}–{world.rank + rpp - 1})" if world.size > rpp
                 else "")
        if sub.rank == 0:
            print(f"[fxcb {time.perf_counter() - t0:7.1f} s] {n + 1}/{len(jobs)} {job.label}"
                  f"{where}", file=sys.stderr, flush=True)
        return _spawn(job.as_worker()) if isolate else _run_job(job.as_worker(), sub)

    results = run_on_groups(jobs, one, comm=world, ranks_per_point=rpp,
                            costs=[j.cost for j in jobs])
    if results is None:                         # ranks other than 0 write nothing
        return 0
    rows, references = collect(jobs, results, [s.name for s in specs])
    wall = time.perf_counter() - t0
    meta = _meta(args, world.size, isolate, wall, grids)
    records = {k: v.as_dict() for k, v in references.items()}
    fig = study.plot(rows, references)
    atomic_write_set([                   # one set: all new, or the old ones untouched
        (out / "study.csv", text_writer(study.csv_text(rows))),
        (out / "summary.md", text_writer(study.summary_markdown(rows, references, meta))),
        (out / "study.json", text_writer(json.dumps(
            _finite({"meta": meta, "references": records,
                     "rows": [r.as_dict() for r in rows]}), indent=1, allow_nan=False))),
        (out / "pareto.png", figure_writer(fig, 120))])
    if args.json:
        print(json.dumps(_finite({"rows": [r.as_dict() for r in rows], "references": records,
                                  "meta": meta}), allow_nan=False))
    else:
        print(study.summary_markdown(rows, references, meta))
        print(f"wrote {out / 'study.csv'}, {out / 'pareto.png'}, {out / 'summary.md'} "
              f"({wall:.0f} s)")
    return 0


def _meta(args: argparse.Namespace, ranks: int, isolate: bool, wall: float,
          grids: dict[str, str]) -> dict[str, Any]:
    """The study's record of how it ran: the command line that repeats it, the
    machine, the wall time, the load, the grids, what the peak memory measures.
    """
    argv = ["fxcb", "study", *map(str, args.specs), "--out", str(args.out)]
    argv += ["--quick"] if args.quick else []
    for flag, val in (("--orders", args.orders), ("--sizes", args.sizes), ("--k", args.k_modes)):
        if val:
            argv += [flag, *map(str, val)]
    if args.reference is not None:
        argv += ["--reference", str(args.reference)]
    if args.isolate is not None:
        argv += ["--isolate" if args.isolate else "--in-process"]
    if ranks > 1:
        argv = ["mpirun", "-n", str(ranks), *argv,
                "--ranks-per-point", str(args.ranks_per_point)]
    return {
        "quick": args.quick,
        "grid_name": ("custom" if (args.orders or args.sizes or args.k_modes
                                   or args.reference is not None)
                      else "quick" if args.quick else "full"),
        "command": shlex.join(argv), "machine": _machine(args.ranks_per_point),
        "wall_s": wall, "load": ", ".join(f"{x:.2f}" for x in os.getloadavg()), "grids": grids,
        "rss_note": ("high-water mark (VmHWM) of a process that runs one mesh, all its k in "
                     "increasing order; it holds the reused K_ii factor while each point's "
                     "Sturm check factorises K_ii − σM_ii, so it is up to one factor above a "
                     "lone run" if isolate else
                     "high-water mark (VmHWM) of the rank-0 process of the group of ranks "
                     "that ran the mesh, its meshes run in increasing size: an upper "
                     "bound for each point" if ranks > 1 else
                     "high-water mark (VmHWM) of the one study process, meshes run in "
                     "increasing size: an upper bound for each point"),
    }


def _finite(x: Any) -> Any:
    """Strict JSON: non-finite floats become null."""
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if hasattr(x, "item") and not isinstance(x, (str, bytes)):
        return _finite(x.item())
    return x
