"""`fxcb fatigue` inputs (issue 20, items 10, 12, 13): a CSV with a UTF-8 byte-order
mark, a first row that fails to parse, histories whose stresses overflow, failure in
one cycle (infinite damage), an HDF5 `q` that is a group or complex, oversized
histories and mpirun.

The reference damage of the constant-amplitude history is Basquin's law at the
stored stress shape, D = n (S_a / S_ref)^m / N_ref with S_a = a |p(σ_1)| (p the
principal stress of largest magnitude, numpy's eigvalsh on the 3 × 3 tensor): an
independent closed form, equal to fxcb's to round-off (1e-9 relative)."""
from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from adversarial.helpers import check_failure, dump_toml, example, run_fxcb, snapshot

SN = '[sn]\nunit = "MPa"\nslope = 5.0\nreference_stress = 100.0\nreference_cycles = 2e6\n'
N_PERIODS, PER, AMP = 5, 40, 1e-3


@pytest.fixture(scope="module")
def rod(tmp_path_factory):
    d = tmp_path_factory.mktemp("fatigue")
    spec = example("extended_rod3d.toml", mesh__size=6e-3, mesh__order=1)
    spec["reduction"]["fixed_interface_modes"] = 4
    spec["reduction"]["modes"] = 4
    spec.setdefault("output", {})["stress"] = True
    (d / "spec.toml").write_text(dump_toml(spec))
    r = run_fxcb(["reduce", "spec.toml", "--out", "m.h5", "--no-xdmf"], d)
    assert r.returncode == 0, r.stderr
    from fxcb import modelio

    body = modelio.load(d / "m.h5")
    (d / "sn.toml").write_text(SN)
    return d, body


def _history(body, amp: float = AMP) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(N_PERIODS * PER + 1) / PER
    q = np.zeros((t.size, body.stress_shapes.shape[2]))
    q[:, 0] = amp * np.sin(2 * np.pi * t)
    return t, q


def _expected_max(body, amp: float = AMP) -> float:
    s = body.stress_shapes[:, :, 0]                      # xx yy zz yz xz xy [Pa]
    ten = np.zeros((s.shape[0], 3, 3))
    for c, (a, b) in enumerate([(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)]):
        ten[:, a, b] = ten[:, b, a] = s[:, c]
    s_a = amp * np.abs(np.linalg.eigvalsh(ten)).max(axis=1) / 1e6     # MPa
    return float((N_PERIODS * (s_a / 100.0) ** 5 / 2e6).max())


def _csv(t, q, header: str | None = None) -> str:
    rows = [",".join(repr(float(v)) for v in (ti, *qi)) for ti, qi in zip(t, q, strict=True)]
    return "\n".join(([header] if header else []) + rows) + "\n"


def _run(d: Path, hist: Path, out: Path, *extra, **kw):
    return run_fxcb(["fatigue", d / "m.h5", hist, "--sn", kw.pop("sn", d / "sn.toml"),
                     "--out", out / "d", *extra], out.parent, **kw)


