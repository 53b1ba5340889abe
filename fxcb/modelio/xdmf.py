"""Mode shapes as XDMF for ParaView, written from the stored body (h5py + XML; no
solver objects needed, so the file is the same for any number of processes).

``<stem>.xdmf`` + ``<stem>.h5`` hold the mesh (P1 or curved P2 cells, nodes as in the
model file) and one vector field per mode, named ``mode_01_88.85Hz``, as a time
series (one "time" per mode, so ParaView's time slider steps through the modes); the
residual vectors of a residual-augmented basis (static corrections, not modes) are
named ``residual_01_395012.33Hz``.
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

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import cast
from xml.sax.saxutils import escape

import numpy as np

from fxcb.arrays import FloatArray, IndexArray
from fxcb.modelio.body import FlexibleBody
from fxcb.modelio.files import atomic_write_set, bytes_writer
from fxcb.modelio.hdf5 import Filters
from fxcb.vocabulary import Method

#: The XDMF .h5's fields are written uncompressed: gzip + shuffle saves 5 % of the bytes
#: of these float64 fields at 4–6 × the write time (benchmarks/model_write.py, 22k–54k DOFs).
XDMF_FILTERS = Filters(compression=None)

XDMF_CELL = {("triangle", 3): "Triangle", ("triangle", 6): "Triangle_6",
             ("tetrahedron", 4): "Tetrahedron", ("tetrahedron", 10): "Tetrahedron_10"}


ORTHOGONAL = tuple(m.value for m in Method if m.orthogonal)
"""Methods whose coordinates are the M-orthonormal modes themselves (K̄ = diag ω², M̄ = I)."""


_POINTER = "xpointer(/Xdmf/Domain/Grid[@Name='mesh']/*[self::Topology or self::Geometry])"
_INT8 = 'NumberType="Int" Precision="8"'


def mode_shapes(body: FlexibleBody) -> tuple[FloatArray, FloatArray]:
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


def mode_coefficients(body: FlexibleBody) -> tuple[FloatArray, FloatArray]:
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


def modes_members(body: FlexibleBody, path: str | Path, filters: Filters = XDMF_FILTERS,
                  model: str | Path | None = None
                  ) -> list[tuple[Path, Callable[[Path], None]]]:
    """The ``.xdmf`` and its ``.h5`` for ``path`` as members of
    :func:`fxcb.modelio.files.atomic_write_set` (built in memory, nothing written); the
    .h5's fields written with ``filters`` (default uncompressed, :data:`XDMF_FILTERS`;
    gzip is read by any HDF5 reader, ParaView's included).

    With ``model`` (the model file of ``body``, written in the same set, see
    :func:`write_model_and_modes`) the XDMF of a 3D body points into that file instead
    of copying what it already holds (:func:`referenced`): the Geometry is
    ``/modes/node_coordinates``, the Topology ``/modes/cells`` and, when the basis
    columns are the modes (the orthogonal methods), mode j is the XDMF HyperSlab
    (start (0, 0, j), stride 1, count (N, 3, 1)) of ``/modes/node_basis`` (N, 3, r),
    the model file named relative to the .xdmf's directory.  The .h5 then holds only
    what the model file does not: the stress and strain tensors and von Mises of each
    mode (derived fields: the 3 × 3 tensor repeats and reorders the stored Voigt
    components, von Mises is not linear) and, for cb and improved-cb-1, the modes
    themselves (node_basis A); with none of these there is no .h5.
    """
    target, h5_target, xyz = _targets(body, path, " (e.g. <model>_modes.xdmf)")
    n_nodes, gdim = body.node_coordinates.shape
    shapes, freqs = mode_shapes(body)
    coeff = mode_coefficients(body)[0]
    ref = referenced(body, target, model)
    h5 = escape(h5_target.name)

    def mode(j: int) -> FloatArray:
        field = np.zeros((n_nodes, 3))
        field[:, :gdim] = shapes[:, :, j]
        return field

    steps: list[list[_Field]] = []
    for j in range(freqs.size):
        step = [_Field("mode", "Vector", f"mode_{j:03d}", functools.partial(mode, j),
                       _mode_slab(body, ref, j) if ref and ref.modes else None)]
        if body.stress_shapes is not None:
            c_j = coeff[:, j]
            step += [_Field("stress", "Tensor", f"stress_{j:03d}",
                            functools.partial(_stress_tensor, body, c_j)),
                     _Field("von_mises", "Scalar", f"von_mises_{j:03d}",
                            functools.partial(_stress_von_mises, body, c_j))]
        if body.strain_shapes is not None:
            step.append(_Field("strain", "Tensor", f"strain_{j:03d}",
                               functools.partial(_strain_tensor, body, coeff[:, j])))
        steps.append(step)
    copied = [f for step in steps for f in step if f.xml is None]
    kinds = body.coordinate_kinds() if body.method in ORTHOGONAL else ("mode",) * freqs.size
    n_modes = kinds.count("mode")

    def step_name(j: int) -> str:
        # residual vectors are static corrections: named as such, not as modes
        if kinds[j] == "residual vector":
            return f"residual_{j + 1 - n_modes:02d}_{freqs[j]:.2f}Hz"
        return f"mode_{j + 1:02d}_{freqs[j]:.2f}Hz"

    grids = "\n".join(f"""      <Grid Name="{step_name(j)}" GridType="Uniform">
        <xi:include xpointer="{_POINTER}" />
        <Time Value="{j + 1}" />{"".join(_attribute_xml(f, n_nodes, h5, 8) for f in step)}
      </Grid>""" for j, step in enumerate(steps))
    mesh = _mesh_xml(body, h5) if ref is None else _mesh_ref_xml(body, ref.name)
    xml = f"""<?xml version="1.0"?>
