"""Command-line options and environment variables (issue 20, items 11 and 13):
`fxcb campbell --axis/--rate`, `fxcb sweep --set` with a non-finite end, argparse's
own errors, and `FXCB_MAX_INPUT_BYTES` / `FXCB_MEMORY_GB` — each one line naming the
option or variable, exit 2, nothing written."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from adversarial.helpers import (
    ROOT,
    base_rod2d,
    check_failure,
    dump_toml,
    example,
    run_fxcb,
    snapshot,
)


@pytest.fixture(scope="module")
def rod3d(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("campbell")
    spec = example("extended_rod3d.toml", mesh__size=6e-3, mesh__order=1)
    spec["reduction"]["fixed_interface_modes"] = 4
    spec["reduction"]["modes"] = 4
    (d / "spec.toml").write_text(dump_toml(spec))
    r = run_fxcb(["reduce", "spec.toml", "--out", "m.h5", "--no-xdmf"], d)
    assert r.returncode == 0, r.stderr
    return d / "m.h5"


def _campbell(model: Path, cwd: Path, *args: str):
    return run_fxcb(["campbell", model, "--no-stiffening", "--json", *args], cwd)


def test_huge_axis_components_normalise_like_the_unit_axis(rod3d, tmp_path):
    """`--axis 1e200,0,0` is the x axis (scaled by the largest component before the
    norm, which would overflow): the same diagram as `--axis x`, and not the one at
    rest."""
    ref = _campbell(rod3d, tmp_path, "--rate", "0:3000:3", "--axis", "x")
    big = _campbell(rod3d, tmp_path, "--rate", "0:3000:3", "--axis", "1e200,0,0")
    tiny = _campbell(rod3d, tmp_path, "--rate", "0:3000:3", "--axis", "1e-320,0,0")
    assert ref.returncode == big.returncode == tiny.returncode == 0, big.stderr + tiny.stderr
    a, b, c = (json.loads(r.stdout) for r in (ref, big, tiny))
    assert b["axis"] == c["axis"] == a["axis"] == [1.0, 0.0, 0.0]
    assert b["modes"] == a["modes"] == c["modes"]
    first = np.array(a["modes"]["1"])
    assert first[-1] != first[0]            # the rate changes the frequencies at all


@pytest.mark.parametrize("rate", ["nan:nan:2", "0:inf:2", "0:1e200:2", "-1:5:2", "5:1:2",
                                  "0:1000:1e9", "0:1000:10000000", "0:1000:2.5", "0:1000:0",
                                  "0:1000", "a:b:c"])
def test_bad_rate(rod3d, rate, tmp_path):
    before = snapshot(tmp_path)
    r = _campbell(rod3d, tmp_path, "--rate", rate, "--plot", str(tmp_path / "c.png"))
    check_failure(r, ("--rate",), watched=[tmp_path], before=before)


@pytest.mark.parametrize("axis", ["inf,0,0", "nan,0,0", "0,0,0", "1,2", "w", "1e400,0,0"])
def test_bad_axis(rod3d, axis, tmp_path):
    before = snapshot(tmp_path)
    r = _campbell(rod3d, tmp_path, "--rate", "0:10:2", "--axis", axis)
    check_failure(r, ("--axis",), watched=[tmp_path], before=before)


@pytest.mark.parametrize("argv", [["reduce", "--bogus"], ["campbell", "m.h5"],
                                  ["campbell", "m.h5", "--rate", "0:1:2", "--modes", "x"],
                                  ["export", "m.h5", "--to", "nastran"], ["nonsense"]])
def test_argparse_errors_are_one_line(argv, tmp_path):
    r = run_fxcb(argv, tmp_path)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("fxcb: error: "), r.stderr
    assert "usage:" not in r.stderr


@pytest.mark.parametrize("rng", ["1e-3:inf:2", "nan:1e-2:2", "1e-3:-inf:3"])
def test_sweep_range_with_a_non_finite_end(rng, tmp_path):
    (tmp_path / "spec.toml").write_text(dump_toml(base_rod2d()))
    before = snapshot(tmp_path)
    r = run_fxcb(["sweep", "spec.toml", "--set", f"mesh.size={rng}", "--out", "o"], tmp_path)
    line = check_failure(r, ("--set", "finite"), watched=[tmp_path], before=before)
    assert "got nan" not in line and "RuntimeWarning" not in r.stderr


@pytest.mark.parametrize("value", ["inf", "nan", "-5", "1e300", "lots"])
def test_max_input_bytes_variable(value, tmp_path):
    r = run_fxcb(["inspect", ROOT / "examples/parts/bracket.step"], tmp_path,
                 extra_env={"FXCB_MAX_INPUT_BYTES": value})
    check_failure(r, ("FXCB_MAX_INPUT_BYTES",), watched=[tmp_path], before={})


@pytest.mark.parametrize("value", ["inf", "nan", "0", "-1", "lots"])
def test_memory_variable_blamed_in_simulate(value, tmp_path):
    scene = {"name": "s", "model": {"beam": "simply_supported", "method": "normal-modes",
                                    "modes": 4},
             "time": {"end": 0.01, "step": 1e-5},
             "output": {"points": ["node7"], "quantities": ["displacement"]}}
    (tmp_path / "s.toml").write_text(dump_toml(scene))
    before = snapshot(tmp_path)
    r = run_fxcb(["simulate", "s.toml", "--out", "o"], tmp_path,
                 extra_env={"FXCB_MEMORY_GB": value})
    line = check_failure(r, ("FXCB_MEMORY_GB",), watched=[tmp_path], before=before)
    assert "time.step" not in line


def test_two_coordinate_nearest_on_a_3d_part(tmp_path):
    """`nearest = [x, y]` on the 3D bracket would be read at z = 0, a face it never
    meant: refused, naming the key."""
    import shutil
    import tomllib

    spec = tomllib.loads((ROOT / "examples/bracket_step.toml").read_text())
    shutil.copy(ROOT / "examples/parts/bracket.step", tmp_path / "bracket.step")
    spec["geometry"]["path"] = "bracket.step"
    spec["interfaces"] = {"left": {"nearest": [0.015, 0.02], "coupling": "rigid"}}
    spec["output"] = {"file": "out/b.h5", "xdmf": False}
    (tmp_path / "spec.toml").write_text(dump_toml(spec))
    before = snapshot(tmp_path)
    r = run_fxcb(["reduce", "spec.toml"], tmp_path)
    check_failure(r, ("interfaces.left.nearest", "3D"), watched=[tmp_path], before=before)
