"""Regression tests of issue 9 (defects 9.1, 9.6-9.10, 9.13-9.15 and the output names of
``fxcb modes`` / ``fxcb study --quick``).  Each docstring names the defect it covers; each
failed before its fix.  Runs go through ``python -m fxcb`` in a subprocess."""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from adversarial.helpers import (
    EXAMPLES,
    base_rod2d,
    check_failure,
    dump_toml,
    env,
    example,
    run_fxcb,
    snapshot,
    temporaries,
)

# ----------------------------------------------------------------- helpers


def reduce_ok(spec: dict, d: Path, *extra: str, name: str = "spec.toml") -> dict:
    (d / name).write_text(dump_toml(spec))
    r = run_fxcb(["reduce", name, "--out", "out/model.h5", "--json", *extra], d, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "Traceback" not in r.stderr
    return json.loads(r.stdout)


def check_file_set(model: Path, xdmf: Path | None) -> None:
    """A complete, consistent set: the model file loads, its frequencies are the lowest
    eigenvalues of its own (K̄, M̄) (an independent dense solve, scipy.linalg.eigh), the
    XDMF parses as XML, names files of the set that exist, and meshio reads its mesh."""
    import scipy.linalg

    from fxcb import modelio

    body = modelio.load(model)
    r = body.stiffness.shape[0]
    nf = body.frequencies_hz.size
    assert 0 < nf <= r and body.node_basis.shape[2] == r and len(body.coordinate_labels) == r
    w2 = scipy.linalg.eigh(body.stiffness, body.mass, eigvals_only=True)[:nf]
    f = np.sqrt(np.clip(w2, 0, None)) / (2 * np.pi)
    # 1e-6 of the largest retained frequency²: two solves of the same small pencil
    assert np.max(np.abs(f**2 - body.frequencies_hz**2)) <= 1e-6 * np.max(f**2)
    if xdmf is None:
        return
    root = ET.parse(xdmf).getroot()
    grids = root.findall(".//Grid[@GridType='Collection']/Grid")
    assert len(grids) == nf
    # each HDF item names the XDMF's own .h5 (which then exists) or, for what the
    # model file holds (a 3D model's mesh and modes), the model file beside it
    h5 = xdmf.with_suffix(".h5")
    named = {item.text.strip().rsplit(":", 1)[0] for item in root.iter("DataItem")
             if item.get("Format") == "HDF"}
    assert named and named <= {h5.name, model.name}, named
    assert h5.is_file() == (h5.name in named)
    if body.gdim == 2:
        assert named == {h5.name}
    import meshio

    with meshio.xdmf.TimeSeriesReader(str(xdmf)) as reader:
        points, cells = reader.read_points_cells()
        assert points.shape[0] == body.node_coordinates.shape[0]
        assert reader.num_steps == nf


RECT_GEO = """SetFactory("OpenCASCADE");
Rectangle(1) = {{0, 0, 0, {L}, {H}}};
Physical Surface("body") = {{1}};
Physical Curve("end_x0") = {{4}};
Physical Curve("end_xL") = {{2}};
"""


def geo_spec(d: Path, geo_text: str, **mesh) -> dict:
    (d / "part.geo").write_text(geo_text)
    data = base_rod2d()
    data["geometry"] = {"kind": "file", "path": "part.geo", "thickness": 5.759e-3}
    data["interfaces"] = {"O": {"group": "end_x0"}, "A": {"group": "end_xL"}}
    data["mesh"].update(mesh)
    data["output"].pop("points", None)
    return data


# ----------------------------------------------------------------- 9.1


@pytest.mark.slow
def test_improved_cb_1_file_set_is_complete_and_consistent(tmp_path):
    """9.1: improved-cb-1 on extended_rod2d (only the method changed, coarsened) crashed
    with IndexError in the XDMF writer after writing a model file with 23 coordinates
    and 12 frequencies, and an .h5 without its .xdmf."""
    spec = base_rod2d()
    spec["reduction"]["method"] = "improved-cb-1"
    out = reduce_ok(spec, tmp_path)
    model = tmp_path / "out" / "model.h5"
    check_file_set(model, tmp_path / "out" / "model_modes.xdmf")
    assert out["xdmf"] and (tmp_path / out["xdmf"]).is_file()


def _component_examples() -> list[str]:
    names = []
    for p in sorted(EXAMPLES.glob("*.toml")):
        text = p.read_text()
        if "[geometry]" in text and "[model]" not in text:
            names.append(p.name)
    return names


_COARSE = {  # mesh.size [spec units] giving a few thousand DOFs at P1
    "conrod2d.toml": 6e-3, "conrod3d.toml": 8e-3, "extended_rod2d.toml": 5e-3,
    "extended_rod3d.toml": 6e-3, "rod3d_length_sweep.toml": 6e-3,
    "simply_supported_rod2d.toml": 5e-3, "simply_supported_rod3d.toml": 6e-3,
    "isection_conrod.toml": 8e-3, "bar_geo.toml": 1.2e-2, "bar_msh.toml": 8e-3,
    "bracket_step.toml": 8e-3, "conrod3d_stress.toml": 8e-3, "plate_hole.toml": 1e-2,
}
METHODS = ("normal-modes", "cb", "cb-orthogonal", "improved-cb-1", "improved-cb-2")


def test_every_component_example_is_covered():
    """The method × example matrix below covers every shipped component spec."""
    assert set(_component_examples()) == set(_COARSE)


@pytest.mark.slow
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("name", sorted(_COARSE))
def test_every_method_on_every_example(name, method, tmp_path):
    """9.1: every method through the CLI on every shipped component example gives a
    complete, consistent file set (model file + .xdmf + the .h5 of what the XDMF does
    not read from the model file)."""
    spec = example(name, mesh__size=_COARSE[name], mesh__order=1)
    spec["reduction"]["method"] = method
    spec.setdefault("output", {})["xdmf"] = True
    if spec["geometry"]["kind"] == "file":       # the part file beside the example
        spec["geometry"]["path"] = str(EXAMPLES / spec["geometry"]["path"])
    if method in ("improved-cb-1", "improved-cb-2") and \
            spec.get("reference", {}).get("conditions") == "mean-axis":
        pytest.skip("mean-axis goes with cb, cb-orthogonal or normal-modes")
    spec["reduction"]["fixed_interface_modes"] = min(spec["reduction"].get(
        "fixed_interface_modes", 20), 12)
    spec["reduction"]["modes"] = min(spec["reduction"].get("modes", 8), 8)
    reduce_ok(spec, tmp_path)
    check_file_set(tmp_path / "out" / "model.h5", tmp_path / "out" / "model_modes.xdmf")


# ----------------------------------------------------------------- 9.6


def _box_step(path: Path, unit: str = "M") -> None:
    import gmsh

    from geometry.common import ensure_session

    ensure_session()
    gmsh.clear()
    gmsh.model.add("box")
    gmsh.model.occ.addBox(0.0, 0.0, 0.0, 0.2, 0.02, 0.03)
    gmsh.model.occ.synchronize()
    gmsh.option.setString("Geometry.OCCTargetUnit", unit)  # the file records metres
    gmsh.write(str(path))
    gmsh.option.setString("Geometry.OCCTargetUnit", "")
    gmsh.clear()


@pytest.mark.slow
def test_step_in_si_and_mm_t_s(tmp_path):
    """9.6: units.system = "mm-t-s" with a STEP file read the geometry in metres (511 868
    Hz instead of 501 Hz).  The same 0.2 × 0.02 × 0.03 m steel box, free-free normal
    modes, in SI and in mm-t-s (lengths ×1e3, E in MPa, ρ in t/mm³): the frequencies
    in Hz agree to 1e-6 (a STEP file is meshed in metres and its nodes scaled to the
    spec's unit, so both runs have the same tetrahedra up to the scale; the unit systems
    are consistent, so only round-off separates them)."""
    step = tmp_path / "box.step"
    _box_step(step)
    common = {"reference": {"conditions": "mean-axis"},
              "reduction": {"method": "normal-modes", "modes": 10}}
    si = {"name": "box", "units": {"system": "SI"},
          "geometry": {"kind": "file", "path": "box.step"},
          "mesh": {"size": 0.1, "order": 2},
          "material": {"youngs_modulus": 2.1e11, "poissons_ratio": 0.3, "density": 7850.0},
          **common}
    mm = {**si, "units": {"system": "mm-t-s"}, "mesh": {"size": 100.0, "order": 2},
          "material": {"youngs_modulus": 2.1e5, "poissons_ratio": 0.3, "density": 7.85e-9}}
    (tmp_path / "si").mkdir()
    (tmp_path / "mm").mkdir()
    step_si = tmp_path / "si" / "box.step"
    step_mm = tmp_path / "mm" / "box.step"
    step_si.write_bytes(step.read_bytes())
    step_mm.write_bytes(step.read_bytes())
    f_si = np.array(reduce_ok(si, tmp_path / "si", "--no-xdmf")["frequencies_hz"])
    f_mm = np.array(reduce_ok(mm, tmp_path / "mm", "--no-xdmf")["frequencies_hz"])
    elastic = slice(6, None)          # six rigid-body modes first (free-free)
    assert f_si[6] > 1000.0           # a 0.2 m steel box bends above 1 kHz
    assert np.allclose(f_mm[elastic], f_si[elastic], rtol=1e-6, atol=0)
    from fxcb import modelio

    m_si = modelio.load(tmp_path / "si" / "out" / "model.h5").inertia["mass"]
    m_mm = modelio.load(tmp_path / "mm" / "out" / "model.h5").inertia["mass"]
    # mass ρ V = 7850 × 0.2 × 0.02 × 0.03 kg = 0.942 kg = 9.42e-4 t
    assert m_si == pytest.approx(0.942, rel=1e-9)
    assert m_mm == pytest.approx(0.942e-3, rel=1e-9)


# ----------------------------------------------------------------- 9.7


@pytest.mark.slow
def test_scene_cache_keys_the_geometry_file_contents(tmp_path):
    """9.7: after editing the .geo, ``fxcb simulate`` reused the model reduced from the
    old file ("model: cached"); and a corrupt cache entry made every later run exit 2."""
    spec = geo_spec(tmp_path, RECT_GEO.format(L=0.4572, H=5.499e-3))
    (tmp_path / "spec.toml").write_text(dump_toml(spec))
    scene = {"name": "s", "model": {"spec": "spec.toml"},
             "time": {"end": 1e-3, "step": 1e-4},
             "output": {"points": ["A"], "quantities": ["displacement"]}}
    (tmp_path / "scene.toml").write_text(dump_toml(scene))

    def run() -> tuple[subprocess.CompletedProcess, list[float]]:
        r = run_fxcb(["simulate", "scene.toml", "--out", "o", "--cache", "cache", "--json"],
                     tmp_path, timeout=600)
        assert r.returncode == 0, r.stderr[-3000:]
        return r, json.loads(r.stdout)["frequencies_hz"]

    r1, f1 = run()
    r2, f2 = run()
    assert "model: cached" in r2.stderr and f2 == f1
    # half the length: the first bending frequency about 4 × higher (∝ 1/L²)
    (tmp_path / "part.geo").write_text(RECT_GEO.format(L=0.2286, H=5.499e-3))
    r3, f3 = run()
    assert "model: cached" not in r3.stderr
    assert f3[0] > 3.0 * f1[0]
    entries = sorted((tmp_path / "cache").glob("*.h5"))
    assert len(entries) == 2
    for e in entries:
        e.write_bytes(b"garbage, not HDF5")
    r4, f4 = run()
    notes = [ln for ln in r4.stderr.splitlines() if ln.startswith("fxcb: note:")]
    assert len(notes) == 1 and "recomputing" in notes[0]
    assert np.allclose(f4, f3, rtol=1e-9)


# ----------------------------------------------------------------- 9.8

from geometry.fromfile import GEO_UNSAFE, check_geo  # noqa: E402

DIRECTIVE_SOURCES = {
    "system": 'System "touch {m}";',
    "systemcall": 'SystemCall "touch {m}";',
    "nonblockingsystemcall": 'NonBlockingSystemCall "touch {m}";',
    "onelabrun": 'OnelabRun("x", "touch {m}");',
    "sendtoserver": 'SendToServer "x";',
    "include": 'Include "other.geo";',
    "merge": 'Merge "other.msh";',
    "mergewithboundingbox": 'MergeWithBoundingBox "other.msh";',
    "shapefromfile": 'v() = ShapeFromFile("other.step");',
    "save": 'Save "{m}";',
    "print": 'Print "{m}";',
    "createdir": 'CreateDir "{m}";',
    "deletefile": 'DeleteFile "{m}";',
    "renamefile": 'RenameFile "a", "{m}";',
    "plugin": 'Plugin(Skin).Run;',
    "sleep": 'Sleep 100;',
    "delete model": 'Delete Model;',
    "solver": 'Solver.Executable0 = "/bin/sh";',
    "general": 'General.OptionsFileName = "{m}";',
    "exit": 'Exit;',
    "abort": 'Abort;',
    "printf >": 'Printf("x") > "{m}";',
}


def test_every_listed_directive_has_a_case():
    assert set(DIRECTIVE_SOURCES) == set(GEO_UNSAFE)


@pytest.mark.parametrize("name", sorted(DIRECTIVE_SOURCES))
@pytest.mark.parametrize("variant", ["plain", "upper", "after-comment", "split-lines"])
def test_geo_directive_is_refused(name, variant, tmp_path):
    """9.8: a user .geo is a gmsh program (System runs a shell command, Printf > writes a
    file, Exit ends the process with status 0 and nothing written): each such directive
    is refused, naming the file and line, in any letter case and layout."""
    src = DIRECTIVE_SOURCES[name].format(m=tmp_path / "marker")
    if variant == "upper":
        src = src.upper()
    elif variant == "after-comment":
        src = "/* a comment; System \"x\"; */ // line comment\n" + src
    elif variant == "split-lines":
        src = src.replace(" ", "\n  ", 1) if " " in src else src
    text = 'SetFactory("OpenCASCADE");\nPoint(1) = {0, 0, 0};\n' + src + "\n"
    path = tmp_path / "p.geo"
    path.write_text(text)
    with pytest.raises(ValueError) as info:
        check_geo(path, trust=False)
    msg = str(info.value)
    assert f"{path}:" in msg and f"'{name}'" in msg
    line = int(msg.split(f"{path}:")[1].split(":")[0])
    assert line >= 3


@pytest.mark.parametrize("src", [
    'Printf("System Exit Include %g", 1);',            # words inside strings
    '// System "rm -rf /";\n/* Exit; */',                # comments
    'Mesh.Save = 1; x = Mesh.Print;',                    # option fields are not commands
    'systemic = 1; exit_code = 2; Printf("a %g", 3);',   # identifiers that contain them
])
def test_geo_harmless_text_is_accepted(src, tmp_path):
    """9.8: strings, comments and longer identifiers are not directives."""
    path = tmp_path / "p.geo"
    path.write_text(src + "\n")
    check_geo(path, trust=False)


@pytest.mark.parametrize("src,what", [
    ('/* never closed', "unterminated"),
    ('s = "never closed;', "unterminated"),
    ('Point(1) = {0, 0, 0}; \u00a7', "unexpected character"),
])
def test_geo_that_cannot_be_tokenized_is_refused(src, what, tmp_path):
    path = tmp_path / "p.geo"
    path.write_text(src)
    with pytest.raises(ValueError, match=what):
        check_geo(path, trust=False)


def test_trusted_geo_may_include_but_never_exit(tmp_path):
    """9.8: with geometry.trust_geo_code = true, an Include runs; an Exit in the included
    file is refused all the same (gmsh would end the process with status 0)."""
    (tmp_path / "other.geo").write_text("L = 1;\n")
    main = tmp_path / "p.geo"
    main.write_text('Include "other.geo";\nPoint(1) = {0, 0, 0};\n')
    with pytest.raises(ValueError, match="trust_geo_code"):
        check_geo(main, trust=False)
    check_geo(main, trust=True)
    (tmp_path / "other.geo").write_text("L = 1;\nExit;\n")
    with pytest.raises(ValueError, match="other.geo:2: 'exit'"):
        check_geo(main, trust=True)
    main.write_text('Include StrCat("oth", "er.geo");\n')
    with pytest.raises(ValueError, match="computed file name"):
        check_geo(main, trust=True)


@pytest.mark.slow
def test_system_in_geo_runs_nothing_through_the_cli(tmp_path):
    """9.8: through the CLI, a .geo with System is refused before gmsh runs it: the
    shell command's marker file is never created, exit 2, one line naming file:line."""
    marker = tmp_path / "PWNED"
    spec = geo_spec(tmp_path, RECT_GEO.format(L=0.4572, H=5.499e-3)
                    + f'System "touch {marker}";\n')
    (tmp_path / "spec.toml").write_text(dump_toml(spec))
    before = snapshot(tmp_path)
    r = run_fxcb(["reduce", "spec.toml", "--out", "out/model.h5"], tmp_path)
    check_failure(r, ("part.geo:6", "trust_geo_code"), watched=[tmp_path], before=before)
    assert not marker.exists()


@pytest.mark.slow
def test_exit_in_geo_is_not_success(tmp_path):
    """9.8: a .geo ending in Exit ended fxcb with status 0 and nothing written."""
    spec = geo_spec(tmp_path, RECT_GEO.format(L=0.4572, H=5.499e-3) + "Exit;\n")
    spec["geometry"]["trust_geo_code"] = True
    (tmp_path / "spec.toml").write_text(dump_toml(spec))
    before = snapshot(tmp_path)
    r = run_fxcb(["reduce", "spec.toml", "--out", "out/model.h5"], tmp_path)
    check_failure(r, ("part.geo:6", "exit"), watched=[tmp_path], before=before)


# ----------------------------------------------------------------- 9.9

SLOW_WRITE = """
import os, sys, time
import fxcb.modelio.files as files
real = files._write_bytes
def slow(path, data):
    fd = os.open(path, os.O_WRONLY | os.O_TRUNC)
    os.write(fd, data[: len(data) // 2])
    os.close(fd)
    print("HALF-WRITTEN", path, file=sys.stderr, flush=True)
    time.sleep(60)
    real(path, data)
files._write_bytes = slow
from fxcb.cli import main
sys.exit(main(sys.argv[1:]))
"""

SLOW_PLOT = """
import sys, time
import fxcb.modelio.files as files
real = files.figure_writer
def slow(fig, dpi):
    write = real(fig, dpi)
    def drawn(tmp):
        print("PLOTTING", file=sys.stderr, flush=True)
        time.sleep(60)
        write(tmp)
    return drawn
files.figure_writer = slow
from fxcb.cli import main
sys.exit(main(sys.argv[1:]))
"""


def _start(script: str, args: list[str], d: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", script, *args], cwd=d, env=env(),
                            stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True)


def _wait_for(proc: subprocess.Popen, marker: str, timeout: float = 120) -> list[str]:
    lines = []
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        line = proc.stderr.readline()
        if not line:
            break
        lines.append(line)
        if marker in line:
            return lines
    proc.kill()
    raise AssertionError("marker never seen:\n" + "".join(lines))


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_signal_mid_write_leaves_the_old_set(sig, tmp_path):
    """9.9: SIGTERM or SIGHUP during the write left .model.h5.XXXX.h5 temporaries and
    could leave a new model file beside old mode shapes.  A real signal sent while a
    member of the set is half written: exit 128 + N, temporaries removed, the earlier
    model file and XDMF pair byte-for-byte as they were, and the message says nothing
    was written."""
    spec = base_rod2d()
    reduce_ok(spec, tmp_path)                       # the earlier, good set
    out = tmp_path / "out"
    before = snapshot(out)
    spec["material"]["youngs_modulus"] = 1.0e11     # a different model
    (tmp_path / "spec.toml").write_text(dump_toml(spec))
    proc = _start(SLOW_WRITE, ["reduce", "spec.toml", "--out", "out/model.h5"], tmp_path)
    _wait_for(proc, "HALF-WRITTEN")
    assert temporaries(out)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, err
    assert "Traceback" not in err
    assert f"interrupted ({signal.Signals(sig).name}); nothing was written" in err
    assert not temporaries(out)
    assert snapshot(out) == before


@pytest.mark.slow
def test_interrupt_while_the_plot_is_drawn_leaves_the_old_set(tmp_path):
    """9.9: Ctrl-C after the model's rename said "nothing was written".  The --plot PNG
    now belongs to the model's set (one commit point): interrupted while the PNG is
    drawn, the run writes nothing, says so, leaves no temporary, and the model of an
    earlier run stays as it was."""
    (tmp_path / "spec.toml").write_text(dump_toml(base_rod2d()))
    first = subprocess.run([sys.executable, "-m", "fxcb", "reduce", "spec.toml", "--out",
                            "out/model.h5"], cwd=tmp_path, env=env(), capture_output=True,
                           text=True)
    assert first.returncode == 0, first.stderr
    before = (tmp_path / "out" / "model.h5").read_bytes()
    proc = _start(SLOW_PLOT, ["reduce", "spec.toml", "--out", "out/model.h5", "--plot"],
                  tmp_path)
    _wait_for(proc, "PLOTTING")
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    line = [ln for ln in err.splitlines() if "interrupted" in ln][0]
    assert "nothing was written" in line, line
    assert (tmp_path / "out" / "model.h5").read_bytes() == before
    assert not (tmp_path / "out" / "model_modes.png").exists()
    assert not temporaries(tmp_path / "out")


def _tmpfs(path: Path, size: str) -> bool:
    path.mkdir()
    if os.geteuid() != 0:
        return False
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                       capture_output=True)
    return r.returncode == 0


