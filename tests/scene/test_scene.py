"""Scenes on the paper's 1D beam: the integrators, the paper's dynamic responses, the
effects contract, the rotating spin-up, and the scene file's error contract.

Reference numbers and where they come from:

* the damped single-oscillator step, free and harmonic responses: closed forms
  (e.g. Clough & Penzien, Dynamics of Structures, §2–3);
* the converged displacements −7.24e-2, −2.14e-2, +3.22e-2 m of a 600 N load:
  the paper (fxcb/data/paper_beam.json, "statics");
* joint reactions: statics of the beam (load at mid-span of the joints: P/2 each;
  gravity on the simply supported beam: m g / 2 each);
* Southwell coefficient K₁ = 1.1933 of the first mode of a uniform cantilever
  spinning about its root (zero hub radius): Wright, Smith, Thresher & Wang,
  J. Appl. Mech. 49 (1982) 197–202; in-plane (chordwise) bending the spin softening
  removes Ω², so ω² = ω₀² + (K₁ − 1) Ω² (e.g. Hodges & Dowell, NASA TN D-7818).
"""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from paths import EXAMPLES
from pngcheck import assert_png

from fxcb.scene import modal, parse
from fxcb.scene.beam import beam_body, centrifugal_axial_force, geometric_stiffness_1d, invariants
from fxcb.scene.run import run

PAPER_STEP = {
    "model": {"beam": "extended", "method": "improved-cb-1"},
    "loads": [{"kind": "force", "at": "node5", "force": [0.0, -600.0]}],
    "damping": {"modal_ratio": 0.03},
    "time": {"end": 1.0, "step": 1e-5},
    "output": {"points": ["node5", "node13"],
               "quantities": ["displacement", "interface_forces", "strain_energy"],
               "every": 10},
}


def scene(**changes):
    d = json.loads(json.dumps(PAPER_STEP))
    for key, value in changes.items():
        section, _, item = key.partition("__")
        if item:
            d.setdefault(section, {})[item] = value
        else:
            d[section] = value
    return parse(d)


# -- the piecewise-exact integrator ---------------------------------------------------

def test_exact_integrator_reproduces_damped_step_free_and_rigid_responses():
    """Closed forms: step response of a damped oscillator, free decay from η₀ = 1, and
    η = t²/2 for a rigid mode under unit force; exact up to round-off (1e-12; the
    rigid mode's double pole at z = 1 accumulates round-off ∝ n: 1e-10 of t²/2)."""
    w, z, h, n = 2 * np.pi * 88.6, 0.03, 1e-4, 5000
    t = np.arange(n + 1) * h
    wd = w * np.sqrt(1 - z * z)
    decay = np.exp(-z * w * t) * (np.cos(wd * t) + z / np.sqrt(1 - z * z) * np.sin(wd * t))
    eta, _ = modal.integrate(np.array([w * w, 0.0]), np.array([2 * z * w, 0.0]), h,
                             np.ones((n + 1, 2)))
    assert np.max(np.abs(eta[:, 0] - (1 - decay) / w**2)) < 1e-12 / w**2
    assert np.max(np.abs(eta[:, 1] - t**2 / 2)) < 1e-10 * t[-1] ** 2 / 2
    eta, vel = modal.integrate(np.array([w * w]), np.array([2 * z * w]), h,
                               np.zeros((n + 1, 1)), eta0=np.ones(1))
    assert np.max(np.abs(eta[:, 0] - decay)) < 1e-12


def test_exact_integrator_harmonic_steady_state_amplitude():
    """|H(iΩ)| = 1/√((ω² − Ω²)² + (2ζωΩ)²): the piecewise-linear sampling of a sine
    errs by O((Ωh)²/12) = 3e-6 here; 1e-4 relative is asserted after 40 decay times."""
    w, z, big_w, h = 300.0, 0.05, 200.0, 2e-5
    n = int(3.0 / h)
    t = np.arange(n + 1) * h
    eta, _ = modal.integrate(np.array([w * w]), np.array([2 * z * w]), h,
                             np.sin(big_w * t)[:, None])
    late = eta[t > 2.5, 0]
    amp = 0.5 * (late.max() - late.min())
    exact = 1.0 / np.hypot(w * w - big_w**2, 2 * z * w * big_w)
    assert abs(amp - exact) / exact < 1e-4


