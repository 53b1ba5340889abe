"""The XDMF of a model whose name has XML characters is valid XML (issue 9, defect
9.15).  Runs go through ``python -m fxcb`` in a subprocess."""
from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest
from adversarial.helpers import (
    base_rod2d,
)
from runs import reduce_ok

# ----------------------------------------------------------------- 9.15


@pytest.mark.slow
def test_name_with_xml_characters_gives_valid_xdmf(tmp_path):
    """9.15: a spec name with <, & or " gave an .xdmf that is not valid XML."""
    spec = base_rod2d()
    spec["name"] = 'rod <1> & "two"'
    reduce_ok(spec, tmp_path)
    xdmf = tmp_path / "out" / "model_modes.xdmf"
    root = ET.parse(xdmf).getroot()
    names = [g.get("Name") for g in root.iter("Grid")]
    assert any('rod <1> & "two"' in n for n in names)  # type: ignore[operator]  # set in this case; None fails the test
