"""CalculiX as a peer: the normal modes of one P2 mesh by fxcb and by ccx, side by side.

    benchmarks/calculix_peer.py [--spec SPEC.toml] [--dofs N] [--modes K]
                                [--cases clamped free] [--save DIR] [--timeout S]

The problem: the 3D connecting rod (``examples/conrod3d.toml``, P2 on curved gmsh
order-2 tetrahedra), its element size chosen to approach ``--dofs`` full DOFs (or any
3D spec with ``--size`` and ``--clamp``), K modes:

* ``clamped``: the big-end bore surface fixed (a rigid interface node with its six DOFs
  as reference conditions = every node of the surface fixed; ccx: ``*BOUNDARY`` on the
  surface's nodes), every other interface averaging (RBE3-like, no stiffness: the FE
  model is the bare mesh in both codes);
* ``free``: all interfaces averaging, mean axes (ccx: no boundary, K + 6 modes, the
  first six rigid).

Per case, one thread each (OMP_NUM_THREADS = OPENBLAS_NUM_THREADS = 1), one after the
other, each its own process, timed by wall clock with the peak RSS of that process
(``wait4``):

* ``fxcb modes SPEC`` (the normal-mode approach, its verification included: residuals,
  M-orthonormality, Sturm count, the static completeness stage), from the spec to the
  written model file: meshing and assembly are inside its time;
* ``fxcb reduce SPEC`` (20 fixed-interface modes, K modes; improved-cb-2 clamped,
  cb-orthogonal free, as improved-cb-2 needs nodal reference conditions), likewise;
* ``ccx`` on the C3D10 deck of the very mesh ``fxcb modes`` wrote (its nodes, cells and
  bore surfaces, read back from the model file): ``*FREQUENCY, SOLVER=SPOOLES``
  (SPOOLES + ARPACK), from the deck to its ``.dat``; writing the deck is timed apart.

The frequencies of ``fxcb modes`` and ccx must agree to 1e-4 (relative; ccx
integrates the C3D10 mass with 4 points, see tests/modelio/test_calculix.py); the exit status
is 1 otherwise.  The ratios (ccx / fxcb) of time and peak memory are printed and, with
``--save DIR``, written to DIR/calculix_peer.json and DIR/calculix_peer.md with the
load average of the machine before and after each case (other jobs share the cores).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SPEC = ROOT / "examples" / "conrod3d.toml"
# DOFs ≈ N0 (H0 / h)^P for the P2 conrod (benchmarks/peers.py; measured 0.005 → 31.7k):
# used only to pick h for --dofs, the actual count is recorded.
H0, N0, P = 0.004, 54150, 2.7
AGREE_RTOL = 1e-4
ONE_THREAD = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
              "CCX_NPROC_EQUATION_SOLVER": "1"}


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"no TOML form for {v!r}")


def _toml(data: dict[str, Any], prefix: str = "") -> str:
    """The plain subset of TOML a spec uses (scalars, arrays, nested tables)."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for k, v in data.items():
        if isinstance(v, dict):
            name = f"{prefix}{k}"
            lines += ["", f"[{name}]", _toml(v, name + ".")]
    return "\n".join(lines)


def case_spec(base: dict[str, Any], case: str, h: float | None, modes: int, out: Path,
              clamp: str, base_dir: Path) -> dict[str, Any]:
    """The spec of ``case`` (clamped | free) at element size ``h`` (None: the spec's) with
    interface ``clamp`` clamped (a copy of ``base``, read from ``base_dir``; every other
    interface averaging)."""
    data = json.loads(json.dumps(base))
    data.setdefault("mesh", {})["order"] = 2
    if h is not None:
        data["mesh"]["size"] = h
    for iface in data["interfaces"].values():
        iface["coupling"] = "averaging"
    if case == "clamped":
        data["interfaces"][clamp]["coupling"] = "rigid"
        data["reference"] = {"conditions": [f"{clamp}.{d}" for d in ("ux", "uy", "uz", "rx",
                                                                     "ry", "rz")]}
    else:
        data["reference"] = {"conditions": "mean-axis"}
    # fxcb reduce: improved-cb-2 needs nodal conditions; a free body reduces by cb-orthogonal
    data["reduction"].update(method="improved-cb-2" if case == "clamped" else "cb-orthogonal",
                             modes=modes, fixed_interface_modes=20)
    data["output"] = {"file": str(out), "xdmf": False}
    if "geometry" in data and "path" in data["geometry"]:     # a part file: keep it found
        data["geometry"]["path"] = str((base_dir / data["geometry"]["path"]).resolve())
    data["name"] = f"calculix_peer_{case}"
    return data