# -- the paper's dynamic responses ----------------------------------------------------

CASES = [("extended", "node5", "node5", "extended_node5_v_ansys_and_improved_cb"),
         ("extended", "node5", "node13", "extended_free_end_v_ansys_and_improved_cb"),
         ("simply_supported", "node7", "node7", "simply_supported_mid_node_v")]


@pytest.mark.parametrize("config,load_at,point,key", CASES)
@pytest.mark.parametrize("method", ["normal-modes", "improved-cb-1", "improved-cb-2"])
def test_paper_step_response_converges_to_the_paper_static_value(config, load_at, point, key,
                                                                 method, paper_ref):
    """600 N step, ζ = 3 %: after 1 s every modal amplitude has decayed below
    exp(−ζ ω₁ t) < 1e-5, so the history's end is the converged value; the paper's
    values are given to three digits and the criterion is 0.5 %."""
    sc = scene(model={"beam": config, "method": method},
               loads=[{"kind": "force", "at": load_at, "force": [0.0, -600.0]}],
               output={"points": [point], "quantities": ["displacement"], "every": 100})
    v = run(sc).column(f"{point}.uy")
    target = paper_ref["statics"][key]
    assert abs(v[-1] - target) / abs(target) < 5e-3
    assert np.max(np.abs(v)) > 1.3 * abs(target)      # a dynamic overshoot, not a static solve


def test_improved_methods_1_and_2_give_the_same_history():
    """Both methods span the same space (paper Sec. 5), so the histories agree to
    round-off although method 1's coordinates are non-orthogonal (K̄, M̄ full)."""
    h1 = run(scene(model={"beam": "extended", "method": "improved-cb-1"})).column("node13.uy")
    h2 = run(scene(model={"beam": "extended", "method": "improved-cb-2"})).column("node13.uy")
    assert np.max(np.abs(h1 - h2)) < 1e-8 * np.max(np.abs(h1))


def test_free_free_cb_with_the_frame_held_only_is_wrong_as_the_paper_says(paper_ref):
    """The paper's failure (Figs 8–9): a free-free basis whose joints fix only the
    frame misses the static value by far (fxcb: −5.38e-3 m, README)."""
    sc = scene(model={"beam": "extended", "method": "cb-orthogonal", "joints": "frame-only"},
               output={"points": ["node5"], "quantities": ["displacement"], "every": 100})
    v = run(sc).column("node5.uy")[-1]
    target = paper_ref["statics"]["extended_node5_v_ansys_and_improved_cb"]
    assert abs(v - target) / abs(target) > 0.5


def test_reactions_and_strain_energy_of_the_converged_step():
    """Load at the mid-span of O–A: R_O,y = R_A,y = 300 N, R_O,x = 0; Clapeyron:
    U = ½ P |v₅| for the converged state.  Residual dynamics after 1 s < 1e-5."""
    res = run(scene())
    f = res.final()
    assert abs(f["O.Fy"] - 300.0) < 300.0 * 1e-4 and abs(f["A.Fy"] - 300.0) < 300.0 * 1e-4
    assert abs(f["O.Fx"]) < 1e-9
    assert abs(f["strain_energy"] - 0.5 * 600.0 * abs(f["node5.uy"])) < 1e-4 * f["strain_energy"]


# -- the effects contract -------------------------------------------------------------

@pytest.mark.slow
def test_fixed_frame_scene_never_imports_the_rotational_module(tmp_path):
    """In a fresh interpreter, a fixed-frame run leaves fxcb.scene.rotating unimported;
    the rotating scene imports it (so the probe can fail)."""
    code = ("import sys, json; from fxcb.scene import parse; from fxcb.scene.run import run; "
            "d = json.loads(sys.argv[1]); run(parse(d)); "
            "print('fxcb.scene.rotating' in sys.modules)")
    fixed = dict(PAPER_STEP, time={"end": 0.01, "step": 1e-4})
    rot = {"model": {"beam": "cantilever", "method": "normal-modes", "modes": 2},
           "motion": {"kind": "rotation", "joint": "O", "rate": 10.0},
           "time": {"end": 0.01, "step": 1e-4},
           "output": {"points": ["node13"], "quantities": ["displacement"]}}
    outs = [subprocess.run([sys.executable, "-c", code, json.dumps(d)], capture_output=True,
                           text=True, check=True).stdout.strip() for d in (fixed, rot)]
    assert outs == ["False", "True"]


