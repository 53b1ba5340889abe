"""Matrix models (``geometry.kind = "matrices"``) asked for what they cannot give: no
elements (stress, prestress, Campbell's K_G, a rotating scene's stiffening), no cells
(output points by coordinates), one process.  Each refusal: exit 2, one line naming
the key (or the file), nothing written.  Next to them, what does work: output points
by grid id, used by a scene on the matrix spec.

The model: 8 grids of 6 DOFs with a random symmetric positive definite K = A Aᵀ + I and
M = I (48 DOFs, well under a second to reduce), one rigid interface on three grids.
"""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from adversarial.helpers import check_failure, dump_toml, env, run_fxcb, snapshot

SPEC = {
    "name": "tiny",
    "geometry": {"kind": "matrices", "stiffness": "k.mtx", "mass": "m.mtx", "nodes": "g.nodes"},
    "interfaces": {"A": {"grids": [11, 12, 13], "coupling": "rigid"}},
    "reference": {"conditions": ["A.ux", "A.uy", "A.uz", "A.rx", "A.ry", "A.rz"]},
    "reduction": {"method": "improved-cb-2", "fixed_interface_modes": 4, "modes": 4},
    "output": {"file": "out/tiny.h5", "points": [15, 18]},
}
SCENE = {
    "model": {"spec": "spec.toml"},
    "loads": [{"at": "grid15", "force": [0.0, "1 N", 0.0]}],
    "damping": {"modal_ratio": 0.05},
    "time": {"end": "1 s", "step": "10 ms"},
    "output": {"points": ["grid15", "grid18"]},
}
ROTATING = {"kind": "rotation", "joint": "A", "rate": 0.1}


def _write_model(d: Path) -> None:
    import scipy.sparse as sp

    from fxcb.assemble.matrices import write_matrix_market, write_nodes

    rng = np.random.default_rng(3)
    n = 48
    a = sp.random(n, n, density=0.3, random_state=4)
    write_matrix_market(d / "k.mtx", sp.csr_matrix(a @ a.T + sp.identity(n)))
    write_matrix_market(d / "m.mtx", sp.identity(n, format="csr"))
    write_nodes(d / "g.nodes", np.arange(11, 19), rng.random((8, 3)))


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory) -> Path:
    """The matrix files, the spec, and its reduced model file out/tiny.h5."""
    d = tmp_path_factory.mktemp("tiny")
    _write_model(d)
    (d / "spec.toml").write_text(dump_toml(SPEC))
    r = run_fxcb(["reduce", "spec.toml"], d)
    assert r.returncode == 0, r.stderr
    return d


def _copy(model_dir: Path, tmp_path: Path) -> Path:
    for name in ("k.mtx", "m.mtx", "g.nodes", "spec.toml"):
        shutil.copy(model_dir / name, tmp_path / name)
    return tmp_path


def _all(expect: str | tuple[str, ...]) -> tuple[str, ...]:
    """Every word the error line must contain."""
    return expect if isinstance(expect, tuple) else (expect,)


def _spec(**output) -> dict:
    data = json.loads(json.dumps(SPEC))
    data["output"].update(output)
    return data


@pytest.mark.parametrize("case, data, expect", [
    ("stress", _spec(stress=True), ("output.stress", "no elements")),
    ("prestress", _spec(prestress=True), ("output.prestress", "no elements")),
    ("point-by-coordinates", _spec(points=[[0.1, 0.2, 0.3]]), ("output.points[0]", "grid ids")),
    ("point-bool", _spec(points=[True]), "output.points[0]"),
    ("point-twice", _spec(points=[15, 15]), ("output.points[1]", "twice")),
    ("point-unknown-grid", _spec(points=[15, 99]), ("output.points", "grid 99")),
    ("mesh-table", {**SPEC, "mesh": {"size": 0.1}}, "mesh"),
])
def test_matrix_spec_refusals(case, data, expect, model_dir, tmp_path):
    d = _copy(model_dir, tmp_path)
    (d / "spec.toml").write_text(dump_toml(data))
    before = snapshot(d)
    r = run_fxcb(["reduce", "spec.toml"], d)
    check_failure(r, _all(expect), watched=[d], before=before)