def _fxcb(command: str, spec_path: Path, out: Path, timeout: float) -> dict[str, Any]:
    """``fxcb modes|reduce SPEC --out OUT --json`` on one thread."""
    r = _run_wait4([str(ROOT / ".venv" / "bin" / "fxcb"), command, str(spec_path), "--out",
                    str(out), "--json", "--no-xdmf"], spec_path.parent, timeout)
    summary = json.loads(r["stdout"])
    return {"seconds": r["seconds"], "peak_rss_mb": r["peak_rss_mb"], "cpu_s": r["cpu_s"],
            "frequencies_hz": summary["frequencies_hz"], "dofs": summary.get("dofs"),
            "timings_s": summary.get("timings_s", {})}


def _run_wait4(cmd: list[str], cwd: Path, timeout: float) -> dict[str, Any]:
    """Run ``cmd`` on one thread; its wall time, its own peak RSS (wait4), its stdout."""
    import threading

    env = dict(os.environ, **ONE_THREAD)
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, cwd=cwd, stdout=out, stderr=err, env=env)
        timer = threading.Timer(timeout, proc.kill)
        timer.start()
        try:
            _, status, usage = os.wait4(proc.pid, 0)
        finally:
            timer.cancel()
        seconds = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        stdout = out.read().decode(errors="replace")
        stderr = err.read().decode(errors="replace")
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{stderr[-3000:]}")
    return {"seconds": seconds, "peak_rss_mb": usage.ru_maxrss / 1024.0,
            "cpu_s": usage.ru_utime + usage.ru_stime, "stdout": stdout}


def _ccx(model_file: Path, case: str, modes: int, spec_path: Path, clamp: str,
         timeout: float) -> dict[str, Any]:
    """ccx ``*FREQUENCY`` on the mesh stored in ``model_file``, the material of the spec."""
    from fxcb import modelio
    from fxcb import spec as specmod
    from fxcb.modelio import calculix as cx

    body = modelio.load(model_file)
    t0 = time.perf_counter()
    mesh = cx.mesh_from_body(body)
    step = cx.Frequency(modes, (clamp,)) if case == "clamped" else cx.Frequency(modes + 6)
    mat = specmod.load(spec_path).meshed[1]          # in the spec's unit system
    material = cx.Elastic(mat.youngs_modulus, mat.poissons_ratio, mat.density)
    cx.deck(mesh, material, step)                    # timed apart: run() writes it again
    deck_s = time.perf_counter() - t0
    res = cx.run(mesh, material, step, timeout=timeout, threads=1)
    hz = res.frequencies_hz if case == "clamped" else res.frequencies_hz[6:]
    return {"seconds": res.seconds, "peak_rss_mb": res.peak_rss_mb, "cpu_s": res.cpu_seconds,
            "deck_s": deck_s,
            "frequencies_hz": hz[:modes].tolist(), "dofs": mesh.dofs,
            "rigid_eigenvalues": res.eigenvalues[:6].tolist() if case == "free" else []}