<Xdmf Version="3.0" xmlns:xi="http://www.w3.org/2001/XInclude">
  <Domain>
    <Grid Name="mesh" GridType="Uniform">{mesh}
    </Grid>
    <Grid Name="{_attr(f"modes of {body.name} ({body.method})")}" \
GridType="Collection" CollectionType="Temporal">
{grids}
    </Grid>
  </Domain>
</Xdmf>
"""
    xdmf_member = (target, bytes_writer(xml.encode("utf-8")))
    if ref is not None and not copied:
        return [xdmf_member]
    h5_bytes = _h5_bytes(None if ref else xyz, None if ref else body.cells, copied, filters)
    return [(h5_target, bytes_writer(h5_bytes)), xdmf_member]


@dataclass(frozen=True)
class Reference:
    """How an XDMF points into its model file.

    Attributes:
        name: the model file's name relative to the .xdmf's directory (as written in
            the XDMF's HDF items; a rename or move of either breaks the link).
        modes: whether the mode vectors are hyperslabs of ``/modes/node_basis`` (the
            basis columns are the modes) rather than copies.
    """

    name: str
    modes: bool


def referenced(body: FlexibleBody, xdmf: Path, model: str | Path | None) -> Reference | None:
    """How the XDMF ``xdmf`` of ``body`` can point into the model file ``model``, or
    None when it copies everything (no model file, a 2D body — ParaView wants
    3-component geometry and vectors — or a model file name with ``:``, the XDMF
    separator of file and dataset).
    """
    import os

    if model is None or body.gdim != 3:
        return None
    name = Path(os.path.relpath(Path(model).resolve(), xdmf.resolve().parent)).as_posix()
    if ":" in name or Path(model).resolve() == xdmf.with_suffix(".h5").resolve():
        return None
    return Reference(name=name, modes=body.method in ORTHOGONAL)


def _precision(a: FloatArray | IndexArray) -> str:
    kind = "Float" if np.asarray(a).dtype.kind == "f" else "Int"
    return f'NumberType="{kind}" Precision="{np.asarray(a).dtype.itemsize}"'


def _mode_slab(body: FlexibleBody, ref: Reference, j: int) -> str:
    """The DataItem of mode j: a HyperSlab of the model file's /modes/node_basis."""
    n_nodes, gdim, r = body.node_basis.shape
    name = escape(ref.name)
    return (f'<DataItem ItemType="HyperSlab" Dimensions="{n_nodes} {gdim} 1" Type="HyperSlab">'
            f'<DataItem Dimensions="3 3" Format="XML">0 0 {j} 1 1 1 {n_nodes} {gdim} 1'
            f'</DataItem><DataItem Dimensions="{n_nodes} {gdim} {r}" '
            f'{_precision(body.node_basis)} Format="HDF">{name}:/modes/node_basis</DataItem>'
            "</DataItem>")


def _mesh_ref_xml(body: FlexibleBody, model: str) -> str:
    """Topology and Geometry read from the model file ``model`` (relative name)."""
    n_cells, per_cell = body.cells.shape
    n_nodes = body.node_coordinates.shape[0]
    cell_name = XDMF_CELL[(body.cell_type, per_cell)]
    name = escape(model)
    return f"""
      <Topology TopologyType="{cell_name}" NumberOfElements="{n_cells}">
        <DataItem Dimensions="{n_cells} {per_cell}" {_precision(body.cells)} \
Format="HDF">{name}:/modes/cells</DataItem>
      </Topology>
      <Geometry GeometryType="XYZ">
        <DataItem Dimensions="{n_nodes} 3" {_precision(body.node_coordinates)} \
Format="HDF">{name}:/modes/node_coordinates</DataItem>
      </Geometry>"""


@dataclass(frozen=True)
class _Field:
    """One nodal field of an XDMF file: its attribute name and type, its dataset in
    the .h5 and the function that computes its values, (N, 3 | 9) or (N,), when the
    .h5 is written (one field in memory at a time).
    """

    name: str
    kind: str                    # XDMF AttributeType: Vector, Tensor or Scalar
    dataset: str
    values: Callable[[], FloatArray]
    xml: str | None = None       # a DataItem elsewhere (the model file): nothing copied


def _targets(body: FlexibleBody, path: str | Path, hint: str) -> tuple[Path, Path, FloatArray]:
    """The .xdmf and .h5 paths for ``path`` and the nodes as (N, 3) XYZ; ValueError
    for a body without cells or an .h5 that is a model file (``hint``: another name).
    """
    if body.cells.size == 0:
        raise ValueError(f"{body.name}: the model holds no mesh cells to write")
    target = Path(path).with_suffix(".xdmf")
    h5_target = target.with_suffix(".h5")
    if h5_target.exists() and _is_model_file(h5_target):
        raise ValueError(f"{target}: its data file {h5_target.name} would replace a reduced-model "
                         f"file; choose another name{hint}")
    n_nodes, gdim = body.node_coordinates.shape
    xyz = np.zeros((n_nodes, 3))
    xyz[:, :gdim] = body.node_coordinates
    return target, h5_target, xyz


def _h5_bytes(xyz: FloatArray | None, cells: IndexArray | None, fields: list[_Field],
              filters: Filters = XDMF_FILTERS) -> bytes:
    """The .h5 in memory: ``geometry``, ``topology`` (unless None: read from the model
    file), then each field's dataset (with ``filters``).
    """
    import io

    import h5py

    buf = io.BytesIO()
    with h5py.File(buf, "w") as f:
        if xyz is not None and cells is not None:
            f["geometry"] = xyz
            f["topology"] = cells.astype(np.int64)
        for fld in fields:
            f.create_dataset(fld.dataset, data=fld.values(), **filters.kwargs())
    return buf.getvalue()


def _mesh_xml(body: FlexibleBody, h5: str) -> str:
    """The Topology and Geometry of the body's mesh, read from the .h5 ``h5``."""
    n_cells, per_cell = body.cells.shape
    n_nodes = body.node_coordinates.shape[0]
    cell_name = XDMF_CELL[(body.cell_type, per_cell)]
    return f"""
      <Topology TopologyType="{cell_name}" NumberOfElements="{n_cells}">
        <DataItem Dimensions="{n_cells} {per_cell}" {_INT8} \
Format="HDF">{h5}:/topology</DataItem>
      </Topology>
      <Geometry GeometryType="XYZ">
        <DataItem Dimensions="{n_nodes} 3" Format="HDF">{h5}:/geometry</DataItem>
      </Geometry>"""


def _attribute_xml(fld: _Field, n_nodes: int, h5: str, indent: int) -> str:
    """The Attribute element of ``fld`` (indented by ``indent`` spaces)."""
    from xml.sax.saxutils import quoteattr

    pad = " " * indent
    dims = {"Vector": f"{n_nodes} 3", "Tensor": f"{n_nodes} 9", "Scalar": f"{n_nodes}"}[fld.kind]
    item = (fld.xml if fld.xml is not None
            else f'<DataItem Dimensions="{dims}" Format="HDF">{h5}:/{fld.dataset}</DataItem>')
    return f"""
{pad}<Attribute Name={quoteattr(fld.name)} AttributeType="{fld.kind}" Center="Node">
{pad}  {item}
{pad}</Attribute>"""


def write_modes(body: FlexibleBody, path: str | Path) -> Path:
    """Write ``body``'s mesh and mode shapes as ``path`` (.xdmf) and its .h5, as one set."""
    return atomic_write_set(modes_members(body, path))[1]


def write_model_and_modes(body: FlexibleBody, model_path: str | Path,
                          xdmf_path: str | Path | None,
                          extra: Sequence[tuple[Path, Callable[[Path], None]]] = ()
                          ) -> list[Path]:
    """The model file, (unless ``xdmf_path`` is None) its XDMF (the ``.h5`` of what
    it does not reference in the model file, if any, then the ``.xdmf``;
    :func:`modes_members`) and the ``extra`` members (a plot), as one set
    (:func:`fxcb.modelio.files.atomic_write_set`): the whole new set or the old one.
    """
    from fxcb.modelio.hdf5 import to_bytes

    members = [(Path(model_path), bytes_writer(to_bytes(body)))]
    if xdmf_path is not None:          # it points into the model file (same set)
        members += modes_members(body, xdmf_path, model=model_path)
    return atomic_write_set([*members, *extra])


def _is_model_file(path: Path) -> bool:
    import h5py

    try:
        with h5py.File(path, "r") as f:
            return "schema_version" in f.attrs
    except OSError:
        return False


def _stress_of_mode(body: FlexibleBody, coeff: FloatArray) -> FloatArray:
    """(N, n_v) Voigt stress of the mode Σ_r coeff_r σ_r."""
    assert body.stress_shapes is not None
    return cast(FloatArray, np.einsum("nvr,r->nv", body.stress_shapes, coeff))


#: Voigt position → (row, column) of the 3 × 3 tensor, by number of components:
#: 6 (3D xx, yy, zz, yz, xz, xy), 3 (plane stress xx, yy, xy), 4 (plane-stress strain
#: xx, yy, zz, xy).
_PAIRS = {6: [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)],
          3: [(0, 0), (1, 1), (0, 1)],
          4: [(0, 0), (1, 1), (2, 2), (0, 1)]}


