"""CalculiX (Debian calculix-ccx 2.20, ``ccx``) as an independent FE oracle on fxcb's
own P2 meshes (:mod:`fxcb.modelio.calculix`).

The same mesh goes to both codes: the deck's nodes are fxcb's DOF points (for the
curved second-order gmsh meshes of rod3d, conrod3d and the STEP bracket these are the
curved geometry's nodes, so both codes integrate over the same curved cells), its
C3D10 cells fxcb's cells.  What separates the two results, then, is only:

* ccx prints 7 significant digits (frequencies: ≤ 5e-7 relative);
* ccx integrates the C3D10 stiffness *and mass* with the 4-point rule (``mint3d = 4``
  in its ``e_c3d.f``), exact to degree 2, where DOLFINx integrates exactly (mass:
  degree 4).  On straight cells the stiffness is exact in both, the mass is not in
  ccx; on curved cells neither integrand is polynomial.  This moves ccx's frequencies
  by 3e-6 (straight bar) to 9.2e-5 (curved conrod, 31.7k DOFs) on the meshes below,
  2.8e-5 on the conrod at 165k DOFs (benchmarks/calculix_peer.py); it shrinks as h → 0,
  and grows on coarse curved cells: the rod at h = r gave 3.2e-4, hence h = r/2 here.
  ``test_deck_matches_ccx_to_its_printed_digits`` proves that this is all: K and M
  assembled by DOLFINx *with the same 4-point rule* give ccx's frequencies to its
  7 printed digits, on a straight and on a curved mesh;
* ARPACK's convergence in ccx (its frequencies did not move when 16 instead of 8
  were asked for: converged beyond its 7 digits).

Hence the test of fxcb's normal modes against ccx requires ≤ 1e-4 relative (the
issue's bound), and the same-quadrature test ≤ 1e-6 (measured 2.1e-7 to 3.8e-7).  Tests that
run ccx skip, saying so, only where ccx is not installed.
"""
from __future__ import annotations

import logging
import tomllib
from pathlib import Path

import numpy as np
import pytest
from paths import ROOT

from fxcb.modelio import calculix as cx

EXAMPLES = ROOT / "examples"
needs_ccx = pytest.mark.skipif(cx.executable() is None,
                               reason="ccx (Debian package calculix-ccx) is not installed: "
                                      "the CalculiX oracle cannot run")
MODES = 8
FREQ_RTOL = 1e-4          # fxcb (exact quadrature) vs ccx (4-point mass): see the docstring
DIGITS_RTOL = 1e-6        # same quadrature: ccx's 7 printed digits (≤ 5e-7) and ARPACK

# (spec, clamped interface, the other interface, overrides): fxcb's own 3D parts, each
# a few 1e4 DOFs at most; geometry: P1 .msh raised to straight P2, .geo box, STEP
# bracket with curved bores, curved circular rod, curved conrod.
PARTS = {
    "bar_msh": ("bar_msh.toml", "root", "tip", {}),
    "bar_geo": ("bar_geo.toml", "root", "tip", {"output.prestress": False}),
    "bracket_step": ("bracket_step.toml", "left", "right", {"mesh.size": 0.005}),
    "rod3d": ("extended_rod3d.toml", "O", "A", {"output.points": [], "output.loads": [],
                                                "geometry.length": 0.08,
                                               "mesh.size": 0.0016,
                                               "interfaces.A.at": [0.06, 0.0, 0.0]}),
    "conrod3d": ("conrod3d.toml", "big", "small", {"mesh.size": 0.005}),
}


def _spec(name: str, free: bool):
    """The part's spec for normal modes: clamped = one interface rigid and its six DOFs
    fixed (= every node of its surface fixed), the other averaging (RBE3-like, it adds
    no stiffness: the FE model is the bare mesh); free = both averaging, mean axes."""
    from fxcb import spec as specmod

    file, clamp, other, extra = PARTS[name]
    path = EXAMPLES / file
    data = tomllib.loads(path.read_text())
    ov = {"reduction.method": "normal-modes", "reduction.modes": MODES, "output.xdmf": False,
          f"interfaces.{other}.coupling": "averaging", **extra}  # type: ignore[dict-item]  # a table of the test's own
    if free:
        ov[f"interfaces.{clamp}.coupling"] = "averaging"
        ov["reference.conditions"] = "mean-axis"
    else:
        ov[f"interfaces.{clamp}.coupling"] = "rigid"
        ov["reference.conditions"] = [f"{clamp}.{d}" for d in ("ux", "uy", "uz", "rx", "ry", "rz")]
    return specmod.parse(specmod.with_overrides(data, ov), source=str(path)), clamp


