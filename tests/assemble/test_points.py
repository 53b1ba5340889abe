"""Point evaluation of displacement fields (output points): Lagrange P1/P2 reproduce
linear fields exactly, so the value at any point inside the body is known in closed
form — every component of it."""
import numpy as np
import pytest

pytest.importorskip("dolfinx")


@pytest.mark.parametrize("order", [1, 2])
def test_linear_fields_are_evaluated_exactly(order):
    from dolfinx import fem
    from dolfinx import mesh as dmesh
    from mpi4py import MPI

    from fxcb.assemble.surfaces import locate_points, point_values

    mesh = dmesh.create_unit_cube(MPI.COMM_WORLD, 3, 3, 3)
    space = fem.VectorFunctionSpace(mesh, ("Lagrange", order))
    fields = []
    for a in (1.0, -2.0):          # two fields: u = (a + x, 2a − y, 3 + a z)
        u = fem.Function(space)
        u.interpolate(lambda x, a=a: np.vstack([a + x[0], 2 * a - x[1], 3 + a * x[2]]))
        n_own = space.dofmap.index_map.size_local * 3
        fields.append(u.x.array[:n_own].copy())
    pts = np.array([[0.13, 0.71, 0.42], [0.9, 0.05, 0.66]])
    located = locate_points(space, pts)
    assert all(owner >= 0 for owner, _ in located)
    got = point_values(space, np.column_stack(fields), pts, located)
    for j, a in enumerate((1.0, -2.0)):
        exact = np.column_stack([a + pts[:, 0], 2 * a - pts[:, 1], 3 + a * pts[:, 2]])
        np.testing.assert_allclose(got[:, :, j], exact, rtol=1e-12, atol=1e-12)


def test_point_outside_is_reported():
    from dolfinx import fem
    from dolfinx import mesh as dmesh
    from mpi4py import MPI

    from fxcb.assemble.surfaces import locate_points

    mesh = dmesh.create_unit_square(MPI.COMM_WORLD, 2, 2)
    space = fem.VectorFunctionSpace(mesh, ("Lagrange", 1))
    assert locate_points(space, np.array([[1.5, 0.5]]))[0][0] == -1
