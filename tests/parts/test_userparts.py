"""A user's own parts in a spec: interfaces chosen by shape, .geo parameters, grid-id
interfaces of a matrix model, and a sweep whose mode families cross.

Reference values: closed forms of a rectangular cantilever (Euler–Bernoulli,
β₁L = 1.8751: f = β₁² / (2π L²) √(E I / (ρ A)) in each bending plane; tip compliances
L³/(3 E I) and L/(E A); mass ρ L w h), and the same spec written with physical groups
instead of shape queries (the same mesh must give the same frequencies bit for bit).
"""
from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from paths import ROOT

from fxcb import spec as specmod
from fxcb.spec import SpecError

CONROD = ROOT / "examples" / "isection_conrod.toml"
BAR = ROOT / "examples" / "bar_geo.toml"
BRACKET = ROOT / "examples" / "bracket_step.toml"


def _data(path: Path) -> dict:
    return tomllib.loads(path.read_text())


# ----------------------------------------------------------------------------- spec


def test_shape_and_parameters_round_trip():
    d = _data(CONROD)
    d["interfaces"]["small"] = {"cylinder": {"radius": "10 mm", "axis": [0, 0, 2],
                                             "near": [0, 0, 0]}}
    d["interfaces"]["big"] = {"nearest": [0.14, 0.022, 0.0], "coupling": "averaging"}
    d["geometry"]["parameters"] = {"shank_width": 0.02}
    s = specmod.parse(d, str(CONROD))
    small = s.interface("small").shape
    assert small.radius == 0.01 and small.axis == (0.0, 0.0, 1.0)   # "10 mm" → m; unit axis
    assert s.geometry.file_parameters == {"shank_width": 0.02}
    assert specmod.parse(specmod.to_dict(s), str(CONROD)) == s


@pytest.mark.parametrize("change, message", [
    (lambda d: d["interfaces"]["small"].update(cylinder={"radius": 0.01, "axis": [0, 0, 1]}),
     "interfaces.small: give exactly one of 'group' (a physical group), 'at' (a point), "
     "'cylinder' (a shape query) and 'nearest' (the face nearest a point), got both"),
    (lambda d: d["interfaces"].update(small={"cylinder": {"radius": 0.01, "axes": [0, 0, 1]}}),
     "interfaces.small.cylinder.axes: unknown key (did you mean 'axis'?)"),
    (lambda d: d["interfaces"].update(small={"cylinder": {"radius": -1, "axis": [0, 0, 1]}}),
     "interfaces.small.cylinder.radius: must be positive"),
    (lambda d: d["interfaces"].update(small={"grids": [1, 2]}),
     "interfaces.small.grids: not used by geometry.kind = 'file'"),
    (lambda d: d["geometry"].update(parameters={"shank_width": "wide"}),
     "geometry.parameters.shank_width: expected a number"),
    (lambda d: d["geometry"].update(path="parts/../parts/isection_conrod.geo",
                                    parameters=[1]),
     "geometry.parameters: expected a table"),
])
def test_spec_errors_name_the_key(change, message):
    d = _data(CONROD)
    change(d)
    with pytest.raises(SpecError) as info:
        specmod.parse(d, str(CONROD))
    assert str(info.value).startswith(message), str(info.value)


def test_matrices_spec_errors(tmp_path):
    k = tmp_path / "k.mtx"
    k.write_text("")
    base = {"geometry": {"kind": "matrices", "stiffness": str(k)},
            "interfaces": {"A": {"grids": [1, 2, 3]}},
            "reference": {"conditions": ["A.ux", "A.uy", "A.uz", "A.rx", "A.ry", "A.rz"]}}
    s = specmod.parse(base)
    assert s.mesh is None and s.material is None and s.interface("A").grids == (1, 2, 3)
    with_points = specmod.parse({**base, "output": {"points": [7, 3]}})
    assert with_points.output.grids == (7, 3) and with_points.output.points == ()
    assert specmod.parse(specmod.to_dict(with_points)) == with_points
    cases = [
        ({"mesh": {"size": 1.0}}, 'mesh: not used by geometry.kind = "matrices"'),
        ({"interfaces": {"A": {"grids": [1, 1]}}}, "interfaces.A.grids: grid 1 is listed twice"),
        ({"interfaces": {"A": {"group": "x"}}}, "interfaces.A.group: not used by geometry.kind"),
        ({"output": {"points": [[0, 0, 0]]}}, "output.points[0]: a matrix model's output "
                                               "points are grid ids"),
        ({"output": {"stress": True}}, 'output.stress: a matrix model (geometry.kind = '
                                       '"matrices") has no elements to recover stresses in'),
        ({"output": {"prestress": True}}, "output.prestress: a matrix model"),
        ({"geometry": {"kind": "matrices", "stiffnes": str(k)}},
         "geometry.stiffnes: unknown key for kind 'matrices' (did you mean 'stiffness'?)"),
        ({"geometry": {"kind": "matrices", "stiffness": str(k), "dofs_per_node": 4}},
         "geometry.dofs_per_node: must be 3 or 6"),
    ]
    for change, message in cases:
        with pytest.raises(SpecError) as info:
            specmod.parse({**base, **change})  # type: ignore[dict-item]  # a table of the test's own
        assert str(info.value).startswith(message), str(info.value)