def _fsize_limit(limit: int):
    def pre() -> None:
        import resource

        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)    # EFBIG instead of a kill
    return pre


@pytest.mark.slow
@pytest.mark.parametrize("how", ["tmpfs", "rlimit"])
def test_full_disk_is_exit_2_naming_the_file(how, tmp_path):
    """9.9: a full disk gave about 100 lines of h5py tracebacks and a segfault.  Now:
    exit 2, one line naming the file and saying the disk is full, no temporaries."""
    (tmp_path / "spec.toml").write_text(dump_toml(base_rod2d()))
    disk = tmp_path / "disk"
    kw = {}
    if how == "tmpfs":
        if not _tmpfs(disk, "96k"):
            pytest.skip("cannot mount a tmpfs here (needs root)")
    else:
        disk.mkdir()
        kw["preexec_fn"] = _fsize_limit(96 * 1024)
    # Open MPI's PMIx keeps its data in shared-memory files, which RLIMIT_FSIZE limits too
    extra = {"PMIX_MCA_gds": "hash"}
    try:
        r = run_fxcb(["reduce", "spec.toml", "--out", f"{disk}/model.h5"], tmp_path,
                     extra_env=extra, **kw)
        check_failure(r, (f"{disk}/", ("disk is full",)), watched=[disk],
                      before={})
        assert "model" in r.stderr.splitlines()[-1]
    finally:
        if how == "tmpfs":
            subprocess.run(["umount", str(disk)], capture_output=True)