def run_case(base: dict[str, Any], base_dir: Path, case: str, h: float | None, modes: int,
             clamp: str, tmp: Path, timeout: float, say: Any) -> dict[str, Any]:
    """One case: fxcb modes, fxcb reduce, ccx, one after the other."""
    load_before = os.getloadavg()
    spec = case_spec(base, case, h, modes, tmp / f"{case}.h5", clamp, base_dir)
    spec_path = tmp / f"{case}.toml"
    spec_path.write_text(_toml(spec) + "\n")
    modes_file = tmp / f"{case}_normal.h5"
    row: dict[str, Any] = {"case": case, "h": h, "modes": modes, "clamped_interface": clamp}
    row["fxcb_modes"] = _fxcb("modes", spec_path, modes_file, timeout)
    say(f"  fxcb modes  {row['fxcb_modes']['seconds']:8.1f} s  (cpu "
        f"{row['fxcb_modes']['cpu_s']:.1f} s)  {row['fxcb_modes']['peak_rss_mb']:7.0f} MB")
    row["fxcb_reduce"] = _fxcb("reduce", spec_path, tmp / f"{case}_reduced.h5", timeout)
    say(f"  fxcb reduce {row['fxcb_reduce']['seconds']:8.1f} s  (cpu "
        f"{row['fxcb_reduce']['cpu_s']:.1f} s)  {row['fxcb_reduce']['peak_rss_mb']:7.0f} MB")
    row["ccx"] = _ccx(modes_file, case, modes, spec_path, clamp, timeout)
    say(f"  ccx         {row['ccx']['seconds']:8.1f} s  (cpu {row['ccx']['cpu_s']:.1f} s)  "
        f"{row['ccx']['peak_rss_mb']:7.0f} MB  "
        f"(deck {row['ccx']['deck_s']:.1f} s)")
    f_fx = np.asarray(row["fxcb_modes"]["frequencies_hz"], float)
    f_fx = f_fx[f_fx > 0][:modes] if case == "free" else f_fx[:modes]
    f_cx = np.asarray(row["ccx"]["frequencies_hz"], float)
    rel = np.abs(f_fx - f_cx) / np.abs(f_cx)
    row["dofs"] = row["ccx"]["dofs"]
    row["max_rel_freq_diff"] = float(rel.max())
    row["rel_freq_diff"] = rel.tolist()
    for k in ("fxcb_modes", "fxcb_reduce"):
        row[f"ccx_over_{k}_time"] = row["ccx"]["seconds"] / row[k]["seconds"]
        row[f"ccx_over_{k}_cpu"] = row["ccx"]["cpu_s"] / row[k]["cpu_s"]
        row[f"ccx_over_{k}_memory"] = row["ccx"]["peak_rss_mb"] / row[k]["peak_rss_mb"]
    row["load_average_before"] = list(load_before)
    row["load_average_after"] = list(os.getloadavg())
    say(f"  ccx / fxcb modes: time {row['ccx_over_fxcb_modes_time']:.2f} (cpu "
        f"{row['ccx_over_fxcb_modes_cpu']:.2f}), memory "
        f"{row['ccx_over_fxcb_modes_memory']:.2f};  ccx / fxcb reduce: time "
        f"{row['ccx_over_fxcb_reduce_time']:.2f} (cpu {row['ccx_over_fxcb_reduce_cpu']:.2f}), "
        f"memory {row['ccx_over_fxcb_reduce_memory']:.2f};"
        f"  max rel. freq. diff {row['max_rel_freq_diff']:.1e}"
        f" ({'agree to 1e-4' if row['max_rel_freq_diff'] <= AGREE_RTOL else 'DISAGREE'})")
    return row


