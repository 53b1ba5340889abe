"""How the reduction grows with the model: the 3D connecting rod from ~50k DOFs up to the
largest size this machine holds, each point reduced and verified by ``fxcb reduce``.

    benchmarks/scale.py [--dofs N ...] [--ranks 1 2] [--order 2] [--k 12]
                        [--limit-gb 16] [--solver auto|iterative|mumps-cholesky]
                        [--out results/benchmarks/scale] [--tag NAME]

Each point is one ``nice fxcb reduce SPEC --json --no-xdmf`` (under ``mpirun -n 2``
for two ranks, OPENBLAS_NUM_THREADS=1) on examples/conrod3d.toml with ``mesh.size``
chosen for the DOF count (P2: DOFs ≈ 54 150 (4 mm / h)^2.7, P1: 47 000 (2 mm / h)^3,
fitted on this rod), ``reduction.fixed_interface_modes`` = ``reduction.modes`` = k and
FXCB_MEMORY_GB = the limit, so that the reduction takes the direct path where the
estimated K_ii factor fits in it and the iterative path beyond (``--solver`` forces one).

Recorded per point: DOFs, the path taken (the verification's ``solver``), the wall
time, fxcb's stage times, the peak memory of all ranks together (the sum of the
resident sets of the process tree, sampled every 0.25 s), the verification figures
(and whether the Sturm count ran), the first frequencies, and the load average before
and after.  A run whose memory passes ``--limit-gb`` (or that leaves less than 1.5 GB
of the machine available) is stopped and recorded as such; no larger size of that
series is tried, unless it was on the direct path (a larger one takes the iterative
path).  Writes OUT/scale.json (all points of every invocation, merged by
key), scale.md and scale.png (wall time and peak memory against DOFs, log-log, with
the fitted growth exponents per path and rank count).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "examples" / "conrod3d.toml"
# DOFs ≈ N0 (H0 / h)^P of the conrod (P2: peers.py and levers.py; P1 from 47 151 DOFs
# at h = 2 mm, exponent of a volume mesh)
FIT = {2: (0.004, 54150.0, 2.7), 1: (0.002, 47000.0, 3.0)}


def mesh_size(dofs: float, order: int) -> float:
    h0, n0, p = FIT[order]
    return h0 * (n0 / dofs) ** (1.0 / p)


def _tree(pid: int) -> list[int]:
    """pid and all its descendants (from /proc/*/stat)."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                parts = f.read().rsplit(")", 1)[1].split()
            children.setdefault(int(parts[1]), []).append(int(entry))
        except (OSError, IndexError, ValueError):
            continue
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        todo += children.get(p, [])
    return out


def _rss(pids: list[int]) -> float:
    total = 0.0
    for p in pids:
        try:
            with open(f"/proc/{p}/status") as f:
                for line in f:
                    if line.startswith("VmRSS:"):
                        total += int(line.split()[1]) * 1024.0
                        break
        except OSError:
            continue
    return total


def _available() -> float:
    with open("/proc/meminfo") as f:
        for line in f:
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024.0
    return math.inf


def write_spec(folder: Path, h: float, order: int, k: int, solver: str) -> Path:
    from fxcb import spec as specmod

    data = tomllib.loads(SPEC.read_text())
    over = {"mesh.size": h, "mesh.order": order, "reduction.fixed_interface_modes": k,
            "reduction.modes": k, "output.file": str(folder / "model.h5"),
            "output.xdmf": False}
    if solver != "auto":
        over["reduction.solver"] = solver
    data = specmod.with_overrides(data, over)
    lines: list[str] = []

    def emit(prefix: str, table: dict) -> None:
        if prefix:
            lines.append(f"[{prefix}]")
        for key, v in table.items():
            if not isinstance(v, dict):
                lines.append(f"{key} = {json.dumps(v)}")
        for key, v in table.items():
            if isinstance(v, dict):
                emit(f"{prefix}.{key}" if prefix else key, v)

    emit("", data)
    path = folder / "spec.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def run_point(dofs: float, ranks: int, order: int, k: int, limit: float, solver: str,
              log, wait_free: float = 0.0) -> dict:
    h = mesh_size(dofs, order)
    with tempfile.TemporaryDirectory(prefix="fxcb_scale_") as tmp:
        spec = write_spec(Path(tmp), h, order, k, solver)
        exe = [str(ROOT / ".venv" / "bin" / "fxcb"), "reduce", str(spec), "--json", "--no-xdmf"]
        cmd = ["nice", "-n", "10"]
        if ranks > 1:
            cmd += [shutil.which("mpirun") or "mpirun", "-q", "-n", str(ranks)]
            if os.geteuid() == 0:
                cmd.append("--allow-run-as-root")
        cmd += exe
        env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
               "FXCB_MEMORY_GB": f"{limit / 1e9:g}"}
        waited = time.perf_counter()
        while _available() < wait_free and time.perf_counter() - waited < 1800:
            time.sleep(5)       # the machine is shared: start when there is room
        waited = time.perf_counter() - waited
        load0 = os.getloadavg()
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                env=env, start_new_session=True)
        peak, stopped = [0.0], [""]

        def watch() -> None:
            while proc.poll() is None:
                rss = _rss(_tree(proc.pid))
                peak[0] = max(peak[0], rss)
                avail = _available()
                if not stopped[0] and (rss > limit or avail < 1.5e9):
                    stopped[0] = (f"stopped at {rss / 1e9:.1f} GB (limit {limit / 1e9:g} GB, "
                                  f"{avail / 1e9:.1f} GB of the machine available)")
                    os.killpg(proc.pid, signal.SIGTERM)
                elif stopped[0] and avail < 0.8e9:
                    os.killpg(proc.pid, signal.SIGKILL)   # SIGTERM waits for a PETSc call
                time.sleep(0.25)

        th = threading.Thread(target=watch, daemon=True)
        th.start()
        out, err = proc.communicate()
        th.join()
        wall = time.perf_counter() - t0
        load1 = os.getloadavg()
    log.write(err)
    log.flush()
    point = {"target_dofs": dofs, "h": h, "order": order, "ranks": ranks, "k": k,
             "solver_asked": solver, "wall_s": wall, "peak_gb": peak[0] / 1e9,
             "returncode": proc.returncode, "load_before": load0, "load_after": load1,
             "stopped": stopped[0] or None, "waited_for_memory_s": waited}
    if proc.returncode == 0 and out.strip():
        res = json.loads(out)
        ver = res["verification"]
        point.update({
            "dofs": res["dofs"]["full"], "coupled_dofs": res["dofs"]["coupled"],
            "path": ver[0].get("solver") or "?", "timings_s": res["timings_s"],
            "frequencies_hz": res["frequencies_hz"][:6],
            "verified": all(not v["failures"] for v in ver),
            "max_residual": max(v["max_residual"] for v in ver),
            "max_orthonormality_error": max(v["max_orthonormality_error"] for v in ver),
            "sturm": [None if v["sturm_count"] is None else
                      f"{v['sturm_count']}/{v['sturm_expected']}" for v in ver],
            "sturm_skipped": [v.get("sturm_skipped") for v in ver],
            "note": next((ln for ln in err.splitlines() if "iterative path" in ln), None),
        })
    else:
        point["error"] = (err.strip().splitlines() or ["(no output)"])[-1]
        point["path"] = "iterative" if "iterative path" in err else \
            (solver if solver != "auto" else "direct (auto)")
    return point


def key(p: dict) -> str:
    return f"P{p['order']}-{p['ranks']}r-{p['solver_asked']}-{int(p['target_dofs'])}"


def fit(points: list[dict], what: str) -> float | None:
    import numpy as np

    pts = [(p["dofs"], p[what]) for p in points if p.get("dofs") and p.get(what)]
    if len(pts) < 2:
        return None
    x, y = np.log([a for a, _ in pts]), np.log([b for _, b in pts])
    return float(np.polyfit(x, y, 1)[0])


def series(points: list[dict]) -> dict[str, list[dict]]:
    out: dict[str, list[dict]] = {}
    for p in sorted(points, key=lambda q: q.get("dofs") or q["target_dofs"]):
        if p.get("returncode") != 0 or not p.get("verified"):
            continue
        out.setdefault(f"P{p['order']} {p['path']} {p['ranks']} rank{'s' * (p['ranks'] > 1)}",
                       []).append(p)
    return out


def report(folder: Path, points: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = series(points)
    exps = {name: {"time": fit(ps, "wall_s"), "memory": fit(ps, "peak_gb")}
            for name, ps in groups.items()}
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    for name, ps in groups.items():
        x = [p["dofs"] for p in ps]
        e = exps[name]
        lt = f"{name} (slope {e['time']:.2f})" if e["time"] is not None else name
        lm = f"{name} (slope {e['memory']:.2f})" if e["memory"] is not None else name
        ax[0].loglog(x, [p["wall_s"] for p in ps], "o-", label=lt)
        ax[1].loglog(x, [p["peak_gb"] for p in ps], "o-", label=lm)
    ax[0].set_xlabel("DOFs")
    ax[0].set_ylabel("wall time [s] (fxcb reduce, verified)")
    ax[1].set_xlabel("DOFs")
    ax[1].set_ylabel("peak memory, all ranks [GB]")
    for a in ax:
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=7)
    fig.suptitle("connecting rod (conrod3d), fxcb reduce: direct (MUMPS) and iterative "
                 "(CG + GAMG) paths; shared 2-core machine", fontsize=9)
    fig.tight_layout()
    fig.savefig(folder / "scale.png", dpi=110)
    plt.close(fig)
    lines = ["# Scale: the conrod from ~50k DOFs up", "",
             "`" + " ".join(["benchmarks/scale.py", *sys.argv[1:]]) + "` (and the other "
             "invocations merged in scale.json); load averages are the machine's "
             "(2 cores, shared).", "",
             "| element | ranks | DOFs | path | wall [s] | peak [GB] | reduce [s] | eigen [s] | "
             "Sturm | f1 [Hz] | load before/after | note |",
             "|---|---:|---:|---|---:|---:|---:|---:|---|---:|---|---|"]
    for p in sorted(points, key=lambda q: (q["order"], q["ranks"], q.get("dofs") or q["target_dofs"])):
        t = p.get("timings_s", {})
        lines.append(
            f"| P{p['order']} | {p['ranks']} | {p.get('dofs', '—')} | {p.get('path', '—')} | "
            f"{p['wall_s']:.1f} | {p['peak_gb']:.2f} | {t.get('reduce', float('nan')):.1f} | "
            f"{t.get('fixed-interface eigen', float('nan')):.1f} | "
            f"{', '.join(str(s) for s in p.get('sturm', [])) or '—'} | "
            f"{p['frequencies_hz'][0]:.2f} | " if p.get("frequencies_hz") else
            f"| P{p['order']} | {p['ranks']} | {p.get('dofs', '—')} | — | {p['wall_s']:.1f} | "
            f"{p['peak_gb']:.2f} | — | — | — | — | ")
        lines[-1] += (f"{p['load_before'][0]:.1f}/{p['load_after'][0]:.1f} | "
                      f"{p.get('stopped') or p.get('error') or ''} |")
    lines += ["", "Fitted growth exponents (log-log least squares over each series):", ""]
    for name, e in exps.items():
        ft = "—" if e["time"] is None else f"{e['time']:.2f}"
        fm = "—" if e["memory"] is None else f"{e['memory']:.2f}"
        lines.append(f"- {name}: time ∝ DOFs^{ft}, memory ∝ DOFs^{fm}")
    (folder / "scale.md").write_text("\n".join(lines) + "\n")
    (folder / "scale.json").write_text(json.dumps({"points": points, "exponents": exps},
                                                  indent=1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dofs", type=float, nargs="+",
                    default=[5e4, 1e5, 2e5, 4e5, 1e6])
    ap.add_argument("--ranks", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--order", type=int, default=2)
    ap.add_argument("--k", type=int, default=12)
    ap.add_argument("--limit-gb", type=float, default=16.0)
    ap.add_argument("--solver", default="auto")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "benchmarks" / "scale")
    ap.add_argument("--tag", default="scale")
    ap.add_argument("--wait-free-gb", type=float, default=0.0,
                    help="before each point, wait (up to 30 min) until the machine has this "
                         "much memory available")
    ap.add_argument("--merge", type=Path, nargs="+", default=[],
                    help="only merge the points of these scale.json files into OUT's and "
                         "write the report again (runs that overlapped in time)")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    store = args.out / "scale.json"
    points: dict[str, dict] = {}
    if store.exists():
        points = {key(p): p for p in json.loads(store.read_text())["points"]}
    if args.merge:
        for extra in args.merge:
            for p in json.loads(extra.read_text())["points"]:
                old = points.get(key(p))
                # a completed point wins over a stopped one of the same key
                if old is None or not old.get("verified") or p.get("verified"):
                    points[key(p)] = p
        report(args.out, list(points.values()))
        return
    with open(args.out / f"{args.tag}.log", "a") as log:
        for ranks in args.ranks:
            for dofs in args.dofs:
                log.write(f"\n=== P{args.order} {ranks} rank(s) ~{dofs:.0f} DOFs, "
                          f"solver {args.solver}, {time.strftime('%H:%M:%S')} UTC, "
                          f"load {os.getloadavg()}\n")
                log.flush()
                p = run_point(dofs, ranks, args.order, args.k, args.limit_gb * 1e9,
                              args.solver, log, args.wait_free_gb * 1e9)
                points[key(p)] = p
                print(json.dumps({k: p.get(k) for k in ("ranks", "dofs", "path", "wall_s",
                                                        "peak_gb", "verified", "stopped",
                                                        "error")}), flush=True)
                report(args.out, list(points.values()))
                if p.get("stopped") or p["returncode"] != 0:
                    # a direct point that did not fit does not end the series: a larger
                    # one takes the iterative path (the factor estimate grows faster)
                    if p.get("path") == "direct (auto)":
                        log.write(f"direct path did not fit: {p.get('stopped') or p.get('error')}\n")
                        continue
                    log.write(f"series stopped: {p.get('stopped') or p.get('error')}\n")
                    break


if __name__ == "__main__":
    main()
