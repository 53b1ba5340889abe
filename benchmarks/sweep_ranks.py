"""A sweep on every rank: ``mpirun -n 2 fxcb sweep`` (two points at once, one rank
each) against the serial ``fxcb sweep``, the speed-up printed from one run.

    benchmarks/sweep_ranks.py [--points N] [--size H] [--ranks R] [--repeat K]

The sweep: ``examples/rod3d_length_sweep.toml`` (P2 rod, improved-cb-2, every check),
the length over 0.3–0.6 m in N points (default 4) at mesh size H.  Both runs are whole
``fxcb sweep`` processes (start-up, every point, the CSV and the plot), one thread
each (OPENBLAS_NUM_THREADS=1); with ``--repeat K`` they alternate K times (serial,
parallel, serial, …) and the medians are compared, so that a change of the machine's
load hits both.  The rows must agree to 1e-12 (relative; the times aside).  Prints the
wall times, the ratio serial / parallel (target ≥ 1.7 on 2 ranks), and the load
average before and after.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "examples" / "rod3d_length_sweep.toml"


def _run(cmd: list[str], env: dict[str, str]) -> tuple[float, dict]:
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd[:4])} … exited {r.returncode}:\n{r.stderr[-2000:]}")
    return wall, json.loads(r.stdout)


def _same(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or math.isclose(a, b, rel_tol=1e-12, abs_tol=0.0)
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a if k != "t_total_s")
    return a == b


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--points", type=int, default=4)
    ap.add_argument("--size", type=float, default=3.175e-3, help="mesh size [m]")
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--save", type=Path, help="write the result as JSON into DIR/sweep_ranks.json")
    args = ap.parse_args()
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    mpirun = shutil.which("mpirun")
    if mpirun is None:
        raise SystemExit("mpirun is not installed")
    fxcb = [sys.executable, str(ROOT / "fxcb" / "__main__.py")]
    par = [mpirun, "-n", str(args.ranks), "--oversubscribe"]
    if os.geteuid() == 0:
        par.append("--allow-run-as-root")
    load0 = os.getloadavg()
    times: dict[str, list[float]] = {"serial": [], "mpi": []}
    rows: dict[str, list] = {}
    with tempfile.TemporaryDirectory() as d:
        spec = Path(d) / "sweep.toml"
        text = SPEC.read_text().replace("size = 3.175e-3", f"size = {args.size!r}")
        spec.write_text(text)
        sweep = ["sweep", str(spec), "--set", f"geometry.length=0.3:0.6:{args.points}",
                 "--json"]
        for _ in range(args.repeat):
            for name, prefix in (("serial", []), ("mpi", par)):
                out = Path(d) / name
                wall, res = _run([*prefix, *fxcb, *sweep, "--out", str(out)], env)
                times[name].append(wall)
                rows[name] = res["rows"]
                print(f"# {name}: {wall:.1f} s", file=sys.stderr, flush=True)
    load1 = os.getloadavg()
    same = len(rows["serial"]) == len(rows["mpi"]) and all(
        _same(a, b) for a, b in zip(rows["serial"], rows["mpi"], strict=True))
    ts, tm = statistics.median(times["serial"]), statistics.median(times["mpi"])
    dofs = [r["dofs"] for r in rows["serial"]]
    print(f"fxcb sweep, {args.points} points (rod length 0.3-0.6 m, h = {args.size * 1e3:g} mm, "
          f"{min(dofs)}-{max(dofs)} DOFs), {args.repeat} run(s) each")
    print(f"serial           {ts:8.1f} s   {times['serial']}")
    print(f"mpirun -n {args.ranks}      {tm:8.1f} s   {times['mpi']}")
    print(f"speed-up serial / mpirun -n {args.ranks}: {ts / tm:.2f}x (target >= 1.7 on 2 ranks)")
    print(f"rows equal to 1e-12 (times aside): {same}")
    print(f"load average {load0[0]:.2f} before, {load1[0]:.2f} after (2 cores; "
          "OPENBLAS_NUM_THREADS=1)")
    if args.save:
        args.save.mkdir(parents=True, exist_ok=True)
        (args.save / "sweep_ranks.json").write_text(json.dumps(
            {"times": times, "speedup": ts / tm, "rows_equal": same, "dofs": dofs,
             "load": [load0, load1]}, indent=1))
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
