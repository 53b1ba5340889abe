"""Signals, a full disk, concurrent runs and MPI: real processes, real signals, a real
tiny file system (a tmpfs when it can be mounted, else RLIMIT_FSIZE)."""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from adversarial.helpers import (
    base_rod2d,
    check_failure,
    dump_toml,
    env,
    error_lines,
    example,
    run_fxcb,
    temporaries,
)


def _popen(args: list[str], d: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "fxcb", *args], cwd=d, env=env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_line(proc: subprocess.Popen, marker: str, timeout: float = 120) -> None:
    t_end = time.monotonic() + timeout
    seen = []
    while time.monotonic() < t_end:
        line = proc.stderr.readline()
        if not line:
            break
        seen.append(line)
        if marker in line:
            return
    proc.kill()
    raise AssertionError(f"{marker!r} never printed:\n" + "".join(seen))


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
@pytest.mark.parametrize("stage", ["assemble", "reduce"])
def test_signal_during_the_run(sig, stage, tmp_path):
    """A signal while fxcb meshes/assembles or reduces: exit 128 + N, one line saying
    nothing was written, no output and no temporaries."""
    spec = example("extended_rod3d.toml", mesh__size=2.5e-3, mesh__order=2)
    (tmp_path / "spec.toml").write_text(dump_toml(spec))
    proc = _popen(["reduce", "spec.toml", "--out", "out/model.h5"], tmp_path)
    _wait_line(proc, f"] {stage}")
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + sig, err
    assert "Traceback" not in err
    lines = error_lines(err)
    assert lines == [f"fxcb: interrupted ({signal.Signals(sig).name}); nothing was written"], err
    assert not (tmp_path / "out" / "model.h5").exists()
    assert not temporaries(tmp_path)


def _mount_tmpfs(path: Path, size: str) -> bool:
    path.mkdir(exist_ok=True)
    if os.geteuid() != 0 or shutil.which("mount") is None:
        return False
    return subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                          capture_output=True).returncode == 0


@pytest.fixture
def tiny_disk(tmp_path, request):
    disk = tmp_path / "disk"
    size = getattr(request, "param", "64k")
    if not _mount_tmpfs(disk, size):
        pytest.skip("cannot mount a tmpfs (needs root)")
    yield disk
    subprocess.run(["umount", str(disk)], capture_output=True)


