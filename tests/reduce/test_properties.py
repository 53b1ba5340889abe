"""Property-based invariants of the engine on random 1D beams (hypothesis).

For random section properties, lengths, meshes, interface nodes, nodal reference
conditions that remove the planar rigid motion, and fixed-interface mode counts:

* Rayleigh–Ritz: a CB basis is a subspace of the admissible space, so its i-th
  frequency is never below the i-th normal-mode frequency;
* every basis is M-orthonormal (the verification figures say so, and we recompute);
* improved CB methods 1 and 2 span the same space (paper Section 5): equal
  frequencies;
* every Sturm-sequence count equals the number of eigenvalues found below its shift.
"""
import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import example, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from fxcb.beam1d import BeamSection, assemble, dof, node_dofs  # noqa: E402
from fxcb.constrain import Partition, fixed_dofs  # noqa: E402
from fxcb.reduce import improved_cb_1, improved_cb_2, normal_modes, verify  # noqa: E402


@st.composite
def problems(draw):
    elements = draw(st.integers(4, 18))
    section = BeamSection(
        length=draw(st.floats(0.05, 5.0)),
        density=draw(st.floats(500.0, 20000.0)),
        youngs_modulus=draw(st.floats(1e9, 4e11)),
        area=draw(st.floats(1e-6, 1e-2)),
        second_moment=draw(st.floats(1e-12, 1e-5)),
        elements=elements,
    )
    nodes = sorted(draw(st.sets(st.integers(1, elements + 1), min_size=2, max_size=3)))
    layout = draw(st.sampled_from(["pinned-pinned", "clamped", "pinned-roller-theta"]))
    a, b = nodes[0], nodes[-1]
    if layout == "pinned-pinned":       # u_a, v_a, v_b: simply supported span
        fixed = [dof(a, "u"), dof(a, "v"), dof(b, "v")]
    elif layout == "clamped":           # u_a, v_a, θ_a: cantilever from node a
        fixed = [dof(a, "u"), dof(a, "v"), dof(a, "theta")]
    else:                               # u_b, v_a, v_b plus a rotation at a third node
        fixed = [dof(b, "u"), dof(a, "v"), dof(b, "v")]
        if len(nodes) == 3:
            fixed.append(dof(nodes[1], "theta"))
    boundary = [d for n in nodes for d in node_dofs(n)]
    n_interior = section.dofs - len(boundary)
    k = draw(st.integers(0, min(n_interior, 12)))
    return section, boundary, fixed, k


@settings(max_examples=200, deadline=None)
@given(problems())
# Found by hypothesis: a thin, wide beam (λ_max/λ₁ ≈ 1.5e10) where methods 1 and 2
# differed by 7e-8 in λ₁, i.e. at round-off — kept as a regression case.
@example((BeamSection(length=3.0, density=500.0, youngs_modulus=1207959552.0,
                      area=0.009780943393707284, second_moment=1.3660184094987928e-12,
                      elements=5), [0, 1, 2, 15, 16, 17], [0, 1, 2], 0))
# ... and one where the mode-relative residual of λ₁ (1.4e-6) sat below the floor a
# backward-stable solver leaves (verify.BACKWARD_FLOOR).
@example((BeamSection(length=1.90087890625, density=500.0, youngs_modulus=1e9,
                      area=0.009780883789062519, second_moment=1.366025348392697e-12,
                      elements=16), [0, 1, 2, 48, 49, 50], [0, 1, 49], 0))
@pytest.mark.slow   # > 1.3 s: keeps the fast tier under 90 s
def test_engine_invariants(problem):
    section, boundary, fixed, n_fixed = problem
    beam = assemble(section)
    kmat, mmat, n = beam.stiffness, beam.mass, section.dofs
    part = Partition.from_boundary(n, boundary)
    ref = fixed_dofs(n, fixed)
    one = improved_cb_1(kmat, mmat, part, n_fixed, ref)
    two = improved_cb_2(kmat, mmat, part, n_fixed, ref)
    m = min(one.omega2.size, 6)
    exact = normal_modes(kmat, mmat, m, ref)
    # Round-off of a symmetric eigen solve is ~ε λ_max in absolute terms, so the
    # attainable relative accuracy of λ_j is ~ε λ_max/λ_j; random sections reach
    # λ_max/λ₁ ~ 1e10 (thin, wide beams), where 1e-8 is below round-off.
    scale = verify.norm1(kmat) / verify.norm1(mmat)

    def rtol(lam):
        return 1e-8 + 1e3 * np.finfo(float).eps * scale / np.abs(lam)

    # Rayleigh–Ritz bound, up to that round-off.
    assert np.all(two.omega2[:m] >= exact.omega2[:m] * (1 - rtol(exact.omega2[:m])))
    # Methods 1 and 2: the same trial space.
    assert np.all(np.abs(one.omega2 - two.omega2) <= rtol(two.omega2) * np.abs(two.omega2))
    for model in (one, two, exact):
        gram = model.modes.T @ (mmat @ model.modes)
        assert np.abs(gram - np.eye(gram.shape[0])).max() < 1e-10
        for check in model.checks:
            assert check.max_orthonormality_error < 1e-10
            if check.count == 0:       # k = 0 (Guyan): no fixed-interface pairs to count
                continue
            assert check.sturm_count is not None
            assert check.sturm_count == check.sturm_expected
