"""The stored model: HDF5 round trip and its errors, XDMF mode shapes, ``reduce --json``.

Reference numbers: the model's own shapes are compared only with themselves after a
round trip (exact equality is the contract of ``FlexibleBody.equals``); counts come
from the stored body's arrays; the 1D reference printed by the CLI is checked against
the paper's Table 3 (fxcb/data/paper_beam.json).
"""
from __future__ import annotations

import json
import tomllib
from importlib import resources

import numpy as np
import pytest
from paths import EXAMPLES

pytest.importorskip("dolfinx")
h5py = pytest.importorskip("h5py")

from fxcb import modelio  # noqa: E402
from fxcb import spec as S  # noqa: E402
from fxcb.pipeline.component import build_component, to_body  # noqa: E402

PAPER = json.loads(resources.files("fxcb.data").joinpath("paper_beam.json").read_text())
SMALL = {"mesh.size": 2.75e-3, "reduction.modes": 6}  # extended_rod2d, 2 P2 cells across


@pytest.fixture(scope="module")
def body():
    data = tomllib.loads((EXAMPLES / "extended_rod2d.toml").read_text())
    cm = build_component(S.parse(S.with_overrides(data, SMALL)))
    return to_body(cm)


@pytest.mark.slow
def test_round_trip_is_exact(body, tmp_path):
    """write → load gives a body equal in every field (arrays elementwise, exactly)."""
    path = modelio.write(body, tmp_path / "m.h5")
    assert path == tmp_path / "m.h5"
    assert [p.name for p in tmp_path.iterdir()] == ["m.h5"]  # no temporary left behind
    back = modelio.load(path)
    assert back.equals(body)
    assert back.node_basis.shape == (body.node_coordinates.shape[0], 2, 6)


def test_other_schema_version_is_refused(body, tmp_path):
    path = modelio.write(body, tmp_path / "m.h5")
    with h5py.File(path, "r+") as f:
        f.attrs["schema_version"] = modelio.SCHEMA_VERSION + 1
    with pytest.raises(ValueError, match="schema_version"):
        modelio.load(path)


def test_missing_file_names_the_path(tmp_path):
    missing = tmp_path / "absent.h5"
    with pytest.raises(FileNotFoundError, match="absent.h5"):
        modelio.load(missing)


def test_non_hdf5_file_is_a_value_error(tmp_path):
    bogus = tmp_path / "text.h5"
    bogus.write_text("not an HDF5 file\n")
    with pytest.raises(ValueError, match="text.h5"):
        modelio.load(bogus)


def test_xdmf_modes_readable_by_meshio(body, tmp_path):
    """One temporal step per mode, each with one 3-vector field on the mesh nodes;
    points and cells as in the stored body (P2 triangles: triangle6)."""
    meshio = pytest.importorskip("meshio")
    from fxcb.modelio.xdmf import write_modes

    xdmf = write_modes(body, tmp_path / "modes.xdmf")
    assert xdmf.suffix == ".xdmf" and xdmf.with_suffix(".h5").is_file()
    n_nodes, r = body.node_coordinates.shape[0], body.node_basis.shape[2]
    with meshio.xdmf.TimeSeriesReader(str(xdmf)) as reader:
        points, cells = reader.read_points_cells()
        assert points.shape == (n_nodes, 3)
        np.testing.assert_array_equal(points[:, :2], body.node_coordinates)
        assert len(cells) == 1 and cells[0].type == "triangle6"
        assert cells[0].data.shape == body.cells.shape
        assert reader.num_steps == r
        for k in range(r):
            _t, point_data, _cell_data = reader.read_data(k)
            assert list(point_data) == ["mode"]
            field = point_data["mode"]
            assert field.shape == (n_nodes, 3)
            np.testing.assert_array_equal(field[:, :2], body.node_basis[:, :, k])
            assert np.all(field[:, 2] == 0.0)


@pytest.mark.slow
def test_cli_reduce_json(tmp_path, capsys):
    """``fxcb reduce SPEC --out FILE --json``: exit 0, the file exists and loads, and
    stdout is one JSON object with the documented keys.  The 1D reference it prints
    (the extended configuration) is checked against the paper's Table 3
    normal_mode_simply_supported column: the 48-element 1D frame and the paper's
    12-element one differ by ≤ 0.1 % (Hermite elements converge as h⁴), so 0.5 %."""
    from fxcb.cli import main

    text = (EXAMPLES / "extended_rod2d.toml").read_text()
    assert "size = 1.4e-3 " in text
    spec_path = tmp_path / "small.toml"
    spec_path.write_text(text.replace("size = 1.4e-3 ", "size = 2.75e-3 "))
    out = tmp_path / "m.h5"
    assert main(["reduce", str(spec_path), "--out", str(out), "--json", "--no-xdmf"]) == 0
    summary = json.loads(capsys.readouterr().out)
    for key in ("method", "frequencies_hz", "reference_1d_hz", "dofs", "timings_s", "output"):
        assert key in summary, key
    assert summary["method"] == "improved-cb-2"
    assert summary["output"] == str(out) and out.is_file()
    stored = modelio.load(out)
    np.testing.assert_array_equal(summary["frequencies_hz"], stored.frequencies_hz)
    assert summary["dofs"]["reduced"] == stored.stiffness.shape[0]
    assert set(summary["timings_s"]) >= {"mesh", "assemble", "reduce", "write"}
    paper = PAPER["table3_extended_hz"]["normal_mode_simply_supported"][:4]
    np.testing.assert_allclose(summary["reference_1d_hz"][:4], paper, rtol=5e-3)
