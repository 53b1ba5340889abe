"""``mesh.size`` on geometry files: it coarsens a .geo with its own point sizes, and a
.msh says it is ignored (issue 9, defect 9.15).  Runs go through ``python -m fxcb``
in a subprocess."""
from __future__ import annotations

import numpy as np
import pytest
from adversarial.helpers import (
    dump_toml,
    run_fxcb,
)
from runs import RECT_GEO, geo_spec, reduce_ok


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
