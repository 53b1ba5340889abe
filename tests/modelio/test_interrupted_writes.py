"""A signal or a full disk during a write leaves the earlier file set (issue 9, defect
9.9).  Runs go through ``python -m fxcb`` in a subprocess."""
from __future__ import annotations

import os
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
    run_fxcb,
    snapshot,
    temporaries,
)
from runs import reduce_ok

# ----------------------------------------------------------------- 9.9

SLOW_WRITE = """
import os, sys, time
import fxcb.modelio.files as files
real = files._write_bytes
def slow(path, data):
    fd = os.open(path, os.O_WRONLY | os.O_TRUNC)
    os.write(fd, data[: len(data) // 2])
    os.close(fd)
    print("HALF-WRITTEN", path, file=sys.stderr, flush=True)
    time.sleep(60)
    real(path, data)
files._write_bytes = slow
from fxcb.cli import main
sys.exit(main(sys.argv[1:]))
"""

SLOW_PLOT = """
import sys, time
import fxcb.modelio.files as files
real = files.figure_writer
def slow(fig, dpi):
    write = real(fig, dpi)
    def drawn(tmp):
        print("PLOTTING", file=sys.stderr, flush=True)
        time.sleep(60)
        write(tmp)
    return drawn
files.figure_writer = slow
from fxcb.cli import main
sys.exit(main(sys.argv[1:]))
"""


def _start(script: str, args: list[str], d: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", script, *args], cwd=d, env=env(),
                            stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True)


def _wait_for(proc: subprocess.Popen, marker: str, timeout: float = 120) -> list[str]:
    lines = []
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        line = proc.stderr.readline()
        if not line:
            break
        lines.append(line)
        if marker in line:
            return lines
    proc.kill()
    raise AssertionError("marker never seen:\n" + "".join(lines))


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_signal_mid_write_leaves_the_old_set(sig, tmp_path):
    """9.9: SIGTERM or SIGHUP during the write left .model.h5.XXXX.h5 temporaries and
    could leave a new model file beside old mode shapes.  A real signal sent while a
    member of the set is half written: exit 128 + N, temporaries removed, the earlier
    model file and XDMF pair byte-for-byte as they were, and the message says nothing
    was written."""
    spec = base_rod2d()
    reduce_ok(spec, tmp_path)                       # the earlier, good set
    out = tmp_path / "out"
    before = snapshot(out)
    spec["material"]["youngs_modulus"] = 1.0e11     # a different model
    (tmp_path / "spec.toml").write_text(dump_toml(spec))
    proc = _start(SLOW_WRITE, ["reduce", "spec.toml", "--out", "out/model.h5"], tmp_path)
    _wait_for(proc, "HALF-WRITTEN")
    assert temporaries(out)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, err
    assert "Traceback" not in err
    assert f"interrupted ({signal.Signals(sig).name}); nothing was written" in err
    assert not temporaries(out)
    assert snapshot(out) == before


@pytest.mark.slow
def test_interrupt_while_the_plot_is_drawn_leaves_the_old_set(tmp_path):
    """9.9: Ctrl-C after the model's rename said "nothing was written".  The --plot PNG
    now belongs to the model's set (one commit point): interrupted while the PNG is
    drawn, the run writes nothing, says so, leaves no temporary, and the model of an
    earlier run stays as it was."""
    (tmp_path / "spec.toml").write_text(dump_toml(base_rod2d()))
    first = subprocess.run([sys.executable, "-m", "fxcb", "reduce", "spec.toml", "--out",
                            "out/model.h5"], cwd=tmp_path, env=env(), capture_output=True,
                           text=True)
    assert first.returncode == 0, first.stderr
    before = (tmp_path / "out" / "model.h5").read_bytes()
    proc = _start(SLOW_PLOT, ["reduce", "spec.toml", "--out", "out/model.h5", "--plot"],
                  tmp_path)
    _wait_for(proc, "PLOTTING")
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    line = [ln for ln in err.splitlines() if "interrupted" in ln][0]
    assert "nothing was written" in line, line
    assert (tmp_path / "out" / "model.h5").read_bytes() == before
    assert not (tmp_path / "out" / "model_modes.png").exists()
    assert not temporaries(tmp_path / "out")


def _tmpfs(path: Path, size: str) -> bool:
    path.mkdir()
    if os.geteuid() != 0:
        return False
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                       capture_output=True)
    return r.returncode == 0


def _fsize_limit(limit: int):
    def pre() -> None:
        import resource

        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)    # EFBIG instead of a kill
    return pre


@pytest.mark.slow
@pytest.mark.parametrize("how", ["tmpfs", "rlimit"])
def test_full_disk_is_exit_2_naming_the_file(how, tmp_path):
    """9.9: a full disk gave about 100 lines of h5py tracebacks and a segfault.  Now:
    exit 2, one line naming the file and saying the disk is full, no temporaries."""
    (tmp_path / "spec.toml").write_text(dump_toml(base_rod2d()))
    disk = tmp_path / "disk"
    kw = {}
    if how == "tmpfs":
        if not _tmpfs(disk, "96k"):
            pytest.skip("cannot mount a tmpfs here (needs root)")
    else:
        disk.mkdir()
        kw["preexec_fn"] = _fsize_limit(96 * 1024)
    # Open MPI's PMIx keeps its data in shared-memory files, which RLIMIT_FSIZE limits too
    extra = {"PMIX_MCA_gds": "hash"}
    try:
        r = run_fxcb(["reduce", "spec.toml", "--out", f"{disk}/model.h5"], tmp_path,
                     extra_env=extra, **kw)
        check_failure(r, (f"{disk}/", ("disk is full",)), watched=[disk],
                      before={})
        assert "model" in r.stderr.splitlines()[-1]
    finally:
        if how == "tmpfs":
            subprocess.run(["umount", str(disk)], capture_output=True)
