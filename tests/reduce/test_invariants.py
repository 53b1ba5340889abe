"""Invariant tier: orthonormality, residuals, constraint projections, backends."""
import numpy as np
import pytest
import scipy.sparse as sp

from fxcb import paper
from fxcb.beam1d import BeamSection, assemble, dof, node_dofs, paper_beam
from fxcb.constrain import Partition, fixed_dofs, linear_conditions, mean_axis
from fxcb.reduce import (
    EigenCheckError,
    Method,
    ScipyBackend,
    check_modes,
    improved_cb_1,
    normal_modes,
    reduce,
)


def _setup(beam):
    n = beam.section.dofs
    return beam.stiffness, beam.mass, paper.EXTENDED.partition(n), paper.EXTENDED.reference(n)


@pytest.mark.parametrize("method", list(Method))
@pytest.mark.parametrize("n_fixed", [3, 12])
def test_every_basis_is_m_orthonormal_and_k_diagonal(beam, method, n_fixed):
    k, m, part, ref = _setup(beam)
    model = reduce(k, m, method, partition=part, reference=ref, n_fixed=n_fixed,
                   n_modes=6 if method is Method.NORMAL_MODES else None)
    phi = model.modes
    lam = model.omega2
    scale = np.abs(lam).max()
    np.testing.assert_allclose(phi.T @ (m @ phi), np.eye(lam.size), atol=1e-10, rtol=0)
    kk = phi.T @ (k @ phi)
    assert np.abs(kk - np.diag(lam)).max() <= 1e-10 * scale
    # The reduced matrices are the Galerkin projections of K and M on the transform.
    t = model.transform
    assert np.abs(t.T @ (k @ t) - model.stiffness).max() <= 1e-10 * np.abs(model.stiffness).max()
    assert np.abs(t.T @ (m @ t) - model.mass).max() <= 1e-10 * np.abs(model.mass).max()
    assert np.all(np.isfinite(model.frequencies_hz))


@pytest.mark.parametrize("method", list(Method))
def test_the_method_rules_of_the_vocabulary_are_what_the_methods_do(beam, method):
    """fxcb.vocabulary.Method's properties, checked against the methods themselves:
    ``orthogonal`` ⇔ the transformation is M-orthonormal with K̄ = diag ω² (paper Eqs. 15,
    31, 43; cb and improved-cb-1 keep physical interface coordinates, Eqs. 24, 35);
    ``needs_nodal_reference`` ⇔ the method cannot run without reference conditions;
    ``uses_interfaces`` ⇔ it cannot run without a boundary partition."""
    k, m, part, ref = _setup(beam)
    n_modes = 6 if method is Method.NORMAL_MODES else None
    model = reduce(k, m, method, partition=part, reference=ref, n_fixed=12, n_modes=n_modes)
    eye = np.eye(model.size)
    m_orthonormal = np.abs(model.mass - eye).max() <= 1e-10
    k_diagonal = np.abs(model.stiffness - np.diag(np.diag(model.stiffness))).max() <= \
        1e-10 * np.abs(model.stiffness).max()
    assert method.orthogonal == (m_orthonormal and k_diagonal)
    needs_ref = False
    try:
        reduce(k, m, method, partition=part, reference=None, n_fixed=12, n_modes=n_modes)
    except ValueError as exc:
        needs_ref = "reference" in str(exc)
    assert method.needs_nodal_reference == needs_ref
    needs_part = False
    try:
        reduce(k, m, method, partition=None, reference=ref, n_fixed=12, n_modes=n_modes)
    except ValueError as exc:
        needs_part = "interfaces" in str(exc)
    assert method.uses_interfaces == needs_part


def test_a_method_given_by_name_becomes_the_enum():
    """ReductionSpec.method is the enum whatever a caller passes (a scene's override
    replaces it by name); an unknown name is an error naming reduction.method."""
    from dataclasses import replace

    from fxcb.spec import ReductionSpec

    assert replace(ReductionSpec(), method="cb").method is Method.CB  # type: ignore[arg-type]  # a method word: the spec converts it
    with pytest.raises(ValueError, match=r"^reduction\.method: 'cbx' is not one of"):
        ReductionSpec(method="cbx")  # type: ignore[arg-type]  # a method word: the spec converts it


