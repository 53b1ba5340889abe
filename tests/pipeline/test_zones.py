"""Stress zones ``[zones.NAME]``: node sets resolved after meshing, stored in the model
file, and used by ``fxcb fatigue --zone``, ``fxcb static``'s maxima table and a scene's
``output.groups``.

Oracles (none of them is fxcb's zone code):

* a box zone is the numpy selection lo − τ ≤ x ≤ hi + τ (τ = 1e-9 × the bounding-box
  diagonal, the documented rule) over the node coordinates read back from the file;
  the boxes are placed off the nodes' planes, so the selection does not hang on τ;
* ``surface = true`` on the plane-stress strip (rod2d: the rectangle 0 ≤ x ≤ L,
  |y| ≤ h/2 of the spec) is the set of nodes on its four sides, |x| or |x − L| or
  ||y| − h/2| below 1e-9 L (the sides are straight, their nodes exact up to round-off);
* a facet-group zone equals the stored surface group of the same name, a cell-group
  zone of the one cell group ("body") is every node;
* a cylinder zone on the STEP bracket is the set of nodes at distance r = 6 mm from the
  bore's axis (P2 nodes are placed on the CAD bore: 1e-6 r; the next nodes off it are
  an element, ~4 mm, away);
* mm-t-s against SI: a STEP part is meshed in metres and scaled, so the mm-t-s zones
  must hold exactly the SI node indices; the strip (rod2d), which gmsh meshes in the
  spec's units (not scale-invariant in the interior), is checked against its own
  coordinates, node counts and the outline;
* fatigue with ``--zone`` is the full run's damage at the zone's nodes: each node's
  history is counted alone, so restricting the nodes changes nothing but the
  round-off of the blocked product σ = Σ q_j σ_j (1e-12 relative);
* the maxima per zone of ``fxcb static`` are the maxima of the written von Mises field
  over the numpy box selection.
"""
from __future__ import annotations

import copy
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from paths import ROOT

pytest.importorskip("dolfinx")
h5py = pytest.importorskip("h5py")

from fxcb import modelio  # noqa: E402
from fxcb import spec as S  # noqa: E402
from fxcb.pipeline.component import build_component, to_body  # noqa: E402
from fxcb.tomlread import SpecError  # noqa: E402

L, H = 0.4572, 5.499e-3
BOX = {"min": [0.1003, -1.0], "max": [0.2001, 0.0011]}
SN = """[sn]
unit = "MPa"
slope = 5.0
reference_stress = 100.0
reference_cycles = 2e6
"""


def _rod2d() -> dict:
    data = tomllib.loads((ROOT / "examples" / "extended_rod2d.toml").read_text())
    return S.with_overrides(data, {"mesh.size": 2.75e-3, "reduction.modes": 3,
                                   "output.stress": True})


def _with_zones(data: dict) -> dict:
    data = copy.deepcopy(data)
    data["zones"] = {"mid": {"box": copy.deepcopy(BOX)}, "skin": {"surface": True},
                     "tip": {"group": "end_xL"}, "all": {"group": "body"}}
    return data


def _box(xyz: np.ndarray, lo, hi) -> np.ndarray:
    tol = 1e-9 * float(np.linalg.norm(xyz.max(axis=0) - xyz.min(axis=0)))
    return np.flatnonzero(np.all((xyz >= np.asarray(lo) - tol) & (xyz <= np.asarray(hi) + tol),
                                 axis=1))


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    body = to_body(build_component(S.parse(_with_zones(_rod2d()))))
    path = modelio.write(body, tmp_path_factory.mktemp("zones") / "rod.h5")
    return path, modelio.load(path)


def _fxcb(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "fxcb", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)


def _one_line_exit_2(run, *words, late=True):
    """Exit 2 and one ``fxcb: error:`` line naming ``words`` (progress lines aside;
    ``late`` False: found before meshing, no progress line either)."""
    from adversarial.helpers import error_line

    assert run.returncode == 2, (run.returncode, run.stderr)
    line = error_line(run.stderr, late=late)
    for w in words:
        assert w in line, line
    return line


# --------------------------------------------------------------------------- spec

