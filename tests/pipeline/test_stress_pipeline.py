"""Stress shapes and static completeness through the pipeline and the model file.

References: the static response of the full FE model, solved here independently with
scipy (spsolve on the coupled stiffness K̂ with the reference conditions as supports),
gives the full compliance fᵀx and, through the displacement space, the direct FE
stress of the static load case; a basis with residual vectors spans x, so the modal
stress Σ q_j σ_j of the reduced static solution q = (ΨᵀK̂Ψ)⁻¹Ψᵀf must equal it to
1e-8 relative (issue 12: both sides are direct solves, ~1e-12 apart in round-off).
The Galerkin property (C̄ ≤ C) holds for any basis; with residual vectors C̄ = C to
5e-9: measured 0.3–2.2e-9 below 1 whatever solves the fixed-interface modes (SLEPc
Krylov–Schur at tolerance 1e-12: 1.3e-9; the block solver at widths 6–12: 0.8–2.2e-9),
so the deviation comes from the static solves and projections, not from how far the
modes are converged.  tests/data/model_v1.h5 was written by the
version-1 writer (fxcb before stress shapes) from extended_rod2d at mesh.size = 6e-3,
4 modes; tests/data/model_v2.h5 by the version-2 writer (stress shapes, no strain
shapes or surface groups) from the same spec with output.stress = true and
reduction.residual_vectors = false: both must still load.

Strain shapes: the reference of ε = C⁻¹σ is the inverse of the isotropic stiffness
(σ = λ tr ε I + 2 μ ε, a 6 × 6 matrix inverted numerically, plane stress as
σ_zz = σ_xz = σ_yz = 0), to round-off; the direct FE strain of a static case is an
independent DOLFINx L2 projection of ε(u) (and of the plane-stress
ε_zz = −ν/(1−ν)(ε_xx + ε_yy)), to 1e-8 as for the stress.  Surface groups: the nodes
on a straight edge of the rod (x = 0, x = L, the cut x = 2L/3), from the geometry.
"""
from __future__ import annotations

import json
import subprocess
import sys
import tomllib

import numpy as np
import pytest
from paths import ROOT

pytest.importorskip("dolfinx")
h5py = pytest.importorskip("h5py")

import scipy.sparse as sp  # noqa: E402
import scipy.sparse.linalg as spla  # noqa: E402

from fxcb import modelio  # noqa: E402
from fxcb import spec as S  # noqa: E402
from fxcb.durability.stress import combine  # noqa: E402
from fxcb.pipeline.completeness import _unit_loads  # noqa: E402
from fxcb.pipeline.component import build_component, material_of, to_body  # noqa: E402

EXAMPLES = ROOT / "examples"
SMALL = {"mesh.size": 2.75e-3, "reduction.modes": 4, "output.stress": True}


def _spec(**extra):
    data = tomllib.loads((EXAMPLES / "extended_rod2d.toml").read_text())
    return S.parse(S.with_overrides(data, {**SMALL, **extra}))


@pytest.fixture(scope="module")
def with_rv():
    return build_component(_spec())


@pytest.fixture(scope="module")
def without_rv():
    return build_component(_spec(**{"reduction.residual_vectors": False}))


def _scipy(a):
    ai, aj, av = a.getValuesCSR()
    n = a.getSize()[0]
    return sp.csr_matrix((av, aj, ai), shape=(n, n))


def _static(cm):
    """(F, X): the completeness loads and their static responses, solved with scipy."""
    coupled = cm.coupled
    f, labels, _ = _unit_loads(coupled, cm.spec, coupled.k_hat.getComm().tompi4py())
    k = _scipy(coupled.k_hat)
    free = np.setdiff1d(np.arange(k.shape[0]), np.asarray(coupled.reference.fixed))
    x = np.zeros_like(f)
    x[free] = spla.spsolve(sp.csc_matrix(k[free][:, free]), f[free])
    return f, x, labels, k


