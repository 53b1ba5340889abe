"""The parametric example part (examples/parts/isection_conrod.geo) and .geo parameters.

Reference values: closed forms of the shapes (box volumes; the two pockets' volume
L_p (w − 2 f)(t − web), so d V / d web = L_p (w − 2 f)), OpenCASCADE's exact B-rep
volume for the mass, and an Euler–Bernoulli cantilever with a tip mass for the first
frequency (derived in the test)."""
from __future__ import annotations

import math
import subprocess
import sys

import gmsh
import numpy as np
import pytest
from paths import ROOT
from scipy.optimize import brentq

import geometry
from geometry.inspect import _integrate_mesh, inspect_file
from geometry.parameters import list_parameters, onelab_values, resolve, set_parameters

PART = ROOT / "examples" / "parts" / "isection_conrod.geo"
SPEC = ROOT / "examples" / "isection_conrod.toml"

BOX_GEO = """SetFactory("OpenCASCADE");
DefineConstant[ w = {0.02, Name "Parameters/w"},
                h = {0.01, Min 0.001, Max 0.1, Name "Parameters/height"} ];
Box(1) = {0, 0, 0, 0.1, w, h};
Physical Volume("body") = {1};
"""


def _mesh_volume() -> float:
    return sum(_integrate_mesh(3, tag)[0] for _, tag in gmsh.model.getEntities(3))  # type: ignore[misc]  # set in this case; None fails the test


def test_list_parameters(tmp_path):
    path = tmp_path / "box.geo"
    path.write_text(BOX_GEO)
    params = {q.key: q for q in list_parameters(path)}
    assert set(params) == {"w", "height"}
    assert params["w"].default == 0.02 and params["w"].minimum is None
    assert (params["height"].minimum, params["height"].maximum) == (0.001, 0.1)
    assert params["height"].name == "Parameters/height"