# ----------------------------------------------------------------- 9.10

from fxcb.cli import _classify  # noqa: E402


class _FakePetscError(Exception):
    pass


_FakePetscError.__module__ = "petsc4py.PETSc"
_FakePetscError.__name__ = "Error"


@pytest.mark.parametrize("exc,stage,code,words", [
    (np.linalg.LinAlgError("Matrix is singular"), "reduce (cb)", 3, ["reduce (cb)", "LinAlgError"]),
    (_FakePetscError("error code 76"), "factorise", 3, ["factorise", "PETSc"]),
    (MemoryError(), "mesh", 2, ["out of memory", "mesh"]),
    (RecursionError("maximum recursion depth"), None, 2, ["spec.toml", "nested"]),
    (UnicodeDecodeError("utf-8", b"\xff", 0, 1, "invalid start byte"), None, 2, ["spec.toml"]),
    (Exception("OpenCASCADE exception BRep_API"), "mesh", 2, ["geometry", "gmsh"]),
    (RuntimeError("boom"), "assemble", 3, ["assemble", "RuntimeError"]),
    (FloatingPointError("overflow"), "second stage", 3, ["second stage"]),
    (KeyError("interfaces.A"), None, 2, ["interfaces.A"]),
    (ZeroDivisionError("division by zero"), "outputs", 3, ["outputs"]),
])
def test_library_errors_map_to_an_exit_status(exc, stage, code, words):
    """9.10: errors of gmsh/OpenCASCADE, PETSc, LAPACK or numpy escaped as tracebacks
    with exit 1.  Bad input → 2 naming the file; a failed stage → 3 naming it."""
    from fxcb import errors

    errors.reset_stage()
    if stage:
        errors.set_stage(stage)
    got, message = _classify(exc, argparse.Namespace(spec=Path("spec.toml")))
    errors.reset_stage()
    assert got == code, message
    for w in words:
        assert w in message, message
    assert "\n" not in message


