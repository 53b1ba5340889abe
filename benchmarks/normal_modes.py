"""Normal modes against CalculiX on the same mesh, by phase, ratios printed in one run.

    benchmarks/normal_modes.py [--size H] [--modes N] [--cases clamped free]
                               [--solvers block krylov-schur ccx] [--save DIR]

The part: the 3D connecting rod of ``examples/conrod3d.toml`` (P2, curved tetrahedra)
at mesh size H, steel.  Two cases, each solved for N modes:

* ``clamped``: the big-end bore held (fxcb: the bore tied rigidly to its interface
  node and the node's six DOFs fixed, which holds every bore node; CalculiX: the bore
  nodes' three translations fixed: the same constraint);
* ``free``: free-free (fxcb: ``reference.conditions = "mean-axis"``, no interface,
  the six rigid-body modes first; CalculiX: N + 6 modes).

Three solvers, each in its own process (so that its peak RSS is its own), one after
the other, with one thread each (OPENBLAS_NUM_THREADS=1, OMP_NUM_THREADS=1):

* ``block``: ``fxcb modes`` as it is now (reduction.eigensolver = "block": the block
  shift-invert eigensolver on one MUMPS LDLᵀ factor, which also gives the
  completeness responses and, refactorised numerically on its own symbolic analysis,
  the Sturm count);
* ``krylov-schur``: ``fxcb modes`` with reduction.eigensolver = "krylov-schur" (the
  SLEPc path: an inertia factorisation, SLEPc Krylov–Schur, a Sturm factorisation, a
  factorisation of K̂_ff for the completeness stage);
* ``ccx``: CalculiX 2.20 ``*FREQUENCY, SOLVER=SPOOLES`` on the gmsh mesh written as a
  C3D10 deck (timed from ``ccx`` start to exit; writing the deck is not timed).

fxcb's time is the whole ``fxcb modes`` run (its CLI entry in a fresh process: mesh,
assemble, interfaces, reduce with every check, completeness, outputs, writing the
model file; no XDMF; not the interpreter start-up and imports), its phases from the
model's ``timings_s``.  The elastic frequencies must agree with CalculiX's to 1e-4
(relative; ccx prints 7 significant digits).  Prints the DOFs, time and peak memory per
solver, fxcb's phases, the ratios ccx/block and krylov-schur/block, and the load average.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "examples" / "conrod3d.toml"
BORE = "big_end"


def _spec_data(case: str, size: float, modes: int, eigensolver: str, out: Path) -> dict:
    from fxcb.tomlread import read_toml

    data = read_toml(SPEC, "spec")
    data["mesh"] = {"size": size, "order": 2}
    data["reduction"] = {"method": "normal-modes", "modes": modes, "eigensolver": eigensolver}
    data["output"] = {"file": str(out / f"{case}_{eigensolver}.h5"), "xdmf": False}
    if case == "clamped":
        data["interfaces"] = {"big": data["interfaces"]["big"]}
        data["reference"] = {"conditions": [f"big.{d}" for d in
                                            ("ux", "uy", "uz", "rx", "ry", "rz")]}
    else:
        data.pop("interfaces", None)
        data["reference"] = {"conditions": "mean-axis"}
    return data


def _write_toml(data: dict, path: Path) -> None:
    def val(v: object) -> str:
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        return repr(v)

    lines: list[str] = []

    def table(prefix: str, d: dict) -> None:
        plain = {k: v for k, v in d.items() if not isinstance(v, dict)}
        if prefix:
            lines.append(f"[{prefix}]")
        lines.extend(f"{k} = {val(v)}" for k, v in plain.items())
        for k, v in d.items():
            if isinstance(v, dict):
                table(f"{prefix}.{k}" if prefix else k, v)

    table("", data)
    path.write_text("\n".join(lines) + "\n")


def run_fxcb(case: str, size: float, modes: int, eigensolver: str, tmp: Path) -> dict:
    """``fxcb modes`` (its CLI entry, in this process): wall time, peak RSS, phases,
    frequencies, factorisations and the block solver's work.
    """
    import contextlib
    import io

    from fxcb.cli import main as cli
    from fxcb.la_petsc import FACTORISATIONS
    from fxcb.reduce.petsc import BLOCK_STATS

    spec = tmp / f"{case}_{eigensolver}.toml"
    _write_toml(_spec_data(case, size, modes, eigensolver, tmp), spec)
    buf = io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(buf):
        rc = cli(["modes", str(spec), "--no-xdmf", "--json"])
    wall = time.perf_counter() - t0
    if rc != 0:
        raise SystemExit(f"fxcb modes ({case}, {eigensolver}) exited {rc}")
    out = json.loads(buf.getvalue())
    return {"seconds": wall,
            "peak_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
            "dofs": out["dofs"]["full"], "phases": out.get("timings_s", {}),
            "frequencies_hz": out.get("frequencies_hz"),
            "factorisations": dict(FACTORISATIONS), "block": dict(BLOCK_STATS)}


def write_deck(size: float, case: str, modes: int, path: Path) -> int:
    """The conrod mesh of fxcb (same builder, size and order) as a C3D10 deck; returns
    the number of nodes.  gmsh's tetra10 edge order (01 12 20 30 32 31) becomes
    CalculiX's (12 23 31 14 24 34) by swapping the last two edge nodes.
    """
    import gmsh

    import geometry
    from fxcb import spec as specmod
    from fxcb.pipeline.prechecks import cuts_and_groups
    from geometry.params import spec_params

    data = _spec_data(case, size, modes, "block", path.parent)
    spec = specmod.parse(data, str(path))
    cuts, _ = cuts_and_groups(spec)
    params = spec_params(spec.geometry.kind, spec.geometry.as_dict(), spec.units.system)
    result = geometry.build(spec.geometry.kind, params, size, 2, cuts)
    tags, xyz, _ = gmsh.model.mesh.getNodes()
    xyz = xyz.reshape(-1, 3)
    etags, enodes = gmsh.model.mesh.getElementsByType(11)
    conn = enodes.reshape(-1, 10)[:, [0, 1, 2, 3, 4, 5, 6, 7, 9, 8]]
    used = np.unique(conn)
    bore = np.zeros(0, dtype=np.int64)
    for dim, tag in gmsh.model.getPhysicalGroups(2):
        if gmsh.model.getPhysicalName(dim, tag) == result.groups.get(BORE, BORE) or \
                gmsh.model.getPhysicalName(dim, tag) == BORE:
            bore = np.asarray(gmsh.model.mesh.getNodesForPhysicalGroup(dim, tag)[0])
    gmsh.clear()
    if case == "clamped" and not bore.size:
        raise SystemExit(f"no physical surface {BORE!r} in the conrod mesh")
    mat = spec.material
    where = {int(t): i for i, t in enumerate(tags)}
    with path.open("w") as f:
        f.write("*NODE, NSET=NALL\n")
        for t in used:
            x = xyz[where[int(t)]]
            f.write(f"{int(t)}, {x[0]:.12e}, {x[1]:.12e}, {x[2]:.12e}\n")
        f.write("*ELEMENT, TYPE=C3D10, ELSET=EALL\n")
        for e, row in zip(etags, conn, strict=True):
            f.write(f"{int(e)}, " + ", ".join(str(int(v)) for v in row) + "\n")
        if case == "clamped":
            f.write("*NSET, NSET=BORE\n")
            for j in range(0, bore.size, 8):
                f.write(", ".join(str(int(v)) for v in bore[j:j + 8]) + "\n")
        f.write("*MATERIAL, NAME=STEEL\n*ELASTIC\n"
                f"{mat.youngs_modulus:.12e}, {mat.poissons_ratio}\n"
                f"*DENSITY\n{mat.density:.12e}\n"
                "*SOLID SECTION, ELSET=EALL, MATERIAL=STEEL\n\n*STEP\n"
                f"*FREQUENCY, SOLVER=SPOOLES\n{modes + (6 if case == 'free' else 0)}\n")
        if case == "clamped":
            f.write("*BOUNDARY\nBORE, 1, 3, 0.\n")
        f.write("*END STEP\n")
    return int(used.size)


def run_ccx(case: str, size: float, modes: int, tmp: Path) -> dict:
    """CalculiX on the deck in a child process: wall time, peak RSS, frequencies."""
    deck = tmp / f"ccx_{case}.inp"
    proc = subprocess.run([sys.executable, __file__, "--deck", case, str(size), str(modes),
                           str(deck)], capture_output=True, text=True, env=_env())
    if proc.returncode != 0:
        raise SystemExit(f"writing the deck failed:\n{proc.stderr[-2000:]}")
    nodes = int(proc.stdout.split()[-1])
    # the children so far (fxcb, the deck) set RUSAGE_CHILDREN's max; ccx's own peak is
    # read from /usr/bin/time-like wait4 on its process alone
    t0 = time.perf_counter()
    child = subprocess.Popen(["ccx", "-i", deck.with_suffix("").name], cwd=tmp,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=_env())
    _, status, usage = os.wait4(child.pid, 0)
    wall = time.perf_counter() - t0
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"ccx ({case}) failed: {child.stderr.read()[-2000:] if child.stderr else ''}")
    text = deck.with_suffix(".dat").read_text()
    block = text.split("E I G E N V A L U E   O U T P U T")[1].split("P A R T I C I P")[0]
    rows = re.findall(r"^\s*\d+\s+([-+0-9.Ee]+)\s+([-+0-9.Ee]+)\s+([-+0-9.Ee]+)", block, re.M)
    hz = [float(r[2]) for r in rows][6 if case == "free" else 0:]    # fxcb drops rigid ones
    return {"seconds": wall, "peak_bytes": usage.ru_maxrss * 1024, "dofs": 3 * nodes,
            "phases": {}, "frequencies_hz": hz}


def _env() -> dict[str, str]:
    return {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}


def _peak_fxcb(case: str, size: float, modes: int, eigensolver: str, tmp: Path) -> dict:
    """:func:`run_fxcb` in a process of its own, so that RUSAGE_CHILDREN is its peak."""
    proc = subprocess.run([sys.executable, __file__, "--fxcb", case, str(size), str(modes),
                           eigensolver, str(tmp)], capture_output=True, text=True, env=_env())
    if proc.returncode != 0:
        raise SystemExit(proc.stderr[-3000:])
    return json.loads(proc.stdout)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=float, default=0.0026, help="mesh size [m] (0.0026: ~165k DOFs)")
    ap.add_argument("--modes", type=int, default=12)
    ap.add_argument("--cases", nargs="+", default=["clamped", "free"], choices=["clamped", "free"])
    ap.add_argument("--solvers", nargs="+", default=["block", "krylov-schur", "ccx"],
                    choices=["block", "krylov-schur", "ccx"])
    ap.add_argument("--save", type=Path, help="write the rows as JSON into DIR/normal_modes.json")
    ap.add_argument("--fxcb", nargs=5, help=argparse.SUPPRESS)
    ap.add_argument("--deck", nargs=4, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.fxcb:
        case, size, modes, es, tmp = args.fxcb
        print(json.dumps(run_fxcb(case, float(size), int(modes), es, Path(tmp))))
        return 0
    if args.deck:
        case, size, modes, path = args.deck
        print(write_deck(float(size), case, int(modes), Path(path)))
        return 0
    load0 = os.getloadavg()
    rows = []
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        for case in args.cases:
            res = {}
            for solver in args.solvers:
                print(f"# {case}: {solver} ...", file=sys.stderr, flush=True)
                res[solver] = run_ccx(case, args.size, args.modes, tmp) if solver == "ccx" \
                    else _peak_fxcb(case, args.size, args.modes, solver, tmp)
            rows.append({"case": case, "size": args.size, "modes": args.modes, **res})
    load1 = os.getloadavg()
    for row in rows:
        print(f"\n## {row['case']} ({row['modes']} modes, h = {row['size'] * 1e3:g} mm)")
        print(f"{'solver':14s} {'DOFs':>8s} {'time [s]':>9s} {'peak [GB]':>9s}")
        for s in args.solvers:
            r = row[s]
            print(f"{s:14s} {r['dofs']:8d} {r['seconds']:9.1f} {r['peak_bytes'] / 1e9:9.2f}")
        for s in ("block", "krylov-schur"):
            if s in row:
                ph = row[s]["phases"]
                print(f"  {s} phases [s]: " + ", ".join(f"{k} {v:.1f}" for k, v in ph.items()
                                                          if v >= 0.05))
                print(f"  {s} factorisations: {row[s]['factorisations']}")
        if "block" in row and row["block"]["block"]:
            st = row["block"]["block"]
            entries = st.get("factor_entries", 0)
            print(f"  block solver: {st.get('solves', 0)} right-hand sides in "
                  f"{st.get('blocks', 0)} blocked solves, {st.get('restarts', 0)} restarts; "
                  f"factor {entries:.3g} entries ({entries * 8 / 1e9:.2f} GB)")
        if "block" in row:
            b = row["block"]
            for s in ("ccx", "krylov-schur"):
                if s in row:
                    print(f"  {s} / block: time {row[s]['seconds'] / b['seconds']:.2f}x, "
                          f"peak memory {row[s]['peak_bytes'] / b['peak_bytes']:.2f}x")
            if "ccx" in row:
                fa = np.asarray(b["frequencies_hz"])
                fc = np.asarray(row["ccx"]["frequencies_hz"])
                n = min(fa.size, fc.size)
                el = fc[:n] > 1e-3 * fc[:n].max()
                diff = float(np.max(np.abs(fa[:n][el] - fc[:n][el]) / fc[:n][el]))
                row["ccx_max_rel_diff"] = diff
                print(f"  elastic frequencies, block vs ccx: max relative difference "
                      f"{diff:.1e} (target <= 1e-4){'' if diff <= 1e-4 else '  FAIL'}")
            if "krylov-schur" in row:
                fa = np.asarray(b["frequencies_hz"])
                fk = np.asarray(row["krylov-schur"]["frequencies_hz"])
                el = fk > 1e-3 * fk.max()
                print(f"  block vs krylov-schur: max relative difference "
                      f"{float(np.max(np.abs(fa[el] - fk[el]) / fk[el])):.1e}")
    print(f"\nload average {load0[0]:.2f} before, {load1[0]:.2f} after (2 cores; "
          "OPENBLAS_NUM_THREADS=1, OMP_NUM_THREADS=1)")
    if args.save:
        args.save.mkdir(parents=True, exist_ok=True)
        (args.save / "normal_modes.json").write_text(json.dumps(
            {"rows": rows, "load": [load0, load1]}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