def _tensor(s: FloatArray) -> FloatArray:
    """(N, 9) full symmetric tensors, row-major, of (N, n_c) Voigt components."""
    t = np.zeros((s.shape[0], 3, 3))
    for c, (a, b) in enumerate(_PAIRS[s.shape[1]]):
        t[:, a, b] = t[:, b, a] = s[:, c]
    return t.reshape(-1, 9)


def _stress_tensor(body: FlexibleBody, coeff: FloatArray) -> FloatArray:
    """(N, 9) full symmetric tensor, row-major, of the mode Σ_r coeff_r σ_r."""
    return _tensor(_stress_of_mode(body, coeff))


def _strain_tensor(body: FlexibleBody, coeff: FloatArray) -> FloatArray:
    """(N, 9) full symmetric strain tensor, row-major, of the mode Σ_r coeff_r ε_r."""
    assert body.strain_shapes is not None
    return _tensor(np.einsum("nvr,r->nv", body.strain_shapes, coeff))


def _stress_von_mises(body: FlexibleBody, coeff: FloatArray) -> FloatArray:
    """(N,) von Mises stress of the mode Σ_r coeff_r σ_r."""
    from fxcb.durability.stress import von_mises

    return von_mises(_stress_of_mode(body, coeff))


def _scalar_field(values: FloatArray, n_nodes: int) -> FloatArray:
    return np.asarray(values, float).reshape(n_nodes)


