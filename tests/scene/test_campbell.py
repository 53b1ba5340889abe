"""The Campbell diagram, the model file's units and the damping stored with a model.

Reference values: Southwell's relation for a uniform cantilever rotating about an axis
through its root, perpendicular to it (hub radius 0): ω²(Ω) = ω₀² + K_S Ω² with the
first flapping coefficient K_S = 1.1933 (Wright, Smith, Thresher & Wang, J. Appl.
Mech. 49, 1982, Table 1) and, in the plane of rotation, K_S − 1 = 0.1933 (spin
softening); ω₀ is the model's own non-rotating frequency.  Damping: Vᵀ C̄ V =
diag(2 ζ ω) by construction of modal damping, and C̄ = α M̄ + β K̄ for Rayleigh.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from paths import ROOT

from fxcb import modelio
from fxcb import spec as specmod

BAR = ROOT / "examples" / "bar_geo.toml"
SOUTHWELL_FLAP = 1.1933


def _bar_spec(tmp: Path, damping: str) -> Path:
    """examples/bar_geo.toml with 4 modes, a [damping] table and its model in ``tmp``."""
    text = BAR.read_text()
    text = text.replace('path = "parts/bar.geo"', f'path = "{ROOT / "examples/parts/bar.geo"}"')
    text = text.replace("modes = 6", "modes = 4")
    text = text.replace('file = "results/bar_geo.h5"', f'file = "{tmp / "bar.h5"}"')
    text = text.replace("[output]", f"[damping]\n{damping}\n\n[output]")
    path = tmp / "bar.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def bar_model(tmp_path_factory):
    """The clamped bar reduced by `fxcb reduce` with its prestress terms and modal
    damping (ratios per mode)."""
    tmp = tmp_path_factory.mktemp("campbell")
    spec = _bar_spec(tmp, "modal_ratios = [0.01, 0.02, 0.03, 0.04]")
    run = subprocess.run([sys.executable, "-m", "fxcb", "reduce", str(spec), "--json"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    return tmp / "bar.h5"


@pytest.mark.slow
def test_campbell_follows_southwell(bar_model):
    """Flapping (bending in z, out of the rotation plane about z) and lead-lag (in y,
    in the plane) of the clamped bar against ω₀² + K_S Ω² and ω₀² + (K_S − 1) Ω²,
    Ω up to 1500 rad/s (Ω/ω₀ ≈ 0.95 for the first mode).  Tolerance 1 %: the 3D
    solid's rigid root face, shear and the Coriolis coupling of lead-lag with the
    axial mode (ω_axial ≈ 6.4 kHz, a shift O((Ω/ω_axial)²) ≈ 1e-3) are not in the
    beam theory (measured differences below 0.3 %)."""
    run = subprocess.run([sys.executable, "-m", "fxcb", "campbell", str(bar_model), "--rate",
                          "0:1500:4", "--json", "--plot", str(bar_model.with_suffix(".png"))],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    got = json.loads(run.stdout)
    rates = np.array(got["rates_rad_s"])
    flap, lag = np.array(got["modes"]["1"]), np.array(got["modes"]["2"])
    w0f, w0l = 2 * math.pi * flap[0], 2 * math.pi * lag[0]
    np.testing.assert_allclose(2 * math.pi * flap, np.sqrt(w0f**2 + SOUTHWELL_FLAP * rates**2),
                               rtol=0.01)
    np.testing.assert_allclose(2 * math.pi * lag,
                               np.sqrt(w0l**2 + (SOUTHWELL_FLAP - 1) * rates**2), rtol=0.01)
    # without stiffening the lead-lag mode softens below ω₀ (−Ω² of spin softening)
    plain = subprocess.run([sys.executable, "-m", "fxcb", "campbell", str(bar_model), "--rate",
                            "0:1500:4", "--json", "--no-stiffening"],
                           capture_output=True, text=True, timeout=120)
    lag_soft = np.array(json.loads(plain.stdout)["modes"]["2"])
    assert lag_soft[-1] < lag_soft[0]
    assert bar_model.with_suffix(".png").stat().st_size > 10_000


@pytest.mark.slow
def test_model_file_documents_itself(bar_model):
    """Every dataset has a unit; the root states normalisation, [Φ], the inertia
    reference point and the DOF order; the damping is stored and exported."""
    import h5py

    from fxcb.modelio.exudyn import damping_matrix, export

    with h5py.File(bar_model) as f:
        missing = []
        f.visititems(lambda n, o: missing.append(n) if isinstance(o, h5py.Dataset)
                     and "unit" not in o.attrs else None)
        assert not missing
        assert f["inertia/mass"].attrs["unit"] == "kg"
        assert f["modes/node_coordinates"].attrs["unit"] == "m"
        assert "M-orthonormal" in f.attrs["mode_normalisation"]
        assert f.attrs["basis_unit"] == "1/kg^0.5"
        assert "origin" in f.attrs["inertia_reference_point"]
        assert "ux, uy, uz, rx, ry, rz" in f.attrs["dof_order"]
    body = modelio.load(bar_model)
    assert body.damping["kind"] == "modal"
    np.testing.assert_array_equal(body.damping["modal_ratios"], [0.01, 0.02, 0.03, 0.04])
    c = damping_matrix(body)
    omega = 2 * math.pi * body.frequencies_hz      # orthonormal model: V = I
    np.testing.assert_allclose(np.diag(c), 2 * body.damping["modal_ratios"] * omega, rtol=1e-9)  # type: ignore[arg-type]  # set in this case; None fails the test
    _, js = export(body, bar_model.parent)
    meta = json.loads(js.read_text())
    assert meta["damping"]["kind"] == "modal"
    np.testing.assert_allclose(meta["damping"]["dampingMatrixReduced"], c)  # type: ignore[arg-type]  # set in this case; None fails the test


def test_damping_spec_keys_and_rayleigh(tmp_path):
    from fxcb.pipeline.gather import stored_damping
    from fxcb.spec import SpecError

    d = specmod.parse({**_minimal(), "damping": {"rayleigh": [0.5, 1e-5]}})
    assert stored_damping(d, 3) == {"kind": "rayleigh", "rayleigh_alpha": 0.5,
                                    "rayleigh_beta": 1e-5}
    assert specmod.parse(specmod.to_dict(d)) == d
    z = specmod.parse({**_minimal(), "damping": {"modal_ratio": 0.02}})
    assert stored_damping(z, 3)["modal_ratios"].tolist() == [0.02] * 3
    many = specmod.parse({**_minimal(), "damping": {"modal_ratios": [0.01, 0.02]}})
    with pytest.raises(ValueError, match=r"damping\.modal_ratios: 2 ratios for a model of 3"):
        stored_damping(many, 3)
    for table, message in [({"modal_ratio": 1.5}, "damping.modal_ratio: a damping ratio lies"),
                           ({"rayleigh": [1.0]}, "damping.rayleigh: expected [alpha, beta]"),
                           ({"modal_ratio": 0.1, "rayleigh": [0, 0]}, "damping: give one of"),
                           ({"modal": 0.1}, "damping.modal: unknown key")]:
        with pytest.raises(SpecError) as info:
            specmod.parse({**_minimal(), "damping": table})
        assert str(info.value).startswith(message), str(info.value)


@pytest.mark.slow
def test_campbell_bad_input(tmp_path):
    run = subprocess.run([sys.executable, "-m", "fxcb", "campbell", str(tmp_path / "no.h5"),
                          "--rate", "0:100:3"], capture_output=True, text=True, timeout=60)
    assert run.returncode == 2 and run.stderr.count("\n") == 1 and "no.h5" in run.stderr
    run = subprocess.run([sys.executable, "-m", "fxcb", "campbell", str(tmp_path / "no.h5"),
                          "--rate", "100:0:3"], capture_output=True, text=True, timeout=60)
    assert run.returncode == 2 and "--rate" in run.stderr


def _minimal() -> dict:
    return {"geometry": {"kind": "rod3d"}, "mesh": {"size": 6e-3},
            "material": {"youngs_modulus": 2e11, "poissons_ratio": 0.3, "density": 7800},
            "interfaces": {"O": {"at": [0, 0, 0]}},
            "reference": {"conditions": ["O.ux", "O.uy", "O.uz", "O.rx", "O.ry", "O.rz"]}}


@pytest.mark.slow
def test_rotating_scene_reports_the_stiffened_frequencies(bar_model, tmp_path):
    """A scene spinning the bar at a constant 1000 rad/s reports, at its final rate,
    the frequencies of the Campbell diagram at that rate (the same terms) and uses the
    model file's damping when the scene gives none."""
    from fxcb.scene import load
    from fxcb.scene.campbell import campbell
    from fxcb.scene.run import run

    scene = tmp_path / "spin.toml"
    scene.write_text(f'''name = "spin"
[model]
file = "{bar_model}"
[motion]
kind = "rotation"
joint = "root"
axis = [0.0, 0.0, 1.0]
rate_profile = "constant"
rate = 1000.0
[time]
end = 0.001
step = 1e-5
[output]
points = ["tip"]
quantities = ["displacement"]
''')
    result = run(load(scene))
    body = modelio.load(bar_model)
    want = campbell(body, np.array([0.0, 1000.0]), np.array([0.0, 0.0, 1.0]), "root")
    assert result.final_rate == 1000.0
    np.testing.assert_allclose(result.rotating_frequencies_hz, want.frequencies_hz[-1],
                               rtol=1e-12)
    assert result.rotating_frequencies_hz[0] > 1.2 * result.frequencies_hz[0]   # stiffened
    damping = next(e for e in result.effects if e.name == "damping")
    assert damping.included and "model file's modal damping" in damping.reason
