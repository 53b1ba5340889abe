"""``[[mesh.refine]]``: the spec keys, the sizes gmsh meshes with, the units, the
element budget and K_t of a strip with a hole against the handbook.

References: the element sizes are those the spec asks for (a mean edge length of the
elements inside a region, compared with the requested size: gmsh's sizes are targets,
met to within a factor, hence the bounds 0.5–1.6); the SI and mm-t-s meshes of one
STEP part are the same mesh up to the factor 1000 (the part is meshed in metres
either way, so node coordinates agree to round-off); K_t is compared with Pilkey &
Pilkey, Peterson's Stress Concentration Factors, 3rd ed., eq. (4.1) (Howland's strip),
never with this code's output.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from adversarial.helpers import base_rod2d, dump_toml, error_line, run_fxcb
from paths import ROOT

from fxcb import spec as specmod

STEP = ROOT / "examples" / "parts" / "bracket.step"
PLATE = ROOT / "examples" / "plate_hole.toml"
PLATE_LOADS = ROOT / "examples" / "durability" / "plate_hole_tension.toml"


def _spec(refine: list[dict], **mesh: object) -> dict:
    data = base_rod2d()
    data["mesh"].update(mesh)
    data["mesh"]["refine"] = refine
    return data


def _error(data: dict) -> str:
    with pytest.raises(specmod.SpecError) as exc:
        specmod.parse(data)
    text = str(exc.value)
    assert "\n" not in text
    return text


# --------------------------------------------------------------------- the keys

def test_refinements_are_read_in_the_spec_units_and_round_trip():
    data = _spec([{"size": "1 mm", "ball": {"centre": [0.1, 0.0], "radius": "5 mm"}},
                  {"size": 0.002, "box": {"min": [0.0, -0.01], "max": [0.05, 0.01]}},
                  {"size": 0.002, "cylinder": {"centre": [0.2, 0.0], "axis": [0, 2],
                                               "radius": 0.004, "length": 0.01}},
                  {"size": 0.001, "near": {"group": "end_x0"}, "distance": "20 mm"}])
    s = specmod.parse(data)
    refs = s.mesh.refine
    assert [r.region for r in refs] == ["ball", "box", "cylinder", "near"]
    assert refs[0].size == pytest.approx(1e-3) and refs[0].radius == pytest.approx(5e-3)
    assert refs[2].axis == (0.0, 1.0)                 # normalised
    assert refs[3].group == "end_x0" and refs[3].distance == pytest.approx(0.02)
    d = specmod.to_dict(s)
    assert specmod.parse(json.loads(json.dumps(d))) == s
    assert specmod.parse(_spec([])) == specmod.parse(base_rod2d())   # none: no refinement
    data["units"] = {"system": "mm-t-s"}
    data["material"] = {"youngs_modulus": "206.8 GPa", "poissons_ratio": 0.3,
                        "density": "7840 kg/m^3"}
    data["mesh"]["size"] = 5.0
    data["mesh"]["refine"][1]["size"] = 2.0
    data["mesh"]["refine"][2]["size"] = 2.0
    data["mesh"]["refine"][3]["size"] = 1.0
    mm = specmod.parse(data)
    assert mm.mesh.refine[0].size == pytest.approx(1.0)       # "1 mm" in mm-t-s
    assert mm.mesh.refine[3].distance == pytest.approx(20.0)


@pytest.mark.parametrize("refine, key", [
    ([{"size": 0.01, "ball": {"centre": [0, 0], "radius": 1e-3}}], "mesh.refine[0].size"),
    ([{"size": 0.0, "ball": {"centre": [0, 0], "radius": 1e-3}}], "mesh.refine[0].size"),
    ([{"size": -1e-3, "ball": {"centre": [0, 0], "radius": 1e-3}}], "mesh.refine[0].size"),
    ([{"size": math.inf, "ball": {"centre": [0, 0], "radius": 1e-3}}], "mesh.refine[0].size"),
    ([{"ball": {"centre": [0, 0], "radius": 1e-3}}], "mesh.refine[0].size"),
    ([{"size": 1e-3}], "mesh.refine[0]"),
    ([{"size": 1e-3, "ball": {"centre": [0, 0], "radius": 1e-3},
       "box": {"min": [0, 0], "max": [1, 1]}}], "mesh.refine[0]"),
    ([{"size": 1e-3, "ball": {"centre": [0, 0], "radius": 1e-3}, "distance": 0.1}],
     "mesh.refine[0].distance"),
    ([{"size": 1e-3, "near": {"group": "end_x0"}}], "mesh.refine[0].distance"),
    ([{"size": 1e-3, "near": {"group": "end_x0"}, "distance": 0}], "mesh.refine[0].distance"),
    ([{"size": 1e-3, "near": {"nearest": [0, 0]}, "distance": 0.01}],
     "mesh.refine[0].near.nearest"),
    ([{"size": 1e-3, "near": {}, "distance": 0.01}], "mesh.refine[0].near"),
    ([{"size": 1e-3, "box": {"min": [0, 0.01], "max": [0.1, 0.0]}}],
     "mesh.refine[0].box.max[1]"),
    ([{"size": 1e-3, "box": {"min": [0, 0, 0], "max": [0.1, 0.1, 0.1]}}],
     "mesh.refine[0].box.min"),
    ([{"size": 1e-3, "cylinder": {"centre": [0, 0], "axis": [0, 0], "radius": 1e-3}}],
     "mesh.refine[0].cylinder.axis"),
    ([{"size": 1e-3, "cylinder": {"centre": [0, 0], "axis": [1, 0]}}],
     "mesh.refine[0].cylinder.radius"),
    ([{"size": 1e-3, "ball": {"centre": [0, 0], "radius": 1e-3, "radios": 1}}],
     "mesh.refine[0].ball.radios"),
    ([{"size": 1e-3, "sphere": {}}], "mesh.refine[0].sphere"),
    ({"size": 1e-3}, "mesh.refine"),
    ([{"size": "1 MPa", "ball": {"centre": [0, 0], "radius": 1e-3}}], "mesh.refine[0].size"),
])
def test_a_bad_refinement_is_one_line_naming_its_key(refine, key):
    assert _error(_spec(refine)).startswith(key + ":")


def test_a_msh_part_cannot_be_refined():
    data = base_rod2d()
    data["geometry"] = {"kind": "file", "path": str(ROOT / "examples" / "parts" / "bar.msh")}
    data["mesh"] = {"order": 2, "refine": [{"size": 1e-3, "ball": {"centre": [0, 0, 0],
                                                                   "radius": 1e-3}}]}
    data["interfaces"] = {"A": {"group": "root"}}
    data["reference"] = {"conditions": ["A.ux"]}
    assert _error(data).startswith("mesh.refine:")


def test_bad_refinements_exit_2_through_the_cli(tmp_path):
    """Before meshing (a size above mesh.size) and in the meshing process (a group the
    part lacks): exit 2, one line naming the key, no traceback, nothing written.
    """
    cases = [([{"size": 1.0, "ball": {"centre": [0, 0], "radius": 1e-3}}],
              "mesh.refine[0].size", False),
             ([{"size": 1e-3, "near": {"group": "end_x9"}, "distance": 0.01}],
              "mesh.refine[0].near.group", True)]
    for refine, key, late in cases:
        (tmp_path / "s.toml").write_text(dump_toml(_spec(refine)))
        r = run_fxcb(["reduce", "s.toml", "--out", "out.h5", "--no-xdmf"], tmp_path)
        assert r.returncode == 2, r.stderr[-2000:]
        line = error_line(r.stderr, late=late)
        assert line.startswith(f"fxcb: error: {key}:"), line
        assert not (tmp_path / "out.h5").exists()


# --------------------------------------------------------------------- the sizes

def _mesh_sizes() -> tuple[np.ndarray, np.ndarray]:
    """(centroids (n, 3), mean edge length (n,)) of the current model's cells."""
    import gmsh

    dim = gmsh.model.getDimension()
    tags, xyz, _ = gmsh.model.mesh.getNodes()
    pos = np.empty((int(tags.max()) + 1, 3))
    pos[tags] = xyz.reshape(-1, 3)
    types, _, conn = gmsh.model.mesh.getElements(dim)
    corners = dim + 1
    nodes_per = len(conn[0]) // len(gmsh.model.mesh.getElements(dim)[1][0])
    cells = np.asarray(conn[0]).reshape(-1, nodes_per)[:, :corners]
    p = pos[cells]
    edges = [np.linalg.norm(p[:, i] - p[:, j], axis=1)
             for i in range(corners) for j in range(i + 1, corners)]
    return p.mean(axis=1), np.mean(edges, axis=0)


