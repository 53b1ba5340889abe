"""A stored body in solver form: its eigenbasis, locations, loads and joint reactions.

The model's coordinates p (r,) are mapped to decoupled modal coordinates η (r',)
by p = T η, T = Z V, where

* Z (r × r') imposes the joints on a basis that still holds rigid-body modes
  (``joints = "constrain"``: Z spans null(C Φ), C the reference conditions at the
  interface rows; ``"frame-only"``: Z keeps the elastic eigenvectors only, the rigid
  coordinates held at zero), and is the identity otherwise;
* V solves (Zᵀ K̄ Z) V = (Zᵀ M̄ Z) V Λ with Vᵀ Zᵀ M̄ Z V = I, so that every basis —
  orthogonal or not (cb, improved-cb-1) — integrates through its own eigenvectors.

Then M = I, K = Λ = diag(ω²) and, for modal or Rayleigh damping, C = diag(c_j) with
c_j = 2 ζ ω_j or α + β ω_j².
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np
import scipy.linalg as sla

from fxcb.arrays import BoolArray, FloatArray, IndexArray
from fxcb.modelio import FlexibleBody
from fxcb.vocabulary import point_index, point_name

RIGID_RTOL = 1e-9      # ω² below this fraction of the largest: a rigid-body mode
AXES = "xyz"


@dataclass(frozen=True)
class Location:
    """A point of the body where loads act or outputs are read.

    Attributes:
        name: interface name, ``point<i>`` or a named point.
        position: (gdim,) [length].
        rows: Φ rows (nd × r) of its DOFs, in p-coordinates.
        dofs: the DOF names ('ux', 'uy', 'rz', …) of ``rows``.
        interface: True for an interface node (translations and rotations).
    """

    name: str
    position: FloatArray
    rows: FloatArray
    dofs: tuple[str, ...]
    interface: bool


@dataclass(frozen=True)
class ModalSystem:
    """The decoupled form of a body (see the module docstring).

    Attributes:
        body: the stored model.
        transform: T = Z V (r × r'), p = T η.
        omega2: Λ (r',) [rad²/s²].
        damping: c (r',) [1/s], the diagonal modal damping.
        rigid: (r',) True for rigid-body modes left in the basis.
        notes: (effect, reason) pairs of what the set-up did to the basis.
    """

    body: FlexibleBody
    transform: FloatArray
    omega2: FloatArray
    damping: FloatArray
    rigid: BoolArray
    notes: tuple[tuple[str, str], ...]
    point_rows: FloatArray

    @property
    def size(self) -> int:
        """Number of modal coordinates."""
        return int(self.omega2.size)

    @property
    def gdim(self) -> int:
        """Spatial dimension of the body."""
        return int(self.body.gdim)

    # -- locations -----------------------------------------------------------------
    def location(self, name: str, key: str = "at") -> Location:
        """Resolve ``name``: an interface, ``point<i>`` or a named output point."""
        b = self.body
        if name in b.interface_names:
            j = b.interface_names.index(name)
            nd = len(b.interface_dof_labels) // len(b.interface_names)
            dofs = tuple(lab.split(".", 1)[1] for lab in b.interface_dof_labels[j * nd:(j + 1) * nd])
            return Location(name, np.asarray(b.interface_positions[j], float),
                            b.interface_rows(name), dofs, True)
        names = list(b.provenance.get("point_names", []))
        idx = None
        if name in names:
            idx = names.index(name)
        elif point_index(name) is not None:
            idx = point_index(name)
        n_pts = b.output_points.shape[0]
        if idx is None or idx >= n_pts:
            have = list(b.interface_names) + [f"{point_name(0)}…{point_name(n_pts - 1)}" if n_pts else ""]
            have += names[:1] + (["…", names[-1]] if len(names) > 1 else [])
            raise ValueError(f"{key}: {name!r} is not a location of model {b.name} "
                             f"(have {', '.join(h for h in have if h)})")
        return Location(name, np.asarray(b.output_points[idx], float), self.point_rows[idx],
                        tuple(f"u{AXES[c]}" for c in range(b.gdim)), False)

    def force_vector(self, loc: Location, force: tuple[float, ...],
                     moment: tuple[float, ...] | None, key: str) -> FloatArray:
        """Generalized force Φᵀ f (r,) in p-coordinates of a point force (and moment)."""
        gdim = self.gdim
        if len(force) != gdim:
            raise ValueError(f"{key}.force: {len(force)} components for a {gdim}D model")
        f = np.zeros(loc.rows.shape[0])
        f[:gdim] = force
        if moment is not None:
            if not loc.interface:
                raise ValueError(f"{key}.moment: a moment acts on an interface node, not on "
                                 f"output point {loc.name}")
            n_rot = 1 if gdim == 2 else 3
            if len(moment) != n_rot:
                raise ValueError(f"{key}.moment: {len(moment)} components; a {gdim}D model "
                                 f"takes {n_rot}")
            f[gdim:] = moment
        return loc.rows.T @ f

    def body_force_vector(self, accel: FloatArray) -> FloatArray:
        """Generalized force ∫ρ Φᵀ b dV = S_tᵀ b (r,) of a uniform body force per unit
        mass b (gdim,) [m/s²].
        """
        s_t = np.asarray(self.body.inertia["modal_translation"])
        return cast(FloatArray, np.asarray(accel, float) @ s_t)

    # -- projections ---------------------------------------------------------------
    def to_modal(self, g: FloatArray) -> FloatArray:
        """A generalized force (…, r) in p-coordinates → η-coordinates (…, r')."""
        return g @ self.transform

    def rows_modal(self, rows: IndexArray) -> FloatArray:
        """Physical rows of the transformation expressed in the system's modal coordinates."""
        return rows @ self.transform


def _rigid_mask(omega2: FloatArray, known: int | None = None) -> BoolArray:
    """The rigid-body modes among ``omega2`` (ascending): the first ``known`` when the
    model file says how many its basis keeps (identified from the geometry when it was
    reduced), else those below RIGID_RTOL of the largest.
    """
    if known is not None:
        return np.arange(omega2.size) < known
    scale = float(np.max(np.abs(omega2))) if omega2.size else 1.0
    return np.abs(omega2) <= RIGID_RTOL * scale


def _eig(k: FloatArray, m: FloatArray) -> tuple[FloatArray, FloatArray]:
    k = 0.5 * (k + k.T)
    m = 0.5 * (m + m.T)
    lam, vec = sla.eigh(k, m)
    return lam, vec


def build(body: FlexibleBody, modal_ratio: float | FloatArray | None = None,
          rayleigh: tuple[float, float] | None = None, joints: str = "constrain") -> ModalSystem:
    """Decouple ``body`` (see the module docstring).

    Args:
        body: the reduced model.
        modal_ratio: ζ for every mode, or one ζ per mode of the decoupled basis
            (None: see ``rayleigh``; both None: undamped).
        rayleigh: (α [1/s], β [s]) of C = α M + β K.
        joints: for a basis with rigid-body modes and nodal reference conditions:
            "constrain" or "frame-only".
    """
    k, m = np.asarray(body.stiffness, float), np.asarray(body.mass, float)
    r = k.shape[0]
    notes: list[tuple[str, str]] = []
    lam, vec = _eig(k, m)
    known = body.provenance.get("rigid_modes") if isinstance(body.provenance, dict) else None
    rigid = _rigid_mask(lam, int(known) if isinstance(known, int | np.integer) else None)
    z = np.eye(r)
    conds = tuple(c for c in body.reference_conditions if c in body.interface_dof_labels)
    if rigid.any() and conds:
        if joints == "constrain":
            rows = np.array([body.interface_basis[body.interface_dof_labels.index(c)]
                             for c in conds])
            _, s, vt = np.linalg.svd(rows)
            rank = int(np.sum(s > 1e-12 * s[0])) if s.size else 0
            z = vt[rank:].T
            notes.append(("joints on the coordinates",
                          f"the basis keeps {int(rigid.sum())} rigid-body modes; the reference "
                          f"conditions {', '.join(conds)} are imposed on its coordinates "
                          f"(C Φ p = 0, {rank} independent)"))
        else:
            z = vec[:, ~rigid]
            notes.append(("frame-only joints",
                          f"the basis keeps {int(rigid.sum())} rigid-body modes; model.joints = "
                          "frame-only holds their coordinates at zero and lets the elastic modes "
                          "respond freely"))
        lam, v2 = _eig(z.T @ k @ z, z.T @ m @ z)
        transform = z @ v2
        rigid = _rigid_mask(lam)
    else:
        transform = vec
    if rigid.any():
        notes.append(("free rigid-body motion",
                      f"{int(rigid.sum())} rigid-body modes remain (no reference conditions "
                      "hold them); they drift under unbalanced loads"))
    lam = np.where(rigid, 0.0, lam)
    omega = np.sqrt(np.clip(lam, 0.0, None))
    if modal_ratio is not None:
        zeta = np.asarray(modal_ratio, float)
        if zeta.ndim and zeta.size != omega.size:
            raise ValueError(f"damping: {zeta.size} modal ratios for {omega.size} modes")
        c = 2.0 * zeta * omega
        shown = f"{float(zeta):g}" if zeta.ndim == 0 else \
            "[" + ", ".join(f"{z:g}" for z in zeta) + "]"
        notes.append(("modal damping", f"damping.modal_ratio = {shown}: c_j = 2 ζ_j ω_j"))
    elif rayleigh is not None:
        alpha, beta = rayleigh
        c = alpha + beta * lam
        notes.append(("Rayleigh damping", f"damping.rayleigh = [{alpha:g}, {beta:g}]: "
                      "c_j = α + β ω_j²"))
    else:
        c = np.zeros_like(lam)
    rows, why = checked_point_basis(body)
    if why:
        notes.append(("output points re-interpolated", why))
    return ModalSystem(body=body, transform=transform, omega2=lam, damping=c, rigid=rigid,
                       notes=tuple(notes), point_rows=rows)


# Lagrange P2 edge order of the stored cells (XDMF/VTK): tetrahedron, triangle.
_EDGES = {10: ((0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3)), 6: ((0, 1), (1, 2), (0, 2))}
POINT_BASIS_RTOL = 1e-3


def interpolate_rows(body: FlexibleBody, x: FloatArray) -> IndexArray:
    """Φ at a point (gdim × r) from the stored node basis and cells: P1/P2 Lagrange
    shape functions in the barycentric coordinates of the (affine) cell containing x.
    """
    gdim = body.gdim
    cells = body.cells
    nv = gdim + 1
    xyz = body.node_coordinates
    verts = xyz[cells[:, :nv]]                                   # (c, nv, gdim)
    jac = np.transpose(verts[:, 1:] - verts[:, :1], (0, 2, 1))  # (c, gdim, gdim)
    lam_rest = np.linalg.solve(jac, (np.asarray(x, float) - verts[:, 0])[..., None])[..., 0]
    lam = np.concatenate([1.0 - lam_rest.sum(axis=1, keepdims=True), lam_rest], axis=1)
    best = int(np.argmax(lam.min(axis=1)))
    if lam[best].min() < -1e-6:
        raise ValueError(f"output point {tuple(x)} lies outside the mesh of {body.name}")
    lb = lam[best]
    nodes = cells[best]
    if cells.shape[1] == nv:
        weights = lb
    else:
        weights = np.concatenate([lb * (2 * lb - 1),
                                  [4 * lb[i] * lb[j] for i, j in _EDGES[cells.shape[1]]]])
    return cast(IndexArray, np.einsum("n,ngr->gr", weights, body.node_basis[nodes]))


def checked_point_basis(body: FlexibleBody) -> tuple[FloatArray, str]:
    """The stored point basis, checked against the mode shapes at the nodes; rows
    that disagree (beyond POINT_BASIS_RTOL of the largest nodal value) are replaced by
    their interpolation, and the reason is returned.
    """
    rows = np.array(body.point_basis, float, copy=True)
    if body.cell_type not in ("triangle", "tetrahedron") or not rows.size or not body.cells.size:
        return rows, ""
    scale = float(np.abs(body.node_basis).max()) or 1.0
    bad = []
    for i, x in enumerate(body.output_points):
        ref = interpolate_rows(body, x)
        err = float(np.abs(ref - rows[i]).max()) / scale
        if err > POINT_BASIS_RTOL:
            rows[i] = ref
            bad.append(f"{point_name(i)} (stored rows off by {err:.1e} of max|Φ|)")
    if not bad:
        return rows, ""
    return rows, ("the model file's point basis disagrees with its own mode shapes at "
                  + ", ".join(bad) + "; Φ is re-interpolated from the node basis (P"
                  + ("2" if body.cells.shape[1] > body.gdim + 1 else "1") + " shape functions)")


def rigid_rows(system: ModalSystem, labels: tuple[str, ...]) -> FloatArray:
    """Ψ_c (n_c × n_rig): each reference DOF's value under the rigid motions
    (translation t, rotation θ about the origin): u_I = t + θ × x_I, θ_I = θ.
    """
    b = system.body
    gdim = b.gdim
    n_rig = 3 if gdim == 2 else 6
    out = np.zeros((len(labels), n_rig))
    for i, lab in enumerate(labels):
        name, d = lab.split(".", 1)
        x = np.zeros(3)
        x[:gdim] = b.interface_positions[b.interface_names.index(name)]
        comp = AXES.index(d[1])
        if d[0] == "u":
            row_t = np.eye(3)[comp]
            row_r = np.cross(x, np.eye(3)[comp])           # (θ × x)·e = θ·(x × e)
            out[i] = np.concatenate([row_t[:gdim], row_r[2:] if gdim == 2 else row_r])
        else:
            rot = np.eye(3)[comp]
            out[i] = np.concatenate([np.zeros(gdim), rot[2:] if gdim == 2 else rot])
    return out


def rigid_inertia(system: ModalSystem) -> FloatArray:
    """A_rig = Ψᵀ M Φ (n_rig × r): [S_t; S_r] (only the z row of S_r in 2D)."""
    inv = system.body.inertia
    s_t = np.asarray(inv["modal_translation"])
    s_r = np.asarray(inv["modal_rotation"])
    return np.vstack([s_t, s_r[2:] if system.gdim == 2 else s_r])


def resultant(system: ModalSystem, force: FloatArray, moment: FloatArray | None,
              position: FloatArray) -> FloatArray:
    """Ψᵀ f (n_rig,): force and moment about the origin of a point load."""
    gdim = system.gdim
    f3 = np.zeros(3)
    f3[:gdim] = force
    x3 = np.zeros(3)
    x3[:gdim] = position
    mom = np.cross(x3, f3)
    if moment is not None:
        if gdim == 2:
            mom[2] += moment[0]
        else:
            mom += np.asarray(moment)
    return np.concatenate([f3[:gdim], mom[2:] if gdim == 2 else mom])


def body_resultant(system: ModalSystem, accel: FloatArray) -> FloatArray:
    """Ψᵀ f (n_rig,) of a uniform body force per unit mass ``accel``: m b and
    m x_c × b.
    """
    inv = system.body.inertia
    m = float(inv["mass"])
    xc = np.zeros(3)
    xc[:system.gdim] = inv["centre_of_mass"]
    return resultant(system, m * np.asarray(accel, float), None, xc[:system.gdim])
