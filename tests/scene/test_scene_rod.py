"""Scenes on the FEniCSx rods and the generator's geometric stiffness.

Reference numbers: the paper's converged displacements (fxcb/data/paper_beam.json,
"statics"); the 1D Euler–Bernoulli beam's geometric stiffness for the axial forces
of a unit rotation, N(x) = ρA(L² − x²)/2 about O, and of a unit axial acceleration,
N(x) = ρA(L − x) (statically determinate bar held at O), as the closed-form
counterpart of the 3D prestress (the solid rod and the beam differ by shear, the
section and the rigid joint sections: a few 1e-3 in the frequencies, README).
"""
from __future__ import annotations

import tomllib

import numpy as np
import pytest
from paths import EXAMPLES

pytest.importorskip("dolfinx")

from fxcb import modelio  # noqa: E402
from fxcb import spec as S  # noqa: E402
from fxcb.modelio.prestress import combine, keys  # noqa: E402
from fxcb.pipeline.component import build_component, to_body  # noqa: E402
from fxcb.scene.beam import beam_body  # noqa: E402
from fxcb.scene.paper import step_scene  # noqa: E402
from fxcb.scene.run import run  # noqa: E402


def _body(name: str, overrides: dict | None = None):
    data = tomllib.loads((EXAMPLES / name).read_text())
    return to_body(build_component(S.parse(S.with_overrides(data, overrides or {}))))


@pytest.fixture(scope="module")
def extended():
    # 24 modes: the free end then lies within 0.05 % of the rod's all-modes value
    # (12 modes: −3.2032e-2, 24: −3.2048e-2); the 3D rod itself is 0.47 % stiffer at
    # the tip than the Euler–Bernoulli beam.
    return _body("extended_rod3d.toml", {"reduction.modes": 24,
                                         "reduction.fixed_interface_modes": 40,
                                         "output.prestress": True})


@pytest.fixture(scope="module")
def simply_supported():
    return _body("simply_supported_rod3d.toml")


@pytest.mark.slow
@pytest.mark.parametrize("point,key", [("point0", "extended_node5_v_ansys_and_improved_cb"),
                                       ("point1", "extended_free_end_v_ansys_and_improved_cb")])
def test_extended_rod_step_converges_to_the_paper_values(extended, point, key, paper_ref):
    """600 N step at node 5, ζ = 3 %, 1 s: within 1 % of the paper's value, and at the
    rod's own static solution K̄⁻¹Φᵀf (residual dynamics < exp(−ζω₁t) ≈ 1e-7).  The 1 %
    is the default mesh's (h = r): its first bending frequency is 0.32 % above the
    beam's (the README's table), a stiffness 0.64 % high, so the static deflection is
    ~0.6 % low (measured −0.59 % at the free end); the residual dynamics are checked
    against the rod's own statics below, to 1e-5."""
    res = run(step_scene("point0", point, 3, end=1.0, step=2e-5, every=50), extended)
    v = res.column(f"{point}.uy")
    target = paper_ref["statics"][key]
    assert abs(v[-1] - target) / abs(target) < 1e-2
    from fxcb.scene import system

    sy = system.build(extended)
    g = sy.force_vector(sy.location("point0"), (0.0, -600.0, 0.0), None, "f")
    static = (sy.location(point).rows @ np.linalg.solve(extended.stiffness, g))[1]
    assert abs(v[-1] - static) < 1e-5 * abs(static)


@pytest.mark.slow
def test_simply_supported_rod_step_converges_to_the_paper_value(simply_supported, paper_ref):
    res = run(step_scene("point0", "point0", 3, end=1.0, step=2e-5, every=50), simply_supported)
    v = res.column("point0.uy")[-1]
    target = paper_ref["statics"]["simply_supported_mid_node_v"]
    assert abs(v - target) / abs(target) < 5e-3


def _in_plane(body, count: int) -> list[np.ndarray]:
    """The first ``count`` in-plane (x-y) bending modes of the round rod as coordinate
    vectors c (r,): its bending modes come in pairs of equal frequency whose basis is
    arbitrary, so within each pair (2k, 2k + 1) the in-plane combination is the one
    with no z motion (the null vector of the pair's u_z columns, by SVD; its residual
    u_z must be below 1e-3 of its u_y)."""
    out = []
    for k in range(count):
        pair = [2 * k, 2 * k + 1]
        uz = body.node_basis[:, 2, pair]
        _, _, vt = np.linalg.svd(uz, full_matrices=False)
        c = np.zeros(body.node_basis.shape[2])
        c[pair] = vt[-1]
        u = body.node_basis @ c
        assert np.abs(u[:, 2]).max() < 1e-3 * np.abs(u[:, 1]).max()
        out.append(c)
    return out


