"""The whole product of the generated suite (tests/valid: 64 800 cases) through the checks
fxcb makes before meshing, against the documented rules.

For every case: its spec (``tests/valid/cases.py:spec_of``) is parsed
(:func:`fxcb.spec.parse`) and given the checks that need no mesh
(:func:`fxcb.pipeline.prechecks.early_reference_check`); the verdict (accepted, or
refused with one line naming a key) is compared with :func:`expected_refusal`, the
rules written from the documentation, not from the code.  A case passes when both
accept it, or both refuse it and the line names one of the rule's keys.  Nothing is
meshed or reduced here: that the accepted cases also reduce is the sampled tier's and
``benchmarks/valid_full.py``'s part.

Writes DIR/rules.json (counts, every disagreement) and DIR/rules.md (counts per rule
and per refusal line, the disagreements).

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/valid_rules.py [--out results/valid]
"""
from __future__ import annotations

import argparse
import collections
import json
import re
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from valid.cases import (  # noqa: E402
    expected_refusal,
    judge_before_meshing,
    product,
    write_matrices,
    write_p2_msh,
)


def main(argv: list[str] | None = None) -> int:
    """Run every case of the product; print and write the counts."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "valid")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    counts: collections.Counter[str] = collections.Counter()
    lines: collections.Counter[str] = collections.Counter()
    wrong: list[dict[str, object]] = []
    with tempfile.TemporaryDirectory(prefix="fxcb_rules_") as tmp:
        work = Path(tmp)
        write_p2_msh(work)
        mats = write_matrices(work / "matrices")
        for n, case in enumerate(product()):
            what, got = judge_before_meshing(case, work, mats)
            if what == "accepted":
                counts["accepted, as the rules say"] += 1
            elif what == "refused" and got is not None:
                counts["refused naming the rule's key"] += 1
                lines[re.sub(r" \[.*\]$", "", got)] += 1
            else:
                counts["disagreement"] += 1
                wrong.append({"case": case.name, "expected": list(expected_refusal(case) or ()),
                              "got": got})
            if (n + 1) % 5000 == 0:
                print(f"[{time.perf_counter() - t0:6.0f} s] {n + 1} cases, "
                      f"{counts['disagreement']} disagreements", flush=True)
    total = sum(counts.values())
    wall = time.perf_counter() - t0
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "rules.json").write_text(json.dumps(
        {"cases": total, "counts": dict(counts), "wall_s": wall,
         "refusal_lines": dict(lines.most_common()), "disagreements": wrong}, indent=1))
    md = [f"# The generated suite's whole product through the pre-mesh checks ({total} cases)",
          "", "`OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/valid_rules.py`: each "
          "case's spec parsed and checked before meshing, against the documented rules "
          "(`tests/valid/cases.py:expected_refusal`).", ""]
    md += [f"- {k}: {v}" for k, v in counts.most_common()] + [f"- wall time: {wall:.0f} s", ""]
    md += ["## Refusal lines (key and reason)", "", "| cases | line |", "|---:|---|"]
    md += [f"| {v} | {k.replace('|', '/')} |" for k, v in lines.most_common()]
    md += ["", "## Disagreements", ""]
    md += [f"- {w['case']}: expected {w['expected'] or 'accepted'}, got "
           f"{w['got'] or 'accepted'}" for w in wrong[:200]] or ["none"]
    (args.out / "rules.md").write_text("\n".join(md) + "\n")
    print("\n".join(md[:8 + len(counts)]))
    return 0 if not wrong else 1


if __name__ == "__main__":
    sys.exit(main())
