"""Bring your own matrices: K and M of an existing FE model, with its grid points.

Formats (read and written; Nastran formats through pyNastran, never parsed here):

* **Matrix Market** (``.mtx``, ``scipy.io.mmread``/``mmwrite``): one file for K, one
  for M, plus a *nodes file* (below).  Written with 17 significant digits: a round
  trip of the file is bit-for-bit.
* **Nastran OP4** (``.op4``, ``pyNastran.op4``): K and M by name (default "KAA",
  "MAA") in one file, plus a nodes file.  Written as ASCII sparse ("BIGMAT") in double
  precision, 16 digits after the point: a round trip of the file is bit-for-bit.  (pyNastran 1.4.1
  writes no sparse binary OP4, and its dense binary writer fails; binary files written
  by Nastran are read.)
* **Nastran bulk data** (``.bdf``/``.dat``/``.blk``/``.pch``, ``pyNastran.bdf``):
  ``DMIG`` cards for K and M (default "KAAX", "MAAX") and ``GRID`` cards for the
  coordinates (in the basic system); the DMIG (grid, component) pairs are the DOF map.
  Written in large-field double precision, whose 16-character fields hold 11
  significant digits: a round trip agrees to ~1e-11 relative.

The **nodes file** (for Matrix Market and OP4) is plain text, one grid point a line::

    # grid x y z        (lengths in the model's unit; '#' starts a comment)
    1 0.0 0.0 0.0
    2 0.01 0.0 0.0

Matrix rows are node-major in the order of this file: row = d · i + c for the i-th
grid point and component c (0 … d − 1), with d = 3 (u_x, u_y, u_z) or 6 (u_x, u_y,
u_z, θ_x, θ_y, θ_z) DOFs per grid, given or inferred from n / (number of grids).

Units: the matrices and coordinates are taken in the model's unit system ("SI": m, N/m,
kg; "mm-t-s": mm, N/mm, t), which is recorded, not converted.  Checks: K and M square,
of equal size and matching the DOF map, finite, and symmetric to
:data:`SYMMETRY_RTOL` (max |A − Aᵀ| / max |A|).  The matrices are kept as read, not
symmetrised: an assembled matrix is asymmetric by round-off only, and keeping its bits
keeps a reduction of it identical to the pipeline that assembled it.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
import scipy.sparse as sp

from fxcb.arrays import FloatArray, IndexArray

SYMMETRY_RTOL = 1e-10
"""Largest accepted asymmetry max |A − Aᵀ| / max |A|: above the round-off of any
assembly (~1e-16) and of DMIG's 11-digit fields, far below a modelling error."""

UNIT_SYSTEMS = ("SI", "mm-t-s")
COMPONENTS = {1: "ux", 2: "uy", 3: "uz", 4: "rx", 5: "ry", 6: "rz"}
MATRIX_MARKET_SUFFIXES = (".mtx", ".mm")
OP4_SUFFIXES = (".op4",)
BULK_SUFFIXES = (".bdf", ".dat", ".blk", ".pch", ".nas")


