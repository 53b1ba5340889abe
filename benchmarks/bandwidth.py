"""Memory bandwidth of this machine for one process and for two at once.

A sparse triangular solve (MUMPS's solve phase, MatMatSolve) streams the factor from
memory once per block of right-hand sides and does little arithmetic per byte: it is
bound by memory bandwidth, not by the cores.  Two MPI ranks on a machine whose two
cores share one memory bus can then be no faster than the bus allows.  This measures
it with the STREAM triad a = b + s·c (McCalpin, "Memory Bandwidth and Machine Balance
in Current High Performance Computers", IEEE TCCA Newsletter 1995) on arrays far
larger than the caches, in one process alone and then in two processes started
together (each its own arrays), and prints the aggregate bandwidth and the ratio.

    .venv/bin/python benchmarks/bandwidth.py [--mb 400] [--repeats 20]

numpy forms the triad in two passes (a = s·c, then a += b): 5 array sweeps of
8 bytes × n are counted per triad (the write-allocate traffic is not counted, as in
STREAM).  The mean over ``--repeats`` triads.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import time

import numpy as np


def triad(n: int, repeats: int, start: object | None = None) -> float:
    """Mean triad bandwidth [bytes/s] over ``repeats`` on arrays of ``n`` doubles (all
    repeats' bytes over their total time: two processes overlap for the whole of it)."""
    b = np.full(n, 1.0)
    c = np.full(n, 2.0)
    a = np.empty(n)
    s = 3.0
    np.multiply(c, s, out=a)            # touch every page before timing
    if start is not None:
        start.wait()                    # type: ignore[attr-defined]
    t0 = time.perf_counter()
    for _ in range(repeats):
        np.multiply(c, s, out=a)
        np.add(a, b, out=a)             # a = b + s c, in two passes over a
    # two passes: read c, write a; read a, read b, write a → 5 array sweeps
    return repeats * 5 * 8 * n / (time.perf_counter() - t0)


def _child(n: int, repeats: int, start: object, out: object) -> None:
    out.put(triad(n, repeats, start))   # type: ignore[attr-defined]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mb", type=float, default=400.0, help="size of each array [MB]")
    ap.add_argument("--repeats", type=int, default=20)
    args = ap.parse_args()
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    n = int(args.mb * 1e6 / 8)
    load0 = os.getloadavg()
    one = triad(n, args.repeats)
    ctx = mp.get_context("spawn")
    start = ctx.Barrier(2)
    out = ctx.Queue()
    procs = [ctx.Process(target=_child, args=(n, args.repeats, start, out)) for _ in range(2)]
    for p in procs:
        p.start()
    two = [out.get() for _ in procs]
    for p in procs:
        p.join()
    res = {"array_mb": args.mb, "one_process_gb_s": one / 1e9,
           "two_processes_gb_s_each": [x / 1e9 for x in two],
           "two_processes_gb_s_total": sum(two) / 1e9,
           "ratio_two_over_one": sum(two) / one,
           "load_before": load0, "load_after": os.getloadavg(),
           "cpus": os.cpu_count()}
    print(f"triad, arrays of {args.mb:g} MB, mean of {args.repeats}; load average "
          f"{load0[0]:.2f} → {res['load_after'][0]:.2f}")
    print(f"  one process        {one / 1e9:6.2f} GB/s")
    print(f"  two processes      {sum(two) / 1e9:6.2f} GB/s in all "
          f"({', '.join(f'{x / 1e9:.2f}' for x in two)})")
    print(f"  two / one          {sum(two) / one:6.2f}")
    print(json.dumps(res))


if __name__ == "__main__":
    main()