@pytest.mark.slow
def test_deep_toml_and_dev_zero(tmp_path):
    """9.10: a 3000-deep nested TOML array (RecursionError) and ``fxcb reduce /dev/zero``
    (read forever, then MemoryError / UnicodeDecodeError) escaped as tracebacks."""
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 3000 + "]" * 3000 + "\n")
    before = snapshot(tmp_path)
    r = run_fxcb(["reduce", "deep.toml", "--out", "out/m.h5"], tmp_path)
    check_failure(r, ("deep.toml",), watched=[tmp_path], before=before)
    r = run_fxcb(["reduce", "/dev/zero", "--out", "out/m.h5"], tmp_path, timeout=30)
    check_failure(r, ("/dev/zero",), watched=[tmp_path], before=before)


MSH_NAN = """$MeshFormat
2.2 0 8
$EndMeshFormat
$PhysicalNames
2
2 1 "body"
1 2 "left"
$EndPhysicalNames
$Nodes
4
1 0 0 0
2 1 0 0
3 1 nan 0
4 0 1 0
$EndNodes
$Elements
3
1 2 2 1 1 1 2 3
2 2 2 1 1 1 3 4
3 1 2 2 2 1 4
$EndElements
"""


@pytest.mark.slow
@pytest.mark.parametrize("text,expect", [
    (MSH_NAN, "non-finite"),
    (MSH_NAN.replace("$Nodes\n4\n", "$Nodes\n1000000000000\n"), "claims"),
    (MSH_NAN.replace("$Elements\n3\n", "$Elements\n1000000000000\n"), "claims"),
], ids=["nan-coordinate", "1e12-nodes", "1e12-elements"])
def test_msh_nan_or_huge_header(text, expect, tmp_path):
    """9.10: a NaN node coordinate or a header claiming 1e12 nodes in a .msh escaped
    as a traceback (or ran out of memory): exit 2 naming the file."""
    (tmp_path / "m.msh").write_text(text)
    data = base_rod2d()
    data["geometry"] = {"kind": "file", "path": "m.msh", "thickness": 1e-2}
    data["interfaces"] = {"O": {"group": "left"}}
    data["reference"] = {"conditions": ["O.ux", "O.uy", "O.rz"]}
    data["output"].pop("points", None)
    (tmp_path / "spec.toml").write_text(dump_toml(data))
    before = snapshot(tmp_path)
    r = run_fxcb(["reduce", "spec.toml", "--out", "out/m.h5"], tmp_path)
    check_failure(r, ("m.msh", expect), watched=[tmp_path], before=before)


