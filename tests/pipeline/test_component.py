"""The component pipeline (gmsh → DOLFINx → interface nodes → PETSc/SLEPc reduction).

Every reference number comes from one of:

* the paper's Tables 2–4 (``fxcb/data/paper_beam.json``, Wang, Niu & Feng 2023);
* the embedded 1D Euler–Bernoulli frame (``fxcb.pipeline.reference1d`` on ``fxcb.beam1d``);
* closed forms derived in the test (volumes, centroids, inertia, beam frequencies);
* another computation on the same mesh that does not share the code path under test
  (normal modes vs CB methods, UFL integrals vs the mass-matrix invariants).

Components are built once per module (module-scoped cache); coarse meshes are used
wherever the assertion allows it.
"""
from __future__ import annotations

import json
import math
import tomllib
from importlib import resources

import numpy as np
import pytest
from closed_forms import conrod_area
from paths import EXAMPLES

pytest.importorskip("dolfinx")

from fxcb import spec as S  # noqa: E402
from fxcb.pipeline.component import build_component, to_body  # noqa: E402
from fxcb.pipeline.reference1d import beam_reference, in_plane_modes  # noqa: E402

PAPER = json.loads(resources.files("fxcb.data").joinpath("paper_beam.json").read_text())
BEAM = PAPER["beam"]
L, R = BEAM["length"], BEAM["radius"]           # 0.4572 m, 3.175e-3 m (paper Table 1)
E, RHO = BEAM["youngs_modulus"], BEAM["density"]  # 206.8 GPa, 7840 kg/m³


def spec_data(name: str) -> dict:
    return tomllib.loads((EXAMPLES / name).read_text())


def make_spec(name: str, overrides: dict | None = None) -> S.ComponentSpec:
    return S.parse(S.with_overrides(spec_data(name), overrides or {}),
                   source=str(EXAMPLES / name))


@pytest.fixture(scope="module")
def component():
    """component(toml, **overrides): build once per (file, overrides) in this module."""
    cache: dict = {}

    def get(name: str, **overrides):
        key = (name, tuple(sorted((k, repr(v)) for k, v in overrides.items())))
        if key not in cache:
            ov = {k.replace("__", "."): v for k, v in overrides.items()}
            cache[key] = build_component(make_spec(name, ov))
        return cache[key]

    return get


def parabolic_arc_deficit(n: int) -> float:
    """Relative area lost when a circle is meshed by n curved P2 edges (vertices and
    edge midpoints on the circle, so each edge is the parabola through three points of
    an arc of half-angle α = π/n).  Circular segment r²(α − sinα cosα); parabolic
    segment (2/3)·chord·sagitta = (4/3) r² sinα (1 − cosα).  Sum over n, over π r²."""
    a = math.pi / n
    seg = a - math.sin(a) * math.cos(a)
    par = 4.0 / 3.0 * math.sin(a) * (1.0 - math.cos(a))
    return n * (seg - par) / math.pi


# ------------------------------------------------- 1. frequencies vs 1D and the paper

# Fixed–free axial frequency f = c/(4L), c = sqrt(E/ρ): ≈ 2808 Hz.  Both rod
# configurations hold u only at O, so this is their lowest axial mode; a discrete
# (Rayleigh–Ritz) axial frequency lies above it, so every in-plane mode below it is
# a bending mode.
F_AXIAL = math.sqrt(E / RHO) / (4 * L)

ROD_CASES = [
    pytest.param("extended_rod3d.toml", "table3_extended_hz", marks=pytest.mark.slow),
    ("extended_rod2d.toml", "table3_extended_hz"),
    pytest.param("simply_supported_rod3d.toml", "table2_simply_supported_hz",
                 marks=pytest.mark.slow),
    ("simply_supported_rod2d.toml", "table2_simply_supported_hz"),
]