def _build_rod2d(refine: list[dict], size: float = 0.02):
    from fxcb.pipeline.prechecks import refinements
    from geometry.confine import build

    s = specmod.parse(_spec(refine, size=size, order=1))
    refs = refinements(s)
    build("rod2d", {}, size, 1, (), {}, refs)
    return _mesh_sizes()


@pytest.mark.parametrize("region, inside", [
    ({"ball": {"centre": [0.2, 0.0], "radius": 0.008}},
     lambda c: np.hypot(c[:, 0] - 0.2, c[:, 1]) < 0.005),
    ({"box": {"min": [0.1, -0.01], "max": [0.14, 0.01]}},
     lambda c: (np.abs(c[:, 0] - 0.12) < 0.015)),
    ({"cylinder": {"centre": [0.3, 0.0], "axis": [0, 1], "radius": 0.01}},
     lambda c: np.abs(c[:, 0] - 0.3) < 0.007),
    ({"near": {"group": "end_xL"}, "distance": 0.05},
     lambda c: c[:, 0] > 0.4572 - 0.005),
])
def test_a_built_in_part_is_meshed_at_the_refined_size(region, inside):
    """rod2d (L = 0.4572 m, h = 4.6 mm) at mesh.size 20 mm with 2 mm in the region: the
    cells inside have the refined size, those far from it mesh.size (h-bounded).
    """
    centroids, h = _build_rod2d([{"size": 0.002, **region}])
    sel = inside(centroids)
    assert sel.sum() > 3
    assert 0.5 * 0.002 < float(np.median(h[sel])) < 1.6 * 0.002, np.median(h[sel])
    far = np.abs(centroids[:, 0] - 0.02) < 0.01         # near x = 0, away from every region
    assert float(np.median(h[far])) > 5 * 0.002