def test_fixed_frame_scene_never_evaluates_rotational_terms(monkeypatch):
    from fxcb.scene import rotating

    def boom(*_a, **_k):
        raise AssertionError("rotational terms evaluated")

    monkeypatch.setattr(rotating.RotatingTerms, "build", classmethod(boom))
    res = run(scene(time={"end": 0.01, "step": 1e-4}))
    assert "rotating-frame terms" not in res.included()
    rot = parse({"model": {"beam": "cantilever", "method": "normal-modes", "modes": 2},
                 "motion": {"kind": "rotation", "joint": "O", "rate": 10.0},
                 "time": {"end": 0.01, "step": 1e-4},
                 "output": {"points": ["node13"]}})
    with pytest.raises(AssertionError, match="rotational terms"):
        run(rot)


@pytest.mark.slow
def test_rotation_at_zero_rate_changes_nothing():
    """A rotating frame at Ω ≡ 0 switches every rotational term on with no physical
    influence: with the same integrator the history is identical (1e-12); against the
    piecewise-exact fixed-frame run it differs only by Newmark's phase error,
    ≈ (ω₁h)²/12 · ω₁ t ≈ 1e-4 of the amplitude here (5e-4 asserted)."""
    base = dict(output={"points": ["node5"], "quantities": ["displacement"], "every": 1},
                time={"end": 0.1, "step": 1e-5})
    rot = {"kind": "rotation", "joint": "O", "axis": [0, 0, 1], "rate": 0.0}
    fixed_nm = run(scene(**base, effects={"integrator": "newmark"})).column("node5.uy")
    r = run(scene(**base, motion=rot))
    assert "geometric (centrifugal) stiffening" in r.included()
    rotating = r.column("node5.uy")
    assert np.max(np.abs(rotating - fixed_nm)) <= 1e-12 * np.max(np.abs(fixed_nm))
    exact = run(scene(**base)).column("node5.uy")
    assert np.max(np.abs(rotating - exact)) < 5e-4 * np.max(np.abs(exact))


def test_gravity_along_the_axis_moves_nothing_and_loads_the_axial_joint():
    """Gravity along x on the extended beam's bending modes (the first six normal modes
    are all bending: S_t,x = 0 exactly) leaves every displacement unchanged, while the
    axial joint O carries R_O,x = −m g_x (statics; m = ρAL = 0.1135 kg)."""
    sc = dict(model={"beam": "extended", "method": "normal-modes"},
              output={"points": ["node5", "node13"],
                      "quantities": ["displacement", "interface_forces"], "every": 10},
              time={"end": 0.05, "step": 1e-5})
    plain = run(scene(**sc))
    grav = run(scene(**sc, loads=PAPER_STEP["loads"] + [{"kind": "gravity",  # type: ignore[operator]  # the test's own table
                                                         "acceleration": [-9.81, 0.0]}]))
    assert "gravity" in grav.included() and "gravity" not in plain.included()
    for c in ("node5.uy", "node13.uy", "node5.ux"):
        assert np.max(np.abs(grav.column(c) - plain.column(c))) <= 1e-12 * 0.03
    m = 7840.0 * 3.167e-5 * 0.4572
    assert abs(grav.final()["O.Fx"] - m * 9.81) < 1e-9 * m * 9.81


def test_gravity_reactions_of_the_simply_supported_beam():
    """Weight only, symmetric beam: R_O,y = R_B,y = m g / 2 once the motion has died
    out (ζ = 3 %, 1 s)."""
    sc = scene(model={"beam": "simply_supported", "method": "normal-modes"},
               loads=[{"kind": "gravity", "acceleration": [0.0, -9.81]}],
               output={"points": ["node7"], "quantities": ["interface_forces"], "every": 100})
    f = run(sc).final()
    half = 0.5 * 7840.0 * 3.167e-5 * 0.4572 * 9.81
    assert abs(f["O.Fy"] - half) < 1e-4 * half and abs(f["B.Fy"] - half) < 1e-4 * half


# -- the rotating spin-up -------------------------------------------------------------

