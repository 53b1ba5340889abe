"""Mode shapes as XDMF for ParaView, written from the stored body (h5py + XML; no
solver objects needed, so the file is the same for any number of processes).

``<stem>.xdmf`` + ``<stem>.h5`` hold the mesh (P1 or curved P2 cells, nodes as in the
model file) and one vector field per mode, named ``mode_01_88.85Hz``, as a time
series (one "time" per mode, so ParaView's time slider steps through the modes).
For cb and improved-cb-1, whose coordinates are not modes, the modes are those of the
reduced pair (K̄, M̄).  With stress shapes (``output.stress``) each step also holds
``stress``, the full symmetric 3 × 3 tensor of the mode (row-major xx, xy, xz, yx, …;
σ_zz = σ_xz = σ_yz = 0 in 2D plane stress) [stress unit of the model], and
``von_mises`` of that mode alone, for viewing only (von Mises is not linear in the
modal coordinates).  With strain shapes (schema 3) each step also holds ``strain``, the
full symmetric 3 × 3 strain tensor of the mode (tensor components, same row-major
order; in 2D plane stress ε_zz is the out-of-plane strain, ε_xz = ε_yz = 0) [1].
Both files (and, through :func:`write_model_and_modes`, the model
file) are one set: written to temporaries, then all renamed.
"""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from xml.sax.saxutils import escape

import numpy as np

from fxcb.modelio.body import FlexibleBody
from fxcb.modelio.files import atomic_write_set, bytes_writer

XDMF_CELL = {("triangle", 3): "Triangle", ("triangle", 6): "Triangle_6",
             ("tetrahedron", 4): "Tetrahedron", ("tetrahedron", 10): "Tetrahedron_10"}


ORTHOGONAL = ("normal-modes", "cb-orthogonal", "improved-cb-2")
"""Methods whose coordinates are the M-orthonormal modes themselves (K̄ = diag ω², M̄ = I)."""


_POINTER = "xpointer(/Xdmf/Domain/Grid[@Name='mesh']/*[self::Topology or self::Geometry])"
_INT8 = 'NumberType="Int" Precision="8"'


def mode_shapes(body: FlexibleBody) -> tuple[np.ndarray, np.ndarray]:
    """The body's natural modes at the mesh nodes and their frequencies.

    For the orthogonal methods the columns of ``node_basis`` are the modes.  For cb and
    improved-cb-1 they are CB coordinates (unit boundary motions, fixed-interface
    modes), so the modes are ``node_basis A`` with A the solutions of
    [K̄ − ω² M̄] A = 0 (paper Eqs. 27, 37), the lowest ``len(frequencies_hz)`` of them
    (:func:`mode_coefficients`).

    Returns:
        (N, gdim, n_f) shapes and (n_f,) frequencies [Hz].

    Raises:
        NumericalFailure: when the stored frequencies do not match those of
            (K̄, M̄) to 1e-6 of the largest (the file would be inconsistent).
    """
    a, freqs = mode_coefficients(body)
    if body.method in ORTHOGONAL:
        return body.node_basis, freqs
    return np.einsum("ngr,rk->ngk", body.node_basis, a), freqs


def mode_coefficients(body: FlexibleBody) -> tuple[np.ndarray, np.ndarray]:
    """A (r × n_f): the natural modes in the body's coordinates (the identity for the
    orthogonal methods), and their (n_f,) frequencies [Hz]; see :func:`mode_shapes`.
    """
    import scipy.linalg

    from fxcb.errors import NumericalFailure

    freqs = np.asarray(body.frequencies_hz, float)
    nf = freqs.size
    r = body.node_basis.shape[2]
    if body.method in ORTHOGONAL:
        if nf != r:
            raise NumericalFailure(f"write xdmf: {body.name}: {nf} frequencies for {r} modes")
        return np.eye(r), freqs
    k = np.asarray(body.stiffness, float)
    m = np.asarray(body.mass, float)
    try:
        w2, a = scipy.linalg.eigh(0.5 * (k + k.T), 0.5 * (m + m.T))
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise NumericalFailure(f"write xdmf: {body.name}: the reduced pair (K̄, M̄) has no "
                               f"eigen-decomposition ({exc})") from None
    w2, a = w2[:nf], a[:, :nf]
    f_eig = np.sqrt(np.clip(w2, 0.0, None)) / (2 * np.pi)
    # 1e-6 of the largest: the stored values come from the same pencil by another
    # (sparse or shifted) solver; round-off is far below this, a mismatch of modes is not.
    if nf and np.max(np.abs(f_eig**2 - freqs**2)) > 1e-6 * max(float(np.max(freqs**2)), 1e-300):
        raise NumericalFailure(f"write xdmf: {body.name}: the stored frequencies do not match "
                               "the reduced (K̄, M̄) of the same file")
    return a, freqs