def test_near_grows_linearly_to_mesh_size():
    """near end_x0, s = 1 mm, d = 0.1 m, H = 20 mm: h(δ) = s + (H − s) δ / d, checked at
    δ = 25 and 50 mm (within the targets' factor).
    """
    centroids, h = _build_rod2d([{"size": 0.001, "near": {"group": "end_x0"},
                                  "distance": 0.1}])
    for x in (0.025, 0.05):
        want = 0.001 + (0.02 - 0.001) * x / 0.1
        got = float(np.median(h[np.abs(centroids[:, 0] - x) < want / 2]))
        assert 0.6 * want < got < 1.5 * want, (x, got, want)


def test_a_region_outside_the_part_is_a_warning(tmp_path):
    (tmp_path / "s.toml").write_text(dump_toml(_spec(
        [{"size": 0.001, "ball": {"centre": [2.0, 0.0], "radius": 0.01}}])))
    r = run_fxcb(["reduce", "s.toml", "--out", "out.h5", "--no-xdmf"], tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "fxcb: warning: mesh.refine[0]: the region lies outside" in r.stderr


# --------------------------------------------------------------------- the units

def _step_spec(system: str) -> dict:
    mm = system == "mm-t-s"
    k = 1e3 if mm else 1.0
    return {
        "name": "bracket", "units": {"system": system},
        "geometry": {"kind": "file", "path": str(STEP)},
        "mesh": {"size": 0.008 * k, "order": 1, "refine": [
            {"size": "1 mm", "near": {"cylinder": {"radius": "6 mm", "axis": [0, 0, 1],
                                                   "near": [0.015 * k, 0.02 * k, 0.0]}},
             "distance": "10 mm"},
            {"size": 0.002 * k, "ball": {"centre": [0.05 * k, 0.0, 0.0], "radius": 0.01 * k}},
        ]},
        "material": {"youngs_modulus": "210 GPa", "poissons_ratio": 0.3,
                     "density": "7850 kg/m^3"},
        "interfaces": {"left": {"cylinder": {"radius": "6 mm", "axis": [0, 0, 1],
                                             "near": [0.015 * k, 0.02 * k, 0.0]}}},
        "reference": {"conditions": ["left.ux", "left.uy", "left.uz", "left.rx",
                                     "left.ry", "left.rz"]},
    }


@pytest.mark.slow
def test_si_and_mm_give_the_same_refined_step_mesh_up_to_scale():
    """The bracket STEP with a distance field from its left bore (a shape query) and a
    ball: the mm-t-s mesh is the SI mesh times 1000, node for node (a STEP is meshed in
    metres; sizes and regions are converted with it), and the refinement is there.
    """
    import gmsh

    import geometry
    from fxcb.pipeline.prechecks import refinements
    from geometry.params import spec_params

    meshes = {}
    for system in ("SI", "mm-t-s"):
        s = specmod.parse(_step_spec(system))
        refs = refinements(s)
        assert refs[0].faces                        # the bore's faces, resolved
        params = spec_params("file", s.geometry.as_dict(), system)
        geometry.build("file", params, s.mesh.size, 1, (), refs)
        meshes[system] = gmsh.model.mesh.getNodes()[1].reshape(-1, 3)
        centroids, h = _mesh_sizes()
        unit = 1e3 if system == "mm-t-s" else 1.0
        bore = np.hypot(centroids[:, 0] - 0.015 * unit, centroids[:, 1] - 0.02 * unit)
        assert float(np.median(h[bore < 0.0065 * unit])) < 1.6e-3 * unit
    si, mm = meshes["SI"], meshes["mm-t-s"]
    assert si.shape == mm.shape
    np.testing.assert_allclose(mm, 1e3 * si, rtol=0, atol=1e-9 * 1e3 * np.abs(si).max())
    geometry.build("file", spec_params("file", {"path": str(STEP)}, "SI"), 0.008, 1, ())
    assert gmsh.model.mesh.getNodes()[1].size < si.size / 2


# --------------------------------------------------------------------- the budget

def test_the_estimate_is_on_the_low_side_and_the_real_count_is_checked(monkeypatch):
    """The estimate before meshing (geometry.refine.refined_cells) stays below the
    DOFs of the mesh gmsh makes; a memory between the two passes the estimate and is
    refused by the check after meshing (naming mesh.refine); one below both is refused
    before meshing (naming the refinement's size).
    """
    from fxcb import budget
    from geometry.refine import Refinement, refined_cells

    ref = [{"size": 0.0005, "ball": {"centre": [0.2, 0.0], "radius": 0.02}}]
    centroids, _ = _build_rod2d(ref)
    import gmsh

    real = 2 * len(gmsh.model.mesh.getNodes()[0])
    box = gmsh.model.getBoundingBox(-1, -1)
    r = Refinement(size=0.0005, region="ball", centre=(0.2, 0.0), radius=0.02)
    fill = 1.0
    base = fill * (box[3] - box[0]) * (box[4] - box[1]) / 0.02 ** 2
    cells = base + refined_cells([r], box, 2, fill, 0.02, [0.0])[0]
    estimate = 2 * budget.NODES_PER_CELL[(2, 1)] * cells
    assert estimate < real
    per_dof = budget.BYTES_PER_DOF[(2, 1)]
    between = math.sqrt(estimate * real) * per_dof / 1e9
    monkeypatch.setenv(budget.ENV, repr(between))
    with pytest.raises(ValueError, match=r"^mesh\.refine: the refined mesh has"):
        _build_rod2d(ref)
    monkeypatch.setenv(budget.ENV, repr(0.5 * estimate * per_dof / 1e9))
    with pytest.raises(ValueError, match=r"^mesh\.refine\[0\]\.size: the refined mesh would"):
        _build_rod2d(ref)


# --------------------------------------------------------------------- K_t

def _kt(tmp_path: Path, refine: bool) -> float:
    """K_tn of examples/plate_hole.toml (W = 50, d = 25, t = 5 mm, F = 25 kN) by
    ``fxcb static``: the hole's largest principal stress over F / ((W − d) t).
    """
    import tomllib

    data = tomllib.loads(PLATE.read_text())
    data["geometry"]["path"] = str(PLATE.parent / data["geometry"]["path"])
    if not refine:
        del data["mesh"]["refine"]
    (tmp_path / "p.toml").write_text(dump_toml(data))
    r = subprocess.run([sys.executable, "-m", "fxcb", "static", "p.toml", "--loads",
                        str(PLATE_LOADS), "--json", "--out", "o"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=600, check=False)
    assert r.returncode == 0, r.stderr[-2000:]
    rows = {g["group"]: g for g in json.loads(r.stdout)["cases"][0]["groups"]}
    return rows["hole"]["max_principal"] / (25e3 / ((0.05 - 0.025) * 0.005))


@pytest.mark.slow
def test_kt_of_the_strip_with_a_hole_converges_to_the_handbook_value(tmp_path):
    """K_tn at d/W = 0.5 against Peterson's eq. (4.1) (Pilkey & Pilkey 3rd ed.,
    Howland's strip), 2 + 0.284 (1 − d/W) − 0.600 (1 − d/W)² + 1.32 (1 − d/W)³ = 2.1570.

    With the example's refinement (0.4 mm at the hole's edge, mesh.size 10 mm) within
    1 %: the convergence study (benchmarks/kt_refine.py,
    results/benchmarks/kt_refine.txt) has +0.77, +0.70, +0.54, +0.58 % at 0.78, 0.39,
    0.20 and 0.10 mm, i.e. it has settled at 2.169 (±0.03 %) and the mesh's part at
    0.4 mm is below 0.2 %; the rest is the handbook fit's distance from the converged
    elasticity value (Howland's own 4.32 × 0.5 = 2.160 and Roark's fit 2.1589 lie
    0.1 % from Peterson's; a strip twice as long moves K_t by 0.03 %); 1 % bounds
    both.  Without refinement, at the same mesh.size, the study has −17 %: more than
    5 % off.
    """
    ref = 2 + 0.284 * 0.5 - 0.600 * 0.5 ** 2 + 1.32 * 0.5 ** 3
    refined = _kt(tmp_path, True)
    assert abs(refined / ref - 1) < 0.01, refined
    plain = _kt(tmp_path, False)
    assert abs(plain / ref - 1) > 0.05, plain


def test_near_a_shape_query_on_a_geo_part():
    """near = {nearest = [...]} on the strip's .geo: the query picks the hole's edge
    (the curve through the point) before meshing, and the cells at the hole have the
    refined size while the ends keep mesh.size.
    """
    import tomllib

    import geometry
    from fxcb.pipeline.prechecks import refinements
    from geometry.params import spec_params

    data = tomllib.loads(PLATE.read_text())
    data["geometry"]["path"] = str(PLATE.parent / data["geometry"]["path"])
    data["mesh"] = {"size": 0.01, "order": 1, "refine": [
        {"size": 0.001, "near": {"nearest": [0.2, 0.0125]}, "distance": 0.005}]}
    s = specmod.parse(data)
    refs = refinements(s)
    assert refs[0].faces
    geometry.build("file", spec_params("file", s.geometry.as_dict(), "SI"), 0.01, 1, (),
                   refs)
    centroids, h = _mesh_sizes()
    rim = np.abs(np.hypot(centroids[:, 0] - 0.2, centroids[:, 1]) - 0.0125) < 0.001
    assert 0.5e-3 < float(np.median(h[rim])) < 1.6e-3
    ends = (centroids[:, 0] < 0.05) | (centroids[:, 0] > 0.35)
    assert float(np.median(h[ends])) > 5e-3
