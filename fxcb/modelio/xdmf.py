"""Mode shapes as XDMF for ParaView, written from the stored body (h5py + XML; no
solver objects needed, so the file is the same for any number of processes).

``<stem>.xdmf`` + ``<stem>.h5`` hold the mesh (P1 or curved P2 cells, nodes as in the
model file) and one vector field per mode, named ``mode_01_88.85Hz``, as a time
series (one "time" per mode, so ParaView's time slider steps through the modes).
Both files are written to temporaries and renamed.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from fxcb.modelio.body import FlexibleBody
from fxcb.modelio.files import atomic_write

XDMF_CELL = {("triangle", 3): "Triangle", ("triangle", 6): "Triangle_6",
             ("tetrahedron", 4): "Tetrahedron", ("tetrahedron", 10): "Tetrahedron_10"}


def write_modes(body: FlexibleBody, path: str | Path) -> Path:
    """Write ``body``'s mesh and mode shapes as ``path`` (.xdmf) and its .h5."""
    import h5py

    if body.cells.size == 0:
        raise ValueError(f"{body.name}: the model holds no mesh cells to write")
    target = Path(path).with_suffix(".xdmf")
    h5_target = target.with_suffix(".h5")
    if h5_target.exists() and _is_model_file(h5_target):
        raise ValueError(f"{target}: its data file {h5_target.name} would replace a reduced-model "
                         "file; choose another name (e.g. <model>_modes.xdmf)")
    n_nodes, gdim = body.node_coordinates.shape
    xyz = np.zeros((n_nodes, 3))
    xyz[:, :gdim] = body.node_coordinates
    cell_name = XDMF_CELL[(body.cell_type, body.cells.shape[1])]
    r = body.node_basis.shape[2]

    def write_h5(tmp: Path) -> None:
        with h5py.File(tmp, "w") as f:
            f["geometry"] = xyz
            f["topology"] = body.cells.astype(np.int64)
            for j in range(r):
                field = np.zeros((n_nodes, 3))
                field[:, :gdim] = body.node_basis[:, :, j]
                f[f"mode_{j:03d}"] = field

    atomic_write(h5_target, write_h5)
    h5 = h5_target.name
    steps = []
    for j in range(r):
        name = f"mode_{j + 1:02d}_{body.frequencies_hz[j]:.2f}Hz"
        steps.append(f"""      <Grid Name="{name}" GridType="Uniform">
        <xi:include xpointer="xpointer(/Xdmf/Domain/Grid[@Name='mesh']/*[self::Topology or self::Geometry])" />
        <Time Value="{j + 1}" />
        <Attribute Name="mode" AttributeType="Vector" Center="Node">
          <DataItem Dimensions="{n_nodes} 3" Format="HDF">{h5}:/mode_{j:03d}</DataItem>
        </Attribute>
      </Grid>""")
    xml = f"""<?xml version="1.0"?>
<Xdmf Version="3.0" xmlns:xi="http://www.w3.org/2001/XInclude">
  <Domain>
    <Grid Name="mesh" GridType="Uniform">
      <Topology TopologyType="{cell_name}" NumberOfElements="{body.cells.shape[0]}">
        <DataItem Dimensions="{body.cells.shape[0]} {body.cells.shape[1]}" NumberType="Int" Precision="8" Format="HDF">{h5}:/topology</DataItem>
      </Topology>
      <Geometry GeometryType="XYZ">
        <DataItem Dimensions="{n_nodes} 3" Format="HDF">{h5}:/geometry</DataItem>
      </Geometry>
    </Grid>
    <Grid Name="modes of {body.name} ({body.method})" GridType="Collection" CollectionType="Temporal">
{chr(10).join(steps)}
    </Grid>
  </Domain>
</Xdmf>
"""
    return atomic_write(target, lambda tmp: tmp.write_text(xml))


def _is_model_file(path: Path) -> bool:
    import h5py

    try:
        with h5py.File(path, "r") as f:
            return "schema_version" in f.attrs
    except OSError:
        return False
