"""Shared fixtures.  Reference numbers come from the paper's beam example
(fxcb/data/paper_beam.json, transcribed from Wang, Niu & Feng 2023, Tables 1–4 and the
converged static displacements of Section 4) or from closed forms derived in the tests."""
import json
import sys
from importlib import resources
from pathlib import Path

import pytest

# tests/ holds the helpers every test folder imports (``from paths import ROOT``,
# ``from adversarial.helpers import ...``, ``from pngcheck import assert_png``): it is
# on sys.path whichever folder a test sits in.  No folder of tests/ may be named like a
# package (tests/test_tests_layout.py): on sys.path it would shadow it.
_TESTS = str(Path(__file__).resolve().parent)
if _TESTS in sys.path:
    sys.path.remove(_TESTS)
sys.path.insert(0, _TESTS)

from fxcb.beam1d import assemble, paper_beam  # noqa: E402


@pytest.fixture(scope="session")
def paper_ref():
    return json.loads(resources.files("fxcb.data").joinpath("paper_beam.json").read_text())


@pytest.fixture(scope="session")
def beam():
    return assemble(paper_beam())
