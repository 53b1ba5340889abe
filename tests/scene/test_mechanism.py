"""The slider-crank on a model file (fxcb.scene.mechanism and ``fxcb mechanism``).

The part is the stress conrod of examples/conrod3d_stress.toml at mesh.size = 8 mm
(interfaces ``small`` at x = 0 and ``big`` at x = 150 mm).  References are closed forms
of the rigid slider-crank, never the code's own output:

* the piston-pin force at top dead centre, F = m_p r ω² (1 + r/l) (the rod's own mass
  loads the crank pin, not the piston pin), within 1 %: the flexible rod's dynamics and
  the sampling at the nearest step make the rest (measured +0.13 %);
* the rigid limit (K̄ × 10⁴): the piston at x_p = r cos θ + √(l² − r² sin² θ) within
  1e-6 of the stroke (Exudyn holds the joints at position level; measured 6e-10 m);
* the mid-shank section integrated over the part's own mesh: the shank of the built-in
  rod is the rectangle w × t = 18 × 20 mm (planar faces, so the cut is exact to
  round-off).
"""
from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from paths import ROOT

pytest.importorskip("dolfinx")

R, L, M_P, RPM = 0.05, 0.15, 0.4, 3000.0
F_REF = M_P * R * (RPM * 2 * math.pi / 60) ** 2 * (1 + R / L)        # 2631.9 N


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    import tomllib

    from fxcb import modelio
    from fxcb import spec as S
    from fxcb.pipeline.component import build_component, to_body

    path = tmp_path_factory.mktemp("mechanism") / "rod.h5"
    data = tomllib.loads((ROOT / "examples" / "conrod3d_stress.toml").read_text())
    spec = S.parse(S.with_overrides(data, {"mesh.size": 0.008, "output.xdmf": False,
                                           "output.file": str(path)}))
    modelio.write(to_body(build_component(spec)), path)
    return path


def _fxcb(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "fxcb", *map(str, args)], capture_output=True,
                          text=True, timeout=600, cwd=cwd)


@pytest.mark.slow
@pytest.mark.exudyn
@pytest.mark.parametrize("crank, piston, axis", [("big", "small", (0, 0, 1)),
                                                 ("small", "big", (0, 0, 1)),
                                                 ("big", "small", (0, 0, -1))])
def test_slider_crank_api_meets_the_closed_forms(model, crank, piston, axis):
    """Either end on the crank, either sense of the crank axis: the rod is placed from
    its interface positions and the axis (the swapped ends turn the body by π about z,
    the reversed axis by π about the rod's transverse y, so that the joint's frame is
    turned back), and the TDC force is the same closed form (the piston-pin force
    does not depend on the rod's mass)."""
    from exudyn_live import _exudyn

    from fxcb import modelio
    from fxcb.scene import mechanism as M

    _exudyn()
    body = modelio.load(model)
    setup = M.SliderCrank(crank=crank, piston=piston, radius=R, rpm=RPM, piston_mass=M_P,
                          step=2e-4, revolutions=1.25, ramp=0.04, axis=axis)
    run = M.simulate(body, setup, progress=None)
    assert run.length == pytest.approx(L, rel=1e-6)
    assert M.tdc_force_reference(setup, run.length) == pytest.approx(F_REF, rel=1e-6)
    idx = M.tdc_indices(run)
    assert idx.size >= 1
    assert np.all(np.abs(np.abs(run.force[idx, 0]) / F_REF - 1) < 0.01)
    assert run.q.shape == (run.t.size, body.stiffness.shape[0])

    rigid = M.simulate(body, M.SliderCrank(**{**setup.__dict__, "stiffness_factor": 1e4}),
                       progress=None)
    stroke = 2 * R
    assert M.piston_error(rigid) < 1e-6 * stroke
    assert M.piston_error(run) > 100 * M.piston_error(rigid)

    # the fatigue history: whole revolutions after the ramp.  The top dead centres of
    # the prescribed crank motion (crank_angle's closed form θ = ω (t − T_ramp / 2)
    # after the ramp) are at t_k = T_ramp / 2 + 2πk / ω; the window runs from the
    # first t_k ≥ T_ramp to the last t_k ≤ the end, each to within one step (the
    # nearest sample; θ of the recorded state lags the prescribed one by a step).
    keep, what = M.history_window(run)
    w, ramp, dt = setup.omega, setup.ramp, setup.step
    t_k = ramp / 2 + 2 * np.pi * np.arange(0, 10) / w
    t_k = t_k[(t_k >= ramp - 1e-12) & (t_k <= setup.end_time + 1e-12)]
    assert t_k.size >= 2
    t_first, t_last = run.t[keep[0]], run.t[keep[-1]]
    assert t_first >= ramp - dt and abs(t_first - t_k[0]) <= 1.01 * dt
    assert abs(t_last - t_k[-1]) <= 1.01 * dt
    assert np.array_equal(keep, np.arange(keep[0], keep[-1] + 1))
    assert "whole revolution" in what
    turns = (run.theta[keep[-1]] - run.theta[keep[0]]) / (2 * np.pi)
    assert abs(turns - round(turns)) <= w * dt / np.pi and round(turns) == t_k.size - 1
    every, _ = M.history_window(run, "start")
    assert every.size == run.t.size
    late, _ = M.history_window(run, 0.05)
    assert run.t[late[0]] >= 0.05 > run.t[late[0] - 1]
    with pytest.raises(ValueError, match="^keep_from:"):
        M.history_window(run, 1.0)

    if piston == "small":
        shank = M.shank_check(body, run)
        assert shank["area"] == pytest.approx(0.018 * 0.020, rel=1e-12)
        assert shank["second_moment"] == pytest.approx(0.020 * 0.018**3 / 12, rel=1e-12)
        # σ = N / A at TDC (M = 0 there); 5 % as the example's check (measured 0.13 %)
        assert shank["tdc_rel_err"] < 0.05


