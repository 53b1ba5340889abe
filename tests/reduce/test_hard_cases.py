"""Hard cases stay numerically stable (issue: hard cases, each with a test).

References: Euler–Bernoulli closed forms (free-free βL = 4.7300, 7.8532), the embedded
1D beam (fxcb.beam1d, 48+ elements), and invariance arguments (units, repeated
eigenvalues).  Each test states its tolerance and why.
"""
import tomllib

import numpy as np
import pytest
from paths import ROOT

pytest.importorskip("dolfinx")

import scipy.linalg as sla  # noqa: E402

from fxcb import spec as S  # noqa: E402
from fxcb.beam1d import BeamSection, dof  # noqa: E402
from fxcb.beam1d import assemble as assemble_beam
from fxcb.constrain import fixed_dofs  # noqa: E402
from fxcb.constrain.interfaces import InterfaceSurface  # noqa: E402
from fxcb.pipeline.component import (  # noqa: E402
    assemble_component,
    build_component,
    couple_component,
    to_body,
)
from fxcb.reduce import normal_modes  # noqa: E402

E, RHO, NU = 2.068e11, 7840.0, 0.3


def spec(name: str, **overrides) -> S.ComponentSpec:
    data = tomllib.loads((ROOT / "examples" / name).read_text())
    ov = {k.replace("__", "."): v for k, v in overrides.items()}
    return S.parse(S.with_overrides(data, ov), str(ROOT / "examples" / name))


def euler_bernoulli_hz(beta_l, length, ei, rho_a):
    return (np.asarray(beta_l) / length) ** 2 * np.sqrt(ei / rho_a) / (2 * np.pi)


def coupled_of(sp):
    from mpi4py import MPI

    return couple_component(assemble_component(sp, MPI.COMM_WORLD), sp)


# ------------------------------------------------------------------ free-free


@pytest.mark.parametrize("name,size,rigid", [
    pytest.param("extended_rod3d.toml", 4.0e-3, 6, marks=pytest.mark.slow),
    ("extended_rod2d.toml", 2.75e-3, 3)])
def test_free_free_rigid_modes_and_flexible_frequencies(name, size, rigid):
    """No reference conditions: exactly `rigid` modes at ~0 (below 1e-4 of the first
    elastic one), then the free-free bending frequencies: βL = 4.7300, 7.8532 (Euler–
    Bernoulli; 2 % covers shear, rotary inertia and the coarse mesh)."""
    from fxcb.reduce.petsc import PetscBackend

    sp = spec(name, mesh__size=size, output__points=None)
    c = coupled_of(sp)
    model = normal_modes(c.k_hat, c.m_hat, rigid + 4, None, backend=PetscBackend())
    f = model.frequencies_hz
    assert np.all(f[:rigid] < 1e-4 * f[rigid])
    assert f[rigid] > 100.0
    g = sp.geometry
    if name.endswith("3d.toml"):
        r = g.param("radius")
        area, second = np.pi * r**2, np.pi * r**4 / 4  # type: ignore[operator]  # the kind's parameter is a number
        elastic = f[rigid:rigid + 4:2]          # bending pairs (y, z)
    else:
        h, t = g.param("height"), g.param("thickness")
        area, second = h * t, t * h**3 / 12  # type: ignore[operator]  # the kind's parameter is a number
        elastic = f[rigid:rigid + 2]
    exact = euler_bernoulli_hz([4.73004074, 7.85320462], g.param("length"), E * second,
                               RHO * area)
    np.testing.assert_allclose(elastic, exact, rtol=2e-2)
    for check in model.checks:
        assert check.sturm_count == check.sturm_expected   # rigid modes are counted too


# ------------------------------------------------------------------ repeated frequencies


@pytest.mark.slow
def test_repeated_bending_pairs_have_a_reproducible_subspace():
    """A circular rod bends alike in y and z: each pair of nearly equal frequencies has
    no preferred basis, so two runs may return different vectors.  The pair's
    subspace is what must agree (principal angles < 1e-6; the pair splits by the
    mesh's asymmetry, 1.6e-3 on this 4 mm mesh, and is separated from its neighbours by
    > 100 %, so the subspace is well defined)."""
    sp = spec("extended_rod3d.toml", mesh__size=4.0e-3, output__points=None, output__loads=None)
    a, b = to_body(build_component(sp)), to_body(build_component(sp))
    pa, pb = a.node_basis, b.node_basis
    for pair in ((0, 1), (2, 3)):
        fa = a.frequencies_hz[list(pair)]
        assert abs(fa[1] - fa[0]) < 1e-2 * fa[0]       # a pair, not two modes
        va = pa[:, :, list(pair)].reshape(-1, 2)
        vb = pb[:, :, list(pair)].reshape(-1, 2)
        assert np.max(sla.subspace_angles(va, vb)) < 1e-6
    np.testing.assert_allclose(a.mass, np.eye(a.mass.shape[0]), atol=1e-10)


