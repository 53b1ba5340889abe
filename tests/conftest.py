"""Shared fixtures.  Reference numbers come from the paper's beam example
(fxcb/data/paper_beam.json, transcribed from Wang, Niu & Feng 2023, Tables 1–4 and the
converged static displacements of Section 4) or from closed forms derived in the tests."""
import json
from importlib import resources

import pytest

from fxcb.beam1d import assemble, paper_beam


@pytest.fixture(scope="session")
def paper_ref():
    return json.loads(resources.files("fxcb.data").joinpath("paper_beam.json").read_text())


@pytest.fixture(scope="session")
def beam():
    return assemble(paper_beam())
