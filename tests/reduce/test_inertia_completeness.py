"""Inertia residual vectors: the reduced static response to a rigid-body acceleration
field equals the full FE one.

Reference: the direct static FE solve of the same load, K̂_ff x = f with
f = Tᵀ M r (r: the rigid-body acceleration field; T, K̂ the coupled operators), solved
here independently with scipy (spsolve on K̂ with the reference conditions as
supports), its stress recovered with fxcb's L2 projection
(:func:`fxcb.assemble.stress.recover`).  The reduced side is the Galerkin solution
q = (ΨᵀK̂Ψ)⁻¹Ψᵀf, stress Σ q_j σ_j of the stored stress shapes.  With the inertia
residual vectors the basis spans x, so both sides are direct solves of the same
system and agree to round-off: the tolerance 1e-8 relative to the largest stress of
the section is that of tests/pipeline/test_stress_pipeline.py (measured 1e-12 … 5e-11 here).
The issue's requirement (0.5 %) is far looser; without the inertia residual vectors
the default conrod was 1.3 % off under a transverse acceleration (4.0 % over the whole
body), so these tests fail on a basis that only covers the point loads.

"Mid-shank": the nodes with |x − c/2| < 3 mm (c the centre distance: 0.15 m, the
I-section part 0.14 m), the
largest |σ_xx| there (the bending stress of the shank under a transverse
acceleration, the axial stress under an axial one).
"""
from __future__ import annotations

import tomllib

import numpy as np
import pytest
from paths import ROOT

pytest.importorskip("dolfinx")

import scipy.sparse as sp  # noqa: E402
import scipy.sparse.linalg as spla  # noqa: E402

from fxcb import spec as S  # noqa: E402
from fxcb.durability.stress import combine  # noqa: E402
from fxcb.pipeline.completeness import inertia_fields, reference_point  # noqa: E402
from fxcb.pipeline.component import build_component, material_of  # noqa: E402

EXAMPLES = ROOT / "examples"
COARSE = {"mesh.size": 6e-3, "output.stress": True, "output.xdmf": False}


def _scipy(a):
    ai, aj, av = a.getValuesCSR()
    n, m = a.getSize()
    return sp.csr_matrix((av, aj, ai), shape=(n, m))


def _spec(name, **extra):
    path = EXAMPLES / name
    data = tomllib.loads(path.read_text())
    return S.parse(S.with_overrides(data, {**COARSE, **extra}), source=str(path))


def _inertia_case(cm):
    """(F̂, X, labels): the rigid-body acceleration loads F̂ = Tᵀ M R built here from
    the node coordinates (translations, then rotations about the reference point),
    and their static responses solved with scipy."""
    from fxcb.la_petsc import matmul_transpose

    coupled = cm.coupled
    space = cm.space
    gdim = cm.gdim
    n_own = space.dofmap.index_map.size_local
    xyz = space.tabulate_dof_coordinates()[:n_own, :gdim]
    c = reference_point(coupled)
    fields = []
    for d in range(gdim):                          # a + α × (x − c), unit components
        e = np.zeros((n_own, gdim))
        e[:, d] = 1.0
        fields.append(e.reshape(-1))
    rel = xyz - c
    rots = ([np.cross(np.eye(3)[a], rel) for a in range(3)] if gdim == 3
            else [np.column_stack([-rel[:, 1], rel[:, 0]])])
    fields += [r.reshape(-1) for r in rots]
    m_full = _scipy(coupled.assembled.operators.mass)
    f = matmul_transpose(coupled.t_mat, m_full @ np.column_stack(fields))
    k = _scipy(coupled.k_hat)
    free = np.setdiff1d(np.arange(k.shape[0]), np.asarray(coupled.reference.fixed))
    x = np.zeros_like(f)
    x[free] = spla.splu(sp.csc_matrix(k[free][:, free])).solve(f[free])
    return f, x, k


