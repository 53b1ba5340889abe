"""fxcb inspect and the shape queries, on CAD made here with gmsh OCC and exported to
STEP.  Reference values are closed forms of the shapes built: the bore radius and axis
as constructed, the lateral area of a cylinder cut by two parallel planes 2πr·h (h the
axis length between them: the cut height varies linearly round the bore and averages to
h), the box volume minus πr²H."""
from __future__ import annotations

import json
import math
import subprocess
import sys

import gmsh
import numpy as np
import pytest

from geometry.common import ensure_session
from geometry.filecheck import check_geo
from geometry.inspect import inspect_file
from geometry.select import CylinderQuery, NearestQuery, parse_query, select_faces

# OCC's B-rep measures are exact to round-off (measured 1e-15); the cylinder fit is
# exact for a true cylinder.  1e-6 relative (the asked accuracy) is far above both.
RTOL = 1e-6

BOX = (0.1, 0.06, 0.04)       # [m]
R_BORE = 0.011                 # [m]
TILT = math.radians(20.0)      # tilt of the second bore's axis from z, in the xz-plane


def _write_step(path, build):
    ensure_session()
    gmsh.clear()
    gmsh.model.add("cad")
    build(gmsh.model.occ)
    gmsh.model.occ.synchronize()
    gmsh.option.setString("Geometry.OCCTargetUnit", "M")  # else gmsh writes metres as mm
    gmsh.write(str(path))
    gmsh.option.setString("Geometry.OCCTargetUnit", "")
    gmsh.clear()
    return path


def _box_with_bore(occ, tilt=0.0):
    lx, ly, lz = BOX
    box = occ.addBox(0, 0, 0, lx, ly, lz)
    a = np.array([math.sin(tilt), 0.0, math.cos(tilt)])
    c = np.array([lx / 2, ly / 2, lz / 2])
    length = 4 * lz / math.cos(tilt)
    start = c - a * length / 2
    tool = occ.addCylinder(*start, *(a * length), R_BORE)
    occ.cut([(3, box)], [(3, tool)])


@pytest.fixture(scope="module")
def bore_step(tmp_path_factory):
    return _write_step(tmp_path_factory.mktemp("cad") / "bore.step", _box_with_bore)


@pytest.fixture(scope="module")
def tilted_step(tmp_path_factory):
    return _write_step(tmp_path_factory.mktemp("cad") / "tilted.stp",
                       lambda occ: _box_with_bore(occ, TILT))


# Connecting rod: small bore r 0.011 at x = 0, big bore r 0.025 at x = 0.15, bosses
# 0.02 / 0.042, shank 0.018 wide, 0.02 thick (the built-in conrod's dimensions).
ROD = dict(c=0.15, rs=0.011, Rs=0.02, rb=0.025, Rb=0.042, w=0.018, t=0.02)


def _conrod(occ, small_holes=(0.0,), small_r=ROD["rs"]):
    p = ROD
    small = occ.addCylinder(0, 0, 0, 0, 0, p["t"], p["Rs"])
    big = occ.addCylinder(p["c"], 0, 0, 0, 0, p["t"], p["Rb"])
    shank = occ.addBox(0, -p["w"] / 2, 0, p["c"], p["w"], p["t"])
    body, _ = occ.fuse([(3, small)], [(3, big), (3, shank)])
    holes = [occ.addCylinder(p["c"], 0, -0.01, 0, 0, p["t"] + 0.02, p["rb"])]
    holes += [occ.addCylinder(x, 0, -0.01, 0, 0, p["t"] + 0.02, small_r) for x in small_holes]
    occ.cut(body, [(3, h) for h in holes])


@pytest.fixture(scope="module")
def conrod_step(tmp_path_factory):
    return _write_step(tmp_path_factory.mktemp("cad") / "conrod.step", _conrod)


def _cylinders(report):
    return [s for s in report.shapes if s.type == "Cylinder"]


@pytest.mark.slow
def test_bore_radius_axis_area(bore_step):
    """Axis-parallel bore: r, axis, 2πrH, box volume − πr²H."""
    report = inspect_file(bore_step)
    assert report.dimension == 3 and report.unit == "m" and report.format == "step"
    (bore,) = [s for s in _cylinders(report) if abs(s.radius - R_BORE) < 1e-3 * R_BORE]
    assert bore.radius == pytest.approx(R_BORE, rel=RTOL)
    assert np.allclose(bore.axis, (0, 0, 1), atol=RTOL)
    assert bore.measure == pytest.approx(2 * math.pi * R_BORE * BOX[2], rel=RTOL)
    assert np.allclose(bore.axis_point[:2], (BOX[0] / 2, BOX[1] / 2), rtol=RTOL, atol=0)
    assert bore.fit_residual < RTOL
    assert len([s for s in report.shapes if s.type == "Plane"]) == 6
    (vol,) = report.cells
    assert vol.measure == pytest.approx(np.prod(BOX) - math.pi * R_BORE**2 * BOX[2], rel=RTOL)
    assert np.allclose(vol.centre, np.array(BOX) / 2, rtol=RTOL)  # type: ignore[arg-type]  # set in this case; None fails the test