@pytest.mark.slow
@pytest.mark.exudyn
def test_cli_history_feeds_fxcb_fatigue(model, tmp_path):
    """``fxcb mechanism`` writes history.csv that ``fxcb fatigue`` reads as is, with
    progress on stderr; the damage is positive and below the Basquin bound of
    tests/scene/test_slider_crank.py (≤ 10 cycles of amplitude ≤ the peak stress)."""
    from exudyn_live import _exudyn

    _exudyn()
    out = tmp_path / "out"
    run = _fxcb("mechanism", model, "--crank", "big", "--piston", "small", "--radius", R,
                "--rpm", RPM, "--piston-mass", M_P, "--step", 4e-4, "--revolutions", 1.25,
                "--out", out)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "mechanism: 100%" in run.stderr
    assert sorted(p.name for p in out.iterdir()) == ["history.csv", "mechanism.json"]
    report = json.loads((out / "mechanism.json").read_text())
    assert report["tdc_force_reference"] == pytest.approx(F_REF, rel=1e-6)
    assert report["tdc_force_rel_err"] < 0.01
    fat = _fxcb("fatigue", model, out / "history.csv", "--sn",
                ROOT / "examples" / "durability" / "sn_steel.toml", "--out",
                tmp_path / "dmg", "--json")
    assert fat.returncode == 0, fat.stderr[-2000:]
    summary = json.loads(fat.stdout)
    assert summary["steps"] == report["history_window"]["rows"] < report["steps"]
    peak = summary["hot_spots"][0]["peak_stress"] / 1e6                  # MPa
    s_ar = peak / (1 - peak / 1000.0)
    assert 0 < summary["max_damage"] <= 10 / (1e6 * (330.0 / s_ar) ** 15)


@pytest.mark.slow
@pytest.mark.parametrize("args, option", [
    (["--crank", "nope", "--piston", "small"], "--crank"),
    (["--crank", "big", "--piston", "nope"], "--piston"),
    (["--crank", "big", "--piston", "small", "--radius", "0.2"], "--radius"),
    (["--crank", "big", "--piston", "small", "--rpm", "-1"], "--rpm"),
])
def test_cli_bad_input_exits_2_naming_the_option(model, tmp_path, args, option):
    base = {"--radius": R, "--rpm": RPM}
    extra = [str(x) for k, v in base.items() if k not in args for x in (k, v)]
    run = _fxcb("mechanism", model, *args, *extra, "--piston-mass", M_P, "--out",
                tmp_path / "out")
    assert run.returncode == 2, run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"fxcb: error: {option}:"), lines
    assert "Traceback" not in run.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