def test_reference_conditions_hold_in_every_constrained_basis(beam):
    k, m, part, ref = _setup(beam)
    c = ref.matrix()
    for method in (Method.NORMAL_MODES, Method.IMPROVED_CB_1, Method.IMPROVED_CB_2):
        model = reduce(k, m, method, partition=part, reference=ref, n_fixed=6, n_modes=6)
        assert np.abs(c @ model.modes).max() == 0.0


def test_nodal_conditions_are_a_column_selection(beam):
    ref = paper.EXTENDED.reference(beam.section.dofs)
    b = ref.basis()
    assert b.is_selection and b.matrix.nnz == beam.section.dofs - 3
    assert set(b.removed) == {dof(1, "u"), dof(1, "v"), dof(9, "v")}


def test_linear_conditions_match_the_equivalent_selection(beam):
    """u1 = v1 = v9 = 0 written as general rows C (mixed, so no row is a plain
    selection) gives the same frequencies as the nodal selection."""
    k, m, _, ref = _setup(beam)
    n = beam.section.dofs
    rng = np.random.default_rng(1)
    sel = ref.matrix().toarray()
    mixed = rng.standard_normal((3, 3)) @ sel           # invertible mix of the rows
    lin = linear_conditions(mixed)
    b = lin.basis()
    assert np.abs(mixed @ b.matrix.toarray()).max() < 1e-12
    np.testing.assert_allclose(normal_modes(k, m, 6, lin).omega2,
                               normal_modes(k, m, 6, ref).omega2, rtol=1e-10)
    assert b.matrix.shape == (n, n - 3)


def test_coupling_conditions_are_not_a_selection(beam):
    n = beam.section.dofs
    c = np.zeros((1, n))
    c[0, dof(1, "v")], c[0, dof(13, "v")] = 1.0, -1.0   # v1 = v13
    b = linear_conditions(c, fixed=[dof(1, "u")]).basis()
    assert not b.is_selection and b.matrix.shape == (n, n - 2)
    full = linear_conditions(c, fixed=[dof(1, "u")]).matrix().toarray()
    assert np.abs(full @ b.matrix.toarray()).max() < 1e-14


def test_mean_axis_gives_the_free_free_elastic_modes(beam):
    k, m = beam.stiffness, beam.mass
    ma = mean_axis(m, beam.rigid_modes())
    constrained = normal_modes(k, m, 5, ma)
    free = normal_modes(k, m, 8)
    np.testing.assert_allclose(constrained.omega2, free.omega2[3:], rtol=1e-9)
    # Tisserand: the elastic modes carry no momentum relative to the frame.
    r = beam.rigid_modes()
    assert np.abs(r.T @ (m @ constrained.modes)).max() < 1e-10 * np.abs(r.T @ (m @ r)).max() ** 0.5


def test_dependent_conditions_are_rejected(beam):
    m = beam.mass
    r = beam.rigid_modes()
    with pytest.raises(ValueError, match="dependent"):
        mean_axis(m, np.hstack([r, r[:, :1]])).basis()


def test_method1_removes_zeroed_columns(beam):
    """The paper's B_CB^r = diag(0,0,1,1,0,1) zeroes three columns; they must be gone,
    leaving a positive definite reduced mass and finite frequencies."""
    k, m, part, ref = _setup(beam)
    model = improved_cb_1(k, m, part, 6, ref)
    assert model.transform.shape[1] == 3 + 6
    assert np.linalg.eigvalsh(model.mass).min() > 0
    assert model.coordinate_labels[:3] == ("theta1", "u9", "theta9")
    assert np.all(np.isfinite(model.frequencies_hz)) and model.frequencies_hz.min() > 0


def test_method1_rejects_interior_conditions(beam):
    k, m, part, _ = _setup(beam)
    ref = fixed_dofs(beam.section.dofs, [dof(1, "u"), dof(1, "v"), dof(13, "v")])
    with pytest.raises(ValueError, match="interior"):
        improved_cb_1(k, m, part, 4, ref)