@dataclass(frozen=True)
class MatrixModel:
    """K and M of an FE model with its grid points and DOF map.

    Attributes:
        stiffness: K, n × n, symmetric to :data:`SYMMETRY_RTOL` (scipy CSR) [N/m,
            N/rad, N m/rad in SI].
        mass: M, n × n, likewise (scipy CSR) [kg, kg m, kg m² in SI].
        grid_ids: (g,) grid point ids, in the order of ``coordinates``.
        coordinates: (g, 3) grid positions [length unit of ``units``].
        dof_grid: (n,) grid id of each matrix row.
        dof_component: (n,) its component, 1–3 translations, 4–6 rotations.
        units: "SI" or "mm-t-s".
        source: The file(s) read, for messages and provenance.
    """

    stiffness: sp.csr_matrix
    mass: sp.csr_matrix
    grid_ids: IndexArray
    coordinates: FloatArray
    dof_grid: IndexArray
    dof_component: IndexArray
    units: str = "SI"
    source: str = ""

    @property
    def n(self) -> int:
        """Number of matrix rows (DOFs)."""
        return int(self.stiffness.shape[0])

    def grid_index(self, ids: Any, key: str = "grids") -> IndexArray:
        """Positions in ``grid_ids`` of the given ids; ValueError naming ``key`` for an
        unknown id.
        """
        ids = np.asarray(ids, dtype=np.int64).ravel()
        order = np.argsort(self.grid_ids)
        pos = np.searchsorted(self.grid_ids, ids, sorter=order)
        pos = np.minimum(pos, len(order) - 1)
        found = order[pos]
        bad = ids[self.grid_ids[found] != ids]
        if bad.size:
            raise ValueError(f"{key}: grid {int(bad[0])} is not in {self.source or 'the model'}"
                             f" ({bad.size} unknown ids)")
        return cast(IndexArray, found)

    def translation_rows(self) -> IndexArray:
        """(g, 3) matrix rows of u_x, u_y, u_z of each grid; ValueError if a grid lacks
        one.
        """
        lookup = {(int(g), int(c)): i for i, (g, c) in
                  enumerate(zip(self.dof_grid, self.dof_component, strict=True))}
        rows = np.empty((len(self.grid_ids), 3), dtype=np.int64)
        for i, g in enumerate(self.grid_ids):
            for c in range(3):
                try:
                    rows[i, c] = lookup[(int(g), c + 1)]
                except KeyError:
                    raise ValueError(f"{self.source}: grid {int(g)} has no DOF "
                                     f"{COMPONENTS[c + 1]} in the matrices") from None
        return rows

    def rotation_rows(self) -> IndexArray:
        """(g, 3) rows of θ_x, θ_y, θ_z of each grid, −1 where the grid has none."""
        lookup = {(int(g), int(c)): i for i, (g, c) in
                  enumerate(zip(self.dof_grid, self.dof_component, strict=True))}
        return np.array([[lookup.get((int(g), c), -1) for c in (4, 5, 6)]
                         for g in self.grid_ids], dtype=np.int64).reshape(-1, 3)


def node_major_dofs(grid_ids: IndexArray, dofs_per_node: int) -> tuple[IndexArray, IndexArray]:
    """DOF map of node-major rows: row = d · i + c → (grid_ids[i], c + 1)."""
    if dofs_per_node not in (3, 6):
        raise ValueError(f"dofs_per_node must be 3 or 6, got {dofs_per_node!r}")
    g = np.repeat(np.asarray(grid_ids, dtype=np.int64), dofs_per_node)
    c = np.tile(np.arange(1, dofs_per_node + 1, dtype=np.int64), len(grid_ids))
    return g, c


