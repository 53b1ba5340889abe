"""Tests of the geometry stage (gmsh builders).

Every reference number is a closed form derived here (areas, volumes, second moments,
circle radii, plane positions) or a property the API promises (group names, errors).
"""
from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

gmsh = pytest.importorskip("gmsh")

from closed_forms import conrod_area  # noqa: E402

import geometry  # noqa: E402

R = 3.175e-3  # rod3d default radius [m]
L = 0.4572  # rod default length [m]
CONROD = dict(geometry.CONROD_DEFAULTS)


# ------------------------------------------------------------------------- helpers


def group_nodes(result: geometry.GeometryResult, name: str) -> np.ndarray:
    """(n, 3) coordinates of the nodes of a physical group."""
    dim, tag = result.groups[name]
    return np.asarray(gmsh.model.mesh.getNodesForPhysicalGroup(dim, tag)[1]).reshape(-1, 3)


def mesh_measure(dim: int) -> float:
    """Length/area/volume of the dim-elements of the current mesh (Gauss quadrature on
    the element Jacobians, so curved order-2 elements are measured exactly enough)."""
    total = 0.0
    for element_type in gmsh.model.mesh.getElementTypes(dim):
        points, weights = gmsh.model.mesh.getIntegrationPoints(element_type, "Gauss4")
        _, det, _ = gmsh.model.mesh.getJacobians(element_type, points)
        total += float(np.sum(np.reshape(det, (-1, len(weights))) @ weights))
    return total


def cad_measure(dim: int, result: geometry.GeometryResult) -> float:
    """Exact (OpenCASCADE) measure of all dim-entities of the current model [length
    unit^dim]: the builders model the CAD in coordinates divided by ``cad_unit``."""
    return result.cad_unit ** dim * sum(gmsh.model.occ.getMass(dim, tag)
                                        for _, tag in gmsh.model.getEntities(dim))


def node_count() -> int:
    return len(gmsh.model.mesh.getNodes()[0])


def to_dolfinx(result: geometry.GeometryResult):
    pytest.importorskip("dolfinx")
    import dolfinx.io.gmshio
    from mpi4py import MPI

    return dolfinx.io.gmshio.model_to_mesh(gmsh.model, MPI.COMM_WORLD, 0, gdim=result.gdim)


def integrate(mesh, integrand) -> float:
    import dolfinx.fem
    import ufl

    x = ufl.SpatialCoordinate(mesh)
    return float(dolfinx.fem.assemble_scalar(dolfinx.fem.form(integrand(x) * ufl.dx(domain=mesh))))


# --------------------------------------------------------------------- package API


def test_import_is_cheap():
    """API promise: `import geometry` does not load gmsh."""
    code = "import sys, geometry; print('gmsh' in sys.modules, hasattr(geometry, 'build'))"
    root = str(Path(geometry.__file__).resolve().parents[1])
    out = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "True"]


def test_defaults_exported():
    """Defaults: the paper's beam section (rod: A = 3.167e-5 m², I = 7.981e-11 m⁴ reproduced)."""
    rod2d = geometry.DEFAULTS["rod2d"]
    h, t = rod2d["height"], rod2d["thickness"]
    assert h * t == pytest.approx(3.167e-5, rel=1e-3)
    assert t * h**3 / 12 == pytest.approx(7.981e-11, rel=1e-3)
    assert geometry.DEFAULTS["rod3d"] == {"length": 0.4572, "radius": 3.175e-3}
    assert set(geometry.DEFAULTS["conrod3d"]) == set(CONROD)


# ---------------------------------------------------------------------------- rods


def test_rod2d_area_and_groups():
    """Area L·h exactly (straight-sided rectangle); ends at x = 0 and x = L."""
    h = geometry.DEFAULTS["rod2d"]["height"]
    result = geometry.build("rod2d", {}, mesh_size=h / 2, order=1)
    assert result.gdim == 2 and result.cell_group == "body"
    assert {"body", "end_x0", "end_xL"} <= set(result.groups)
    assert result.groups["body"][0] == 2 and result.groups["end_x0"][0] == 1
    assert cad_measure(2, result) == pytest.approx(L * h, rel=1e-12)
    assert mesh_measure(2) == pytest.approx(L * h, rel=1e-10)
    assert np.allclose(group_nodes(result, "end_x0")[:, 0], 0.0, atol=1e-12)
    assert np.allclose(group_nodes(result, "end_xL")[:, 0], L, atol=1e-12)
    assert result.parameters["thickness"] == geometry.DEFAULTS["rod2d"]["thickness"]
    assert node_count() < 5000


