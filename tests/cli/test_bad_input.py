"""Bad input through the real CLI (issue 4, "Bad input").

Every malformed spec below is run as ``python -m fxcb reduce SPEC --out OUT --no-xdmf``
in a subprocess and must give

* exit status 2,
* exactly one error line on stderr (``[fxcb ...]`` progress lines aside; they may only
  appear, before the error line, for problems that can be detected after meshing),
  naming the key (``material.poissons_ratio``, ``interfaces.A.at``, ...) or the file,
* no traceback,
* no output file and no temporary (dot) file left beside it, and, where a good result
  from an earlier run sits at ``--out``, that file byte-for-byte unchanged.

Each spec is the small valid base (``examples/extended_rod2d.toml`` with
``mesh.size = 5e-3`` and ``mesh.order = 1``, checked to succeed on its own) with one
mutation, written out with the TOML writer of the adversarial suite (or edited as text for
the malformed-syntax cases); the runs and the check of stderr are the suite's too
(``tests/adversarial/helpers.py``).
"""
from __future__ import annotations

import copy
import functools
import math
import re
import shutil
import subprocess
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from adversarial.helpers import base_rod2d, dump_toml, error_line, run_fxcb, temporaries

SPEC_NAME = "bad_spec.toml"
TIMEOUT_S = 300


# --------------------------------------------------------------------------- mutations

Path_ = Sequence[str]


def _walk(d: dict, path: Path_) -> dict:
    for p in path[:-1]:
        d = d.setdefault(p, {})
    return d


def set_(dotted: str, value: Any) -> Callable[[dict], None]:
    path = dotted.split(".")

    def edit(d: dict) -> None:
        _walk(d, path)[path[-1]] = copy.deepcopy(value)
    return edit


def del_(dotted: str) -> Callable[[dict], None]:
    path = dotted.split(".")

    def edit(d: dict) -> None:
        _walk(d, path).pop(path[-1])
    return edit


def rename(dotted: str, new: str) -> Callable[[dict], None]:
    """Rename the last key of ``dotted`` to ``new`` (keeping its value)."""
    path = dotted.split(".")

    def edit(d: dict) -> None:
        tbl = _walk(d, path)
        tbl[new] = tbl.pop(path[-1])
    return edit


def all_of(*edits: Callable[[dict], None]) -> Callable[[dict], None]:
    def edit(d: dict) -> None:
        for e in edits:
            e(d)
    return edit


def text_edit(old: str, new: str) -> Callable[[str], str]:
    def edit(text: str) -> str:
        assert old in text, old
        return text.replace(old, new, 1)
    return edit


# --------------------------------------------------------------------------- cases

@dataclass
class Case:
    id: str
    expect: tuple          # substrings the error line must contain; a tuple item = any of
    edit: Callable[[dict], None] | None = None      # mutation of the base dict
    text: Callable[[str], str | bytes] | None = None  # or: edit of the written TOML text
    late: bool = False     # may only be detected after meshing (progress lines allowed)
    keep: bool = False     # a good earlier result sits at --out and must survive
    out: Callable[[Path], Path] | None = None        # --out path (default: DIR/out/model.h5)
    setup: Callable[[Path], None] | None = None      # extra files in the case directory
    extra_args: tuple[str, ...] = ()
    expect_re: str | None = None                     # an additional regex on the line
    marks: tuple = field(default_factory=tuple)

    def param(self):
        slow = (pytest.mark.slow,) if self.id in SLOW_CASES | sampled_out() else ()
        return pytest.param(self, id=self.id, marks=(*self.marks, *slow))


# The cases that mesh, reduce or write before they fail: each spends 0.5-1.2 s of
# CPU in its fxcb process (measured with --durations and the rusage of the child), so
# they run in the full suite only; the fast tier keeps the cases caught while the
# spec is read (test_slow_cases_are_cases checks that every name here is a case).
SLOW_CASES = frozenset({
    "file-corrupt-mesh", "file-geo-syntax-error", "file-unsupported-suffix",
    "interface-at-before-start", "interface-at-beyond-height", "interface-at-beyond-length",
    "interface-group-is-cell-group", "interface-missing-group", "interface-node-outside",
    "interface-overlapping-cut", "out-is-a-directory", "out-not-h5",
    "out-parent-is-regular-file", "out-under-proc", "output-file-parent-is-regular-file",
    "reference-group-leaves-rotation", "reference-leaves-rotation",
    "reference-leaves-translation", "reference-mean-axis-with-improved-cb",
    "too-many-fixed-interface-modes", "too-many-modes-beyond-cb-basis",
    "too-many-normal-modes", "too-many-retained-modes",
})