def make_model(k: Any, m: Any, grid_ids: Any, coordinates: Any, dof_grid: Any = None,
               dof_component: Any = None, dofs_per_node: int | None = None,
               units: str = "SI", source: str = "matrices",
               nodes_source: str | None = None) -> MatrixModel:
    """Check and assemble a :class:`MatrixModel` (see the module docstring's checks).

    Not split: one pass of checks over the matrices in the order the module docstring
    lists them, each using the sizes, DOF map and grids the previous ones established.

    Args:
        k: n × n stiffness (scipy sparse or dense).
        m: n × n mass, likewise.
        grid_ids: (g,) grid ids.
        coordinates: (g, 3) grid positions.
        dof_grid: (n,) grid id of each row (explicit DOF map), or None for node-major
            rows with ``dofs_per_node``.
        dof_component: (n,) component 1–6 of each row, with ``dof_grid``.
        dofs_per_node: 3 or 6 for node-major rows (None: inferred as n / g).
        units: "SI" or "mm-t-s".
        source: Named in every error message about the matrices.
        nodes_source: The nodes file, named in the errors about the grids (default:
            ``source``).

    Raises:
        ValueError: one line naming ``source`` and the problem.
    """
    if units not in UNIT_SYSTEMS:
        raise ValueError(f"{source}: units must be one of {', '.join(UNIT_SYSTEMS)}, got {units!r}")
    grids = nodes_source or source
    ids = np.asarray(grid_ids, dtype=np.int64).ravel()
    xyz = np.asarray(coordinates, dtype=float)
    if xyz.ndim != 2 or xyz.shape != (ids.size, 3):
        raise ValueError(f"{grids}: coordinates of shape {xyz.shape} for {ids.size} grids "
                         "(expected one x y z per grid)")
    if np.unique(ids).size != ids.size:
        uniq, counts = np.unique(ids, return_counts=True)
        raise ValueError(f"{grids}: grid id {int(uniq[np.argmax(counts > 1)])} is listed twice")
    if not np.all(np.isfinite(xyz)):
        raise ValueError(f"{grids}: non-finite grid coordinates")
    mats = []
    for name, a in (("K", k), ("M", m)):
        a = sp.csr_matrix(a, dtype=float)
        if a.shape[0] != a.shape[1]:
            raise ValueError(f"{source}: {name} is {a.shape[0]} × {a.shape[1]}, not square")
        if not np.all(np.isfinite(a.data)):
            raise ValueError(f"{source}: {name} has non-finite entries")
        scale = float(np.abs(a.data).max()) if a.nnz else 0.0
        if scale == 0.0:
            raise ValueError(f"{source}: {name} is zero")
        asym = abs(a - a.T)
        worst = float(asym.data.max()) / scale if asym.nnz else 0.0
        if worst > SYMMETRY_RTOL:
            raise ValueError(f"{source}: {name} is not symmetric (max |A − Aᵀ| / max |A| = "
                             f"{worst:.2g} > {SYMMETRY_RTOL:g})")
        if np.any(a.diagonal() < 0):
            raise ValueError(f"{source}: {name} has a negative diagonal entry (row "
                             f"{int(np.argmax(a.diagonal() < 0))})")
        mats.append(a)
    kk, mm = mats
    if kk.shape != mm.shape:
        raise ValueError(f"{source}: K is {kk.shape[0]} × {kk.shape[0]} but M is "
                         f"{mm.shape[0]} × {mm.shape[0]}")
    negative = negative_eigenvalues(mm)
    if negative:
        raise ValueError(f"{source}: M is indefinite ({negative} negative eigenvalue(s), by "
                         "the inertia of its LDLᵀ factorisation); a mass matrix must be "
                         "positive (semi)definite")
    n = kk.shape[0]
    if dof_grid is None:
        d = dofs_per_node
        if d is None:
            if ids.size == 0 or n % ids.size or n // ids.size not in (3, 6):
                raise ValueError(f"{source}: {n} matrix rows for the {ids.size} grids of "
                                 f"{grids} is neither 3 nor 6 DOFs per grid")
            d = n // ids.size
        if d * ids.size != n:
            raise ValueError(f"{source}: {n} matrix rows, but the {ids.size} grids of {grids} "
                             f"× {d} DOFs = {d * ids.size}")
        dg, dc = node_major_dofs(ids, d)
    else:
        dg = np.asarray(dof_grid, dtype=np.int64).ravel()
        dc = np.asarray(dof_component, dtype=np.int64).ravel()
        if dg.size != n or dc.size != n:
            raise ValueError(f"{source}: a DOF map of {dg.size} rows for matrices of {n}")
        if np.any((dc < 1) | (dc > 6)):
            raise ValueError(f"{source}: DOF components must be 1–6 (scalar points are not "
                             "supported)")
        missing = np.setdiff1d(dg, ids)
        if missing.size:
            raise ValueError(f"{source}: grid {int(missing[0])} has matrix rows but no "
                             f"coordinates in {grids}")
        pairs = dg * 10 + dc
        if np.unique(pairs).size != n:
            raise ValueError(f"{source}: a (grid, component) pair appears twice in the DOF map")
    model = MatrixModel(kk, mm, ids, xyz, dg, dc, units, source)
    model.translation_rows()    # every grid carries its three translations
    return model