def write_node_fields(body: FlexibleBody, fields: dict[str, FloatArray],
                      path: str | Path, title: str = "fields") -> Path:
    """Write scalar nodal fields (N,) on ``body``'s mesh as ``path`` (.xdmf) + its .h5
    (e.g. the fatigue damage of ``fxcb fatigue``); both written atomically.
    """
    members = node_fields_members(body, fields, path, title)
    atomic_write_set(members)
    return members[1][0]


def node_fields_members(body: FlexibleBody, fields: dict[str, FloatArray],
                        path: str | Path, title: str = "fields"
                        ) -> list[tuple[Path, Callable[[Path], None]]]:
    """The ``.h5`` and ``.xdmf`` of :func:`write_node_fields` as members of
    :func:`fxcb.modelio.files.atomic_write_set` (built in memory, nothing written).
    """
    from xml.sax.saxutils import quoteattr

    target, h5_target, xyz = _targets(body, path, "")
    n_nodes = body.node_coordinates.shape[0]
    flds = [_Field(name, "Scalar", f"field_{k:03d}",
                   functools.partial(_scalar_field, fields[name], n_nodes))
            for k, name in enumerate(fields)]
    h5 = escape(h5_target.name)
    attrs = "".join(_attribute_xml(f, n_nodes, h5, 6) for f in flds)
    xml = f"""<?xml version="1.0"?>
<Xdmf Version="3.0">
  <Domain>
    <Grid Name={quoteattr(f"{title} of {body.name}")} GridType="Uniform">{_mesh_xml(body, h5)}{attrs}
    </Grid>
  </Domain>
</Xdmf>
"""
    # the .xdmf and its .h5 are one set (module docstring)
    return [(h5_target, bytes_writer(_h5_bytes(xyz, body.cells, flds))),
            (target, bytes_writer(xml.encode("utf-8")))]