@pytest.mark.parametrize("zones, key", [
    ({"a b": {"surface": True}}, "zones.a b"),
    ({"body": {"surface": True}}, "zones.body"),
    ({"z": {}}, "zones.z"),
    ({"z": {"surface": True, "group": "end_xL"}}, "zones.z"),
    ({"z": {"surface": False}}, "zones.z.surface"),
    ({"z": {"box": {"min": [0.2, 0.0], "max": [0.1, 1.0]}}}, "zones.z.box.max[0]"),
    ({"z": {"box": {"min": [0.0, 0.0, 0.0], "max": [0.1, 1.0, 1.0]}}}, "zones.z.box.min"),
    ({"z": {"box": {"min": [0.0, 0.0]}}}, "zones.z.box.max"),
    ({"z": {"box": {"min": [0.0, 0.0], "max": [1, 1], "mid": [0, 0]}}}, "zones.z.box.mid"),
    ({"z": {"nearest": [0.1, 0.0]}}, "zones.z.nearest"),
    ({"z": {"grup": "end_xL"}}, "zones.z.grup"),
    ({"z": "end_xL"}, "zones.z"),
])
def test_bad_zone_tables_name_the_key(zones, key):
    data = _rod2d()
    data["zones"] = zones
    with pytest.raises(SpecError) as err:
        S.parse(data)
    assert str(err.value).startswith(key + ":"), str(err.value)
    assert "\n" not in str(err.value)


def test_zones_round_trip_through_to_dict_and_units():
    """to_dict/parse keep the zones; a box in mm strings is the SI box (decimal scaling)."""
    spec = S.parse(_with_zones(_rod2d()))
    assert S.parse(S.to_dict(spec)) == spec
    assert [z.selector for z in spec.zones] == ["box", "surface", "group", "group"]
    data = _rod2d()
    data["zones"] = {"mid": {"box": {"min": ["100.3 mm", "-1 m"], "max": ["200.1 mm",
                                                                         "1.1 mm"]}}}
    assert S.parse(data).zones[0].box == ((0.1003, -1.0), (0.2001, 0.0011))


def test_reduce_reports_the_zones(tmp_path):
    """``fxcb reduce --json`` gives each zone's node count, that of the written file."""
    spec = tmp_path / "s.toml"
    _write_toml(spec, _with_zones(_rod2d()))
    run = _fxcb("reduce", spec, "--out", tmp_path / "m.h5", "--json", "--no-xdmf")
    assert run.returncode == 0, run.stderr
    body = modelio.load(tmp_path / "m.h5")
    out = json.loads(run.stdout)
    assert out["zones"] == {k: int(v.size) for k, v in body.zones.items()}
    assert list(out["zones"]) == ["mid", "skin", "tip", "all"]
    assert "zones" in out["timings_s"]


def test_bad_box_exits_2_from_the_cli(tmp_path):
    data = _with_zones(_rod2d())
    data["zones"]["mid"]["box"]["max"][0] = 0.0
    spec = tmp_path / "s.toml"
    _write_toml(spec, data)
    _one_line_exit_2(_fxcb("reduce", spec, "--out", tmp_path / "m.h5"), "zones.mid.box.max[0]",
                     late=False)
    assert not (tmp_path / "m.h5").exists()


# --------------------------------------------------------------------------- node sets

def test_box_zone_is_the_numpy_selection(model):
    _, body = model
    xyz = body.node_coordinates
    expected = _box(xyz, BOX["min"], BOX["max"])
    assert 0 < expected.size < xyz.shape[0]
    np.testing.assert_array_equal(body.zones["mid"], expected)
    # no node lies within 1e-6 of the box's planes: τ does not decide the set
    assert np.array_equal(expected, _box(xyz, np.add(BOX["min"], 1e-7),
                                         np.subtract(BOX["max"], 1e-7)))


def test_surface_zone_is_the_strip_outline(model):
    _, body = model
    x, y = body.node_coordinates.T
    tol = 1e-9 * L
    on = (np.abs(x) < tol) | (np.abs(x - L) < tol) | (np.abs(np.abs(y) - H / 2) < tol)
    np.testing.assert_array_equal(body.zones["skin"], np.flatnonzero(on))


def test_group_zones_are_the_facet_group_and_all_cells(model):
    _, body = model
    np.testing.assert_array_equal(body.zones["tip"], body.surface_groups["end_xL"])
    np.testing.assert_array_equal(body.zones["all"], np.arange(body.node_coordinates.shape[0]))


def test_zones_are_stored_with_units_and_selectors(model):
    path, _ = model
    with h5py.File(path) as f:
        assert f.attrs["schema_version"] == 4
        ds = f["zones/mid"]
        assert ds.dtype == np.int64 and ds.attrs["unit"] == "none"
        assert ds.attrs["length_unit"] == "m"
        assert json.loads(ds.attrs["selector"]) == {"box": BOX}


