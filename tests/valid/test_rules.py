"""The whole product of the generated suite (64 800 cases) through the checks fxcb makes
before meshing: each case is accepted exactly when the documented rules
(:func:`valid.cases.expected_refusal`, written from the README's refused combinations,
not from the code) accept it, and otherwise refused with one line naming a key of the
rule it breaks.  No case is meshed; that accepted cases reduce is the sampled tier's
part (test_sampled.py) and benchmarks/valid_full.py's.
"""
from __future__ import annotations

import pytest

pytest.importorskip("dolfinx")

from valid.cases import (  # noqa: E402
    judge_before_meshing,
    product,
    write_matrices,
    write_p2_msh,
)


@pytest.mark.slow
def test_every_case_of_the_product_is_judged_before_meshing_as_the_rules_say(tmp_path):
    write_p2_msh(tmp_path)
    mats = write_matrices(tmp_path / "matrices")
    verdicts = {"accepted": 0, "refused": 0, "disagreement": 0}
    wrong = []
    for case in product():
        what, line = judge_before_meshing(case, tmp_path, mats)
        verdicts[what] += 1
        if what == "disagreement":
            wrong.append((case.name, line))
    assert not wrong, f"{len(wrong)} cases judged against the rules, e.g. {wrong[:3]}"
    assert verdicts["accepted"] + verdicts["refused"] == 64800 and verdicts["accepted"] > 20000