@pytest.mark.exudyn
def test_cli_run_without_a_top_dead_centre_is_an_ordinary_case(model, tmp_path):
    """Half a revolution from rest at full speed (no ramp) passes no top dead centre
    after the start: the force and stress checks are empty lists and null, not an
    error; the initial state (t = 0, θ = 0, at rest) is not counted as one (it used
    to be, and reported a TDC force of 0)."""
    from exudyn_live import _exudyn

    _exudyn()
    out = tmp_path / "out"
    run = _fxcb("mechanism", model, "--crank", "big", "--piston", "small", "--radius", R,
                "--rpm", RPM, "--piston-mass", M_P, "--ramp", 0, "--revolutions", 0.5,
                "--step", 5e-4, "--out", out, "--quiet")
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stderr == ""
    report = json.loads((out / "mechanism.json").read_text())
    assert report["tdc_force"] == [] and report["tdc_force_rel_err"] is None
    assert report["mid_shank"]["tdc_rel_err"] is None
    lines = (out / "history.csv").read_text().splitlines()
    assert len(lines) == 1 + report["steps"]


# ---------------------------------------------------------------------------------------
# The pendulum.  References: the physical pendulum of the model's rigid-body invariants
# (m, c, J about the origin; parallel axis theorem), exact period
# T = 4 √(I_O / (m g d)) K(sin²(θ₀/2)) and bottom reaction m g + m ω² d (energy).
# The flexible pendulum differs from the rigid one by ~(ω_p / ω₁)² = (2π/0.8 s ÷ 2π·775 Hz)²
# ≈ 3e-6; the generalized-α step (ρ∞ = 0.5) adds its second-order period error
# c (Ω h)², Ω h = 2π / steps per period, c = 1/12 at ρ∞ = 1 and more with numerical
# dissipation (measured 1.5e-4 at 200 steps and 60°, 5.3e-4 at 100 steps and 30°:
# c ≈ 0.13), hence 5e-4 and 1e-3.  The reaction at the bottom carries what is left of
# the elastic ringing of the sudden release (measured ≤ 3e-4): 2e-3.
# ---------------------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.exudyn
def test_pendulum_api_meets_the_closed_forms(model):
    from exudyn_live import _exudyn
    from scipy.special import ellipk

    from fxcb import modelio
    from fxcb.scene import mechanism as M

    _exudyn()
    body = modelio.load(model)
    setup = M.Pendulum(pivot="small", angle=60.0, periods=1.3, steps_per_period=200)
    rig = M.pendulum_rigid(body, setup)
    # the arm is the centre of mass from the small end's interface node, in x–y
    d = (np.asarray(body.inertia["centre_of_mass"])
         - body.interface_positions[body.interface_names.index("small")])
    assert rig.arm == pytest.approx(np.hypot(d[0], d[1]), rel=1e-12)
    assert 0.10 < rig.arm < 0.11                      # of a 150 mm rod, heavier big end
    assert rig.gravity == pytest.approx(9.80665, rel=1e-15)
    t0 = 2 * np.pi * np.sqrt(rig.inertia / (rig.mass * rig.gravity * rig.arm))
    assert rig.small_angle_period == pytest.approx(t0, rel=1e-12)
    assert rig.period / t0 == pytest.approx(2 / np.pi * ellipk(0.25), rel=1e-12)   # 1.0732
    run = M.simulate_pendulum(body, setup, progress=None)
    chk = M.pendulum_checks(run)
    assert len(chk["bottom_passes"]) == 3             # T/4, 3T/4, 5T/4 within 1.3 T
    assert chk["period_rel_err"] < 5e-4
    assert chk["period_rel_diff_small_angle"] > 0.05   # the elliptic term, not T₀
    assert chk["bottom_reaction_rel_err"] < 2e-3
    # with ω² = 2 m g d (1 − cos 60°) / I_O the reaction is far from the static m g
    assert rig.bottom_reaction > 1.5 * rig.mass * rig.gravity
    assert run.q.shape == (run.t.size, body.stiffness.shape[0])
    keep, _ = M.history_window(run)
    assert keep.size == run.t.size


