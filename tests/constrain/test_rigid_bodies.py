"""Free bodies: rigid-body modes identified from the geometry, never from the size of
a round-off eigenvalue (issue 9, defects 3 and 4).

References: Euler–Bernoulli free-free beam βL = 4.73004, 7.85320, 10.99561 (closed
form); the completely free thin square plate, ω a² √(ρh/D) = 13.468, 19.596, 24.270
for ν = 0.3 (the superposition solution of D. J. Gorman for the completely free
square plate, which converged Ritz solutions reproduce; Leissa's 1969 survey, NASA
SP-160, tabulates less converged Ritz upper bounds, 13.49, 19.79, 24.43);
Rayleigh–Ritz (a CB basis is a subspace, so each of its frequencies lies above the
matching normal-mode one).
"""
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla

from fxcb.beam1d import BeamSection, assemble
from fxcb.reduce import normal_modes
from fxcb.reduce.backend import dense_modes
from fxcb.reduce.scipy import ScipyBackend

BETA_L = np.array([4.73004074, 7.85320462, 10.99560784])


def _free_beam(n_el: int = 48):
    section = BeamSection(length=0.4572, elements=n_el, youngs_modulus=2.068e11,
                          density=7840.0, area=np.pi * 3.175e-3**2,
                          second_moment=np.pi * 3.175e-3**4 / 4)
    beam = assemble(section)
    return section, beam


def _beam_hz(section, beta_l):
    ei, rho_a = section.youngs_modulus * section.second_moment, section.density * section.area
    return (beta_l / section.length) ** 2 * np.sqrt(ei / rho_a) / (2 * np.pi)


def _lapack(a, b, lo, hi):
    return sla.eigh(a, b, subset_by_index=[lo, hi])


def test_badly_scaled_free_pencil_gives_rigid_then_elastic_modes():
    """A free beam whose rotations are measured in a unit 1e4 times smaller (the
    coordinates of a reduced pencil mix such scales): with the rigid motions known the
    first three modes are rigid by construction, whatever the scaling, and the elastic ones
    are those of an independent dense solve of the unscaled pencil (to 5e-8: plain
    LAPACK resolves λ_j only to ~ε λ_max/λ_j = 8e-9 here, λ_max/λ_1 = 3.8e7) and the
    closed-form free-free frequencies (to 1e-5: 48 cubic Hermite elements leave 2e-6
    at mode 3, the error falling as h⁴)."""
    section, beam = _free_beam()
    k, m = beam.stiffness.toarray(), beam.mass.toarray()
    d = np.ones(k.shape[0])
    d[2::3] = 1e4                                  # θ' = θ / 1e4
    ks, ms = d[:, None] * k * d[None, :], d[:, None] * m * d[None, :]
    rigid = beam.rigid_modes() / d[:, None]
    sol = dense_modes(ks, ms, 8, _lapack, rigid)
    assert sol.pairs.n_rigid == 3
    np.testing.assert_array_equal(sol.pairs.omega2[:3], 0.0)
    f = np.sqrt(sol.pairs.omega2[3:6]) / (2 * np.pi)
    independent = np.sqrt(sla.eigh(k, m, eigvals_only=True)[3:6]) / (2 * np.pi)
    np.testing.assert_allclose(f, independent, rtol=5e-8)
    np.testing.assert_allclose(f, _beam_hz(section, BETA_L), rtol=1e-5)
    assert sol.mean_axis_error < 1e-12  # type: ignore[operator]  # set in this case; None fails the test
    # the exact rigid motions are K's null space: ρ is round-off (1.3e-10 measured)
    assert sol.rigid_coupling < 1e-8  # type: ignore[operator]  # set in this case; None fails the test
    gram = sol.pairs.vectors.T @ ms @ sol.pairs.vectors
    np.testing.assert_allclose(gram, np.eye(8), atol=1e-10)


def test_a_mechanism_beyond_the_rigid_motions_is_an_eigen_check_error():
    """Two free beams side by side with three rigid motions given: the other three are
    a zero-energy motion the restricted stiffness cannot hide (exit 3 in the CLI)."""
    from fxcb.reduce.verify import EigenCheckError

    _, beam = _free_beam(8)
    k, m = beam.stiffness.toarray(), beam.mass.toarray()
    n = k.shape[0]
    kk, mm = np.zeros((2 * n, 2 * n)), np.zeros((2 * n, 2 * n))
    kk[:n, :n] = kk[n:, n:] = k
    mm[:n, :n] = mm[n:, n:] = m
    rigid = np.vstack([beam.rigid_modes(), beam.rigid_modes()])
    with pytest.raises(EigenCheckError, match="zero-energy motion"):
        dense_modes(kk, mm, 10, _lapack, rigid)


