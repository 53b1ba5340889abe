"""Floating-frame inertia invariants of a body and its modes from the consistent FE
mass matrix (exact for the discretisation; origin of the body frame).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fxcb.arrays import FloatArray
from fxcb.la_petsc import allsum, matmul


@dataclass(frozen=True)
class Invariants:
    """Floating-frame inertia invariants of the body and its modes (consistent mass,
    exact for the discretisation; origin of the body frame).

    Attributes:
        mass: m = ∫ρ dV [mass unit of the spec: kg in SI, t in mm-t-s].
        centre_of_mass: (gdim,) ∫ρ x dV / m.
        inertia: (3, 3) ∫ρ (|x|² I − x xᵀ) dV about the origin (in 2D the in-plane
            body is taken at z = 0).
        modal_translation: (gdim, r) S_t = ∫ρ Φ dV = R_tᵀ M Φ.
        modal_rotation: (3, r) S_r = ∫ρ x × Φ dV = R_rᵀ M Φ (only row z in 2D).
        modal_products: (gdim, gdim, r, r) S_ab^kl = ∫ρ φ_k,a φ_l,b dV.
        position_modal: (gdim, gdim, r) ∫ρ x_a φ_k,b dV.
    """

    mass: float
    centre_of_mass: FloatArray
    inertia: FloatArray
    modal_translation: FloatArray
    modal_rotation: FloatArray
    modal_products: FloatArray
    position_modal: FloatArray


def invariants(space: Any, mass: Any, modes_local: FloatArray) -> Invariants:
    """The inertia invariants of :class:`Invariants` from the consistent mass matrix."""
    gdim = space.mesh.geometry.dim
    comm = space.mesh.comm
    imap = space.dofmap.index_map
    n_own = imap.size_local
    x = space.tabulate_dof_coordinates()[:n_own, :gdim]          # node coordinates
    # Field vectors (owned DOFs, node-major): e_a (translation) and x_a e_b.
    def field(a_comp: int, weight: FloatArray | None = None) -> FloatArray:
        v = np.zeros((n_own, gdim))
        v[:, a_comp] = 1.0 if weight is None else weight
        return v.reshape(-1)

    trans = np.column_stack([field(a) for a in range(gdim)])
    xe = np.column_stack([field(b, x[:, a]) for a in range(gdim) for b in range(gdim)])
    basis = np.hstack([trans, xe])
    mb = matmul(mass, basis)
    gram = allsum(comm, basis.T @ mb)                             # ∫ρ f·g
    mass_total = float(np.mean(np.diag(gram)[:gdim]))
    first = np.array([gram[a, gdim + a * gdim + a] for a in range(gdim)])  # ∫ρ x_a
    second = np.zeros((gdim, gdim))                               # ∫ρ x_a x_b
    for a in range(gdim):
        for b in range(gdim):
            ia, ib = gdim + a * gdim + 0, gdim + b * gdim + 0
            second[a, b] = gram[ia, ib]                           # component 0 carries x_a·x_b
    inertia = np.zeros((3, 3))
    s3 = np.zeros((3, 3))
    s3[:gdim, :gdim] = second
    inertia = np.trace(s3) * np.eye(3) - s3
    s_t = allsum(comm, trans.T @ matmul(mass, modes_local))       # (gdim, r)
    xm = allsum(comm, xe.T @ matmul(mass, modes_local)).reshape(gdim, gdim, -1)  # ∫ρ x_a φ_b
    if gdim == 3:
        s_r = np.array([xm[1, 2] - xm[2, 1], xm[2, 0] - xm[0, 2], xm[0, 1] - xm[1, 0]])
    else:
        s_r = np.vstack([np.zeros((2, xm.shape[2])), xm[0, 1] - xm[1, 0]])
    r = modes_local.shape[1]
    comp = modes_local.reshape(n_own, gdim, r)
    products = np.zeros((gdim, gdim, r, r))
    for a in range(gdim):
        pa = np.zeros_like(modes_local)
        pa.reshape(n_own, gdim, r)[:, 0, :] = comp[:, a, :]       # φ_a placed in component 0
        mpa = matmul(mass, pa)
        for b in range(gdim):
            pb = np.zeros_like(modes_local)
            pb.reshape(n_own, gdim, r)[:, 0, :] = comp[:, b, :]
            products[a, b] = allsum(comm, pb.T @ mpa).T
    return Invariants(mass=mass_total, centre_of_mass=first / mass_total, inertia=inertia,
                      modal_translation=s_t, modal_rotation=s_r, modal_products=products,
                      position_modal=xm)