def test_rod3d_cad_volume():
    """OpenCASCADE volume of the cylinder = π r² L."""
    result = geometry.build("rod3d", {}, mesh_size=R, order=1)
    assert cad_measure(3, result) == pytest.approx(math.pi * R**2 * L, rel=1e-6)


def test_rod3d_mesh_volume_curved_p2():
    """Mesh volume vs π r² L: curved P2 within 1e-3, straight P1 visibly low."""
    length = 0.05
    exact = math.pi * R**2 * length
    volumes = {}
    for order in (1, 2):
        result = geometry.build("rod3d", {"length": length}, mesh_size=0.75 * R, order=order)
        mesh, _, _ = to_dolfinx(result)
        volumes[order] = integrate(mesh, lambda x: 1.0)
    assert volumes[2] == pytest.approx(exact, rel=1e-3)
    assert volumes[1] < 0.98 * exact


@pytest.mark.slow
def test_rod3d_second_moment_curved_p2():
    """∫ y² dV = L π r⁴ / 4: curved P2 within 1 % at h = r; straight tets ~20 % low
    (stack notes)."""
    exact = L * math.pi * R**4 / 4
    moments = {}
    for order in (1, 2):
        result = geometry.build("rod3d", {}, mesh_size=R, order=order)
        mesh, _, _ = to_dolfinx(result)
        moments[order] = integrate(mesh, lambda x: x[1] ** 2)
    assert moments[2] == pytest.approx(exact, rel=1e-2)
    assert moments[1] < 0.9 * exact


@pytest.mark.parametrize("kind, size", [("rod2d", 2.0e-3), ("rod3d", R)])
def test_rod_cut_section_is_conforming(kind, size):
    """A cut at x = 2L/3 = 0.3048 gives group "x=0.3048" whose nodes lie on that plane;
    in 3D its faces measure π r²; cuts at the ends alias the end groups."""
    c = 2 * L / 3
    result = geometry.build(kind, {}, mesh_size=size, order=2, cuts=(0.0, c, L))
    assert result.axis_cuts == (0.0, c, L)
    nodes = group_nodes(result, "x=0.3048")
    assert len(nodes) > 3
    assert np.allclose(nodes[:, 0], c, atol=1e-12)
    dim, tag = result.groups["x=0.3048"]
    assert dim == result.gdim - 1
    section = result.cad_unit ** dim * sum(
        gmsh.model.occ.getMass(dim, t) for t in gmsh.model.getEntitiesForPhysicalGroup(dim, tag))
    if kind == "rod3d":
        assert section == pytest.approx(math.pi * R**2, rel=1e-6)
    else:
        assert section == pytest.approx(geometry.DEFAULTS["rod2d"]["height"], rel=1e-9)
    assert result.groups["x=0"] == result.groups["end_x0"]
    assert result.groups["x=0.4572"] == result.groups["end_xL"]
    assert len(gmsh.model.getEntities(result.gdim)) == 2


def test_rod_groups_survive_dolfinx():
    """model_to_mesh: one cell tag ("body"), facet tags are the group tags."""
    result = geometry.build("rod3d", {"length": 0.05}, mesh_size=R, order=2, cuts=(0.0, 0.03))
    mesh, cell_tags, facet_tags = to_dolfinx(result)
    assert set(np.unique(cell_tags.values)) == {result.groups["body"][1]}
    expected = {result.groups[name][1] for name in ("end_x0", "end_xL", "x=0.03")}
    assert set(np.unique(facet_tags.values)) == expected


# -------------------------------------------------------------------------- conrod