# ------------------------------------------------------------------ slenderness, aspect


@pytest.mark.slow
def test_slender_rod_l_over_r_500():
    """L/r = 508 (r = 0.9 mm) on elements of size 2r (long, thin tetrahedra, about one
    element across the section): every check passes (residuals, orthonormality, Sturm)
    and the in-plane frequencies match the 1D beam within 6 % (shear effects scale with
    (r/L)² and vanish; what remains is the stiffness of a one-element section: measured
    +3.6 … +4.9 % on the scale-free mesh; the earlier, unit-dependent mesh had extra
    surface nodes where gmsh's projection failed and gave +1.6 … +2.0 %)."""
    r = 0.9e-3
    sp = spec("extended_rod3d.toml", geometry__radius=r, mesh__size=2 * r,
              output__points=None, output__loads=None, reduction__modes=8)
    cm = build_component(sp)
    assert sp.geometry.param("length") / r > 500  # type: ignore[operator]  # the kind's parameter is a number
    from fxcb.pipeline import reference1d

    body = to_body(cm)
    idx = reference1d.in_plane_modes(cm.frequencies_hz, body.node_basis)
    ref = reference1d.beam_reference(sp, 3)
    np.testing.assert_allclose(cm.frequencies_hz[idx[:3]], ref.frequencies_hz, rtol=6e-2)
    for c in cm.reduced.checks:
        assert not c.failures and c.sturm_count == c.sturm_expected


@pytest.mark.slow
def test_high_aspect_ratio_elements(tmp_path):
    """A structured 2D rod of 16 × 1 P2 cells split into triangles (aspect ≈ 5:1) in a
    user .geo file: every check passes and the first two simply supported bending
    frequencies stay within 1 % of the 1D beam (P2 triangles do not lock in bending;
    measured +0.14 % and +0.54 %; the third mode, ~10 cells per wavelength, is +1.2 %)."""
    length, h, t = 0.4572, 5.499e-3, 5.759e-3
    geo = tmp_path / "slab.geo"
    geo.write_text(f"""
SetFactory("Built-in");
Point(1) = {{0, {-h / 2}, 0}}; Point(2) = {{{length}, {-h / 2}, 0}};
Point(3) = {{{length}, {h / 2}, 0}}; Point(4) = {{0, {h / 2}, 0}};
Line(1) = {{1, 2}}; Line(2) = {{2, 3}}; Line(3) = {{3, 4}}; Line(4) = {{4, 1}};
Curve Loop(1) = {{1, 2, 3, 4}}; Plane Surface(1) = {{1}};
Transfinite Curve {{1, 3}} = 17; Transfinite Curve {{2, 4}} = 2;
Transfinite Surface {{1}};
Physical Surface("body") = {{1}}; Physical Curve("end_x0") = {{4}}; Physical Curve("end_xL") = {{2}};
""")
    sp = spec("simply_supported_rod2d.toml", output__points=None, mesh__size=0.05,
              geometry={"kind": "file", "path": str(geo), "thickness": t},
              interfaces__O={"group": "end_x0", "coupling": "rigid"},
              interfaces__B={"group": "end_xL", "coupling": "rigid"},
              reduction__modes=4)
    cm = build_component(sp)
    assert cm.mesh_statistics["cells"] == 32
    assert all(not c.failures for c in cm.reduced.checks)
    beam = assemble_beam(BeamSection(length, RHO, E, h * t, t * h**3 / 12, 48))
    ref = normal_modes(beam.stiffness, beam.mass, 2,
                       fixed_dofs(147, [dof(1, "u"), dof(1, "v"), dof(49, "v")]))
    np.testing.assert_allclose(cm.frequencies_hz[:2], ref.frequencies_hz, rtol=1e-2)


# ------------------------------------------------------------------ units