@pytest.mark.slow
@pytest.mark.parametrize("toml, table", ROD_CASES)
def test_bending_frequencies_match_1d_and_paper(component, toml, table):
    """Improved CB method 2 on the solid rod: first four in-plane bending frequencies
    vs the 1D Euler–Bernoulli frame (fxcb.pipeline.reference1d) and vs the paper's
    normal_mode_simply_supported column (Table 2 or 3).

    Tolerance 1 %: the solid differs from Euler–Bernoulli by shear deformation and
    rotary inertia, ω_T/ω_EB ≈ 1 − ½ (nπ r_g/L)² (1 + E/(κG)) with r_g = √(I/A) =
    1.59 mm; for n = 4, (nπ r_g/L)² = 1.9e-3 and 1 + E/(κG) ≈ 3.9, i.e. −0.4 %.  The
    paper's 12-element values sit ≤ 0.1 % from the converged beam, and the P2 mesh
    and CB truncation (k = 20) add a few 1e-3 at most.
    """
    three_d = toml.endswith("3d.toml")
    # 3D: bending pairs (y and z) double the count, so keep 16 modes for 4 in-plane.
    cm = component(toml, reduction__modes=16) if three_d else component(toml)
    assert cm.reduced.method.value == "improved-cb-2"
    freqs = cm.frequencies_hz
    idx = in_plane_modes(freqs, to_body(cm).node_basis)
    bending = freqs[idx][freqs[idx] < F_AXIAL][:4]
    assert bending.size == 4, f"only {bending.size} in-plane bending modes below {F_AXIAL:.0f} Hz"
    ref_1d = beam_reference(cm.spec, 4).frequencies_hz
    paper = np.array(PAPER[table]["normal_mode_simply_supported"][:4])
    np.testing.assert_allclose(bending, ref_1d, rtol=1e-2)
    np.testing.assert_allclose(bending, paper, rtol=1e-2)


# ------------------------------------------------------- 2./3. methods on one mesh

# extended_rod2d at h = 2.75 mm (two P2 elements across the height): every method
# sees the same (K, M), so the comparisons below isolate the reduction.
COARSE_2D = {"mesh__size": 2.75e-3, "output__points": None}


@pytest.mark.slow
def test_improved_cb_converges_to_normal_modes(component):
    """With k = 40 fixed-interface modes both improved methods reproduce the normal
    modes of the same constrained (K, M) to 1e-6 on the first six frequencies.

    Reference: normal modes (paper Eqs. 10–15) of the same mesh and conditions.
    Why 1e-6 is reachable: CB is a Rayleigh–Ritz method whose space contains the
    static (constraint) response exactly, so the error of mode j decays like a high
    power of λ_j/λ_k; here f_6 ≈ 2.3 kHz and the 40th fixed-interface mode of this
    mesh lies at ≈ 50 kHz, so λ_6/λ_40 ≈ 2e-3.  Measured at k = 40: ≤ 3e-7 (k = 20:
    1.7e-5, k = 30: 1.3e-6), so 1e-6 is met without loosening.  Rayleigh–Ritz also
    forbids any frequency below the reference.
    """
    exact = component("extended_rod2d.toml", **COARSE_2D, reduction__method="normal-modes",
                      reduction__modes=6).frequencies_hz
    for method in ("improved-cb-1", "improved-cb-2"):
        f = component("extended_rod2d.toml", **COARSE_2D, reduction__method=method,
                      reduction__fixed_interface_modes=40).frequencies_hz[:6]
        np.testing.assert_allclose(f, exact, rtol=1e-6, err_msg=method)
        # Rayleigh–Ritz upper bound, up to the eigen solvers' relative accuracy (~1e-9).
        assert np.all(f >= exact * (1 - 1e-8)), method


@pytest.mark.slow
@pytest.mark.parametrize("k", [5, 40])
def test_improved_methods_1_and_2_agree(component, k):
    """Methods 1 and 2 span the same space (paper Section 5: the conditions on the
    identity block or on K, M before CB), so their frequencies agree to round-off,
    even at k = 5 where CB truncation is far from converged.  1e-8 is the README's
    bound (both eigen solves verified to residuals < 1e-8); measured ~1e-14."""
    common = dict(COARSE_2D, reduction__fixed_interface_modes=k, reduction__modes=None)
    f1 = component("extended_rod2d.toml", **common, reduction__method="improved-cb-1")
    f2 = component("extended_rod2d.toml", **common, reduction__method="improved-cb-2")
    n = min(f1.frequencies_hz.size, f2.frequencies_hz.size)
    assert n >= 6
    np.testing.assert_allclose(f1.frequencies_hz[:n], f2.frequencies_hz[:n], rtol=1e-8)


# ---------------------------------------------------------------- 4. connecting rods


