"""Guards read from the spec before meshing: the mesh guard from the memory, materials
outside the range of solids, sweep points, output paths (issue 9, defects 9.11 and
9.12).  Each docstring names the defect it covers."""
from __future__ import annotations

import os

import pytest
from adversarial.helpers import (
    base_rod2d,
    check_failure,
    dump_toml,
    run_fxcb,
)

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