@functools.cache
def sampled_out() -> frozenset[str]:
    """The read-time cases the fast tier leaves to the full suite: in a family (the id's
    first word) of more than four, every second one.  Each still costs ~0.4 s of CPU
    (an fxcb process that imports the CLI and reads the spec), so the fast tier keeps
    a sample of every family and make test runs them all.
    """
    families: dict[str, list[str]] = {}
    for c in CASES:
        if c.id not in SLOW_CASES and not c.marks:
            families.setdefault(c.id.split("-")[0], []).append(c.id)
    return frozenset(i for ids in families.values() if len(ids) > 4 for i in ids[1::2])


def _file_geometry(path: str, thickness: float | None = 5.759e-3) -> Callable[[dict], None]:
    geo: dict[str, Any] = {"kind": "file", "path": path}
    if thickness is not None:
        geo["thickness"] = thickness
    return set_("geometry", geo)


def _blocker(d: Path) -> None:
    (d / "blocker").write_text("a regular file, not a directory\n")


def _corrupt_mesh(d: Path) -> None:
    (d / "corrupt.msh").write_text("$MeshFormat\nthis is not a gmsh mesh\n$EndMeshFormat\n")


def _group_interfaces(d: dict) -> None:
    d["interfaces"] = {"O": {"group": "end_x0"}, "A": {"group": "end_xL"}}