def test_sweep_integer_keys_and_parameter_keys():
    from fxcb.cli.sweep import _range

    assert _range("mesh.order=1:2:2")[1].tolist() == [1, 2]
    assert _range("reduction.modes=4:10:4")[1].tolist() == [4, 6, 8, 10]
    with pytest.raises(ValueError, match="reduction.modes is an integer key"):
        _range("reduction.modes=4:5:3")
    from fxcb.cli.sweep import axis_label

    assert axis_label("geometry.length", "mm-t-s") == "geometry.length [mm]"
    assert axis_label("material.youngs_modulus", "SI") == "material.youngs_modulus [Pa]"
    assert axis_label("reduction.modes", "SI") == "reduction.modes"
    d = specmod.with_overrides(_data(BAR), {"geometry.parameters.height": 0.02})
    assert d["geometry"]["parameters"]["height"] == 0.02
    with pytest.raises(SpecError, match="'geometry.parameters.height' is not a table"):
        specmod.with_overrides(_data(BAR), {"geometry.parameters.height.x": 1.0})


# ----------------------------------------------------------------------- before meshing


@pytest.mark.slow
def test_shape_and_parameter_errors_come_before_meshing(monkeypatch):
    """The queries are resolved on the merged file: a wrong radius, an unknown .geo
    parameter (with a suggestion), a misspelt or cell group and an output point
    outside the body are reported without meshing (geometry.build is made to fail if
    it is reached)."""
    import geometry
    from fxcb.pipeline.component import build_component

    def no_mesh(*_a, **_k):
        raise AssertionError("meshed before the spec was checked")

    monkeypatch.setattr(geometry, "build", no_mesh)
    d = _data(CONROD)
    d["interfaces"]["big"] = {"cylinder": {"radius": 0.021, "axis": [0, 0, 1]}}
    with pytest.raises(ValueError, match=r"^interfaces\.big\.cylinder: no face matches radius "
                                         r"0\.021.*29: r 0\.022"):
        build_component(specmod.parse(d, str(CONROD)))
    d = _data(CONROD)
    d["geometry"]["parameters"] = {"shank_widht": 0.02}
    with pytest.raises(ValueError, match=r"^geometry\.parameters\.shank_widht: is not a "
                                         r"parameter.*did you mean 'shank_width'"):
        build_component(specmod.parse(d, str(CONROD)))
    d = _data(CONROD)
    d["geometry"]["parameters"] = {"shank_width": 0.5}
    with pytest.raises(ValueError, match=r"geometry\.parameters\.shank_width = 0\.5 is above"):
        build_component(specmod.parse(d, str(CONROD)))
    d = _data(CONROD)
    d["interfaces"]["small"] = {"group": "small_ent"}
    with pytest.raises(ValueError, match=r"^interfaces\.small\.group: no physical group "
                                         r"'small_ent' in .*did you mean 'small_end'"):
        build_component(specmod.parse(d, str(CONROD)))
    d = _data(CONROD)
    d["interfaces"]["small"] = {"group": "body"}
    with pytest.raises(ValueError, match=r"^interfaces\.small\.group: physical group 'body' "
                                         r"has dimension 3"):
        build_component(specmod.parse(d, str(CONROD)))
    d = _data(CONROD)
    d["output"]["points"] = [[0.07, 0.0, 0.0], [0.5, 0.0, 0.0]]
    with pytest.raises(ValueError, match=r"^output\.points\[1\]: point \(0\.5, 0\.0, 0\.0\) "
                                         r"lies outside the body"):
        build_component(specmod.parse(d, str(CONROD)))


