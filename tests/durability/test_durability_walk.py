"""The README's walk from a STEP part to a damage map, command by command (inspect,
reduce, simulate, fatigue --zone), on copies of its spec and scene writing into a
temporary directory.

Oracle: beam theory in the middle of the plate, away from both bores (Saint-Venant),
for the peak of the abs-max principal stress there.  The plate (b = 40 mm, t = 8 mm)
is clamped at the left bore (x = 15 mm) and loaded at the right one (x = 85 mm) by
F(t) = 200 N + 800 N sin(2π 50 t) out of plane: at x = 50 mm the bending moment peaks
at M = (200 + 800) N × 35 mm, σ = M (t/2) / (b t³/12) = 82.0 MPa.  The load is
quasi-static (f₁ = 1.03 kHz: dynamic amplification 1/(1 − (50/1034)²) = 1.0023).  A
plate of b/t = 5 lies between the beam (σ) and the wide plate (σ / (1 − ν²) = 1.099 σ
at its centre line); with the P2 mesh's error of a few % (two elements through the
thickness) the peak is asserted in [0.95, 1.13] × 82.2 MPa.  And the hot spot of the
clamped bore's zone lies on that bore (6 mm from its axis) on the side facing the load.
"""
from __future__ import annotations

import contextlib
import io
import json
import math
import tomllib

import pytest
from paths import ROOT

pytest.importorskip("dolfinx")

from fxcb.cli import main  # noqa: E402

DUR = ROOT / "examples" / "durability"


def _run(argv: list[str]) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(argv) == 0, argv
    return out.getvalue()


@pytest.mark.slow
def test_step_part_to_damage_map(tmp_path):
    assert "Cylinder" in _run(["inspect", str(ROOT / "examples" / "parts" / "bracket.step")])
    text = (DUR / "bracket_stress.toml").read_text()
    text = text.replace('"../parts/bracket.step"',
                        json.dumps(str(ROOT / "examples" / "parts" / "bracket.step")))
    text = text.replace('"results/bracket_stress.h5"', json.dumps(str(tmp_path / "bracket.h5")))
    text = text.replace("[output]", "[zones.mid]\nbox = { min = [0.049, 0.0, 0.0], "
                                    "max = [0.051, 0.04, 0.008] }\n\n[output]")
    (tmp_path / "spec.toml").write_text(text)
    assert tomllib.loads(text)["output"]["file"] == str(tmp_path / "bracket.h5")
    _run(["reduce", str(tmp_path / "spec.toml")])
    text = (DUR / "bracket_pulse_scene.toml").read_text().replace(
        '"../../results/bracket_stress.h5"', json.dumps(str(tmp_path / "bracket.h5")))
    (tmp_path / "scene.toml").write_text(text)
    _run(["simulate", str(tmp_path / "scene.toml"), "--out", str(tmp_path / "pulse")])
    doc = json.loads(_run(["fatigue", str(tmp_path / "bracket.h5"),
                           str(tmp_path / "pulse" / "history.csv"), "--sn",
                           str(DUR / "sn_steel.toml"), "--out", str(tmp_path / "damage"),
                           "--zone", "left_bore", "--zone", "mid", "--json"]))
    spots = {z: [h for h in doc["hot_spots"] if h["zone"] == z] for z in ("left_bore", "mid")}
    # beam theory at mid-plate (see the module docstring)
    b, t, arm = 0.040, 0.008, 0.035
    sigma = (200.0 + 800.0) * arm * (t / 2) / (b * t**3 / 12) / (1 - (50 / 1034) ** 2)
    peak = spots["mid"][0]["peak_stress"]
    print(f"mid-plate peak {peak / 1e6:.1f} MPa, beam theory {sigma / 1e6:.1f} MPa")
    assert 0.95 * sigma <= peak <= 1.13 * sigma, (peak, sigma)
    # the clamped bore's worst node: on the bore, on the side facing the load
    x, y, _ = spots["left_bore"][0]["position"]
    assert math.isclose(math.hypot(x - 0.015, y - 0.02), 0.006, rel_tol=1e-6) and x > 0.015
    assert doc["max_damage"] == spots["left_bore"][0]["damage"] > 0
    assert all((tmp_path / f"damage{s}").exists() for s in (".xdmf", ".png", "_hotspots.csv"))
