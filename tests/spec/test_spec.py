"""Component spec (fxcb.spec): parsing, validation messages, units, overrides.

Numbers are the spec's own (the example files, or values chosen here); unit factors
are exact powers of ten (SI definitions of mm, GPa, g/cm^3, t/mm^3)."""
from __future__ import annotations

import copy
import json
import math

import pytest
from paths import EXAMPLES as EXAMPLE_DIR

from fxcb import spec
from fxcb.spec import SpecError

# Component specs only: scene files (fxcb simulate) have a [model] table.
EXAMPLES = sorted(p for p in EXAMPLE_DIR.glob("*.toml")
                  if "\n[model]" not in "\n" + p.read_text())
# an example that names no file beside it (it can be copied to another directory)
PLAIN = next(p for p in EXAMPLES if 'kind = "file"' not in p.read_text())


def base() -> dict:
    """A valid 3D spec (the extended rod), as TOML would give it."""
    return {
        "name": "rod",
        "geometry": {"kind": "rod3d", "length": 0.4572, "radius": 3.175e-3},
        "mesh": {"size": 3.175e-3, "order": 2},
        "material": {"youngs_modulus": 2.068e11, "poissons_ratio": 0.3,
                     "density": 7840},
        "interfaces": {"O": {"at": [0, 0, 0]}, "A": {"at": [0.3048, 0, 0]}},
        "reference": {"conditions": ["O.ux", "O.uy", "O.uz", "O.rx", "A.uy", "A.uz"]},
        "reduction": {"method": "improved-cb-2", "fixed_interface_modes": 20,
                      "modes": 12},
        "output": {"points": [[0.1524, 0, 0], [0.4572, 0, 0]]},
    }


def base2d() -> dict:
    d = base()
    d["geometry"] = {"kind": "rod2d", "length": 0.4572, "height": 5.5e-3,
                     "thickness": 5.8e-3}
    d["interfaces"] = {"O": {"at": [0, 0]}, "A": {"at": [0.3048, 0]}}
    d["reference"] = {"conditions": ["O.ux", "O.uy", "A.uy"]}
    d["output"] = {"points": [[0.1524, 0]]}
    return d


def _set(d: dict, dotted: str, value) -> dict:
    """Set (or with `...` delete) a nested key without any schema check."""
    *path, last = dotted.split(".")
    node = d
    for p in path:
        node = node[p]
    if value is ...:
        del node[last]
    else:
        node[last] = value
    return d


# --------------------------------------------------------------------- valid specs

@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_examples_parse_and_round_trip(path):
    s = spec.load(path)
    assert s.name == path.stem
    assert s.source == str(path)
    d = spec.to_dict(s)
    json.dumps(d)  # JSON-serialisable
    assert spec.parse(d, source=s.source) == s
    assert spec.parse(json.loads(json.dumps(d)), source=s.source) == s


def test_expected_examples_present():
    assert {p.stem for p in EXAMPLES} >= {
        "extended_rod3d", "simply_supported_rod3d", "extended_rod2d",
        "simply_supported_rod2d", "conrod3d", "conrod2d"}


def test_default_spec_is_the_extended_rod3d():
    path = spec.default_spec_path()
    assert path.name == "extended_rod3d.toml" and path.is_file()
    s = spec.load(path)
    assert s.geometry == spec.GeometrySpec("rod3d", (("length", 0.4572),
                                                    ("radius", 3.175e-3)))
    assert s.geometry.param("length") == 0.4572
    assert s.geometry.as_dict() == {"length": 0.4572, "radius": 3.175e-3}
    assert s.material == spec.MaterialSpec(2.068e11, 0.3, 7840.0)
    assert s.mesh == spec.MeshSpec(3.175e-3, 2)
    assert [i.name for i in s.interfaces] == ["O", "A"]
    assert s.interface("A").at == (0.3048, 0.0, 0.0)
    assert s.interface("A").coupling == "rigid" and s.interface("A").node is None
    assert s.reference.conditions == ("O.ux", "O.uy", "O.uz", "O.rx", "A.uy", "A.uz")
    assert s.reference.nodal()[4] == ("A", "uy")
    assert s.reduction == spec.ReductionSpec("improved-cb-2", 20, 12, "mumps-cholesky")  # type: ignore[arg-type]  # a method word: the spec converts it
    assert s.output.points == ((0.1524, 0.0, 0.0), (0.4572, 0.0, 0.0))
    assert s.output.file == "results/extended_rod3d.h5" and s.output.xdmf
    assert s.units.system == "SI" and s.dim == 3