def test_full_disk_between_model_and_xdmf_writes_nothing(tmp_path):
    """The model file fits on the disk, its XDMF pair does not: the set is all or
    nothing, so no model file is left either (it would sit beside no mode shapes)."""
    (tmp_path / "spec.toml").write_text(dump_toml(base_rod2d()))
    ref = tmp_path / "ref"
    assert run_fxcb(["reduce", "spec.toml", "--out", "ref/model.h5"], tmp_path).returncode == 0
    model = (ref / "model.h5").stat().st_size
    pair = (ref / "model_modes.h5").stat().st_size
    size = (model + pair // 2) // 4096 * 4096 + 8192      # room for the model, not the pair
    disk = tmp_path / "disk"
    if not _mount_tmpfs(disk, str(size)):
        pytest.skip("cannot mount a tmpfs (needs root)")
    try:
        r = run_fxcb(["reduce", "spec.toml", "--out", f"{disk}/model.h5"], tmp_path)
        check_failure(r, (str(disk), "disk is full"), watched=[disk], before={})
        assert not any(disk.iterdir())
    finally:
        subprocess.run(["umount", str(disk)], capture_output=True)


def test_full_disk_for_simulate(tiny_disk, tmp_path):
    scene = {"name": "d", "model": {"beam": "simply_supported", "method": "normal-modes",
                                    "modes": 4},
             "time": {"end": 0.05, "step": 1e-5},
             "output": {"points": ["node7"], "quantities": ["displacement", "velocity"]}}
    (tmp_path / "scene.toml").write_text(dump_toml(scene))
    r = run_fxcb(["simulate", "scene.toml", "--out", str(tiny_disk / "o")], tmp_path)
    check_failure(r, (str(tiny_disk), "disk is full"), watched=[tiny_disk])
    assert not temporaries(tiny_disk)


@pytest.mark.slow
def test_full_disk_for_export(tiny_disk, tmp_path):
    spec = example("extended_rod3d.toml", mesh__size=6e-3, mesh__order=1)
    (tmp_path / "spec.toml").write_text(dump_toml(spec))
    assert run_fxcb(["reduce", "spec.toml", "--out", "m.h5", "--no-xdmf"],
                    tmp_path).returncode == 0
    r = run_fxcb(["export", "m.h5", "--to", "exudyn", "--out", str(tiny_disk)], tmp_path)
    check_failure(r, (str(tiny_disk), "disk is full"), watched=[tiny_disk], before={})


@pytest.mark.slow
@pytest.mark.parametrize("command", ["reduce", "simulate"])
def test_concurrent_runs_writing_the_same_output(command, tmp_path):
    """Two runs at once writing the same output: both succeed and the result is one
    complete set (it loads; no temporaries left), never a mixture of the two."""
    if command == "reduce":
        a, b = base_rod2d(), base_rod2d()
        b["material"]["youngs_modulus"] = 1.0e11
        (tmp_path / "a.toml").write_text(dump_toml(a))
        (tmp_path / "b.toml").write_text(dump_toml(b))
        cmds = [["reduce", f"{n}.toml", "--out", "out/model.h5"] for n in "ab"]
    else:
        for n, force in (("a", -10.0), ("b", -20.0)):
            scene = {"name": n, "model": {"beam": "simply_supported", "method": "normal-modes",
                                          "modes": 4},
                     "loads": [{"kind": "force", "at": "node7", "force": [0.0, force]}],
                     "time": {"end": 0.02, "step": 1e-5},
                     "output": {"points": ["node7"], "quantities": ["displacement"]}}
            (tmp_path / f"{n}.toml").write_text(dump_toml(scene))
        cmds = [["simulate", f"{n}.toml", "--out", "out"] for n in "ab"]
    procs = [_popen(c, tmp_path) for c in cmds]
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    out = tmp_path / "out"
    assert not temporaries(out)
    if command == "reduce":
        from fxcb import modelio
        from fxcb.modelio.xdmf import mode_shapes

        body = modelio.load(out / "model.h5")
        import h5py
        import numpy as np

        with h5py.File(out / "model_modes.h5") as f:       # the pair belongs to the model
            first = f["mode_000"][()][:, :2]
        shapes, _ = mode_shapes(body)
        assert np.allclose(first, shapes[:, :, 0], rtol=0, atol=1e-12 * np.abs(first).max())
    else:
        import json

        summary = json.loads((out / "summary.json").read_text())
        assert summary["scene"] in ("a", "b")


def _mpirun(args: list[str], d: Path) -> subprocess.CompletedProcess:
    return subprocess.run(["mpirun", "--allow-run-as-root", "-q", "-n", "2", sys.executable,
                           "-m", "fxcb", *args], cwd=d, env=env(), capture_output=True,
                          text=True, timeout=300)


@pytest.mark.mpi
@pytest.mark.slow
@pytest.mark.parametrize("case", ["missing-spec", "bad-key", "bad-geometry-file", "geo-code"])
def test_mpi_input_error_once(case, tmp_path):
    """Under mpirun -n 2, an input error seen by both ranks: one line, exit 2, no
    MPI_Abort banner."""
    if shutil.which("mpirun") is None:
        pytest.skip("no mpirun")
    data = base_rod2d()
    expect = "spec.toml"
    if case == "missing-spec":
        expect = "nope.toml"
    elif case == "bad-key":
        data["reduction"]["modes"] = "many"
        expect = "reduction.modes"
    elif case in ("bad-geometry-file", "geo-code"):
        text = "garbage\n" if case == "bad-geometry-file" else 'System "true";\n'
        (tmp_path / "g.geo").write_text(text)
        data["geometry"] = {"kind": "file", "path": "g.geo", "thickness": 1e-2}
        data["interfaces"] = {"O": {"group": "left"}}
        data["reference"] = {"conditions": ["O.ux", "O.uy", "O.rz"]}
        data["output"].pop("points", None)
        expect = "g.geo"
    (tmp_path / "spec.toml").write_text(dump_toml(data))
    r = _mpirun(["reduce", "nope.toml" if case == "missing-spec" else "spec.toml",
                 "--out", "out/m.h5"], tmp_path)
    assert r.returncode == 2, r.stderr
    check_failure(r, (expect,), watched=[tmp_path])
    assert "MPI_ABORT" not in r.stderr


def test_reader_closing_the_pipe_is_not_an_error(tmp_path):
    """`fxcb inspect part.step | head -1`: the reader goes away before fxcb has written
    its table.  Standard output here is a pipe whose read end is already closed, so the
    first write fails with EPIPE: no error line, the status of a SIGPIPE death (141)."""
    from adversarial.helpers import ROOT

    r_fd, w_fd = os.pipe()
    os.close(r_fd)
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "fxcb", "inspect", str(ROOT / "examples/parts/bracket.step")],
            cwd=tmp_path, env=env(), stdout=w_fd, stderr=subprocess.PIPE, text=True,
            timeout=120)
    finally:
        os.close(w_fd)
    assert proc.stderr == ""
    assert proc.returncode == 128 + signal.SIGPIPE
