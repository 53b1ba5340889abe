"""Every reduction method on every component example gives a complete, consistent file
set (issue 9, defect 9.1).  Each docstring names the defect it covers; each failed
before its fix.  Runs go through ``python -m fxcb`` in a subprocess."""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from adversarial.helpers import (
    EXAMPLES,
    base_rod2d,
    example,
)
from runs import reduce_ok


def check_file_set(model: Path, xdmf: Path | None) -> None:
    """A complete, consistent set: the model file loads, its frequencies are the lowest
    eigenvalues of its own (K̄, M̄) (an independent dense solve, scipy.linalg.eigh), the
    XDMF parses as XML, names files of the set that exist, and meshio reads its mesh."""
    import scipy.linalg

    from fxcb import modelio

    body = modelio.load(model)
    r = body.stiffness.shape[0]
    nf = body.frequencies_hz.size
    assert 0 < nf <= r and body.node_basis.shape[2] == r and len(body.coordinate_labels) == r
    w2 = scipy.linalg.eigh(body.stiffness, body.mass, eigvals_only=True)[:nf]
    f = np.sqrt(np.clip(w2, 0, None)) / (2 * np.pi)
    # 1e-6 of the largest retained frequency²: two solves of the same small pencil
    assert np.max(np.abs(f**2 - body.frequencies_hz**2)) <= 1e-6 * np.max(f**2)
    if xdmf is None:
        return
    root = ET.parse(xdmf).getroot()
    grids = root.findall(".//Grid[@GridType='Collection']/Grid")
    assert len(grids) == nf
    # each HDF item names the XDMF's own .h5 (which then exists) or, for what the
    # model file holds (a 3D model's mesh and modes), the model file beside it
    h5 = xdmf.with_suffix(".h5")
    named = {item.text.strip().rsplit(":", 1)[0] for item in root.iter("DataItem")
             if item.get("Format") == "HDF"}
    assert named and named <= {h5.name, model.name}, named
    assert h5.is_file() == (h5.name in named)
    if body.gdim == 2:
        assert named == {h5.name}
    import meshio

    with meshio.xdmf.TimeSeriesReader(str(xdmf)) as reader:
        points, cells = reader.read_points_cells()
        assert points.shape[0] == body.node_coordinates.shape[0]
        assert reader.num_steps == nf

# ----------------------------------------------------------------- 9.1


@pytest.mark.slow
def test_improved_cb_1_file_set_is_complete_and_consistent(tmp_path):
    """9.1: improved-cb-1 on extended_rod2d (only the method changed, coarsened) crashed
    with IndexError in the XDMF writer after writing a model file with 23 coordinates
    and 12 frequencies, and an .h5 without its .xdmf."""
    spec = base_rod2d()
    spec["reduction"]["method"] = "improved-cb-1"
    out = reduce_ok(spec, tmp_path)
    model = tmp_path / "out" / "model.h5"
    check_file_set(model, tmp_path / "out" / "model_modes.xdmf")
    assert out["xdmf"] and (tmp_path / out["xdmf"]).is_file()


def _component_examples() -> list[str]:
    names = []
    for p in sorted(EXAMPLES.glob("*.toml")):
        text = p.read_text()
        if "[geometry]" in text and "[model]" not in text:
            names.append(p.name)
    return names


_COARSE = {  # mesh.size [spec units] giving a few thousand DOFs at P1
    "conrod2d.toml": 6e-3, "conrod3d.toml": 8e-3, "extended_rod2d.toml": 5e-3,
    "extended_rod3d.toml": 6e-3, "rod3d_length_sweep.toml": 6e-3,
    "simply_supported_rod2d.toml": 5e-3, "simply_supported_rod3d.toml": 6e-3,
    "isection_conrod.toml": 8e-3, "bar_geo.toml": 1.2e-2, "bar_msh.toml": 8e-3,
    "bracket_step.toml": 8e-3, "conrod3d_stress.toml": 8e-3, "plate_hole.toml": 1e-2,
}
METHODS = ("normal-modes", "cb", "cb-orthogonal", "improved-cb-1", "improved-cb-2")


def test_every_component_example_is_covered():
    """The method × example matrix below covers every shipped component spec."""
    assert set(_component_examples()) == set(_COARSE)


@pytest.mark.slow
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("name", sorted(_COARSE))
def test_every_method_on_every_example(name, method, tmp_path):
    """9.1: every method through the CLI on every shipped component example gives a
    complete, consistent file set (model file + .xdmf + the .h5 of what the XDMF does
    not read from the model file)."""
    spec = example(name, mesh__size=_COARSE[name], mesh__order=1)
    spec["reduction"]["method"] = method
    spec.setdefault("output", {})["xdmf"] = True
    if spec["geometry"]["kind"] == "file":       # the part file beside the example
        spec["geometry"]["path"] = str(EXAMPLES / spec["geometry"]["path"])
    if method in ("improved-cb-1", "improved-cb-2") and \
            spec.get("reference", {}).get("conditions") == "mean-axis":
        pytest.skip("mean-axis goes with cb, cb-orthogonal or normal-modes")
    spec["reduction"]["fixed_interface_modes"] = min(spec["reduction"].get(
        "fixed_interface_modes", 20), 12)
    spec["reduction"]["modes"] = min(spec["reduction"].get("modes", 8), 8)
    reduce_ok(spec, tmp_path)
    check_file_set(tmp_path / "out" / "model.h5", tmp_path / "out" / "model_modes.xdmf")
