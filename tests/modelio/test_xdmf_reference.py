"""The mode-shape XDMF of ``fxcb reduce`` points into the model file.

The part is the stress conrod of examples/conrod3d_stress.toml at mesh.size = 8 mm
(improved-cb-2: the basis columns are the modes).  Each HDF item of the XDMF is
resolved here with h5py and the XML alone — the file named relative to the .xdmf, the
XDMF HyperSlab (start, stride, count) applied by this test — and compared with the
body held in memory, which is the reference: the values must be equal bit for bit
(a reference copies nothing and computes nothing).
"""
from __future__ import annotations

import dataclasses
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from paths import ROOT

pytest.importorskip("dolfinx")



@pytest.fixture(scope="module")
def body():
    from fxcb import spec as S
    from fxcb.pipeline.component import build_component, to_body

    data = tomllib.loads((ROOT / "examples" / "conrod3d_stress.toml").read_text())
    spec = S.parse(S.with_overrides(data, {"mesh.size": 0.008, "output.xdmf": False}))
    return to_body(build_component(spec, prestress=False))


def _resolve(item: ET.Element, xdmf: Path) -> np.ndarray:
    """The array of an XDMF DataItem: HDF (file relative to the .xdmf), XML or a
    HyperSlab of them."""
    import h5py

    dims = tuple(int(d) for d in item.get("Dimensions", "").split())
    if item.get("ItemType") == "HyperSlab":
        sel, data = list(item)
        start, stride, count = _resolve(sel, xdmf).reshape(3, -1)
        full = _resolve(data, xdmf)
        idx = tuple(slice(a, a + s * n, s) for a, s, n in zip(start, stride, count, strict=True))
        out = full[idx]
        assert out.shape == dims
        return out
    if item.get("Format") == "XML":
        return np.array(item.text.split(), dtype=np.int64).reshape(dims)
    assert item.get("Format") == "HDF"
    name, dataset = item.text.strip().rsplit(":", 1)
    with h5py.File(xdmf.parent / name, "r") as f:
        out = f[dataset][()]
    assert out.shape == dims, (item.text, out.shape, dims)
    return out


def _grids(xdmf: Path):
    root = ET.parse(xdmf).getroot()
    mesh = root.find(".//Grid[@Name='mesh']")
    steps = root.findall(".//Grid[@GridType='Collection']/Grid")
    return mesh, steps


def test_the_xdmf_points_into_the_model_file(body, tmp_path):
    """Geometry, topology and every mode are the model file's own datasets; the .h5
    holds only the derived stress/strain tensors and von Mises; the model file is
    named relative to the .xdmf (as ``fxcb reduce`` writes them, beside it)."""
    from fxcb.modelio.xdmf import mode_shapes, write_model_and_modes

    model = tmp_path / "m.h5"
    xdmf = tmp_path / "m_modes.xdmf"
    written = write_model_and_modes(body, model, xdmf)
    assert [p.name for p in written] == ["m.h5", "m_modes.h5", "m_modes.xdmf"]
    mesh, steps = _grids(xdmf)
    topo = mesh.find("Topology/DataItem")
    geom = mesh.find("Geometry/DataItem")
    assert topo.text.strip() == "m.h5:/modes/cells"
    assert geom.text.strip() == "m.h5:/modes/node_coordinates"
    np.testing.assert_array_equal(_resolve(topo, xdmf), body.cells)
    np.testing.assert_array_equal(_resolve(geom, xdmf), body.node_coordinates)
    shapes, freqs = mode_shapes(body)
    assert len(steps) == freqs.size == body.node_basis.shape[2]
    for j, step in enumerate(steps):
        mode = step.find("Attribute[@Name='mode']/DataItem")
        assert mode.get("ItemType") == "HyperSlab"
        np.testing.assert_array_equal(_resolve(mode, xdmf)[:, :, 0], shapes[:, :, j])
        for name in ("stress", "von_mises", "strain"):        # copied: derived fields
            item = step.find(f"Attribute[@Name='{name}']/DataItem")
            assert item.text.strip().startswith("m_modes.h5:/")
            assert _resolve(item, xdmf).shape[0] == body.node_coordinates.shape[0]
    import h5py

    with h5py.File(tmp_path / "m_modes.h5", "r") as f:
        assert "geometry" not in f and "topology" not in f
        assert not any(k.startswith("mode_") for k in f)