def _attr(text: str) -> str:
    return escape(text, {'"': "&quot;", "'": "&apos;"})


def modes_members(body: FlexibleBody, path: str | Path
                  ) -> list[tuple[Path, Callable[[Path], None]]]:
    """The ``.xdmf`` and its ``.h5`` for ``path`` as members of
    :func:`fxcb.modelio.files.atomic_write_set` (built in memory, nothing written).
    """
    import io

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
    shapes, freqs = mode_shapes(body)
    nf = freqs.size

    coeff = mode_coefficients(body)[0]
    buf = io.BytesIO()
    with h5py.File(buf, "w") as f:
        f["geometry"] = xyz
        f["topology"] = body.cells.astype(np.int64)
        for j in range(nf):
            field = np.zeros((n_nodes, 3))
            field[:, :gdim] = shapes[:, :, j]
            f[f"mode_{j:03d}"] = field
            if body.stress_shapes is not None:
                f[f"stress_{j:03d}"], f[f"von_mises_{j:03d}"] = _stress_fields(body, coeff[:, j])
            if body.strain_shapes is not None:
                f[f"strain_{j:03d}"] = _tensor(np.einsum("nvr,r->nv", body.strain_shapes,
                                                         coeff[:, j]))
    h5_bytes = buf.getvalue()
    h5 = escape(h5_target.name)
    steps = []
    for j in range(nf):
        name = f"mode_{j + 1:02d}_{freqs[j]:.2f}Hz"
        steps.append(f"""      <Grid Name="{name}" GridType="Uniform">
        <xi:include xpointer="{_POINTER}" />
        <Time Value="{j + 1}" />
        <Attribute Name="mode" AttributeType="Vector" Center="Node">
          <DataItem Dimensions="{n_nodes} 3" Format="HDF">{h5}:/mode_{j:03d}</DataItem>
        </Attribute>{_stress_xml(body, j, n_nodes, h5)}
      </Grid>""")
    xml = f"""<?xml version="1.0"?>
<Xdmf Version="3.0" xmlns:xi="http://www.w3.org/2001/XInclude">
  <Domain>
    <Grid Name="mesh" GridType="Uniform">
      <Topology TopologyType="{cell_name}" NumberOfElements="{body.cells.shape[0]}">
        <DataItem Dimensions="{body.cells.shape[0]} {body.cells.shape[1]}" {_INT8} \
Format="HDF">{h5}:/topology</DataItem>
      </Topology>
      <Geometry GeometryType="XYZ">
        <DataItem Dimensions="{n_nodes} 3" Format="HDF">{h5}:/geometry</DataItem>
      </Geometry>
    </Grid>
    <Grid Name="{_attr(f"modes of {body.name} ({body.method})")}" \
GridType="Collection" CollectionType="Temporal">
{chr(10).join(steps)}
    </Grid>
  </Domain>
</Xdmf>
"""
    return [(h5_target, bytes_writer(h5_bytes)), (target, bytes_writer(xml.encode("utf-8")))]


def write_modes(body: FlexibleBody, path: str | Path) -> Path:
    """Write ``body``'s mesh and mode shapes as ``path`` (.xdmf) and its .h5, as one set."""
    return atomic_write_set(modes_members(body, path))[1]


def write_model_and_modes(body: FlexibleBody, model_path: str | Path,
                          xdmf_path: str | Path | None) -> list[Path]:
    """The model file and (unless ``xdmf_path`` is None) its XDMF pair, as one set:
    all are built and written to temporaries, then all renamed (or none).
    """
    from fxcb.modelio.hdf5 import to_bytes

    members = [(Path(model_path), bytes_writer(to_bytes(body)))]
    if xdmf_path is not None:
        members += modes_members(body, xdmf_path)
    return atomic_write_set(members)


def _is_model_file(path: Path) -> bool:
    import h5py

    try:
        with h5py.File(path, "r") as f:
            return "schema_version" in f.attrs
    except OSError:
        return False