def _bracket_mm() -> dict:
    """examples/bracket_step.toml in mm-t-s: every length × 1e3, given as plain numbers
    in millimetres (the material's unit strings convert themselves)."""
    d = _data(BRACKET)
    d["units"] = {"system": "mm-t-s"}
    d["mesh"]["size"] = 4.0
    d["interfaces"]["left"]["cylinder"] = {"radius": 6, "axis": [0, 0, 1], "near": [15, 20, 0]}
    d["interfaces"]["right"]["cylinder"] = {"radius": 6, "axis": [0, 0, 1],
                                            "near": [85, 20, 0]}
    return d


@pytest.mark.slow
def test_step_shapes_and_points_in_mm_before_meshing():
    """An mm-t-s spec's shape queries and output points are compared with the STEP in
    millimetres (the plate is 100 × 40 × 8 mm with bores of 6 mm at x = 15, 85 mm;
    examples/parts/make_parts.py): the bores are the reader's surface_7/8, a point on
    the plate is inside, one 50 mm beyond its end is outside."""
    from fxcb.pipeline.prechecks import file_faces

    d = _bracket_mm()
    d["output"]["points"] = [[100, 20, 4]]
    faces = file_faces(specmod.parse(d, str(BRACKET)))
    assert dict(faces.surfaces) == {"left": ("surface_7",), "right": ("surface_8",)}
    d["output"]["points"] = [[50, 20, 4], [150, 20, 4]]
    with pytest.raises(ValueError, match=r"^output\.points\[1\]: point \(150\.0, "):
        file_faces(specmod.parse(d, str(BRACKET)))


@pytest.mark.slow
def test_step_wrong_radius_in_mm_is_refused_in_mm(tmp_path):
    """A radius matching no bore of the mm spec: exit 2 before meshing, one line naming
    the key, listing the file's bores in millimetres (r 6), nothing written."""
    import subprocess
    import sys

    from adversarial.helpers import dump_toml

    d = _bracket_mm()
    d["interfaces"]["left"]["cylinder"]["radius"] = 6.5
    d["geometry"]["path"] = str(ROOT / "examples" / "parts" / "bracket.step")
    d["output"]["file"] = str(tmp_path / "out.h5")
    spec = tmp_path / "bracket_mm.toml"
    spec.write_text(dump_toml(d))
    out = subprocess.run([sys.executable, "-m", "fxcb", "reduce", str(spec)],
                         capture_output=True, text=True, timeout=120)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2 and len(lines) == 1, out.stderr
    assert lines[0].startswith("fxcb: error: interfaces.left.cylinder: no face matches "
                               "radius 6.5")
    assert "7: r 6, axis (0, 0, 1) through (15, 20, 4)" in lines[0]
    assert not list(tmp_path.glob("out*"))


@pytest.mark.slow
def test_step_in_mm_reduces_like_si():
    """The bracket in mm-t-s is the SI bracket scaled: the STEP is meshed in metres and
    the nodes scaled, so the frequencies agree to round-off of the two assemblies
    (1e-6 relative: far above the measured 1e-11, far below any change of the mesh,
    which moves them by 1e-3)."""
    from fxcb.pipeline.component import build_component

    si = build_component(specmod.load(BRACKET), prestress=False)
    mm = build_component(specmod.parse(_bracket_mm(), str(BRACKET)), prestress=False)
    assert [i.group for i in mm.interfaces] == [i.group for i in si.interfaces]
    np.testing.assert_allclose(mm.frequencies_hz, si.frequencies_hz, rtol=1e-6)
    np.testing.assert_allclose([i.position[0] for i in mm.interfaces],
                               [1e3 * i.position[0] for i in si.interfaces], rtol=1e-6)


@pytest.mark.slow
def test_face_shared_with_other_faces_is_refused(tmp_path):
    """A chosen face that sits in a physical group with other faces cannot be told
    apart on the mesh: an error naming the group, before meshing."""
    from fxcb.pipeline.prechecks import file_faces

    geo = (ROOT / "examples" / "parts" / "bar.geo").read_text()
    geo = geo.replace('Physical Surface("tip") = {tip()};',
                      'Physical Surface("ends") = {root(), tip()};')
    geo = geo.replace('Physical Surface("root") = {root()};\n', "")
    (tmp_path / "bar.geo").write_text(geo)
    d = _data(BAR)
    d["geometry"]["path"] = str(tmp_path / "bar.geo")
    d["interfaces"] = {"root": {"nearest": [0.0, 0.0, 0.0]},
                       "tip": {"nearest": [0.2, 0.0, 0.0]}}
    with pytest.raises(ValueError, match=r"interfaces\.root: face \d+ is in physical group "
                                         r"'ends' with faces not chosen"):
        file_faces(specmod.parse(d, str(BAR)))


