"""Component specs: every key of the base spec × wrong type, out of range, absurd
magnitude (1e308, 1e-300, NaN/inf as TOML floats and as quantity strings), unicode, and
an unknown key in every table.  Each run is ``fxcb reduce SPEC --out DIR/out/model.h5``
and must keep the bad-input promise (:func:`helpers.check_failure`): exit 2, one line
naming the key, nothing written.

The base is ``examples/extended_rod2d.toml`` at 5 mm P1, which reduces in about a
second (it is run once, unmutated, by ``test_base_is_valid``)."""
from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

import pytest

from adversarial.helpers import base_rod2d, check_failure, dump_toml, run_fxcb, snapshot


@dataclass(frozen=True)
class Mut:
    id: str
    key: str            # dotted key to set (or to add, for unknown keys)
    value: Any
    expect: Any         # what the error line must name (a tuple: any of them)
    xfail: str | None = None
    slow: bool = False
    use_out: bool = True  # pass --out (False: the spec's output.file is the target)


def _set(data: dict, dotted: str, value: Any) -> None:
    parts = dotted.split(".")
    d = data
    for p in parts[:-1]:
        d = d.setdefault(p, {})
    d[parts[-1]] = copy.deepcopy(value)


SCALAR_KEYS = ("geometry.length", "geometry.height", "geometry.thickness", "mesh.size",
               "material.youngs_modulus", "material.poissons_ratio", "material.density")
INT_KEYS = ("mesh.order", "reduction.fixed_interface_modes", "reduction.modes")

BAD_SCALARS: tuple[tuple[str, Any], ...] = (
    ("string", "abc"), ("bool", True), ("array", [1.0]), ("table", {"a": 1.0}),
    ("nan", float("nan")), ("inf", float("inf")), ("minus-inf", float("-inf")),
    ("negative", -1.0), ("zero", 0.0), ("nan-quantity", "nan m"), ("inf-quantity", "inf m"),
    ("overflow-quantity", "1e400 m"), ("cjk-numeral", "\u4e94 mm"), ("empty-string", ""),
)
BAD_INTS: tuple[tuple[str, Any], ...] = (
    ("string", "two"), ("bool", True), ("float", 2.5), ("negative", -3), ("zero", 0),
    ("huge", 10**30), ("array", [2]), ("nan", float("nan")),
)
# absurd but well-typed magnitudes: refused before meshing by the size guards
# (fxcb.budget) and the physical ranges of the material (issue 9.11 / 9.12)
ABSURD = (
    Mut("mesh.size-1e-7", "mesh.size", 1e-7, "mesh.size"),
    Mut("mesh.size-1e-9", "mesh.size", 1e-9, "mesh.size"),
    Mut("mesh.size-1e-5", "mesh.size", 1e-5, "mesh.size"),
    Mut("geometry.length-1e6", "geometry.length", 1e6, "geometry.length"),
    Mut("geometry.height-1e-12", "geometry.height", 1e-12, "geometry.height"),
    Mut("material.youngs_modulus-1e-300", "material.youngs_modulus", 1e-300,
        "material.youngs_modulus"),
    Mut("material.youngs_modulus-1e20", "material.youngs_modulus", 1e20,
        "material.youngs_modulus"),
    Mut("material.youngs_modulus-1-pa", "material.youngs_modulus", "1 Pa",
        "material.youngs_modulus"),
    Mut("material.density-1e308", "material.density", 1e308, "material.density"),
    Mut("material.density-7.85e-9", "material.density", 7.85e-9, "material.density"),
    Mut("material.density-1e9", "material.density", 1e9, "material.density"),
    Mut("geometry.length-1e308", "geometry.length", 1e308, "geometry.length"),
    Mut("geometry.height-1e-300", "geometry.height", 1e-300, ("geometry.height")),
    Mut("material.youngs_modulus-1e308", "material.youngs_modulus", 1e308,
        "material.youngs_modulus"),
    Mut("material.density-1e-300", "material.density", 1e-300, "material.density"),
    Mut("mesh.size-1e-300", "mesh.size", 1e-300, "mesh.size"),
)

STRING_KEYS = {
    "name": ("name",),
    "units.system": ("units.system",),
    "geometry.kind": ("geometry.kind",),
    "interfaces.O.coupling": ("interfaces.O.coupling",),
    "reduction.method": ("reduction.method",),
    "reduction.solver": ("reduction.solver",),
}
BAD_STRINGS: tuple[tuple[str, Any], ...] = (
    ("int", 1), ("empty", ""), ("unicode", "r\u00f3d\u2603"), ("nul", "a\u0000b"),
    ("array", ["x"]), ("long", "x" * 5000),
)
# a valid name for these keys: the unicode and long cases are fine values there
_NAME_OK = {("name", "unicode"), ("name", "long")}

TABLES = ("units", "geometry", "mesh", "material", "interfaces.O", "reference", "reduction",
          "output")


