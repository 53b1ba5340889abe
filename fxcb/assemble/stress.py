"""Modal stress and strain recovery with DOLFINx 0.5.2: stress shapes σ_j = σ(φ_j).

For a displacement u in the vector Lagrange space V of degree p, the linear-elastic
strain and stress

    ε(u) = ½(∇u + ∇uᵀ),      σ(u) = λ tr(ε) I + 2 μ ε      (plane stress: λ → λ*)

are discontinuous across elements (degree p − 1 on straight cells).  They are
recovered at the mesh nodes (the DOF points of V) by an L2 projection onto the
continuous scalar Lagrange space S of the same degree, component by component:

    M_S s_c = b_c,     (M_S)_ik = ∫ ψ_i ψ_k dx,   (b_c)_i = ∫ [σ(u)]_c ψ_i dx.

All r displacement vectors are handled at once: the right-hand sides come from one
rectangular matrix B (rows: the Voigt components of a blocked Lagrange space of
degree p, columns: V), assembled once, B = ∫ voigt(σ(u)) · w dx, so
[b_c]_j = (B U)_{node, c, j} is one sparse–dense product; M_S is factorised once
(MUMPS Cholesky) and solved for all n_v · r columns in one blocked solve.  The strain
is ε = C⁻¹ s at the nodes: the projection acts on every component alike and C is
constant (one homogeneous material), so C⁻¹ P(σ(u)) = P(ε(u)) exactly.  Nothing is
compiled or assembled per vector, and the recovery is linear: the stress of Σ_j q_j φ_j
is Σ_j q_j σ_j to round-off.

Components (Voigt order, :data:`fxcb.durability.stress.VOIGT_3D` / ``VOIGT_2D``):
3D xx, yy, zz, yz, xz, xy; 2D plane stress xx, yy, xy (σ_zz = 0).  Strains
(:data:`fxcb.durability.stress.STRAIN_3D` / ``STRAIN_2D``) are tensor components
(ε_xy = γ_xy/2); in 2D they are xx, yy, zz, xy, with the out-of-plane
ε_zz = −ν/(1−ν)(ε_xx + ε_yy) of plane stress.
Units: stress in the unit of E (Pa for SI), strain dimensionless, per unit of the
vector's amplitude.  The plane-stress thickness does not enter (σ is per unit volume;
t cancels in the projection).  Von Mises (:func:`fxcb.durability.stress.von_mises`) is a
derived, viewing quantity: it is not linear in the modal coordinates.

One homogeneous material: per-region materials (``materials`` of
:func:`fxcb.assemble.elasticity.assemble`) are not supported yet, and a continuous
projection would smear the stress jump at a material interface anyway.

Under MPI each process returns its owned nodes only, in V's local node order (the
owned rows of the vectors it was given).  PETSc is reached through
:mod:`fxcb.la_petsc` only.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fxcb.arrays import FloatArray
from fxcb.assemble.elasticity import Material
from fxcb.durability.stress import compliance, components, strain_components
from fxcb.la_petsc import destroy, factor_solve, factorize, matmul


@dataclass(frozen=True)
class StressShapes:
    """Recovered nodal stress (and strain) of r displacement vectors.

    Attributes:
        components: Voigt component names of the stress (6 in 3D, 3 in 2D).
        stress: (n_own, n_v, r) σ at the owned nodes [unit of E].
        strain: (n_own, n_e, r) ε (tensor components, order ``strain_components``:
            6 in 3D, 4 in 2D) [-], or None if not asked.
        coordinates: (n_own, gdim) the owned nodes [length].
        degree: Lagrange degree of the projection space (that of V).
        method: "l2-projection".
    """

    components: tuple[str, ...]
    stress: FloatArray
    strain: FloatArray | None
    coordinates: FloatArray
    degree: int
    method: str = "l2-projection"

    @property
    def strain_components(self) -> tuple[str, ...]:
        """Component names of ``strain`` (3D as ``components``; 2D xx, yy, zz, xy)."""
        return strain_components(3 if len(self.components) == 6 else 2)

    def von_mises(self) -> FloatArray:
        """(n_own, r) von Mises stress of each vector on its own (viewing only: not
        linear, never combine these across vectors).
        """
        from fxcb.durability.stress import von_mises

        return von_mises(np.moveaxis(self.stress, 2, 1))


def _voigt(t: Any, gdim: int) -> list[Any]:
    """Voigt components of a UFL tensor, in the documented order."""
    if gdim == 3:
        return [t[0, 0], t[1, 1], t[2, 2], t[1, 2], t[0, 2], t[0, 1]]
    return [t[0, 0], t[1, 1], t[0, 1]]


class StressRecovery:
    """Compiled forms, B and the M_S factorisation for one space and material; call
    :meth:`recover` for any number of vector blocks, then :meth:`destroy`.

    Args:
        space: the displacement space V (vector Lagrange, block size gdim).
        material: E and ν (ρ unused).
        strain: also recover the strains.
    """

    def __init__(self, space: Any, material: Material, strain: bool = True) -> None:
        import ufl
        from dolfinx import fem
        from dolfinx.fem.petsc import assemble_matrix
        mesh = space.mesh
        self.space = space
        self.gdim = gdim = int(mesh.geometry.dim)
        self.components = components(gdim)
        self.with_strain = strain
        nv = len(self.components)
        self.n_fields = nv
        self.material = material
        element = space.ufl_element()
        self.degree = int(element.degree())
        scalar = fem.FunctionSpace(mesh, ("Lagrange", self.degree))
        blocked = fem.VectorFunctionSpace(mesh, ("Lagrange", self.degree), dim=self.n_fields)
        imap = space.dofmap.index_map
        self.n_own = int(imap.size_local)
        ref = space.tabulate_dof_coordinates()[:self.n_own]
        for other in (scalar, blocked):
            om = other.dofmap.index_map
            if om.size_local != self.n_own or om.local_range != imap.local_range or \
                    not np.array_equal(other.tabulate_dof_coordinates()[:self.n_own], ref):
                raise RuntimeError("stress recovery: the projection space's node numbering "
                                   "differs from the displacement space's")
        self.coordinates = np.array(ref[:, :gdim], copy=True)

        lam, mu = material.lame
        if gdim == 2:
            lam = 2 * lam * mu / (lam + 2 * mu)
        u = ufl.TrialFunction(space)
        eps = ufl.sym(ufl.grad(u))
        sig = lam * ufl.tr(eps) * ufl.Identity(gdim) + 2 * mu * eps
        fields = _voigt(sig, gdim)
        w = ufl.TestFunction(blocked)
        b = assemble_matrix(fem.form(ufl.inner(ufl.as_vector(fields), w) * ufl.dx))
        b.assemble()
        p, s = ufl.TrialFunction(scalar), ufl.TestFunction(scalar)
        m = assemble_matrix(fem.form(p * s * ufl.dx))
        m.assemble()
        ksp = factorize(m, "mumps-cholesky", prefix="fxcb_stress_")
        self._b, self._m, self._ksp = b, m, ksp

    def recover(self, vectors: FloatArray) -> StressShapes:
        """Stress (and strain) of displacement vectors at the owned nodes.

        Args:
            vectors: (n_own · gdim, r) owned DOF values of V, node-major
                (``full_modes`` of :mod:`fxcb.pipeline.component`).

        Returns:
            The :class:`StressShapes` (collective under MPI).
        """
        u = np.asarray(vectors, dtype=float)
        if u.ndim == 1:
            u = u[:, None]
        if u.shape[0] != self.n_own * self.gdim:
            raise ValueError(f"vectors have {u.shape[0]} rows; the space owns "
                             f"{self.n_own * self.gdim} DOFs here")
        r = u.shape[1]
        nf, nv = self.n_fields, len(self.components)
        if r == 0:
            empty = np.zeros((self.n_own, nv, r))
            ne = len(strain_components(self.gdim))
            return StressShapes(self.components, empty,
                                np.zeros((self.n_own, ne, r)) if self.with_strain else None,
                                self.coordinates, self.degree)
        local = matmul(self._b, u)                            # (n_own · nf, r)
        # Node rows, (field, vector) columns: one blocked solve with M_S.
        cols = local.reshape(self.n_own, nf * r)
        sol = factor_solve(self._ksp, cols).reshape(self.n_own, nf, r)
        return StressShapes(
            components=self.components, stress=sol,
            strain=compliance(sol, self.material.youngs_modulus, self.material.poissons_ratio)
            if self.with_strain else None,
            coordinates=self.coordinates, degree=self.degree)

    def destroy(self) -> None:
        """Release the PETSc objects."""
        destroy(self._ksp, self._b, self._m)


def recover(space: Any, material: Material, vectors: FloatArray,
            strain: bool = True) -> StressShapes:
    """Stress (and strain) shapes of displacement vectors, in one call
    (:class:`StressRecovery` then :meth:`~StressRecovery.recover`).

    Args:
        space: the displacement space V of :func:`fxcb.assemble.elasticity.assemble`.
        material: E, ν of the body (plane stress in 2D).
        vectors: (n_own · gdim, r) owned DOF values, node-major.
        strain: also recover the strains.
    """
    rec = StressRecovery(space, material, strain)
    try:
        return rec.recover(vectors)
    finally:
        rec.destroy()
