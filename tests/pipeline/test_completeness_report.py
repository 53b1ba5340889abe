"""Static completeness at the loads a model is meant to carry (``output.loads``) is a
warning; at the other unit loads (no load of the model acts there) it is a line of the
report.  The embedded default (``make demo``) declares the paper's transverse loads at
node 5 and the free end and runs clean.

The deficits come from the physics, not from the code's own numbers: six bending
modes of a cantilever carry no axial compliance at its tip (the axial mode of the bar
of examples/parts/bar.geo is at c/4L = 6.5 kHz, above the sixth bending mode), so a
unit axial load at the tip keeps ~0 % of its static compliance.
"""
from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from adversarial.helpers import dump_toml, error_line, run_fxcb
from paths import ROOT

from fxcb.cli import main


def _tip_spec(tmp_path: Path, **output) -> Path:
    d = tomllib.loads((ROOT / "examples" / "bar_msh.toml").read_text())
    del d["interfaces"]["tip"]
    d["geometry"]["path"] = str(ROOT / "examples" / "parts" / "bar.msh")
    d["output"] = {"file": str(tmp_path / "bar.h5"), "xdmf": False,
                   "points": [[0.2, 0.0, 0.0]], **output}
    p = tmp_path / "bar.toml"
    p.write_text(dump_toml(d))
    return p


def _warnings(err: str) -> list[str]:
    return [ln for ln in err.splitlines() if ln.startswith("fxcb: warning: static completeness")]


@pytest.mark.slow
def test_a_deficit_at_a_declared_load_warns(tmp_path, capsys):
    assert main(["reduce", str(_tip_spec(tmp_path, loads=["point0.ux"])), "--no-xdmf"]) == 0
    out = capsys.readouterr()
    (w,) = _warnings(out.err)
    assert "at point0.ux" in w


@pytest.mark.slow
def test_an_inertia_load_can_be_declared(tmp_path, capsys):
    """An axial acceleration of the cantilever loads it along its axis, where the six
    bending modes carry no compliance: declared, its deficit is the warning."""
    assert main(["reduce", str(_tip_spec(tmp_path, loads=["inertia.ux"])), "--no-xdmf"]) == 0
    (w,) = _warnings(capsys.readouterr().err)
    assert "at inertia.ux" in w


@pytest.mark.slow
def test_without_output_loads_every_load_is_declared(tmp_path, capsys):
    assert main(["reduce", str(_tip_spec(tmp_path)), "--no-xdmf"]) == 0
    assert len(_warnings(capsys.readouterr().err)) == 1


def test_a_deficit_at_an_undeclared_load_is_a_report_line(tmp_path, capsys):
    assert main(["reduce", str(_tip_spec(tmp_path, loads=[])), "--no-xdmf"]) == 0
    out = capsys.readouterr()
    assert not _warnings(out.err)
    (line,) = [ln for ln in out.out.splitlines() if ln.startswith("static completeness:")]
    # the axial loads (the tip's point0.ux and the axial acceleration inertia.ux) both
    # keep ~0 %: the line names the lowest of them
    assert ("at point0.ux" in line or "at inertia.ux" in line)
    assert "no load of the model acts there" in line


@pytest.mark.slow
@pytest.mark.parametrize("loads, key", [
    (["tip.uy"], "output.loads[0]"),           # no interface tip in this spec
    (["pointA.uy"], "output.loads[0]"),        # not a point<j> name
    (["point0.rz"], "output.loads[0]"),        # a point carries no moment
    (["root.uy", "root"], "output.loads[1]"),
    ("point0.uy", "output.loads"),
    (["inertia.xx"], "output.loads[0]"),       # inertia loads are ux … rz
])
def test_output_loads_names_are_checked(tmp_path, loads, key):
    spec = _tip_spec(tmp_path, loads=loads)
    r = run_fxcb(["reduce", str(spec)], cwd=tmp_path)
    assert r.returncode == 2
    line = error_line(r.stderr, late=False)
    assert key in line


@pytest.mark.slow
def test_the_demo_runs_clean(tmp_path):
    """``make demo`` is ``fxcb reduce --plot`` on the embedded default: no warning."""
    r = subprocess.run([sys.executable, "-m", "fxcb", "reduce", "--out",
                        str(tmp_path / "demo.h5"), "--no-xdmf"], capture_output=True,
                       text=True, timeout=300, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "warning" not in r.stderr, r.stderr
    assert "static completeness:" in r.stdout       # the report keeps the figures