@pytest.mark.slow
def test_residual_vectors_make_the_basis_statically_complete(with_rv, without_rv):
    c0, c1 = without_rv.completeness, with_rv.completeness
    assert c0.labels == c1.labels
    assert c0.labels[:3] == ("O.rz", "A.ux", "A.rz")             # free interface DOFs
    assert c0.labels[3:7] == ("point0.ux", "point0.uy", "point1.ux", "point1.uy")
    assert c0.labels[7:] == ("inertia.ux", "inertia.uy", "inertia.rz")   # 2D rigid fields
    assert np.all(c0.ratio <= 1 + 1e-9)                          # Galerkin: never softer
    assert c0.ratio.min() < 0.99                                 # 4 modes are incomplete
    assert c1.residual_vectors > 0 and c0.residual_vectors == 0
    np.testing.assert_allclose(c1.ratio, 1.0, rtol=5e-9)         # see the docstring
    np.testing.assert_allclose(c1.ratio_before, c0.ratio, rtol=1e-9)
    assert with_rv.reduced.size == 4 + c1.residual_vectors
    assert [ch.stage for ch in with_rv.reduced.checks][-1] == "residual-augmented"


@pytest.mark.slow
def test_full_compliance_matches_an_independent_static_solve(with_rv):
    f, x, _, _ = _static(with_rv)
    np.testing.assert_allclose(with_rv.completeness.full, np.einsum("ij,ij->j", f, x),
                               rtol=1e-9)


@pytest.mark.slow
def test_improved_cb_2_completeness_reuses_the_reductions_factorisation(monkeypatch):
    # improved-cb-2 reduces K̂ with the constrained DOFs in neither set; the static
    # responses then come from its K_ii factorisation by condensation (no second
    # factorisation), and equal the independent scipy solve (as above, 1e-9)
    import fxcb.pipeline.completeness as C

    calls = []
    orig = C._condensed_solve
    monkeypatch.setattr(C, "_condensed_solve", lambda *a: calls.append(1) or orig(*a))  # type: ignore[func-returns-value]  # a side effect inside a lambda
    cm = build_component(_spec())
    assert len(calls) == 2                      # the solve and one refinement step
    f, x, _, _ = _static(cm)
    np.testing.assert_allclose(cm.completeness.full, np.einsum("ij,ij->j", f, x), rtol=1e-9)


@pytest.mark.slow
def test_completeness_solves_before_the_sturm_count_factorises(monkeypatch):
    # the condensation solves run while the reduction's K_ii factor lives, before the
    # Sturm count's LDLᵀ: the two factors never coexist (memory: the peak of
    # `fxcb reduce` was that coexistence); the completeness stage factorises nothing;
    # its compliances equal the independent scipy solve (as above, 1e-9)
    import fxcb.pipeline.completeness as C
    from fxcb.la_petsc import FACTORISATIONS
    from fxcb.reduce.petsc import PetscBackend

    order: list[str] = []
    cond, inertia = C._condensed_solve, PetscBackend._inertia
    monkeypatch.setattr(C, "_condensed_solve",
                        lambda *a: order.append("condense") or cond(*a))  # type: ignore[func-returns-value]  # a side effect inside a lambda
    monkeypatch.setattr(PetscBackend, "_inertia",
                        lambda self, a: order.append("sturm") or inertia(self, a))  # type: ignore[func-returns-value]  # a side effect inside a lambda
    seen: dict[str, int] = {}
    complete = C.complete_component

    def counted(*a, **kw):
        before = dict(FACTORISATIONS)
        out = complete(*a, **kw)
        seen.update({k: v - before.get(k, 0) for k, v in FACTORISATIONS.items()})
        return out

    monkeypatch.setattr("fxcb.pipeline.component.complete_component", counted)
    cm = build_component(_spec())
    assert order[:2] == ["condense", "condense"] and "sturm" in order[2:], order
    assert not any(seen.values()), f"the completeness stage factorised: {seen}"
    f, x, _, _ = _static(cm)
    np.testing.assert_allclose(cm.completeness.full, np.einsum("ij,ij->j", f, x), rtol=1e-9)


def test_modal_stress_of_a_static_case_equals_the_direct_fe_stress(with_rv):
    from fxcb.assemble.stress import recover
    from fxcb.la_petsc import matmul

    f, x, labels, k = _static(with_rv)
    j = labels.index("point1.uy")                  # free-end transverse point load
    psi = with_rv.reduced.transform
    q = np.linalg.solve(psi.T @ (k @ psi), psi.T @ f[:, j])
    direct = recover(with_rv.space, material_of(with_rv.spec),
                     matmul(with_rv.coupled.t_mat, x[:, [j]]), strain=False).stress[:, :, 0]
    modal = combine(with_rv.stress_shapes, q)
    scale = np.abs(direct).max()
    assert np.abs(modal - direct).max() <= 1e-8 * scale