@pytest.mark.slow
def test_tilted_bore(tilted_step):
    """A bore tilted 20° from z: axis (sin, 0, cos), radius, lateral area 2πr·H/cos."""
    report = inspect_file(tilted_step)
    (bore,) = _cylinders(report)
    assert bore.radius == pytest.approx(R_BORE, rel=RTOL)
    assert np.allclose(bore.axis, (math.sin(TILT), 0.0, math.cos(TILT)), atol=RTOL)
    assert bore.measure == pytest.approx(2 * math.pi * R_BORE * BOX[2] / math.cos(TILT), rel=RTOL)
    # the same fit, independently: every sample of the face lies on the fitted cylinder
    a, c = np.array(bore.axis), np.array(bore.axis_point)
    d = bore.samples - c
    radial = np.linalg.norm(d - np.outer(d @ a, a), axis=1)
    assert np.allclose(radial, R_BORE, rtol=1e-9)


@pytest.mark.slow
def test_select_single_bore(bore_step):
    report = inspect_file(bore_step)
    (bore,) = _cylinders(report)
    q = parse_query("interfaces.pin", {"cylinder": {"radius": 0.011, "axis": [0, 0, -1]}})
    assert select_faces(report.shapes, q, "interfaces.pin") == (bore.tag,)
    with pytest.raises(ValueError, match=r"^interfaces\.pin\.cylinder: no face matches radius "
                                         r"0\.012.*cylindrical faces: \d+: r 0\.011"):
        select_faces(report.shapes, CylinderQuery(0.012, (0, 0, 1)), "interfaces.pin")
    with pytest.raises(ValueError, match="no face matches"):
        select_faces(report.shapes, CylinderQuery(0.011, (1, 0, 0)), "interfaces.pin")


@pytest.mark.slow
def test_select_conrod_bores(conrod_step):
    """Two bores of different radii: each found by radius; the big one also by the
    point nearest its surface; a radius between them is an error listing both."""
    report = inspect_file(conrod_step)
    cyl = _cylinders(report)
    small = [s.tag for s in cyl if abs(s.radius - ROD["rs"]) < 1e-6]
    big = [s.tag for s in cyl if abs(s.radius - ROD["rb"]) < 1e-6]
    assert small and big
    for s in cyl:
        if s.tag in small + big:
            assert np.allclose(s.axis, (0, 0, 1), atol=RTOL)
    key = "interfaces.small"
    assert select_faces(report.shapes, CylinderQuery(0.011, (0, 0, 1)), key) == tuple(small)
    assert select_faces(report.shapes, CylinderQuery(0.025, (0, 0, 1)), key) == tuple(big)
    area = sum(s.measure for s in cyl if s.tag in big)
    assert area == pytest.approx(2 * math.pi * ROD["rb"] * ROD["t"], rel=RTOL)
    on_big = (ROD["c"] + ROD["rb"], 0.0, ROD["t"] / 2)
    assert select_faces(report.shapes, NearestQuery(on_big), key) == tuple(big)
    with pytest.raises(ValueError, match=r"interfaces\.small\.cylinder: no face matches.*r 0\.011.*r 0\.025"):
        select_faces(report.shapes, CylinderQuery(0.018, (0, 0, 1)), key)
    with pytest.raises(ValueError, match=r"interfaces\.small\.nearest: .* far outside"):
        select_faces(report.shapes, NearestQuery((5.0, 0.0, 0.0)), key)