def _spinup(modes: int, stiffening: bool | str, end: float = 1.2):
    body = beam_body("cantilever", "normal-modes", modes=8)
    w0 = 2 * np.pi * body.frequencies_hz[0]
    sc = parse({"model": {"beam": "cantilever", "method": "normal-modes", "modes": modes},
                "motion": {"kind": "rotation", "joint": "O", "axis": [0, 0, 1],
                           "rate_profile": "spin-up", "rate": 1.5 * w0, "ramp_time": 0.5},
                "time": {"end": end, "step": 5e-5},
                "output": {"points": ["node13"], "quantities": ["displacement"]},
                "effects": {"geometric_stiffening": stiffening}})
    return run(sc), w0, 1.5 * w0


def _frequency(t: np.ndarray, v: np.ndarray) -> float:
    v = v - v.mean()
    up = t[:-1][(v[:-1] < 0) & (v[1:] >= 0)]
    return 2 * np.pi / float(np.mean(np.diff(up)))


@pytest.mark.slow   # > 1.3 s: keeps the fast tier under 90 s
def test_spinup_without_stiffening_grows_without_bound():
    """Without the centrifugal stiffening the linear model has ω₁² − Ω² < 0 once Ω
    passes ω₁ (Kane, Ryan & Banerjee 1987): the tip deflection grows exponentially
    (more than 1e6 times the stiffened run's), and keeps growing."""
    soft, _, _ = _spinup(8, False)
    stiff, _, _ = _spinup(8, "auto")
    assert "geometric (centrifugal) stiffening" in stiff.included()
    assert "geometric (centrifugal) stiffening" not in soft.included()
    t = soft.time
    v_soft, v_stiff = np.abs(soft.column("node13.uy")), np.abs(stiff.column("node13.uy"))
    assert v_soft[t > 1.1].max() > 1e6 * v_stiff.max()
    assert v_soft[(t > 1.1)].max() > 1e3 * v_soft[(t > 0.9) & (t < 1.0)].max()
    assert v_stiff[t > 0.6].max() < 0.1 * v_stiff.max()   # bounded: below the spin-up lag


@pytest.mark.slow
def test_spinup_with_stiffening_frequency_follows_southwell():
    """After the spin-up (Ω = 1.5 ω₁ held, no damping) the tip oscillates at the
    stiffened in-plane frequency.  One mode: the Rayleigh quotient is Southwell's
    estimate ω² = ω₁² + (K₁ − 1) Ω² (K₁ = 1.1933; 12 elements give K₁ within 0.1 %),
    0.5 % asserted.  Eight modes: Rayleigh–Ritz lies below that upper bound (2 % here,
    the modes couple through K_G); 3 % asserted."""
    k1 = 1.1933
    one, w0, ws = _spinup(1, "auto")
    t = one.time
    hold = t > 0.6
    southwell = np.sqrt(w0**2 + (k1 - 1.0) * ws**2)
    f1 = _frequency(t[hold], one.column("node13.uy")[hold])
    assert abs(f1 - southwell) / southwell < 5e-3
    eight, _, _ = _spinup(8, "auto")
    f8 = _frequency(t[hold], eight.column("node13.uy")[hold])
    assert f8 < southwell and (southwell - f8) / southwell < 3e-2
    assert f8 > w0 * 1.1                                   # it did rise


def test_southwell_coefficient_of_the_1d_geometric_stiffness():
    """K₁ = φᵀ K_G φ / φᵀ M φ for N(x) = ρA(L² − x²)/2 (Ω = 1) on the clamped beam's
    first mode: 1.1933 (Wright et al. 1982), converged FE within 2e-4."""
    from fxcb.scene.beam import reduce_beam

    beam, model = reduce_beam("cantilever", "normal-modes", modes=1, elements=48)
    phi = model.transform[:, 0]
    kg = geometric_stiffness_1d(beam.section, centrifugal_axial_force(beam.section))
    ks = phi @ (kg @ phi) / (phi @ (beam.mass @ phi))
    assert abs(ks - 1.1933) < 2e-4 * 1.1933