def test_defaults():
    d = base()
    del d["name"], d["mesh"]["order"], d["reduction"], d["output"]
    s = spec.parse(d)
    assert s.name == "component" and s.source == "<spec>"
    assert s.mesh.order == 2
    assert s.reduction == spec.ReductionSpec()
    assert s.reduction.method == "improved-cb-2"
    assert s.reduction.fixed_interface_modes == 20 and s.reduction.modes is None
    assert s.reduction.retained_modes is None
    assert s.output == spec.OutputSpec("results/component.h5", (), True)
    assert s.units == spec.UnitsSpec("SI")
    assert all(i.coupling == "rigid" for i in s.interfaces)


def test_name_defaults_to_file_stem(tmp_path):
    path = tmp_path / "my_rod.toml"
    path.write_text(PLAIN.read_text().replace('name = "', '# name = "'))
    s = spec.load(path)
    assert s.name == "my_rod" and s.output.file.startswith("results/")


def test_types_are_frozen_tuples():
    s = spec.parse(base())
    assert isinstance(s.interfaces, tuple) and isinstance(s.output.points, tuple)
    assert isinstance(s.interfaces[0].at, tuple)
    assert all(isinstance(x, float) for x in s.interfaces[0].at)
    with pytest.raises(AttributeError):
        s.mesh.size = 1.0  # type: ignore[misc]
    hash(s)


def test_normal_modes_mean_axis_needs_no_interfaces():
    d = base()
    del d["interfaces"]
    d["output"] = {}
    d["reference"] = {"conditions": "mean-axis"}
    d["reduction"] = {"method": "normal-modes"}
    s = spec.parse(d)
    assert s.interfaces == () and s.reference.mean_axis and s.reference.nodal() == ()
    assert s.reduction.retained_modes == spec.NORMAL_MODES_DEFAULT_MODES == 10
    assert spec.parse(spec.to_dict(s)) == s


def test_group_interfaces_averaging_and_node():
    d = base()
    d["interfaces"] = {"O": {"group": "left", "coupling": "averaging",
                             "node": [0, 0, 0.01]},
                       "A": {"at": [0.3, 0, 0], "node": ["300 mm", 0, 0]}}
    s = spec.parse(d)
    assert s.interface("O") == spec.InterfaceSpec("O", "left", None, "averaging",
                                                  (0.0, 0.0, 0.01))
    assert s.interface("A").node == (0.3, 0.0, 0.0)
    assert spec.parse(spec.to_dict(s)) == s


def test_file_geometry_resolves_relative_to_spec(tmp_path):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "part.msh").write_text("")
    d = base()
    d["geometry"] = {"kind": "file", "path": "meshes/part.msh"}
    d["reference"] = {"conditions": ["O.ux", "O.uy", "O.rz"]}
    source = str(tmp_path / "part.toml")
    s = spec.parse(d, source=source)
    assert s.geometry.param("path") == str(tmp_path / "meshes" / "part.msh")
    assert s.geometry.dim is None and s.dim == 3
    assert spec.parse(spec.to_dict(s), source=source) == s
    assert spec.parse(spec.to_dict(s)).geometry == s.geometry  # absolute path kept
    d["geometry"]["path"] = "meshes/missing.msh"
    with pytest.raises(SpecError, match=r"^geometry\.path: file not found: .*missing"):
        spec.parse(d, source=source)


def test_file_geometry_points_must_agree_in_dimension(tmp_path):
    (tmp_path / "part.msh").write_text("")
    d = base()
    d["geometry"] = {"kind": "file", "path": str(tmp_path / "part.msh")}
    d["output"] = {"points": [[0.1, 0]]}
    with pytest.raises(SpecError, match=r"^output\.points\[0\]: expected 3 coordinates "
                                        r"\(like interfaces\.O\.at\)"):
        spec.parse(d)