@pytest.mark.slow
def test_select_two_equal_bores(tmp_path):
    """Two small bores of one radius: ambiguous without centre/near, resolved with them."""
    path = _write_step(tmp_path / "two.step", lambda occ: _conrod(occ, (0.0, 0.07), 0.006))
    report = inspect_file(path)
    q = {"radius": 0.006, "axis": [0, 0, 1]}
    with pytest.raises(ValueError, match=r"interfaces\.a\.cylinder: 2 different cylinders"):
        select_faces(report.shapes, parse_query("interfaces.a", {"cylinder": q}), "interfaces.a")
    by_centre = select_faces(report.shapes, parse_query(
        "interfaces.a", {"cylinder": {**q, "centre": [0.07, 0, 0.5]}}), "interfaces.a")
    by_near = select_faces(report.shapes, parse_query(
        "interfaces.a", {"cylinder": {**q, "near": [0.06, 0.01, 0]}}), "interfaces.a")
    assert by_centre == by_near
    (face,) = [s for s in report.shapes if s.tag in by_centre]
    assert face.axis_point[0] == pytest.approx(0.07, rel=RTOL)  # type: ignore[index]  # set in this case; None fails the test


@pytest.mark.parametrize("table, match", [
    ({}, r"interfaces\.x: give exactly one of cylinder, nearest"),
    ({"cylinder": {"radius": 1.0}}, r"interfaces\.x\.cylinder\.axis: required"),
    ({"cylinder": {"radius": -1.0, "axis": [0, 0, 1]}}, r"interfaces\.x\.cylinder\.radius must be positive"),
    ({"cylinder": {"radius": 1.0, "axis": [0, 0, 1], "radus": 2}},
     r"interfaces\.x\.cylinder\.radus: unknown key"),
    ({"cylinder": {"radius": 1.0, "axis": [0, 0, 0]}}, r"interfaces\.x\.cylinder\.axis must be a non-zero"),
    ({"nearest": "here"}, r"interfaces\.x\.nearest must be \[x, y, z\]"),
    ({"nearest": [0, 0, 0], "cylinder": {}}, r"give exactly one"),
])
def test_query_errors(table, match):
    with pytest.raises(ValueError, match=match):
        parse_query("interfaces.x", table)


def test_geo_refusal(tmp_path):
    """A .geo is a program: directives reaching outside the model are refused, in code
    only (comments and strings are fine)."""
    ok = 'SetFactory("OpenCASCADE");\n// Merge "x.step";\nBox(1) = {0,0,0,1,1,1}; // SystemCall\n' \
         'Printf("Save me");\nPhysical Volume("body") = {1};\n'
    good = tmp_path / "ok.geo"
    good.write_text(ok)
    check_geo(good, trust=False)
    bad = tmp_path / "bad.geo"
    bad.write_text(ok + 'SystemCall "touch /tmp/owned";\n')
    with pytest.raises(ValueError, match=r"bad\.geo:6: 'systemcall' runs a shell command"):
        inspect_file(bad)


def test_msh_groups_and_measures(tmp_path):
    """A meshed .msh: groups with entity counts; the planar faces' areas integrated over
    the mesh equal the box faces (a planar face is meshed exactly)."""
    ensure_session()
    gmsh.clear()
    gmsh.model.add("m")
    gmsh.model.occ.addBox(0, 0, 0, *BOX)
    gmsh.model.occ.synchronize()
    gmsh.model.addPhysicalGroup(3, [1], 7)
    gmsh.model.setPhysicalName(3, 7, "body")
    gmsh.model.addPhysicalGroup(2, [1, 2], 8)
    gmsh.model.setPhysicalName(2, 8, "ends")
    gmsh.option.setNumber("Mesh.MeshSizeMax", 0.02)
    gmsh.model.mesh.generate(3)
    path = tmp_path / "box.msh"
    gmsh.write(str(path))
    report = inspect_file(path)
    assert {(g.dim, g.tag, g.name, g.entities) for g in report.groups} == \
        {(3, 7, "body", 1), (2, 8, "ends", 2)}
    ends = [s for s in report.shapes if "ends" in s.groups]
    assert {s.tag for s in ends} == {1, 2}
    for s in ends:   # the x = 0 and x = 0.1 faces, 0.06 × 0.04 m
        assert s.measure == pytest.approx(BOX[1] * BOX[2], rel=1e-12)
    # gmsh saves only the elements of physical groups: the other faces have none
    assert all(s.measure is None for s in report.shapes if not s.groups)
    assert report.cells[0].measure == pytest.approx(np.prod(BOX), rel=1e-12)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "fxcb", "inspect", *map(str, args)],
                          capture_output=True, text=True, timeout=120)