CASES: list[Case] = [
    # ---- malformed TOML (names the file)
    Case("toml-unclosed-table-header", ("{dir}/" + SPEC_NAME, "TOML"),
         text=text_edit("[geometry]", "[geometry"), keep=True),
    Case("toml-missing-value", (SPEC_NAME,), text=text_edit("length = ", "length = \nx = ")),
    Case("toml-unterminated-string", (SPEC_NAME,),
         text=text_edit('kind = "rod2d"', 'kind = "rod2d')),
    Case("toml-duplicate-key", (SPEC_NAME,),
         text=text_edit("[geometry]\n", "[geometry]\nlength = 1.0\n")),
    Case("toml-duplicate-table", (SPEC_NAME,),
         text=lambda t: t + "\n[mesh]\nsize = 1.0\n"),
    Case("toml-not-utf8", (SPEC_NAME, "UTF-8"),
         text=lambda t: b"# caf\xe9\n" + t.encode()),
    Case("spec-file-missing", ("no_such_spec.toml",),
         text=lambda t: t, extra_args=("--spec-path", "no_such_spec.toml")),
    # ---- unknown keys (with the nearest valid key suggested)
    Case("unknown-top-level-table", ("geometri", "did you mean 'geometry'"),
         edit=rename("geometry", "geometri")),
    Case("unknown-top-level-key", ("nmae", "did you mean 'name'"),
         edit=rename("name", "nmae")),
    Case("unknown-mesh-key", ("mesh.sise", "did you mean 'size'"),
         edit=rename("mesh.size", "sise"), keep=True),
    Case("unknown-material-key", ("material.poisson_ratio", "did you mean 'poissons_ratio'"),
         edit=rename("material.poissons_ratio", "poisson_ratio")),
    Case("unknown-geometry-key", ("geometry.lenght", "did you mean 'length'"),
         edit=rename("geometry.length", "lenght")),
    Case("unknown-interface-key", ("interfaces.A.couplng", "did you mean 'coupling'"),
         edit=rename("interfaces.A.coupling", "couplng")),
    Case("unknown-reduction-key", ("reduction.mode", "did you mean 'modes'"),
         edit=rename("reduction.modes", "mode")),
    Case("unknown-reference-key", ("reference.condition", "did you mean 'conditions'"),
         edit=rename("reference.conditions", "condition")),
    Case("unknown-output-key", ("output.fille", "did you mean 'file'"),
         edit=rename("output.file", "fille")),
    Case("unknown-units-key", ("units.sytem", "did you mean 'system'"),
         edit=rename("units.system", "sytem")),
    # ---- wrong types
    Case("type-string-for-length", ("geometry.length",), edit=set_("geometry.length", "long")),
    Case("type-list-for-number", ("mesh.size",), edit=set_("mesh.size", [5e-3])),
    Case("type-list-for-table", ("mesh", "table"), edit=set_("mesh", [5e-3, 1]),
         expect_re=r"(^|\s)mesh\b"),
    Case("type-string-for-table", ("interfaces.A", "table"),
         edit=set_("interfaces.A", "at x = 0.3048")),
    Case("type-bool-for-number", ("material.poissons_ratio",),
         edit=set_("material.poissons_ratio", True)),
    Case("type-float-for-int-modes", ("reduction.modes",), edit=set_("reduction.modes", 12.5)),
    Case("type-float-for-int-order", ("mesh.order",), edit=set_("mesh.order", 1.0)),
    Case("type-string-for-bool", ("output.xdmf",), edit=set_("output.xdmf", "yes")),
    Case("type-number-for-point", ("interfaces.A.at",), edit=set_("interfaces.A.at", 0.3048)),
    Case("type-point-wrong-length", ("interfaces.A.at",),
         edit=set_("interfaces.A.at", [0.3048])),
    Case("type-string-coordinate", ("interfaces.A.at[1]",),
         edit=set_("interfaces.A.at", [0.3048, "zero"])),
    Case("type-number-for-conditions", ("reference.conditions",),
         edit=set_("reference.conditions", 5)),
    Case("type-datetime-for-length", ("geometry.length",),
         text=text_edit("length = 0.4572", "length = 1979-05-27")),
    Case("type-int-for-name", ("name",), edit=set_("name", 3), expect_re=r"(^|\s)name\b"),
    # ---- wrong units
    Case("units-pressure-for-length", ("geometry.length", "GPa"),
         edit=set_("geometry.length", "3 GPa"), keep=True),
    Case("units-unknown-unit", ("mesh.size", "furlong"), edit=set_("mesh.size", "5 furlong")),
    Case("units-length-for-pressure", ("material.youngs_modulus", "mm"),
         edit=set_("material.youngs_modulus", "206.8 mm")),
    Case("units-pressure-for-density", ("material.density",),
         edit=set_("material.density", "7840 GPa")),
    Case("units-number-without-unit", ("material.youngs_modulus",),
         edit=set_("material.youngs_modulus", "206.8")),
    Case("units-on-poissons-ratio", ("material.poissons_ratio",),
         edit=set_("material.poissons_ratio", "0.3 mm")),
    Case("units-unknown-system", ("units.system", "imperial"),
         edit=set_("units.system", "imperial")),
    # ---- zero / negative / non-finite lengths
    Case("length-zero", ("geometry.length",), edit=set_("geometry.length", 0.0), keep=True),
    Case("length-negative", ("geometry.length",), edit=set_("geometry.length", -0.4572)),
    Case("length-nan", ("geometry.length",), edit=set_("geometry.length", math.nan)),
    Case("height-zero", ("geometry.height",), edit=set_("geometry.height", 0)),
    Case("height-inf", ("geometry.height",), edit=set_("geometry.height", math.inf)),
    Case("thickness-negative", ("geometry.thickness",),
         edit=set_("geometry.thickness", -5.759e-3)),
    Case("thickness-negative-with-unit", ("geometry.thickness",),
         edit=set_("geometry.thickness", "-5.759 mm")),
    # ---- material
    Case("nu-0.5", ("material.poissons_ratio",), edit=set_("material.poissons_ratio", 0.5),
         keep=True),
    Case("nu-minus-1", ("material.poissons_ratio",), edit=set_("material.poissons_ratio", -1)),
    Case("nu-0.7", ("material.poissons_ratio",), edit=set_("material.poissons_ratio", 0.7)),
    Case("nu-minus-1.5", ("material.poissons_ratio",),
         edit=set_("material.poissons_ratio", -1.5)),
    Case("E-zero", ("material.youngs_modulus",), edit=set_("material.youngs_modulus", 0.0)),
    Case("E-negative", ("material.youngs_modulus",),
         edit=set_("material.youngs_modulus", "-206.8 GPa")),
    Case("density-zero", ("material.density",), edit=set_("material.density", 0)),
    Case("density-negative", ("material.density",), edit=set_("material.density", -7840.0)),
    # ---- mesh
    Case("modes-zero", ("reduction.modes",), edit=set_("reduction.modes", 0)),
    Case("fixed-interface-modes-negative", ("reduction.fixed_interface_modes",),
         edit=set_("reduction.fixed_interface_modes", -1)),
    Case("mesh-order-3", ("mesh.order",), edit=set_("mesh.order", 3)),
    Case("mesh-size-zero", ("mesh.size",), edit=set_("mesh.size", 0.0)),
    Case("mesh-size-negative", ("mesh.size",), edit=set_("mesh.size", "-1 mm")),
    # ---- unknown choices
    Case("unknown-method", ("reduction.method", "improved-cb-3"),
         edit=set_("reduction.method", "improved-cb-3")),
    Case("unknown-coupling", ("interfaces.A.coupling", "glued"),
         edit=set_("interfaces.A.coupling", "glued")),
    Case("unknown-geometry-kind", ("geometry.kind", "rod4d"),
         edit=set_("geometry.kind", "rod4d")),
    Case("unknown-solver", ("reduction.solver",), edit=set_("reduction.solver", "umfpack")),
    # ---- interfaces
    Case("interfaces-empty", ("interfaces",), edit=set_("interfaces", {}),
         expect_re=r"(^|\s)interfaces\b"),
    Case("interface-node-3d-in-2d", ("interfaces.A.node",),
         edit=set_("interfaces.A.node", [0.3048, 0.0, 0.0])),
    Case("interface-overlapping-cut", ("interfaces.B", "'A'"),
         edit=set_("interfaces.B", {"at": [0.3048, 0.001]}), late=True),
    Case("interface-group-and-at", ("interfaces.A",),
         edit=set_("interfaces.A.group", "end_xL")),
    Case("interface-neither-group-nor-at", ("interfaces.A",), edit=del_("interfaces.A.at")),
    Case("interface-at-beyond-length", ("interfaces.A.at",),
         edit=set_("interfaces.A.at", [0.6, 0.0]), late=True, keep=True),
    Case("interface-at-beyond-height", ("interfaces.A.at",),
         edit=set_("interfaces.A.at", [0.3048, 0.01]), late=True, keep=True),
    Case("interface-at-before-start", ("interfaces.A.at",),
         edit=set_("interfaces.A.at", [-0.1, 0.0]), late=True),
    Case("interface-node-outside", ("interfaces.A.node",),
         edit=set_("interfaces.A.node", [0.3048, 1.0]), late=True),
    Case("interface-missing-group", ("interfaces.A.group", "no_such_group"),
         edit=set_("interfaces.A", {"group": "no_such_group"}), late=True, keep=True),
    Case("interface-group-is-cell-group", ("interfaces.A.group", "body"),
         edit=set_("interfaces.A", {"group": "body"}), late=True),
    Case("output-point-outside", ("output.points[1]",),
         edit=set_("output.points", [[0.1524, 0.0], [0.9, 0.0]]), late=True, keep=True),
    # ---- reference conditions
    Case("reference-missing-interface", ("reference.conditions[2]", "did you mean 'A'"),
         edit=set_("reference.conditions", ["O.ux", "O.uy", "a.uy"])),
    Case("reference-uz-in-2d", ("reference.conditions[2]", "uz"),
         edit=set_("reference.conditions", ["O.ux", "O.uy", "A.uz"])),
    Case("reference-unknown-dof", ("reference.conditions[1]", "did you mean 'uy'"),
         edit=set_("reference.conditions", ["O.ux", "O.uyy", "A.uy"])),
    Case("reference-duplicate", ("reference.conditions[1]", "duplicate"),
         edit=set_("reference.conditions", ["O.ux", "O.ux", "O.uy", "A.uy"])),
    Case("reference-empty", ("reference.conditions",), edit=set_("reference.conditions", [])),
    Case("reference-mean-axis-with-improved-cb", ("reference.conditions", "mean-axis"),
         edit=set_("reference.conditions", "mean-axis"), late=True),
    Case("reference-leaves-rotation", ("reference.conditions", "rotation", "unconstrained"),
         edit=set_("reference.conditions", ["O.ux", "O.uy"]), keep=True),
    Case("reference-leaves-translation", ("reference.conditions", "unconstrained"),
         edit=set_("reference.conditions", ["O.uy", "A.uy"]), expect_re=r"translation|x"),
    Case("reference-group-leaves-rotation", ("reference.conditions", "rotation"),
         edit=all_of(_group_interfaces, set_("reference.conditions", ["O.ux", "A.ux"])),
         late=True),
    # ---- more modes than DOFs
    Case("too-many-fixed-interface-modes", ("reduction.fixed_interface_modes",),
         edit=set_("reduction.fixed_interface_modes", 100000), late=True, keep=True),
    Case("too-many-retained-modes", ("reduction.modes",),
         edit=set_("reduction.modes", 100000), late=True, keep=True),
    Case("too-many-modes-beyond-cb-basis", ("reduction.modes",),
         edit=all_of(set_("reduction.fixed_interface_modes", 5), set_("reduction.modes", 40)),
         late=True),
    Case("too-many-normal-modes", ("reduction.modes",),
         edit=all_of(set_("reduction.method", "normal-modes"),
                     set_("reduction.modes", 100000)), late=True),
    # ---- mesh files
    Case("file-missing-mesh", ("geometry.path", "{dir}/no_such_mesh.msh"),
         edit=_file_geometry("no_such_mesh.msh"), keep=True),
    Case("file-unsupported-suffix", ("geometry.path", "{dir}/mesh.txt"),
         edit=all_of(_file_geometry("mesh.txt"), _group_interfaces),
         setup=lambda d: (d / "mesh.txt").write_text("not a mesh\n")),  # type: ignore[arg-type]  # the byte count is dropped
    # a gmsh-Python script is a program fxcb does not run: refused, saying what to give
    Case("file-gmsh-python-script", ("geometry.path", "{dir}/part.py", "program",
                                     "gmsh.write", ".geo"),
         edit=all_of(_file_geometry("part.py"), _group_interfaces),
         setup=lambda d: (d / "part.py").write_text("raise SystemExit('ran')\n")),  # type: ignore[arg-type]  # the byte count is dropped
    Case("file-geo-syntax-error", ("{dir}/bad.geo",),
         edit=all_of(_file_geometry("bad.geo"), _group_interfaces),
         setup=lambda d: (d / "bad.geo").write_text("Point(1) = {0, 0, 0\n"), late=True),  # type: ignore[arg-type]  # the byte count is dropped
    Case("file-without-path", ("geometry.path",),
         edit=set_("geometry", {"kind": "file", "thickness": 5.759e-3})),
    Case("file-corrupt-mesh", (("geometry.path", "{dir}/corrupt.msh"),),
         edit=all_of(_file_geometry("corrupt.msh"), _group_interfaces),
         setup=_corrupt_mesh, late=True),
    # ---- output paths
    Case("out-parent-is-regular-file", ("{dir}/blocker",),
         out=lambda d: d / "blocker" / "model.h5", setup=_blocker),
    Case("out-under-proc", ("/proc/fxcb-no-such-dir",),
         out=lambda d: Path("/proc/fxcb-no-such-dir/model.h5")),
    Case("out-not-h5", ("{dir}/out/model.txt",), out=lambda d: d / "out" / "model.txt"),
    Case("out-is-a-directory", ("{dir}/out/model.h5",), out=lambda d: d / "out" / "model.h5",
         setup=lambda d: (d / "out" / "model.h5").mkdir(parents=True), late=True),
    Case("output-file-parent-is-regular-file", ("{dir}/blocker",),
         edit=lambda s: None, out=lambda d: d / "blocker" / "model.h5", setup=_blocker,
         extra_args=("--spec-out",)),
]