# ----------------------------------------------------------------- 9.13

BEAM_SCENE = {
    "name": "nan", "model": {"beam": "simply_supported", "method": "normal-modes",
                             "modes": 4},
    "time": {"end": 1e-3, "step": 1e-4},
    "output": {"points": ["node7"], "quantities": ["displacement"]},
}


@pytest.mark.slow
@pytest.mark.parametrize("edit", ["force-1e308", "rate-1e200"])
def test_non_finite_result_is_exit_3(edit, tmp_path):
    """9.13: a 1e308 N force (or a 1e200 rad/s rate) exited 0 with bare NaN in
    summary.json.  A non-finite result is a failure (exit 3) and nothing is written,
    not even the output directory."""
    scene = json.loads(json.dumps(BEAM_SCENE))
    if edit == "force-1e308":
        scene["loads"] = [{"kind": "force", "at": "node7", "force": [0.0, 1e308] ,
                           "profile": "step"}]
    else:
        scene["motion"] = {"kind": "rotation", "joint": "O", "rate": 1e200}
    (tmp_path / "scene.toml").write_text(dump_toml(scene))
    out = tmp_path / "o"
    r = run_fxcb(["simulate", "scene.toml", "--out", str(out)], tmp_path)
    check_failure(r, (("integrate", "outputs"), "non-finite"), code=3, watched=[out],
                  before={})
    assert not out.exists()          # not even an empty directory


def test_every_json_write_is_strict():
    """9.13: every JSON file fxcb writes parses with a strict parser: no json.dump(s)
    in fxcb/ writes a file or stdout without allow_nan=False or strict_json (hashes and
    the study's worker protocol are not outputs)."""
    root = Path(__file__).resolve().parents[1] / "fxcb"
    exempt = ("sha256", "FXCB_STUDY", 'attrs["units"]', "json.dumps(job)")
    offenders = []
    for p in root.rglob("*.py"):
        text = p.read_text()
        start = 0
        while (i := text.find("json.dump", start)) >= 0:
            j = text.index("(", i)
            depth, k = 0, j
            while True:                      # the call's text, to its closing paren
                depth += {"(": 1, ")": -1}.get(text[k], 0)
                if depth == 0:
                    break
                k += 1
            call = text[i:k + 1]
            line = text[text.rfind("\n", 0, i) + 1:text.find("\n", k)]
            if "allow_nan=False" not in call and not any(e in line for e in exempt):
                offenders.append(f"{p.relative_to(root.parent)}: {line.strip()}")
            start = k
    assert not offenders, "\n".join(offenders)


# ----------------------------------------------------------------- 9.14


