"""Static load cases (``fxcb static``, :mod:`fxcb.pipeline.static`) against closed forms
and the full FE model.

The body: a plane-stress steel strip (rod2d) of length L = 0.2 m, height h = 0.01 m,
thickness t = 0.01 m, E = 200 GPa, ρ = 7800 kg/m³, clamped at x = 0 (interface O,
rigid, all three DOFs held) and free at x = L (interface A, rigid), P2 at size h/4.

Closed forms (elasticity, Timoshenko & Goodier ch. 3; the end sections are rigid
couplings, whose Saint-Venant disturbance has decayed at the sections compared,
≥ 5 h from either end):

* tip force F = −100 N in y at A: σ_xx = M c / I at the top fibre (y = h/2) with
  M = F (L − x), I = t h³/12 (tension on top for a downward force), −M c / I at the
  bottom: the bending stress of the end-loaded cantilever is linear in y exactly; the
  P2 field holds it.  Measured within 5e-5 at x = L/4, L/2, 3L/4; tolerance 1e-3 for
  the projection at a boundary node.
* axial force 1000 N at A: σ_xx = F / (h t) everywhere in the span (measured 3e-10;
  tolerance 1e-6).
* gravity g = 9.81 m/s² along +x: σ_xx = ρ g (L − x), linear in x (the end A free):
  measured 4e-10 at the fibres, tolerance 1e-6.
* a pressure p = 1 MPa on the end face x = L (group end_xL): σ_xx = −p.
* a spin ω about z through the clamp: σ_xx = ρ ω² (L² − x²) / 2 (the rotating bar).

The full FE solution (``--check``) is the direct solve K̂_ff x = f̂ on the same mesh;
for loads whose static response the residual vectors span (interface forces and the
inertia loads; a surface load on a rigidly coupled face, which Tᵀ carries to its
interface node) both are direct solves of the same system and agree to round-off:
tolerance 1e-8 relative to the largest value (measured 2e-10 … 6e-11).
"""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from paths import ROOT

pytest.importorskip("dolfinx")
h5py = pytest.importorskip("h5py")

from fxcb import spec as S  # noqa: E402
from fxcb.durability.superpose import superpose  # noqa: E402
from fxcb.spec.loads import parse_cases  # noqa: E402
from fxcb.tomlread import SpecError  # noqa: E402

L, H, T = 0.2, 0.01, 0.01
RHO, E = 7800.0, 2.0e11

SPEC = f"""
name = "strip"
[geometry]
kind = "rod2d"
length = {L}
height = {H}
thickness = {T}
[mesh]
size = 2.5e-3
order = 2
[material]
youngs_modulus = {E}
poissons_ratio = 0.3
density = {RHO}
[interfaces.O]
at = [0.0, 0.0]
[interfaces.A]
at = [{L}, 0.0]
[reference]
conditions = ["O.ux", "O.uy", "O.rz"]
[reduction]
modes = 4
[output]
file = "OUT/strip.h5"

[[load_cases]]
name = "tip"
[[load_cases.forces]]
interface = "A"
force = [0.0, -100.0]

[[load_cases]]
name = "pull"
[[load_cases.forces]]
interface = "A"
force = [1000.0, 0.0]

[[load_cases]]
name = "gravity"
gravity = [9.81, 0.0]

[[load_cases]]
name = "end-pressure"
[[load_cases.surfaces]]
group = "end_xL"
pressure = 1e6

[[load_cases]]
name = "spin"
[load_cases.rotation]
omega = [0.0, 0.0, 100.0]
centre = [0.0, 0.0]
"""


def _write(tmp_path, text=SPEC):
    path = tmp_path / "strip.toml"
    path.write_text(text.replace("OUT", str(tmp_path)))
    return path


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    from fxcb.pipeline.component import build_component
    from fxcb.pipeline.static import load_vector, solve_full, solve_reduced, static_spec

    spec = S.load(_write(tmp_path_factory.mktemp("strip")))
    spec = static_spec(spec, spec.load_cases)           # as fxcb static reduces it
    assert spec.output.stress and spec.output.prestress  # a case spins the strip
    cm = build_component(spec, prestress=False)
    loads = [(c.name, load_vector(cm, c)) for c in spec.load_cases]
    n_own = cm.space.dofmap.index_map.size_local
    xyz = cm.space.tabulate_dof_coordinates()[:n_own, :2]
    return cm, loads, solve_reduced(cm, loads), solve_full(cm, loads), xyz


