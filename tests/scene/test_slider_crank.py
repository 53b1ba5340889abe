"""The flexible slider-crank example (examples/slider_crank_exudyn.py --quick) end to end:
fxcb reduces the connecting rod (8 mm mesh), exports it, Exudyn drives it, fxcb's
stress shapes give the stresses and the damage.

Reference values are closed forms, never the example's own numbers:

* the piston-pin force at top dead centre, m_p r ω² (1 + r/l) (rigid slider-crank;
  the rod's own mass loads the crank pin, not the piston pin), within 1 % (issue 12);
* the rigid limit (K̄ × 10⁴): the piston at x_p = r cos θ + √(l² − r² sin² θ);
* the mid-shank σ_xx: N / A at TDC, and N / A ∓ M c / I at the two fibres over a
  revolution, N and M from the d'Alembert loads of the rigid mechanism on the
  rectangular section w × t = 18 × 20 mm, within 5 % of the revolution's largest
  reference stress (issue 12);
* the damage: a Basquin bound.  Every counted cycle has an equivalent amplitude
  S_ar ≤ S/(1 − S/S_u) with S the hot spot's peak stress (Goodman, S_a and S_m ≤ S),
  so D ≤ n / N(S_ar) with N = 1e6 (330 MPa / S_ar)^15 below the knee
  (examples/durability/sn_steel.toml); n ≤ 10 cycles per revolution of a rod loaded
  once per revolution.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest
from paths import ROOT

pytest.importorskip("dolfinx")
pytest.importorskip("fatpack")

R, L, M_P, RPM = 0.05, 0.15, 0.4, 3000.0          # examples/slider_crank_exudyn.py, issue 12


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    from exudyn_live import _exudyn

    _exudyn()
    out = tmp_path_factory.mktemp("slider_crank")
    run = subprocess.run([sys.executable, str(ROOT / "examples" / "slider_crank_exudyn.py"),
                          "--quick", "--out", str(out)], capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    assert (out / "slider_crank.png").stat().st_size > 10_000
    return json.loads((out / "slider_crank.json").read_text())


@pytest.mark.slow
@pytest.mark.exudyn
def test_quick_slider_crank_meets_the_closed_forms(report):
    omega = RPM * 2 * math.pi / 60
    f_ref = M_P * R * omega**2 * (1 + R / L)                  # 2631.9 N
    assert report["quick"] and report["residual_vectors"] > 0
    # the example's l is the distance of the two interface nodes (the bores' surface
    # centroids): 150 mm to ~1e-7
    assert report["tdc_force_reference_n"] == pytest.approx(f_ref, rel=1e-6)
    assert len(report["tdc_force_n"]) >= 1
    for f in report["tdc_force_n"]:
        assert abs(f / f_ref - 1) < 0.01                      # measured +0.13 %

    # Rigid limit: K̄ × 1e4 leaves 1e-4 of the flexible rod's few-µm deviation, and
    # Exudyn holds the joints at position level; 1e-6 of the stroke (0.1 µm; measured
    # 6e-10 m), while the flexible rod deviates visibly (measured 6 µm).
    stroke = 2 * R
    assert report["rigid_piston_max_err_m"] < 1e-6 * stroke
    assert report["flexible_piston_max_dev_m"] > 100 * report["rigid_piston_max_err_m"]

    shank = report["mid_shank"]
    # the mesh cut of the straight shank (planar faces) is exact: 18 × 20 mm
    assert shank["area_m2"] == pytest.approx(0.018 * 0.020, rel=1e-12)
    assert shank["second_moment_m4"] == pytest.approx(0.020 * 0.018**3 / 12, rel=1e-12)
    assert abs(shank["cut_x_m"] - L / 2) < 2e-3
    # at TDC (no angular acceleration): M ≈ 0 against N c ~ 40 N m, and σ_xx = N / A
    assert max(abs(m) for m in shank["tdc_moment_nm"]) < 1e-3 * shank["tdc_axial_force_n"][0]
    assert shank["tdc_rel_err"] < 0.05                        # measured 0.13 %
    # over the revolution: the bending part is not small (measured 7.7 of 12.5 MPa),
    # so this checks the bending estimate too; measured 2.4 %
    assert shank["bending_max_ref_pa"] > 0.3 * shank["axial_max_ref_pa"]
    assert min(shank["fibre_nodes"]) >= 3
    assert shank["revolution_rel_err"] < 0.05

    (hot,) = report["damage_sweep"]
    assert hot["rpm"] == RPM
    peak = hot["peak_stress_pa"] / 1e6                        # MPa
    s_ar = peak / (1 - peak / 1000.0)
    bound = 10 / (1e6 * (330.0 / s_ar) ** 15)
    assert 0 < hot["damage_per_revolution"] <= bound


def _example():
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "slider_crank_exudyn", ROOT / "examples" / "slider_crank_exudyn.py")
    mod = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]  # the file exists
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("x", [0.1, 0.05, 0.008 * 7])
def test_the_shank_section_is_integrated_over_the_parts_own_mesh(x):
    """The section check takes A and I from the part's mesh, not from the built-in
    conrod's parameters: the bar of examples/parts/bar.msh (linear tetrahedra, planar
    faces, so the cut is exact) has A = w h = 0.02 × 0.012 m and I_z = h w³ / 12 about
    its centroid y = 0, to round-off (1e-12 relative), also where the plane passes
    through a layer of vertices (x = 7 × 8 mm)."""
    import meshio

    m = meshio.read(ROOT / "examples" / "parts" / "bar.msh")
    sec = _example().mesh_section(m.points, m.cells_dict["tetra"], x)
    w, h = 0.02, 0.012
    assert sec["area"] == pytest.approx(w * h, rel=1e-12)
    assert sec["second_moment"] == pytest.approx(h * w**3 / 12, rel=1e-12)
    assert abs(sec["centroid_y"]) < 1e-12 * w
    assert sec["y_min"] == pytest.approx(-w / 2) and sec["y_max"] == pytest.approx(w / 2)


@pytest.mark.slow
@pytest.mark.exudyn
def test_the_full_run_works_from_any_directory_and_writes_only_its_out(tmp_path):
    """The full (non-quick) path reduces the spec into --out and exports from there;
    it used to reduce into the working directory's results/ and read the repository's,
    exiting 2 unless run from the repository root.  A coarse copy of the spec (8 mm)
    and a short run keep it quick; the closed-form checks are those of the quick run."""
    from exudyn_live import _exudyn

    _exudyn()
    spec = (ROOT / "examples" / "conrod3d_stress.toml").read_text()
    spec = spec.replace("size = 0.004 ", "size = 0.008 ", 1)
    (tmp_path / "rod.toml").write_text(spec)
    run = subprocess.run([sys.executable, str(ROOT / "examples" / "slider_crank_exudyn.py"),
                          "--spec", "rod.toml", "--out", "out", "--step", "4e-4",
                          "--rpm", "3000"], capture_output=True, text=True, timeout=600,
                         cwd=tmp_path)
    assert run.returncode == 0, run.stderr[-2000:]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "rod.toml"]
    report = json.loads((tmp_path / "out" / "slider_crank.json").read_text())
    omega = RPM * 2 * math.pi / 60
    f_ref = M_P * R * omega**2 * (1 + R / L)
    assert all(abs(f / f_ref - 1) < 0.01 for f in report["tdc_force_n"])
    assert report["mid_shank"]["revolution_rel_err"] < 0.05