def test_too_many_modes_is_a_clear_error(beam):
    k, m, part, ref = _setup(beam)
    with pytest.raises(ValueError, match="fixed_interface_modes"):
        reduce(k, m, "cb", partition=part, n_fixed=part.n_interior + 1)
    with pytest.raises(ValueError, match="reduction.modes"):
        normal_modes(k, m, 37, ref)
    with pytest.raises(ValueError, match="reduction.method"):
        reduce(k, m, "guyan", partition=part)


def test_verification_rejects_a_wrong_pair(beam):
    k, m, _, ref = _setup(beam)
    model = normal_modes(k, m, 4, ref)
    basis = ref.basis()
    k_r, m_r = basis.project(k), basis.project(m)
    good = model.modes[basis.kept]
    check_modes(k_r, m_r, good, model.omega2, "test")
    with pytest.raises(EigenCheckError, match="residual"):
        check_modes(k_r, m_r, good, model.omega2 * (1 + 1e-5), "test")
    skew = good.copy()
    skew[:, 1] += 1e-8 * good[:, 0]
    with pytest.raises(EigenCheckError, match="ΦᵀMΦ"):
        check_modes(k_r, m_r, skew, model.omega2, "test")
    with pytest.raises(EigenCheckError, match="negative"):
        check_modes(-k_r, m_r, good, -model.omega2, "test")


@pytest.mark.parametrize("elements", [60, 200])
@pytest.mark.parametrize("constrained", [True, False])
def test_sparse_shift_invert_matches_dense(elements, constrained):
    """ARPACK shift-invert (sparse path) against LAPACK (dense path), on a constrained
    problem and on a singular free-free one (automatic negative shift).

    Agreement is limited by the conditioning κ = λ_max/λ₁ of the pencil (≈ 1e10 at
    200 Hermite elements; worst case ε κ ≈ 2e-6, observed ≤ 1e-8): rtol 1e-7."""
    s = BeamSection(**{**paper_beam().__dict__, "elements": elements})
    b = assemble(s)
    ref = fixed_dofs(s.dofs, [dof(1, "u"), dof(1, "v"), dof(s.nodes, "v")]) if constrained else None
    sparse = normal_modes(b.stiffness, b.mass, 8, ref, backend=ScipyBackend(dense_limit=0))
    dense = normal_modes(b.stiffness, b.mass, 8, ref, backend=ScipyBackend(dense_limit=10**6))
    flex = slice(0, 8) if constrained else slice(3, 8)
    np.testing.assert_allclose(sparse.omega2[flex], dense.omega2[flex], rtol=1e-7)
    assert sparse.checks[0].max_residual < 1e-10


def test_partition_validation():
    with pytest.raises(ValueError, match="twice"):
        Partition.from_boundary(10, [1, 1])
    with pytest.raises(ValueError, match="outside"):
        Partition.from_boundary(10, [10])
    p = Partition.from_boundary(39, [*node_dofs(9), *node_dofs(1)])
    assert list(p.boundary) == [0, 1, 2, 24, 25, 26]


def test_models_are_frozen(beam):
    k, m, _, ref = _setup(beam)
    model = normal_modes(k, m, 3, ref)
    with pytest.raises(AttributeError):
        model.omega2 = None  # type: ignore[assignment,misc]
    assert sp.issparse(ref.matrix())


def test_truncation_never_splits_a_repeated_frequency(beam):
    """The extended beam's fixed-interface problem has a double eigenvalue (spans O–A
    and A–end of equal stiffness ratio: modes 12 and 13 coincide to 1e-15).  k = 12
    would pick an arbitrary vector of that pair; the cluster is kept whole instead."""
    k, m, part, _ = _setup(beam)
    model = reduce(k, m, "cb", partition=part, n_fixed=12)
    lam = model.fixed_interface_omega2
    assert lam.size == 13
    assert abs(lam[12] - lam[11]) <= 1e-9 * lam[11]
    assert reduce(k, m, "cb", partition=part, n_fixed=11).fixed_interface_omega2.size == 11