def _span(xyz):
    """Nodes at least 5 h from either end."""
    return (xyz[:, 0] >= 5 * H) & (xyz[:, 0] <= L - 5 * H)


@pytest.mark.slow
def test_cantilever_tip_load_gives_the_beam_bending_stress(solved):
    _cm, _loads, red, _full, xyz = solved
    sxx = red[0].stress[:, 0]
    inertia = T * H**3 / 12
    for x0 in (L / 4, L / 2, 3 * L / 4):
        for y0, sign in ((H / 2, 1.0), (-H / 2, -1.0)):
            j = int(np.argmin(np.hypot(xyz[:, 0] - x0, xyz[:, 1] - y0)))
            assert np.hypot(*(xyz[j] - (x0, y0))) < 1e-9          # a node of the fibre
            ref = sign * 100.0 * (L - x0) * (H / 2) / inertia
            assert sxx[j] == pytest.approx(ref, rel=1e-3)


@pytest.mark.slow
def test_axial_force_gravity_and_end_pressure_give_their_closed_forms(solved):
    _cm, _loads, red, _full, xyz = solved
    span = _span(xyz)
    pull = red[1].stress[span, 0]
    np.testing.assert_allclose(pull, 1000.0 / (H * T), rtol=1e-6)
    grav = red[2].stress[span, 0]
    np.testing.assert_allclose(grav, RHO * 9.81 * (L - xyz[span, 0]), rtol=1e-6)
    np.testing.assert_allclose(red[3].stress[span, 0], -1e6, rtol=1e-6)
    # the other components vanish (uniaxial states), relative to the axial stress
    for j in (1, 2, 3):
        assert np.abs(red[j].stress[span, 1:]).max() <= 1e-6 * np.abs(red[j].stress[span, 0]).max()


@pytest.mark.slow
def test_spinning_strip_gives_the_rotating_bar_stress(solved):
    """Spin ω = 100 rad/s about z through the clamped end: the centrifugal body force
    ω² x along the strip gives σ_xx = ρ ω² (L² − x²) / 2 (a bar rotating about one end,
    free at the other).  The 1D closed form neglects the transverse body force ω² y
    and its Poisson coupling, of relative order (h/L)² = 2.5e-3: the tolerance
    (measured 2.8e-4)."""
    _cm, _loads, red, _full, xyz = solved
    span = _span(xyz)
    ref = RHO * 100.0**2 * (L**2 - xyz[span, 0] ** 2) / 2
    assert np.abs(red[4].stress[span, 0] - ref).max() <= (H / L) ** 2 * ref.max()


@pytest.mark.slow
def test_reduced_solution_equals_the_full_fe_solution(solved):
    _cm, _loads, red, full, _xyz = solved
    for r, f in zip(red, full, strict=True):
        for a, b in ((r.stress, f.stress), (r.displacement, f.displacement),
                     (r.strain, f.strain)):
            assert np.abs(a - b).max() <= 1e-8 * np.abs(b).max(), r.name


@pytest.mark.slow
def test_unit_cases_superpose_into_a_load_history(solved):
    """σ(t) = Σ_i L_i(t) σ_i of the unit cases equals the direct full FE solve of the
    combined load at each step (linearity; 1e-8 as above)."""
    from fxcb.pipeline.static import solve_full

    cm, loads, red, _full, _xyz = solved
    unit = np.stack([r.stress for r in red[:3]])              # tip, pull, gravity
    history = np.array([[1.0, 0.0, 0.0], [0.5, -2.0, 3.0], [-1.5, 0.25, 10.0]])
    combined = superpose(unit, history)
    assert combined.shape == (3, *unit.shape[1:])
    direct = solve_full(cm, [(f"t{k}", sum(c * loads[i][1] for i, c in enumerate(row)))
                             for k, row in enumerate(history)])
    for k in range(3):
        ref = direct[k].stress
        assert np.abs(combined[k] - ref).max() <= 1e-8 * np.abs(ref).max()