@pytest.mark.parametrize("order", [1, 2])
def test_conrod2d_area_and_holes(order):
    """Area = closed form (conrod_area); hole nodes at the hole radius."""
    result = geometry.build("conrod2d", {}, mesh_size=0.01, order=order, cuts=(0.075,))
    exact = conrod_area(CONROD)
    assert cad_measure(2, result) == pytest.approx(exact, rel=1e-9)
    assert mesh_measure(2) == pytest.approx(exact, rel=2e-2 if order == 1 else 1e-3)
    c = CONROD["centre_distance"]
    for name, xc, r in (("small_end", 0.0, CONROD["small_hole_radius"]),
                        ("big_end", c, CONROD["big_hole_radius"])):
        nodes = group_nodes(result, name)
        assert len(nodes) >= 12  # curvature sizing: ~12 elements per circle
        assert np.allclose(np.hypot(nodes[:, 0] - xc, nodes[:, 1]), r, rtol=1e-9)
    assert np.allclose(group_nodes(result, "x=0.075")[:, 0], 0.075, atol=1e-12)
    assert result.x_extent == pytest.approx((-CONROD["small_boss_radius"], c + CONROD["big_boss_radius"]))


def test_conrod3d_volume_holes_and_valid_p2():
    """Volume = area · t; hole surfaces at the hole radius over z ∈ [−t/2, t/2];
    curved P2 tetrahedra all have positive Jacobians."""
    t = CONROD["thickness"]
    result = geometry.build("conrod3d", {}, mesh_size=0.01, order=2, cuts=(0.0, 0.075))
    exact = conrod_area(CONROD) * t
    assert cad_measure(3, result) == pytest.approx(exact, rel=1e-9)
    assert mesh_measure(3) == pytest.approx(exact, rel=1e-3)
    for name, xc, r in (("small_end", 0.0, CONROD["small_hole_radius"]),
                        ("big_end", CONROD["centre_distance"], CONROD["big_hole_radius"])):
        assert result.groups[name][0] == 2
        nodes = group_nodes(result, name)
        assert np.allclose(np.hypot(nodes[:, 0] - xc, nodes[:, 1]), r, rtol=1e-9)
        assert nodes[:, 2].min() == pytest.approx(-t / 2) and nodes[:, 2].max() == pytest.approx(t / 2)
    for element_type in gmsh.model.mesh.getElementTypes(3):
        points, _ = gmsh.model.mesh.getIntegrationPoints(element_type, "Gauss4")
        _, det, _ = gmsh.model.mesh.getJacobians(element_type, points)
        assert np.min(det) > 0.0
    # the cut at x = 0 crosses the small hole: two pieces, y from r_s to R_s (|y|)
    nodes = group_nodes(result, "x=0")
    assert np.allclose(nodes[:, 0], 0.0, atol=1e-12)
    assert np.abs(nodes[:, 1]).min() == pytest.approx(CONROD["small_hole_radius"])
    assert node_count() < 5000


def test_conrod_in_dolfinx():
    """conrod2d P2 converts; mesh area · 1 = closed form within 1e-3."""
    result = geometry.build("conrod2d", {}, mesh_size=0.01, order=2)
    mesh, cell_tags, _ = to_dolfinx(result)
    assert integrate(mesh, lambda x: 1.0) == pytest.approx(conrod_area(CONROD), rel=1e-3)
    assert set(np.unique(cell_tags.values)) == {result.groups["body"][1]}


# ---------------------------------------------------------------------------- files


SQUARE_GEO = """SetFactory("OpenCASCADE");
Rectangle(1) = {0, 0, 0, 1, 1};
Physical Surface("body") = {1};
Physical Curve("left") = {4};
"""


def test_file_geo(tmp_path):
    """A unit square .geo: groups "body" and "left" (x = 0), area 1."""
    path = tmp_path / "square.geo"
    path.write_text(SQUARE_GEO)
    result = geometry.build("file", {"path": str(path)}, mesh_size=0.25, order=2)
    assert result.gdim == 2 and set(result.groups) == {"body", "left"}
    assert np.allclose(group_nodes(result, "left")[:, 0], 0.0)
    assert mesh_measure(2) == pytest.approx(1.0, rel=1e-12)
    assert result.x_extent == pytest.approx((0.0, 1.0))


