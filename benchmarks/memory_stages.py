"""Resident memory of ``fxcb reduce`` per pipeline stage, serial or on several ranks.

``nice -n 19 .venv/bin/python benchmarks/memory_stages.py --ranks 2 --size 0.0024``

runs ``fxcb reduce`` on examples/conrod3d.toml (P2) with ``mesh.size`` replaced,
``--json --no-xdmf`` (under ``mpirun -n RANKS`` for more
than one) with every stage label (the command line's progress stages and the
reduction's timed sub-stages) logged per rank with the resident set (VmRSS) at the
stage's start and the largest resident set seen during it (a sampling thread, every
50 ms, and VmHWM where it rose within the stage).  It prints, per stage, the sum over
the ranks of the RSS at the start and of the per-rank peaks during it [GB], and the
frequencies of the reduced model (for a before/after comparison).
"""
from __future__ import annotations

import argparse
import ctypes
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any


def _status() -> tuple[float, float]:
    rss = hwm = 0.0
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                rss = float(line.split()[1]) / 2**20
            elif line.startswith("VmHWM:"):
                hwm = float(line.split()[1]) / 2**20
    return rss, hwm


def inner(argv: list[str]) -> int:
    """Run the command line in this process with its stages logged to $FXCB_MEMLOG."""
    from mpi4py import MPI

    from fxcb import errors, timing
    from fxcb.cli import main

    rank = MPI.COMM_WORLD.rank
    log: list[list] = []
    current: dict[str, Any] = {"name": "start", "peak": 0.0}
    lock = threading.Lock()

    trim = ctypes.CDLL("libc.so.6").malloc_trim if os.environ.get("FXCB_MEMLOG_TRIM") \
        else None

    def mark(name: str) -> None:
        if trim is not None:
            trim(0)
        rss, hwm = _status()
        with lock:
            log.append([current["name"], current["peak"], hwm])
            current["name"], current["peak"] = name, rss
            log.append([name + "@start", rss, hwm])

    def sample() -> None:
        while True:
            rss, _ = _status()
            with lock:
                current["peak"] = max(current["peak"], rss)
            time.sleep(0.05)

    threading.Thread(target=sample, daemon=True).start()
    set_stage, tstage = errors.set_stage, timing.stage

    def patched_set_stage(name: str) -> None:
        mark(name)
        set_stage(name)

    from contextlib import contextmanager

    @contextmanager
    def patched_stage(name: str):  # type: ignore[no-untyped-def]
        outer = current["name"]
        mark(f"{outer}/{name}")
        with tstage(name):
            yield
        mark(outer)

    errors.set_stage = patched_set_stage
    timing.stage = patched_stage
    code = main(argv)
    mark("end")
    with open(f"{os.environ['FXCB_MEMLOG']}.{rank}", "w") as f:
        json.dump(log, f)
    return code


def table(prefix: str, ranks: int) -> list[tuple[str, float, float]]:
    """(stage, summed RSS at its start, summed per-rank peak during it) [GB]."""
    logs = [json.loads(Path(f"{prefix}.{r}").read_text()) for r in range(ranks)]
    order: list[str] = []
    start = [dict[str, float]() for _ in logs]
    peak = [dict[str, float]() for _ in logs]
    for r, log in enumerate(logs):
        hwm_before = 0.0
        for name, value, hwm in log:
            if name.endswith("@start"):
                stage = name[:-6]
                if stage not in order:
                    order.append(stage)
                start[r].setdefault(stage, value)
                hwm_before = hwm
            else:
                v = max(value, hwm) if hwm > hwm_before else value
                peak[r][name] = max(peak[r].get(name, 0.0), v)
    return [(stage, sum(s.get(stage, 0.0) for s in start),
             sum(p.get(stage, 0.0) for p in peak)) for stage in order]


def main() -> None:
    if os.environ.get("FXCB_MEMLOG_INNER"):
        sys.exit(inner(sys.argv[1:]))
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ranks", type=int, default=1)
    p.add_argument("--tag", default="run")
    p.add_argument("--size", type=float, required=True, help="mesh.size [m]")
    p.add_argument("--spec", default="examples/conrod3d.toml")
    p.add_argument("--solver", default="mumps-cholesky", help="reduction.solver")
    p.add_argument("--k", type=int, default=20, help="reduction.fixed_interface_modes")
    p.add_argument("--trim", action="store_true",
                   help="malloc_trim(0) at each stage start: the RSS at the start is then "
                        "what is live, not what the C heap kept of freed memory")
    a = p.parse_args()
    work = Path(tempfile.mkdtemp(prefix="fxcb_mem_"))
    text = Path(a.spec).read_text()
    if "size = 0.004 " not in text:
        sys.exit(f"--spec: {a.spec}: no 'size = 0.004' line to replace")
    spec = work / "spec.toml"
    text = text.replace("size = 0.004 ", f"size = {a.size!r} ", 1)
    text = text.replace("fixed_interface_modes = 20 ", f"fixed_interface_modes = {a.k} ", 1)
    spec.write_text(text.replace('solver = "mumps-cholesky"', f'solver = "{a.solver}"', 1))
    rest = [str(spec)]
    env = {**os.environ, "FXCB_MEMLOG_INNER": "1", "FXCB_MEMLOG": str(work / "log"),
           "OPENBLAS_NUM_THREADS": "1", **({"FXCB_MEMLOG_TRIM": "1"} if a.trim else {})}
    cmd = [sys.executable, __file__, "reduce", *rest, "--out", str(work / "m.h5"),
           "--json", "--no-xdmf"]
    if a.ranks > 1:
        root = ["--allow-run-as-root"] if os.geteuid() == 0 else []
        cmd = [shutil.which("mpirun") or "mpirun", "-q", *root, "-n", str(a.ranks), *cmd]
    t0 = time.perf_counter()
    out = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if out.returncode:
        print(out.stderr[-3000:], file=sys.stderr)
        sys.exit(out.returncode)
    result = json.loads(out.stdout)
    print(f"# {a.tag}: ranks {a.ranks}, size {a.size}, k {a.k}, solver {a.solver}, "
          f"trim {a.trim}, "
          f"{time.perf_counter() - t0:.0f} s, "
          f"full DOFs {result['dofs']['full']}")
    print(f"{'stage':45s} {'RSS at start GB':>16s} {'peak in stage GB':>17s}")
    for stage, s, pk in table(str(work / "log"), a.ranks):
        print(f"{stage:45s} {s:16.2f} {pk:17.2f}")
    print("frequencies_hz", json.dumps(result["frequencies_hz"]))


if __name__ == "__main__":
    main()
