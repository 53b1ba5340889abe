"""``fxcb fatigue``: damage per node from a model's stress shapes and a modal history.

Reference: a constant-amplitude history q_1(t) = a sin(2π t) over n full periods
(sampled at the peaks) gives at every node n cycles of amplitude S_a = a |p(σ_1)|,
p the principal stress of largest magnitude of the stored stress shape σ_1 (computed
here with numpy's eigvalsh on the 2 × 2 tensor, independently of fxcb.durability),
so Basquin's law gives D = n (S_a / S_ref)^m / N_ref exactly (1e-9 relative: only
round-off).  Bad input must exit 2 with one line naming the key or file and write
nothing.
"""
from __future__ import annotations

import json
import subprocess
import sys
import tomllib

import numpy as np
import pytest
from paths import ROOT

pytest.importorskip("dolfinx")
h5py = pytest.importorskip("h5py")

from fxcb import modelio  # noqa: E402
from fxcb import spec as S  # noqa: E402
from fxcb.pipeline.component import build_component, to_body  # noqa: E402

SN = """[sn]
unit = "MPa"
slope = 5.0
reference_stress = 100.0
reference_cycles = 2e6
"""


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    data = tomllib.loads((ROOT / "examples" / "extended_rod2d.toml").read_text())
    data = S.with_overrides(data, {"mesh.size": 2.75e-3, "reduction.modes": 3,
                                   "output.stress": True})
    body = to_body(build_component(S.parse(data)))
    return modelio.write(body, tmp_path_factory.mktemp("model") / "rod.h5"), body


def _fxcb(*args):
    return subprocess.run([sys.executable, "-m", "fxcb", "fatigue", *map(str, args)],
                          capture_output=True, text=True, timeout=300)


@pytest.mark.slow
def test_constant_amplitude_damage_is_n_over_n_f(model, tmp_path):
    path, body = model
    r = body.stress_shapes.shape[2]
    n, per = 5, 40
    t = np.arange(n * per + 1) / per
    a = 1e-3                                        # q_1 amplitude (mass-normalised)
    q = np.zeros((t.size, r))
    q[:, 0] = a * np.sin(2 * np.pi * t)
    hist = tmp_path / "q.csv"
    np.savetxt(hist, np.column_stack([t, q]), delimiter=",",
               header="time," + ",".join(body.coordinate_labels), comments="")
    sn = tmp_path / "sn.toml"
    sn.write_text(SN)
    run = _fxcb(path, hist, "--sn", sn, "--out", tmp_path / "out" / "d", "--json")
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    s = body.stress_shapes[:, :, 0]                 # xx, yy, xy [Pa]
    tensors = np.stack([np.stack([s[:, 0], s[:, 2]], -1), np.stack([s[:, 2], s[:, 1]], -1)], -2)
    eig = np.linalg.eigvalsh(tensors)
    s_a = a * np.abs(eig).max(axis=1) / 1e6         # MPa
    expected = n * (s_a / 100.0) ** 5 / 2e6
    with h5py.File(tmp_path / "out" / "d.h5") as f:
        names = (tmp_path / "out" / "d.xdmf").read_text()
        assert 'Name="damage"' in names
        damage = f["field_000"][()]
    np.testing.assert_allclose(damage, expected, rtol=1e-9, atol=1e-12 * expected.max())
    assert out["max_damage"] == pytest.approx(expected.max(), rel=1e-9)
    assert out["hot_spots"][0]["cycles"] == pytest.approx(n)
    assert (tmp_path / "out" / "d.png").stat().st_size > 1000
    table = (tmp_path / "out" / "d_hotspots.csv").read_text().splitlines()
    assert table[0] == "rank,node,x,y,damage,peak_stress_Pa,cycles" and len(table) == 11


@pytest.mark.slow
@pytest.mark.parametrize("case, match", [
    ("no-unit", r"sn\.unit: required"),
    ("bad-unit", r"sn\.unit: 'psi' is not one of"),
    ("goodman", r"sn\.ultimate_strength: the goodman"),
    ("unknown-key", r"sn\.slop: unknown key"),
    ("columns", r"q\.csv: line 1 has 2 columns; expected"),
    ("v1-model", r"model_v1\.h5: the model holds no stress shapes"),
])
def test_bad_input_exits_2_naming_the_key_and_writes_nothing(model, tmp_path, case, match):
    path, body = model
    r = body.stress_shapes.shape[2]
    sn = tmp_path / "sn.toml"
    text = {"no-unit": SN.replace('unit = "MPa"\n', ""),
            "bad-unit": SN.replace('"MPa"', '"psi"'),
            "goodman": SN + 'mean_stress_correction = "goodman"\n',
            "unknown-key": SN + "slop = 3\n"}.get(case, SN)
    sn.write_text(text)
    hist = tmp_path / "q.csv"
    cols = 2 if case == "columns" else r + 1
    np.savetxt(hist, np.ones((3, cols)) * np.arange(3)[:, None], delimiter=",")
    mdl = ROOT / "tests" / "data" / "model_v1.h5" if case == "v1-model" else path
    out = tmp_path / "out"
    run = _fxcb(mdl, hist, "--sn", sn, "--out", out / "d")
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in run.stderr
    import re
    assert re.search(match, lines[0]), lines[0]
    assert not out.exists()


def test_shipped_sn_curve_reads():
    """examples/durability/sn_steel.toml: its knee at 330 MPa, 1e6 cycles (the file's
    own numbers), Goodman with S_u = 1000 MPa."""
    from fxcb.cli.fatigue import read_sn

    curve, correction, opts = read_sn(ROOT / "examples" / "durability" / "sn_steel.toml")
    assert curve.unit == "MPa" and correction == "goodman" and opts.hot_spots == 10
    assert curve.knee_stress == pytest.approx(330.0)
    assert curve.cycles_to_failure(np.array([330.0]))[0] == pytest.approx(1e6)