@pytest.mark.slow
def test_set_parameter_changes_mesh_volume(tmp_path):
    """V = 0.1 · w · h exactly for any tetrahedral mesh of the box; the value set for one
    build does not leak into the next."""
    path = tmp_path / "box.geo"
    path.write_text(BOX_GEO)
    used = set_parameters(path, {"w": 0.05, "Parameters/height": 0.02})
    assert used == {"Parameters/w": 0.05, "Parameters/height": 0.02}
    with onelab_values(path, resolve(path, {"w": 0.05})):
        geometry.build("file", {"path": str(path)}, mesh_size=0.01, order=1)
    assert _mesh_volume() == pytest.approx(0.1 * 0.05 * 0.01, rel=1e-12)
    geometry.build("file", {"path": str(path)}, mesh_size=0.01, order=1)
    assert _mesh_volume() == pytest.approx(0.1 * 0.02 * 0.01, rel=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("values, match", [
    ({"width": 1.0},
     r"geometry\.parameters\.width: is not a parameter of .*box\.geo \(its parameters: height, w\)"),
    ({"height": 0.5}, r"geometry\.parameters\.height = 0\.5 is above the file's Max 0\.1"),
    ({"w": "wide"}, r"geometry\.parameters\.w must be a number"),
    ({"w": float("nan")}, r"geometry\.parameters\.w must be finite"),
])
def test_parameter_errors(tmp_path, values, match):
    path = tmp_path / "box.geo"
    path.write_text(BOX_GEO)
    with pytest.raises(ValueError, match=match):
        resolve(path, values)


@pytest.mark.slow
def test_example_part_parameters_and_groups():
    report = inspect_file(PART)
    keys = {q.key: q.default for q in report.parameters}
    assert {"shank_width", "web_thickness", "flange_width", "centre_distance"} <= set(keys)
    names = {g.name: g for g in report.groups}
    assert set(names) == {"body", "small_end", "big_end"}
    by_tag = {s.tag: s for s in report.shapes}
    (small,) = [s for s in report.shapes if "small_end" in s.groups]
    (big,) = [s for s in report.shapes if "big_end" in s.groups]
    assert small.type == big.type == "Cylinder"
    assert small.radius == pytest.approx(keys["small_bore_radius"], rel=1e-9)
    assert big.radius == pytest.approx(keys["big_bore_radius"], rel=1e-9)
    assert np.allclose(big.axis_point[:2], (keys["centre_distance"], 0.0), atol=1e-9)  # type: ignore[index]  # set in this case; None fails the test
    assert by_tag[big.tag].measure == pytest.approx(
        2 * math.pi * keys["big_bore_radius"] * keys["thickness"], rel=1e-9)


@pytest.mark.slow
def test_web_thickness_changes_volume_as_closed_form():
    """dV = L_p (w − 2 f) d(web) with L_p = c − R_b − R_s − 2 margin: the pockets lie
    in the straight shank, so only their depth changes.  OCC volume to 1e-9; the curved
    P2 mesh volume to 1e-4 of dV (each mesh volume is within ~3e-8 of the B-rep)."""
    p = {q.key: q.default for q in list_parameters(PART)}
    lp = p["centre_distance"] - p["big_boss_radius"] - p["small_boss_radius"] - 2 * p["pocket_margin"]
    dweb = 0.002
    expected = lp * (p["shank_width"] - 2 * p["flange_width"]) * dweb
    occ, mesh = [], []
    for web in (p["web_thickness"], p["web_thickness"] + dweb):
        with onelab_values(PART, resolve(PART, {"web_thickness": web})):
            geometry.build("file", {"path": str(PART)}, mesh_size=0.006, order=2)
        mesh.append(_mesh_volume())
        # the B-rep's volume (OpenCASCADE's getMass, read by the gmsh child process)
        occ.append(sum(c.measure for c in inspect_file(PART, {"web_thickness": web}).cells))  # type: ignore[misc]  # set in this case; None fails the test
    assert occ[1] - occ[0] == pytest.approx(expected, rel=1e-9)
    assert mesh[1] - mesh[0] == pytest.approx(expected, rel=1e-4)


def _cantilever_tip_mass_hz(e, rho, area, inertia, length, tip_mass):
    """First bending frequency of a clamped–free Euler–Bernoulli beam with a point mass
    at its tip: 1 + cos λ cosh λ + μ λ (cos λ sinh λ − sin λ cosh λ) = 0, μ = M/(ρ A L),
    f = λ² / (2π L²) · sqrt(E I / (ρ A))."""
    mu = tip_mass / (rho * area * length)

    def char(lam):
        return (1 + math.cos(lam) * math.cosh(lam)
                + mu * lam * (math.cos(lam) * math.sinh(lam) - math.sin(lam) * math.cosh(lam)))

    lam = brentq(char, 0.3, 1.8751)
    return lam**2 / (2 * math.pi * length**2) * math.sqrt(e * inertia / (rho * area))


@pytest.mark.slow
def test_example_spec_reduces(tmp_path):
    """`fxcb reduce examples/isection_conrod.toml`: verified; mass = B-rep volume × ρ
    to 1e-6; first frequency within ±10 % of a tip-mass cantilever.

    The estimate: out of the plane the reference conditions clamp the rod at the big
    end (big.uz, big.rx, big.ry) and leave the small end free, and the I-section's
    weaker axis is out of the plane (I_y below).  Beam: from the big boss's edge
    (x = c − R_b) to the small-end centre, L = c − R_b, with the pocketed section
    A = 2 f t + (w − 2 f) web, I_y = 2 f t³/12 + (w − 2 f) web³/12; tip mass: the small
    boss's annulus π (R_s² − r_s²) t ρ.  The band covers what this ignores: the full
    (stiffer) section at the pocket ends, the flexible big boss, shear and the tip's
    rotary inertia (measured: −4 %)."""
    from fxcb import modelio

    out = tmp_path / "isection.h5"
    run = subprocess.run([sys.executable, "-m", "fxcb", "reduce", str(SPEC), "--out", str(out),
                          "--no-xdmf"], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    body = modelio.load(out)
    assert body.provenance["verified"]
    p = {q.key: q.default for q in list_parameters(PART)}
    volume = sum(c.measure for c in inspect_file(PART).cells)  # type: ignore[misc]  # set in this case; None fails the test
    rho, e = 7850.0, 2.1e11
    assert body.inertia["mass"] == pytest.approx(volume * rho, rel=1e-6)
    f, t, w, web = p["flange_width"], p["thickness"], p["shank_width"], p["web_thickness"]
    area = 2 * f * t + (w - 2 * f) * web
    i_y = 2 * f * t**3 / 12 + (w - 2 * f) * web**3 / 12
    tip = math.pi * (p["small_boss_radius"] ** 2 - p["small_bore_radius"] ** 2) * t * rho
    estimate = _cantilever_tip_mass_hz(e, rho, area, i_y, p["centre_distance"] - p["big_boss_radius"], tip)
    # 10 %: what the beam-with-tip-mass estimate ignores (the big-end root, shear,
    # the flanges' warping) stays below that; measured −4.1 %
    assert body.frequencies_hz[0] == pytest.approx(estimate, rel=0.1)
