"""Reduce a user's own K and M (:class:`fxcb.assemble.matrices.MatrixModel`) with
fxcb's methods: interfaces given as grid-id sets, tied to interface nodes by the same
rigid (RBE2-like) and averaging (RBE3-like) couplings as meshed parts, then reference
conditions and the Craig–Bampton family.

Coupling.  :func:`fxcb.constrain.interfaces.couple` builds u = T q̂ from the model's
DOF map: the rows of u_x, u_y, u_z of each grid, and of θ_x, θ_y, θ_z where the grids
carry rotations.  A rigid (RBE2-like) coupling ties every surface DOF to the node,
rotations included (θ_s = θ_n); averaging (RBE3-like) ties the node to the surface
translations and leaves the grid rotations as coordinates.  T is the same
:class:`Coupling` as for a meshed part, so K̂ = Tᵀ K T, M̂ = Tᵀ M T come from scipy
(scipy backend) or from the meshed pipeline's PETSc triple product (PETSc backend).

The interface node sits at ``position`` or, by default, at the mean of its grids'
coordinates (equal weights; a meshed part uses the area-weighted surface centroid).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from fxcb.arrays import FloatArray, IndexArray
from fxcb.assemble.inertia import Invariants
from fxcb.assemble.matrices import MatrixModel
from fxcb.constrain import Partition, fixed_dofs
from fxcb.constrain.interfaces import (
    Coupling,
    InterfaceSurface,
    couple,
    unconstrained_rigid_motions,
)
from fxcb.reduce.backend import Backend
from fxcb.reduce.methods import reduce
from fxcb.reduce.model import ReducedModel
from fxcb.reduce.scipy import SCIPY
from fxcb.vocabulary import COUPLINGS, DEFAULT_METHOD, MEAN_AXIS, Method


@dataclass(frozen=True)
class GridInterface:
    """An interface of a matrix model.

    Attributes:
        name: Interface name (as in a spec's ``[interfaces.<name>]``).
        grids: Grid ids of its surface.
        coupling: "rigid" or "averaging".
        position: Interface node position (3,) [model length unit]; None: the mean of
            the grids' coordinates.
    """

    name: str
    grids: tuple[int, ...]
    coupling: str = "rigid"
    position: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class CoupledMatrices:
    """The model with its interface nodes tied in.

    Attributes:
        model: The matrices read.
        coupling: T described as a :class:`Coupling` in the model's row order (kept
            identity rows, then the interface-node DOFs; rotation ties included).
        projection: T, n × n̂ (model row order), q = T q̂ (``coupling.matrix()``).
        stiffness, mass: K̂ = Tᵀ K T, M̂ = Tᵀ M T, n̂ × n̂.
        interface_index: (6 · interfaces,) q̂ indices of the interface-node DOFs.
        interface_labels: Their names, "O.ux", …
        positions: Interface name -> node position (3,).
    """

    model: MatrixModel
    coupling: Coupling
    projection: sp.csr_matrix
    stiffness: sp.csr_matrix
    mass: sp.csr_matrix
    interface_index: IndexArray
    interface_labels: tuple[str, ...]
    positions: dict[str, FloatArray]

    def label_index(self, label: str) -> int:
        """q̂ index of an interface-node DOF named like "A.uy"."""
        try:
            return int(self.interface_index[self.interface_labels.index(label)])
        except ValueError:
            raise ValueError(f"reference.conditions: no interface DOF {label!r} (have "
                             f"{', '.join(self.interface_labels)})") from None


@dataclass(frozen=True)
class MatrixReduction:
    """A reduced model of a matrix model: ``reduced.transform`` is in q̂ coordinates;
    the full-DOF basis is ``coupled.projection @ reduced.transform``.
    """

    coupled: CoupledMatrices
    reduced: ReducedModel

    @property
    def frequencies_hz(self) -> FloatArray:
        """Natural frequencies of the reduced model (r,) [Hz]."""
        return self.reduced.frequencies_hz


def couple_matrices(model: MatrixModel, interfaces: Sequence[GridInterface]) -> CoupledMatrices:
    """Tie each interface's grids to an interface node (module docstring).

    Raises:
        ValueError: naming ``interfaces.<name>.grids`` / ``.coupling`` / ``.position``.
    """
    if not interfaces:
        raise ValueError("interfaces: a matrix model needs at least one interface")
    trans = model.translation_rows()
    surfaces = []
    for iface in interfaces:
        key = f"interfaces.{iface.name}"
        if iface.coupling not in COUPLINGS:
            raise ValueError(f"{key}.coupling: {iface.coupling!r} is not one of {', '.join(COUPLINGS)}")
        if len(iface.grids) == 0:
            raise ValueError(f"{key}.grids: empty")
        idx = np.sort(model.grid_index(iface.grids, f"{key}.grids"))
        if np.unique(idx).size != idx.size:
            raise ValueError(f"{key}.grids: a grid id is listed twice")
        xyz = model.coordinates[idx]
        if iface.position is None:
            pos = xyz.mean(axis=0)
        else:
            pos = np.asarray(iface.position, dtype=float)
            if pos.shape != (3,) or not np.all(np.isfinite(pos)):
                raise ValueError(f"{key}.position must be [x, y, z], got {iface.position!r}")
        surfaces.append(InterfaceSurface(iface.name, iface.coupling, idx, xyz, pos))
    coupling = couple(model.n, 3, surfaces, translation_rows=trans,
                      rotation_rows=model.rotation_rows())
    if coupling.n_reduced == 0:
        raise ValueError("interfaces: no coordinates left after coupling")
    t = coupling.matrix()
    k_hat = sp.csr_matrix(t.T @ model.stiffness @ t)
    m_hat = sp.csr_matrix(t.T @ model.mass @ t)
    positions = {s.name: s.position for s in surfaces}
    index, labels = coupling.interface_dofs()
    return CoupledMatrices(model, coupling, t, k_hat, m_hat, index, labels, positions)


def reduce_matrices(model: MatrixModel, interfaces: Sequence[GridInterface],
                    conditions: Sequence[str] | str, method: str | Method = DEFAULT_METHOD,
                    fixed_interface_modes: int = 20, modes: int | None = None,
                    backend: Backend = SCIPY) -> MatrixReduction:
    """Couple, impose the reference conditions and reduce (paper Sections 3 and 5).

    Args:
        model: K, M and grids.
        interfaces: The interfaces (grid-id sets).
        conditions: Reference conditions "<interface>.<dof>", dof in ux uy uz rx ry rz,
            or "mean-axis" (free-free: no reference conditions; the rigid-body modes
            are among the results), or none (empty: method cb, the same free-free
            basis).
        method: normal-modes | cb | cb-orthogonal | improved-cb-1 | improved-cb-2.
        fixed_interface_modes: k of Eq. 22.
        modes: Retained modes (required for normal-modes).
        backend: Linear-algebra backend (scipy by default; a ``PetscBackend`` gets
            K̂, M̂ converted to PETSc, serial).

    Raises:
        ValueError: naming the interface or ``reference.conditions``.
        fxcb.reduce.EigenCheckError: a failed eigen check.
    """
    meth = Method.parse(method)
    coupled = couple_matrices(model, interfaces)
    n_hat = coupled.stiffness.shape[0]
    reference = None
    if conditions != MEAN_AXIS and len(conditions):
        free = unconstrained_rigid_motions(coupled.positions, list(conditions), 3)
        if free:
            raise ValueError(f"reference.conditions: {'; '.join(free)} is unconstrained")
        reference = fixed_dofs(n_hat, [coupled.label_index(c) for c in conditions],
                               list(conditions), name="reference")
    partition = Partition.from_boundary(n_hat, coupled.interface_index, coupled.interface_labels)
    rigid = matrix_rigid_motions(coupled)
    k_hat, m_hat = coupled.stiffness, coupled.mass
    if getattr(backend, "name", "") == "petsc":
        # the meshed pipeline's operations: K, M as PETSc matrices, K̂ = Tᵀ (K T)
        # (MatMatMult, MatTransposeMatMult: fxcb.constrain.petsc.triple_product)
        from fxcb.constrain.petsc import couple_operators
        from fxcb.la_petsc import from_scipy

        k_hat, m_hat, _ = couple_operators(from_scipy(model.stiffness), from_scipy(model.mass),
                                           coupled.coupling)
    reduced = reduce(k_hat, m_hat, meth, partition=partition,
                     reference=reference, n_fixed=fixed_interface_modes, n_modes=modes,
                     backend=backend, rigid=rigid)
    return MatrixReduction(coupled, reduced)


def matrix_rigid_motions(coupled: CoupledMatrices) -> FloatArray:
    """The body's six rigid-body motions in the coupled coordinates q̂ (n̂ × 6), T R̂ = R:
    a kept translation row of grid x moves by row c of R(x − o) [t; θ], a kept rotation
    row by θ_c, an interface node by R(x_n − o) [t; θ] and θ, with o the centre of the
    grids' bounding box (as :func:`fxcb.constrain.interfaces.coupled_rigid_motions`
    for a mesh, with rotation DOFs).
    """
    from fxcb.constrain.interfaces import rigid_map

    model, coupling = coupled.model, coupled.coupling
    xyz = model.coordinates
    origin = 0.5 * (xyz.min(axis=0) + xyz.max(axis=0))
    kept = coupling.kept
    grid_pos = model.grid_index(model.dof_grid[kept])
    comp = model.dof_component[kept] - 1                       # 0–5
    r = rigid_map(xyz[grid_pos] - origin)                      # (k, 3, 6)
    rows = np.zeros((kept.size, 6))
    trans = comp < 3
    rows[trans] = r[np.flatnonzero(trans), comp[trans], :]
    rows[np.flatnonzero(~trans), comp[~trans]] = 1.0
    node_rows = []
    rot = np.hstack([np.zeros((3, 3)), np.eye(3)])
    for s in coupling.interfaces:
        node_rows += [rigid_map((np.asarray(s.position, float) - origin)[None, :])[0], rot]
    return np.vstack([rows, *node_rows])


def matrix_invariants(model: MatrixModel, full_modes: FloatArray) -> Invariants:
    """The floating-frame inertia invariants of a matrix model (about the origin of its
    coordinates), as :func:`fxcb.assemble.inertia.invariants` for a mesh.

    With the rigid-body vectors of the DOF map, a translation t_a (u = e_a at every
    grid, rotations 0) and a rotation θ_a about the origin (u = e_a × x at the
    translation rows, θ = e_a at the rotation rows of 6-DOF grids):

        m = t_aᵀ M t_a,  m c_a = (x_a e_b-field)ᵀ M t_b summed as for a mesh,
        J = [θ_a]ᵀ M [θ_b] (3 × 3: includes the rotary inertia of rotation DOFs),
        S_t = [t_a]ᵀ M Φ,  S_r = [θ_a]ᵀ M Φ,
        ∫ρ x_a φ_b → (x_a e_b-field)ᵀ M Φ,  S_ab^kl → (φ_k,a e_0-field)ᵀ M (φ_l,b e_0-field)

    where a field is placed at the translation rows only.  For 3-DOF grids these are
    the mesh formulas; with rotation DOFs J and S_r also carry the rotary terms.

    Args:
        model: K, M and the DOF map.
        full_modes: Φ on the model's rows (n × r).

    Returns:
        The invariants (modal arrays over the r modes).
    """
    trans = model.translation_rows()                     # (g, 3)
    rot = model.rotation_rows()                          # (g, 3), −1 absent
    x = model.coordinates
    n, r = model.n, full_modes.shape[1]
    mass = model.mass

    def field(values: FloatArray) -> FloatArray:         # (g, 3) → (n,) on the translations
        v = np.zeros(n)
        v[trans.ravel()] = values.ravel()
        return v

    def unit(a: int, weight: FloatArray | None = None) -> FloatArray:
        f = np.zeros_like(x)
        f[:, a] = 1.0 if weight is None else weight
        return field(f)

    t = np.column_stack([unit(a) for a in range(3)])
    th = np.zeros((n, 3))
    for a in range(3):
        e = np.zeros(3)
        e[a] = 1.0
        th[:, a] = field(np.cross(e, x))
        have = rot[:, a] >= 0
        th[rot[have, a], a] = 1.0
    xe = np.column_stack([unit(b, x[:, a]) for a in range(3) for b in range(3)])
    m_t = mass @ t
    total = float(np.mean(np.einsum("ia,ia->a", t, m_t)))
    first = np.array([xe[:, 3 * a + a] @ m_t[:, a] for a in range(3)])
    inertia = th.T @ (mass @ th)
    mphi = mass @ full_modes
    s_t = t.T @ mphi
    s_r = th.T @ mphi
    xm = (xe.T @ mphi).reshape(3, 3, r)
    comp = np.zeros((3, n, r))
    for a in range(3):
        comp[a][trans[:, 0]] = full_modes[trans[:, a]]     # φ_a placed in component 0
    products = np.zeros((3, 3, r, r))
    for a in range(3):
        mpa = mass @ comp[a]
        for b in range(3):
            products[a, b] = (comp[b].T @ mpa).T
    return Invariants(mass=total, centre_of_mass=first / total, inertia=inertia,
                      modal_translation=s_t, modal_rotation=s_r, modal_products=products,
                      position_modal=xm)