@pytest.mark.slow
def test_si_and_mm_t_s_give_the_same_frequencies(tmp_path):
    """The same mesh in metres and in millimetres (one .msh scaled by 1000 with gmsh),
    E in Pa / MPa, ρ in kg/m³ / t/mm³: frequencies agree to 1e-8 relative (every
    tolerance and shift in fxcb is relative).  gmsh itself does not mesh a scaled CAD
    model identically (absolute geometry tolerances; fxcb's own builders mesh in
    normalised coordinates for that reason, a user's CAD file does not), hence the
    shared mesh."""
    import gmsh

    import geometry

    geometry.build("rod2d", {}, 2.75e-3, 2, [0.3048])
    si_msh, mm_msh = tmp_path / "si.msh", tmp_path / "mm.msh"
    gmsh.write(str(si_msh))
    tags, xyz, par = gmsh.model.mesh.getNodes(includeBoundary=True)
    for tag, x in zip(tags, xyz.reshape(-1, 3), strict=False):
        gmsh.model.mesh.setNode(int(tag), list(1e3 * x), [])
    gmsh.write(str(mm_msh))
    common = dict(output__points=None, interfaces__O={"group": "end_x0", "coupling": "rigid"},
                  interfaces__A={"group": "x=0.3048", "coupling": "rigid"})
    si = spec("extended_rod2d.toml", geometry={"kind": "file", "path": str(si_msh),
                                               "thickness": 5.759e-3}, **common)
    # (the scaled file keeps the group names of the SI one)
    mm = spec("extended_rod2d.toml", units__system="mm-t-s", mesh__size=2.75,
              material__youngs_modulus=2.068e5, material__density=7.84e-9,
              geometry={"kind": "file", "path": str(mm_msh), "thickness": 5.759}, **common)
    a, b = build_component(si), build_component(mm)
    assert a.full_dofs == b.full_dofs
    np.testing.assert_allclose(a.frequencies_hz, b.frequencies_hz, rtol=1e-8)
    assert a.invariants.mass == pytest.approx(b.invariants.mass * 1e3, rel=1e-10)  # t → kg


# ------------------------------------------------------------------ interfaces


@pytest.mark.slow
def test_overlapping_interfaces_are_rejected():
    """The end face by group and the cross-section at x = 0 are the same facets."""
    sp = spec("extended_rod2d.toml", mesh__size=5e-3, output__points=None,
              interfaces__O={"group": "end_x0", "coupling": "rigid"},
              **{"interfaces.C": {"at": [0.0, 0.0], "coupling": "rigid"}})
    with pytest.raises(ValueError, match="overlaps interface"):
        build_component(sp)


@pytest.mark.parametrize("coupling", ["rigid", "averaging"])
def test_too_few_nodes_for_a_coupling(coupling):
    """One node (or collinear nodes in 3D) cannot carry the six rigid DOFs."""
    with pytest.raises(ValueError, match="too few to carry"):
        InterfaceSurface("P", coupling, np.array([3]), np.array([[0.1, 0.0, 0.0]]),
                         np.array([0.1, 0.0, 0.0]))
    line = np.array([[0.0, 0.0, 0.0], [0.0, 1e-3, 0.0], [0.0, 2e-3, 0.0]])
    with pytest.raises(ValueError, match="rotation about y"):
        InterfaceSurface("P", coupling, np.arange(3), line, line.mean(axis=0))


@pytest.mark.slow
def test_averaging_coupling_is_softer_than_rigid():
    """RBE3-like averaging leaves the joint cross-sections free to warp: the trial
    space contains the rigid coupling's, so no frequency rises (Rayleigh–Ritz; the
    relative drop is small for a slender rod: < 1 %)."""
    rigid = build_component(spec("extended_rod2d.toml", mesh__size=2.75e-3, output__points=None))
    avg = build_component(spec("extended_rod2d.toml", mesh__size=2.75e-3, output__points=None,
                               interfaces__O={"at": [0.0, 0.0], "coupling": "averaging"},
                               interfaces__A={"at": [0.3048, 0.0], "coupling": "averaging"}))
    fr, fa = rigid.frequencies_hz[:4], avg.frequencies_hz[:4]
    assert np.all(fa <= fr * (1 + 1e-9))
    assert np.all(fa > 0.99 * fr)


# ------------------------------------------------------------------ materials