def test_mm_t_s_zones_select_the_same_nodes(model):
    """The same strip and zones written in mm-t-s (every length a metre string, so the
    values are the SI ones × 1000 exactly).  gmsh does not mesh the interior of the
    two identically (its mesh is not scale-invariant to the last node), so the check
    is: each zone is the numpy selection on its own coordinates with the box × 1000;
    the zones hold as many nodes as in SI; and the outline's nodes (whose placement
    on the straight sides is the same) are the SI ones × 1000."""
    _, si = model
    data = _with_zones(_rod2d())
    data["units"] = {"system": "mm-t-s"}
    for k in ("length", "height", "thickness"):
        data["geometry"][k] = f"{data['geometry'][k]} m"
    data["mesh"]["size"] = "2.75 mm"
    data["material"] = {"youngs_modulus": "206.8 GPa", "poissons_ratio": 0.3,
                        "density": "7840 kg/m^3"}
    for i in data["interfaces"].values():
        i["at"] = [f"{c} m" for c in i["at"]]
    data["zones"]["mid"]["box"] = {k: [f"{c} m" for c in v] for k, v in BOX.items()}
    mm = to_body(build_component(S.parse(data)))
    xyz = mm.node_coordinates
    np.testing.assert_array_equal(mm.zones["mid"], _box(xyz, np.multiply(BOX["min"], 1e3),
                                                        np.multiply(BOX["max"], 1e3)))
    assert {k: v.size for k, v in mm.zones.items()} == {k: v.size for k, v in si.zones.items()}
    np.testing.assert_allclose(xyz[mm.zones["skin"]] / 1e3,
                               si.node_coordinates[si.zones["skin"]], rtol=0, atol=1e-12 * L)


def test_a_model_without_zones_has_none(tmp_path):
    body = to_body(build_component(S.parse(_rod2d())))
    assert body.zones == {}
    path = modelio.write(body, tmp_path / "m.h5")
    with h5py.File(path) as f:
        assert "zones" not in f
    assert modelio.load(path).zones == {}


def _write_toml(path: Path, data: dict) -> None:
    from adversarial.helpers import dump_toml

    path.write_text(dump_toml(data))


@pytest.mark.parametrize("zone, words", [
    ({"box": {"min": [0.1, 0.01], "max": [0.2, 0.02]}}, ("zones.z:", "no node")),
    ({"group": "end_xl"}, ("zones.z.group:", "end_xL")),
])
def test_empty_zone_and_unknown_group_exit_2(tmp_path, zone, words):
    data = _rod2d()
    data["zones"] = {"z": zone}
    spec = tmp_path / "s.toml"
    _write_toml(spec, data)
    _one_line_exit_2(_fxcb("reduce", spec, "--out", tmp_path / "m.h5"), *words)
    assert not (tmp_path / "m.h5").exists()


def test_a_zone_named_like_a_group_exits_2(tmp_path):
    data = _rod2d()
    data["zones"] = {"end_xL": {"surface": True}}
    spec = tmp_path / "s.toml"
    _write_toml(spec, data)
    _one_line_exit_2(_fxcb("reduce", spec, "--out", tmp_path / "m.h5"), "zones.end_xL:",
                     "physical group")


# --------------------------------------------------------------------------- consumers

def _history(tmp_path, body):
    r = body.stress_shapes.shape[2]
    rng = np.random.default_rng(7)
    t = np.arange(401) / 40.0
    q = 1e-3 * rng.standard_normal((t.size, r)).cumsum(axis=0) / 10
    hist = tmp_path / "q.csv"
    np.savetxt(hist, np.column_stack([t, q]), delimiter=",")
    sn = tmp_path / "sn.toml"
    sn.write_text(SN)
    return hist, sn