def test_deflated_sparse_solve_of_a_free_beam():
    """ARPACK with the rigid motions deflated (the sparse path, forced by
    dense_limit = 10) about σ = −1e-12 λ̂_max: rigid first, then βL closed forms (1e-5,
    the discretisation error as above); the Sturm count includes the rigid modes."""
    section, beam = _free_beam()
    model = normal_modes(beam.stiffness, beam.mass, 6, None, ScipyBackend(dense_limit=10),
                         rigid=beam.rigid_modes())
    assert model.rigid_modes == 3
    np.testing.assert_array_equal(model.omega2[:3], 0.0)
    np.testing.assert_allclose(model.frequencies_hz[3:6], _beam_hz(section, BETA_L), rtol=1e-5)
    (check,) = model.checks
    assert check.rigid_modes == 3 and check.mean_axis_error < 1e-12  # type: ignore[operator]  # set in this case; None fails the test
    # sparse inertia (SuperLU, diagonal pivots) counted: rigid 3 + elastic 3 below σ
    assert check.sturm_count == check.sturm_expected == 6
    k, m = beam.stiffness.toarray(), beam.mass.toarray()
    independent = int(np.count_nonzero(np.linalg.eigvalsh(k - check.sturm_shift * m) < 0))
    assert independent == 6


# ------------------------------------------------------------------ the free plate

PLATE = """SetFactory("OpenCASCADE");
Box(1) = {0, 0, 0, 10, 10, 0.05};
Physical Volume("body") = {1};
Physical Surface("edge") = {1};
"""
E, NU, RHO, A, H = 2.1e11, 0.3, 7850.0, 10.0, 0.05
LEISSA = np.array([13.468, 19.596, 24.270])


def _plate_hz():
    d = E * H**3 / (12 * (1 - NU**2))
    return LEISSA / (2 * np.pi * A**2) * np.sqrt(d / (RHO * H))


def _plate_spec(tmp_path: Path, method: str, interface: bool):
    from fxcb import spec as S

    geo = tmp_path / "plate.geo"
    geo.write_text(PLATE)
    data = {
        "name": "plate",
        "geometry": {"kind": "file", "path": str(geo)},
        "mesh": {"size": 0.5, "order": 2},
        "material": {"youngs_modulus": E, "poissons_ratio": NU, "density": RHO},
        "reference": {"conditions": "mean-axis"},
        "reduction": {"method": method, "modes": 12, "fixed_interface_modes": 12},
        "output": {"file": str(tmp_path / "plate.h5"), "xdmf": False},
    }
    if interface:
        data["interfaces"] = {"E": {"group": "edge", "coupling": "rigid"}}
    return S.parse(data, str(tmp_path / "plate.toml"))


@pytest.fixture(scope="module")
def plate_normal_modes(tmp_path_factory):
    pytest.importorskip("dolfinx")
    from fxcb.pipeline.component import build_component

    tmp = tmp_path_factory.mktemp("plate")
    return build_component(_plate_spec(tmp, "normal-modes", False), prestress=False)


@pytest.mark.slow
def test_thin_free_plate_lists_no_rigid_mode_as_elastic(plate_normal_modes):
    """A 10 × 10 × 0.05 m steel plate, one element layer (λ_e ≈ 6e-10 ‖K‖/‖M‖): the
    twelve retained modes are elastic — the first three within 0.5 % of the thin-plate
    values (measured +0.16, +0.22, +0.35 %: the P2 solid on h = 10 t is slightly stiff)
    — and the six rigid modes were identified and verified (mean-axis conditions to
    1e-10)."""
    cm = plate_normal_modes
    f = cm.frequencies_hz
    assert cm.rigid_modes == 0 and f.size == 12
    np.testing.assert_allclose(f[:3], _plate_hz(), rtol=5e-3)
    assert f.min() > 0.9 * _plate_hz()[0]
    (check,) = cm.reduced.checks
    assert check.rigid_modes == 6
    assert check.mean_axis_error < 1e-10
    assert check.sturm_count == check.sturm_expected