@pytest.mark.slow
@pytest.mark.parametrize("toml, size", [("conrod2d.toml", 6e-3), ("conrod3d.toml", 12e-3)])
def test_conrod_builds_with_verified_checks_and_analytic_mass(component, toml, size):
    """Mass = ρ A t (2D: plane-stress area × thickness; 3D: the profile extruded by t).

    Tolerance 1e-3: the only geometric error is the P2 arcs on the four circles; the
    builder puts ≥ 12 elements per circle (CURVATURE_ELEMENTS), whose parabolic-arc
    deficit is parabolic_arc_deficit(12) = 1.5e-4 of each disc area, i.e. ≤ 2.3e-4
    of the profile area summed over all four circles; 1e-3 leaves a factor 4.
    Checks: the README's thresholds (residual < 1e-8, ‖ΦᵀMΦ − I‖ < 1e-10).
    """
    cm = component(toml, mesh__size=size)
    p = dict(spec_data(toml)["geometry"])
    rho = spec_data(toml)["material"]["density"]
    bound = parabolic_arc_deficit(12) * math.pi * sum(
        p[k] ** 2 for k in ("small_hole_radius", "small_boss_radius", "big_hole_radius",
                            "big_boss_radius")) / conrod_area(p)
    assert bound < 2.5e-4
    assert cm.invariants.mass == pytest.approx(rho * conrod_area(p) * p["thickness"], rel=1e-3)
    stages = [c.stage for c in cm.reduced.checks]
    assert stages == ["fixed-interface", "second-stage"]
    for c in cm.reduced.checks:
        d = c.as_dict()
        assert d["count"] > 0
        assert d["max_residual"] < 1e-8 and d["max_orthonormality_error"] < 1e-10
    assert [c["stage"] for c in to_body(cm).verification] == stages  # recorded in the body
    assert cm.rigid_modes == 0


def test_conrod_first_frequencies_against_independent_estimates(component):
    """The conrods' lowest modes against estimates that do not use fxcb's solve.

    conrod3d, mode 1 (out-of-plane bending): the reference conditions clamp the big-end
    bore (ux, uy, uz, rx, ry) and leave the small end free in z, so the body is a
    cantilever: the shank (width w, thickness t, I = w t³/12 about y) from the big
    boss's edge x = c − R_b to the small-end centre, carrying the small boss ring
    M = ρ π (R_s² − r_s²) t at its tip.  Rayleigh with the static tip-load shape:
    f = √(3 E I / (L³ (M + 33/140 m_shank))) / 2π, L = c − R_b, m_shank = ρ w t
    (c − R_b − R_s).  It neglects the big boss's compliance and the tip's rotary
    inertia, both of which lower the frequency, and Rayleigh's quotient is an upper
    bound for the assumed shape: the FE value must lie below it, within 20 %
    (measured 0.885).

    conrod2d, mode 1 (in-plane) against the in-plane mode of conrod3d (the same profile
    extruded by t): plane stress is the thin-plate limit of the 3D body, so they agree
    to the plate effect plus discretisation (measured 0.75 %); 2 % tolerance.
    """
    from fxcb.pipeline.reference1d import in_plane_modes

    p = dict(spec_data("conrod3d.toml")["geometry"])
    mat = spec_data("conrod3d.toml")["material"]
    e_mod, rho = mat["youngs_modulus"], mat["density"]
    c, w, t = p["centre_distance"], p["shank_width"], p["thickness"]
    length = c - p["big_boss_radius"]
    tip = rho * math.pi * (p["small_boss_radius"] ** 2 - p["small_hole_radius"] ** 2) * t
    shank = rho * w * t * (c - p["big_boss_radius"] - p["small_boss_radius"])
    k = 3 * e_mod * (w * t**3 / 12) / length**3
    f_est = math.sqrt(k / (tip + 33 / 140 * shank)) / (2 * math.pi)
    cm3 = component("conrod3d.toml", mesh__size=12e-3)
    body3 = to_body(cm3)
    basis = body3.node_basis[:, :, :2]
    share_z = np.einsum("nk,nk->k", basis[:, 2], basis[:, 2]) / np.einsum(
        "nck,nck->k", basis, basis)
    assert share_z[0] > 0.9                               # mode 1 moves out of plane
    assert 0.8 * f_est <= cm3.frequencies_hz[0] <= f_est
    cm2 = component("conrod2d.toml", mesh__size=6e-3)
    in_plane = in_plane_modes(cm3.frequencies_hz, body3.node_basis)
    assert cm2.frequencies_hz[0] == pytest.approx(cm3.frequencies_hz[in_plane[0]], rel=2e-2)


