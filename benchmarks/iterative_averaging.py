"""reduction.solver = "iterative" with averaging (RBE3-like) couplings, by phase: GAMG
built on the coupled K̂_ii itself (the path before issue 19's fix, ``baseline``)
against GAMG on the sparse K̂_P corrected by Woodbury for the dense surface blocks
(:class:`fxcb.la_petsc.LowRankCorrected`, ``fixed``), in one run on this machine.

Each case is a spec of the generated suite (tests/valid/cases.py), reduced by
``fxcb reduce --json`` in its own process (one rank, OPENBLAS_NUM_THREADS=1), with a
wall-time cap: a baseline over it is reported as "> cap".  The baseline is the same
code with :func:`fxcb.constrain.petsc.preconditioning_stiffness` returning None (no
K̂_P: plain GAMG on K̂_ii, exactly the old path).  Writes
results/benchmarks/iterative_averaging.{json,md}: per case and variant the phase
timings fxcb reports (``timings_s``), the CG iterations per K_ii solve, and the ratios.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/iterative_averaging.py [--cap 600]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

#: (geometry, interfaces, coupling, reference, method, order, solver, output, units)
CASES = [
    ("conrod3d", 2, "averaging", "clamped", "cb-orthogonal", 1, "iterative", "none", "SI"),
    ("conrod3d", 2, "rigid", "clamped", "cb-orthogonal", 1, "iterative", "none", "SI"),
    ("conrod3d", 2, "averaging", "clamped", "cb-orthogonal", 2, "iterative", "none", "SI"),
    ("conrod3d", 2, "rigid", "clamped", "cb-orthogonal", 2, "iterative", "none", "SI"),
    ("conrod3d", 2, "averaging", "clamped", "cb-orthogonal", 2, "iterative", "none",
     "mm-t-s"),
    ("msh-p2", 2, "averaging", "clamped", "cb-orthogonal", 2, "iterative", "none", "mm-t-s"),
]
PHASES = ("interfaces", "preconditioner", "static modes", "fixed-interface eigen",
          "verification", "reduce")


def one(values: list[str], work: Path, baseline: bool) -> dict:
    """Reduce one case in this process; its timings and CG counts."""
    import contextlib
    import io

    from adversarial.helpers import dump_toml
    from valid.cases import Case, spec_of, write_p2_msh

    import fxcb.constrain.petsc as cpetsc
    from fxcb.cli import main
    from fxcb.la_petsc import KRYLOV

    if baseline:
        cpetsc.preconditioning_stiffness = lambda _k, _c: None   # type: ignore[assignment]
    case = Case(values[0], int(values[1]), values[2], values[3], values[4], int(values[5]),
                values[6], values[7], values[8])
    work.mkdir(parents=True, exist_ok=True)
    write_p2_msh(work)
    spec = spec_of(case, work / "model")
    spec["output"]["xdmf"] = False
    path = work / "spec.toml"
    path.write_text(dump_toml(spec))
    out, err = io.StringIO(), io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["reduce", str(path), "--json"])
    wall = time.perf_counter() - t0
    if code != 0:
        return {"code": code, "error": err.getvalue()[-500:]}
    summary = json.loads(out.getvalue())
    solves = KRYLOV["fxcb_kii_solves"]
    return {"code": 0, "wall_s": wall, "timings_s": summary.get("timings_s", {}),
            "n_dofs": summary.get("dofs"), "kii_solves": solves,
            "kii_iterations_per_solve": KRYLOV["fxcb_kii_iterations"] / solves if solves else 0,
            "frequencies_hz": summary.get("frequencies_hz")}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cap", type=float, default=600.0, help="seconds per reduction")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "benchmarks")
    ap.add_argument("--only", help="run only the cases whose name contains this; the "
                    "other rows of an earlier JSON are kept")
    ap.add_argument("--one", nargs=9, help=argparse.SUPPRESS)
    ap.add_argument("--work", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--baseline", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        print(json.dumps(one(args.one, args.work, args.baseline)))
        return 0
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    rows = []
    old = args.out / "iterative_averaging.json"
    if args.only and old.is_file():
        rows = [r for r in json.loads(old.read_text()) if args.only not in r["case"]]
    with tempfile.TemporaryDirectory(prefix="fxcb_avg_") as tmp:
        for n, values in enumerate(CASES):
            if args.only and args.only not in "-".join(map(str, values)):
                continue
            for variant in ("baseline", "fixed"):
                if values[2] == "rigid" and variant == "baseline":
                    continue            # no surface fill: both variants are one path
                cmd = [sys.executable, __file__, "--one", *map(str, values),
                       "--work", str(Path(tmp) / f"{n}-{variant}")]
                if variant == "baseline":
                    cmd.append("--baseline")
                t0 = time.perf_counter()
                try:
                    r = subprocess.run(cmd, capture_output=True, text=True, timeout=args.cap,
                                       env=env)
                    res = json.loads(r.stdout.strip().splitlines()[-1]) if r.returncode == 0 \
                        else {"code": r.returncode, "error": r.stderr[-500:]}
                except subprocess.TimeoutExpired:
                    res = {"code": -1, "error": f"over the cap of {args.cap:g} s"}
                res |= {"case": "-".join(map(str, values)), "variant": variant,
                        "process_s": time.perf_counter() - t0}
                rows.append(res)
                print(json.dumps({k: res.get(k) for k in ("case", "variant", "code",
                                                          "wall_s", "kii_iterations_per_solve")}),
                      flush=True)
    order = ["-".join(map(str, v)) for v in CASES]
    rows.sort(key=lambda r: (order.index(r["case"]) if r["case"] in order else len(order),
                             r["variant"] != "baseline"))
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "iterative_averaging.json").write_text(json.dumps(rows, indent=1))
    (args.out / "iterative_averaging.md").write_text(_table(rows, args.cap))
    return 0


def _table(rows: list[dict], cap: float) -> str:
    lines = ["# Iterative solver with averaging couplings, by phase (one run)", "",
             "`OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/iterative_averaging.py`; "
             "baseline = GAMG on K̂_ii (before the fix), fixed = GAMG on K̂_P + Woodbury. "
             f"Seconds; a reduction over {cap:g} s is stopped.", "",
             "| case | variant | coupled DOFs | " + " | ".join(PHASES) +
             " | wall | CG its / K_ii solve |",
             "|---|---|---|" + "---|" * len(PHASES) + "---|---|"]
    for r in rows:
        if r.get("code") != 0:
            lines.append(f"| {r['case']} | {r['variant']} | | " + " | ".join("" for _ in PHASES)
                         + f" | {r['error'].strip().splitlines()[-1] if r.get('error') else ''}"
                         " | |")
            continue
        t = r["timings_s"]
        dofs = (r.get("n_dofs") or {}).get("coupled", "")
        lines.append(f"| {r['case']} | {r['variant']} | {dofs} | "
                     + " | ".join(f"{t.get(p, 0.0):.2f}" for p in PHASES)
                     + f" | {r['wall_s']:.1f} | {r['kii_iterations_per_solve']:.1f} |")
    lines += ["", "Ratios (baseline / fixed, the reduce stage):", ""]
    by = {(r["case"], r["variant"]): r for r in rows}
    for case in dict.fromkeys(r["case"] for r in rows):
        b, f = by.get((case, "baseline")), by.get((case, "fixed"))
        if b is None or f is None or f.get("code") != 0:
            continue
        if b.get("code") == 0:
            ratio = b["timings_s"]["reduce"] / f["timings_s"]["reduce"]
            lines.append(f"- {case}: {ratio:.1f}×")
        else:
            lines.append(f"- {case}: > {cap / f['timings_s']['reduce']:.0f}× "
                         f"(baseline over {cap:g} s)")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
