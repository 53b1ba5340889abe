"""``interfaces.X.nearest`` measures the distance to the faces themselves (their
surface-mesh triangles; segments in 2D), not to sample nodes: a point at the centre of
a face narrower than the sample spacing (1/40 of the model size) lies on that face, at
distance 0, and on none of its neighbours.  Reference: the geometry of the boxes
written here (a point on an edge is equally near both faces, whatever the mesh)."""
from __future__ import annotations

import numpy as np
import pytest

from geometry.inspect import inspect_file
from geometry.select import NearestQuery, facet_distance, select_faces

# a plate 200 × 100 × 2 mm: its four side faces are 2 mm wide, under the sample
# spacing (224 mm / 40 = 5.6 mm), so their sample nodes all lie on their edges
PLATE = """SetFactory("OpenCASCADE");
Box(1) = {0, 0, 0, 0.2, 0.1, 0.002};
Physical Volume("body") = {1};
"""
STRIP = """SetFactory("OpenCASCADE");
Rectangle(1) = {0, 0, 0, 0.2, 0.002};
Physical Surface("body") = {1};
"""


def _faces(tmp_path, text, name):
    p = tmp_path / name
    p.write_text(text)
    return inspect_file(p).shapes


def _tag_at(shapes, centre):
    return [s.tag for s in shapes if np.allclose(s.centre, centre, atol=1e-9)]


@pytest.mark.slow
@pytest.mark.parametrize("centre", [(0.1, 0.0, 0.001), (0.0, 0.05, 0.001),
                                    (0.2, 0.05, 0.001), (0.1, 0.05, 0.002)])
def test_nearest_at_the_centre_of_a_thin_face(tmp_path, centre):
    shapes = _faces(tmp_path, PLATE, "plate.geo")
    want = _tag_at(shapes, centre)
    assert len(want) == 1
    assert select_faces(shapes, NearestQuery(centre), "interfaces.x") == tuple(want)


@pytest.mark.slow
def test_a_point_on_an_edge_is_still_a_tie(tmp_path):
    shapes = _faces(tmp_path, PLATE, "plate.geo")
    with pytest.raises(ValueError, match="interfaces.x.nearest: .* equally near faces"):
        select_faces(shapes, NearestQuery((0.1, 0.0, 0.0)), "interfaces.x")


def test_nearest_at_the_centre_of_a_short_curve_in_2d(tmp_path):
    shapes = _faces(tmp_path, STRIP, "strip.geo")
    want = _tag_at(shapes, (0.2, 0.001, 0.0))
    assert select_faces(shapes, NearestQuery((0.2, 0.001, 0.0)), "interfaces.x") == tuple(want)


def test_nearest_on_a_msh_uses_its_own_elements(tmp_path):
    import gmsh

    from geometry.common import ensure_session

    geo = tmp_path / "plate.geo"
    geo.write_text(PLATE)
    ensure_session()
    gmsh.clear()
    gmsh.merge(str(geo))
    gmsh.option.setNumber("Mesh.MeshSizeMax", 0.02)
    gmsh.model.mesh.generate(3)
    gmsh.model.mesh.setOrder(2)
    gmsh.option.setNumber("Mesh.SaveAll", 1)        # the boundary triangles too
    msh = tmp_path / "plate.msh"
    try:
        gmsh.write(str(msh))
    finally:                                        # gmsh options outlive the model
        gmsh.option.setNumber("Mesh.SaveAll", 0)
        gmsh.option.setNumber("Mesh.MeshSizeMax", 1e22)
        gmsh.clear()
    shapes = inspect_file(msh).shapes
    assert all(len(s.facets) for s in shapes)
    got = select_faces(shapes, NearestQuery((0.1, 0.0, 0.001)), "interfaces.x")
    assert len(got) == 1
    s = next(s for s in shapes if s.tag == got[0])
    assert np.allclose(s.samples[:, 1], 0.0)        # the face y = 0


def test_facet_distance_closed_forms():
    """Distances to a unit right triangle in z = 0 and to a unit segment: over the
    interior the height, beyond a corner the distance to it, beside an edge the
    distance to the edge's line (Pythagoras)."""
    nodes = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)
    tri = np.array([[0, 1, 2]])
    assert facet_distance(nodes, tri, np.array([0.2, 0.2, 0.5])) == pytest.approx(0.5)
    assert facet_distance(nodes, tri, np.array([2.0, 0.0, 0.0])) == pytest.approx(1.0)
    assert facet_distance(nodes, tri, np.array([0.5, -0.3, 0.4])) == pytest.approx(0.5)
    assert facet_distance(nodes, tri, np.array([1.0, 1.0, 0.0])) == pytest.approx(np.sqrt(0.5))
    seg = np.array([[0, 1]])
    assert facet_distance(nodes, seg, np.array([0.5, 0.3, 0.4])) == pytest.approx(0.5)
    assert facet_distance(nodes, seg, np.array([-3.0, 4.0, 0.0])) == pytest.approx(5.0)
