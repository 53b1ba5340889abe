"""Analytic tier: the embedded 1D frame element against Euler–Bernoulli closed forms."""
import numpy as np
import pytest
import scipy.linalg as sla

from fxcb.beam1d import BeamSection, assemble, dof, paper_beam


def test_table1_values(paper_ref):
    # Source: paper Table 1 (paper_beam.json "beam").
    s, ref = paper_beam(), paper_ref["beam"]
    assert s.length == ref["length"] and s.elements == ref["elements"]
    assert s.youngs_modulus == ref["youngs_modulus"] and s.area == ref["area"]
    assert s.second_moment == ref["second_moment"] and s.density == ref["density"]
    # Table 1 gives the mass to 4 digits: ρ A L = 0.11352 kg.
    assert s.mass == pytest.approx(ref["mass"], rel=5e-4)


def test_mass_matrix_carries_the_rigid_body_mass(beam):
    r = beam.rigid_modes()
    s = beam.section
    m = r.T @ (beam.mass @ r)
    assert m[0, 0] == pytest.approx(s.mass, rel=1e-12)  # axial translation
    assert m[1, 1] == pytest.approx(s.mass, rel=1e-12)  # transverse translation
    # Rotation about x = 0: ∫ ρA x² dx = m L²/3 (no rotary inertia in Euler–Bernoulli).
    assert m[2, 2] == pytest.approx(s.mass * s.length**2 / 3, rel=1e-12)
    assert np.abs(beam.stiffness @ r).max() < 1e-9 * abs(beam.stiffness).max()


def _lowest_hz(beam, fixed, count):
    keep = np.setdiff1d(np.arange(beam.section.dofs), fixed)
    k = beam.stiffness.toarray()[np.ix_(keep, keep)]
    m = beam.mass.toarray()[np.ix_(keep, keep)]
    lam = sla.eigh(k, m, eigvals_only=True)
    return np.sqrt(np.abs(lam[:count])) / (2 * np.pi)  # free-free: rigid λ is ±round-off


def _euler_bernoulli_hz(section, beta_l):
    s = section
    return (np.asarray(beta_l) / s.length) ** 2 * np.sqrt(
        s.youngs_modulus * s.second_moment / (s.density * s.area)) / (2 * np.pi)


CASES = {
    # βL roots: cantilever cos βL cosh βL = −1; simply supported nπ.
    "cantilever": ([1.87510407, 4.69409113, 7.85475744],
                   lambda n: [dof(1, "u"), dof(1, "v"), dof(1, "theta")]),
    "simply_supported": ([np.pi, 2 * np.pi, 3 * np.pi],
                         lambda n: [dof(1, "u"), dof(1, "v"), dof(n, "v")]),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bending_frequencies_converge_at_rate_four(case):
    """Cubic Hermite elements with consistent mass: frequency error O(h⁴)."""
    beta_l, fixed = CASES[case]
    errs, hs = [], []
    for ne in (4, 8, 16, 32):
        s = BeamSection(**{**paper_beam().__dict__, "elements": ne})
        b = assemble(s)
        f = _lowest_hz(b, fixed(s.nodes), 3)
        # The axial modes lie far above the first three bending modes here.
        errs.append(np.abs(f / _euler_bernoulli_hz(s, beta_l) - 1).max())
        hs.append(s.length / ne)
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert 3.6 < slope < 4.4
    assert errs[-1] < 1e-5


def test_free_free_frequencies(beam):
    # Free-free βL = 4.7300, 7.8532, 10.9956 (1 − cos βL cosh βL = 0); 12 elements.
    f = _lowest_hz(beam, [], 6)[3:]
    exact = _euler_bernoulli_hz(beam.section, [4.73004074, 7.85320462, 10.9956078])
    np.testing.assert_allclose(f, exact, rtol=2e-3)


def test_static_point_load_is_nodally_exact(beam):
    """Hermite beams reproduce the cubic static solution exactly at the nodes:
    v(L/2) = −P L³ / (48 EI) for a simply supported span."""
    s = beam.section
    fixed = [dof(1, "u"), dof(1, "v"), dof(13, "v")]
    keep = np.setdiff1d(np.arange(s.dofs), fixed)
    f = np.zeros(s.dofs)
    f[dof(7, "v")] = -600.0
    q = np.zeros(s.dofs)
    q[keep] = np.linalg.solve(beam.stiffness.toarray()[np.ix_(keep, keep)], f[keep])
    exact = -600.0 * s.length**3 / (48 * s.youngs_modulus * s.second_moment)
    assert q[dof(7, "v")] == pytest.approx(exact, rel=1e-10)


@pytest.mark.parametrize("key,value", [("length", 0.0), ("area", -1.0), ("density", np.nan),
                                       ("elements", 0)])
def test_bad_section_names_the_key(key, value):
    kw = {**paper_beam().__dict__, key: value}
    with pytest.raises(ValueError, match=f"beam.{key}"):
        BeamSection(**kw)