@pytest.mark.slow
@pytest.mark.parametrize("method", ["cb-orthogonal", "cb"])
def test_free_plate_craig_bampton_with_a_lever_arm_of_ten_metres(tmp_path, method,
                                                                plate_normal_modes):
    """The CB pencil of the plate tied at one edge face (10 m lever arms make M̂ large,
    ‖K̂‖/‖M̂‖ < λ_e): it used to end in a LAPACK failure.  Now six rigid modes by
    construction, elastic frequencies above the normal-mode ones (Rayleigh–Ritz), the
    rigid/elastic coupling left by round-off far below its 1e-3 limit, and for cb a
    stored K̂ that is force-free under rigid motion."""
    pytest.importorskip("dolfinx")
    from fxcb.pipeline.component import build_component

    cm = build_component(_plate_spec(tmp_path, method, True), prestress=False)
    second = cm.reduced.checks[-1]
    assert second.rigid_modes == 6
    assert second.rigid_coupling < 1e-5  # type: ignore[operator]  # set here; round-off of the CB static modes: 5e-7
    assert second.mean_axis_error < 1e-10  # type: ignore[operator]  # set in this case; None fails the test
    f = cm.frequencies_hz
    if method == "cb":
        assert cm.rigid_modes == 6
        np.testing.assert_array_equal(cm.reduced.omega2[:6], 0.0)
        elastic = f[6:]
        rigid_cb = cm.reduced.modes[:, :6]
        k_hat = cm.reduced.stiffness
        # K̂ p_r = 0 for the rigid coordinates p_r of Φ_CB (transform⁺ of the modes)
        p_r = np.linalg.lstsq(cm.reduced.transform, rigid_cb, rcond=None)[0]
        scale = np.abs(k_hat).max() * np.abs(p_r).max()
        assert np.abs(k_hat @ p_r).max() < 1e-10 * scale
    else:
        assert cm.rigid_modes == 0
        elastic = f
    ref = plate_normal_modes.frequencies_hz
    n = min(elastic.size, ref.size)
    assert np.all(elastic[:n] >= ref[:n] * (1 - 1e-9))
    # an upper bound, but not a loose one: the rigidly tied edge face and 12 cantilever
    # modes stiffen the first free mode by 9.0 % (measured); 12 % leaves room for meshing
    assert elastic[0] < 1.12 * ref[0]


@pytest.mark.parametrize("scale", [1e-6, 1e6])
def test_free_pencil_whose_coordinates_differ_in_scale_by_1e12_in_mass(scale):
    """A free beam with its translations in a unit ``scale`` times the rotations' (a
    reduced pencil of a part 1000× smaller has interface masses 1e-12 of its modal ones,
    issue 19): the dense solve equilibrates the pencil (D = diag(M)^(-1/2), a change of
    units), so the rigid modes, the elastic frequencies (closed-form free-free beam to
    1e-5, as above; the independent unscaled LAPACK solve to 5e-8, as above) and the
    Sturm count do not depend on it.  Unscaled, the rigid complement's Euclidean QR
    loses the small coordinates."""
    from fxcb.reduce.verify import dense_count_below

    section, beam = _free_beam()
    k, m = beam.stiffness.toarray(), beam.mass.toarray()
    d = np.ones(k.shape[0])
    d[0::3] = d[1::3] = scale
    ks, ms = d[:, None] * k * d[None, :], d[:, None] * m * d[None, :]
    sol = dense_modes(ks, ms, 8, _lapack, beam.rigid_modes() / d[:, None])
    assert sol.pairs.n_rigid == 3
    f = np.sqrt(sol.pairs.omega2[3:6]) / (2 * np.pi)
    independent = np.sqrt(sla.eigh(k, m, eigvals_only=True)[3:6]) / (2 * np.pi)
    np.testing.assert_allclose(f, independent, rtol=5e-8)
    np.testing.assert_allclose(f, _beam_hz(section, BETA_L), rtol=1e-5)
    assert sol.mean_axis_error < 1e-12  # type: ignore[operator]  # set in this case; None fails the test
    gram = sol.pairs.vectors.T @ ms @ sol.pairs.vectors
    np.testing.assert_allclose(gram, np.eye(8), atol=1e-10)
    # Sturm: half way between elastic modes 3 and 4 → 3 rigid + 3 elastic below
    sigma = 0.5 * (sol.pairs.omega2[5] + sol.pairs.omega2[6])
    assert dense_count_below(ks, ms, sigma) == 6