def test_1d_invariants_reproduce_the_mass_matrix():
    """Σ_a S_aa = Φᵀ M Φ (the Euler–Bernoulli consistent mass is ∫ρA (u² + v²)) and
    [S_t; S_r,z] = Ψᵀ M Φ for the rigid motions of the beam: quadrature exact (1e-12)."""
    from fxcb.beam1d import assemble, paper_beam

    beam = assemble(paper_beam())
    phi = np.random.default_rng(1).standard_normal((beam.section.dofs, 5))
    inv = invariants(beam.section, phi)
    m_bar = phi.T @ (beam.mass @ phi)
    s = inv["modal_products"]
    assert np.max(np.abs(s[0, 0] + s[1, 1] - m_bar)) < 1e-12 * np.max(np.abs(m_bar))  # type: ignore[index]  # this entry of the dict is an array
    a_rig = np.vstack([inv["modal_translation"], inv["modal_rotation"][2:]])  # type: ignore[index,list-item]  # this entry of the dict is an array
    ref = beam.rigid_modes().T @ (beam.mass @ phi)
    assert np.max(np.abs(a_rig - ref)) < 1e-12 * np.max(np.abs(ref))


# -- the scene file's error contract --------------------------------------------------

BAD = [
    ({"model": {}}, "model.file"),
    ({"model": {"beam": "bridge"}}, "model.beam"),
    ({"loads": [{"kind": "force", "at": "node5"}]}, "loads[0].force"),
    ({"loads": [{"kind": "force", "at": "nowhere", "force": [0, 1]}]}, "loads[0].at"),
    ({"loads": [{"kind": "force", "at": "node5", "force": [0, 1], "profil": "step"}]},
     "loads[0].profil"),
    ({"damping": {"modal_ratio": 1.5}}, "damping.modal_ratio"),
    ({"time": {"end": 0.1, "step": 0.03}}, "time.step"),
    ({"motion": {"kind": "rotation", "rate": 1.0}}, "motion.joint"),
    ({"output": {"points": ["node5"], "quantities": ["stress"]}}, "output.quantities"),
    ({"effects": {"coriolis": "maybe"}}, "effects.coriolis"),
]


@pytest.mark.parametrize("change,key", BAD)
def test_bad_scene_is_one_line_naming_the_key_exit_2(change, key, tmp_path, capsys):
    import tomllib  # noqa: F401  (the scene is written as TOML below)

    from fxcb.cli import main

    d = json.loads(json.dumps(PAPER_STEP))
    d.update(change)
    path = tmp_path / "bad.toml"
    path.write_text(_toml(d))
    assert main(["simulate", str(path), "--out", str(tmp_path / "out")]) == 2
    err = [line for line in capsys.readouterr().err.splitlines()
           if not line.startswith("[fxcb")]                 # progress lines carry a clock
    assert len(err) == 1 and err[0].startswith("fxcb: error: ") and key in err[0], err
    assert not (tmp_path / "out" / "history.csv").exists()


def _toml(d: dict, prefix: str = "") -> str:
    def val(v):
        return json.dumps(v) if not isinstance(v, bool) else ("true" if v else "false")

    lines, tables = [], []
    for k, v in d.items():
        if isinstance(v, dict):
            tables.append((k, v))
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            for item in v:
                lines.append(f"[[{prefix}{k}]]")
                lines += [f"{kk} = {val(vv)}" for kk, vv in item.items()]
        else:
            lines.insert(0, f"{k} = {val(v)}")
    for k, v in tables:
        lines.append(f"[{prefix}{k}]")
        lines += [f"{kk} = {val(vv)}" for kk, vv in v.items()]
    return "\n".join(lines) + "\n"