PSD_SHIFT = 1e-10
"""Shift (× max |M_ij|) under which a negative eigenvalue of M counts as round-off."""


def negative_eigenvalues(a: sp.csr_matrix) -> int:
    """The number of eigenvalues of the symmetric ``a`` below −:data:`PSD_SHIFT` ·
    max |a_ij|, by Sylvester's law of inertia: the signs of D in the LDLᵀ factorisation
    of a + δI (SuperLU with a symmetric ordering and no row pivoting, so that U's
    diagonal is D).  A factorisation that had to pivot (or failed) is settled by a
    dense eigenvalue solve when a is small enough, else by one Lanczos solve for the
    smallest eigenvalue.
    """
    import scipy.sparse.linalg as spla

    n = a.shape[0]
    if n == 0:
        return 0
    delta = PSD_SHIFT * float(abs(a).max())
    shifted = (a + delta * sp.identity(n, format="csr")).tocsc()
    try:
        lu = spla.splu(shifted, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options={"SymmetricMode": True})
        if np.array_equal(lu.perm_r, lu.perm_c):
            return int(np.count_nonzero(lu.U.diagonal() < 0))
    except RuntimeError:          # an exactly singular pivot: the eigenvalues decide
        pass
    if n <= 4000:
        w = np.linalg.eigvalsh(shifted.toarray())
        return int(np.count_nonzero(w < 0))
    w = spla.eigsh(shifted, k=1, which="SA", return_eigenvectors=False)
    return int(np.count_nonzero(w < 0))


# --------------------------------------------------------------------------- nodes


