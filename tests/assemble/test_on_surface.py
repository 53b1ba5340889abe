"""A point on the surface of a body up to round-off is in the body; one outside by more
than ON_SURFACE_RTOL of the body's size is not (fxcb.assemble.surfaces.locate_in_mesh).

Reference: the unit square [0, 1]², whose boundary is exact in its node coordinates: a
point 1e-13 above its top edge (the round-off of a node coordinate written from a
rounded ratio) lies on it within 1e-9 × √2; 1e-6 above, it is outside.
"""
import numpy as np
import pytest

pytest.importorskip("dolfinx")


def test_points_on_the_surface_up_to_round_off_are_inside():
    from dolfinx.mesh import create_unit_square
    from mpi4py import MPI

    from fxcb.assemble.surfaces import ON_SURFACE_RTOL, locate_in_mesh

    mesh = create_unit_square(MPI.COMM_WORLD, 4, 4)
    pts = np.array([[0.5, 0.5], [0.5, 1.0 + 1e-13], [1.0 + 1e-13, 0.3], [0.5, 1.0 + 1e-6],
                    [2.0, 2.0]])
    owners = [o for o, _ in locate_in_mesh(mesh, pts)]
    assert owners[:3] == [0, 0, 0] and owners[3:] == [-1, -1]
    assert 1e-13 < ON_SURFACE_RTOL * np.sqrt(2) < 1e-6