# --------------------------------------------------------------------- units

def _in_any_system(d: dict) -> dict:
    """The base's mesh size, section radius and material as unit strings, valid in
    every unit system (plain SI numbers in an mm-t-s spec are refused as unit slips:
    E = 2e11 MPa; a radius of 3.175e-3 mm would be a thousandth of the mesh size)."""
    d["mesh"]["size"] = f"{d['mesh']['size']} m"
    if "radius" in d["geometry"]:
        d["geometry"]["radius"] = f"{d['geometry']['radius']} m"
    d["material"].update(youngs_modulus="206.8 GPa", density="7840 kg/m^3")
    return d


@pytest.mark.parametrize("key, text, system, expected", [
    ("geometry.length", "457.2 mm", "SI", 0.4572),
    ("geometry.length", "45.72cm", "SI", 0.4572),
    ("geometry.radius", "3175 um", "SI", 3.175e-3),
    ("geometry.length", "0.4572 m", "mm-t-s", 457.2),
    ("geometry.length", "457.2 mm", "mm-t-s", 457.2),
    ("mesh.size", "3.175 mm", "SI", 3.175e-3),
    ("material.youngs_modulus", "206.8 GPa", "SI", 2.068e11),
    ("material.youngs_modulus", "206800 MPa", "SI", 2.068e11),
    ("material.youngs_modulus", "2.068e8 kPa", "SI", 2.068e11),
    ("material.youngs_modulus", "2.068e11 Pa", "SI", 2.068e11),
    ("material.youngs_modulus", "210000 N/mm^2", "SI", 2.1e11),
    ("material.youngs_modulus", "206.8 GPa", "mm-t-s", 206800.0),
    ("material.density", "7840 kg/m^3", "SI", 7840.0),
    ("material.density", "7.84 g/cm^3", "SI", 7840.0),
    ("material.density", "7.84e-9 t/mm^3", "SI", 7840.0),
    ("material.density", "7840 kg/m^3", "mm-t-s", 7.84e-9),
])
def test_unit_strings_convert(key, text, system, expected):
    d = _set(_in_any_system(base()), key, text)
    d["units"] = {"system": system}
    section, name = key.split(".")
    s = spec.parse(d)
    value = (s.geometry.param(name) if section == "geometry"
             else getattr(getattr(s, section), name))
    assert value == expected  # decimal scaling: exactly the float of the literal


def test_plain_numbers_are_in_the_spec_unit_system():
    d = _in_any_system(base())
    d["units"] = {"system": "mm-t-s"}
    d["geometry"]["length"] = 457.2
    s = spec.parse(d)
    assert s.geometry.param("length") == 457.2 and s.units.system == "mm-t-s"
    assert spec.parse(spec.to_dict(s)) == s


def test_coordinates_accept_length_strings():
    d = base()
    d["interfaces"]["A"]["at"] = ["304.8 mm", 0, "0 m"]
    assert spec.parse(d).interface("A").at == (0.3048, 0.0, 0.0)


# --------------------------------------------------------------------- validation

def _interfaces_list(d):
    d["interfaces"] = [{"at": [0, 0, 0]}]