@pytest.mark.parametrize("header", [None, "time,q1,q2,q3,q4"])
def test_bom_keeps_the_first_row(rod, header, tmp_path):
    """Excel's "CSV UTF-8" starts with a byte-order mark: the first row (data or
    header) is read as it is, and the damage is Basquin's."""
    d, body = rod
    t, q = _history(body)
    hist = tmp_path / "q.csv"
    hist.write_bytes(b"\xef\xbb\xbf" + _csv(t, q, header).encode())
    r = _run(d, hist, tmp_path / "o", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["steps"] == t.size
    assert json.loads(r.stdout)["max_damage"] == pytest.approx(_expected_max(body), rel=1e-9)


@pytest.mark.parametrize("first", ["0.0,1e-3,0,0,x", "0.0;1e-3;0;0;0", "t,0,0,0,0"])
def test_a_first_row_that_fails_to_parse_is_not_dropped(rod, first, tmp_path):
    """Only a row that is entirely non-numeric text is a header; any other first row
    that does not parse is an error naming the file and its line."""
    d, body = rod
    t, q = _history(body)
    hist = tmp_path / "q.csv"
    hist.write_text("# a comment\n" + first + "\n" + _csv(t[1:], q[1:]))
    out = tmp_path / "o"
    out.mkdir()
    check_failure(_run(d, hist, out), (str(hist), "line 2"), watched=[out], before={})


@pytest.mark.parametrize("amp", [1e300, -1e300, 1e160])
def test_overflowing_history_writes_nothing(rod, amp, tmp_path):
    d, body = rod
    t, q = _history(body, amp=1.0)
    q[:, 0] = np.sign(amp) * abs(amp) * np.sin(2 * np.pi * t)
    hist = tmp_path / "q.csv"
    hist.write_text(_csv(t, q))
    out = tmp_path / "o"
    out.mkdir()
    check_failure(_run(d, hist, out), (str(hist), "not finite"), watched=[out], before={})


def test_failure_in_one_cycle_is_reported_and_written(rod, tmp_path):
    """Goodman with a mean stress beyond S_u (here S_u = 1e-6 MPa, far below the mean
    of a history offset by one amplitude) is failure in one cycle: damage inf in the
    XDMF data, "inf" in the table and the JSON, a plot, exit 0."""
    d, body = rod
    t, q = _history(body)
    q[:, 0] += 2 * AMP                       # a tensile mean everywhere the shape is
    hist = tmp_path / "q.csv"
    hist.write_text(_csv(t, q))
    sn = tmp_path / "sn.toml"
    sn.write_text(SN + 'mean_stress_correction = "goodman"\nultimate_strength = 1e-6\n')
    out = tmp_path / "o"
    r = _run(d, hist, out, "--json", sn=sn)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["max_damage"] == "inf" and summary["failed_nodes"] > 0
    assert summary["hot_spots"][0]["damage"] == "inf"
    import h5py

    with h5py.File(out / "d.h5") as f:
        assert np.isposinf(f["field_000"][()]).sum() == summary["failed_nodes"]
    assert (out / "d_hotspots.csv").read_text().splitlines()[1].split(",")[5] == "inf"
    assert (out / "d.png").stat().st_size > 1000


def _h5_history(path: Path, make) -> None:
    import h5py

    with h5py.File(path, "w") as f:
        make(f)


@pytest.mark.parametrize("case", ["group", "complex", "strings", "huge"])
def test_bad_hdf5_history(rod, case, tmp_path):
    d, body = rod
    t, q = _history(body)
    hist = tmp_path / "q.h5"
    expect = {"group": "group", "complex": "complex", "strings": "not numbers",
              "huge": "GB"}[case]
    if case == "group":
        _h5_history(hist, lambda f: f.create_group("q").create_dataset("x", data=q))
    elif case == "complex":
        _h5_history(hist, lambda f: f.create_dataset("q", data=q + 1j * q))
    elif case == "strings":
        _h5_history(hist, lambda f: f.create_dataset("q", data=np.array(["a", "b"], dtype="S1")))
    else:      # a 1e9 × 4 dataset declared, nothing stored (chunked, never written)
        _h5_history(hist, lambda f: f.create_dataset("q", shape=(10**9, q.shape[1]),
                                                     dtype=float, chunks=(1024, q.shape[1])))
    out = tmp_path / "o"
    out.mkdir()
    check_failure(_run(d, hist, out, extra_env={"FXCB_MEMORY_GB": "8"}),
                  (str(hist), expect), watched=[out], before={})


def test_huge_csv_history_refused_before_reading(rod, tmp_path):
    """A 20 GB CSV (sparse: nothing on disk) is refused by its size, naming it."""
    d, _ = rod
    hist = tmp_path / "q.csv"
    with open(hist, "wb") as fh:
        fh.truncate(20 * 10**9)
    out = tmp_path / "o"
    out.mkdir()
    check_failure(_run(d, hist, out, extra_env={"FXCB_MEMORY_GB": "8"}),
                  (str(hist), "GB"), watched=[out], before={})


@pytest.mark.mpi
def test_fatigue_under_mpirun_refused_once(rod, tmp_path):
    if shutil.which("mpirun") is None:
        pytest.skip("no mpirun")
    import sys

    from adversarial.helpers import env

    d, body = rod
    t, q = _history(body)
    hist = tmp_path / "q.csv"
    hist.write_text(_csv(t, q))
    out = tmp_path / "o"
    out.mkdir()
    before = snapshot(out)
    r = subprocess.run(["mpirun", "--allow-run-as-root", "-q", "-n", "2", sys.executable, "-m",
                        "fxcb", "fatigue", d / "m.h5", hist, "--sn", d / "sn.toml", "--out",
                        out / "d"], cwd=tmp_path, env=env(), capture_output=True, text=True,
                       timeout=300)
    check_failure(r, ("one process", "mpirun"), watched=[out], before=before)