@pytest.mark.slow
def test_shape_interfaces_give_the_group_spec():
    """Cylinders chosen by radius and axis are the bores the .geo's groups name: the
    same mesh, the same T, the same frequencies (bit for bit); a face in no group
    (the nearest one) gets a group of its own."""
    from fxcb.pipeline.component import build_component

    d = _data(CONROD)
    d["mesh"] = {"size": 0.008, "order": 1}
    d["reduction"]["modes"] = 6
    by_group = build_component(specmod.parse(d, str(CONROD)), prestress=False)
    d["interfaces"]["small"] = {"cylinder": {"radius": 0.010, "axis": [0, 0, 1]}}
    d["interfaces"]["big"] = {"cylinder": {"radius": "22 mm", "axis": [0, 0, -1]}}
    by_shape = build_component(specmod.parse(d, str(CONROD)), prestress=False)
    assert np.array_equal(by_group.frequencies_hz, by_shape.frequencies_hz)
    assert [i.group for i in by_shape.interfaces] == ["small_end", "big_end"]
    d["interfaces"]["big"] = {"group": "big_end"}
    d["interfaces"]["small"] = {"nearest": [-0.019, 0.0, 0.0]}        # the small boss
    boss = build_component(specmod.parse(d, str(CONROD)), prestress=False)
    assert boss.interfaces[0].group == "face_21"
    assert boss.interfaces[0].position[0] == pytest.approx(-0.0049, abs=2e-4)  # its centroid


# ------------------------------------------------------------------------------ sweep


@pytest.fixture(scope="module")
def bar_sweep(tmp_path_factory):
    import contextlib
    import io

    from fxcb.cli import main

    out = tmp_path_factory.mktemp("bar")
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["sweep", str(BAR), "--set", "geometry.parameters.height=0.012:0.028:4",
                     "--out", str(out), "--json", "--save-models"]) == 0
    return json.loads(buf.getvalue())["rows"], out


@pytest.mark.slow
def test_sweep_families_follow_each_bending_plane(bar_sweep):
    """The clamped bar's first two modes bend in z (∝ h) and in y (∝ w); they cross at
    h = w.  The families keep their plane: family 1 follows the closed form of the
    z-plane, family 2 that of the y-plane, at every point, while the sorted f1, f2
    swap.  Tolerance 1.5 %: the 3D solid departs from Euler–Bernoulli by shear and
    rotary inertia, (1 + E/(κG)) (r_g / L)² · O(1) with r_g = max(w, h)/√12, L/r_g ≥ 25:
    ≈ 0.5 % here, plus the rigid root face (measured differences −0.4 % to +0.3 %)."""
    rows, _ = bar_sweep
    s = specmod.load(BAR)
    e, rho = s.material.youngs_modulus, s.material.density
    p = s.geometry.file_parameters
    length, w = p["length"], p["width"]

    def cantilever(thickness):     # bending across ``thickness``: I/A = thickness²/12
        return 1.8751**2 / (2 * math.pi * length**2) * math.sqrt(e / rho) * thickness / math.sqrt(12)

    h = np.array([r["geometry.parameters.height"] for r in rows])
    fam1 = np.array([r["family1_hz"] for r in rows])
    fam2 = np.array([r["family2_hz"] for r in rows])
    np.testing.assert_allclose(fam1, [cantilever(x) for x in h], rtol=0.015)
    np.testing.assert_allclose(fam2, cantilever(w), rtol=0.015)
    assert [r["family1_mode"] for r in rows] == [1, 1, 2, 2]      # the order swaps …
    assert min(r[f"family{k}_mac"] for r in rows for k in (1, 2)) > 0.99   # … the shape not
    f1 = np.array([r["f1_hz"] for r in rows])      # sorted: z-plane, then y-plane past h = w
    assert np.array_equal(f1, np.concatenate([fam1[:2], fam2[2:]]))


