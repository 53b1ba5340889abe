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
    expected_refusal,
    names_a_key,
    premesh_verdict,
    product,
    spec_of,
    write_matrices,
    write_p2_msh,
)


@pytest.mark.slow
def test_every_case_of_the_product_is_judged_before_meshing_as_the_rules_say(tmp_path):
    write_p2_msh(tmp_path)
    mats = write_matrices(tmp_path / "matrices")
    wrong, accepted, refused = [], 0, 0
    for case in product():
        spec = spec_of(case, tmp_path / "model", mats if case.geometry == "matrices" else None)
        got = premesh_verdict(spec, str(tmp_path / "spec.toml"))
        want = expected_refusal(case)
        if want is None and got is None:
            accepted += 1
        elif want is not None and got is not None and names_a_key(got, want):
            refused += 1
        else:
            wrong.append((case.name, want, got))
    assert not wrong, f"{len(wrong)} cases judged against the rules, e.g. {wrong[:3]}"
    assert accepted + refused == 64800 and accepted > 20000
