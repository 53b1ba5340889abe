"""Linear elasticity with DOLFINx 0.5.2: consistent mass and stiffness as PETSc
matrices (no hand-written element routines).

Weak forms, for displacement u and test function v (vector Lagrange P1 or P2):

    k(u, v) = ∫ σ(u) : ε(v) t dx,      m(u, v) = ∫ ρ u · v t dx

with σ = λ tr(ε) I + 2 μ ε.  In 3D t = 1; in 2D (plane stress) t is the thickness and
λ is replaced by λ* = 2 λ μ / (λ + 2 μ).  Units follow the inputs, the spec's unit
system (SI: K in N/m, M in kg; mm-t-s: N/mm, t).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Material:
    """Isotropic linear-elastic material.

    Attributes:
        youngs_modulus: E [stress unit of the spec: Pa in SI, MPa in mm-t-s].
        poissons_ratio: ν, strictly inside (−1, 0.5).
        density: ρ [mass/length³ of the spec: kg/m³ in SI, t/mm³ in mm-t-s].
    """

    youngs_modulus: float
    poissons_ratio: float
    density: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.youngs_modulus) and self.youngs_modulus > 0):
            raise ValueError(f"material.youngs_modulus must be positive, got {self.youngs_modulus!r}")
        if not (np.isfinite(self.density) and self.density > 0):
            raise ValueError(f"material.density must be positive, got {self.density!r}")
        if not -1.0 < self.poissons_ratio < 0.5:
            raise ValueError(
                f"material.poissons_ratio must lie strictly between -1 and 0.5, got {self.poissons_ratio!r}")

    @property
    def lame(self) -> tuple[float, float]:
        """(λ, μ) [stress unit of E]."""
        e, nu = self.youngs_modulus, self.poissons_ratio
        return e * nu / ((1 + nu) * (1 - 2 * nu)), e / (2 * (1 + nu))


@dataclass(frozen=True)
class Operators:
    """Assembled operators on a vector Lagrange space.

    Attributes:
        space: the DOLFINx function space V (block size = gdim).
        stiffness: K, PETSc Mat, n × n (n = gdim · number of nodes), global DOF
            numbering of V (node-major: dof = node · gdim + component).
        mass: M, likewise.
        order: the Lagrange degree.
        thickness: t [length unit of the mesh] in 2D, 1 in 3D.
    """

    space: Any
    stiffness: Any
    mass: Any
    order: int
    thickness: float

    @property
    def gdim(self) -> int:
        """Spatial dimension of the space (2 or 3)."""
        return int(self.space.mesh.geometry.dim)


def assemble(mesh: Any, material: Material, order: int = 2,
             thickness: float = 1.0, cells: Any = None,
             materials: dict[int, Material] | None = None) -> Operators:
    """Assemble K and M of linear elasticity on ``mesh``.

    Args:
        mesh: a DOLFINx mesh (2D: plane stress; 3D: solid).
        material: the material (or the default where ``materials`` gives none).
        order: Lagrange degree, 1 or 2.
        thickness: plane-stress thickness t [length unit of the mesh] (2D only).
        cells: cell MeshTags, needed with ``materials``.
        materials: optional per-cell-tag materials (stiffness contrasts).
    """
    import ufl
    from dolfinx import fem
    from dolfinx.fem.petsc import assemble_matrix

    if order not in (1, 2):
        raise ValueError(f"mesh.order must be 1 or 2, got {order!r}")
    gdim = mesh.geometry.dim
    if gdim == 2 and not (np.isfinite(thickness) and thickness > 0):
        raise ValueError(f"geometry.thickness must be positive, got {thickness!r}")
    t = thickness if gdim == 2 else 1.0
    space = fem.VectorFunctionSpace(mesh, ("Lagrange", order))
    u, v = ufl.TrialFunction(space), ufl.TestFunction(space)

    def eps(w: Any) -> Any:
        return ufl.sym(ufl.grad(w))

    def forms(mat: Material, dx: Any) -> tuple[Any, Any]:
        lam, mu = mat.lame
        if gdim == 2:
            lam = 2 * lam * mu / (lam + 2 * mu)
        lam_c, mu_c = fem.Constant(mesh, lam * t), fem.Constant(mesh, mu * t)
        rho_c = fem.Constant(mesh, mat.density * t)
        sig = lam_c * ufl.tr(eps(u)) * ufl.Identity(gdim) + 2 * mu_c * eps(u)
        return ufl.inner(sig, eps(v)) * dx, rho_c * ufl.inner(u, v) * dx

    if materials:
        if cells is None:
            raise ValueError("materials per region need the cell tags of the mesh")
        dx = ufl.Measure("dx", domain=mesh, subdomain_data=cells)
        tagged = set(np.unique(cells.values).tolist())
        a_k, a_m = 0, 0
        for tag in sorted(tagged):
            kf, mf = forms(materials.get(tag, material), dx(tag))
            a_k, a_m = a_k + kf, a_m + mf
    else:
        a_k, a_m = forms(material, ufl.dx(domain=mesh))
    k = assemble_matrix(fem.form(a_k))
    k.assemble()
    m = assemble_matrix(fem.form(a_m))
    m.assemble()
    return Operators(space=space, stiffness=k, mass=m, order=order, thickness=t)