def _vector_field(values: FloatArray, n_nodes: int) -> FloatArray:
    v = np.asarray(values, float).reshape(n_nodes, -1)
    out = np.zeros((n_nodes, 3))
    out[:, :v.shape[1]] = v
    return out


def _voigt_field(values: FloatArray, n_nodes: int) -> FloatArray:
    return _tensor(np.asarray(values, float).reshape(n_nodes, -1))


_KINDS = {"Scalar": _scalar_field, "Vector": _vector_field, "Tensor": _voigt_field}


def fields_members(body: FlexibleBody, steps: list[tuple[str, dict[str, tuple[str, FloatArray]]]],
                   path: str | Path, title: str = "fields"
                   ) -> list[tuple[Path, Callable[[Path], None]]]:
    """Nodal fields on ``body``'s mesh as a time series, one step per named state (e.g.
    the load cases of ``fxcb static``): the ``.xdmf`` and its ``.h5`` as members of
    :func:`fxcb.modelio.files.atomic_write_set` (built in memory, nothing written).

    Args:
        body: the model (mesh and node order).
        steps: (step name, {field name: (kind, values)}) with kind "Scalar" (N,),
            "Vector" (N, gdim) (written with 3 components) or "Tensor" given as Voigt
            components (N, n_v) (:data:`_PAIRS`; written as the full 3 × 3 tensor,
            row-major).
        path: the .xdmf path (the .h5 beside it).
        title: the collection's name.
    """
    target, h5_target, xyz = _targets(body, path, "")
    n_nodes = body.node_coordinates.shape[0]
    fields: list[list[_Field]] = []
    for j, (_name, step) in enumerate(steps):
        row = []
        for k, (fname, (kind, values)) in enumerate(step.items()):
            if kind not in _KINDS:
                raise ValueError(f"internal: field kind {kind!r}")
            row.append(_Field(fname, kind, f"step_{j:03d}_{k:02d}",
                              functools.partial(_KINDS[kind], values, n_nodes)))
        fields.append(row)
    h5_bytes = _h5_bytes(xyz, body.cells, [f for row in fields for f in row])
    h5 = escape(h5_target.name)
    grids = "\n".join(f"""      <Grid Name="{_attr(name)}" GridType="Uniform">
        <xi:include xpointer="{_POINTER}" />
        <Time Value="{j + 1}" />{"".join(_attribute_xml(f, n_nodes, h5, 8) for f in row)}
      </Grid>""" for j, ((name, _s), row) in enumerate(zip(steps, fields, strict=True)))
    xml = f"""<?xml version="1.0"?>
<Xdmf Version="3.0" xmlns:xi="http://www.w3.org/2001/XInclude">
  <Domain>
    <Grid Name="mesh" GridType="Uniform">{_mesh_xml(body, h5)}
    </Grid>
    <Grid Name="{_attr(f"{title} of {body.name}")}" GridType="Collection" \
CollectionType="Temporal">
{grids}
    </Grid>
  </Domain>
</Xdmf>
"""
    return [(h5_target, bytes_writer(h5_bytes)), (target, bytes_writer(xml.encode("utf-8")))]