def test_fatigue_zone_is_the_full_result_on_the_zone(model, tmp_path):
    path, body = model
    hist, sn = _history(tmp_path, body)
    full = _fxcb("fatigue", path, hist, "--sn", sn, "--out", tmp_path / "full" / "d", "--json")
    assert full.returncode == 0, full.stderr
    part = _fxcb("fatigue", path, hist, "--sn", sn, "--out", tmp_path / "part" / "d", "--json",
                 "--zone", "mid", "--zone", "tip")
    assert part.returncode == 0, part.stderr
    with h5py.File(tmp_path / "full" / "d.h5") as f:
        d_full = f["field_000"][()]
    with h5py.File(tmp_path / "part" / "d.h5") as f:
        d_part = f["field_000"][()]
    union = np.union1d(body.zones["mid"], body.zones["tip"])
    assert union.size < d_full.size
    # the same numbers up to the round-off of the blocked σ = Σ q_j σ_j (the node
    # blocks differ: measured 6e-16 relative)
    np.testing.assert_allclose(d_part[union], d_full[union], rtol=1e-12, atol=0)
    outside = np.setdiff1d(np.arange(d_full.size), union)
    assert np.all(np.isnan(d_part[outside]))
    out = json.loads(part.stdout)
    assert out["evaluated_nodes"] == union.size
    for z in out["zones"]:
        nodes = body.zones[z["zone"]]
        top = d_full[nodes].max()
        assert z["nodes"] == nodes.size
        assert z["max_damage"] == pytest.approx(top, rel=1e-12)
        assert z["node"] in nodes and d_full[z["node"]] == pytest.approx(top, rel=1e-12)
        assert z["position"] == body.node_coordinates[z["node"]].tolist()
    rows = (tmp_path / "part" / "d_hotspots.csv").read_text().splitlines()
    assert rows[0].endswith(",zone")
    for zone in ("mid", "tip"):
        mine = [r.split(",") for r in rows[1:] if r.endswith("," + zone)]
        assert len(mine) == min(10, body.zones[zone].size)
        nodes = [int(c[1]) for c in mine]
        assert set(nodes) <= set(body.zones[zone].tolist())
        assert nodes[0] == next(z["node"] for z in out["zones"] if z["zone"] == zone)


def test_fatigue_unknown_zone_exits_2_listing_the_zones(model, tmp_path):
    path, body = model
    hist, sn = _history(tmp_path, body)
    line = _one_line_exit_2(_fxcb("fatigue", path, hist, "--sn", sn, "--out",
                                  tmp_path / "o" / "d", "--zone", "mdi"), "--zone", "'mdi'",
                            late=False)
    for name in body.zones:
        assert name in line
    assert not (tmp_path / "o").exists()


def test_scene_group_maxima_take_zones(model):
    """The scene's ``output.groups`` reduction over a zone: max over the zone's nodes of
    the von Mises stress formed here from σ = Σ_j p_j σ_j (plane stress,
    σ_vM² = σxx² − σxx σyy + σyy² + 3 σxy²)."""
    from fxcb.scene.stress import group_maxima

    _, body = model
    rng = np.random.default_rng(3)
    p = rng.standard_normal((4, body.stress_shapes.shape[2])) * 1e-3
    cols, vals = group_maxima(body, ("mid", "end_xL"), p)
    assert cols[:2] == ["mid.max_von_mises", "mid.max_principal"]
    s = np.einsum("nvr,tr->tnv", body.stress_shapes[body.zones["mid"]], p)
    vm = np.sqrt(s[..., 0] ** 2 - s[..., 0] * s[..., 1] + s[..., 1] ** 2 + 3 * s[..., 2] ** 2)
    np.testing.assert_allclose(vals[:, 0], vm.max(axis=1), rtol=1e-12)
    with pytest.raises(ValueError, match=r"output\.groups: no surface group 'mdi' .*; "
                                         r"zones: all, mid, skin, tip\)"):
        group_maxima(body, ("mdi",), p)


@pytest.mark.slow
def test_static_maxima_per_zone_are_the_field_maxima(tmp_path):
    data = _with_zones(_rod2d())
    data["load_cases"] = [{"name": "tip", "forces": [{"interface": "A", "force": [0.0, -10.0]}]}]
    spec = tmp_path / "s.toml"
    _write_toml(spec, data)
    run = _fxcb("static", spec, "--out", tmp_path / "st", "--json", timeout=600)
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    rows = {r["group"]: r for r in out["cases"][0]["groups"]}
    assert {"mid", "skin", "tip", "all", "end_xL", "body"} <= set(rows)
    xdmf = (tmp_path / "st.xdmf").read_text()
    with h5py.File(tmp_path / "st.h5") as f:
        xyz = f["geometry"][()][:, :2]
        name = _dataset_of(xdmf, "von_mises")
        vm = f[name][()].ravel()
    mid = _box(xyz, BOX["min"], BOX["max"])
    assert rows["mid"]["nodes"] == mid.size
    assert rows["mid"]["von_mises"] == pytest.approx(vm[mid].max(), rel=1e-12)
    assert rows["all"]["von_mises"] == pytest.approx(vm.max(), rel=1e-12)