@pytest.mark.slow
def test_sweep_mass_compliance_and_models(bar_sweep):
    """Mass ρ L w h exactly (a box meshed exactly); tip compliances of the clamped bar
    against L/(EA) and L³/(3EI) + L/(κGA) (Timoshenko, κ = 5/6): within 2 %, the
    stiffening of the rigid root face that holds the Poisson contraction (measured
    −0.5 % axial, −0.8 % bending).  One model file per point."""
    from fxcb import modelio

    rows, _ = bar_sweep
    s = specmod.load(BAR)
    e, nu, rho = s.material.youngs_modulus, s.material.poissons_ratio, s.material.density
    p = s.geometry.file_parameters
    length, w = p["length"], p["width"]
    g = e / (2 * (1 + nu))
    for r in rows:
        h = r["geometry.parameters.height"]
        area = w * h
        assert r["mass_kg"] == pytest.approx(rho * length * area, rel=1e-9)
        assert r["compliance_root.uz_m_per_N"] == 0.0            # held by the conditions
        assert r["compliance_tip.ux_m_per_N"] == pytest.approx(length / (e * area), rel=0.02)
        uz = length**3 / (3 * e * w * h**3 / 12) + length / (5 / 6 * g * area)
        uy = length**3 / (3 * e * h * w**3 / 12) + length / (5 / 6 * g * area)
        assert r["compliance_tip.uz_m_per_N"] == pytest.approx(uz, rel=0.02)
        assert r["compliance_tip.uy_m_per_N"] == pytest.approx(uy, rel=0.02)
        body = modelio.load(r["model"])
        assert np.array_equal(body.frequencies_hz[:2], sorted([r["f1_hz"], r["f2_hz"]]))


# ------------------------------------------------------------------------------ scenes


def _scene(extra_motion: str = 'rate_profile = "constant"\nrate = 100.0', model: str = "") -> str:
    spec = ROOT / "examples" / "extended_rod3d.toml"
    return (f'name = "s"\n[model]\n{model or f"spec = {json.dumps(str(spec))}"}\n'
            f'[motion]\nkind = "rotation"\njoint = "O"\n{extra_motion}\n'
            '[time]\nend = "2 ms"\nstep = "0.01 ms"\n'
            '[[loads]]\nat = "A"\nforce = ["0.6 kN", 0, 0]\n'
            '[output]\npoints = ["A"]\n')


def test_spec_and_scene_read_units_from_one_table():
    """A length unit string is the same number in a spec (SI) and in a scene: both
    read fxcb.tomlread.UNITS.  Reference: the SI prefixes (c = 1e-2, m = 1e-3,
    u = 1e-6), exact in decimal, rounded once to the float."""
    from decimal import Decimal

    from fxcb.spec.values import UNITS as SPEC_UNITS
    from fxcb.spec.values import ValueReader
    from fxcb.tomlread import UNITS, si_value

    # the spec converts by powers of ten (exact): each of its factors is one
    assert all(UNITS[d][u] == Decimal(1).scaleb(e) for u, (d, e) in SPEC_UNITS.items())
    reader = ValueReader("<test>")
    for unit, exp in (("m", 0), ("cm", -2), ("mm", -3), ("um", -6)):
        text = f"12.5 {unit}"
        expected = float(Decimal("12.5").scaleb(exp))
        assert reader.unit_string(text, "k", "length") == expected
        assert si_value(text, "length") == expected


def test_scene_values_take_unit_strings():
    """"2 ms" = 0.002 s, "600 rpm" = 600 · 2π / 60 rad/s, "0.6 kN" = 600 N (SI)."""
    from fxcb.scene.spec import parse

    s = parse(tomllib.loads(_scene('rate_profile = "constant"\nrate = "600 rpm"')))
    assert s.end == pytest.approx(0.002, rel=1e-15) and s.step == pytest.approx(1e-5, rel=1e-15)
    assert s.motion.rate.rate == pytest.approx(600 * 2 * math.pi / 60, rel=1e-15)
    assert s.loads[0].force == (600.0, 0.0, 0.0)
    with pytest.raises(SpecError, match=r"^motion\.rate: wrong units: 'm' is a length unit"):
        parse(tomllib.loads(_scene('rate_profile = "constant"\nrate = "600 m"')))


