"""Residual vectors (fxcb.reduce.residual) on the paper's beam (fxcb.beam1d, extended
configuration: joints at nodes 1 and 9, supports u_O = v_O = v_A = 0, load at node 5).

References: the full static compliance F_fᵀ K_ff⁻¹ F_f by a direct sparse solve (in
the test, not the module's), and Euler–Bernoulli closed forms (the Hermite beam element
is nodally exact for point loads) of every entry of that compliance on the span
l = 2L/3 (written in the test), the load-point compliance l³/(48 EI), and the free-end
response to it, l² c/(16 EI) per unit load (fxcb.paper.closed_form_statics, divided by
the 600 N load).  Tolerances: 1e-9 relative for exact-arithmetic identities computed
through a sparse LU and small dense eigen solves (round-off ~1e-13 · κ(K) ≈ 1e-11);
Euler–Bernoulli nodal exactness to 1e-9.
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from fxcb import paper
from fxcb.beam1d import dof
from fxcb.reduce import normal_modes
from fxcb.reduce.residual import (
    augment,
    compliance_ratio,
    residual_vectors,
    static_compliance,
    unit_loads,
)


@pytest.fixture(scope="module")
def setup(beam):
    k, m, n = beam.stiffness, beam.mass, beam.section.dofs
    cfg = paper.EXTENDED
    ref = cfg.reference(n)
    fixed = [dof(1, "u"), dof(1, "v"), dof(9, "v")]
    # the unsupported interface DOFs of both joints, and the load point v5
    load_dofs = [dof(1, "theta"), dof(9, "u"), dof(9, "theta"), dof(5, "v")]
    model = normal_modes(k, m, 3, ref)
    return k, m, n, fixed, load_dofs, model.transform


def test_truncated_basis_loses_compliance_residual_vectors_restore_it(setup, beam):
    k, m, n, fixed, load_dofs, phi = setup
    f = unit_loads(n, load_dofs)
    full = static_compliance(k, f, fixed=fixed)
    # independent: K_ff⁻¹ by a direct sparse solve on the supported DOFs
    import scipy.sparse.linalg as spla

    free = np.setdiff1d(np.arange(n), fixed)
    kff = k.tocsc()[free][:, free]
    x_direct = np.zeros((n, f.shape[1]))
    x_direct[free] = spla.spsolve(kff, f[free])
    np.testing.assert_allclose(full, f.T @ x_direct, rtol=1e-9, atol=1e-12 * np.abs(full).max())
    # closed forms of the simply supported span l = 2L/3 (the overhang is unloaded):
    # end rotation per end moment l/(3EI), the far end's −l/(6EI), axial l/(EA), the end
    # rotations per unit mid-span force ∓l²/(16EI), the mid-span deflection l³/(48EI)
    s = beam.section
    ei, ea, span = s.youngs_modulus * s.second_moment, s.youngs_modulus * s.area, 2 * s.length / 3
    t1, u9, t9, v5 = range(4)
    assert full[t1, t1] == pytest.approx(span / (3 * ei), rel=1e-9)
    assert full[t9, t9] == pytest.approx(span / (3 * ei), rel=1e-9)
    assert full[t1, t9] == pytest.approx(-span / (6 * ei), rel=1e-9)
    assert full[u9, u9] == pytest.approx(span / ea, rel=1e-9)
    assert abs(full[t1, v5]) == pytest.approx(span**2 / (16 * ei), rel=1e-9)
    assert full[t9, v5] == pytest.approx(-full[t1, v5], rel=1e-9)
    assert full[v5, v5] == pytest.approx(span**3 / (48 * ei), rel=1e-9)
    truncated = static_compliance(k, f, phi)
    loss = 1 - np.diag(truncated) / np.diag(full)
    assert loss.max() > 1e-3                              # 3 modes are not statically complete
    res = residual_vectors(k, m, phi, f, fixed)
    assert res.vectors.shape[1] == 4 and res.dropped == 0
    psi = np.hstack([phi, res.vectors])
    np.testing.assert_allclose(static_compliance(k, f, psi), full, rtol=1e-9,
                               atol=1e-9 * np.abs(full).max())
    # Closed form: load-point compliance l³/(48 EI) and free-end response l² c/(16 EI).
    cf = paper.closed_form_statics(beam)
    j = load_dofs.index(dof(5, "v"))
    assert full[j, j] == pytest.approx(-cf["extended_node5_v"] / paper.LOAD_N, rel=1e-9)
    # The reduced static response to a unit load at v5, at the free end (node 13).
    x = psi @ np.linalg.solve(psi.T @ (k @ psi), psi.T @ f[:, j])
    assert -x[dof(13, "v")] == pytest.approx(cf["extended_free_end_v"] / paper.LOAD_N, rel=1e-9)
    assert np.all(x[fixed] == 0)


def test_orthogonality_and_frequencies(setup):
    k, m, n, fixed, load_dofs, phi = setup
    res = residual_vectors(k, m, phi, unit_loads(n, load_dofs), fixed)
    r = res.vectors
    np.testing.assert_allclose(r.T @ (m @ r), np.eye(r.shape[1]), atol=1e-10)
    krr = r.T @ (k @ r)
    np.testing.assert_allclose(krr, np.diag(res.omega2), atol=1e-9 * res.omega2.max())
    assert res.m_coupling < 1e-10 and res.k_coupling < 1e-9   # Φ: eigenvectors
    assert np.all(r[fixed] == 0)
    # Min–max: vectors M-orthogonal to the first 3 eigenvectors have Rayleigh
    # quotients ≥ λ₄ of the supported beam (dense generalized eigen solve).
    free = np.setdiff1d(np.arange(n), fixed)
    lam = sla.eigh(k[free][:, free].toarray(), m[free][:, free].toarray(), eigvals_only=True)
    assert res.omega2.min() >= lam[3] * (1 - 1e-9)
    # augment(): the retained eigenvalues come back, the whole basis is diagonal.
    psi, w2 = augment(k, m, phi, res)
    np.testing.assert_allclose(w2[:3], lam[:3], rtol=1e-9)
    np.testing.assert_allclose(psi.T @ (m @ psi), np.eye(psi.shape[1]), atol=1e-10)


def test_dependent_loads_are_dropped_and_singular_supports_rejected(setup):
    k, m, n, fixed, load_dofs, phi = setup
    f = unit_loads(n, load_dofs)
    dup = np.hstack([f, f[:, :1] * 2.0])                 # a repeated direction
    res = residual_vectors(k, m, phi, dup, fixed)
    assert res.vectors.shape[1] == 4 and res.dropped == 1
    with pytest.raises(ValueError, match="rigid"):
        residual_vectors(k, m, phi, f, fixed=[dof(1, "u")])   # two rigid motions left


def test_craig_bampton_basis_made_complete(beam):
    # Improved CB method 2 with 2 fixed-interface modes on the extended configuration:
    # its constraint modes span the joint loads, but not the load point v5 (mid-span);
    # residual vectors for v5 (and the joints) make the compliance exact, and
    # augment() returns an M- and K-orthonormal basis.
    from fxcb.reduce import improved_cb_2

    k, m, n = beam.stiffness, beam.mass, beam.section.dofs
    cfg = paper.EXTENDED
    fixed = [dof(1, "u"), dof(1, "v"), dof(9, "v")]
    model = improved_cb_2(k, m, cfg.partition(n), 2, cfg.reference(n))
    phi = model.transform
    f = unit_loads(n, [dof(1, "theta"), dof(9, "u"), dof(9, "theta"), dof(5, "v")])
    before = compliance_ratio(k, phi, f, fixed)
    np.testing.assert_allclose(before[:3], 1.0, rtol=1e-9)     # joint DOFs: constraint modes
    assert before[3] < 0.999                                   # mid-span load point
    res = residual_vectors(k, m, phi, f, fixed)
    assert res.dropped == 3                                    # joint loads already spanned
    psi, w2 = augment(k, m, phi, res)
    np.testing.assert_allclose(compliance_ratio(k, psi, f, fixed), 1.0, rtol=1e-9)
    np.testing.assert_allclose(psi.T @ (m @ psi), np.eye(psi.shape[1]), atol=1e-9)
    kp = psi.T @ (k @ psi)
    np.testing.assert_allclose(kp, np.diag(w2), atol=1e-9 * w2.max())


def test_loads_of_very_different_size_are_all_kept(setup):
    """Dependence is judged per load, relative to its own response: a load 1e-7 times
    the others (an inertia load of a light part beside unit forces) is no less
    independent.  Reference: the full compliance, as in the first test (1e-9)."""
    k, m, n, fixed, load_dofs, phi = setup
    f = unit_loads(n, load_dofs)
    f[:, 1] *= 1e-7                                       # the axial load, scaled down
    res = residual_vectors(k, m, phi, f, fixed)
    assert res.vectors.shape[1] == 4 and res.dropped == 0
    psi = np.hstack([phi, res.vectors])
    ratio = np.diag(static_compliance(k, f, psi)) / np.diag(static_compliance(k, f, fixed=fixed))
    np.testing.assert_allclose(ratio, 1.0, rtol=1e-9)