def test_file_msh_round_trip(tmp_path):
    """rod2d written to .msh and read back: same groups and node count; order 2 on
    request."""
    built = geometry.build("rod2d", {}, mesh_size=2.0e-3, order=1)
    nodes = node_count()
    path = tmp_path / "rod.msh"
    gmsh.write(str(path))
    result = geometry.build("file", {"path": str(path)}, mesh_size=1.0, order=1)
    assert set(result.groups) == set(built.groups)
    assert node_count() == nodes
    geometry.build("file", {"path": str(path)}, mesh_size=1.0, order=2)
    assert node_count() > 3 * nodes
    assert {gmsh.model.mesh.getElementProperties(t)[2] for t in gmsh.model.mesh.getElementTypes(2)} == {2}


@pytest.mark.slow
def test_file_step(tmp_path):
    """A 0.1 × 0.02 × 0.03 m box exported to STEP: "body" plus six "surface_<tag>"."""
    gmsh.clear()
    gmsh.model.add("box")
    gmsh.model.occ.addBox(0.0, 0.0, 0.0, 0.1, 0.02, 0.03)
    gmsh.model.occ.synchronize()
    path = tmp_path / "box.step"
    gmsh.option.setString("Geometry.OCCTargetUnit", "M")  # else gmsh writes metres as mm
    gmsh.write(str(path))
    gmsh.option.setString("Geometry.OCCTargetUnit", "")
    result = geometry.build("file", {"path": str(path)}, mesh_size=0.01, order=1)
    assert result.gdim == 3
    assert len([n for n in result.groups if n.startswith("surface_")]) == 6
    assert mesh_measure(3) == pytest.approx(0.1 * 0.02 * 0.03, rel=1e-9)
    assert result.x_extent == pytest.approx((0.0, 0.1))


def test_file_errors(tmp_path):
    """Missing file, file without a cell group, cuts and bad suffix name the problem."""
    missing = tmp_path / "nope.msh"
    with pytest.raises(FileNotFoundError, match=str(missing)):
        geometry.build("file", {"path": str(missing)}, 0.1, 1)
    bare = tmp_path / "bare.geo"
    bare.write_text('SetFactory("OpenCASCADE");\nRectangle(1) = {0, 0, 0, 1, 1};\n'
                    'Physical Curve("left") = {4};\n')
    with pytest.raises(ValueError, match=str(bare)):
        geometry.build("file", {"path": str(bare)}, 0.25, 1)
    square = tmp_path / "square.geo"
    square.write_text(SQUARE_GEO)
    with pytest.raises(ValueError, match="geometry.cuts"):
        geometry.build("file", {"path": str(square)}, 0.25, 1, cuts=(0.5,))
    with pytest.raises(ValueError, match="bad.txt"):
        geometry.build("file", {"path": str(tmp_path / "bad.txt")}, 0.25, 1)


# ---------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    "kind, params, cuts, pattern",
    [
        # the spec reader's format, `key: message` (fxcb.tomlread), with a suggestion
        ("rod3d", {"lenght": 1.0}, (),
         r"^geometry\.lenght: not a parameter of rod3d \(did you mean 'length'\?\); "
         r"valid keys: length, radius$"),
        ("rod3d", {"length": -1.0}, (), r"^geometry\.length: must be positive, got -1\.0$"),
        ("rod2d", {"height": 0.0}, (), r"^geometry\.height: must be positive"),
        ("rod3d", {"radius": "abc"}, (), r"^geometry\.radius: must be a number"),
        ("conrod2d", {"small_hole_radius": 0.02}, (), r"geometry\.small_hole_radius"),
        ("conrod3d", {"big_hole_radius": 0.05}, (), r"geometry\.big_hole_radius"),
        ("conrod2d", {"shank_width": 0.04}, (), r"geometry\.shank_width"),
        ("conrod2d", {"centre_distance": 0.06}, (), r"geometry\.centre_distance"),
        ("rod3d", {}, (0.5,), r"geometry\.cuts"),
        ("rod2d", {}, (-0.01,), r"geometry\.cuts"),
        ("conrod2d", {}, (-0.02,), r"geometry\.cuts"),  # tangent point of the small boss
        ("conrod3d", {}, (0.3,), r"geometry\.cuts"),
        ("cube", {}, (), r"geometry\.kind"),
    ],
)
def test_bad_params(kind, params, cuts, pattern):
    """Validation errors are ValueError naming geometry.<key>."""
    with pytest.raises(ValueError, match=pattern):
        geometry.build(kind, params, 0.01, 1, cuts)


