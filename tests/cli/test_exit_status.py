"""Exit statuses and error lines: library errors map to a status, hostile input files
and non-finite results are errors, an error under mpirun is printed once (issue 9,
defects 9.10, 9.13, 9.14).  Each docstring names the defect it covers; each failed
before its fix."""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from adversarial.helpers import (
    base_rod2d,
    check_failure,
    dump_toml,
    env,
    run_fxcb,
    snapshot,
)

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
