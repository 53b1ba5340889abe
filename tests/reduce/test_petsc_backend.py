"""The PETSc/SLEPc backend against the scipy backend on the same matrices (invariant
tier: one engine, two linear-algebra stacks)."""
from typing import Any

import numpy as np
import pytest

pytest.importorskip("petsc4py")
pytest.importorskip("slepc4py")

from fxcb import paper  # noqa: E402
from fxcb.beam1d import BeamSection, assemble, dof, paper_beam  # noqa: E402
from fxcb.constrain import fixed_dofs  # noqa: E402
from fxcb.reduce import Method, ScipyBackend, normal_modes, reduce  # noqa: E402
from fxcb.reduce.petsc import PetscBackend, from_scipy  # noqa: E402


@pytest.mark.parametrize("solver", ["mumps-cholesky", "mumps-lu"])
@pytest.mark.parametrize("method", list(Method))
def test_petsc_equals_scipy_on_the_paper_beam(beam, method, solver):
    n = beam.section.dofs
    part, ref = paper.EXTENDED.partition(n), paper.EXTENDED.reference(n)
    kw: dict[str, Any] = dict(partition=part, reference=ref, n_fixed=12,
              n_modes=6 if method is Method.NORMAL_MODES else None)
    ours = reduce(from_scipy(beam.stiffness), from_scipy(beam.mass), method,
                  backend=PetscBackend(solver), **kw)
    ref_model = reduce(beam.stiffness, beam.mass, method, **kw)
    elastic = ref_model.omega2 > 1e-6 * ref_model.omega2.max()
    np.testing.assert_allclose(ours.omega2[elastic], ref_model.omega2[elastic], rtol=1e-10)
    assert np.all(ours.frequencies_hz[~elastic] < 1e-3)
    # Same subspace (the modes may differ in sign): |Φ_refᵀ M Φ| = I on simple modes.
    overlap = np.abs(ref_model.modes.T @ (beam.mass @ ours.modes))
    assert np.abs(np.diag(overlap)[elastic] - 1).max() < 1e-8
    assert all(c.max_residual < 1e-12 for c in ours.checks)


@pytest.mark.parametrize("constrained", [True, False])
def test_slepc_normal_modes_free_free_and_constrained(constrained):
    """SLEPc Krylov–Schur shift-invert (two passes when free-free) against LAPACK;
    agreement limited by the pencil's conditioning as in test_invariants."""
    s = BeamSection(**{**paper_beam().__dict__, "elements": 120})
    b = assemble(s)
    ref = fixed_dofs(s.dofs, [dof(1, "u"), dof(1, "v"), dof(s.nodes, "v")]) if constrained else None
    ours = normal_modes(from_scipy(b.stiffness), from_scipy(b.mass), 8, ref, backend=PetscBackend())
    exact = normal_modes(b.stiffness, b.mass, 8, ref, backend=ScipyBackend(dense_limit=10**6))
    flex = slice(0, 8) if constrained else slice(3, 8)
    np.testing.assert_allclose(ours.omega2[flex], exact.omega2[flex], rtol=1e-8)
    if not constrained:
        assert np.all(ours.frequencies_hz[:3] < 1e-3 * ours.frequencies_hz[3])


def test_unknown_solver_names_the_key():
    with pytest.raises(ValueError, match="reduction.solver"):
        PetscBackend("superlu")