@pytest.mark.parametrize(
    "size, order, pattern",
    [(0.0, 1, r"mesh\.size"), (-1.0, 1, r"mesh\.size"), (float("nan"), 1, r"mesh\.size"),
     (0.01, 3, r"mesh\.order"), (0.01, True, r"mesh\.order")],
)
def test_bad_mesh_options(size, order, pattern):
    with pytest.raises(ValueError, match=pattern):
        geometry.build("rod2d", {}, size, order)


# ------------------------------------------------------------------ session, sweeps


def test_repeated_builds_and_silence(capfd):
    """Sweeps: repeated builds in one process, independent of earlier options; gmsh
    silent; works again after someone else's gmsh.finalize()."""
    counts = []
    for size in (2 * R, R, 2 * R):
        result = geometry.build("rod3d", {"length": 0.05}, mesh_size=size, order=1)
        assert set(result.groups) == {"body", "end_x0", "end_xL"}
        counts.append(node_count())
    assert counts[0] == counts[2] < counts[1]
    geometry.build("conrod2d", {}, mesh_size=0.01, order=1)  # curvature sizing on
    geometry.build("rod3d", {"length": 0.05}, mesh_size=2 * R, order=1)  # and off again
    assert node_count() == counts[0]
    assert gmsh.option.getNumber("General.Terminal") == 0
    gmsh.finalize()
    geometry.build("rod2d", {}, mesh_size=2.0e-3, order=1)
    assert gmsh.model.getPhysicalGroups()
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_curved_slivers_are_straightened():
    """A cut 1e-4 m from the end with h ≈ r leaves slivers that curving may invert
    (one, with gmsh 4.8); afterwards no element has a non-positive Jacobian and the
    volume is still π r² L within 2e-3 (the P2 chord error at h ≈ r is ~1e-3)."""
    from geometry.common import inverted_elements

    result = geometry.build("rod3d", {}, mesh_size=3.0e-3, order=2, cuts=(1.0e-4, 0.1, 0.2, 0.3))
    assert inverted_elements(3) == {}
    assert mesh_measure(3) == pytest.approx(math.pi * R**2 * L, rel=2e-3)
    assert result.straightened <= 10