# (id, mutation of base(), message prefix, text the message must contain)
CASES = [
    # unknown keys, with suggestions
    ("top", lambda d: d.update(nmae="x"), "nmae: unknown key", "did you mean 'name'"),
    ("mesh", lambda d: _set(d, "mesh.sise", 1e-3), "mesh.sise: unknown key",
     "did you mean 'size'"),
    ("material", lambda d: _set(d, "material.youngs_modulos", 1.0),
     "material.youngs_modulos: unknown key", "'youngs_modulus'"),
    ("interface", lambda d: _set(d, "interfaces.O.grup", "x"),
     "interfaces.O.grup: unknown key", "'group'"),
    ("reduction", lambda d: _set(d, "reduction.metod", "cb"),
     "reduction.metod: unknown key", "'method'"),
    ("output", lambda d: _set(d, "output.pionts", []), "output.pionts: unknown key",
     "'points'"),
    ("units", lambda d: d.update(units={"sytem": "SI"}), "units.sytem: unknown key",
     "'system'"),
    ("reference", lambda d: _set(d, "reference.condition", []),
     "reference.condition: unknown key", "'conditions'"),
    ("geometry param", lambda d: _set(d, "geometry.lenght", 1.0),
     "geometry.lenght: unknown key for kind 'rod3d'", "'length'"),
    ("param of other kind", lambda d: _set(d, "geometry.height", 1.0),
     "geometry.height: unknown key for kind 'rod3d'", "valid: kind, length, radius"),
    ("cuts", lambda d: _set(d, "geometry.cuts", [0.1]), "geometry.cuts: not a spec key",
     "interfaces"),
    # wrong types
    ("str for number", lambda d: _set(d, "mesh.size", "abc"), "mesh.size: expected a number",
     "got string 'abc'"),
    ("bool for number", lambda d: _set(d, "mesh.size", True), "mesh.size: expected a number",
     "boolean"),
    ("bool for modulus", lambda d: _set(d, "material.youngs_modulus", False),
     "material.youngs_modulus: expected a number", "boolean"),
    ("float for order", lambda d: _set(d, "mesh.order", 2.0), "mesh.order: expected an integer",
     "float"),
    ("bool for order", lambda d: _set(d, "mesh.order", True), "mesh.order: expected an integer",
     "boolean"),
    ("float for n_fixed", lambda d: _set(d, "reduction.fixed_interface_modes", 20.0),
     "reduction.fixed_interface_modes: expected an integer", "float"),
    ("str for modes", lambda d: _set(d, "reduction.modes", "12"),
     "reduction.modes: expected an integer", "string"),
    ("list for table", lambda d: d.update(geometry=[1, 2]), "geometry: expected a table",
     "array"),
    ("str for table", lambda d: d.update(mesh="fine"), "mesh: expected a table", "string"),
    ("number for interface", lambda d: _set(d, "interfaces.O", 3),
     "interfaces.O: expected a table", "integer"),
    ("list for interfaces", _interfaces_list, "interfaces: expected a table", "array"),
    ("str for nu", lambda d: _set(d, "material.poissons_ratio", "0.3"),
     "material.poissons_ratio: expected a number", "string"),
    ("int for bool", lambda d: _set(d, "output.xdmf", 1), "output.xdmf: expected a boolean",
     "integer"),
    ("group not str", lambda d: d["interfaces"].update(O={"group": 3}),
     "interfaces.O.group: expected a physical group name", "integer"),
    ("at not array", lambda d: _set(d, "interfaces.O.at", "0,0,0"),
     "interfaces.O.at: expected an array", "string"),
    ("coordinate not number", lambda d: _set(d, "interfaces.A.at", [0, True, 0]),
     "interfaces.A.at[1]: expected a number", "boolean"),
    ("points not array", lambda d: _set(d, "output.points", "end"),
     "output.points: expected an array", "string"),
    ("name not str", lambda d: d.update(name=3), "name: expected a non-empty string",
     "integer"),
    ("name with slash", lambda d: d.update(name="a/b"), "name: must be a plain name", "a/b"),
    ("file not str", lambda d: _set(d, "output.file", 5), "output.file: expected a file path",
     "integer"),
    ("conditions not array", lambda d: _set(d, "reference.conditions", 5),
     "reference.conditions: expected an array", "integer"),
    ("condition not str", lambda d: _set(d, "reference.conditions", ["O.ux", 1]),
     "reference.conditions[1]: expected a string", "integer"),
    # values
    ("zero size", lambda d: _set(d, "mesh.size", 0), "mesh.size: must be positive", "0"),
    ("negative length", lambda d: _set(d, "geometry.length", -0.1),
     "geometry.length: must be positive", "-0.1"),
    ("negative length str", lambda d: _set(d, "geometry.radius", "-3 mm"),
     "geometry.radius: must be positive", "-3 mm"),
    ("inf size", lambda d: _set(d, "mesh.size", math.inf), "mesh.size: must be a finite",
     "inf"),
    ("nan radius", lambda d: _set(d, "geometry.radius", math.nan),
     "geometry.radius: must be a finite", "nan"),
    ("huge str", lambda d: _set(d, "geometry.radius", "1e999 m"),
     "geometry.radius: must be a finite", "1e999"),
    ("nan coordinate", lambda d: _set(d, "output.points", [[0, math.nan, 0]]),
     "output.points[0][1]: must be a finite", "nan"),
    ("zero modulus", lambda d: _set(d, "material.youngs_modulus", 0),
     "material.youngs_modulus: must be positive", "0"),
    ("negative density", lambda d: _set(d, "material.density", -7840),
     "material.density: must be positive", "-7840"),
    ("nu 0.5", lambda d: _set(d, "material.poissons_ratio", 0.5),
     "material.poissons_ratio: must lie strictly between -1 and 0.5", "got 0.5"),
    ("nu -1", lambda d: _set(d, "material.poissons_ratio", -1),
     "material.poissons_ratio: must lie strictly between -1 and 0.5", "got -1"),
    ("nu nan", lambda d: _set(d, "material.poissons_ratio", math.nan),
     "material.poissons_ratio: must be a finite", "nan"),
    ("order 3", lambda d: _set(d, "mesh.order", 3), "mesh.order: must be 1 or 2", "3"),
    ("order 0", lambda d: _set(d, "mesh.order", 0), "mesh.order: must be 1 or 2", "0"),
    ("n_fixed negative", lambda d: _set(d, "reduction.fixed_interface_modes", -1),
     "reduction.fixed_interface_modes: must be >= 0", "-1"),
    ("modes zero", lambda d: _set(d, "reduction.modes", 0),
     "reduction.modes: must be positive", "0"),
    ("method", lambda d: _set(d, "reduction.method", "imporved-cb-2"),
     "reduction.method: unknown method 'imporved-cb-2'", "did you mean 'improved-cb-2'"),
    ("solver", lambda d: _set(d, "reduction.solver", "mumps-chol"),
     "reduction.solver: unknown solver", "'mumps-cholesky'"),
    ("coupling", lambda d: _set(d, "interfaces.O.coupling", "rigd"),
     "interfaces.O.coupling: unknown coupling 'rigd'", "did you mean 'rigid'"),
    ("units system", lambda d: d.update(units={"system": "si"}),
     "units.system: unknown unit system 'si'", "did you mean 'SI'"),
    ("kind", lambda d: _set(d, "geometry.kind", "rod"),
     "geometry.kind: unknown geometry kind 'rod'", "did you mean 'rod"),
    ("at too short", lambda d: _set(d, "interfaces.A.at", [0.3, 0]),
     "interfaces.A.at: expected 3 coordinates", "got 2"),
    ("at too long", lambda d: _set(d, "interfaces.A.at", [0.3, 0, 0, 0]),
     "interfaces.A.at: expected 3 coordinates", "got 4"),
    ("node wrong length", lambda d: _set(d, "interfaces.A.node", [0.3]),
     "interfaces.A.node: expected 3 coordinates", "got 1"),
    ("point wrong length", lambda d: _set(d, "output.points", [[0.1, 0]]),
     "output.points[0]: expected 3 coordinates", "got 2"),
    ("both group and at", lambda d: _set(d, "interfaces.O.group", "left"),
     "interfaces.O: give exactly one of 'group'", "got both"),
    ("neither group nor at", lambda d: d["interfaces"].update(O={"coupling": "rigid"}),
     "interfaces.O: give exactly one of 'group'", "got neither"),
    ("empty group", lambda d: d["interfaces"].update(O={"group": ""}),
     "interfaces.O.group: expected a physical group name", "''"),
    ("same group", lambda d: d.update(interfaces={"O": {"group": "g"}, "A": {"group": "g"}}),
     "interfaces.A.group: physical group 'g' is already used", "'O'"),
    ("same point", lambda d: _set(d, "interfaces.A.at", [0, 0, 0]),
     "interfaces.A.at: same point as interface 'O'", "'O'"),
    ("interface name", lambda d: d["interfaces"].update({"1A": {"at": [1, 0, 0]}}),
     "interfaces.1A: invalid interface name", "[A-Za-z]"),
    ("no interfaces", lambda d: d.update(interfaces={}),
     "interfaces: at least one interface is required", "mean-axis"),
    ("no interfaces cb mean-axis",
     lambda d: (d.pop("interfaces"), d.update(reference={"conditions": "mean-axis"})),
     "interfaces: at least one interface is required", "normal-modes"),
    # reference conditions
    ("condition interface", lambda d: _set(d, "reference.conditions", ["O.ux", "a.uy"]),
     "reference.conditions[1]: unknown interface 'a'", "did you mean 'A'"),
    ("condition dof", lambda d: _set(d, "reference.conditions", ["O.uxx"]),
     "reference.conditions[0]: unknown DOF 'uxx'", "did you mean 'ux'"),
    ("condition dof list", lambda d: _set(d, "reference.conditions", ["O.w"]),
     "reference.conditions[0]: unknown DOF 'w'", "valid: ux, uy, uz, rx, ry, rz"),
    ("condition format", lambda d: _set(d, "reference.conditions", ["Oux"]),
     "reference.conditions[0]: expected '<INTERFACE>.<DOF>'", "'Oux'"),
    ("condition duplicate", lambda d: _set(d, "reference.conditions", ["O.ux", "O.ux"]),
     "reference.conditions[1]: duplicate condition 'O.ux'", "O.ux"),
    # none (conditions = []) is plain Craig-Bampton, method cb only: every other method
    # is refused with its reason
    ("conditions empty", lambda d: _set(d, "reference.conditions", []),
     "reference.conditions: must not be empty for improved-cb-2", "Eq. 38"),
    ("conditions empty normal modes",
     lambda d: (_set(d, "reference.conditions", []), _set(d, "reduction.method",
                                                          "normal-modes")),
     "reference.conditions: must not be empty for normal-modes", "\"mean-axis\""),
    ("conditions empty cb-orthogonal",
     lambda d: (_set(d, "reference.conditions", []), _set(d, "reduction.method",
                                                          "cb-orthogonal")),
     "reference.conditions: must not be empty for cb-orthogonal", "modal amplitudes"),
    ("conditions empty improved-cb-1",
     lambda d: (_set(d, "reference.conditions", []), _set(d, "reduction.method",
                                                          "improved-cb-1")),
     "reference.conditions: must not be empty for improved-cb-1", "Eq. 33"),
    ("conditions string", lambda d: _set(d, "reference.conditions", "mean_axis"),
     "reference.conditions: expected an array", "did you mean 'mean-axis'"),
    ("mean-axis in list", lambda d: _set(d, "reference.conditions", ["mean-axis"]),
     "reference.conditions[0]: \"mean-axis\" must be given alone", "conditions ="),
    # required keys
    ("no kind", lambda d: _set(d, "geometry.kind", ...), "geometry.kind: required key",
     "missing"),
    ("no size", lambda d: _set(d, "mesh.size", ...), "mesh.size: required key", "missing"),
    ("no density", lambda d: _set(d, "material.density", ...),
     "material.density: required key", "missing"),
    ("no nu", lambda d: _set(d, "material.poissons_ratio", ...),
     "material.poissons_ratio: required key", "missing"),
    ("no material", lambda d: d.pop("material"), "material: required key", "missing"),
    ("no reference", lambda d: d.pop("reference"), "reference: required key", "missing"),
    ("no conditions", lambda d: _set(d, "reference.conditions", ...),
     "reference.conditions: required key", "missing"),
    ("no geometry", lambda d: d.pop("geometry"), "geometry: required key", "missing"),
    ("file without path", lambda d: d.update(geometry={"kind": "file"}),
     "geometry.path: required for kind 'file'", "file"),
    ("conrod hole >= boss",
     lambda d: d.update(geometry={"kind": "conrod3d", "big_hole_radius": 0.05,
                                  "big_boss_radius": 0.04}),
     "geometry.big_hole_radius: must be smaller than geometry.big_boss_radius", "0.05"),
    # wrong units
    ("length in GPa", lambda d: _set(d, "geometry.length", "3 GPa"),
     "geometry.length: wrong units", "'GPa' is a pressure unit"),
    ("modulus in mm", lambda d: _set(d, "material.youngs_modulus", "200 mm"),
     "material.youngs_modulus: wrong units", "'mm' is a length unit"),
    ("density in MPa", lambda d: _set(d, "material.density", "7840 MPa"),
     "material.density: wrong units", "expected a density unit"),
    ("unknown unit", lambda d: _set(d, "mesh.size", "3 furlong"),
     "mesh.size: wrong units: unknown unit 'furlong'", "expected a length unit (m, cm, mm, um)"),
    ("near-miss unit", lambda d: _set(d, "material.density", "7840 kg/m3"),
     "material.density: wrong units: unknown unit 'kg/m3'", "did you mean 'kg/m^3'"),
    ("no unit", lambda d: _set(d, "geometry.length", "0.4572"),
     "geometry.length: wrong units: no unit", "plain number"),
    ("coordinate in Pa", lambda d: _set(d, "interfaces.A.at", ["1 Pa", 0, 0]),
     "interfaces.A.at[0]: wrong units", "pressure"),
]