@pytest.mark.slow
def test_geometric_stiffness_is_stored_symmetric_and_complete(extended, tmp_path):
    """Nine unit states in 3D, each r × r and symmetric to round-off (σ⁰ symmetric);
    the file round trip keeps them exactly, and a file without them still loads."""
    geo = extended.geometric_stiffness
    assert set(geo) == set(keys(3))
    r = extended.stiffness.shape[0]
    for k, v in geo.items():
        assert v.shape == (r, r)
        assert np.max(np.abs(v - v.T)) <= 1e-10 * np.max(np.abs(v)), k
    back = modelio.load(modelio.write(extended, tmp_path / "m.h5"))
    assert back.equals(extended)
    from dataclasses import replace

    old = replace(extended, geometric_stiffness={})
    assert modelio.load(modelio.write(old, tmp_path / "old.h5")).geometric_stiffness == {}


@pytest.mark.slow
@pytest.mark.parametrize("centre_at", ["O", "A"])
def test_rotation_prestress_matches_the_1d_beam(extended, centre_at):
    """Rayleigh coefficients φᵀ K̄_G φ / φᵀ M̄ φ of the first two in-plane bending modes
    for a unit rotation about z through O (N = ρA(L² − x²)/2) or through A (adds the
    uniform-acceleration state, N = −ρA x_A (L − x)): 3D rod vs 1D beam, mode 1
    within 1 %, mode 2 within 2.5 % (see below)."""
    beam = beam_body("extended", "normal-modes", modes=6)
    c3 = extended.interface_positions[extended.interface_names.index(centre_at)]
    c1 = beam.interface_positions[beam.interface_names.index(centre_at)]
    kg3 = combine(extended.geometric_stiffness, 3, omega=[0, 0, 1.0], centre=c3)  # type: ignore[arg-type]  # an array-like, converted inside
    kg1 = combine(beam.geometric_stiffness, 2, omega=[0, 0, 1.0], centre=c1)  # type: ignore[arg-type]  # an array-like, converted inside
    cs = _in_plane(extended, 2)
    ratio3 = [(c @ kg3 @ c) / (c @ extended.mass @ c) for c in cs]
    ratio1 = [kg1[j, j] / beam.mass[j, j] for j in range(2)]
    # Measured (benchmarks/prestress_rod_vs_beam.py): through O +0.43 %, +0.41 %; through
    # A +0.08 %, +1.76 %.  Both unit states, the rotation about O and the uniform axial
    # acceleration, lie 0.40-0.49 % above the beam for both modes: the rigid joint
    # sections O and A cannot contract laterally under the axial prestress, and the
    # lateral stresses σ_yy, σ_zz within 2-3 radii of them act on the sections'
    # rotation ∂_y u_x = −v' in K_G (the whole difference: with the uniaxial N/A on the
    # same mesh and modes the 3D values are the beam's to 0.09 %; with averaging joints
    # to 0.1 %, test below).  Through A the coefficient is the difference of the two
    # states (mode 2: 9.40 − 0.3048 × 32.8 = −0.61), which amplifies their common 0.4 %
    # about sixteen-fold into the 1.8 % of mode 2; hence 2.5 % for mode 2, 1 % for mode 1.
    for a, b, tol in zip(ratio3, ratio1, (1e-2, 2.5e-2), strict=True):
        assert abs(a - b) / abs(b) < tol, (ratio3, ratio1)


@pytest.fixture(scope="module")
def extended_averaging():
    """The extended rod of ``extended`` with averaging (not rigid) joint sections."""
    return _body("extended_rod3d.toml", {"reduction.modes": 24,
                                         "reduction.fixed_interface_modes": 40,
                                         "output.prestress": True,
                                         "interfaces.O.coupling": "averaging",
                                         "interfaces.A.coupling": "averaging"})


@pytest.mark.slow
def test_prestress_states_match_the_beam_without_rigid_joint_sections(extended,
                                                                      extended_averaging):
    """The unit states of the rotation about O (N = ρA(L² − x²)/2) and of the uniform
    axial acceleration (N = ρA(L − x)), Rayleigh coefficients of the first two in-plane
    modes: with averaging joint sections within 0.2 % of the 1D beam, with rigid ones
    more than 0.3 % above it (the lateral restraint of the rigid sections, comment of
    the test above).  0.2 %: the beam omits shear, rotary inertia and section
    distortion, of order (r k)² = 7e-4 (mode 1) and 1.6e-3 (mode 2) for the modes'
    wavenumbers k = (ρAω²/EI)^¼ and r = 3.175 mm; measured at most 0.1 %."""
    beam = beam_body("extended", "normal-modes", modes=6)
    for key in ("rotation_xx", "acceleration_x"):
        ref = [beam.geometric_stiffness[key][j, j] / beam.mass[j, j] for j in range(2)]
        for body, inside in ((extended_averaging, True), (extended, False)):
            got = [(c @ body.geometric_stiffness[key] @ c) / (c @ body.mass @ c)
                   for c in _in_plane(body, 2)]
            rel = [a / b - 1 for a, b in zip(got, ref, strict=True)]
            if inside:
                assert max(abs(d) for d in rel) < 2e-3, (key, rel)
            else:
                assert min(rel) > 3e-3, (key, rel)