def _dataset_of(xdmf: str, field: str) -> str:
    import re

    m = re.search(rf'Name="{field}".*?:/(\S+?)<', xdmf, flags=re.S)
    assert m, xdmf[:2000]
    return m.group(1)


def _bracket(system: str = "SI") -> tuple[dict, Path]:
    """The STEP bracket with three zones, every length in the spec's unit system."""
    path = ROOT / "examples" / "bracket_step.toml"
    data = tomllib.loads(path.read_text())
    data = S.with_overrides(data, {"mesh.size": 0.008, "reduction.modes": 2,
                                   "output.stress": True})
    k = 1e3 if system == "mm-t-s" else 1.0
    data["zones"] = {"bore": {"cylinder": {"radius": 0.006 * k, "axis": [0, 0, 1],
                                           "near": [0.085 * k, 0.02 * k, 0.0]}},
                     "bottom": {"nearest": [0.05 * k, 0.02 * k, 0.0]},
                     "web": {"box": {"min": [0.0303 * k, -1.0 * k, -1.0 * k],
                                     "max": [0.0701 * k, 1.0 * k, 1.0 * k]}}}
    if system == "mm-t-s":
        data["units"] = {"system": "mm-t-s"}
        data["mesh"]["size"] = 8.0
        for i in data["interfaces"].values():
            i["cylinder"]["near"] = [1e3 * c for c in i["cylinder"]["near"]]
    return data, path


@pytest.fixture(scope="module")
def bracket():
    data, path = _bracket()
    return to_body(build_component(S.parse(data, source=str(path))))


@pytest.mark.slow
def test_shape_zones_on_a_step_part_are_the_nodes_on_the_faces(bracket):
    """The bracket (examples/bracket_step.toml; a 100 × 40 × 8 mm plate with two 6 mm
    bores): a ``cylinder`` zone on the right bore, the same faces as interface
    ``right`` (a zone may share them), is the set of nodes at 6 mm from the bore's axis
    (P2 nodes lie on the CAD bore: measured 5e-17 m; the nearest other node is 1.5 mm
    off it); a ``nearest`` zone at a point of the plate's bottom is every node of the
    plane z = 0."""
    body = bracket
    x = body.node_coordinates
    dist = np.hypot(x[:, 0] - 0.085, x[:, 1] - 0.02)
    bore = np.flatnonzero(np.abs(dist - 0.006) < 1e-6 * 0.006)
    assert bore.size > 0
    np.testing.assert_array_equal(body.zones["bore"], bore)
    np.testing.assert_array_equal(body.zones["bottom"], np.flatnonzero(np.abs(x[:, 2]) < 1e-12))
    np.testing.assert_array_equal(body.zones["web"], _box(x, [0.0303, -1, -1], [0.0701, 1, 1]))
    # a CalculiX deck's node set can be a zone
    from fxcb.modelio.calculix import mesh_from_body

    np.testing.assert_array_equal(mesh_from_body(body, {"BORE": "bore"}).node_sets["BORE"], bore)


@pytest.mark.slow
def test_step_zones_in_mm_t_s_are_the_si_zones(bracket):
    """A STEP part is meshed in metres whatever the spec's units and then scaled
    (geometry.fromfile), so the mm-t-s spec has the SI mesh × 1000: its zones, every
    length written in mm, hold exactly the SI zones' node indices."""
    data, path = _bracket("mm-t-s")
    mm = to_body(build_component(S.parse(data, source=str(path))))
    np.testing.assert_allclose(mm.node_coordinates / 1e3, bracket.node_coordinates, rtol=0,
                               atol=1e-12)
    assert sorted(mm.zones) == sorted(bracket.zones)
    for name, nodes in bracket.zones.items():
        np.testing.assert_array_equal(mm.zones[name], nodes)


@pytest.mark.parametrize("zones, words", [
    ({"z": {"group": "surface_99"}}, ("zones.z.group:", "'surface_99'")),
    ({"surface_1": {"surface": True}}, ("zones.surface_1:", "physical group")),
])
def test_file_zone_groups_fail_before_meshing(tmp_path, zones, words):
    """On a file part the zones' names and groups are checked on the merged file, before
    any mesh (no progress line; exit 2, one line)."""
    data, path = _bracket()
    data["geometry"]["path"] = str(path.parent / data["geometry"]["path"])
    data["zones"] = zones
    spec = tmp_path / "s.toml"
    _write_toml(spec, data)
    _one_line_exit_2(_fxcb("reduce", spec, "--out", tmp_path / "m.h5"), *words, late=False)
    assert not (tmp_path / "m.h5").exists()