@pytest.mark.parametrize("mutate, prefix, contains", [c[1:] for c in CASES],
                         ids=[c[0] for c in CASES])
def test_validation_messages(mutate, prefix, contains):
    d = base()
    mutate(d)
    with pytest.raises(SpecError) as info:
        spec.parse(d)
    message = str(info.value)
    assert message.startswith(prefix), message
    assert contains in message, message
    assert "\n" not in message
    assert info.value.key is not None and message.startswith(info.value.key + ":")


def test_exact_message_for_the_documented_examples():
    with pytest.raises(SpecError) as info:
        spec.parse(_set(base(), "mesh.sise", 1e-3))
    assert str(info.value) == "mesh.sise: unknown key (did you mean 'size'?)"
    assert info.value.key == "mesh.sise" and isinstance(info.value, ValueError)
    with pytest.raises(SpecError) as info:
        spec.parse(_set(base(), "material.poissons_ratio", 0.5))
    assert str(info.value) == ("material.poissons_ratio: must lie strictly between "
                               "-1 and 0.5, got 0.5")


@pytest.mark.parametrize("dof", ["uz", "rx", "ry"])
def test_2d_kinds_reject_out_of_plane_dofs(dof):
    d = base2d()
    spec.parse(d)
    d["reference"]["conditions"] = ["O.ux", "O.uy", f"A.{dof}"]
    with pytest.raises(SpecError, match=rf"^reference\.conditions\[2\]: DOF '{dof}' "
                                        r"in 'A\.\w\w' does not exist for 2D kind "
                                        r"'rod2d' \(valid: ux, uy, rz\)"):
        spec.parse(d)


