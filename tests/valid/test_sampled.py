"""The sampled tier of the generated suite: a pairwise covering array over the
dimensions of :data:`valid.cases.DIMENSIONS` (every pair of values of every two
dimensions in at least one case, in a valid one wherever one exists).  Each case exits
0 with a complete, verified file set, or — when the combination is genuinely invalid
by the documented rules (:func:`valid.cases.expected_refusal`) — exits 2 with one line
naming the key.  The oracle of validity is the rule table, written from the
documentation, not the code's own answer."""
from __future__ import annotations

import pytest

from valid.cases import pairwise, run_case, write_matrices, write_p2_msh

CASES = pairwise()


@pytest.fixture(scope="session")
def matrices(tmp_path_factory):
    return write_matrices(tmp_path_factory.mktemp("matrices"))


@pytest.fixture(scope="session", autouse=True)
def p2_msh(tmp_path_factory):
    return write_p2_msh(tmp_path_factory.mktemp("msh"))


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_generated_case(case, tmp_path, request):
    mats = request.getfixturevalue("matrices") if case.geometry == "matrices" else None
    outcome = run_case(case, tmp_path, mats)
    assert not outcome.problems, (outcome.problems, outcome.error)