def test_sweep_of_a_matrix_model(model_dir, tmp_path):
    d = _copy(model_dir, tmp_path)
    before = snapshot(d)
    r = run_fxcb(["sweep", "spec.toml", "--set", "reduction.modes=2:4:3", "--out", "s"], d)
    check_failure(r, ("geometry.kind", "matrix model"), watched=[d], before=before)  # both


def test_campbell_of_a_matrix_model(model_dir, tmp_path):
    """K_G needs elements: refused, naming the file and the way out; without the
    stiffening the diagram is computed."""
    model = model_dir / "out" / "tiny.h5"
    r = run_fxcb(["campbell", str(model), "--rate", "0:1:3", "--about", "A"], tmp_path)
    check_failure(r, (str(model), "matrix model", "--no-stiffening"), watched=[tmp_path],
                  before={})
    r = run_fxcb(["campbell", str(model), "--rate", "0:1:3", "--about", "A",
                  "--no-stiffening"], tmp_path)
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("case, edits, expect", [
    ("rotating-spec", {"motion": ROTATING},
     ("effects.geometric_stiffening", "matrix model")),
    ("rotating-file", {"motion": ROTATING, "model": {"file": "out/tiny.h5"}},
     ("model.file", "matrix model", "effects.geometric_stiffening")),
    ("stress-output", {"model": {"file": "out/tiny.h5"},
                       "output": {"points": ["grid15"], "quantities": ["stress"]}},
     ("output.quantities", "matrix model")),
    ("point-not-a-grid", {"model": {"file": "out/tiny.h5"}, "output": {"points": ["grid14"]}},
     ("output.points", "grid14")),
])
def test_matrix_scene_refusals(case, edits, expect, model_dir, tmp_path):
    d = _copy(model_dir, tmp_path)
    shutil.copytree(model_dir / "out", d / "out")
    (d / "scene.toml").write_text(dump_toml({**SCENE, **edits}))
    before = snapshot(d)
    r = run_fxcb(["simulate", "scene.toml", "--out", "o", "--cache", "cache"], d)
    check_failure(r, _all(expect), watched=[d], before=before)


def test_scene_on_a_matrix_spec_with_grid_points(model_dir, tmp_path):
    """A fixed-frame scene on the matrix spec: reduced on the fly (and cached), the
    force applied at grid 15, displacements recorded at grids 15 and 18."""
    d = _copy(model_dir, tmp_path)
    (d / "scene.toml").write_text(dump_toml(SCENE))
    r = run_fxcb(["simulate", "scene.toml", "--out", "o", "--cache", "cache", "--json"], d)
    assert r.returncode == 0, r.stderr
    final = json.loads(r.stdout)["final"]
    assert {"grid15.uy", "grid18.uz"} <= set(final)
    assert list((d / "cache").glob("tiny-*.h5"))


@pytest.mark.mpi
@pytest.mark.slow
def test_matrix_model_under_mpirun(model_dir, tmp_path):
    """A matrix model is reduced on one process: under mpirun -n 2, one line naming
    geometry.kind, exit 2, before any matrix is read, no MPI_Abort banner."""
    if shutil.which("mpirun") is None:
        pytest.skip("no mpirun")
    d = _copy(model_dir, tmp_path)
    before = snapshot(d)
    r = subprocess.run(["mpirun", "--allow-run-as-root", "-q", "-n", "2", sys.executable,
                        "-m", "fxcb", "reduce", "spec.toml"], cwd=d, env=env(),
                       capture_output=True, text=True, timeout=300)
    check_failure(r, ("geometry.kind", "one process"), watched=[d], before=before)
    assert "MPI_ABORT" not in r.stderr and "read matrices" not in r.stderr