def _cases() -> list[Mut]:
    out: list[Mut] = []
    for key in SCALAR_KEYS:
        for tag, value in BAD_SCALARS:
            if key == "material.poissons_ratio" and tag in ("negative", "zero"):
                continue            # valid values of ν (−1 < ν < 0.5)
            if key == "material.poissons_ratio" and tag.endswith("quantity"):
                value = value.replace(" m", "")
            out.append(Mut(f"{key}-{tag}", key, value, key))
    for key in INT_KEYS:
        for tag, value in BAD_INTS:
            expect = key
            if key == "reduction.fixed_interface_modes" and tag == "zero":
                expect = ("reduction.fixed_interface_modes", "reduction.modes")  # type: ignore[assignment]  # a key or the keys named together
            out.append(Mut(f"{key}-{tag}", key, value, expect))
    out += ABSURD
    for key, expect in STRING_KEYS.items():  # type: ignore[assignment]  # a key or the keys named together
        for tag, value in BAD_STRINGS:
            if (key, tag) in _NAME_OK:
                continue
            out.append(Mut(f"{key}-{tag}", key, value, expect[0]))
    for t in TABLES:
        out.append(Mut(f"unknown-key-in-{t}", f"{t}.no_such_key", 1.0, f"{t}.no_such_key"))
    out += [
        Mut("interfaces.A.at-nan", "interfaces.A.at", [float("nan"), 0.0], "interfaces.A.at"),
        Mut("interfaces.A.at-inf", "interfaces.A.at", [float("inf"), 0.0], "interfaces.A.at"),
        Mut("interfaces.A.at-strings", "interfaces.A.at", ["a", "b"], "interfaces.A.at"),
        Mut("interfaces.A.at-1e308", "interfaces.A.at", [1e308, 0.0], "interfaces.A.at"),
        Mut("interfaces.A.at-three", "interfaces.A.at", [0.3, 0.0, 0.0], "interfaces.A.at"),
        Mut("interfaces.A.at-empty", "interfaces.A.at", [], "interfaces.A.at"),
        Mut("output.points-nan", "output.points", [[float("nan"), 0.0]], "output.points"),
        Mut("output.points-outside", "output.points", [[5.0, 0.0]], "output.points"),
        Mut("output.points-flat", "output.points", [0.1, 0.0], "output.points"),
        Mut("output.xdmf-string", "output.xdmf", "yes", "output.xdmf"),
        Mut("output.file-nul", "output.file", "res\u0000ults/a.h5", "output.file",
            use_out=False),
        Mut("output.file-too-long", "output.file", "results/" + "x" * 5000 + ".h5",
            "output.file", use_out=False),
        Mut("output.file-not-h5", "output.file", "results/model.txt", "output.file",
            use_out=False),
        Mut("output.file-directory", "output.file", ".", "output.file", use_out=False),
        Mut("reference.conditions-unknown-dof", "reference.conditions",
            ["O.ux", "O.uy", "A.wz"], "reference.conditions"),
        Mut("reference.conditions-unknown-interface", "reference.conditions",
            ["O.ux", "O.uy", "Q.uy"], "reference.conditions"),
        Mut("reference.conditions-int", "reference.conditions", 3, "reference.conditions"),
        Mut("reference.conditions-duplicate", "reference.conditions",
            ["O.ux", "O.ux", "O.uy", "A.uy"], "reference.conditions"),
        Mut("interfaces-not-table", "interfaces", [1, 2], "interfaces"),
        Mut("interfaces.O-unicode-name", "interfaces.\u00d8", {"at": [0.0, 0.0]},
            "interfaces"),
    ]
    return out


CASES = _cases()


def _param(m: Mut):
    marks = []
    if m.xfail:
        marks.append(pytest.mark.xfail(strict=True, reason=m.xfail))
    if m.slow or m.xfail:
        marks.append(pytest.mark.slow)
    return pytest.param(m, id=m.id, marks=marks)


def test_base_is_valid(tmp_path):
    """The unmutated base reduces (so each failure below is the mutation's)."""
    (tmp_path / "spec.toml").write_text(dump_toml(base_rod2d()))
    r = run_fxcb(["reduce", "spec.toml", "--out", "out/model.h5", "--no-xdmf"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "out" / "model.h5").is_file()


@pytest.mark.parametrize("m", [_param(m) for m in CASES])
def test_component_spec(m: Mut, tmp_path):
    data = base_rod2d()
    _set(data, m.key, m.value)
    (tmp_path / "spec.toml").write_text(dump_toml(data))
    out = tmp_path / "out"
    out.mkdir()
    before = snapshot(tmp_path)
    args = ["reduce", "spec.toml"] + (["--out", "out/model.h5"] if m.use_out else [])
    r = run_fxcb(args, tmp_path)
    check_failure(r, (m.expect,), watched=[tmp_path], before=before)