def _mid_shank_errors(cm, centre_distance=0.15):
    """Per load: (relative error of the largest mid-shank |σ_xx|, largest error over
    the section relative to its largest stress)."""
    from fxcb.assemble.stress import recover
    from fxcb.la_petsc import matmul

    f, x, k = _inertia_case(cm)
    direct = recover(cm.space, material_of(cm.spec), matmul(cm.coupled.t_mat, x),
                     strain=False).stress
    psi = cm.reduced.transform
    q = np.linalg.solve(psi.T @ (k @ psi), psi.T @ f)
    xyz = cm.space.tabulate_dof_coordinates()[:direct.shape[0], :cm.gdim]
    slab = np.abs(xyz[:, 0] - 0.5 * centre_distance) < 3e-3
    assert slab.sum() > 10
    out = []
    for j in range(f.shape[1]):
        modal = combine(cm.stress_shapes, q[:, j])
        d, m = direct[slab, 0, j], modal[slab, 0]
        i = int(np.argmax(np.abs(d)))
        out.append((abs(m[i] - d[i]) / abs(d[i]), np.abs(m - d).max() / np.abs(d).max()))
    return np.array(out)


@pytest.fixture(scope="module")
def conrod():
    return build_component(_spec("conrod3d.toml"))


@pytest.mark.slow
def test_default_conrod_mid_shank_stress_under_acceleration_equals_direct_fe(conrod):
    labels = conrod.completeness.labels
    assert labels[-6:] == ("inertia.ux", "inertia.uy", "inertia.uz",
                           "inertia.rx", "inertia.ry", "inertia.rz")
    err = _mid_shank_errors(conrod)
    assert err.shape == (6, 2)
    assert err.max() <= 1e-8, err                  # round-off (docstring); issue: 0.5 %


@pytest.mark.slow
def test_part_with_pockets_mid_shank_stress_under_acceleration_equals_direct_fe():
    cm = build_component(_spec("isection_conrod.toml"))
    err = _mid_shank_errors(cm, centre_distance=0.14)     # the .geo's default
    assert err.max() <= 1e-8, err


@pytest.mark.slow
def test_completeness_report_covers_the_inertia_loads(conrod):
    """The reported full compliance of each inertia load is fᵀx of the independent
    solve (1e-9, as in tests/pipeline/test_stress_pipeline.py); with residual vectors the
    reduced one equals it (5e-9, ibid.); without, the 12 modes alone miss part of
    the inertia response (the compliance ratio falls below 1, never above:
    Galerkin)."""
    f, x, _ = _inertia_case(conrod)
    comp = conrod.completeness
    idx = [comp.labels.index(lab) for lab in comp.labels if lab.startswith("inertia.")]
    np.testing.assert_allclose(comp.full[idx], np.einsum("ij,ij->j", f, x), rtol=1e-9)
    np.testing.assert_allclose(comp.ratio[idx], 1.0, rtol=5e-9)
    before = comp.ratio_before[idx]
    assert np.all(before <= 1 + 1e-9) and before.min() < 1 - 1e-4


def test_inertia_fields_are_rigid_motions_and_centrifugal_states():
    """Closed forms: the translation fields are unit vectors, the rotation fields
    e_a × (x − c) vanish at c and are orthogonal to x − c; the centrifugal fields
    are E_ab x (E_aa = e_a e_aᵀ, E_ab = e_a e_bᵀ + e_b e_aᵀ)."""
    rng = np.random.default_rng(1)
    xyz = rng.normal(size=(7, 3))
    c = np.array([0.3, -0.2, 0.1])
    fields, labels = inertia_fields(np.vstack([xyz, c]), c, centrifugal=True)
    assert labels == ("inertia.ux", "inertia.uy", "inertia.uz", "inertia.rx", "inertia.ry",
                      "inertia.rz", "centrifugal.xx", "centrifugal.xy", "centrifugal.xz",
                      "centrifugal.yy", "centrifugal.yz", "centrifugal.zz")
    np.testing.assert_array_equal(fields[:, :, :3], np.broadcast_to(np.eye(3), (8, 3, 3)))
    np.testing.assert_allclose(fields[-1, :, 3:6], 0.0, atol=1e-15)       # at the centre
    rel = np.vstack([xyz, c]) - c
    np.testing.assert_allclose(np.einsum("nd,ndk->nk", rel, fields[:, :, 3:6]), 0.0,
                               atol=1e-14)
    x0 = xyz[0]
    np.testing.assert_allclose(fields[0, :, 7], [x0[1], x0[0], 0.0])      # xy
    np.testing.assert_allclose(fields[0, :, 6], [x0[0], 0.0, 0.0])        # xx
    f2, l2 = inertia_fields(xyz[:, :2], c[:2], centrifugal=False)
    assert l2 == ("inertia.ux", "inertia.uy", "inertia.rz") and f2.shape == (7, 2, 3)
    np.testing.assert_allclose(f2[:, :, 2], np.column_stack([-(xyz[:, 1] - c[1]),
                                                             xyz[:, 0] - c[0]]))