# --------------------------------------------------------------------------- running

def _command(spec: Path | str, out: Path | None, *, debug: bool = False,
             no_xdmf: bool = True) -> list[str]:
    """The arguments of ``python -m fxcb`` for a reduce of ``spec``."""
    cmd = ["--debug"] if debug else []
    cmd += ["reduce", str(spec)]
    if out is not None:
        cmd += ["--out", str(out)]
    if no_xdmf:
        cmd.append("--no-xdmf")
    return cmd


def _run(args: list[str], cwd: Path, env: dict[str, str] | None = None
         ) -> subprocess.CompletedProcess:
    return run_fxcb(args, cwd, timeout=TIMEOUT_S, extra_env=env)


@pytest.fixture(scope="module")
def good_result(tmp_path_factory) -> dict:
    """One valid run of the base spec: its result file and the CLI's streams."""
    d = tmp_path_factory.mktemp("valid_base")
    spec = d / "base.toml"
    spec.write_text(dump_toml(base_rod2d()))
    out = d / "out" / "good.h5"
    r = _run(_command(spec, out), d)
    return {"spec": spec, "out": out, "proc": r,
            "bytes": out.read_bytes() if out.is_file() else None}


def test_toml_writer_round_trips():
    data = base_rod2d()
    data["extra"] = {"nested": {"x": [1, 2.5, "a b", True], "y": math.inf}}
    assert tomllib.loads(dump_toml(data)) == data