# ---------------------------------------------------------------- 5. a user .msh


@pytest.mark.slow
def test_user_msh_file_matches_rod2d(tmp_path, component):
    """A rod2d mesh written to .msh and read back as kind = "file" (interfaces by group
    name) gives the same frequencies as the rod2d spec that builds the identical mesh
    (same builder call: rod2d, same parameters, size, order, cuts = [0.3048]).

    Reference: the rod2d spec on the same mesh.  1e-8: same nodes (gmsh writes full
    precision), same cells, same operators up to the node numbering, so only solver
    round-off differs.  The file geometry carries the plane-stress thickness as a
    parameter, so the mass (ρ h t L, derived here) matches too.
    """
    import gmsh

    import geometry

    size = 2.75e-3
    rod = spec_data("extended_rod2d.toml")
    params = {k: v for k, v in rod["geometry"].items() if k != "kind"}
    result = geometry.build("rod2d", params, size, 2, [0.3048])
    assert {"end_x0", "x=0.3048"} <= set(result.groups)
    msh = tmp_path / "rod.msh"
    gmsh.write(str(msh))

    from_file = component("extended_rod2d.toml", output__points=None, mesh__size=size,
                          geometry={"kind": "file", "path": str(msh),
                                    "thickness": params["thickness"]},
                          interfaces__O={"group": "end_x0", "coupling": "rigid"},
                          interfaces__A={"group": "x=0.3048", "coupling": "rigid"})
    # The equivalent built-in spec: O by group (no cut at 0), A by a cut at 0.3048.
    builtin = component("extended_rod2d.toml", output__points=None, mesh__size=size,
                        interfaces__O={"group": "end_x0", "coupling": "rigid"})
    assert from_file.spec.geometry.kind == "file"
    assert from_file.full_dofs == builtin.full_dofs
    np.testing.assert_allclose(from_file.frequencies_hz, builtin.frequencies_hz, rtol=1e-8)
    # Straight-sided rectangle: the mass is exact, ρ h t L (1e-12: round-off only).
    mass = rod["material"]["density"] * params["height"] * params["thickness"] * params["length"]
    assert from_file.invariants.mass == pytest.approx(mass, rel=1e-12)


def test_2d_file_without_thickness_is_an_error(tmp_path, component):
    """A 2D file body has no plane-stress thickness of its own: the spec must give it."""
    import gmsh

    import geometry

    geometry.build("rod2d", {}, 2.75e-3, 1, [])
    msh = tmp_path / "rod.msh"
    gmsh.write(str(msh))
    with pytest.raises(ValueError, match="geometry.thickness"):
        component("extended_rod2d.toml", output__points=None, mesh__order=1,
                  geometry={"kind": "file", "path": str(msh)},
                  interfaces__O={"group": "end_x0", "coupling": "rigid"},
                  interfaces__A={"group": "end_xL", "coupling": "rigid"})


# ---------------------------------------------------------------- 6. invariants