def test_inertia_loads_carry_the_mass_and_rotary_inertia():
    """Closed forms: the work of the load F̂_k = Tᵀ M r_k on the coupled rigid motion
    r̂_k (T r̂_k = r_k) is r_kᵀ M r_k: for a unit translation ∫ ρ dx = m = ρ L h t,
    for a unit rotation about the reference point (end O at the origin, the rod on
    0 ≤ x ≤ L, −h/2 ≤ y ≤ h/2) I_O = m (L²/3 + h²/12); extended_rod2d's numbers, to
    the quadrature's round-off (exact for these polynomials) and the facetted section
    (a rectangle: none)."""
    from mpi4py import MPI

    from fxcb.pipeline.completeness import inertia_loads
    from fxcb.pipeline.component import assemble_component, couple_component

    data = tomllib.loads((EXAMPLES / "extended_rod2d.toml").read_text())
    spec = S.parse(S.with_overrides(data, {"mesh.size": 5e-3, "reduction.modes": 2}))
    coupled = couple_component(assemble_component(spec, MPI.COMM_WORLD), spec)
    f, labels = inertia_loads(coupled, spec)
    assert labels == ("inertia.ux", "inertia.uy", "inertia.rz")
    np.testing.assert_allclose(reference_point(coupled), [0.0, 0.0], atol=1e-12)
    length, h, t = 0.4572, 5.499e-3, 5.759e-3
    mass = 7840.0 * length * h * t
    rigid = coupled.rigid                 # translations, then rz about the box centre
    centre = np.array([length / 2, 0.0])
    # rotation about O = rotation about the centre + the translation ω × (centre − O)
    rot_o = rigid[:, 2] + (-centre[1]) * rigid[:, 0] + centre[0] * rigid[:, 1]
    assert rigid[:, 0] @ f[:, 0] == pytest.approx(mass, rel=1e-10)
    assert rigid[:, 1] @ f[:, 1] == pytest.approx(mass, rel=1e-10)
    assert rot_o @ f[:, 2] == pytest.approx(mass * (length**2 / 3 + h**2 / 12), rel=1e-10)


def test_completeness_warning_names_an_inertia_load_below_99_percent():
    """The warning rule (fxcb reduce) applies to the inertia loads like to any other:
    a ratio C̄/C below 1 − COMPLIANCE_WARNING = 99 % at inertia.uy is named; at 99.5 %
    nothing is said."""
    from types import SimpleNamespace

    from fxcb.cli.reduce import completeness_warning
    from fxcb.reduce.residual import Completeness

    labels = ("big.rz", "inertia.ux", "inertia.uy")
    full = np.array([1.0, 2.0, 3.0])

    def cm(ratio_uy):
        comp = Completeness(labels=labels, full=full, reduced=full * [1.0, 1.0, ratio_uy],
                            before=full * [1.0, 1.0, ratio_uy], residual_vectors=0,
                            point_nodes=np.zeros((0, 3)))
        return SimpleNamespace(completeness=comp, reduced=SimpleNamespace(size=12),
                               spec=SimpleNamespace(output=SimpleNamespace(loads=None)))

    line = completeness_warning(cm(0.97))
    assert line is not None and "at inertia.uy" in line and "97.0%" in line
    assert completeness_warning(cm(0.995)) is None