def test_valid_base_succeeds(good_result):
    r = good_result["proc"]
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    assert good_result["bytes"], "the valid base wrote no result"
    assert not temporaries(good_result["out"].parent)
    assert "improved-cb-2" in r.stdout


def _write_spec(case: Case, d: Path) -> Path:
    spec = d / SPEC_NAME
    data = base_rod2d()
    if case.edit is not None:
        case.edit(data)
    text = dump_toml(data)
    assert case.text is None or case.edit is None
    if case.text is not None:
        text = case.text(text)  # type: ignore[assignment]  # bytes are handled below
    if isinstance(text, bytes):
        spec.write_bytes(text)
    else:
        spec.write_text(text)
    return spec


@pytest.mark.parametrize("case", [c.param() for c in CASES])
def test_bad_input(case: Case, tmp_path: Path, good_result) -> None:
    assert good_result["bytes"], "the valid base run failed; see test_valid_base_succeeds"
    d = tmp_path
    if case.setup is not None:
        case.setup(d)
    spec = _write_spec(case, d)
    out = case.out(d) if case.out is not None else d / "out" / "model.h5"
    out_arg: Path | None = out
    spec_arg: Path | str = spec
    if "--spec-path" in case.extra_args:
        spec_arg = case.extra_args[case.extra_args.index("--spec-path") + 1]
    if "--spec-out" in case.extra_args:     # the spec's output.file instead of --out
        data = tomllib.loads(spec.read_text())
        data["output"]["file"] = str(out)
        spec.write_text(dump_toml(data))
        out_arg = None
    if case.keep:
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(good_result["out"], out)
    was_dir = out.is_dir()

    r = _run(_command(spec_arg, out_arg), d)

    assert r.returncode == 2, f"exit status {r.returncode}\n{r.stderr}"
    assert "Traceback" not in r.stdout
    line = error_line(r.stderr, late=case.late)
    for want in case.expect:
        options = want if isinstance(want, tuple) else (want,)
        options = tuple(str(o).replace("{dir}", str(d)) for o in options)
        assert any(o in line for o in options), f"{options} not in error line: {line!r}"
    if case.expect_re is not None:
        assert re.search(case.expect_re, line), f"{case.expect_re!r} not in {line!r}"
    # nothing written, nothing partial, nothing overwritten
    if case.keep:
        assert out.read_bytes() == good_result["bytes"], "the earlier good result changed"
    elif was_dir:
        assert out.is_dir() and not any(out.iterdir())
    else:
        assert not out.exists(), f"{out} was written by a failed run"
    assert not temporaries(d, out.parent), temporaries(d, out.parent)
    assert not list(d.glob("**/*_modes.*")), "mode-shape files written by a failed run"


