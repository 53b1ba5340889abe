"""CalculiX (``ccx``) as an independent FE code on fxcb's own mesh: a C3D10 input deck
of the P2 tetrahedral mesh, a run of ``ccx`` in a scratch directory, and the results
read back from its ``.dat`` (eigenvalues, printed displacements and integration-point
stresses) and ``.frd`` (nodal stresses).

The deck carries exactly fxcb's node positions (the DOF points of the P2 space, which
for a curved second-order gmsh mesh are its geometry nodes, so both codes integrate
over the same curved cells) written as ``%.12e`` (ccx refuses longer fields), and the
cells in VTK tetra10 order, which is ccx's C3D10 order (vertices 1–4, then the edge
nodes of 1-2, 2-3, 3-1, 1-4, 2-4, 3-4).  A cell whose vertex tetrahedron has a
negative signed volume (DOLFINx orders a cell's vertices by their global index) is
written with vertices 2 and 3 swapped, and its edge nodes with them, so that every
C3D10 has a positive Jacobian.

Steps:

* :class:`Frequency`: ``*FREQUENCY, SOLVER=SPOOLES`` (shift-invert Lanczos about 0,
  ARPACK) for the lowest ``modes`` eigenpairs of K φ = ω² M φ, with every node of the
  ``fixed`` node sets held in u_x, u_y, u_z (``*BOUNDARY``); a free body asks for
  6 more modes, its rigid ones.
* :class:`Static`: ``*STATIC`` for K u = f with nodal forces f (``*CLOAD``) and the
  same kind of clamp; displacements at chosen nodes (``*NODE PRINT``), stresses at
  the 4 integration points of chosen elements (``*EL PRINT``), and the nodal stresses
  ccx extrapolates from the integration points and averages over the elements at a
  node (``*EL FILE`` into the ``.frd``); a surface may be tied rigidly to a loaded
  reference point (:class:`Rigid`, ``*RIGID BODY``: fxcb's ``coupling = "rigid"``).

ccx prints 7 significant digits in the ``.dat`` (E14.7-style fields) and 6 in the
``.frd`` (E12.5): a comparison cannot be sharper than 1e-7 and 1e-6 relative.

Units are those of the caller (consistent: SI gives ω² in rad²/s² and f in Hz).
Stresses are returned in fxcb's Voigt order xx, yy, zz, yz, xz, xy (ccx prints xx,
yy, zz, xy, xz, yz).  Serial and numpy only; the mesh comes from
:func:`mesh_from_body` (a stored :class:`~fxcb.modelio.FlexibleBody`, any number of
ranks before), :func:`mesh_from_space` (a serial DOLFINx space, cell for cell) or arrays.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fxcb import scratch
from fxcb.arrays import FloatArray, IndexArray
from fxcb.modelio.body import FlexibleBody

#: The executable; ``FXCB_CCX`` overrides the name found on PATH.
CCX_ENV = "FXCB_CCX"
#: Edge-node permutation of a VTK/C3D10 tetra10 whose vertices 2 and 3 are swapped:
#: edges 1-2 ↔ 1-3 (positions 4 ↔ 6) and 2-4 ↔ 3-4 (8 ↔ 9); 2-3 and 1-4 stay.
_SWAP_23 = np.array([0, 2, 1, 3, 6, 5, 4, 7, 9, 8])
#: ccx's stress order (xx, yy, zz, xy, xz, yz) → fxcb's Voigt order (xx, yy, zz, yz, xz, xy).
_CCX_TO_VOIGT = np.array([0, 1, 2, 5, 4, 3])
#: Basix P2 tetrahedron DOF order (vertices, edges (2,3), (1,3), (1,2), (0,3), (0,2),
#: (0,1)) → VTK tetra10 / C3D10 order (vertices, edges (0,1), (1,2), (0,2), (0,3), (1,3), (2,3)).
_BASIX_TO_VTK = np.array([0, 1, 2, 3, 9, 6, 8, 7, 5, 4])
_NSET_PER_LINE = 8
_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


class CalculixError(RuntimeError):
    """ccx is absent, failed, timed out, or wrote output that cannot be read."""


@dataclass(frozen=True)
class TetMesh:
    """A P2 tetrahedral mesh as ccx reads it.

    Attributes:
        nodes: (N, 3) node coordinates [length]; node i is ccx node i + 1.
        cells: (E, 10) 0-based node indices per cell, VTK tetra10 = C3D10 order;
            cell e is ccx element e + 1.
        node_sets: name → 0-based node indices (names: a letter, then letters,
            digits or ``_``; ccx upper-cases them).
    """

    nodes: FloatArray
    cells: IndexArray
    node_sets: Mapping[str, IndexArray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.nodes.ndim != 2 or self.nodes.shape[1] != 3:
            raise ValueError(f"nodes must be (N, 3), got {self.nodes.shape}")
        if self.cells.ndim != 2 or self.cells.shape[1] != 10:
            raise ValueError(f"cells must be (E, 10) tetra10, got {self.cells.shape}")
        n = self.nodes.shape[0]
        if self.cells.size and (self.cells.min() < 0 or self.cells.max() >= n):
            raise ValueError("cells refer to nodes outside 0 .. N-1")
        for name, idx in self.node_sets.items():
            if not _NAME.match(name):
                raise ValueError(f"node set name {name!r} is not a ccx set name")
            if np.asarray(idx).size and (np.min(idx) < 0 or np.max(idx) >= n):
                raise ValueError(f"node set {name!r} refers to nodes outside 0 .. N-1")

    @property
    def dofs(self) -> int:
        """3 N, the displacement DOFs of the mesh."""
        return 3 * int(self.nodes.shape[0])


@dataclass(frozen=True)
class Elastic:
    """Isotropic linear-elastic material: E [stress], ν [-], ρ [mass/length³]."""

    youngs_modulus: float
    poissons_ratio: float
    density: float


@dataclass(frozen=True)
class Frequency:
    """A ``*FREQUENCY`` step: the lowest ``modes`` eigenpairs, ``fixed`` node sets clamped."""

    modes: int
    fixed: tuple[str, ...] = ()


@dataclass(frozen=True)
class Rigid:
    """A node set tied rigidly to a reference point (``*RIGID BODY``): ccx adds a
    translation node at ``position`` and a rotation node (its u_1..u_3 are the
    rotations θ_x, θ_y, θ_z), loaded by ``force`` and ``moment``.

    Attributes:
        nset: the node set tied (a surface's nodes).
        position: (3,) the reference point [length] (fxcb: the interface node).
        force: (3,) force on the reference point [force].
        moment: (3,) moment about it [force·length].
    """

    nset: str
    position: tuple[float, float, float]
    force: tuple[float, float, float] = (0.0, 0.0, 0.0)
    moment: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Static:
    """A ``*STATIC`` step, K u = f.

    Attributes:
        fixed: node sets clamped (u = 0 at each of their nodes).
        load_nodes: (L,) 0-based nodes carrying a force.
        loads: (L, 3) nodal forces [force].
        print_nodes: (P,) nodes whose displacement is printed to the ``.dat``.
        print_elements: (Q,) 0-based elements whose integration-point stresses are printed.
        nodal_stress: also write the extrapolated nodal stresses to the ``.frd``.
        rigid: node sets tied rigidly to a loaded reference point each; their motions
            (u, θ) are returned.
    """

    fixed: tuple[str, ...]
    load_nodes: IndexArray
    loads: FloatArray
    print_nodes: IndexArray
    print_elements: IndexArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    nodal_stress: bool = False
    rigid: tuple[Rigid, ...] = ()


@dataclass(frozen=True)
class CcxResult:
    """What one ccx run gave.

    Attributes:
        eigenvalues: (m,) ω² [1/s² in SI] of a frequency step (empty for a static one).
        frequencies_hz: (m,) the cycles/time column of ccx's table.
        displacements: (P, 3) u at ``Static.print_nodes`` (in their order) [length].
        element_stress: (Q, 4, 6) σ at the 4 integration points of
            ``Static.print_elements``, Voigt xx, yy, zz, yz, xz, xy [stress].
        node_stress: (N, 6) ccx's extrapolated, element-averaged nodal σ (Voigt
            order; NaN at nodes without a value), or None if not asked for.
        rigid_motion: (R, 6) u_x, u_y, u_z [length], θ_x, θ_y, θ_z [rad] of each
            ``Static.rigid`` reference point.
        seconds: wall time of the ccx process [s].
        peak_rss_mb: the ccx process's peak resident set [MB].
        cpu_seconds: its user + system CPU time [s] (less sensitive than the wall
            time to other jobs on the machine).
    """

    eigenvalues: FloatArray
    frequencies_hz: FloatArray
    displacements: FloatArray
    element_stress: FloatArray
    node_stress: FloatArray | None
    seconds: float
    peak_rss_mb: float
    cpu_seconds: float = 0.0
    rigid_motion: FloatArray = field(default_factory=lambda: np.zeros((0, 6)))


def executable() -> str | None:
    """The ccx executable (``$FXCB_CCX`` or ``ccx`` on PATH), or None if there is none."""
    return shutil.which(os.environ.get(CCX_ENV, "ccx"))


def mesh_from_body(body: FlexibleBody, sets: Mapping[str, str] | None = None) -> TetMesh:
    """The mesh of a stored 3D P2 body (its nodes, cells and surfaces).

    Args:
        body: a tetrahedral body with 10-node cells.
        sets: ccx set name → the body's interface name, surface group name or zone
            name (default: every interface surface under its own name).

    Raises:
        ValueError: the body is not P2 tetrahedral, or a set names no surface.
    """
    if body.cell_type != "tetrahedron" or body.cells.shape[1] != 10 or body.gdim != 3:
        raise ValueError(f"a C3D10 deck needs a 3D P2 tetrahedral mesh, got {body.cell_type} "
                         f"with {body.cells.shape[1]} nodes per cell")
    surfaces = {name: np.asarray(s["nodes"]) for name, s in body.interface_surfaces.items()}
    groups = {name: np.asarray(n) for name, n in {**body.surface_groups, **body.zones}.items()}
    chosen = dict(sets) if sets is not None else {n: n for n in surfaces}
    node_sets = {}
    for ccx_name, source in chosen.items():
        if source in surfaces:
            node_sets[ccx_name] = surfaces[source]
        elif source in groups:
            node_sets[ccx_name] = groups[source]
        else:
            raise ValueError(f"no interface, surface group or zone named {source!r}")
    return TetMesh(np.asarray(body.node_coordinates, float), np.asarray(body.cells, np.int64),
                   node_sets)


def mesh_from_space(space: Any, node_sets: Mapping[str, FloatArray] | None = None) -> TetMesh:
    """The mesh of a serial DOLFINx P2 vector space: node i is DOF block i (its DOF
    point), element e is cell e of the mesh, so that a field of the space and ccx's
    results index alike.

    Args:
        space: a vector Lagrange space of degree 2 on a tetrahedral mesh, one process.
        node_sets: name → block (node) indices, e.g. from
            :func:`fxcb.assemble.surfaces.surface_nodes`.

    Raises:
        ValueError: not a serial 3D P2 tetrahedral space.
    """
    mesh = space.mesh
    if mesh.comm.size != 1:
        raise ValueError("mesh_from_space is serial: gather the mesh first (mesh_from_body)")
    per_cell = space.dofmap.dof_layout.num_dofs
    if mesh.topology.dim != 3 or per_cell != 10:
        raise ValueError(f"a C3D10 deck needs a P2 tetrahedral space, got {per_cell} nodes "
                         f"per cell in {mesh.topology.dim}D")
    n_cells = mesh.topology.index_map(3).size_local
    cells = space.dofmap.list.array.reshape(-1, per_cell)[:n_cells][:, _BASIX_TO_VTK]
    xyz = space.tabulate_dof_coordinates()[:space.dofmap.index_map.size_local]
    return TetMesh(np.asarray(xyz, float), np.asarray(cells, np.int64),
                   {k: np.asarray(v, np.int64) for k, v in (node_sets or {}).items()})


def positive_cells(nodes: FloatArray, cells: IndexArray) -> IndexArray:
    """``cells`` with every negatively oriented vertex tetrahedron reflected (vertices
    2 ↔ 3 and their edges), so that det[x₂ − x₁, x₃ − x₁, x₄ − x₁] > 0 for all.
    """
    x = nodes[cells[:, :4]]
    vol = np.einsum("ij,ij->i", np.cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]), x[:, 3] - x[:, 0])
    out = cells.copy()
    neg = vol < 0
    out[neg] = cells[neg][:, _SWAP_23]
    return out


def _id_lines(ids: IndexArray) -> list[str]:
    ids = np.asarray(ids, dtype=np.int64) + 1
    return [", ".join(map(str, ids[i:i + _NSET_PER_LINE]))
            for i in range(0, ids.size, _NSET_PER_LINE)]


def deck(mesh: TetMesh, material: Elastic, step: Frequency | Static) -> str:
    """The ccx input deck (text) of ``step`` on ``mesh``.

    Raises:
        ValueError: a fixed set that the mesh does not have, or loads of the wrong shape.
    """
    for name in step.fixed:
        if name not in mesh.node_sets:
            raise ValueError(f"no node set {name!r} to clamp (sets: {sorted(mesh.node_sets)})")
    out = ["** fxcb mesh as C3D10: nodes are fxcb's DOF points", "*NODE, NSET=NALL"]
    ids = np.arange(1, mesh.nodes.shape[0] + 1)
    out += [f"{i},{x:.12e},{y:.12e},{z:.12e}" for i, (x, y, z) in zip(ids, mesh.nodes, strict=True)]
    rigid = step.rigid if isinstance(step, Static) else ()
    n = mesh.nodes.shape[0]
    for r in rigid:
        if r.nset not in mesh.node_sets:
            raise ValueError(f"no node set {r.nset!r} to tie (sets: {sorted(mesh.node_sets)})")
    if rigid:                       # reference node n + 2k + 1, rotation node n + 2k + 2
        out.append("*NODE")
        for k, r in enumerate(rigid):
            x, y, z = (float(c) for c in r.position)
            out += [f"{n + 2 * k + 1},{x:.12e},{y:.12e},{z:.12e}",
                    f"{n + 2 * k + 2},{x:.12e},{y:.12e},{z:.12e}"]
    out.append("*ELEMENT, TYPE=C3D10, ELSET=EALL")
    cells = positive_cells(mesh.nodes, np.asarray(mesh.cells, np.int64)) + 1
    out += [f"{e}," + ",".join(map(str, c)) for e, c in enumerate(cells.tolist(), start=1)]
    sets = dict(mesh.node_sets)
    if isinstance(step, Static):
        sets["FXCB_PRINT"] = np.concatenate([np.asarray(step.print_nodes, np.int64),
                                             n + np.arange(2 * len(rigid), dtype=np.int64)])
    for name, idx in sets.items():
        if np.asarray(idx).size:
            out += [f"*NSET, NSET={name}", *_id_lines(np.asarray(idx))]
    if isinstance(step, Static) and step.print_elements.size:
        out += ["*ELSET, ELSET=FXCB_EPRINT", *_id_lines(step.print_elements)]
    out += ["*MATERIAL, NAME=FXCB", "*ELASTIC",
            f"{material.youngs_modulus:.12e},{material.poissons_ratio:.12e}",
            "*DENSITY", f"{material.density:.12e}",
            "*SOLID SECTION, ELSET=EALL, MATERIAL=FXCB"]
    out += [f"*RIGID BODY, NSET={r.nset}, REF NODE={n + 2 * k + 1}, ROT NODE={n + 2 * k + 2}"
            for k, r in enumerate(rigid)]
    out.append("*STEP")
    if isinstance(step, Frequency):
        out += ["*FREQUENCY, SOLVER=SPOOLES", f"{int(step.modes)}"]
    else:
        out.append("*STATIC, SOLVER=SPOOLES")
    fixed = [n for n in step.fixed if np.asarray(mesh.node_sets[n]).size]
    if fixed:
        out += ["*BOUNDARY", *[f"{n}, 1, 3, 0." for n in fixed]]
    if isinstance(step, Static):
        f = np.asarray(step.loads, float)
        nodes = np.asarray(step.load_nodes, np.int64)
        if f.shape != (nodes.size, 3):
            raise ValueError(f"loads must be (L, 3) for L = {nodes.size} nodes, got {f.shape}")
        cl = [f"{j + 1}, {d + 1}, {f[i, d]:.12e}" for i, j in enumerate(nodes)
              for d in range(3) if f[i, d] != 0.0]
        for k, r in enumerate(rigid):
            cl += [f"{n + 2 * k + 1 + w}, {d + 1}, {float(v[d]):.12e}"
                   for w, v in ((0, r.force), (1, r.moment)) for d in range(3) if v[d] != 0.0]
        if cl:
            out += ["*CLOAD", *cl]
        if sets["FXCB_PRINT"].size:
            out += ["*NODE PRINT, NSET=FXCB_PRINT", "U"]
        if step.print_elements.size:
            out += ["*EL PRINT, ELSET=FXCB_EPRINT", "S"]
        if step.nodal_stress:
            out += ["*EL FILE", "S"]
    out.append("*END STEP")
    return "\n".join(out) + "\n"


def run(mesh: TetMesh, material: Elastic, step: Frequency | Static, *, timeout: float = 600.0,
        threads: int = 1, workdir: str | Path | None = None) -> CcxResult:
    """Write the deck, run ccx on it in a scratch directory, read the results.

    Args:
        mesh: the mesh and its node sets.
        material: E, ν, ρ.
        step: a :class:`Frequency` or a :class:`Static` step (see :func:`deck`).
        timeout: seconds after which ccx is killed (CalculixError).
        threads: OMP_NUM_THREADS of ccx (and of its BLAS).
        workdir: keep the deck and ccx's files here (default: a temporary directory,
            removed afterwards).

    Raises:
        CalculixError: ccx is absent, fails, times out, or its output is unreadable.
    """
    exe = executable()
    if exe is None:
        raise CalculixError(f"ccx is not installed (Debian calculix-ccx; or set {CCX_ENV})")
    text = deck(mesh, material, step)
    with scratch.directory("fxcb_ccx_") as tmp:
        where = Path(workdir) if workdir is not None else Path(tmp)
        where.mkdir(parents=True, exist_ok=True)
        (where / "job.inp").write_text(text)
        seconds, rss, cpu = _run_ccx(exe, where, timeout, threads)
        dat = (where / "job.dat").read_text(errors="replace")
        frd = (where / "job.frd").read_text(errors="replace") \
            if isinstance(step, Static) and step.nodal_stress else None
    if isinstance(step, Frequency):
        lam, hz = parse_eigenvalues(dat)
        if lam.size < step.modes:
            raise CalculixError(f"ccx returned {lam.size} eigenvalues of the {step.modes} asked for")
        empty = np.zeros((0, 3))
        return CcxResult(lam, hz, empty, np.zeros((0, 4, 6)), None, seconds, rss, cpu)
    disp = _displacements(dat, np.asarray(step.print_nodes, np.int64))
    n = mesh.nodes.shape[0]
    ref = _displacements(dat, n + np.arange(2 * len(step.rigid), dtype=np.int64))
    motion = ref.reshape(-1, 6)                       # (u of ref node, θ of rot node)
    est = _element_stress(dat, np.asarray(step.print_elements, np.int64))
    nst = parse_frd_stress(frd, mesh.nodes.shape[0]) if frd is not None else None
    return CcxResult(np.zeros(0), np.zeros(0), disp, est, nst, seconds, rss, cpu, motion)


def _run_ccx(exe: str, where: Path, timeout: float, threads: int) -> tuple[float, float, float]:
    """Run ``ccx -i job`` in ``where``; (wall seconds, peak RSS of that process [MB],
    its CPU seconds).
    """
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), OPENBLAS_NUM_THREADS=str(threads),
               CCX_NPROC_EQUATION_SOLVER=str(threads))
    log = where / "job.log"
    t0 = time.perf_counter()
    with open(log, "w") as out:
        proc = subprocess.Popen([exe, "-i", "job"], cwd=where, stdout=out,
                                stderr=subprocess.STDOUT, env=env)
        killed = threading.Event()

        def _kill() -> None:
            killed.set()
            proc.kill()

        timer = threading.Timer(timeout, _kill)
        timer.start()
        try:
            _, status, usage = os.wait4(proc.pid, 0)     # this child's own rusage
        finally:
            timer.cancel()
        proc.returncode = os.waitstatus_to_exitcode(status)
    seconds = time.perf_counter() - t0
    tail = log.read_text(errors="replace")[-2000:]
    if killed.is_set():
        raise CalculixError(f"ccx timed out after {timeout:g} s")
    if proc.returncode != 0 or "*ERROR" in tail or not (where / "job.dat").exists():
        raise CalculixError(f"ccx failed (exit {proc.returncode}):\n{tail}")
    return seconds, usage.ru_maxrss / 1024.0, usage.ru_utime + usage.ru_stime


_FLOAT = r"[-+]?\d*\.?\d+(?:[eE][-+]?\d+)?"


def parse_eigenvalues(dat: str) -> tuple[FloatArray, FloatArray]:
    """The eigenvalue table of a ccx ``.dat``: (ω² [1/s²], f [cycles/s]) per mode, in
    mode order (the table's first step only).

    Raises:
        CalculixError: the file has no eigenvalue table.
    """
    at = dat.find("E I G E N V A L U E   O U T P U T")
    if at < 0:
        raise CalculixError("no eigenvalue table in the ccx .dat")
    row = re.compile(rf"^\s*(\d+)\s+({_FLOAT})\s+({_FLOAT})\s+({_FLOAT})\s+({_FLOAT})\s*$")
    lam, hz = [], []
    started = False
    for line in dat[at:].splitlines()[1:]:
        m = row.match(line)
        if m:
            started = True
            lam.append(float(m.group(2)))
            hz.append(float(m.group(4)))
        elif started and line.strip():
            break
    return np.array(lam), np.array(hz)


def _blocks(dat: str, header: str) -> list[list[list[str]]]:
    """The numeric rows (split) of every ``.dat`` block whose header starts with ``header``."""
    out: list[list[list[str]]] = []
    cur: list[list[str]] | None = None
    for line in dat.splitlines():
        s = line.strip()
        if s.startswith(header):
            cur = []
            out.append(cur)
        elif cur is not None:
            if not s:
                if cur:
                    cur = None
                continue
            parts = s.split()
            if not re.match(r"^\d+$", parts[0]):
                cur = None
                continue
            cur.append(parts)
    return out


def _displacements(dat: str, nodes: IndexArray) -> FloatArray:
    if not nodes.size:
        return np.zeros((0, 3))
    blocks = _blocks(dat, "displacements (vx,vy,vz)")
    if not blocks:
        raise CalculixError("no displacement block in the ccx .dat")
    got = {int(r[0]): [float(v) for v in r[1:4]] for r in blocks[-1]}
    try:
        return np.array([got[int(n) + 1] for n in nodes])
    except KeyError as exc:
        raise CalculixError(f"ccx printed no displacement of node {exc}") from None


def _element_stress(dat: str, elements: FloatArray) -> FloatArray:
    if not elements.size:
        return np.zeros((0, 4, 6))
    blocks = _blocks(dat, "stresses (elem, integ.pnt.,sxx,syy,szz,sxy,sxz,syz)")
    if not blocks:
        raise CalculixError("no stress block in the ccx .dat")
    got: dict[int, list[list[float]]] = {}
    for r in blocks[-1]:
        got.setdefault(int(r[0]), []).append([float(v) for v in r[2:8]])
    try:
        s = np.array([got[int(e) + 1] for e in elements])
    except KeyError as exc:
        raise CalculixError(f"ccx printed no stress of element {exc}") from None
    if s.shape[1:] != (4, 6):
        raise CalculixError(f"expected 4 integration points of 6 stresses, got {s.shape[1:]}")
    return s[:, :, _CCX_TO_VOIGT]


def parse_frd_stress(frd: str, n_nodes: int) -> FloatArray:
    """The last STRESS block of an ASCII ``.frd``: (n_nodes, 6) nodal σ, Voigt xx, yy,
    zz, yz, xz, xy (NaN where a node has none).

    Raises:
        CalculixError: no STRESS block.
    """
    lines = frd.splitlines()
    starts = [i for i, ln in enumerate(lines) if ln.startswith(" -4  STRESS")]
    if not starts:
        raise CalculixError("no STRESS block in the ccx .frd")
    out = np.full((n_nodes, 6), np.nan)
    for ln in lines[starts[-1] + 1:]:
        if ln.startswith(" -3"):
            break
        if not ln.startswith(" -1"):
            continue
        node = int(ln[3:13])
        vals = [float(ln[13 + 12 * k: 25 + 12 * k]) for k in range(6)]
        if 1 <= node <= n_nodes:
            out[node - 1] = vals
    return out[:, _CCX_TO_VOIGT]