def test_scene_tables_take_unit_strings_exactly():
    """A load table in ms and a rate table in ms and rpm give the same scene as the SI
    one, float for float: "1.5 ms" is the float 0.0015 (decimal scaling, as in specs);
    "600 rpm" = 600 · 2π/60 = 20π rad/s, written here as 20π to 16 digits
    (20 × 3.14159265358979323846… = 62.8318530717958647…), "300 rpm" = 10π."""
    from fxcb.scene.spec import parse

    load = ('\nprofile = "table"\ntable = [[{t0}, 0], [{t1}, 1.0], [{t2}, 0.25]]\n')
    rate = 'rate_profile = "table"\nrate_table = [[0, 0], [{t1}, {w1}], [{t2}, {w2}]]'

    def scene(t0, t1, t2, w1, w2):
        text = _scene(rate.format(t1=t1, t2=t2, w1=w1, w2=w2))
        return parse(tomllib.loads(text.replace('force = ["0.6 kN", 0, 0]\n', 'force = '
                                                '["0.6 kN", 0, 0]' + load.format(
                                                    t0=t0, t1=t1, t2=t2))))

    si = scene("0.0", "0.0015", "0.002", "31.41592653589793", "62.83185307179586")
    mixed = scene('"0 s"', '"1.5 ms"', '"2 ms"', '"300 rpm"', '"600 rpm"')
    assert si.loads[0].profile.table == ((0.0, 0.0), (0.0015, 1.0), (0.002, 0.25))
    assert si.motion.rate.table[2] == (0.002, 62.83185307179586)
    assert mixed == si                        # every field, exactly
    damped = parse(tomllib.loads(_scene() + '[damping]\nrayleigh = ["2 1/s", "10 us"]\n'))
    assert damped.damping.rayleigh == (2.0, 1e-5)            # α [1/s], β [s]: "10 us" = 1e-5
    with pytest.raises(SpecError, match=r"^damping\.rayleigh: wrong units: 'us' is a time "
                                        r"unit, expected an inverse time unit"):
        parse(tomllib.loads(_scene() + '[damping]\nrayleigh = ["10 us", "2 1/s"]\n'))
    with pytest.raises(SpecError) as info:    # the wrong dimension names the entry
        scene("0.0", '"1.5 rpm"', "0.002", "1.0", "2.0")
    assert str(info.value).startswith("loads[0].table[1][0]: wrong units: 'rpm' is a rate "
                                      "unit, expected a time unit"), str(info.value)


@pytest.mark.parametrize("motion, message", [
    ('rate_profile = "constant"\nrate = 100.0\nramp_time = 0.5',
     'motion.ramp_time: a constant rate profile has no ramp; use rate_profile = "ramp" or '
     '"spin-up" with it'),
    ('rate_profile = "constant"\nrate = 100.0\nramp_tme = 0.5',
     "motion.ramp_tme: unknown key (did you mean 'ramp_time'?)"),
])
def test_scene_messages(motion, message):
    from fxcb.scene.spec import parse

    with pytest.raises(SpecError) as info:
        parse(tomllib.loads(_scene(motion)))
    assert str(info.value).startswith(message), str(info.value)


def test_scene_on_a_spec_sets_its_modes(tmp_path):
    from fxcb.scene.spec import parse

    s = parse(tomllib.loads(_scene().replace("[model]\n", "[model]\nmodes = 4\n")))
    assert s.model.modes == 4 and s.model.spec is not None
    model = tmp_path / "m.h5"
    model.write_bytes(b"")
    with pytest.raises(SpecError, match=r"model\.modes: a model file has its modes"):
        parse(tomllib.loads(_scene(model=f"file = {json.dumps(str(model))}\nmodes = 4")))


# ---------------------------------------------------------------------------- examples


@pytest.mark.slow
def test_file_kind_examples_reduce():
    """The .msh and .step examples: the meshed bar's first two modes against the
    cantilever closed forms of each plane (β₁L = 1.8751; 1.5 % as for the .geo bar:
    shear, rotary inertia and the rigid root face), and the STEP plate's bores found by
    shape as the reader's per-face groups."""
    from fxcb.pipeline.component import build_component

    msh = build_component(specmod.load(ROOT / "examples" / "bar_msh.toml"), prestress=False)
    e, rho, length = 2.1e11, 7850.0, 0.2
    for f, t in zip(msh.frequencies_hz[:2], (0.012, 0.02), strict=True):
        ref = 1.8751**2 / (2 * math.pi * length**2) * math.sqrt(e / rho) * t / math.sqrt(12)
        assert f == pytest.approx(ref, rel=0.015)
    step = build_component(specmod.load(ROOT / "examples" / "bracket_step.toml"),
                           prestress=False)
    assert [i.group for i in step.interfaces] == ["surface_7", "surface_8"]
    centre = [i.position[0] for i in step.interfaces]
    # the bore's surface-mesh centroid is on its axis up to the mesh's asymmetry
    # (measured 3e-3 of the radius): 1e-2 of the 6 mm radius
    np.testing.assert_allclose(centre, [0.015, 0.085], atol=1e-2 * 0.006)
    assert all(not c.failures for c in step.reduced.checks)
