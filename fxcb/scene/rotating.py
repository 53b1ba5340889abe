"""Rotating-frame terms of a body whose frame turns with a prescribed ω(t) = Ω(t) n
about an axis through a joint c (imported only by rotating scenes).

With x′ = x − c, a material point's acceleration in the body frame is

    a = ü + 2 ω × u̇ + ω̇ × (x′ + u) + ω × (ω × (x′ + u)),     u = Φ p.

Projected on the basis (virtual work, δu = Φ δp), with the invariants of the model
file, S_ab^kl = ∫ρ φ_k,a φ_l,b (``modal_products``), P_ab^k = ∫ρ x_a φ_k,b
(``position_modal``), S_t = ∫ρ Φ (``modal_translation``), and for a 3 × 3 matrix A

    J(A)_kl = Σ_ab A_ab S_ab^kl,      h(A)_k = Σ_ab A_ab ∫ρ φ_k,a x′_b
                                             = Σ_ab A_ab (P_ba^k − c_b S_t,ak),

the equations of the elastic coordinates read (ñ the cross-product matrix of n)

    M̄ p̈ + (C̄ + Ω G) ṗ + (K̄ + Ω² (K_soft + K_G) + Ω̇ K_E) p
        = f_ext − Ω² h(ññ) − Ω̇ h(ñ) + S_tᵀ Rᵀ(θ) g,

* Coriolis (gyroscopic, skew):          G = J(2 ñ);
* spin softening (symmetric, ≤ 0):      K_soft = J(ññ);
* Euler / angular-acceleration coupling: K_E = J(ñ) (skew) and the load −Ω̇ h(ñ),
  the floating-frame inertia coupling of the prescribed reference motion;
* centrifugal load:                     −Ω² h(ññ) (outward, ññ x′ = −x′_⊥);
* geometric (centrifugal) stiffening:   K_G, the geometric stiffness of the prestress
  of a unit rotation about n through c, stored in the model file
  (:func:`fxcb.modelio.prestress.combine`);
* gravity g (ground frame), rotated into the body frame by θ(t) = ∫Ω dt.

In 2D (gdim = 2) only n = e_z is possible and A is restricted to the plane.
Displacements are relative to the rotating frame.  Force components of point loads
are body-frame (follower) components.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

from fxcb.arrays import FloatArray
from fxcb.scene.system import ModalSystem

EVALUATIONS = {"terms": 0}     # incremented at each assembly (tests count it)


def skew(n: FloatArray) -> FloatArray:
    """The cross-product matrix [n]× of a 3-vector (3 × 3)."""
    x, y, z = n
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def rotation_matrix(n: FloatArray, theta: float) -> FloatArray:
    """Rodrigues: R = I + sin θ ñ + (1 − cos θ) ññ."""
    s = skew(n)
    return cast(FloatArray, np.eye(3) + np.sin(theta) * s + (1.0 - np.cos(theta)) * (s @ s))


@dataclass(frozen=True)
class RotatingTerms:
    """The rotating-frame matrices and loads of the module docstring, in the modal
    coordinates η of a :class:`ModalSystem` (p = T η).

    Attributes:
        coriolis: Tᵀ J(2ñ) T, multiplies Ω.
        softening: Tᵀ J(ññ) T, multiplies Ω².
        stiffening: Tᵀ K_G(n, c) T, multiplies Ω² (zeros when not included).
        euler: Tᵀ J(ñ) T, multiplies Ω̇.
        centrifugal_load: −Tᵀ h(ññ), multiplies Ω².
        euler_load: −Tᵀ h(ñ), multiplies Ω̇.
    """

    coriolis: FloatArray
    softening: FloatArray
    stiffening: FloatArray
    euler: FloatArray
    centrifugal_load: FloatArray
    euler_load: FloatArray

    @classmethod
    def build(cls, system: ModalSystem, axis: FloatArray, centre: FloatArray,
              stiffening: bool) -> RotatingTerms:
        """The rotating-frame terms of ``system`` for a rotation about ``axis`` through ``centre``."""
        from fxcb.modelio.prestress import combine

        EVALUATIONS["terms"] += 1
        body = system.body
        gdim = system.gdim
        n = np.asarray(axis, float)
        if gdim == 2 and (n[0] != 0.0 or n[1] != 0.0):
            raise ValueError("motion.axis: a 2D (in-plane) model rotates about z only")
        inv = body.inertia
        s = np.asarray(inv["modal_products"])           # (g, g, r, r)
        pos = np.asarray(inv["position_modal"])          # (g, g, r): ∫ρ x_a φ_b
        s_t = np.asarray(inv["modal_translation"])       # (g, r)
        c = np.asarray(centre, float)[:gdim]
        q = np.transpose(pos, (1, 0, 2)) - c[None, :, None] * s_t[:, None, :]  # ∫ρ φ_a x′_b

        def j_of(a: FloatArray) -> FloatArray:
            return cast(FloatArray, np.einsum("ab,abkl->kl", a[:gdim, :gdim], s))

        def h_of(a: FloatArray) -> FloatArray:
            return cast(FloatArray, np.einsum("ab,abk->k", a[:gdim, :gdim], q))

        nt = skew(n)
        nn = nt @ nt
        t = system.transform
        kg = np.zeros((body.stiffness.shape[0],) * 2)
        if stiffening:
            if not body.geometric_stiffness:
                how = ("a matrix model has no elements to assemble it on"
                       if body.cell_type == "none"
                       else "reduce it with [output] prestress = true")
                raise ValueError(f"model: {body.name} has no geometric stiffness ({how}), or "
                                 "set effects.geometric_stiffening = false")
            kg = combine(body.geometric_stiffness, gdim, omega=n, centre=c)
        return cls(coriolis=t.T @ j_of(2.0 * nt) @ t, softening=t.T @ j_of(nn) @ t,
                   stiffening=t.T @ kg @ t, euler=t.T @ j_of(nt) @ t,
                   centrifugal_load=-(h_of(nn) @ t), euler_load=-(h_of(nt) @ t))