@pytest.mark.mpi
@pytest.mark.slow
def test_mpi_error_printed_once_without_banner(tmp_path):
    """9.14: under mpirun -n 2 an input error was printed by both ranks and followed by
    Open MPI's MPI_Abort banner."""
    import shutil

    if shutil.which("mpirun") is None:
        pytest.skip("no mpirun")
    data = base_rod2d()
    data["material"]["poissons_ratio"] = 0.7
    (tmp_path / "spec.toml").write_text(dump_toml(data))
    # -q: without it mpirun adds its own "a process returned a non-zero exit code" notice
    r = subprocess.run(["mpirun", "--allow-run-as-root", "-q", "-n", "2",
                        sys.executable, "-m", "fxcb", "reduce", "spec.toml", "--out",
                        "out/m.h5"], cwd=tmp_path, env=env(), capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "material.poissons_ratio" in lines[0], r.stderr
    assert "MPI_ABORT" not in r.stderr and "MPI_Abort" not in r.stderr


# ----------------------------------------------------------------- 9.15


@pytest.mark.slow
def test_name_with_xml_characters_gives_valid_xdmf(tmp_path):
    """9.15: a spec name with <, & or " gave an .xdmf that is not valid XML."""
    spec = base_rod2d()
    spec["name"] = 'rod <1> & "two"'
    reduce_ok(spec, tmp_path)
    xdmf = tmp_path / "out" / "model_modes.xdmf"
    root = ET.parse(xdmf).getroot()
    names = [g.get("Name") for g in root.iter("Grid")]
    assert any('rod <1> & "two"' in n for n in names)


@pytest.mark.slow
def test_mesh_size_coarsens_a_geo_with_point_sizes(tmp_path):
    """9.15: mesh.size could not coarsen a .geo that sets its own point sizes (here
    1e-4 m at every point: 4573 × 56 nodes, ~5e5 DOFs before).  The file's sizes now
    refine at most to mesh.size / 4 = 1.25 mm: the strip 0.4572 × 0.0055 m gets about
    367 × 6 nodes, ~4.4e3 DOFs (P1, 2 per node)."""
    geo = """SetFactory("OpenCASCADE");
Rectangle(1) = {0, 0, 0, 0.4572, 5.499e-3};
MeshSize{ PointsOf{ Surface{1}; } } = 1e-4;
Physical Surface("body") = {1};
Physical Curve("end_x0") = {4};
Physical Curve("end_xL") = {2};
"""
    out = reduce_ok(geo_spec(tmp_path, geo), tmp_path, "--no-xdmf")
    assert 2000 < out["dofs"]["full"] < 10000


@pytest.mark.slow
def test_msh_says_mesh_size_is_ignored(tmp_path):
    """9.15: mesh.size was required but silently ignored for a .msh: a one-line note."""
    import gmsh

    from geometry.common import ensure_session

    geo = geo_spec(tmp_path, RECT_GEO.format(L=0.4572, H=5.499e-3))
    ensure_session()
    gmsh.open(str(tmp_path / "part.geo"))
    gmsh.option.setNumber("Mesh.MeshSizeMax", 5e-3)
    gmsh.model.mesh.generate(2)
    gmsh.write(str(tmp_path / "part.msh"))
    gmsh.clear()
    geo["geometry"]["path"] = "part.msh"
    (tmp_path / "spec.toml").write_text(dump_toml(geo))
    r = run_fxcb(["reduce", "spec.toml", "--out", "out/m.h5", "--no-xdmf"], tmp_path)
    assert r.returncode == 0, r.stderr
    notes = [ln for ln in r.stderr.splitlines() if ln.startswith("fxcb: note:")]
    assert len(notes) == 1 and "mesh.size is ignored" in notes[0]
    # without mesh.size: the same model, no note
    geo["mesh"].pop("size")
    (tmp_path / "spec.toml").write_text(dump_toml(geo))
    r2 = run_fxcb(["reduce", "spec.toml", "--out", "out/m2.h5", "--no-xdmf", "--json"], tmp_path)
    assert r2.returncode == 0, r2.stderr
    assert not [ln for ln in r2.stderr.splitlines() if ln.startswith("fxcb: note:")]
    from fxcb import modelio

    f1 = modelio.load(tmp_path / "out" / "m.h5").frequencies_hz
    f2 = modelio.load(tmp_path / "out" / "m2.h5").frequencies_hz
    assert np.array_equal(f1, f2)      # the same mesh: bit-identical frequencies


# ----------------------------------------------------------------- output names


@pytest.mark.slow
def test_modes_does_not_overwrite_the_reduced_model(tmp_path):
    """``fxcb modes`` wrote over the model file ``fxcb reduce`` wrote for the same spec;
    its default name now carries '_normal'."""
    spec = base_rod2d()
    spec["output"]["file"] = "res/rod.h5"
    (tmp_path / "spec.toml").write_text(dump_toml(spec))
    assert run_fxcb(["reduce", "spec.toml", "--no-xdmf"], tmp_path).returncode == 0
    before = snapshot(tmp_path / "res")
    r = run_fxcb(["modes", "spec.toml", "--no-xdmf"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "res" / "rod_normal.h5").is_file()
    assert snapshot(tmp_path / "res")[str(tmp_path / "res" / "rod.h5")] == \
        before[str(tmp_path / "res" / "rod.h5")]


def test_study_quick_has_its_own_default_directory():
    """``fxcb study --quick`` wrote over the full study's results."""
    from fxcb.cli import build_parser, study

    args = build_parser().parse_args(["study", "--quick"])
    assert args.out is None
    assert study.QUICK_OUT != study.DEFAULT_OUT
    assert "--quick" in build_parser()._subparsers._group_actions[0].choices["study"].format_help()


# ----------------------------------------------------------------- 9.2


def _off_grid(spec: dict, third: bool) -> dict:
    if third:       # a third joint at x = 0.1 m: 0.1 / 0.4572 is no multiple of 1/240
        spec["interfaces"]["B"] = {"at": [0.1, 0.0]}
    else:           # joint A at 0.3 m instead of 2L/3
        spec["interfaces"]["A"]["at"] = [0.3, 0.0]
    return spec


@pytest.mark.slow
@pytest.mark.parametrize("third", [False, True], ids=["A-at-0.3", "third-joint"])
def test_rod_joint_off_the_1d_grid_is_reported_not_an_error(third, tmp_path):
    """9.2: a joint off the 1D beam's grid exited 2 after writing the outputs.  Now the
    reduce succeeds, the model set is complete and the report says in one line why
    there is no 1D comparison."""
    spec = _off_grid(base_rod2d(), third)
    (tmp_path / "spec.toml").write_text(dump_toml(spec))
    r = run_fxcb(["reduce", "spec.toml", "--out", "out/model.h5", "--no-xdmf"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    lines = [ln for ln in r.stdout.splitlines() if ln.startswith("1D beam comparison")]
    assert len(lines) == 1 and "not applicable" in lines[0] and "grid" in lines[0], r.stdout
    assert (tmp_path / "out" / "model.h5").is_file()


def test_reference1d_off_grid_comparison_does_not_apply():
    """9.2 in the library: compare_to_beam returns applies = False with the reason
    (no exception) when a joint is off every grid of ≤ 240 elements."""
    from fxcb import spec as specmod
    from fxcb.pipeline import reference1d

    s = specmod.parse(_off_grid(base_rod2d(), False))
    assert "grid" in reference1d.why_not(s)
    beam = reference1d.compare_to_beam(s, np.array([10.0]), np.zeros((4, 2, 1)))
    assert not beam.applies and "grid" in beam.reason
    on = specmod.parse(base_rod2d())        # A at 2L/3: on the 12-element grid
    assert reference1d.why_not(on) == ""


@pytest.mark.slow
def test_sweep_goes_on_past_points_without_a_1d_reference(tmp_path):
    """9.2: `fxcb sweep` stopped at the first point whose joint was off the 1D grid.
    geometry.length 0.4 → 0.4572 with A at 0.3048 m: at L = 0.4 the joint is at
    0.762 L (off the grid), at 0.4572 it is at 2L/3 (on it); both points are reduced,
    the note is printed once."""
    spec = base_rod2d()
    spec["output"]["points"] = [[0.2, 0.0]]
    (tmp_path / "spec.toml").write_text(dump_toml(spec))
    r = run_fxcb(["sweep", "spec.toml", "--set", "geometry.length=0.4:0.4572:2", "--out", "o",
                  "--json"], tmp_path)
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout)["rows"]
    assert len(rows) == 2
    assert "ref1d_1_hz" not in rows[0] or rows[0]["ref1d_1_hz"] in ("", None)
    assert rows[1]["ref1d_1_hz"] > 0
    notes = [ln for ln in r.stderr.splitlines() if "no 1D beam comparison" in ln]
    assert len(notes) == 1, r.stderr


# ----------------------------------------------------------------- 9.11 / 9.12


def _parse_error(mutate) -> str:
    from fxcb import spec as specmod
    from fxcb.tomlread import SpecError

    data = base_rod2d()
    mutate(data)
    with pytest.raises(SpecError) as info:
        specmod.parse(data)
    return str(info.value)


def test_mesh_guard_is_derived_from_the_memory(monkeypatch):
    """9.11: mesh.size = 2e-5 on the 2D rod is about 1.2 · 2 · 0.4572 · 5.5e-3 / h² =
    1.5e7 DOFs at P1, 45 GB at 3 kB per DOF: refused on a 24 GB machine, accepted when
    FXCB_MEMORY_GB says 100 GB.  A size below gmsh's tolerance (1e-8 × 0.4572 m) is
    named as mesh.size."""
    from fxcb import budget

    monkeypatch.setenv(budget.ENV, "24")
    msg = _parse_error(lambda d: d["mesh"].__setitem__("size", 2e-5))
    assert msg.startswith("mesh.size:") and "FXCB_MEMORY_GB" in msg
    monkeypatch.setenv(budget.ENV, "100")
    from fxcb import spec as specmod

    data = base_rod2d()
    data["mesh"]["size"] = 2e-5
    assert specmod.parse(data).mesh.size == 2e-5
    assert _parse_error(lambda d: d["mesh"].__setitem__("size", 1e-12)).startswith(
        "mesh.size: 1e-12 is below gmsh's geometric tolerance")
    monkeypatch.setenv(budget.ENV, "lots")
    with pytest.raises(ValueError, match="FXCB_MEMORY_GB"):
        budget.memory_bytes()


def test_memory_default_is_the_physical_memory(monkeypatch):
    from fxcb import budget

    monkeypatch.setenv(budget.ENV, "1000")
    monkeypatch.delenv(budget.ENV)
    assert budget.memory_bytes() == os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


def test_material_outside_the_range_of_solids_names_the_key():
    """9.12: E = 1e308 or ρ = 1e-300 failed late (or not at all); in mm-t-s, an SI
    density (7850 t/mm³) is refused as well."""
    assert _parse_error(lambda d: d["material"].__setitem__("youngs_modulus", 1e308)) \
        .startswith("material.youngs_modulus:")
    assert _parse_error(lambda d: d["material"].__setitem__("density", 1e-300)) \
        .startswith("material.density:")

    def mm(d: dict) -> None:
        d["units"] = {"system": "mm-t-s"}
        d["geometry"] = {"kind": "rod2d"}
        d["material"] = {"youngs_modulus": 2.068e5, "poissons_ratio": 0.3, "density": 7840.0}
        d["interfaces"]["A"]["at"] = [304.8, 0.0]
        d["mesh"]["size"] = 5.0

    assert _parse_error(mm).startswith("material.density:")


@pytest.mark.slow
def test_sweep_point_outside_refused_before_meshing(tmp_path):
    """9.12: an output point beyond the rod's end stopped a sweep at the first point
    after its meshing and reduction; every point's spec is now refused before any work."""
    (tmp_path / "spec.toml").write_text(dump_toml(base_rod2d()))   # a point at x = 0.4572
    r = run_fxcb(["sweep", "spec.toml", "--set", "geometry.length=0.4:0.4572:2", "--out", "o"],
                 tmp_path)
    line = check_failure(r, ("output.points[1]",))
    assert "[fxcb" not in r.stderr, "refused only after the first point's work"
    assert line


def test_output_path_refused_before_meshing(tmp_path):
    """9.12: a NUL or an over-long output.file was found only when writing."""
    assert _parse_error(lambda d: d.setdefault("output", {}).__setitem__(
        "file", "a\u0000b.h5")).startswith("output.file:")
    assert _parse_error(lambda d: d.setdefault("output", {}).__setitem__(
        "file", "r/" + "x" * 300 + ".h5")).startswith("output.file:")


@pytest.mark.slow
def test_sweep_points_guard(tmp_path):
    """9.11: a sweep of 1e12 points was a MemoryError (1 kB per point: 1000 TB)."""
    (tmp_path / "spec.toml").write_text(dump_toml(base_rod2d()))
    r = run_fxcb(["sweep", "spec.toml", "--set", "geometry.length=0.3:0.6:1000000000000",
                  "--out", "o"], tmp_path)
    # a --set range error is argparse's usage error: exit 2, the message names --set
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "--set" in r.stderr.strip().splitlines()[-1] and "sweep points" in r.stderr
    assert not (tmp_path / "o").exists()



def test_memory_option_applies_before_the_sweep_range_is_read(monkeypatch, capsys):
    """fxcb --memory-gb sets the limit before --set is converted: 1e5 points (100 MB at
    1 kB each) pass on this machine and are refused under --memory-gb 1e-5 (10 kB)."""
    from fxcb import budget
    from fxcb.cli import main as cli_main
    from fxcb.cli.sweep import _range

    monkeypatch.setenv(budget.ENV, "1000")      # restored after the test, whatever sets it
    monkeypatch.delenv(budget.ENV)
    assert _range("geometry.length=0.3:0.6:100000")[1].size == 100000
    assert cli_main(["--memory-gb", "1e-5", "sweep", "s.toml", "--set",
                     "geometry.length=0.3:0.6:100000"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--set" in err[0] and "1e-05 GB" in err[0]
    assert os.environ[budget.ENV] == "1e-05"


def test_msh_needs_no_mesh_size(tmp_path):
    """mesh.size is optional for a .msh (its own mesh is used) and required otherwise."""
    from fxcb import spec as specmod
    from fxcb.tomlread import SpecError

    (tmp_path / "m.msh").write_text("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n")
    data = base_rod2d()
    data["geometry"] = {"kind": "file", "path": str(tmp_path / "m.msh"), "thickness": 1e-2}
    del data["mesh"]
    assert specmod.parse(data).mesh.size == 0.0
    data["geometry"]["path"] = str(tmp_path / "m.geo")
    (tmp_path / "m.geo").write_text("Point(1) = {0, 0, 0};\n")
    with pytest.raises(SpecError, match="mesh"):
        specmod.parse(data)


# ----------------------------------------------------------------- warnings and notes


def _advice(mutate) -> list[str]:
    from fxcb import spec as specmod
    from fxcb.pipeline.advice import spec_warnings

    data = base_rod2d()
    mutate(data)
    return spec_warnings(specmod.parse(data))


def test_p1_on_a_slender_part_warns():
    """P1 triangles lock in bending: the 2D rod (L/h = 0.4572 / 5.499e-3 = 83) at P1
    gets the warning; at P2 it does not; a stubby rod (L = 4 h) at P1 does not."""
    w = _advice(lambda d: None)
    assert len(w) == 1 and w[0].startswith("warning: mesh.order = 1") and "83.1" in w[0]
    assert _advice(lambda d: d["mesh"].__setitem__("order", 2)) == []

    def stubby(d: dict) -> None:
        d["geometry"]["length"] = 0.022
        d["interfaces"]["A"]["at"] = [0.022, 0.0]
        d["output"]["points"] = []
        d["mesh"]["size"] = 2e-3

    assert _advice(stubby) == []


def test_near_incompressible_p2_on_a_coarse_mesh_warns():
    """ν = 0.495 at P2 with h = 5 mm across a 5.5 mm section (1.1 elements) warns;
    with h = 1 mm (5.5 elements, ≥ 4) it does not; ν = 0.3 never does."""
    def nu(value: float, size: float):
        def m(d: dict) -> None:
            d["material"]["poissons_ratio"] = value
            d["mesh"].update(order=2, size=size)
        return m

    w = _advice(nu(0.495, 5e-3))
    assert len(w) == 1 and "poissons_ratio = 0.495" in w[0]
    assert _advice(nu(0.495, 1e-3)) == []
    assert _advice(nu(0.3, 5e-3)) == []


@pytest.mark.slow
def test_cutoff_warning_and_cb_note_and_modes(tmp_path):
    """The cut-off rule (highest retained > 0.5 × highest fixed-interface frequency)
    fires for 8 modes on 6 fixed-interface modes and not for 3 on 20; cb with listed
    conditions says they are not applied and stores its rigid modes + `modes`."""
    def run(mutate) -> tuple[dict, list[str]]:
        spec = base_rod2d()
        spec["mesh"]["order"] = 2
        mutate(spec)
        (tmp_path / "spec.toml").write_text(dump_toml(spec))
        r = run_fxcb(["reduce", "spec.toml", "--out", "out/m.h5", "--json", "--no-xdmf"],
                     tmp_path)
        assert r.returncode == 0, r.stderr
        return json.loads(r.stdout), [ln for ln in r.stderr.splitlines()   # not completeness's
                                      if ln.startswith(("fxcb: warning", "fxcb: note"))
                                      and "static completeness" not in ln]

    _, lines = run(lambda d: d["reduction"].update(modes=8, fixed_interface_modes=6))
    assert len(lines) == 1 and "fixed-interface mode" in lines[0]
    _, lines = run(lambda d: d["reduction"].update(modes=3, fixed_interface_modes=20))
    assert lines == []
    # Residual vectors are static corrections stored above the modes: their Rayleigh
    # quotients lie far above the cut-off and must not raise the rule (they did), while
    # the modes below them still do.
    out, lines = run(lambda d: d["reduction"].update(modes=3, fixed_interface_modes=20,
                                                     residual_vectors=True))
    assert len(out["frequencies_hz"]) > 3                 # the residual vectors are stored
    assert lines == []
    _, lines = run(lambda d: d["reduction"].update(modes=8, fixed_interface_modes=6,
                                                   residual_vectors=True))
    assert len(lines) == 1 and "fixed-interface mode" in lines[0]
    out, lines = run(lambda d: d["reduction"].update(method="cb", modes=4,
                                                     fixed_interface_modes=20))
    assert len(lines) == 1 and "not applied" in lines[0]
    assert len(out["frequencies_hz"]) == out["rigid_modes"] + 4
    assert out["rigid_modes"] == 3        # free-free planar body: 3 rigid modes


def test_rotating_interface_forces_refused_when_the_scene_is_read():
    """9.12: interface_forces in a rotating scene were refused after the whole
    integration; the scene reader now refuses them (no model is loaded)."""
    import copy

    from adversarial.test_scenes import BASE, ROT

    from fxcb.scene import spec as scenespec
    from fxcb.tomlread import SpecError

    data = copy.deepcopy(BASE)
    data["motion"] = dict(ROT)
    data.setdefault("output", {})["quantities"] = ["interface_forces"]
    with pytest.raises(SpecError, match="output.quantities"):
        scenespec.parse(data)