def test_debug_shows_traceback(tmp_path: Path) -> None:
    data = base_rod2d()
    data["material"]["poissons_ratio"] = 0.5
    spec = tmp_path / SPEC_NAME
    spec.write_text(dump_toml(data))
    out = tmp_path / "out" / "model.h5"
    r = _run(_command(spec, out, debug=True), tmp_path)
    assert r.returncode != 0
    assert "Traceback (most recent call last)" in r.stderr
    assert "material.poissons_ratio" in r.stderr
    assert not out.exists()


@pytest.mark.slow
def test_error_after_meshing_with_cold_jit_cache(tmp_path: Path, good_result) -> None:
    """A fresh FFCx/DOLFINx JIT cache (first run on a machine, or a new form): the forms
    are compiled during the run, and a problem found after that is still one line."""
    data = base_rod2d()
    data["interfaces"]["A"] = {"group": "no_such_group"}
    spec = tmp_path / SPEC_NAME
    spec.write_text(dump_toml(data))
    out = tmp_path / "out" / "model.h5"
    out.parent.mkdir()
    shutil.copyfile(good_result["out"], out)
    r = _run(_command(spec, out), tmp_path, env={"XDG_CACHE_HOME": str(tmp_path / "cache")})
    assert r.returncode == 2, r.stderr
    line = error_line(r.stderr, late=True)
    assert "interfaces.A.group" in line and "no_such_group" in line
    assert out.read_bytes() == good_result["bytes"]
    assert not temporaries(tmp_path), temporaries(tmp_path)


def test_slow_cases_are_cases():
    """Every name in SLOW_CASES is a case (a renamed case must not leave a stale entry
    that silently moves nothing to the slow tier)."""
    assert SLOW_CASES <= {c.id for c in CASES}
    fast = {c.id for c in CASES} - SLOW_CASES - sampled_out()
    assert {i.split("-")[0] for i in fast} >= {i.split("-")[0] for i in sampled_out()}


def test_case_count():
    assert len(CASES) >= 50
    assert len({c.id for c in CASES}) == len(CASES)