def test_straighten_inverted_repairs_a_tangled_element():
    """Push one edge node of a P2 triangle across its element: the element is found
    and straightened, and no inverted element remains."""
    from geometry.common import inverted_elements, straighten_inverted

    geometry.build("rod2d", {}, mesh_size=2.0e-3, order=2)
    element_type = gmsh.model.mesh.getElementTypes(2)[0]
    nodes = np.reshape(gmsh.model.mesh.getElementsByType(element_type)[1], (-1, 6))
    corner_a, corner_b, corner_c, edge_node = (int(n) for n in nodes[len(nodes) // 2][[0, 1, 2, 3]])
    xa, xb, xc = (np.asarray(gmsh.model.mesh.getNode(n)[0]) for n in (corner_a, corner_b, corner_c))
    # the edge node of edge (a, b) moved beyond the opposite corner c
    gmsh.model.mesh.setNode(edge_node, list(xc + 2.0 * (xc - (xa + xb) / 2)), [])
    assert inverted_elements(2)
    assert straighten_inverted(2) >= 1
    assert inverted_elements(2) == {}
    assert mesh_measure(2) == pytest.approx(L * geometry.DEFAULTS["rod2d"]["height"], rel=1e-12)


@pytest.mark.slow
def test_meshing_failure_does_not_poison_the_session():
    """gmsh 4.8 keeps an internal lock after a meshing exception, so every later mesh
    would be empty; a failure must surface as ValueError(mesh.size) and the next build
    must mesh normally.  (A cut tangent to the big hole, x = c − r_b, fails here with
    gmsh 4.8 at h = 4 mm; if a gmsh version meshes it, that is fine too.)"""
    try:
        geometry.build("conrod3d", {}, mesh_size=0.004, order=1, cuts=(0.125,))
    except ValueError as error:
        assert "mesh.size" in str(error)
    geometry.build("rod2d", {}, mesh_size=2.0e-3, order=1)
    assert node_count() > 100


# ------------------------------------------------------------------ scale-free builders


def _mesh_state(result: geometry.GeometryResult) -> tuple[np.ndarray, np.ndarray,
                                                          dict[str, np.ndarray]]:
    """(node tags sorted, their coordinates (n, 3), group name → sorted node tags)."""
    tags, xyz, _ = gmsh.model.mesh.getNodes()
    order = np.argsort(tags)
    groups = {name: np.sort(gmsh.model.mesh.getNodesForPhysicalGroup(dim, tag)[0])
              for name, (dim, tag) in result.groups.items()}
    return np.asarray(tags)[order], np.reshape(xyz, (-1, 3))[order], groups


def _generated_kinds() -> list[str]:
    from geometry.kinds import KINDS

    return [name for name, k in KINDS.items() if k.defaults and k.builder is not None]


def test_every_generated_kind_is_listed():
    """The loop below covers every kind gmsh generates from parameters (all but the
    user's files and matrices); a new kind joins it by its registry entry."""
    from geometry.kinds import MESHED_KINDS

    assert set(_generated_kinds()) == set(MESHED_KINDS) - {"file"}


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("kind", _generated_kinds())
def test_a_generated_body_in_mm_is_the_same_mesh_as_in_m(kind, order):
    """The same body in metres and in millimetres (every length × 1e3) gets the same
    mesh: the same node count, the same tags, the same groups, and coordinates × 1e3 to
    round-off.  The builders model the body in coordinates divided by its size
    (geometry.common.Frame), so gmsh meshes the same numbers in both; before that, gmsh
    and OpenCASCADE's absolute tolerances gave other meshes (the rod3d at P1, h = 2r:
    460 nodes in m against 314 in mm).  Round-off: the mesh is scaled back by the body's size, 0.212 m against
    212 mm, which differ in the last bits (a few ulp of the coordinates; 1e-12 of the
    body's size is far above that and far below any mesh spacing).  A cut inside the
    body (40 % along x) is included: its group name follows the unit."""
    from geometry.kinds import KINDS

    entry = KINDS[kind]
    si = dict(entry.defaults)
    assert entry.extent is not None
    lo, hi = entry.extent(si)
    cut = lo + 0.4 * (hi - lo)
    size = 0.5 * entry.depth(si) if entry.depth is not None else 0.01
    a = geometry.build(kind, si, size, order, (cut,))
    tags_a, x_a, groups_a = _mesh_state(a)
    b = geometry.build(kind, {k: 1e3 * v for k, v in si.items()}, 1e3 * size, order,
                       (1e3 * cut,))
    tags_b, x_b, groups_b = _mesh_state(b)
    assert len(tags_a) == len(tags_b) > 0
    np.testing.assert_array_equal(tags_a, tags_b)
    np.testing.assert_allclose(x_b, 1e3 * x_a, rtol=0, atol=1e-12 * 1e3 * (hi - lo))
    rename = {geometry.cut_group_name(cut): geometry.cut_group_name(1e3 * cut)}
    assert {rename.get(n, n) for n in groups_a} == set(groups_b)
    for name, nodes in groups_a.items():
        np.testing.assert_array_equal(nodes, groups_b[rename.get(name, name)])
    assert b.axis_cuts == pytest.approx(tuple(1e3 * c for c in a.axis_cuts), rel=1e-12)
    assert b.x_extent == pytest.approx(tuple(1e3 * x for x in a.x_extent), rel=1e-12)
    assert b.mesh_size == pytest.approx(1e3 * a.mesh_size, rel=1e-12)
    assert b.cad_unit == pytest.approx(1e3 * a.cad_unit, rel=1e-12)
    for key, value in a.parameters.items():
        assert b.parameters[key] == pytest.approx(1e3 * float(value), rel=1e-12)