def test_the_model_file_is_named_relative_to_the_xdmf(body, tmp_path):
    """An XDMF in another directory than its model file names it by a relative path."""
    from fxcb import modelio
    from fxcb.modelio.files import atomic_write_set
    from fxcb.modelio.xdmf import mode_shapes, modes_members

    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    modelio.write(body, tmp_path / "a" / "m.h5")
    xdmf = tmp_path / "b" / "v.xdmf"
    atomic_write_set(modes_members(body, xdmf, model=tmp_path / "a" / "m.h5"))
    mesh, steps = _grids(xdmf)
    geom = mesh.find("Geometry/DataItem")
    assert geom.text.strip() == "../a/m.h5:/modes/node_coordinates"
    np.testing.assert_array_equal(_resolve(geom, xdmf), body.node_coordinates)
    last = steps[-1].find("Attribute[@Name='mode']/DataItem")
    np.testing.assert_array_equal(_resolve(last, xdmf)[:, :, 0], mode_shapes(body)[0][:, :, -1])


def test_a_model_without_stress_needs_no_h5_and_meshio_reads_its_mesh(body, tmp_path):
    meshio = pytest.importorskip("meshio")
    from fxcb.modelio.xdmf import write_model_and_modes

    plain = dataclasses.replace(body, stress_shapes=None, stress_components=(),
                                strain_shapes=None, strain_components=(), material={})
    written = write_model_and_modes(plain, tmp_path / "m.h5", tmp_path / "m_modes.xdmf")
    assert [p.name for p in written] == ["m.h5", "m_modes.xdmf"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.h5", "m_modes.xdmf"]
    with meshio.xdmf.TimeSeriesReader(str(tmp_path / "m_modes.xdmf")) as reader:
        points, cells = reader.read_points_cells()
    np.testing.assert_array_equal(points, body.node_coordinates)
    assert cells[0].type == "tetra10"
    np.testing.assert_array_equal(cells[0].data, body.cells)


def test_cb_modes_are_computed_and_copied(body, tmp_path):
    """For cb the basis columns are not modes (node_basis A): they are written to the
    .h5, the mesh still read from the model file."""
    from fxcb.modelio.xdmf import mode_shapes, write_model_and_modes

    cb = dataclasses.replace(body, method="cb", stress_shapes=None, stress_components=(),
                             strain_shapes=None, strain_components=(), material={})
    write_model_and_modes(cb, tmp_path / "m.h5", tmp_path / "m_modes.xdmf")
    mesh, steps = _grids(tmp_path / "m_modes.xdmf")
    assert mesh.find("Geometry/DataItem").text.strip() == "m.h5:/modes/node_coordinates"
    shapes, _ = mode_shapes(cb)
    for j, step in enumerate(steps):
        item = step.find("Attribute[@Name='mode']/DataItem")
        assert item.text.strip().startswith("m_modes.h5:/")
        np.testing.assert_allclose(_resolve(item, tmp_path / "m_modes.xdmf"), shapes[:, :, j],
                                   rtol=0, atol=0)


def test_write_modes_alone_still_copies(body, tmp_path):
    """Without a model file in the set the XDMF is self-contained, as before."""
    from fxcb.modelio.xdmf import write_modes

    xdmf = write_modes(body, tmp_path / "m_modes.xdmf")
    mesh, _ = _grids(xdmf)
    assert mesh.find("Geometry/DataItem").text.strip() == "m_modes.h5:/geometry"
