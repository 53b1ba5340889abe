"""Interface nodes: joint surfaces tied to one node each, as a sparse projection.

Each joint surface S (mesh nodes x_s) is represented by an interface node at x_n
carrying the rigid-body DOFs q_n: (u_x, u_y, θ_z) in 2D, (u_x, u_y, u_z, θ_x, θ_y, θ_z)
in 3D.  A rigid motion of the node moves a point x by

    u(x) = R(x − x_n) q_n,   R(d) = [I, −[d]×]   (3D),   R(d) = [[1, 0, −d_y], [0, 1, d_x]] (2D)

Two couplings, both written as u = T q̂ with q̂ = [kept DOFs; interface-node DOFs]:

* ``rigid`` (RBE2-like): every surface DOF follows the node, u_s = R(x_s − x_n) q_n;
  all surface DOFs become dependent.
* ``averaging`` (RBE3-like): the node moves as the weighted least-squares rigid fit
  of the surface motion, q_n = G⁻¹ Σ_s w_s R_sᵀ u_s with G = Σ_s w_s R_sᵀ R_s.  The
  weights are the surface's consistent nodal areas (:func:`centred_weights`: Σ w_s = 1,
  Σ w_s x_s = x_n exactly), or equal when none are given.  The surface keeps its
  flexibility; nd pivot surface DOFs are eliminated to make q_n independent
  coordinates: u_p = A_p⁻¹ (q_n − A_o u_o).

The weights are recorded in the model file with the surface nodes, so that a
multibody code (Exudyn's ``MarkerSuperElementRigid``) attaches its joint at
Σ w_s x_s = x_n, the interface node itself.

DOF numbering.  By default the full DOFs are node-major with gdim translations per
node (dof = gdim · node + component), as for a DOLFINx vector space.  A model with
another numbering (a user's own matrices, :mod:`fxcb.reduce.matrices`) passes the
row of each translation of each node, and the rows of its rotation DOFs if the nodes
carry them (6-DOF grids): under a ``rigid`` coupling those follow the node as well,
θ_s = θ_n; under ``averaging`` they stay coordinates (RBE3 ties the node to the
surface translations only).

Then K̂ = Tᵀ K T and M̂ = Tᵀ M T.  This module is numpy only: it describes T by its
dependent rows; :mod:`fxcb.constrain.petsc` assembles it in parallel and forms
Tᵀ (A T).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from fxcb.arrays import AnyArray, FloatArray, IndexArray
from fxcb.constrain.reference import ReferenceConditions, fixed_dofs
from fxcb.vocabulary import COUPLINGS, NODE_DOFS

# Rank test of G = Σ RᵀR (rotations measured times the surface's RMS lever arm),
# relative to its largest eigenvalue: below this the surface cannot carry a coupling.
SINGULAR_RTOL = 1e-10


def rigid_map(d: FloatArray) -> FloatArray:
    """R(d) for offsets d (n, gdim) → (n, gdim, nd): the displacement of points at
    x_n + d under a unit motion of each node DOF.
    """
    n, gdim = d.shape
    if gdim == 2:
        r = np.zeros((n, 2, 3))
        r[:, 0, 0] = r[:, 1, 1] = 1.0
        r[:, 0, 2] = -d[:, 1]
        r[:, 1, 2] = d[:, 0]
        return r
    r = np.zeros((n, 3, 6))
    r[:, [0, 1, 2], [0, 1, 2]] = 1.0
    # u = θ × d: u_x = θ_y d_z − θ_z d_y, u_y = θ_z d_x − θ_x d_z, u_z = θ_x d_y − θ_y d_x
    r[:, 0, 4], r[:, 0, 5] = d[:, 2], -d[:, 1]
    r[:, 1, 3], r[:, 1, 5] = -d[:, 2], d[:, 0]
    r[:, 2, 3], r[:, 2, 4] = d[:, 1], -d[:, 0]
    return r


_MOTION_NAMES = {2: ("translation along x", "translation along y", "rotation about z"),
                 3: ("translation along x", "translation along y", "translation along z",
                     "rotation about x", "rotation about y", "rotation about z")}


@dataclass(frozen=True)
class InterfaceSurface:
    """One joint surface.

    Attributes:
        name: the interface name (spec name or physical group).
        coupling: 'rigid' or 'averaging'.
        nodes: (n_s,) sorted global mesh-node indices on the surface.
        coords: (n_s, gdim) their coordinates [length unit of the mesh].
        position: (gdim,) the interface node position x_n [length].
        weights: (n_s,) nodal weights of the surface (``fxcb.assemble.surfaces.
            surface_weights``), or None for equal ones; :meth:`node_weights` centres
            them on x_n.
    """

    name: str
    coupling: str
    nodes: IndexArray
    coords: FloatArray
    position: FloatArray
    weights: FloatArray | None = None

    def __post_init__(self) -> None:
        if self.coupling not in COUPLINGS:
            raise ValueError(f"interfaces.{self.name}.coupling: {self.coupling!r} is not one of "
                             f"{', '.join(COUPLINGS)}")
        gdim = self.coords.shape[1]
        g = self.gram()
        # G mixes translations (entries ~1) and rotations (~ℓ², ℓ the surface's RMS
        # lever arm): measured in rotations times ℓ, the rank test is free of the
        # length unit and of the part's size (a 0.2 mm face passes like a 0.2 m one)
        n_t = gdim
        d = self.coords - self.position
        w = self.node_weights() if self.nodes.size else np.zeros(0)
        ell = float(np.sqrt(np.sum(w * np.einsum("ij,ij->i", d, d)))) if d.size else 0.0
        scale = np.ones(g.shape[0])
        if ell > 0:
            scale[n_t:] = 1.0 / ell
        lam, vec = np.linalg.eigh(scale[:, None] * g * scale[None, :])
        weak = lam <= SINGULAR_RTOL * float(lam.max())
        if self.nodes.size == 0 or np.any(weak):
            motion = _MOTION_NAMES[gdim][int(np.argmax(np.abs(vec[:, int(np.argmax(weak))])))] \
                if self.nodes.size else "every motion"
            raise ValueError(
                f"interfaces.{self.name}: {self.nodes.size} mesh nodes are too few to carry a "
                f"{self.coupling} coupling ({motion} is undetermined)"
            )

    @property
    def gdim(self) -> int:
        """Spatial dimension of the surface nodes."""
        return int(self.coords.shape[1])

    def node_weights(self) -> FloatArray:
        """The weights w (n_s,) of the coupling: ``weights`` centred on x_n
        (:func:`centred_weights`), or 1 / n_s each when none were given.
        """
        if self.weights is None:
            return np.full(self.nodes.size, 1.0 / max(self.nodes.size, 1))
        return centred_weights(np.asarray(self.weights, float), self.coords, self.position)

    def gram(self) -> FloatArray:
        """G = Σ_s w_s R_sᵀ R_s (nd × nd)."""
        r = rigid_map(self.coords - self.position)
        return cast(FloatArray, np.einsum("s,sij,sik->jk", self.node_weights(), r, r))

    def averaging_operator(self) -> FloatArray:
        """A (nd × n_s·gdim) with q_n = A u_s = G⁻¹ Σ_s w_s R_sᵀ u_s, u_s node-major
        (s, component).
        """
        r = rigid_map(self.coords - self.position) * self.node_weights()[:, None, None]
        a = np.linalg.solve(self.gram(), r.reshape(-1, r.shape[2]).T)
        return a


def centred_weights(w: FloatArray, coords: FloatArray, position: FloatArray) -> FloatArray:
    """The weights nearest to ``w`` (in the metric diag(w)⁻¹, so a zero weight stays
    zero) with Σ w = 1 and Σ w_s x_s = ``position``: w' = w + diag(w) Cᵀ μ with
    C = [1ᵀ; Xᵀ] and (C diag(w) Cᵀ) μ = [1; x_n] − C w.  For w the consistent nodal
    areas and x_n the surface's centroid the correction is round-off; it makes the
    weighted centre the interface node to machine precision.

    Args:
        w: (n_s,) non-negative weights.
        coords: (n_s, gdim) node coordinates.
        position: (gdim,) the interface node x_n.

    Raises:
        ValueError: when no such weights exist (all nodes on a lower-dimensional set).
    """
    c = np.vstack([np.ones(len(w)), np.asarray(coords, float).T])     # (1 + gdim, n_s)
    target = np.concatenate([[1.0], np.asarray(position, float)])
    scale = np.concatenate([[1.0], np.full(c.shape[0] - 1, float(np.ptp(coords)) or 1.0)])
    cs, ts = c / scale[:, None], target / scale
    gram = (cs * w) @ cs.T
    try:
        mu = np.linalg.lstsq(gram, ts - cs @ w, rcond=1e-12)[0]
    except np.linalg.LinAlgError:     # pragma: no cover - lstsq converges on finite input
        raise ValueError("interface weights: cannot centre them on the node") from None
    out = w + w * (cs.T @ mu)
    for _ in range(2):                # refine: the residual to round-off
        res = ts - cs @ out
        out = out + w * (cs.T @ np.linalg.lstsq(gram, res, rcond=1e-12)[0])
    return cast(FloatArray, out)


@dataclass(frozen=True)
class Coupling:
    """u = T q̂: the projection from the coupled coordinates q̂ to the full DOFs.

    q̂ holds the kept full DOFs (in increasing order) followed by the interface-node
    DOFs (interface by interface, in NODE_DOFS order).

    Attributes:
        n_full: number of full DOFs (gdim per mesh node, dof = node · gdim + comp).
        gdim: 2 or 3.
        kept: (n_kept,) sorted full DOFs that remain coordinates (identity rows of T).
        dependent: (n_dep,) sorted full DOFs expressed through others.
        dep_rows, dep_cols, dep_vals: COO triplets of the dependent rows of T
            (row = full DOF, col = index in q̂).
        interfaces: the surfaces, in q̂ order.
    """

    n_full: int
    gdim: int
    kept: IndexArray
    dependent: IndexArray
    dep_rows: IndexArray
    dep_cols: IndexArray
    dep_vals: FloatArray
    interfaces: tuple[InterfaceSurface, ...]

    @property
    def node_dofs_per_interface(self) -> int:
        """DOFs of one interface node: 3 in 2D, 6 in 3D."""
        return len(NODE_DOFS[self.gdim])

    @property
    def n_reduced(self) -> int:
        """Size of q̂: kept DOFs plus interface-node DOFs."""
        return int(self.kept.size + self.node_dofs_per_interface * len(self.interfaces))

    @property
    def interface_offset(self) -> int:
        """Index in q̂ of the first interface-node DOF."""
        return int(self.kept.size)

    def interface_dofs(self) -> tuple[IndexArray, tuple[str, ...]]:
        """q̂ indices of all interface-node DOFs and their labels ('O.ux', …)."""
        nd = self.node_dofs_per_interface
        idx = self.interface_offset + np.arange(nd * len(self.interfaces))
        labels = tuple(f"{s.name}.{c}" for s in self.interfaces for c in NODE_DOFS[self.gdim])
        return idx, labels

    def label_index(self, label: str) -> int:
        """q̂ index of an interface-node DOF named like 'A.uy'."""
        idx, labels = self.interface_dofs()
        try:
            return int(idx[labels.index(label)])
        except ValueError:
            raise ValueError(f"reference.conditions: no interface DOF {label!r} "
                             f"(have {', '.join(labels)})") from None

    def matrix(self) -> sp.csr_matrix:
        """T as a scipy sparse matrix, n_full × n_reduced (serial use and tests)."""
        rows = np.concatenate([self.kept, self.dep_rows])
        cols = np.concatenate([np.arange(self.kept.size), self.dep_cols])
        vals = np.concatenate([np.ones(self.kept.size), self.dep_vals])
        return sp.csr_matrix((vals, (rows, cols)), shape=(self.n_full, self.n_reduced))


def couple(n_full: int, gdim: int, surfaces: Sequence[InterfaceSurface],
           translation_rows: IndexArray | None = None,
           rotation_rows: IndexArray | None = None) -> Coupling:
    """Build T for the given surfaces (see the module docstring).

    Not split: one pass over the surfaces builds the three arrays of T's dependent rows;
    the rigid and the averaging branch share the pivot bookkeeping that a split would
    pass around.

    Args:
        n_full: Number of full DOFs (rows of T).
        gdim: 2 or 3.
        surfaces: The joint surfaces; their ``nodes`` index the rows of
            ``translation_rows``.
        translation_rows: (nodes, gdim) full DOF of each translation of each node;
            None: node-major, dof = gdim · node + component.
        rotation_rows: (nodes, nd − gdim) full DOF of each rotation of each node, −1
            where the node has none; None: no rotation DOFs.  Rigid surfaces tie them
            to the node's rotations (θ_s = θ_n).

    Raises:
        ValueError: overlapping surfaces, or a surface that cannot carry its coupling.
    """
    surfaces = tuple(surfaces)
    nd = len(NODE_DOFS[gdim])
    comps = np.arange(gdim)

    def trans_dofs(nodes: IndexArray) -> IndexArray:
        if translation_rows is None:
            return np.asarray((nodes[:, None] * gdim + comps[None, :]).ravel(), dtype=np.int64)
        return np.asarray(translation_rows[nodes].ravel(), dtype=np.int64)

    def rot_dofs(nodes: IndexArray) -> tuple[IndexArray, IndexArray]:
        """Rotation rows of ``nodes`` and the node-DOF offset (gdim + k) of each."""
        if rotation_rows is None:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        r = np.asarray(rotation_rows[nodes], dtype=np.int64)
        k = np.broadcast_to(np.arange(r.shape[1]), r.shape)
        have = r >= 0
        return r[have], gdim + k[have]

    names = [s.name for s in surfaces]
    if len(set(names)) != len(names):
        raise ValueError(f"interfaces: a name is used twice in {names}")
    for i_a in range(len(surfaces)):
        for b in range(i_a + 1, len(surfaces)):
            shared = np.intersect1d(surfaces[i_a].nodes, surfaces[b].nodes)
            if shared.size:
                raise ValueError(
                    f"interfaces.{surfaces[b].name}: overlaps interface '{surfaces[i_a].name}' "
                    f"({shared.size} shared mesh nodes); interfaces must be disjoint")
    dependent_parts: list[IndexArray] = []
    pivot_info: list[tuple[FloatArray, AnyArray, IndexArray] | None] = []
    for s in surfaces:
        if s.gdim != gdim:
            raise ValueError(f"interfaces.{s.name}: coordinates are {s.gdim}D, the mesh is {gdim}D")
        dofs = trans_dofs(s.nodes)
        if s.coupling == "rigid":
            dependent_parts.append(dofs)
            dependent_parts.append(rot_dofs(s.nodes)[0])
            pivot_info.append(None)
        else:
            a = s.averaging_operator()
            _, _, perm = sla.qr(a, mode="economic", pivoting=True)
            piv = np.sort(perm[:nd])
            dependent_parts.append(dofs[piv])
            pivot_info.append((a, piv, dofs))
    dependent = np.sort(np.concatenate(dependent_parts)) if dependent_parts else np.zeros(0, np.int64)
    kept = np.setdiff1d(np.arange(n_full, dtype=np.int64), dependent)

    def col_of(full: IndexArray) -> IndexArray:
        pos = np.searchsorted(kept, full)
        if np.any(kept[np.minimum(pos, kept.size - 1)] != full):
            raise ValueError("internal: a coupling refers to an eliminated DOF")
        return pos

    rows, cols, vals = [], [], []
    for j, (s, info) in enumerate(zip(surfaces, pivot_info, strict=False)):
        node_cols = kept.size + j * nd + np.arange(nd)
        if info is None:
            r = rigid_map(s.coords - s.position)              # (n_s, gdim, nd)
            dofs = trans_dofs(s.nodes)
            rows.append(np.repeat(dofs, nd))
            cols.append(np.tile(node_cols, dofs.size))
            vals.append(r.reshape(-1))
            rot, k = rot_dofs(s.nodes)                        # θ_s = θ_n
            rows.append(rot)
            cols.append(node_cols[k])
            vals.append(np.ones(rot.size))
        else:
            a, piv, dofs = info
            other = np.setdiff1d(np.arange(dofs.size), piv)
            a_p_inv = np.linalg.inv(a[:, piv])                # nd × nd
            coef_node = a_p_inv                                # u_p = A_p⁻¹ q_n − A_p⁻¹ A_o u_o
            coef_other = -a_p_inv @ a[:, other]
            for i_p, d in enumerate(dofs[piv]):
                rows.append(np.full(nd + other.size, d))
                cols.append(np.concatenate([node_cols, col_of(dofs[other])]))
                vals.append(np.concatenate([coef_node[i_p], coef_other[i_p]]))

    def cat(x: list[AnyArray], dt: type) -> AnyArray:
        return np.concatenate(x).astype(dt) if x else np.zeros(0, dt)

    dep_rows, dep_cols, dep_vals = cat(rows, np.int64), cat(cols, np.int64), cat(vals, float)
    order = np.lexsort((dep_cols, dep_rows))
    return Coupling(n_full=n_full, gdim=gdim, kept=kept, dependent=dependent,
                    dep_rows=dep_rows[order], dep_cols=dep_cols[order], dep_vals=dep_vals[order],
                    interfaces=surfaces)


def unconstrained_rigid_motions(positions: dict[str, FloatArray], conditions: Sequence[str],
                                gdim: int) -> list[str]:
    """The rigid-body motions that the interface-node conditions leave free.

    A rigid motion with translation t and rotation θ (about the origin) moves node n by
    R(x_n) [t; θ]; the conditions fix some of those DOFs.  Returns a description of
    each independent motion in the null space (empty: all rigid motion removed).
    """
    names = NODE_DOFS[gdim]
    rows = []
    for cond in conditions:
        iface, _, comp = cond.partition(".")
        if iface not in positions or comp not in names:
            raise ValueError(f"reference.conditions: {cond!r} is not an interface DOF "
                             f"({'/'.join(names)} of {', '.join(positions)})")
        r = rigid_map(np.asarray(positions[iface], float)[None, :gdim])[0]  # motion of x_n
        full = np.vstack([r, np.hstack([np.zeros((len(names) - gdim, gdim)),
                                        np.eye(len(names) - gdim)])])
        rows.append(full[names.index(comp)])
    nd = len(names)
    c = np.array(rows).reshape(-1, nd)
    if c.shape[0]:
        _, s, vt = np.linalg.svd(c)
        rank = int(np.sum(s > 1e-10 * s.max())) if s.size else 0
        null = vt[rank:]
    else:
        null = np.eye(nd)
    scale = max([float(np.abs(np.asarray(p, float)).max()) for p in positions.values()] + [1.0])
    return [_describe(v, gdim, scale) for v in null]


def coupled_rigid_motions(coupling: Coupling, kept_coords: FloatArray, kept_comps: FloatArray,
                          with_nodes: bool, origin: FloatArray) -> FloatArray:
    """The body's rigid-body motions in coupled coordinates, R̂ with T R̂ = R.

    A rigid motion (translation t, rotation θ about ``origin``) moves a kept full DOF
    (component c of a node at x) by the row c of R(x − origin) [t; θ] (the identity
    rows of T), and an interface node by R(x_n − origin) [t; θ] in translation and θ
    in rotation: the dependent rows of T then reproduce it exactly, for both couplings
    (a rigid fit of a rigid motion is itself).

    Args:
        coupling: the interface coupling.
        kept_coords: (m, gdim) node coordinates of the kept DOFs of these rows.
        kept_comps: (m,) their components (0 … gdim−1).
        with_nodes: append the rows of the interface-node DOFs (q̂ order).
        origin: (gdim,) the point the rotations are about.

    Returns:
        (m [+ n_if·nd], nd) the translations then the rotations (NODE_DOFS order).
    """
    gdim = coupling.gdim
    nd = len(NODE_DOFS[gdim])
    r = rigid_map(np.asarray(kept_coords, float).reshape(-1, gdim) - origin)
    rows = [r[np.arange(r.shape[0]), np.asarray(kept_comps, np.int64), :]]
    if with_nodes:
        rot = np.hstack([np.zeros((nd - gdim, gdim)), np.eye(nd - gdim)])
        for s in coupling.interfaces:
            rows += [rigid_map((np.asarray(s.position, float) - origin)[None, :])[0], rot]
    return np.vstack(rows) if rows else np.zeros((0, nd))


def nodal_reference(coupling: Coupling, positions: dict[str, FloatArray],
                    conditions: Sequence[str]) -> ReferenceConditions:
    """Nodal reference conditions q̂[d] = 0 on the coupled coordinates, one per
    condition label ('<interface>.<dof>'), computed once per coupled model.

    Raises:
        ValueError: naming ``reference.conditions`` if a label is not an interface DOF
            or the conditions leave a rigid-body motion free.
    """
    free = unconstrained_rigid_motions(positions, conditions, coupling.gdim)
    if free:
        raise ValueError(f"reference.conditions: {'; '.join(free)} is unconstrained")
    conds = list(conditions)
    return fixed_dofs(coupling.n_reduced, [coupling.label_index(c) for c in conds], conds,
                      name="reference")


def _fmt(values: FloatArray, scale: float) -> str:
    """Coordinates with round-off (below 1e-9 of ``scale``) shown as 0."""
    clean = np.where(np.abs(values) < 1e-9 * scale, 0.0, values)
    return "(" + ", ".join(f"{x:.4g}" for x in clean) + ")"


def _describe(v: FloatArray, gdim: int, scale: float = 1.0) -> str:
    ntr = gdim
    t, th = v[:ntr], v[ntr:]
    axes = "xyz"
    if np.linalg.norm(th) < 1e-9 * np.linalg.norm(v):
        k = int(np.argmax(np.abs(t)))
        if abs(abs(t[k]) - np.linalg.norm(t)) < 1e-9:
            return f"translation along {axes[k]}"
        return f"translation along ({', '.join(f'{x:.3g}' for x in t / np.linalg.norm(t))})"
    if gdim == 2:
        # u = t + θ e_z × x vanishes at the pivot p: p = (t_y, −t_x)/θ ... (−θ p_y = −t_x)
        # t = −θ e_z × p  ⇒  p = (−t_y, t_x)/θ
        p = np.array([-t[1], t[0]]) / th[0]
        return f"rotation about z through {_fmt(p, scale)}"
    axis = th / np.linalg.norm(th)
    k = int(np.argmax(np.abs(axis)))
    p = np.cross(th, t) / float(th @ th)       # point on the axis (t = −θ × p)
    name = axes[k] if abs(abs(axis[k]) - 1.0) < 1e-9 else "(" + ", ".join(f"{x:.3g}" for x in axis) + ")"
    return f"rotation about {name} through {_fmt(p, scale)}"