@pytest.mark.slow
def test_stiffness_contrast_1e6():
    """A plane-stress cantilever whose outer half is 1e6 times stiffer than the inner
    half (DOLFINx regions): every check passes, and the frequencies match a 1D beam
    with the same piecewise EI (48 elements) within 1 %."""
    import dolfinx
    from mpi4py import MPI

    from fxcb.assemble.elasticity import Material, assemble
    from fxcb.assemble.surfaces import surface_nodes
    from fxcb.constrain.interfaces import couple
    from fxcb.constrain.petsc import couple_operators
    from fxcb.reduce.petsc import PetscBackend

    # An extra (unused) interface at L/2 makes the mesh conforming at the material jump.
    sp = spec("extended_rod2d.toml", mesh__size=2.75e-3, output__points=None,
              **{"interfaces.M": {"at": [0.2286, 0.0], "coupling": "rigid"}})
    base = assemble_component(sp, MPI.COMM_WORLD)
    mesh = base.mesh_data.mesh
    length = sp.geometry.param("length")
    tdim = mesh.topology.dim
    outer = dolfinx.mesh.locate_entities(mesh, tdim, lambda x: x[0] >= length / 2 - 1e-12)  # type: ignore[operator]  # the kind's parameter is a number
    n_cells = mesh.topology.index_map(tdim).size_local + mesh.topology.index_map(tdim).num_ghosts
    values = np.ones(n_cells, dtype=np.int32)
    values[outer] = 2
    tags = dolfinx.mesh.meshtags(mesh, tdim, np.arange(n_cells, dtype=np.int32), values)
    soft = Material(E, NU, RHO)
    stiff = Material(1e6 * E, NU, RHO)
    ops = assemble(mesh, soft, 2, thickness=base.thickness, cells=tags,
                   materials={1: soft, 2: stiff})
    nodes, xyz = surface_nodes(ops.space, base.mesh_data.facet_tags,
                               base.mesh_data.facet_tag("end_x0"))
    coupling = couple(ops.stiffness.getSize()[0], 2,
                      [InterfaceSurface("O", "rigid", nodes, xyz, np.array([0.0, 0.0]))])
    k, m, _ = couple_operators(ops.stiffness, ops.mass, coupling)
    n_red = coupling.n_reduced
    clamp = fixed_dofs(n_red, [coupling.label_index(c) for c in ("O.ux", "O.uy", "O.rz")])
    model = normal_modes(k, m, 3, clamp, backend=PetscBackend())
    assert all(not c.failures for c in model.checks)
    h, t = sp.geometry.param("height"), sp.geometry.param("thickness")
    ref = _piecewise_cantilever(length, h * t, t * h**3 / 12, 48, contrast=1e6)  # type: ignore[operator]  # the kind's parameter is a number
    np.testing.assert_allclose(model.frequencies_hz[:3], ref[:3], rtol=1e-2)


def _piecewise_cantilever(length, area, second, elements, contrast):
    """Hz of a clamped–free frame whose outer half has E × contrast (assembled here
    from fxcb.beam1d's element matrices)."""
    from fxcb.beam1d import element_matrices

    n = 3 * (elements + 1)
    kk, mm = np.zeros((n, n)), np.zeros((n, n))
    for e in range(elements):
        mod = E * (contrast if (e + 0.5) / elements >= 0.5 else 1.0)
        ke, me = element_matrices(BeamSection(length, RHO, mod, area, second, elements))
        idx = np.arange(3 * e, 3 * e + 6)
        kk[np.ix_(idx, idx)] += ke
        mm[np.ix_(idx, idx)] += me
    keep = np.arange(3, n)
    lam = sla.eigh(kk[np.ix_(keep, keep)], mm[np.ix_(keep, keep)], eigvals_only=True)
    return np.sqrt(lam) / (2 * np.pi)


@pytest.mark.slow
def test_nearly_incompressible_p2():
    """ν = 0.499 with P2 tetrahedra on a short rod (L = 0.1 m, h = r/2): bending depends
    on E (and weakly on G), so a locking-free discretisation gives the ν = 0.3
    frequencies within 1 % (measured +0.26 %; at h = r P2 still locks by +5 %, which
    is why h = r/2 is used here), and every check — residuals, orthonormality,
    Sturm count — passes."""
    kw = dict(mesh__size=1.6e-3, geometry__length=0.1, reduction__modes=4)
    soft = build_component(spec("rod3d_length_sweep.toml", material__poissons_ratio=0.499, **kw))
    ref = build_component(spec("rod3d_length_sweep.toml", **kw))
    for c in soft.reduced.checks:
        assert not c.failures and c.sturm_count == c.sturm_expected
    np.testing.assert_allclose(soft.frequencies_hz[:4], ref.frequencies_hz[:4], rtol=1e-2)
