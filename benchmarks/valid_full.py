"""The product run of the generated suite (tests/valid): every case of the product of
valid features (``--full``: 9·3·2·5·5·2·2·6·2 = 64 800 cases), or a seeded random
sample of it (``--limit N``, default 200), each reduced by ``fxcb reduce --json`` and
judged like the sampled tier (tests/valid/cases.py: exit 0 with a complete, verified
file set, or exit 2 with one line naming the key of a genuinely invalid combination).

Writes DIR/summary.json (every case: its values, exit status, error line, problems,
seconds) and DIR/summary.md (counts, every refusal with its reason, every failure).

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/valid_full.py [--limit N | --full]
        [--out results/valid] [--seed 19] [--subprocess [--timeout S]]
"""
from __future__ import annotations

import argparse
import collections
import json
import random
import sys
import tempfile
import time
from dataclasses import asdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from valid.cases import (  # noqa: E402
    Outcome,
    expected_refusal,
    product,
    run_case,
    write_matrices,
    write_p2_msh,
)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--full", action="store_true", help="every case of the product")
    ap.add_argument("--limit", type=int, default=200, help="random sample size")
    ap.add_argument("--seed", type=int, default=19)
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "valid")
    ap.add_argument("--subprocess", action="store_true",
                    help="one python -m fxcb process per case (isolated, ~2 s slower)")
    ap.add_argument("--timeout", type=float, default=600.0,
                    help="seconds per case with --subprocess (a case over it fails)")
    args = ap.parse_args(argv)
    cases = list(product())
    total = len(cases)
    if not args.full:
        cases = random.Random(args.seed).sample(cases, min(args.limit, total))
    args.out.mkdir(parents=True, exist_ok=True)
    outcomes: list[Outcome] = []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="fxcb_valid_") as tmp:
        work = Path(tmp)
        write_p2_msh(work)
        mats = write_matrices(work / "matrices") if any(
            c.geometry == "matrices" for c in cases) else None
        for n, case in enumerate(cases):
            out = work / f"case{n}"
            o = run_case(case, out, mats if case.geometry == "matrices" else None,
                         subprocess_run=args.subprocess, timeout=args.timeout)
            outcomes.append(o)
            mark = "ok" if not o.problems else "FAIL"
            print(f"[{n + 1}/{len(cases)} {time.perf_counter() - t0:7.1f} s] {mark} "
                  f"{case.name} exit {o.code} {o.seconds:.1f} s"
                  + (f" {o.problems}" if o.problems else ""), flush=True)
            for p in sorted(out.rglob("*"), reverse=True):   # keep the disk small
                p.unlink() if p.is_file() else p.rmdir()
    write_summary(args.out, outcomes, total, args, time.perf_counter() - t0)
    return 0 if all(not o.problems for o in outcomes) else 1


def write_summary(out: Path, outcomes: list[Outcome], total: int, args: argparse.Namespace,
                  wall: float) -> None:
    passed = [o for o in outcomes if not o.problems]
    refused = [o for o in outcomes if o.code == 2]
    failed = [o for o in outcomes if o.problems]
    data = {
        "product_size": total, "cases": len(outcomes), "passed": len(passed),
        "failed": len(failed), "reduced": sum(o.code == 0 for o in outcomes),
        "refused": len(refused), "mode": "full" if args.full else f"sample {args.limit}",
        "seed": args.seed, "wall_s": wall,
        "outcomes": [{**asdict(o.case), "exit": o.code, "error": o.error,
                      "problems": list(o.problems), "seconds": round(o.seconds, 2),
                      "expected_refusal": expected_refusal(o.case)} for o in outcomes],
    }
    (out / "summary.json").write_text(json.dumps(data, indent=1))
    reasons = collections.Counter(o.error.split(":", 3)[2].strip() if o.error.count(":") >= 2
                                  else o.error for o in refused)
    lines = [f"# Generated suite, product run ({data['mode']} of {total} cases)", "",
             f"- cases run: {len(outcomes)}, passed: {len(passed)}, failed: {len(failed)}",
             f"- reduced (exit 0): {data['reduced']}, refused (exit 2): {len(refused)}",
             f"- wall time: {wall:.0f} s", "",
             "## Refusals by key", ""]
    lines += [f"- {n} × `{k}`" for k, n in reasons.most_common()]
    lines += ["", "## Every refusal", "", "| case | error line |", "|---|---|"]
    lines += [f"| {o.case.name} | {o.error.replace('|', '/')} |" for o in refused]
    lines += ["", "## Failures", ""]
    lines += [f"- {o.case.name}: exit {o.code}; {'; '.join(o.problems)}" for o in failed] or \
        ["none"]
    (out / "summary.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    sys.exit(main())