@pytest.mark.slow
def test_cli_json_and_table(conrod_step):
    out = _cli(conrod_step, "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    radii = sorted({round(s["radius"], 9) for s in data["shapes"] if "radius" in s})
    assert ROD["rs"] in radii and ROD["rb"] in radii
    assert data["unit"] == "m" and data["dimension"] == 3
    table = _cli(conrod_step)
    assert table.returncode == 0 and "Cylinder" in table.stdout and "r = 0.025" in table.stdout


@pytest.mark.slow   # > 1.3 s: keeps the fast tier under 90 s
def test_cli_units_of_an_mm_spec(conrod_step, tmp_path):
    """``--units mm-t-s``: the STEP's lengths in millimetres (the STEP records metres:
    the bores of ROD × 1e3, to the 1e-6 of RTOL) and the JSON says so; a unitless
    .geo is reported as it stands, labelled in the unit asked for."""
    out = _cli(conrod_step, "--json", "--units", "mm-t-s")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["unit"] == "mm" and data["units"] == "mm-t-s"
    radii = sorted(s["radius"] for s in data["shapes"] if "radius" in s)
    for r in (ROD["rs"], ROD["rb"]):
        assert any(abs(x - 1e3 * r) <= RTOL * 1e3 * r for x in radii), (r, radii)
    geo = tmp_path / "sq.geo"
    geo.write_text('SetFactory("OpenCASCADE");\nRectangle(1) = {0, 0, 0, 30, 10};\n'
                   'Physical Surface("body") = {1};\n')
    mm = json.loads(_cli(geo, "--json", "--units", "mm-t-s").stdout)
    si = json.loads(_cli(geo, "--json").stdout)
    assert (mm["unit"], si["unit"]) == ("mm", "m") and mm["bbox"] == si["bbox"]
    assert "lengths in mm" in _cli(conrod_step, "--units", "mm-t-s").stdout


@pytest.mark.slow
@pytest.mark.parametrize("name, content", [
    ("missing.step", None), ("corrupt.step", "ISO-10303-21;\nnot a step file\n"),
    ("part.iges", "x"), ("bad.geo", "SystemCall \"ls\";\n"),
])
def test_cli_errors(tmp_path, name, content):
    path = tmp_path / name
    if content is not None:
        path.write_text(content)
    out = _cli(path)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and name in lines[0] and "Traceback" not in out.stderr


def test_2d_geo_circle(tmp_path):
    """A 2D plate with a hole: the hole is a Circle of the radius built, its length
    2πr; the cylinder query selects it with axis z; the plate's area is a·b − πr²."""
    path = tmp_path / "plate.geo"
    path.write_text('SetFactory("OpenCASCADE");\nRectangle(1) = {0, 0, 0, 0.2, 0.1};\n'
                    'Disk(2) = {0.07, 0.04, 0, 0.015};\n'
                    'BooleanDifference{ Surface{1}; Delete; }{ Surface{2}; Delete; }\n')
    report = inspect_file(path)
    assert report.dimension == 2
    (hole,) = [s for s in report.shapes if s.radius is not None]
    assert hole.type == "Ellipse"   # OpenCASCADE's Disk: an ellipse of equal radii
    assert hole.radius == pytest.approx(0.015, rel=RTOL)
    assert hole.axis_point[:2] == pytest.approx((0.07, 0.04), rel=RTOL)  # type: ignore[index]  # set in this case; None fails the test
    assert hole.measure == pytest.approx(2 * math.pi * 0.015, rel=RTOL)
    assert report.cells[0].measure == pytest.approx(0.2 * 0.1 - math.pi * 0.015**2, rel=RTOL)
    assert select_faces(report.shapes, CylinderQuery(0.015, (0, 0, 1)), "interfaces.h") == (hole.tag,)
    edge = [s for s in report.shapes if s.type == "Line" and s.bbox[0] > 0.19]
    assert select_faces(report.shapes, NearestQuery((0.21, 0.05, 0.0)), "interfaces.h") == (edge[0].tag,)


@pytest.mark.slow
def test_cone_and_sphere_are_not_cylinders(tmp_path):
    """A cylinder r = 0.01 capped by a cone and a sphere: only the cylinder face gets a
    radius; the cone (normals not radial) and the sphere are left alone."""
    def build(occ):
        cyl = occ.addCylinder(0, 0, 0, 0, 0, 0.05, 0.01)
        cone = occ.addCone(0, 0, 0.05, 0, 0, 0.02, 0.01, 0.004)
        ball = occ.addSphere(0, 0, 0, 0.01)
        occ.fuse([(3, cyl)], [(3, cone), (3, ball)])

    report = inspect_file(_write_step(tmp_path / "capped.step", build))
    fitted = [s for s in report.shapes if s.radius is not None]
    assert [s.type for s in fitted] == ["Cylinder"]
    assert fitted[0].radius == pytest.approx(0.01, rel=RTOL)
    assert {"Cone", "Sphere"} <= {s.type for s in report.shapes}