def markdown(rows: list[dict[str, Any]], meta: dict[str, Any]) -> str:
    """The record as a Markdown table."""
    out = [f"CalculiX {meta['ccx']} vs fxcb, `benchmarks/calculix_peer.py {meta['argv']}`, "
           f"{meta['date']}, one thread each, one after the other.", "",
           "| case | DOFs | fxcb modes | fxcb reduce | CalculiX | ccx / modes (wall, cpu, mem) "
           "| ccx / reduce (wall, cpu, mem) | max rel. Δf | load avg before → after |",
           "|---|---:|---|---|---|---|---|---:|---|"]
    def cell(r: dict[str, Any], k: str) -> str:
        return (f"{r[k]['seconds']:.1f} s (cpu {r[k]['cpu_s']:.1f} s), "
                f"{r[k]['peak_rss_mb'] / 1024:.2f} GB")

    for r in rows:
        out.append(
            f"| {r['case']} | {r['dofs']} | {cell(r, 'fxcb_modes')} | "
            f"{cell(r, 'fxcb_reduce')} | {cell(r, 'ccx')} | {r['ccx_over_fxcb_modes_time']:.2f}, "
            f"{r['ccx_over_fxcb_modes_cpu']:.2f}, {r['ccx_over_fxcb_modes_memory']:.2f} | "
            f"{r['ccx_over_fxcb_reduce_time']:.2f}, {r['ccx_over_fxcb_reduce_cpu']:.2f}, "
            f"{r['ccx_over_fxcb_reduce_memory']:.2f} | {r['max_rel_freq_diff']:.1e} | "
            f"{r['load_average_before'][0]:.2f} → {r['load_average_after'][0]:.2f} |")
    spread = [r[k]["seconds"] / r[k]["cpu_s"] for r in rows
              for k in ("fxcb_modes", "fxcb_reduce", "ccx") if r[k]["cpu_s"] > 0]
    if spread:
        out += ["", f"Wall / CPU time of the processes: {min(spread):.2f} to {max(spread):.2f} "
                "(1 on an idle machine; above it, other jobs took the cores and the CPU-time "
                "ratios are the steadier figures)."]
    out += ["", "fxcb stages of `fxcb modes` [s]:", ""]
    for r in rows:
        st = ", ".join(f"{k} {v:.1f}" for k, v in r["fxcb_modes"]["timings_s"].items()
                       if isinstance(v, int | float))
        out.append(f"* {r['case']}: {st}")
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--spec", type=Path, default=DEFAULT_SPEC)
    ap.add_argument("--dofs", type=int, default=165_000,
                    help="target full DOF count (the conrod's element size for it)")
    ap.add_argument("--size", type=float, help="element size instead (another part)")
    ap.add_argument("--clamp", help="the interface clamped (default: big, else the first)")
    ap.add_argument("--modes", type=int, default=12)
    ap.add_argument("--cases", nargs="+", default=["clamped", "free"],
                    choices=["clamped", "free"])
    ap.add_argument("--timeout", type=float, default=3600.0, help="seconds per process")
    ap.add_argument("--save", type=Path, metavar="DIR",
                    help="write DIR/calculix_peer.json and DIR/calculix_peer.md")
    args = ap.parse_args(argv)
    from fxcb.modelio import calculix as cx

    if cx.executable() is None:
        print("calculix_peer: ccx is not installed (Debian calculix-ccx)", file=sys.stderr)
        return 2
    base = tomllib.loads(args.spec.read_text())
    h = args.size if args.size is not None else H0 * (N0 / args.dofs) ** (1.0 / P)
    names = list(base.get("interfaces", {}))
    clamp = args.clamp or ("big" if "big" in names else names[0])
    print(f"# {args.spec.name}: h = {h:.6g}, {args.modes} modes, {clamp} clamped")
    rows = []
    with tempfile.TemporaryDirectory(prefix="fxcb_ccx_peer_") as tmp:
        for case in args.cases:
            print(f"# {case}", flush=True)
            rows.append(run_case(base, args.spec.resolve().parent, case, h, args.modes, clamp,
                                 Path(tmp), args.timeout, lambda *a: print(*a, flush=True)))
    ver = subprocess.run([str(cx.executable()), "-v"], capture_output=True, text=True).stdout
    meta = {"ccx": " ".join(ver.split()[-1:]) or "?", "argv": " ".join(argv or sys.argv[1:]),
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            "cpus": os.cpu_count(), "agree_rtol": AGREE_RTOL}
    summary = {"dofs": [r["dofs"] for r in rows], "cases": [r["case"] for r in rows],
               "max_rel_freq_diff": max(r["max_rel_freq_diff"] for r in rows),
               **{k: [round(r[k], 3) for r in rows]
                  for k in ("ccx_over_fxcb_modes_time", "ccx_over_fxcb_modes_cpu",
                            "ccx_over_fxcb_modes_memory", "ccx_over_fxcb_reduce_time",
                            "ccx_over_fxcb_reduce_cpu", "ccx_over_fxcb_reduce_memory")}}
    print(json.dumps(summary, indent=1))
    if args.save:
        args.save.mkdir(parents=True, exist_ok=True)
        (args.save / "calculix_peer.json").write_text(
            json.dumps({"meta": meta, "summary": summary, "rows": rows}, indent=1) + "\n")
        (args.save / "calculix_peer.md").write_text(markdown(rows, meta))
    return 0 if summary["max_rel_freq_diff"] <= AGREE_RTOL else 1


if __name__ == "__main__":
    sys.exit(main())