@pytest.mark.slow
def test_cli_simulate_writes_history_plots_and_summary(tmp_path, capsys):
    from fxcb.cli import main

    d = json.loads(json.dumps(PAPER_STEP))
    d["time"] = {"end": 0.02, "step": 1e-5}
    path = tmp_path / "s.toml"
    path.write_text(_toml(d))
    out = tmp_path / "run"
    assert main(["simulate", str(path), "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary == json.loads((out / "summary.json").read_text())
    assert {"effects", "final", "timings_s"} <= set(summary)
    names = {e["name"] for e in summary["effects"] if e["included"]}
    assert "decoupled modal integration" in names and "gravity" not in names
    rows = np.loadtxt(out / "history.csv", delimiter=",", skiprows=1)
    header = (out / "history.csv").read_text().splitlines()[0].split(",")
    assert rows[-1, 0] == pytest.approx(0.02)
    for col, value in summary["final"].items():
        assert rows[-1, header.index(col)] == pytest.approx(value, rel=1e-8, abs=1e-15)
    for q in ("displacement", "interface_forces", "strain_energy"):
        # 7 × 4 in (fxcb.scene.plots) at the 110 dpi of fxcb simulate
        assert_png(out / f"{q}.png", (770, 440))
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


def test_shipped_examples_parse():

    from fxcb.scene import load

    examples = EXAMPLES
    found = sorted(examples.glob("*scene*.toml")) + [examples / "paper_extended_step.toml"]
    assert len(found) >= 4
    for p in found:
        assert load(p).steps > 0


def test_scene_errors_share_the_spec_format_and_suggest(tmp_path):
    """One validator: `key: message [file]` as for component specs, and an unknown key
    gets the nearest known one."""
    from fxcb.scene import load
    from fxcb.spec import SpecError

    d = json.loads(json.dumps(PAPER_STEP))
    d["loads"] = [{"kind": "force", "at": "node5", "force": [0, 1], "profil": "step"}]
    path = tmp_path / "typo.toml"
    path.write_text(_toml(d))
    with pytest.raises(SpecError) as exc:
        load(path)
    assert str(exc.value) == (f"loads[0].profil: unknown key (did you mean 'profile'?) "
                              f"[{path}]")
    assert exc.value.key == "loads[0].profil"


# -- the shipped scene examples, run and compared with closed forms --------------------

_BEAM = {"L": 0.4572, "rho": 7840.0, "A": 3.167e-5, "E": 2.068e11, "I": 7.981e-11}  # Table 1


def _overhang_statics(p: float) -> tuple[float, float]:
    """Euler–Bernoulli statics of the extended beam (supports at x = 0 and l = 2L/3,
    overhang c = L/3) under a point load p at mid-span x = L/3: the deflection there,
    p l³/(48 EI), and at the free end, −θ_A c with θ_A = p l²/(16 EI).  The paper gives
    the same two numbers (fxcb/data/paper_beam.json, statics: −0.0214 and 0.0322)."""
    ei, length = _BEAM["E"] * _BEAM["I"], _BEAM["L"]
    span, c = 2 * length / 3, length / 3
    return p * span**3 / (48 * ei), -p * span**2 * c / (16 * ei)


def _base_excitation_closed_form(t_end: float) -> tuple[float, float]:
    """Mid-span v and v̇ of the simply supported continuum Euler–Bernoulli beam, at rest
    at t = 0, under gravity g = −9.81 and the base acceleration 19.62 sin(2π 40 t)
    (inertial load −a₀), Rayleigh damping c_j = α + β ω_j², modes j = 1..6:
    φ_j = √(2/m) sin(jπx/L), ω_j = (jπ/L)² √(EI/ρA), Γ_j = ∫ρA φ_j dx; each
    p̈ + c_j ṗ + ω_j² p = Γ_j (g − a₀ sin Ωt) solved exactly (particular solution plus
    the damped homogeneous one matching p(0) = ṗ(0) = 0)."""
    length, rho, area = _BEAM["L"], _BEAM["rho"], _BEAM["A"]
    ei = _BEAM["E"] * _BEAM["I"]
    alpha, beta, g, a0, om = 10.0, 2e-6, -9.81, 19.62, 2 * np.pi * 40.0
    m = rho * area * length
    v = v_t = 0.0
    for j in range(1, 7):
        w = (j * np.pi / length) ** 2 * np.sqrt(ei / (rho * area))
        phi_mid = np.sqrt(2 / m) * np.sin(j * np.pi / 2)
        gamma = np.sqrt(2 / m) * rho * area * length * (1 - np.cos(j * np.pi)) / (j * np.pi)
        c = alpha + beta * w * w
        f0, f1 = gamma * g, -gamma * a0
        a_p, b_p = np.linalg.solve([[w * w - om * om, -c * om], [c * om, w * w - om * om]],
                                   [f1, 0.0])
        s, wd = c / 2, np.sqrt(w * w - c * c / 4)
        c1 = -f0 / w**2 - b_p
        c2 = (s * c1 - a_p * om) / wd
        e = np.exp(-s * t_end)
        p = (f0 / w**2 + a_p * np.sin(om * t_end) + b_p * np.cos(om * t_end)
             + e * (c1 * np.cos(wd * t_end) + c2 * np.sin(wd * t_end)))
        p_t = (a_p * om * np.cos(om * t_end) - b_p * om * np.sin(om * t_end)
               + e * ((-s * c1 + wd * c2) * np.cos(wd * t_end)
                      + (-s * c2 - wd * c1) * np.sin(wd * t_end)))
        v += phi_mid * p
        v_t += phi_mid * p_t
    return v, v_t


def _shipped(name: str):

    from fxcb.scene import load

    return run(load(EXAMPLES / name)).final()


def test_shipped_base_excitation_scene_matches_the_continuum_closed_form():
    """Tolerance 1e-3: the scene's 12-element beam has the continuum's frequencies to
    ~1e-5 (mode 1) and 4e-3 (mode 6, which the symmetric load does not excite); at
    t = 0.3 s the undamped-out transient (e^(−ζ₁ω₁t) ≈ 0.2) has turned through
    ω₁t ≈ 115 rad, so 1e-5 in ω₁ moves it by ~1e-3 rad; the forcing is linear between
    steps, (Ω Δt)²/8 = 3e-6.  Measured 2.7e-4 (v) and 4e-5 (v̇)."""
    final = _shipped("base_excitation_scene.toml")
    v, v_t = _base_excitation_closed_form(0.3)
    assert final["node7.uy"] == pytest.approx(v, rel=1e-3)
    assert final["node7.uy_t"] == pytest.approx(v_t, rel=1e-3)


def test_shipped_paper_step_scene_settles_on_the_paper_statics():
    """Step load −600 N at node 5 with 3 % modal damping: at t = 0.5 s the transient is
    e^(−ζ ω₁ t) = e^(−0.03 · 2π · 88.6 · 0.5) = 2.4e-4 of the static deflection (paper
    Table 3: f₁ = 88.6 Hz), so the final state is the closed-form statics to 1e-3; the
    joints carry half the load each."""
    final = _shipped("paper_extended_step.toml")
    v5, v13 = _overhang_statics(-600.0)
    assert v5 == pytest.approx(-0.0214, rel=5e-3) and v13 == pytest.approx(0.0322, rel=5e-3)
    assert final["node5.uy"] == pytest.approx(v5, rel=1e-3)
    assert final["node13.uy"] == pytest.approx(v13, rel=1e-3)
    assert final["O.Fy"] == pytest.approx(300.0, rel=1e-3)
    assert final["A.Fy"] == pytest.approx(300.0, rel=1e-3)


@pytest.mark.slow   # > 1.3 s: keeps the fast tier under 90 s
def test_shipped_spinup_scene_stretches_the_blade_like_its_axial_mode():
    """Spin-up to ω = 205.7 rad/s about the root: the centrifugal load ρAω²x stretches
    the cantilever quasi-statically (first axial mode c/4L = 2.8 kHz against a 0.5 s
    ramp).  The scene keeps 8 modes: 7 bending modes (cantilever (β_nL)², the 7th at
    2.6 kHz) and the first axial one, φ = √(2/m) sin(πx/2L), whose static response to
    that load is u(L) = 32 ρ ω² L³ / (π⁴ E) (= 96/π⁴ of the exact ρω²L³/3E).
    Tolerance 3e-3: 12 linear axial elements shift ω_ax² by ~1e-3, spin softening by
    ω²/ω_ax² = 1.4e-4.  Measured 4e-5."""
    final = _shipped("spinup_beam_scene.toml")
    omega, length = 205.7, _BEAM["L"]
    u_l = 32 * _BEAM["rho"] * omega**2 * length**3 / (np.pi**4 * _BEAM["E"])
    assert final["node13.ux"] == pytest.approx(u_l, rel=3e-3)


@pytest.mark.slow
def test_shipped_rod3d_step_scene_settles_on_the_beam_statics():
    """The same step load on the extended 3D solid rod (EI = E π r⁴/4 equals the 1D
    beam's): the final state is the Euler–Bernoulli statics within 1 %, the rod's
    shear, section and rigid joint faces making it ~0.5 % stiffer (measured −0.53 % at
    the load, −0.40 % at the free end)."""
    final = _shipped("extended_rod3d_step_scene.toml")
    v5, v13 = _overhang_statics(-600.0)
    assert final["point0.uy"] == pytest.approx(v5, rel=1e-2)
    assert final["point1.uy"] == pytest.approx(v13, rel=1e-2)
    assert final["O.Fy"] + final["A.Fy"] == pytest.approx(600.0, rel=1e-3)