def test_superpose_closed_form_and_bad_shapes():
    rng = np.random.default_rng(0)
    cases = rng.normal(size=(3, 5, 6))
    hist = rng.normal(size=(4, 3))
    out = superpose(cases, hist)
    for k in range(4):
        np.testing.assert_allclose(out[k], sum(hist[k, i] * cases[i] for i in range(3)),
                                   rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(superpose(cases, hist[0]), out[0], rtol=1e-13, atol=1e-13)
    assert superpose(np.zeros((0, 5, 6)), np.zeros((7, 0))).shape == (7, 5, 6)
    with pytest.raises(ValueError, match="history: 2 load cases per step"):
        superpose(cases, np.zeros((4, 2)))
    with pytest.raises(ValueError, match="history: a value is not finite"):
        superpose(cases, np.full((1, 3), np.nan))


@pytest.mark.parametrize("case, match", [
    ({"gravity": [0.0, 1.0]}, r"load_cases\[0\]\.name: required"),
    ({"name": "a"}, r"load_cases\[0\]: load case 'a' has no load"),
    ({"name": "a", "forces": [{"interface": "B", "force": [1.0, 0.0]}]},
     r"load_cases\[0\]\.forces\[0\]\.interface: no interface 'B'"),
    ({"name": "a", "forces": [{"interface": "A", "force": [1.0, 0.0, 0.0]}]},
     r"load_cases\[0\]\.forces\[0\]\.force: expected a list of 2"),
    ({"name": "a", "forces": [{"interface": "A", "moment": [1.0, 0.0, 0.0]}]},
     r"load_cases\[0\]\.forces\[0\]\.moment: expected a list of 1"),
    ({"name": "a", "surfaces": [{"group": "g"}]},
     r"load_cases\[0\]\.surfaces\[0\]\.pressure: give a pressure"),
    ({"name": "a", "rotation": {"omega": [1.0, 0.0, 0.0]}},
     r"load_cases\[0\]\.rotation\.omega: a 2D"),
    ({"name": "a", "gravity": [0.0, 1.0], "gravty": 1}, r"load_cases\[0\]\.gravty: unknown key"),
])
def test_bad_load_cases_are_named(case, match):
    with pytest.raises(SpecError, match=match):
        parse_cases([case], ["O", "A"], 2)


def test_two_cases_of_one_name_and_no_case_are_refused():
    with pytest.raises(SpecError, match=r"load_cases\[1\]\.name: 'a' names two"):
        parse_cases([{"name": "a", "gravity": [1.0, 0.0]}] * 2, ["O"], 2)
    with pytest.raises(SpecError, match="load_cases: no load case"):
        parse_cases([], ["O"], 2)


@pytest.mark.slow
def test_cli_writes_one_set_and_reports_the_check(tmp_path):
    spec = _write(tmp_path)
    run = subprocess.run([sys.executable, "-m", "fxcb", "static", str(spec), "--check", "--json"],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    assert [c["case"] for c in out["cases"]] == ["tip", "pull", "gravity", "end-pressure",
                                                 "spin"]
    for case in out["cases"]:
        assert case["check"]["stress"] <= 1e-8 and case["check"]["displacement"] <= 1e-8
        groups = {r["group"]: r for r in case["groups"]}
        assert set(groups) >= {"body", "end_x0", "end_xL"}
        assert groups["body"]["von_mises"] >= groups["end_xL"]["von_mises"]
    pull = {r["group"]: r for r in out["cases"][1]["groups"]}
    # the uniaxial span stress F/(h t) is the smallest von Mises the body can have at
    # its maximum (the clamp adds to it)
    assert pull["body"]["von_mises"] >= 1000.0 / (H * T) * (1 - 1e-6)
    xdmf = tmp_path / "strip_static.xdmf"
    assert out["xdmf"] == str(xdmf) and xdmf.exists()
    with h5py.File(tmp_path / "strip_static.h5") as f:
        n = f["geometry"].shape[0]
        assert f["topology"].shape[1] == 6
        assert sum(1 for k in f if k.startswith("step_")) == 5 * 7    # 7 fields per case
    text = xdmf.read_text()
    for name in ("displacement", "stress", "von_mises", "strain", "full_stress"):
        assert f'Name="{name}"' in text
    rows = (tmp_path / "strip_static_maxima.csv").read_text().splitlines()
    assert rows[0].startswith("case,group,nodes,von_mises")
    assert len(rows) == 1 + 5 * len(out["cases"][0]["groups"])
    assert n > 0
    human = subprocess.run([sys.executable, "-m", "fxcb", "static", str(spec)],
                           capture_output=True, text=True, timeout=600)
    assert human.returncode == 0, human.stderr
    assert "load case tip:" in human.stdout and "| body |" in human.stdout


@pytest.mark.slow
def test_cli_bad_input_exits_2_naming_the_key_and_writes_nothing(tmp_path):
    bad = SPEC.replace('group = "end_xL"', 'group = "top"')
    spec = _write(tmp_path, bad)
    run = subprocess.run([sys.executable, "-m", "fxcb", "static", str(spec)],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 2
    lines = [ln for ln in run.stderr.splitlines() if ln.startswith("fxcb: error")]
    assert len(lines) == 1 and "load_cases[3].surfaces[0].group" in lines[0], run.stderr
    assert "Traceback" not in run.stderr
    assert not list(tmp_path.glob("strip_static*"))
    loads = tmp_path / "loads.toml"
    loads.write_text('[[load_cases]]\nname = "x"\n[[load_cases.forces]]\ninterface = "Q"\n'
                     'force = [1.0, 0.0]\n')
    run = subprocess.run([sys.executable, "-m", "fxcb", "static", str(spec), "--loads",
                          str(loads)], capture_output=True, text=True, timeout=600)
    assert run.returncode == 2
    assert "load_cases[0].forces[0].interface: no interface 'Q'" in run.stderr


CONROD_LOADS = """
[[load_cases]]
name = "pin"
[[load_cases.forces]]
interface = "small"
force = [-10000.0, 0.0, 0.0]
moment = [20.0, 0.0, 50.0]

[[load_cases]]
name = "spin"
[load_cases.rotation]
omega = [0.0, 0.0, 300.0]

[[load_cases]]
name = "whip"
acceleration = [0.0, 5000.0, 0.0]
"""


@pytest.mark.slow
def test_conrod_cases_match_the_full_fe_model(tmp_path):
    """The default conrod (examples/conrod3d.toml at mesh.size 6 mm): a pin force with
    moments, a spin about the big end and a transverse acceleration, each spanned by
    the residual vectors (interface, centrifugal and inertia loads), so the reduced
    solution equals the full FE one to round-off (1e-8, as above; measured ≤ 2e-12)."""
    text = (ROOT / "examples" / "conrod3d.toml").read_text()
    for old, new in (("size = 0.004 ", "size = 0.006 "),
                     ('file = "results/conrod3d.h5"', f'file = "{tmp_path / "c.h5"}"')):
        assert old in text
        text = text.replace(old, new)
    spec = tmp_path / "conrod.toml"
    spec.write_text(text)
    loads = tmp_path / "loads.toml"
    loads.write_text(CONROD_LOADS)
    run = subprocess.run([sys.executable, "-m", "fxcb", "static", str(spec), "--loads",
                          str(loads), "--check", "--json"],
                         capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    assert out["residual_vectors"] == 6 + 6 + 6     # interface DOFs, inertia, centrifugal
    for case in out["cases"]:
        assert case["check"]["stress"] <= 1e-8, case
        assert case["groups"][0]["von_mises"] > 0
    assert (tmp_path / "c_static.xdmf").exists() and (tmp_path / "c_static.h5").exists()


@pytest.mark.mpi
@pytest.mark.slow
def test_two_ranks_give_the_serial_cases(tmp_path):
    """`mpirun -n 2 fxcb static --check` gives the serial maxima and files: the same
    stored node order (partition-independent), the same fields to 1e-7 relative (two
    MUMPS orderings: the static solves agree to ~ε κ(K̂_ff), as in
    tests/pipeline/test_stress_pipeline.py), and still matches its own full FE solve to 1e-8."""
    from mpirun import mpirun

    spec = _write(tmp_path)
    serial = subprocess.run([sys.executable, "-m", "fxcb", "static", str(spec), "--json",
                             "--out", str(tmp_path / "serial")],
                            capture_output=True, text=True, timeout=600)
    assert serial.returncode == 0, serial.stderr
    out = mpirun(2, ROOT / "fxcb" / "__main__.py", "static", str(spec), "--check", "--json",
                 "--out", str(tmp_path / "mpi"), timeout=600)
    a, b = json.loads(serial.stdout), json.loads(out)
    for ca, cb in zip(a["cases"], b["cases"], strict=True):
        assert cb["check"]["stress"] <= 1e-8
        for ga, gb in zip(ca["groups"], cb["groups"], strict=True):
            assert ga["group"] == gb["group"] and ga["nodes"] == gb["nodes"]
            assert gb["von_mises"] == pytest.approx(ga["von_mises"], rel=1e-7)
    with h5py.File(tmp_path / "serial.h5") as fa, h5py.File(tmp_path / "mpi.h5") as fb:
        # the same nodes in the same order (coordinates to round-off across partitions)
        np.testing.assert_allclose(fa["geometry"][()], fb["geometry"][()], rtol=0, atol=1e-12)
        s_a, s_b = fa["step_000_01"][()], fb["step_000_01"][()]      # tip: stress
        assert np.abs(s_a - s_b).max() <= 1e-7 * np.abs(s_a).max()