@pytest.mark.slow
def test_invariants_of_the_rod(component):
    """Inertia invariants of the default 3D rod (P2 curved, h = r) about the origin.

    (a) Against UFL integrals on the same mesh, ∫ρ dV, ∫ρ x dV, ∫ρ x_a x_b dV: an
        independent code path (the invariants come from the consistent mass matrix);
        for the isoparametric P2 mesh the coordinates lie in the P2 space, so both are
        exact up to round-off: 1e-9.
    (b) Against the solid cylinder [0, L] × disc(r): m = ρπr²L, centre (L/2, 0, 0),
        I_yy = I_zz = m(3r² + L²)/12 + m(L/2)², I_xx = m r²/2.  The mesh loses the
        parabolic-arc deficit ε of its circles: gmsh meshes each circle with
        ⌈2πr/h⌉ = 7 P2 edges, ε = parabolic_arc_deficit(7) = 1.32e-3 (measured mass
        deficit 1.30e-3, so a 1e-3 mass accuracy is not reached at h = r; test_geometry
        reaches it at h = 0.75 r).  Bounds with a factor-2 margin for the irregular
        lateral triangles, ε₂ = 2ε: mass and I_yy in [−ε₂, 0] (the parabolas lie
        inside the circle and every integrand is ≥ 0); I_xx within 2ε₂ (the lost
        material sits at the rim, where y² + z² = r² is twice the mean r²/2); the
        centroid within ε₂ L/4 along x (|∫(x − L/2)δA dx| ≤ ε₂ A L²/4) and ε₂ r across.
    """
    import dolfinx.fem
    import ufl

    cm = component("extended_rod3d.toml", reduction__modes=16)
    inv = cm.invariants
    mesh = cm.mesh_data.mesh
    x = ufl.SpatialCoordinate(mesh)

    def integral(f) -> float:
        return float(dolfinx.fem.assemble_scalar(dolfinx.fem.form(RHO * f * ufl.dx(domain=mesh))))

    m_ufl = integral(1.0)
    first = np.array([integral(x[a]) for a in range(3)])
    second = np.array([[integral(x[a] * x[b]) for b in range(3)] for a in range(3)])
    inertia_ufl = np.trace(second) * np.eye(3) - second
    assert inv.mass == pytest.approx(m_ufl, rel=1e-9)
    np.testing.assert_allclose(inv.centre_of_mass, first / m_ufl, rtol=0, atol=1e-9 * L)
    np.testing.assert_allclose(inv.inertia, inertia_ufl, rtol=0,
                               atol=1e-9 * np.abs(inertia_ufl).max())

    eps2 = 2 * parabolic_arc_deficit(math.ceil(2 * math.pi * R / cm.spec.mesh.size))
    assert eps2 < 2.7e-3
    m = RHO * math.pi * R**2 * L
    i_yy = m * (3 * R**2 + L**2) / 12 + m * (L / 2) ** 2
    assert -eps2 <= inv.mass / m - 1 <= 0
    for k in (1, 2):
        assert -eps2 <= inv.inertia[k, k] / i_yy - 1 <= 0
    assert inv.inertia[0, 0] == pytest.approx(m * R**2 / 2, rel=2 * eps2)
    assert abs(inv.centre_of_mass[0] - L / 2) <= eps2 * L / 4
    assert np.all(np.abs(inv.centre_of_mass[1:]) <= eps2 * R)
    # Products of inertia: zero for the cylinder; the lost mass (≤ ε₂ m) sits at
    # |y|, |z| ≤ r and x ≤ L, so |∫ρ x y dV| ≤ ε₂ m r L and |∫ρ y z dV| ≤ ε₂ m r².
    assert abs(inv.inertia[0, 1]) <= eps2 * m * R * L
    assert abs(inv.inertia[1, 2]) <= eps2 * m * R**2


# ------------------------------------------------- 7. incomplete reference conditions


def _without_torsion(text: str) -> str:
    assert '"O.rx", ' in text
    return text.replace('"O.rx", ', "").replace("size = 3.175e-3 ", "size = 6.35e-3 ")


def test_rigid_motion_left_free_is_an_error():
    """Dropping O.rx leaves the rotation about the rod axis (x) free: the remaining
    conditions fix ux, uy, uz at O and uy, uz at A, all on the x axis, which a rotation
    about x does not move.  Closed form: the only rigid motion in their null space."""
    data = S.with_overrides(spec_data("extended_rod3d.toml"),
                            {"reference.conditions": ["O.ux", "O.uy", "O.uz", "A.uy", "A.uz"],
                             "mesh.size": 6.35e-3})
    with pytest.raises(ValueError, match=r"reference\.conditions: rotation about x") as info:
        build_component(S.parse(data))
    assert str(info.value).count("rotation") == 1  # exactly one free motion
    assert "unconstrained" in str(info.value)