def _stress_fields(body: FlexibleBody, coeff: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, 9) full tensor and (N,) von Mises of the mode Σ_r coeff_r σ_r."""
    from fxcb.durability.stress import von_mises

    assert body.stress_shapes is not None
    s = np.einsum("nvr,r->nv", body.stress_shapes, coeff)
    return _tensor(s), von_mises(s)


#: Voigt position → (row, column) of the 3 × 3 tensor, by number of components:
#: 6 (3D xx, yy, zz, yz, xz, xy), 3 (plane stress xx, yy, xy), 4 (plane-stress strain
#: xx, yy, zz, xy).
_PAIRS = {6: [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)],
          3: [(0, 0), (1, 1), (0, 1)],
          4: [(0, 0), (1, 1), (2, 2), (0, 1)]}


def _tensor(s: np.ndarray) -> np.ndarray:
    """(N, 9) full symmetric tensors, row-major, of (N, n_c) Voigt components."""
    t = np.zeros((s.shape[0], 3, 3))
    for c, (a, b) in enumerate(_PAIRS[s.shape[1]]):
        t[:, a, b] = t[:, b, a] = s[:, c]
    return t.reshape(-1, 9)


def _stress_xml(body: FlexibleBody, j: int, n_nodes: int, h5: str) -> str:
    if body.stress_shapes is None:
        return ""
    strain = "" if body.strain_shapes is None else f"""
        <Attribute Name="strain" AttributeType="Tensor" Center="Node">
          <DataItem Dimensions="{n_nodes} 9" Format="HDF">{h5}:/strain_{j:03d}</DataItem>
        </Attribute>"""
    return f"""
        <Attribute Name="stress" AttributeType="Tensor" Center="Node">
          <DataItem Dimensions="{n_nodes} 9" Format="HDF">{h5}:/stress_{j:03d}</DataItem>
        </Attribute>
        <Attribute Name="von_mises" AttributeType="Scalar" Center="Node">
          <DataItem Dimensions="{n_nodes}" Format="HDF">{h5}:/von_mises_{j:03d}</DataItem>
        </Attribute>{strain}"""


def write_node_fields(body: FlexibleBody, fields: dict[str, np.ndarray],
                      path: str | Path, title: str = "fields") -> Path:
    """Write scalar nodal fields (N,) on ``body``'s mesh as ``path`` (.xdmf) + its .h5
    (e.g. the fatigue damage of ``fxcb fatigue``); both written atomically.
    """
    import io
    from xml.sax.saxutils import quoteattr

    import h5py

    if body.cells.size == 0:
        raise ValueError(f"{body.name}: the model holds no mesh cells to write")
    target = Path(path).with_suffix(".xdmf")
    h5_target = target.with_suffix(".h5")
    if h5_target.exists() and _is_model_file(h5_target):
        raise ValueError(f"{target}: its data file {h5_target.name} would replace a reduced-model "
                         "file; choose another name")
    n_nodes, gdim = body.node_coordinates.shape
    xyz = np.zeros((n_nodes, 3))
    xyz[:, :gdim] = body.node_coordinates
    cell_name = XDMF_CELL[(body.cell_type, body.cells.shape[1])]
    names = list(fields)

    buf = io.BytesIO()
    with h5py.File(buf, "w") as f:
        f["geometry"] = xyz
        f["topology"] = body.cells.astype(np.int64)
        for k, name in enumerate(names):
            f[f"field_{k:03d}"] = np.asarray(fields[name], float).reshape(n_nodes)
    h5 = escape(h5_target.name)
    attrs = "".join(f"""
      <Attribute Name={quoteattr(name)} AttributeType="Scalar" Center="Node">
        <DataItem Dimensions="{n_nodes}" Format="HDF">{h5}:/field_{k:03d}</DataItem>
      </Attribute>""" for k, name in enumerate(names))
    xml = f"""<?xml version="1.0"?>
<Xdmf Version="3.0">
  <Domain>
    <Grid Name={quoteattr(f"{title} of {body.name}")} GridType="Uniform">
      <Topology TopologyType="{cell_name}" NumberOfElements="{body.cells.shape[0]}">
        <DataItem Dimensions="{body.cells.shape[0]} {body.cells.shape[1]}" {_INT8} \
Format="HDF">{h5}:/topology</DataItem>
      </Topology>
      <Geometry GeometryType="XYZ">
        <DataItem Dimensions="{n_nodes} 3" Format="HDF">{h5}:/geometry</DataItem>
      </Geometry>{attrs}
    </Grid>
  </Domain>
</Xdmf>
"""
    # the .xdmf and its .h5 are one set (module docstring)
    atomic_write_set([(h5_target, bytes_writer(buf.getvalue())),
                      (target, bytes_writer(xml.encode("utf-8")))])
    return target