def _elastic(spec) -> cx.Elastic:
    mat = spec.meshed[1]
    return cx.Elastic(mat.youngs_modulus, mat.poissons_ratio, mat.density)


def _rel(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a - b) / np.abs(b)


# -- the deck writer (no ccx needed) ----------------------------------------------------
def _tet10(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and one VTK-ordered tetra10 cell on ``vertices`` (straight edges)."""
    edges = [(0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3)]
    nodes = np.vstack([vertices, [(vertices[a] + vertices[b]) / 2 for a, b in edges]])
    return nodes, np.arange(10)[None, :]


@pytest.mark.parametrize("flip", [False, True])
def test_positive_cells_reflects_a_negative_tetrahedron_with_its_edge_nodes(flip):
    """A negatively oriented cell (DOLFINx orders vertices by index) is written with
    vertices 2 and 3 swapped: positive volume, and every edge node still the midpoint
    of the edge that its C3D10 position names."""
    v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    if flip:
        v = v[[0, 2, 1, 3]]
    nodes, cells = _tet10(v)
    out = cx.positive_cells(nodes, cells)[0]
    x = nodes[out]
    assert np.linalg.det(np.array([x[1] - x[0], x[2] - x[0], x[3] - x[0]])) > 0
    for k, (a, b) in enumerate([(0, 1), (1, 2), (2, 0), (0, 3), (1, 3), (2, 3)], start=4):
        np.testing.assert_allclose(x[k], (x[a] + x[b]) / 2)
    assert (out == cells[0]).all() != flip


def test_deck_fields_are_short_and_sets_split():
    """ccx refuses long node fields (``%.17g`` fails) and long set lines: coordinates
    are ``%.12e``, a set line has at most 8 entries, a clamp names a set that exists."""
    nodes, cells = _tet10(np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]) / 3.0)
    mesh = cx.TetMesh(nodes, cells, {"face": np.arange(10)})
    text = cx.deck(mesh, cx.Elastic(2.1e11, 0.3, 7850.0), cx.Frequency(4, ("face",)))
    lines = text.splitlines()
    at = lines.index("*NSET, NSET=face")
    assert [len(ln.split(",")) for ln in lines[at + 1:at + 3]] == [8, 2]
    node_lines = lines[lines.index("*NODE, NSET=NALL") + 1:lines.index("*NODE, NSET=NALL") + 11]
    assert all(len(f) <= 19 for ln in node_lines for f in ln.split(",")[1:])
    np.testing.assert_allclose([[float(f) for f in ln.split(",")[1:]] for ln in node_lines],
                               nodes, rtol=1e-12)
    assert "face, 1, 3, 0." in lines
    with pytest.raises(ValueError, match="no node set 'tip'"):
        cx.deck(mesh, cx.Elastic(2.1e11, 0.3, 7850.0), cx.Frequency(4, ("tip",)))


def test_bad_mesh_is_refused():
    nodes, cells = _tet10(np.eye(4, 3))
    with pytest.raises(ValueError, match="tetra10"):
        cx.TetMesh(nodes, cells[:, :4])
    with pytest.raises(ValueError, match="outside"):
        cx.TetMesh(nodes, cells + 1)
    with pytest.raises(ValueError, match="set name"):
        cx.TetMesh(nodes, cells, {"2bad": np.arange(2)})


def test_absent_ccx_is_one_clear_error(monkeypatch):
    monkeypatch.setenv(cx.CCX_ENV, "no-such-ccx-binary")
    nodes, cells = _tet10(np.eye(4, 3))
    with pytest.raises(cx.CalculixError, match="not installed"):
        cx.run(cx.TetMesh(nodes, cells), cx.Elastic(1.0, 0.3, 1.0), cx.Frequency(1))


# -- the deck against ccx, quadrature for quadrature -------------------------------------
def _assemble(name: str):
    from mpi4py import MPI

    from fxcb.pipeline.component import assemble_component

    logging.disable(logging.INFO)
    spec, clamp = _spec(name, free=False)
    return spec, clamp, assemble_component(spec, MPI.COMM_WORLD)


def _nodes_of(asm, group: str) -> np.ndarray:
    from fxcb.assemble.surfaces import surface_nodes

    md = asm.mesh_data
    return surface_nodes(asm.operators.space, md.facet_tags, md.groups[group][1])[0]


def _interface_nodes(spec, asm, interface: str) -> np.ndarray:
    """The mesh nodes of an interface surface as fxcb's coupling finds them (a group,
    a cut section or a shape query alike)."""
    from fxcb.pipeline.component import couple_component

    cpl = couple_component(asm, spec)
    return next(s.nodes for s in cpl.coupling.interfaces if s.name == interface)


def _four_point_matrices(space, material: cx.Elastic):
    """K and M of linear elasticity on ``space``, written here with UFL and integrated
    with DOLFINx's degree-2 rule (4 points: ccx's C3D10 rule)."""
    import ufl
    from dolfinx import fem
    from dolfinx.fem.petsc import assemble_matrix

    from fxcb.assemble.matrices import petsc_to_scipy

    e, nu, rho = material.youngs_modulus, material.poissons_ratio, material.density
    lam, mu = e * nu / ((1 + nu) * (1 - 2 * nu)), e / (2 * (1 + nu))
    u, v = ufl.TrialFunction(space), ufl.TestFunction(space)
    eps = ufl.sym(ufl.grad(u))
    sig = lam * ufl.tr(eps) * ufl.Identity(3) + 2 * mu * eps
    dx = ufl.dx(metadata={"quadrature_degree": 2})
    out = []
    for form in (ufl.inner(sig, ufl.sym(ufl.grad(v))) * dx, rho * ufl.inner(u, v) * dx):
        a = assemble_matrix(fem.form(form))
        a.assemble()
        out.append(petsc_to_scipy(a))
        a.destroy()
    return out


@needs_ccx
@pytest.mark.slow
@pytest.mark.parametrize("name", ["bar_msh", "rod3d", "conrod3d"])
def test_deck_matches_ccx_to_its_printed_digits(name, tmp_path):
    """Straight (bar.msh raised to P2) and curved (conrod, gmsh order-2) meshes: K and M
    integrated with ccx's 4-point rule give ccx's clamped frequencies to its 7 printed
    digits (≤ 1e-6): node positions, node order, orientation and the clamp set are the
    same in both codes; the difference to fxcb's exact quadrature is ccx's quadrature."""
    import scipy.sparse.linalg as spla

    spec, clamp, asm = _assemble(name)
    space = asm.operators.space
    mat = _elastic(spec)
    fixed_nodes = _interface_nodes(spec, asm, clamp)
    k, m = _four_point_matrices(space, mat)
    fixed = (fixed_nodes[:, None] * 3 + np.arange(3)).ravel()
    free = np.setdiff1d(np.arange(k.shape[0]), fixed)
    lam = spla.eigsh(k[free][:, free].tocsc(), MODES, m[free][:, free].tocsc(), sigma=0.0,
                     which="LM", tol=1e-13)[0]
    f_ref = np.sqrt(np.sort(lam)) / (2 * np.pi)
    mesh = cx.mesh_from_space(space, {"clamp": fixed_nodes})
    res = cx.run(mesh, mat, cx.Frequency(MODES, ("clamp",)), timeout=300, workdir=tmp_path)
    rel = _rel(res.frequencies_hz[:MODES], f_ref)
    print(f"{name}: {k.shape[0]} DOFs, same-quadrature max rel. diff {rel.max():.2e}")
    assert rel.max() <= DIGITS_RTOL, rel


# -- fxcb's normal modes against ccx ------------------------------------------------------
def _fxcb_and_ccx(name: str, free: bool, tmp_path: Path):
    from fxcb.pipeline.component import build_component, to_body

    logging.disable(logging.INFO)
    spec, clamp = _spec(name, free)
    cm = build_component(spec)
    body = to_body(cm)
    assert body is not None
    mesh = cx.mesh_from_body(body)       # interface surfaces as node sets, by name
    step = cx.Frequency(MODES + 6) if free else cx.Frequency(MODES, (clamp,))
    res = cx.run(mesh, _elastic(spec), step, timeout=600, workdir=tmp_path)
    return cm, res


@needs_ccx
@pytest.mark.slow
@pytest.mark.parametrize("free", [False, True], ids=["clamped", "free"])
@pytest.mark.parametrize("name", list(PARTS))
def test_normal_modes_agree_with_calculix(name, free, tmp_path):
    """fxcb ``normal-modes`` (clamped: one interface surface fixed; free: mean axes)
    against ccx ``*FREQUENCY`` on the same P2 mesh: the first 8 elastic frequencies
    within 1e-4 relative (see the module docstring for what is left).  Free: ccx's
    first 6 eigenvalues are the rigid modes, |ω²| ≤ 1e-6 of the first elastic one."""
    cm, res = _fxcb_and_ccx(name, free, tmp_path)
    f_fx = np.asarray(cm.reduced.frequencies_hz)
    f_fx = f_fx[f_fx > 0][:MODES] if free else f_fx[:MODES]
    lam = res.eigenvalues
    if free:
        assert np.abs(lam[:6]).max() <= 1e-6 * lam[6], lam[:7]
        f_cx = res.frequencies_hz[6:6 + MODES]
    else:
        f_cx = res.frequencies_hz[:MODES]
    assert f_fx.size == MODES
    rel = _rel(f_fx, f_cx)
    print(f"{name} {'free' if free else 'clamped'}: {cm.full_dofs} DOFs, "
          f"max rel. diff {rel.max():.2e}")
    assert rel.max() <= FREQ_RTOL, (f_fx, f_cx)


# -- a static load case ---------------------------------------------------------------------
@needs_ccx
@pytest.mark.slow
def test_static_displacement_and_stress_agree_with_calculix(tmp_path):
    """bar.msh (straight P2) clamped at its root face, a force (0, 200, −1000) N spread
    over the tip face by fxcb's consistent surface weights; fxcb's full-FE solution
    K_ff u_f = f_f (fxcb's assembled K, direct solve) against ccx ``*STATIC`` on the
    same mesh and loads.

    * displacements at every tip node: ≤ 1e-6 of max |u| (the same exact stiffness in
      both codes on straight cells; ccx prints 7 digits);
    * element stress: the mean of ccx's 4 integration-point stresses is the exact cell
      mean of the cell's linear σ(u_h), i.e. σ(u_h) at the centroid, which DOLFINx
      evaluates from fxcb's u: ≤ 1e-6 of max |σ| (7 digits; the print's absolute
      resolution on the small components);
    * nodal stress: fxcb's recovery (L2 projection onto P2) and ccx's (extrapolation of
      the integration points to the corners, averaged over the cells at a node) are
      different recoveries of the same field; at the top fibre mid-span node they
      differ by the recovery error of this coarse mesh (8 mm cells, 12 mm high):
      ≤ 1 % of σ_xx there (measured 0.43 %).
    """
    import scipy.sparse.linalg as spla
    import ufl
    from dolfinx import fem

    from fxcb.assemble.matrices import petsc_to_scipy
    from fxcb.assemble.stress import recover
    from fxcb.assemble.surfaces import surface_weights

    spec, clamp, asm = _assemble("bar_msh")
    mat = _elastic(spec)
    space = asm.operators.space
    md = asm.mesh_data
    root, tip = _nodes_of(asm, "root"), _nodes_of(asm, "tip")
    w = surface_weights(space, md.facet_tags, md.groups["tip"][1], tip)
    force = np.array([0.0, 200.0, -1000.0])
    k = petsc_to_scipy(asm.operators.stiffness)
    n_nodes = k.shape[0] // 3
    f = np.zeros((n_nodes, 3))
    f[tip] = w[:, None] * force
    fixed = (root[:, None] * 3 + np.arange(3)).ravel()
    free = np.setdiff1d(np.arange(3 * n_nodes), fixed)
    u = np.zeros(3 * n_nodes)
    u[free] = spla.spsolve(k[free][:, free].tocsc(), f.ravel()[free])
    n_cells = space.mesh.topology.index_map(3).size_local
    mesh = cx.mesh_from_space(space, {"root": root})
    step = cx.Static(("root",), tip, w[:, None] * force, print_nodes=tip,
                     print_elements=np.arange(n_cells), nodal_stress=True)
    res = cx.run(mesh, mat, step, timeout=300, workdir=tmp_path)

    u_tip = u.reshape(-1, 3)[tip]
    du = np.abs(res.displacements - u_tip).max() / np.abs(u_tip).max()

    uh = fem.Function(space)
    uh.x.array[:] = u
    e, nu = mat.youngs_modulus, mat.poissons_ratio
    lam, mu = e * nu / ((1 + nu) * (1 - 2 * nu)), e / (2 * (1 + nu))
    eps = ufl.sym(ufl.grad(uh))
    sig = lam * ufl.tr(eps) * ufl.Identity(3) + 2 * mu * eps
    expr = fem.Expression(sig, np.array([[0.25, 0.25, 0.25]]))
    s9 = expr.eval(np.arange(n_cells, dtype=np.int32)).reshape(n_cells, 3, 3)
    voigt = np.stack([s9[:, 0, 0], s9[:, 1, 1], s9[:, 2, 2], s9[:, 1, 2], s9[:, 0, 2],
                      s9[:, 0, 1]], axis=1)
    ds = np.abs(res.element_stress.mean(axis=1) - voigt).max() / np.abs(voigt).max()

    from fxcb.assemble.elasticity import Material

    rec = recover(space, Material(e, nu, mat.density), u[:, None], strain=False)
    fx_nodal = np.asarray(rec.stress)[:, :, 0]
    xyz = space.tabulate_dof_coordinates()
    lo, hi = xyz.min(axis=0), xyz.max(axis=0)
    probe = np.argmin(np.linalg.norm(xyz - [(lo[0] + hi[0]) / 2, 0.0, hi[2]], axis=1))
    s_fx, s_cx = fx_nodal[probe, 0], res.node_stress[probe, 0]  # type: ignore[index]  # set in this case; None fails the test
    dn = abs(s_cx - s_fx) / abs(s_fx)
    print(f"static: u {du:.1e}, element stress {ds:.1e}, nodal sigma_xx at {xyz[probe]} "
          f"{s_fx:.4e} vs {s_cx:.4e} ({dn:.1e})")
    assert du <= 1e-6
    assert ds <= 1e-6
    assert dn <= 1e-2


@needs_ccx
@pytest.mark.slow
def test_rigid_interface_load_agrees_with_calculix_rigid_body(tmp_path):
    """bar.msh, root clamped, the tip face tied rigidly to its interface node (fxcb
    ``coupling = "rigid"``: u = T q̂ with the surface following the node's rigid motion)
    and loaded there by F = (0, 200, −1000) N and M = (5, 0, 0) N·m; fxcb's coupled full
    FE solution K̂ q̂ = f̂ (K̂ = Tᵀ K T, the root node's six DOFs fixed) against ccx with
    ``*RIGID BODY`` on the tip nodes (reference node at fxcb's interface node).

    The six tip motions agree to ≤ 1e-6 of the largest translation and of the largest
    rotation (measured 5.5e-8, 6.1e-8): the same mesh and exact stiffness on straight
    cells, ccx prints 7 digits, and a linear ``*STATIC`` step uses the rigid body
    linearised, as fxcb's T is (tip rotations here reach 0.03 rad, and yet they agree).
    """
    import scipy.sparse.linalg as spla

    from fxcb.assemble.matrices import petsc_to_scipy
    from fxcb.pipeline.component import assemble_component, couple_component
    from fxcb.spec import parse, with_overrides

    logging.disable(logging.INFO)
    path = EXAMPLES / "bar_msh.toml"
    spec = parse(with_overrides(tomllib.loads(path.read_text()),
                                {"interfaces.tip.coupling": "rigid",
                                 "interfaces.root.coupling": "rigid"}), source=str(path))
    from mpi4py import MPI

    asm = assemble_component(spec, MPI.COMM_WORLD)
    cpl = couple_component(asm, spec)
    coupling = cpl.coupling
    k_hat = petsc_to_scipy(cpl.k_hat)
    labels = [f"tip.{d}" for d in ("ux", "uy", "uz", "rx", "ry", "rz")]
    tip_idx = np.array([coupling.label_index(lab) for lab in labels])
    root_idx = np.array([coupling.label_index(lab.replace("tip", "root")) for lab in labels])
    load = np.array([0.0, 200.0, -1000.0, 5.0, 0.0, 0.0])
    f = np.zeros(k_hat.shape[0])
    f[tip_idx] = load
    free = np.setdiff1d(np.arange(k_hat.shape[0]), root_idx)
    q = np.zeros(k_hat.shape[0])
    q[free] = spla.spsolve(k_hat[free][:, free].tocsc(), f[free])
    q_tip = q[tip_idx]

    surf = {s.name: s for s in coupling.interfaces}
    position = tuple(float(c) for c in surf["tip"].position)
    mesh = cx.mesh_from_space(asm.operators.space, {"root": surf["root"].nodes,  # type: ignore[dict-item]  # an array-like, converted inside
                                                    "tip": surf["tip"].nodes})  # type: ignore[dict-item]  # an array-like, converted inside
    step = cx.Static(("root",), np.zeros(0, np.int64), np.zeros((0, 3)),
                     print_nodes=np.zeros(0, np.int64),
                     rigid=(cx.Rigid("tip", position, (0.0, 200.0, -1000.0), (5.0, 0.0, 0.0)),))  # type: ignore[arg-type]  # three coordinates
    res = cx.run(mesh, _elastic(spec), step, timeout=300, workdir=tmp_path)
    got = res.rigid_motion[0]
    du = np.abs(got[:3] - q_tip[:3]).max() / np.abs(q_tip[:3]).max()
    dr = np.abs(got[3:] - q_tip[3:]).max() / np.abs(q_tip[3:]).max()
    print(f"rigid tip: fxcb {q_tip}, ccx {got}; translations {du:.1e}, rotations {dr:.1e}")
    assert du <= 1e-6 and dr <= 1e-6