def read_nodes(path: str | Path) -> tuple[FloatArray, FloatArray]:
    """(grid ids (g,), coordinates (g, 3)) of a nodes file (module docstring).

    Raises:
        FileNotFoundError, ValueError: naming the file.
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{p}: no such nodes file")
    check_file_size(p)
    ids, xyz = [], []
    try:
        text_lines = p.read_text().splitlines()
    except UnicodeDecodeError:
        raise ValueError(f"{p}: not a text nodes file (not UTF-8)") from None
    for number, line in enumerate(text_lines, start=1):
        text = line.split("#", 1)[0].replace(",", " ").split()
        if not text:
            continue
        if len(text) != 4:
            raise ValueError(f"{p}: line {number}: expected 'grid x y z', got {line.strip()!r}")
        try:
            gid = int(text[0])
            coords = [float(v) for v in text[1:]]
        except ValueError:
            raise ValueError(f"{p}: line {number}: expected an integer grid id and three "
                             f"numbers, got {line.strip()!r}") from None
        ids.append(gid)
        xyz.append(coords)
    if not ids:
        raise ValueError(f"{p}: no grid points")
    return np.array(ids, dtype=np.int64), np.array(xyz, dtype=float)


def write_nodes(path: str | Path, grid_ids: Any, coordinates: Any, units: str = "SI") -> Path:
    """Write a nodes file with 17 significant digits (exact round trip)."""
    p = Path(path)
    unit = {"SI": "m", "mm-t-s": "mm"}[units]
    lines = [f"# grid x y z [{unit}]; matrix rows are node-major in this order"]
    lines += [f"{int(g)} {x!r} {y!r} {z!r}" for g, (x, y, z) in
              zip(np.asarray(grid_ids), np.asarray(coordinates, dtype=float).tolist(), strict=True)]
    p.write_text("\n".join(lines) + "\n")
    return p


# ------------------------------------------------------------------ Matrix Market


def write_matrix_market(path: str | Path, a: Any, comment: str = "") -> Path:
    """Write a sparse matrix with 17 significant digits: as "symmetric" (lower triangle)
    if it is exactly symmetric, else "general" (an assembled matrix can be asymmetric
    by round-off; the file then holds it exactly).
    """
    from scipy.io import mmwrite

    p = Path(path)
    mmwrite(str(p), sp.coo_matrix(a), comment=comment, field="real", precision=17,
            symmetry="symmetric" if _is_symmetric(a) else "general")
    return p if p.suffix else p.with_suffix(".mtx")


BYTES_PER_ENTRY = 48
"""Memory per stored matrix entry while reading and converting it [bytes]."""


def check_file_size(path: Path) -> None:
    """Refuse a matrix or nodes file larger than ``FXCB_MAX_INPUT_BYTES`` (default: a
    quarter of the machine's memory), naming it, before it is read.
    """
    import os

    from fxcb.budget import INPUT_ENV, memory_bytes

    size = path.stat().st_size
    text = os.environ.get(INPUT_ENV)
    limit = float(text) if text else max(memory_bytes() / 4, 64 * 2**20)
    if size > limit:
        raise ValueError(f"{path}: {size} bytes is larger than fxcb reads ({limit:.0f}; "
                         f"{INPUT_ENV} overrides it)")


def _mmread(path: Path) -> sp.csr_matrix:
    """A real Matrix Market matrix, its header checked before anything is allocated."""
    from scipy.io import mminfo, mmread

    from fxcb.budget import ENV, memory_bytes

    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    check_file_size(path)
    try:
        rows, cols, entries, fmt, field, _sym = mminfo(str(path))
    except Exception as exc:
        raise ValueError(f"{path}: not a readable Matrix Market file ({exc})") from None
    if field not in ("real", "integer", "pattern"):
        raise ValueError(f"{path}: a {field} Matrix Market matrix; K and M must be real")
    stored = float(rows) * float(cols) if fmt == "array" else float(entries)
    # each stored entry takes at least 2 bytes of text ("0\n"), a coordinate one 6 ("1 1 0\n")
    room = path.stat().st_size / (2.0 if fmt == "array" else 6.0)
    if stored > room + 1:
        raise ValueError(f"{path}: the header declares {stored:.3g} entries, more than the "
                         f"file's {path.stat().st_size} bytes can hold")
    if stored * BYTES_PER_ENTRY > memory_bytes():
        raise ValueError(f"{path}: {stored:.3g} entries need more memory than this machine's "
                         f"{memory_bytes() / 1e9:.3g} GB (set {ENV} on a bigger machine)")
    try:
        a = mmread(str(path))
    except Exception as exc:
        raise ValueError(f"{path}: not a readable Matrix Market file ({exc})") from None
    if np.iscomplexobj(a.data if sp.issparse(a) else a):
        raise ValueError(f"{path}: a complex matrix; K and M must be real")
    return sp.csr_matrix(a)


def read_matrix_market(k_path: str | Path, m_path: str | Path, nodes_path: str | Path,
                       dofs_per_node: int | None = None, units: str = "SI") -> MatrixModel:
    """K and M from two Matrix Market files and a nodes file.

    Raises:
        FileNotFoundError, ValueError: naming the file.
    """
    k_path, m_path = Path(k_path), Path(m_path)
    k, m = _mmread(k_path), _mmread(m_path)
    ids, xyz = read_nodes(nodes_path)
    return make_model(k, m, ids, xyz, dofs_per_node=dofs_per_node, units=units,
                      source=f"{k_path} + {m_path.name}", nodes_source=str(nodes_path))


# ---------------------------------------------------------------------------- OP4


def write_op4(path: str | Path, matrices: Mapping[str, Any]) -> Path:
    """Write matrices (name → square sparse matrix) as ASCII sparse double OP4."""
    from pyNastran.op4.op4 import write_op4 as _write

    p = Path(path)
    data = {name: (6 if _is_symmetric(a) else 1, sp.coo_matrix(a)) for name, a in matrices.items()}
    _write(str(p), data, name_order=list(matrices), precision="double", is_binary=False)
    return p


def _is_symmetric(a: Any) -> bool:
    a = sp.csr_matrix(a)
    return bool(a.shape[0] == a.shape[1] and abs(a - a.T).nnz == 0)


def read_op4_matrices(path: str | Path) -> dict[str, sp.csr_matrix]:
    """Every matrix of an OP4 file (ASCII or binary), by name, as scipy CSR."""
    from pyNastran.op4.op4 import read_op4

    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{p}: no such file")
    try:
        found = read_op4(str(p), debug=False, log=_quiet_log())
    except Exception as exc:
        raise ValueError(f"{p}: not a readable OP4 file ({exc})") from None
    out = {}
    for name, mat in found.items():
        data = mat.data
        if np.iscomplexobj(data.data if sp.issparse(data) else data):
            raise ValueError(f"{p}: matrix {name!r} is complex")
        out[name.strip()] = sp.csr_matrix(data, dtype=float)
    return out


def read_op4(path: str | Path, nodes_path: str | Path, k_name: str = "KAA",
             m_name: str = "MAA", dofs_per_node: int | None = None,
             units: str = "SI") -> MatrixModel:
    """K and M by name from an OP4 file, with a nodes file.

    Raises:
        FileNotFoundError, ValueError: naming the file (and the missing matrix name).
    """
    p = Path(path)
    mats = read_op4_matrices(p)
    for name in (k_name, m_name):
        if name not in mats:
            raise ValueError(f"{p}: no matrix {name!r} (the file has {', '.join(mats) or 'none'})")
    ids, xyz = read_nodes(nodes_path)
    return make_model(mats[k_name], mats[m_name], ids, xyz, dofs_per_node=dofs_per_node,
                      units=units, source=str(p), nodes_source=str(nodes_path))


# --------------------------------------------------------------------------- DMIG


def write_dmig(path: str | Path, model: MatrixModel, k_name: str = "KAAX",
               m_name: str = "MAAX") -> Path:
    """Write GRID cards and K, M as symmetric (IFO 6, upper triangle) real double DMIG
    cards, large field.  Nastran expects DMIG columns sorted; they are.
    """
    from pyNastran.bdf.bdf import BDF

    bdf = BDF(debug=None, log=_quiet_log())
    for gid, xyz in zip(model.grid_ids, model.coordinates, strict=True):
        bdf.add_grid(int(gid), [float(v) for v in xyz])
    for name, a in ((k_name, model.stiffness), (m_name, model.mass)):
        upper = sp.triu(a, format="coo")
        order = np.lexsort((upper.row, upper.col))
        rows, cols, vals = upper.row[order], upper.col[order], upper.data[order]
        gcj = list(zip(model.dof_grid[cols].tolist(), model.dof_component[cols].tolist(), strict=True))
        gci = list(zip(model.dof_grid[rows].tolist(), model.dof_component[rows].tolist(), strict=True))
        bdf.add_dmig(name, 6, 2, 2, 0, 0, gcj, gci, vals.tolist())
    p = Path(path)
    bdf.write_bdf(str(p), size=16, is_double=True, enddata=True)
    return p


def read_dmig(path: str | Path, k_name: str = "KAAX", m_name: str = "MAAX",
              units: str = "SI") -> MatrixModel:
    """K and M from DMIG cards, coordinates from GRID cards (basic system), of a
    bulk-data file (with or without executive and case control).

    Raises:
        FileNotFoundError, ValueError: naming the file (and the missing card).
    """
    from pyNastran.bdf.bdf import BDF

    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{p}: no such file")
    bdf = BDF(debug=None, log=_quiet_log())
    try:
        text = p.read_text(errors="replace")
        punch = "BEGIN BULK" not in text.upper()
        bdf.read_bdf(str(p), punch=punch, xref=False)
    except Exception as exc:
        raise ValueError(f"{p}: not a readable Nastran bulk-data file "
                         f"({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})") from None
    ids = np.array(sorted(bdf.nodes), dtype=np.int64)
    if ids.size == 0:
        raise ValueError(f"{p}: no GRID cards")
    try:
        bdf.cross_reference()
        xyz = np.array([bdf.nodes[int(g)].get_position() for g in ids], dtype=float)
    except Exception as exc:
        raise ValueError(f"{p}: GRID coordinates could not be resolved ({exc})") from None
    mats, maps = [], []
    for name in (k_name, m_name):
        if name not in bdf.dmig:
            raise ValueError(f"{p}: no DMIG {name!r} (the file has "
                             f"{', '.join(bdf.dmig) or 'none'})")
        card = bdf.dmig[name]
        if card.tin not in (1, 2):
            raise ValueError(f"{p}: DMIG {name!r} is complex (TIN {card.tin})")
        mat, rows, cols = card.get_matrix(is_sparse=True, apply_symmetry=True)
        mat = sp.csr_matrix(mat, dtype=float)
        if rows != cols:
            raise ValueError(f"{p}: DMIG {name!r} has different row and column DOFs")
        mats.append(mat)
        maps.append([rows[i] for i in range(len(rows))])
    if maps[0] != maps[1]:
        # same DOFs in another order: bring M onto K's order
        where = {tuple(gc): i for i, gc in enumerate(maps[1])}
        try:
            perm = np.array([where[tuple(gc)] for gc in maps[0]])
        except KeyError:
            raise ValueError(f"{p}: DMIG {k_name!r} and {m_name!r} have different DOFs") from None
        mats[1] = sp.csr_matrix(mats[1][perm][:, perm])
    dof_grid = np.array([int(g) for g, _ in maps[0]], dtype=np.int64)
    dof_comp = np.array([int(c) for _, c in maps[0]], dtype=np.int64)
    return make_model(mats[0], mats[1], ids, xyz, dof_grid, dof_comp, units=units,
                      source=str(p))


# --------------------------------------------------------------------------- any


def load_matrices(path: str | Path, mass: str | Path | None = None,
                  nodes: str | Path | None = None, k_name: str | None = None,
                  m_name: str | None = None, dofs_per_node: int | None = None,
                  units: str = "SI") -> MatrixModel:
    """Read K and M by the suffix of ``path``: Matrix Market (``mass`` and ``nodes``
    required), OP4 (``nodes`` required) or bulk data (DMIG + GRID).

    Raises:
        FileNotFoundError, ValueError: naming the file or the missing argument.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix in MATRIX_MARKET_SUFFIXES:
        if mass is None or nodes is None:
            raise ValueError(f"{p}: a Matrix Market stiffness needs the mass file and the "
                             "nodes file")
        return read_matrix_market(p, mass, nodes, dofs_per_node, units)
    if suffix in OP4_SUFFIXES:
        if nodes is None:
            raise ValueError(f"{p}: an OP4 file needs a nodes file")
        return read_op4(p, nodes, k_name or "KAA", m_name or "MAA", dofs_per_node, units)
    if suffix in BULK_SUFFIXES:
        return read_dmig(p, k_name or "KAAX", m_name or "MAAX", units)
    raise ValueError(f"{p}: unsupported matrix file type {p.suffix!r}; expected one of "
                     f"{', '.join(MATRIX_MARKET_SUFFIXES + OP4_SUFFIXES + BULK_SUFFIXES)}")


def _quiet_log() -> Any:
    from cpylog import SimpleLogger

    return SimpleLogger(level="error")


def petsc_to_scipy(a: Any) -> sp.csr_matrix:
    """A serial PETSc AIJ matrix as scipy CSR (``getValuesCSR``; all rows must be
    local, i.e. one process).
    """
    ai, aj, av = a.getValuesCSR()
    n_rows, n_cols = a.getSize()
    if len(ai) - 1 != n_rows:
        raise ValueError("petsc_to_scipy: the matrix is distributed; convert it serially")
    return sp.csr_matrix((np.array(av), np.array(aj), np.array(ai)), shape=(n_rows, n_cols))


def relative_difference(a: Any, b: Any) -> float:
    """Max |A − B| / max |A| over the entries (0 for identical matrices)."""
    a, b = sp.csr_matrix(a), sp.csr_matrix(b)
    d = abs(a - b)
    scale = float(abs(a).max()) or 1.0
    return float(d.max()) / scale if d.nnz else 0.0