def test_2d_points_need_two_coordinates():
    d = base2d()
    d["interfaces"]["A"]["at"] = [0.3048, 0, 0]
    with pytest.raises(SpecError, match=r"^interfaces\.A\.at: expected 2 coordinates "
                                        r"\(the geometry is 2D\), got 3"):
        spec.parse(d)


def test_file_kind_accepts_all_dofs(tmp_path):
    (tmp_path / "p.msh").write_text("")
    d = base2d()
    d["geometry"] = {"kind": "file", "path": str(tmp_path / "p.msh")}
    d["reference"]["conditions"] = ["O.ux", "O.uy", "A.uz", "A.rx"]
    assert spec.parse(d).dim == 2


def test_message_names_the_source_file(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(PLAIN.read_text().replace("size =", "sise ="))
    with pytest.raises(SpecError) as info:
        spec.load(path)
    assert str(info.value).startswith("mesh.sise: unknown key (did you mean 'size'?)")
    assert str(path) in str(info.value) and info.value.source == str(path)


# --------------------------------------------------------------------- load errors

def test_malformed_toml_names_file_and_line(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text('name = "x"\n[mesh]\nsize = \n')
    with pytest.raises(SpecError) as info:
        spec.load(path)
    message = str(info.value)
    assert message.startswith(f"{path}: malformed TOML")
    assert "line 3" in message and "\n" not in message and info.value.key is None


def test_missing_file(tmp_path):
    path = tmp_path / "nope.toml"
    with pytest.raises(SpecError, match=r"nope\.toml: cannot read spec file"):
        spec.load(path)


def test_not_utf8(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(b'name = "\xe9"\n')
    with pytest.raises(SpecError, match=r"latin1\.toml: not UTF-8"):
        spec.load(path)


def test_top_level_must_be_a_table():
    with pytest.raises(SpecError, match=r"^<spec>: a spec must be a table"):
        spec.parse([1, 2])  # type: ignore[arg-type]


# --------------------------------------------------------------------- overrides

def test_with_overrides_sets_nested_values_without_touching_the_input():
    d = base()
    before = copy.deepcopy(d)
    new = spec.with_overrides(d, {"geometry.length": 0.5, "interfaces.A.at": [0.3, 0, 0],
                                  "mesh.order": 1, "name": "sweep_1",
                                  "units.system": "SI"})
    assert d == before
    s = spec.parse(new)
    assert s.geometry.param("length") == 0.5 and s.interface("A").at == (0.3, 0.0, 0.0)
    assert s.mesh.order == 1 and s.name == "sweep_1"
    new["material"]["density"] = 1.0
    assert d["material"]["density"] == 7840  # deep copy


def test_with_overrides_none_removes_and_tables_replace():
    d = base()
    new = spec.with_overrides(d, {"interfaces.O.at": None, "interfaces.O.group": "left",
                                  "reduction.modes": None,
                                  "interfaces.B": {"at": [0.4572, 0, 0]},
                                  "output": {"xdmf": False}})
    s = spec.parse(new)
    assert s.interface("O").group == "left" and s.interface("O").at is None
    assert s.reduction.modes is None and s.interface("B").at == (0.4572, 0.0, 0.0)
    assert s.output.points == () and not s.output.xdmf


def test_with_overrides_geometry_keys_follow_the_new_kind():
    d = base()
    new = spec.with_overrides(d, {"geometry.kind": "rod2d", "geometry.height": 5e-3,
                                  "geometry.radius": None})
    assert new["geometry"] == {"kind": "rod2d", "length": 0.4572, "height": 5e-3}


def test_with_overrides_round_trips_through_to_dict():
    s = spec.load(spec.default_spec_path())
    new = spec.with_overrides(spec.to_dict(s), {"geometry.length": 0.5})
    assert spec.parse(new, source=s.source).geometry.param("length") == 0.5


@pytest.mark.parametrize("key, prefix, contains", [
    ("geometry.lenght", "geometry.lenght: unknown key 'lenght' for geometry kind 'rod3d'",
     "did you mean 'length'"),
    ("geometry.height", "geometry.height: unknown key 'height'", "valid: kind, length"),
    ("meshh.size", "meshh.size: unknown key 'meshh'", "did you mean 'mesh'"),
    ("mesh.sise", "mesh.sise: unknown key 'sise'", "did you mean 'size'"),
    ("interfaces.a.at", "interfaces.a.at: unknown interface 'a'", "did you mean 'A'"),
    ("interfaces.A.grup", "interfaces.A.grup: unknown key 'grup'", "did you mean 'group'"),
    ("interfaces.C", "interfaces.C: unknown interface 'C'", "valid: O, A"),
    ("mesh.size.x", "mesh.size.x: 'mesh.size' is not a table", "not a table"),
    ("name.first", "name.first: 'name' is not a table", "not a table"),
    ("reduction..modes", "reduction..modes: override keys must be dotted", "dotted"),
])
def test_with_overrides_rejects_unknown_keys(key, prefix, contains):
    with pytest.raises(SpecError) as info:
        spec.with_overrides(base(), {key: 1.0})
    message = str(info.value)
    assert message.startswith(prefix), message
    assert contains in message, message


def test_overridden_values_are_validated_by_parse():
    new = spec.with_overrides(base(), {"material.poissons_ratio": 0.6})
    with pytest.raises(SpecError, match=r"^material\.poissons_ratio: must lie"):
        spec.parse(new)