def test_rigid_motion_left_free_cli_exit_2(tmp_path, capsys):
    """CLI contract (fxcb/cli/__init__.py): input errors give exit status 2 and one
    'fxcb: error: …' line on stderr; nothing is written.  The other stderr lines are
    the progress lines (the check runs after meshing, see the report)."""
    from fxcb.cli import main

    spec_path = tmp_path / "bad.toml"
    spec_path.write_text(_without_torsion((EXAMPLES / "extended_rod3d.toml").read_text()))
    out = tmp_path / "m.h5"
    assert main(["reduce", str(spec_path), "--out", str(out), "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    errors = [ln for ln in lines if ln.startswith("fxcb: error:")]
    assert len(errors) == 1 and "rotation about x" in errors[0]
    assert lines[-1] == errors[0]
    assert all(ln.startswith("[fxcb ") for ln in lines[:-1])
    assert not out.exists() and not list(tmp_path.glob("*.h5"))


# ---------------------------------------------------------------- 8. free-free


@pytest.mark.slow
def test_mean_axis_free_free(component):
    """conditions = "mean-axis", cb-orthogonal: no rigid modes among the coordinates,
    the modes satisfy the mean-axis conditions ∫ρΦ dV = 0 and ∫ρ x × Φ dV = 0, and the
    elastic frequencies come in (y, z) pairs matching the free-free Euler–Bernoulli
    closed form f = (βL/L)² √(EI/(ρA)) / (2π), βL = 4.7300, 7.8532 (cos βL cosh βL = 1),
    with EI/(ρA) = E r²/(4ρ): 138.9 Hz and 382.9 Hz (paper Table 2 free-free: 138.91,
    382.94).

    Tolerance 2 %: Timoshenko effects lower the frequencies by ½(βL r_g/L)²(1 +
    E/(κG)) ≤ 0.5 % for the second mode; the coarse P2 mesh (h = 1.5 r) is stiffer by
    about 1 %; the members of a pair differ only through the mesh's asymmetry.
    Mean-axis residuals: the rigid motions lie exactly in the CB span (rigid interface
    nodes), so the elastic modes are M-orthogonal to them up to the second-stage
    round-off (‖ΦᵀMΦ − I‖ < 1e-10); 1e-8 of the scale √m of a mass-normalised mode.
    """
    cm = component("extended_rod3d.toml", mesh__size=1.5 * R, output__points=None, output__loads=None,
                   reference__conditions="mean-axis", reduction__method="cb-orthogonal",
                   reduction__modes=6)
    assert cm.rigid_modes == 0
    assert cm.reduced.size == 6 and np.all(cm.reduced.omega2 > 0)
    scale = math.sqrt(cm.invariants.mass)
    assert np.abs(cm.invariants.modal_translation).max() <= 1e-8 * scale
    assert np.abs(cm.invariants.modal_rotation).max() <= 1e-8 * scale * L
    f = cm.frequencies_hz
    beam = math.sqrt(E * R**2 / (4 * RHO))
    closed = [(bl / L) ** 2 * beam / (2 * math.pi) for bl in (4.7300, 7.8532)]
    assert closed[0] == pytest.approx(PAPER["table2_simply_supported_hz"]["normal_mode_free_free"][3],
                                      rel=1e-3)
    for j, fc in enumerate(closed):
        pair = f[2 * j:2 * j + 2]
        np.testing.assert_allclose(pair, fc, rtol=2e-2)
        assert abs(pair[1] - pair[0]) <= 2e-2 * fc


@pytest.mark.slow
def test_one_shot_build_releases_the_full_stiffness():
    """A one-shot build drops the full K after the coupling (only K̂ is used later); a
    build through a cache keeps it for a later coupling.  Reference: the cached build
    of the same spec (the same K̂, M̂): the releases must not change the model, so
    the frequencies agree to the last bit and the full DOF count is K's."""
    spec = make_spec("conrod2d.toml", {"mesh.size": 0.008})
    cache: dict = {}
    kept = build_component(spec, cache=cache)
    one_shot = build_component(spec)
    k_full = kept.coupled.assembled.operators.stiffness
    assert k_full is not None
    assert one_shot.coupled.assembled.operators.stiffness is None
    assert one_shot.coupled.assembled.operators.mass is not None   # the invariants' M
    assert one_shot.full_dofs == kept.full_dofs == k_full.getSize()[0]
    np.testing.assert_array_equal(one_shot.frequencies_hz, kept.frequencies_hz)
    again = build_component(spec, cache=cache)                     # the cache still works
    assert {"mesh", "assemble", "interfaces"} <= set(again.cache_hits)
    np.testing.assert_array_equal(again.frequencies_hz, kept.frequencies_hz)
    # a caller that exports the full K asks for it (examples/matrices_rod.py)
    asked = build_component(spec, keep_stiffness=True)
    assert asked.coupled.assembled.operators.stiffness.getSize() == k_full.getSize()