def test_pendulum_refuses_a_pivot_at_the_centre_of_mass(model):
    """d = 0: the period 2π √(I_O / (m g d)) is infinite; one line naming --pivot."""
    import dataclasses

    from fxcb import modelio
    from fxcb.scene import mechanism as M

    body = modelio.load(model)
    small = body.interface_positions[body.interface_names.index("small")]
    moved = dataclasses.replace(body, inertia={**body.inertia,
                                               "centre_of_mass": np.array(small, float)})
    with pytest.raises(ValueError, match=r"^pivot: .*\(d = 0\)"):
        M.pendulum_rigid(moved, M.Pendulum(pivot="small", angle=10.0))
    with pytest.raises(ValueError, match="^pivot: .* has no interface 'nope'"):
        M.pendulum_rigid(body, M.Pendulum(pivot="nope", angle=10.0))


@pytest.mark.slow
@pytest.mark.parametrize("args, option", [
    (["--pivot", "nope"], "--pivot"),
    (["--pivot", "small", "--angle", "nan"], "--angle"),
    (["--pivot", "small", "--angle", "-5"], "--angle"),
    (["--pivot", "small", "--angle", "180"], "--angle"),
    (["--pivot", "small", "--gravity", "-9.81"], "--gravity"),
    (["--pivot", "small", "--gravity", "inf"], "--gravity"),
    (["--pivot", "small", "--periods", "0"], "--periods"),
    (["--pivot", "small", "--steps-per-period", "2"], "--steps-per-period"),
    (["--pivot", "small", "--damping", "-1"], "--damping"),
    (["--pivot", "small", "--keep-from", "soon"], "--keep-from"),
    (["--pivot", "small", "--keep-from", "-1"], "--keep-from"),
    (["--pivot", "small", "--keep-from", "100"], "--keep-from"),     # after the end
    (["--pivot", "small", "--crank", "big"], "--crank"),
    (["--angle", "10"], "--pivot"),
])
def test_pendulum_cli_bad_input_exits_2_naming_the_option(model, tmp_path, args, option):
    run = _fxcb("mechanism", model, "--kind", "pendulum", *args, "--out", tmp_path / "out")
    assert run.returncode == 2, run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"fxcb: error: {option}:"), lines
    assert "Traceback" not in run.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_pendulum_cli_pivot_at_the_centre_of_mass_exits_2(model, tmp_path):
    import dataclasses

    from fxcb import modelio

    body = modelio.load(model)
    small = body.interface_positions[body.interface_names.index("small")]
    moved = tmp_path / "moved.h5"
    modelio.write(dataclasses.replace(body, inertia={**body.inertia,
                                                     "centre_of_mass": np.array(small, float)}),
                  moved)
    run = _fxcb("mechanism", moved, "--kind", "pendulum", "--pivot", "small", "--out",
                tmp_path / "out")
    assert run.returncode == 2, run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("fxcb: error: --pivot:") and "d = 0" in lines[0]
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
@pytest.mark.exudyn
def test_pendulum_cli_writes_the_history_and_the_checks(model, tmp_path):
    """30°, 100 steps per small-angle period: the period within 1e-3 (see above); at
    rest (angle 0) it hangs still: no bottom pass, the checks null, not an error."""
    from exudyn_live import _exudyn

    _exudyn()
    out = tmp_path / "out"
    run = _fxcb("mechanism", model, "--kind", "pendulum", "--pivot", "small", "--angle", 30,
                "--periods", 1.3, "--steps-per-period", 100, "--out", out)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "mechanism: 100%" in run.stderr
    assert sorted(p.name for p in out.iterdir()) == ["history.csv", "mechanism.json"]
    report = json.loads((out / "mechanism.json").read_text())
    assert report["period_rel_err"] < 1e-3
    assert report["bottom_reaction_rel_err"] < 2e-3
    lines = (out / "history.csv").read_text().splitlines()
    assert len(lines) == 1 + report["steps"] == 1 + report["history_window"]["rows"]

    rest = _fxcb("mechanism", model, "--kind", "pendulum", "--pivot", "small", "--angle", 0,
                 "--periods", 0.3, "--steps-per-period", 20, "--out", tmp_path / "rest",
                 "--json", "--quiet")
    assert rest.returncode == 0, rest.stderr[-2000:]
    still = json.loads(rest.stdout)
    assert still["bottom_passes"] == [] and still["period"] is None
    assert still["bottom_reaction_rel_err"] is None
    assert still["period_reference"] == pytest.approx(still["small_angle_period_reference"],
                                                      rel=1e-12)