def test_stored_stress_shapes_follow_the_node_order_and_signs(with_rv, tmp_path):
    body = to_body(with_rv)
    assert body.schema_version == modelio.SCHEMA_VERSION == 4
    assert body.stress_components == ("xx", "yy", "xy")
    n = body.node_coordinates.shape[0]
    assert body.stress_shapes.shape == (n, 3, with_rv.reduced.size)
    # The same node found by its coordinates, in the process-local and stored orders;
    # the stored stress of q equals the local one of the stored modes' sign convention.
    xyz = with_rv.space.tabulate_dof_coordinates()[:, :2]
    q = np.linspace(1.0, -2.0, with_rv.reduced.size)
    sign = np.sign(np.einsum("ijk,ijk->k", body.node_basis[:5],
                             with_rv.full_modes.reshape(-1, 2, q.size)[
                                 [int(np.argmin(np.linalg.norm(xyz - p, axis=1)))
                                  for p in body.node_coordinates[:5]]]))
    for i in (0, n // 2, n - 1):
        local = int(np.argmin(np.linalg.norm(xyz - body.node_coordinates[i], axis=1)))
        np.testing.assert_allclose(body.stress(q * sign)[i],
                                   combine(with_rv.stress_shapes[[local]], q)[0],
                                   rtol=1e-12, atol=1e-12 * np.abs(body.stress_shapes).max())
    path = modelio.write(body, tmp_path / "m.h5")
    back = modelio.load(path)
    assert back.equals(body)
    with h5py.File(path) as fh:
        ds = fh["stress/shapes"]
        assert ds.attrs["unit"].startswith("Pa")
        assert ds.attrs["components"] == "xx,yy,xy"
        assert "node_coordinates" in ds.attrs["layout"]
        assert fh["static_completeness"].attrs["residual_vectors"] > 0
    np.testing.assert_allclose(back.static_completeness.ratio, 1.0, rtol=5e-9)


def test_xdmf_holds_a_tensor_and_von_mises_per_mode(with_rv, tmp_path):
    from fxcb.modelio.xdmf import write_modes

    body = to_body(with_rv)
    xdmf = write_modes(body, tmp_path / "m_modes.xdmf")
    text = xdmf.read_text()
    r = with_rv.reduced.size
    assert text.count('Name="stress" AttributeType="Tensor"') == r
    assert text.count('Name="von_mises"') == r
    assert text.count('Name="strain" AttributeType="Tensor"') == r
    with h5py.File(xdmf.with_suffix(".h5")) as fh:
        t = fh["stress_000"][()]
        assert t.shape == (body.node_coordinates.shape[0], 9)
        np.testing.assert_array_equal(t[:, 1], t[:, 3])          # symmetric
        np.testing.assert_array_equal(t[:, 1], body.stress_shapes[:, 2, 0])
        e = fh[f"strain_{r - 1:03d}"][()]                       # row-major 3 × 3
        for k, c in enumerate((0, 4, 8, 1)):                     # xx, yy, zz, xy
            np.testing.assert_array_equal(e[:, c], body.strain_shapes[:, k, r - 1])
        np.testing.assert_array_equal(e[:, 1], e[:, 3])
        assert not np.any(e[:, [2, 5, 6, 7]])                    # plane: no xz, yz


def _hooke_inverse(e_mod, nu):
    """The isotropic compliance as the numerical inverse of the stiffness, tensor-
    component Voigt order xx, yy, zz, yz, xz, xy (σ_ij = 2 μ ε_ij off the diagonal)."""
    lam, mu = e_mod * nu / ((1 + nu) * (1 - 2 * nu)), e_mod / (2 * (1 + nu))
    c = 2 * mu * np.eye(6)
    c[:3, :3] += lam
    return np.linalg.inv(c)


def _material():
    m = tomllib.loads((EXAMPLES / "extended_rod2d.toml").read_text())["material"]
    return m["youngs_modulus"], m["poissons_ratio"]


def _stored_index_and_sign(cm, body):
    """Stored node of each owned node (by coordinates) and the stored modes' signs."""
    from scipy.spatial import cKDTree

    xyz = cm.space.tabulate_dof_coordinates()[:cm.space.dofmap.index_map.size_local, :2]
    dist, idx = cKDTree(body.node_coordinates).query(xyz)
    assert dist.max() <= 1e-9 * np.ptp(xyz, axis=0).max()
    r = cm.reduced.size
    sign = np.sign(np.einsum("ijk,ijk->k", body.node_basis[idx],
                             cm.full_modes.reshape(-1, 2, r)))
    assert np.all(sign != 0)
    return idx, sign


def test_stored_strain_is_the_isotropic_compliance_of_the_stored_stress(with_rv, tmp_path):
    body = modelio.load(modelio.write(to_body(with_rv), tmp_path / "m.h5"))
    assert body.strain_components == ("xx", "yy", "zz", "xy")
    e_mod, nu = _material()
    assert body.material == {"youngs_modulus": e_mod, "poissons_ratio": nu}
    n, r = body.node_coordinates.shape[0], with_rv.reduced.size
    assert body.strain_shapes.shape == (n, 4, r)
    s = body.stress_shapes                                  # (n, [xx, yy, xy], r)
    full = np.zeros((n, 6, r))
    full[:, [0, 1, 5]] = s                                  # plane stress: zz = yz = xz = 0
    ref = np.einsum("ab,nbr->nar", _hooke_inverse(e_mod, nu), full)[:, [0, 1, 2, 5]]
    scale = np.abs(ref).max()
    # round-off: ~1e-16 relative for a closed form against a 6 × 6 inverse
    assert np.abs(body.strain_shapes - ref).max() <= 1e-12 * scale
    q = np.linspace(0.5, -1.5, r)
    np.testing.assert_allclose(body.strain(q), np.einsum("ncr,r->nc", ref, q),
                               rtol=0, atol=1e-12 * scale * np.abs(q).sum())
    with h5py.File(tmp_path / "m.h5") as fh:
        ds = fh["strain/shapes"]
        assert ds.attrs["unit"] == "1 per unit generalized coordinate"
        assert ds.attrs["components"] == "xx,yy,zz,xy"
        assert "gamma_xy / 2" in ds.attrs["layout"]
        assert ds.attrs["youngs_modulus_unit"] == "Pa"


def test_stored_strain_of_a_static_case_equals_the_direct_fe_strain(with_rv):
    import ufl
    from dolfinx import fem
    from dolfinx.fem.petsc import LinearProblem

    from fxcb.la_petsc import matmul

    body = to_body(with_rv)
    idx, sign = _stored_index_and_sign(with_rv, body)
    f, x, labels, k = _static(with_rv)
    j = labels.index("point1.uy")                  # free-end transverse point load
    psi = with_rv.reduced.transform
    q = np.linalg.solve(psi.T @ (k @ psi), psi.T @ f[:, j])
    u = matmul(with_rv.coupled.t_mat, x[:, [j]])[:, 0]
    space = with_rv.space
    n_own = space.dofmap.index_map.size_local
    uh = fem.Function(space)
    uh.x.array[:n_own * 2] = u
    uh.x.scatter_forward()
    e_mod, nu = _material()
    eps = ufl.sym(ufl.grad(uh))
    field = ufl.as_vector([eps[0, 0], eps[1, 1], -nu / (1 - nu) * (eps[0, 0] + eps[1, 1]),
                           eps[0, 1]])
    qs = fem.VectorFunctionSpace(space.mesh, ("Lagrange", 2), dim=4)
    p, w = ufl.TrialFunction(qs), ufl.TestFunction(qs)
    sol = LinearProblem(ufl.inner(p, w) * ufl.dx, ufl.inner(field, w) * ufl.dx,
                        petsc_options={"ksp_type": "preonly", "pc_type": "lu",
                                       "pc_factor_mat_solver_type": "mumps"}).solve()
    direct = sol.x.array[:n_own * 4].reshape(n_own, 4)
    modal = body.strain(q * sign)[idx]
    assert np.abs(direct[:, 1]).max() > 0.1 * np.abs(direct).max()   # not a trivial field
    assert np.abs(modal - direct).max() <= 1e-8 * np.abs(direct).max()


def test_surface_groups_hold_the_nodes_of_each_edge(with_rv, tmp_path):
    body = modelio.load(modelio.write(to_body(with_rv), tmp_path / "m.h5"))
    x = body.node_coordinates[:, 0]
    length = 0.4572                                # geometry.length of extended_rod2d
    for name, x0 in (("end_x0", 0.0), ("x=0", 0.0), ("end_xL", length),
                     ("x=0.3048", 0.3048)):
        expected = np.flatnonzero(np.abs(x - x0) < 1e-9 * length)
        assert expected.size >= 3                  # P2: corners and a mid-side node
        np.testing.assert_array_equal(body.group_nodes(name), expected)
    with pytest.raises(KeyError, match="no surface group 'shank'.*end_x0"):
        body.group_nodes("shank")


def test_model_is_usable_without_dolfinx(with_rv, tmp_path):
    path = modelio.write(to_body(with_rv), tmp_path / "m.h5")
    code = ("import sys; sys.modules['dolfinx'] = None; sys.modules['petsc4py'] = None\n"
            "import numpy as np\nfrom fxcb import modelio\n"
            f"b = modelio.load({str(path)!r})\n"
            "q = np.ones(b.stiffness.shape[0])\n"
            "print(b.stress(q).shape, b.strain(q).shape, b.group_nodes('end_xL').size)")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr
    n = to_body(with_rv).node_coordinates.shape[0]
    assert run.stdout.split() == [f"({n},", "3)", f"({n},", "4)", "5"]


def test_version_2_files_still_load():
    body = modelio.load(ROOT / "tests" / "data" / "model_v2.h5")
    assert body.schema_version == 2
    assert body.stress_shapes is not None and body.stress_components == ("xx", "yy", "xy")
    assert body.strain_shapes is None and body.surface_groups == {}
    q = np.zeros(body.stiffness.shape[0])
    assert body.stress(q).shape == (body.node_coordinates.shape[0], 3)
    with pytest.raises(ValueError, match="no strain shapes"):
        body.strain(q)
    with pytest.raises(KeyError, match="schema version < 3"):
        body.group_nodes("end_x0")


def test_version_1_files_still_load():
    body = modelio.load(ROOT / "tests" / "data" / "model_v1.h5")
    assert body.schema_version == 1
    assert body.stress_shapes is None and body.static_completeness is None
    assert body.node_basis.shape[2] == 4
    with pytest.raises(ValueError, match="no stress shapes"):
        body.stress(np.zeros(4))


@pytest.mark.parametrize("key, value, match", [
    ("output.stress", "yes", r"output\.stress: expected a boolean"),
    ("reduction.residual_vectors", 1, r"reduction\.residual_vectors: expected a boolean"),
    ("output.stress_precision", "float16", r"output\.stress_precision: unknown"),
    ("output.stress_precision", 32, r"output\.stress_precision: expected a string"),
])
def test_bad_keys_are_named(key, value, match):
    data = tomllib.loads((EXAMPLES / "extended_rod2d.toml").read_text())
    with pytest.raises(S.SpecError, match=match):
        S.parse(S.with_overrides(data, {key: value}))


def test_residual_vectors_default_follows_stress_output():
    assert _spec().residual_vectors is True
    assert _spec(**{"output.stress": False}).residual_vectors is False
    assert _spec(**{"output.stress": False, "reduction.residual_vectors": True}).residual_vectors


@pytest.mark.parametrize("method, match", [
    ("improved-cb-1", "keeps physical boundary coordinates"),
    ("cb", "free-free basis"),
])
def test_residual_vectors_refused_where_they_cannot_apply(method, match):
    with pytest.raises(ValueError, match=rf"reduction\.residual_vectors: .*{match}"):
        build_component(_spec(**{"reduction.method": method, "reduction.residual_vectors": True}))


@pytest.mark.slow
def test_reduce_json_reports_completeness_and_warns(tmp_path):
    text = (EXAMPLES / "extended_rod2d.toml").read_text()
    for old, new in (("size = 1.4e-3", "size = 2.75e-3"), ("modes = 12 ", "modes = 2 "),
                     ('file = "results/extended_rod2d.h5"', f'file = "{tmp_path / "r.h5"}"'),
                     ("xdmf = true", "xdmf = false")):
        assert old in text
        text = text.replace(old, new)
    spec = tmp_path / "rod.toml"
    spec.write_text(text)
    run = subprocess.run([sys.executable, "-m", "fxcb", "reduce", str(spec), "--json"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    comp = out["static_completeness"]
    assert comp["residual_vectors"] == 0 and out["stress_shapes"] is None
    worst = 1 - min(comp["ratio"])
    assert worst > 0.01                       # 2 modes: far from statically complete
    warnings = [ln for ln in run.stderr.splitlines() if ln.startswith("fxcb: warning: static")]
    assert len(warnings) == 1 and "residual_vectors = true" in warnings[0]
    assert modelio.load(tmp_path / "r.h5").static_completeness is not None


@pytest.mark.mpi
@pytest.mark.slow
def test_stress_shapes_and_completeness_under_mpirun_match_serial(tmp_path):
    """`mpirun -n 2 fxcb reduce` with output.stress writes the serial stress shapes (same
    partition-independent node order, same mode signs) and the serial compliances;
    1e-6 relative as for the mode shapes of tests/reduce/test_mpi.py (different MUMPS
    orderings and Krylov–Schur runs: the modes agree to ~1e-8)."""
    from mpirun import _spec_copy, mpirun

    spec = _spec_copy(tmp_path, "extended_rod2d.toml", 2.75e-3)
    spec.write_text(spec.read_text().replace("xdmf = true", "xdmf = true\nstress = true"))
    serial, parallel = tmp_path / "serial.h5", tmp_path / "mpi.h5"
    r = subprocess.run([sys.executable, "-m", "fxcb", "reduce", str(spec), "--out", str(serial),
                        "--json", "--no-xdmf"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    mpirun(2, ROOT / "fxcb" / "__main__.py", "reduce", str(spec), "--out", str(parallel),
           "--json", "--no-xdmf")
    a, b = modelio.load(serial), modelio.load(parallel)
    assert b.provenance["processes"] == 2 and a.stress_shapes is not None
    assert a.static_completeness.residual_vectors == b.static_completeness.residual_vectors > 0
    # serial and 2 ranks factorise K̂ in different orders: their static responses agree
    # to ~ε κ(K̂_ff) (κ ~ 1e8 here, 1.3e-9 measured), not to the 1e-9 of one solve
    np.testing.assert_allclose(b.static_completeness.full, a.static_completeness.full, rtol=1e-7)
    np.testing.assert_allclose(b.static_completeness.ratio, 1.0, rtol=1e-7)
    scale = np.abs(a.stress_shapes).max(axis=(0, 1))
    np.testing.assert_allclose(b.stress_shapes / scale, a.stress_shapes / scale, rtol=0,
                               atol=1e-6)
    scale = np.abs(a.strain_shapes).max(axis=(0, 1))  # type: ignore[arg-type]  # set in this case; None fails the test
    np.testing.assert_allclose(b.strain_shapes / scale, a.strain_shapes / scale, rtol=0,
                               atol=1e-6)
    assert a.surface_groups.keys() == b.surface_groups.keys() and a.surface_groups
    for name, nodes in a.surface_groups.items():          # partition-independent order
        np.testing.assert_array_equal(b.surface_groups[name], nodes)


def test_stress_precision_defaults_to_float64():
    assert _spec().output.stress_precision == "float64"


@pytest.mark.slow
def test_float32_stress_shapes_are_the_float64_ones_rounded(with_rv, tmp_path):
    """output.stress_precision = "float32" stores the stress and strain shapes as
    float32: each entry is the float64 shape of the same reduction rounded to nearest,
    so |s32 − s64| ≤ 2⁻²⁴ |s64| entry by entry (the IEEE bound for normal numbers;
    subnormals are met by an absolute 1e-38 of the largest entry); the file is smaller
    and the recovered stress σ(q) agrees to 2⁻²⁴ · Σ|q_j σ_j| (ℓ1 bound of the rounding)."""
    from dataclasses import replace

    from fxcb.pipeline.component import to_body as gather

    out32 = replace(with_rv.spec.output, stress_precision="float32")
    b64 = gather(with_rv)
    b32 = gather(replace(with_rv, spec=replace(with_rv.spec, output=out32)))
    p64 = modelio.write(b64, tmp_path / "m64.h5")
    p32 = modelio.write(b32, tmp_path / "m32.h5")
    with h5py.File(p32, "r") as f:
        assert f["stress/shapes"].dtype == np.float32
        assert f["strain/shapes"].dtype == np.float32
    with h5py.File(p64, "r") as f:
        assert f["stress/shapes"].dtype == np.float64
    l32, l64 = modelio.load(p32), modelio.load(p64)
    for a, b in ((l32.stress_shapes, l64.stress_shapes), (l32.strain_shapes, l64.strain_shapes)):
        err = np.abs(a.astype(float) - b)
        assert np.all(err <= 2.0**-24 * np.abs(b) + 1e-38 * np.abs(b).max())  # type: ignore[arg-type]  # set in this case; None fails the test
    assert p32.stat().st_size < p64.stat().st_size
    q = np.random.default_rng(0).standard_normal(b64.stiffness.shape[0])
    bound = 2.0**-24 * np.abs(l64.stress_shapes * q).sum(axis=2)
    assert np.all(np.abs(l32.stress(q) - l64.stress(q)) <= 1.01 * bound + 1e-300)
