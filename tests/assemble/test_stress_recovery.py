"""Modal stress recovery (fxcb.assemble.stress) on cantilever rods and a connecting rod.

References: Euler–Bernoulli beam theory (σ_xx = M y / I, M = F (L − x), I = π r⁴/4 for
the circular rod, t h³/12 for the plane-stress strip) and the bar σ_xx = F / A
(A = π r²), evaluated two diameters from the clamp (Saint-Venant: the clamp's local
disturbance has decayed there); the 2 % tolerance covers the P2 discretisation and the
faceted section (measured: fibre-node means within 0.4 %, single nodes within 1.9 %);
the connecting rod's shank under a pull through its holes, F / (w t), likewise
(measured within 0.01 %).  Linearity/consistency: an independent
DOLFINx L2 projection (LinearProblem, PETSc LU) of σ(u) for a static solution u
against the blocked recovery of a basis that spans u exactly, to 1e-8 relative (both
are direct solves: only round-off, ~1e-12, separates them).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("dolfinx")
pytest.importorskip("gmsh")

from mpi4py import MPI  # noqa: E402
from stress_cases import conrod_pull, rod  # noqa: E402

from fxcb.assemble.stress import StressRecovery, recover  # noqa: E402

F = 100.0                          # N
R, L = 0.01, 0.2                   # m


@pytest.fixture(scope="module")
def rod3d():
    return rod(MPI.COMM_WORLD, 3, L, R)


def _band(x, x0, half):
    return np.abs(x[:, 0] - x0) < half


@pytest.mark.slow
def test_bending_fibre_stress_two_diameters_from_clamp(rod3d):
    u = rod3d.solve(np.array([0.0, -F, 0.0]))                # tip force −y
    res = recover(rod3d.space, rod3d.material, u)
    assert res.components == ("xx", "yy", "zz", "yz", "xz", "xy")
    x, sxx = res.coordinates, res.stress[:, 0, 0]
    x0, inertia = 4 * R, math.pi * R ** 4 / 4
    # M c / I at x0 with c = r: F (L − 4R) R / I = 20.4 MPa (each node below uses its own x)
    near = _band(x, x0, R / 4) & (np.hypot(x[:, 1], x[:, 2]) > 0.99 * R)
    for side in (1.0, -1.0):                                 # tension top, compression bottom
        fibre = near & (side * x[:, 1] > 0.95 * R)
        assert fibre.sum() >= 3
        # each node's own M(x) y / I, then the mean over the fibre nodes
        ratio = sxx[fibre] / (F * (L - x[fibre, 0]) * x[fibre, 1] / inertia)
        # 1 % (the issue asks 2 %; measured mean ratios 0.9995 and 1.0040)
        assert abs(ratio.mean() - 1) < 0.01, ratio
    # Strain: Hooke's law ε_xx E = σ_xx − ν(σ_yy + σ_zz) holds exactly at the nodes (the
    # strain is C⁻¹σ there), to round-off; and the fibre is nearly uniaxial.
    eps = res.strain[:, 0, 0]  # type: ignore[index]  # set in this case; None fails the test
    fibre = near & (x[:, 1] > 0.95 * R)
    e_mod, nu = rod3d.material.youngs_modulus, rod3d.material.poissons_ratio
    s = res.stress[:, :, 0]
    np.testing.assert_allclose(eps[fibre] * e_mod,
                               s[fibre, 0] - nu * (s[fibre, 1] + s[fibre, 2]),
                               rtol=1e-10, atol=1e-10 * np.abs(s[fibre, 0]).max())
    assert np.abs(s[fibre, 1] + s[fibre, 2]).max() < 0.05 * np.abs(s[fibre, 0]).max()


@pytest.mark.slow
def test_axial_bar_stress_is_force_over_area(rod3d):
    u = rod3d.solve(np.array([F * 1e3, 0.0, 0.0]))           # 100 kN axial
    res = recover(rod3d.space, rod3d.material, u, strain=False)
    assert res.strain is None
    x, s = res.coordinates, res.stress[:, :, 0]
    ref = F * 1e3 / (math.pi * R ** 2)                      # F / A = 318.3 MPa
    sel = _band(x, L / 2, R / 2)
    # 2e-3 (measured 3.7e-4; the issue asks 2 %)
    np.testing.assert_allclose(s[sel, 0], ref, rtol=2e-3)
    assert np.abs(s[sel, 1:]).max() < 2e-3 * ref             # uniaxial (measured 8.5e-5)
    # von Mises of a uniaxial state is |σ_xx|
    np.testing.assert_allclose(res.von_mises()[sel, 0], np.abs(s[sel, 0]), rtol=2e-3)


@pytest.mark.slow
def test_conrod_shank_axial_stress_is_force_over_area():
    # conrod3d defaults: shank w × t = 18 × 20 mm between the bosses (x = R_s = 20 mm to
    # c − R_b = 108 mm); at mid-shank (x = 64 mm, 2.4 widths from either boss) a pull of
    # 10 kN gives σ_xx = F / (w t) = 27.8 MPa (Saint-Venant; measured within 0.01 %).
    import geometry

    p = geometry.CONROD_DEFAULTS
    force = 1e4
    space, mat, u = conrod_pull(MPI.COMM_WORLD, force)
    res = recover(space, mat, u, strain=False)
    x, s = res.coordinates, res.stress[:, :, 0]
    ref = force / (p["shank_width"] * p["thickness"])
    mid = 0.5 * (p["small_boss_radius"] + p["centre_distance"] - p["big_boss_radius"])
    sel = _band(x, mid, 0.002)
    assert sel.sum() > 50
    # 1e-3 (measured 1.05e-4; the issue asks 2 %)
    np.testing.assert_allclose(s[sel, 0], ref, rtol=1e-3)
    assert np.abs(s[sel, 1:]).max() < 1e-3 * ref            # measured 3.7e-5


@pytest.mark.slow
def test_modal_recovery_of_a_complete_basis_equals_direct_stress(rod3d):
    import ufl
    from dolfinx import fem
    from dolfinx.fem.petsc import LinearProblem

    space, mat = rod3d.space, rod3d.material
    u = rod3d.solve(np.array([0.3 * F, -F, 0.5 * F]))
    # A basis spanning u exactly: the three unit-direction static responses and two
    # random clamped vectors of the same magnitude (so that the combination does not
    # cancel), mixed by a random invertible matrix.
    statics = np.column_stack([rod3d.solve(e * F) for e in np.eye(3)])
    raw = np.hstack([statics, np.abs(statics).max() * rod3d.clamped_random(2, seed=5)])
    mix = np.random.default_rng(7).normal(size=(5, 5)) + 3 * np.eye(5)
    basis = raw @ mix
    q = np.linalg.solve(mix, np.array([0.3, -1.0, 0.5, 0.0, 0.0]))      # basis q = u
    np.testing.assert_allclose(basis @ q, u, rtol=0, atol=1e-9 * np.abs(u).max())
    rec = StressRecovery(space, mat)
    try:
        shapes = rec.recover(basis)  # type: ignore[arg-type]  # a 0/1 mask is a float field here
        single = rec.recover(u)
    finally:
        rec.destroy()
    combined = np.einsum("ncj,j->nc", shapes.stress, q)
    # Independent reference: project σ(u) with DOLFINx's LinearProblem onto the
    # blocked P2 space (6 components), solved by PETSc LU.
    mesh = space.mesh
    lam, mu = mat.lame
    uh = fem.Function(space)
    n = space.dofmap.index_map.size_local * 3
    uh.x.array[:n] = u
    uh.x.scatter_forward()
    eps = ufl.sym(ufl.grad(uh))
    sig = lam * ufl.tr(eps) * ufl.Identity(3) + 2 * mu * eps
    voigt = ufl.as_vector([sig[0, 0], sig[1, 1], sig[2, 2], sig[1, 2], sig[0, 2], sig[0, 1]])
    q_space = fem.VectorFunctionSpace(mesh, ("Lagrange", 2), dim=6)
    p, w = ufl.TrialFunction(q_space), ufl.TestFunction(q_space)
    n_own = space.dofmap.index_map.size_local

    def project(field):
        sol = LinearProblem(ufl.inner(p, w) * ufl.dx, ufl.inner(field, w) * ufl.dx,
                            petsc_options={"ksp_type": "preonly", "pc_type": "lu",
                                           "pc_factor_mat_solver_type": "mumps"}).solve()
        return sol.x.array[:n_own * 6].reshape(n_own, 6)

    direct = project(voigt)
    scale = np.abs(direct).max()
    err_single = np.abs(single.stress[:, :, 0] - direct).max() / scale
    err_modal = np.abs(combined - direct).max() / scale
    assert err_single < 1e-8, err_single
    assert err_modal < 1e-8, err_modal
    # Strain (tensor components) against the projection of ε(u) itself.
    strain = project(ufl.as_vector([eps[0, 0], eps[1, 1], eps[2, 2], eps[1, 2], eps[0, 2],
                                    eps[0, 1]]))
    combined_e = np.einsum("ncj,j->nc", shapes.strain, q)  # type: ignore[arg-type]  # set in this case; None fails the test
    assert np.abs(combined_e - strain).max() < 1e-8 * np.abs(strain).max()


@pytest.mark.slow
def test_plane_stress_strip_bending():
    # rod2d strip, h = 2r, t = 2r: σ_xx = M y / I, I = t h³/12 per the total force;
    # the solve applies F per unit thickness, so M/I uses I/t = h³/12.
    strip = rod(MPI.COMM_WORLD, 2, L, R, size=R / 3)
    u = strip.solve(np.array([0.0, -F]))
    res = recover(strip.space, strip.material, u)
    assert res.components == ("xx", "yy", "xy") and res.stress.shape[1] == 3
    x, sxx = res.coordinates, res.stress[:, 0, 0]
    i_per_t = (2 * R) ** 3 / 12
    fibre = _band(x, 4 * R, R / 3) & (np.abs(x[:, 1]) > 0.99 * R)
    ratio = sxx[fibre] / (F * (L - x[fibre, 0]) * x[fibre, 1] / i_per_t)
    assert fibre.sum() >= 2
    np.testing.assert_allclose(ratio, 1.0, atol=0.02)
    # plane stress: ε_xx = σ_xx / E where σ_yy ≈ 0 (uniaxial bending fibre)
    np.testing.assert_allclose(res.strain[fibre, 0, 0] * strip.material.youngs_modulus,  # type: ignore[index]  # set in this case; None fails the test
                               sxx[fibre], rtol=0.03)


def test_bad_vector_shape_is_a_value_error(rod3d):
    with pytest.raises(ValueError, match="rows"):
        recover(rod3d.space, rod3d.material, np.zeros((7, 2)))
