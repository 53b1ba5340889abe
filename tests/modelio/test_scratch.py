"""Scratch directories left by a killed run are removed by a later one, and only those
(issue 20: the gmsh child's ``fxcb-gmsh-*`` directories stayed for ever after a SIGKILL
of fxcb).  :mod:`fxcb.scratch` names each ``<prefix><pid>-XXXXXXXX`` and removes, before
making a new one, those whose process has ended."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from paths import ROOT

from fxcb import scratch


def _dead_pid() -> int:
    """The id of a process that has ended and been reaped."""
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_only_stale_directories_of_the_naming_are_removed(tmp_path: Path):
    """A directory of a dead process goes; those of a live process (the parent of this
    one, and this one), a symbolic link and a file of the same naming, and another
    name stay."""
    dead, live = _dead_pid(), os.getppid()
    stale = tmp_path / f"fxcb-gmsh-{dead}-abcd_123"
    (stale / "sub").mkdir(parents=True)
    (stale / "sub" / "mesh.msh").write_text("x")
    kept = [tmp_path / f"fxcb-gmsh-{live}-abcd1234", tmp_path / f"fxcb-gmsh-{os.getpid()}-zz99zz99",
            tmp_path / f"fxcb-gmsh-{dead}-abcd1234-more", tmp_path / f"fxcb-mesh-{dead}-abcd1234"]
    for d in kept:
        d.mkdir()
    target = tmp_path / "elsewhere"
    target.mkdir()
    (target / "keep.txt").write_text("x")
    (tmp_path / f"fxcb-gmsh-{dead}-link1234").symlink_to(target)
    (tmp_path / f"fxcb-gmsh-{dead}-file1234").write_text("x")
    assert scratch.clean_stale("fxcb-gmsh-", tmp_path) == [stale]
    assert not stale.exists()
    assert all(d.is_dir() for d in kept)
    assert (target / "keep.txt").is_file()
    assert (tmp_path / f"fxcb-gmsh-{dead}-link1234").is_symlink()
    assert (tmp_path / f"fxcb-gmsh-{dead}-file1234").is_file()


def test_a_new_directory_carries_its_process_id(tmp_path: Path, monkeypatch):
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    with scratch.directory("fxcb-gmsh-") as d:
        assert d.parent == tmp_path and d.name.startswith(f"fxcb-gmsh-{os.getpid()}-")
        assert d.is_dir()
    assert not d.exists()


# A run of fxcb's own builder in a gmsh child (geometry.confine.build), as ``fxcb reduce``
# makes it: argv[1] the element size (a fine one takes seconds).
_BUILD = textwrap.dedent("""
    import sys
    from geometry.confine import build
    build("rod3d", {}, float(sys.argv[1]), 2, [], {})
    print("built", flush=True)
""")


def _start(tmp: Path, size: float) -> subprocess.Popen[str]:
    env = {**os.environ, "TMPDIR": str(tmp), "PYTHONPATH": str(ROOT),
           "OPENBLAS_NUM_THREADS": "1"}
    return subprocess.Popen([sys.executable, "-c", _BUILD, str(size)], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _scratch_of(tmp: Path, pid: int, timeout: float = 60.0) -> Path:
    """The gmsh scratch directory of process ``pid``, once it exists."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        found = sorted(tmp.glob(f"fxcb-gmsh-{pid}-*"))
        if found:
            return found[0]
        time.sleep(0.02)
    raise AssertionError(f"no scratch directory of process {pid} appeared")


@pytest.mark.slow
def test_a_sigkilled_run_leaves_a_directory_that_the_next_run_removes(tmp_path: Path):
    """A run A is killed with SIGKILL while its gmsh child meshes (no clean-up code runs):
    its scratch directory stays.  A run B made while A was alive keeps A's directory (a
    live run's directory is never removed); a run C after A's death removes it, and
    leaves none of its own."""
    a = _start(tmp_path, 1.2e-3)                 # about ten seconds of meshing
    try:
        left = _scratch_of(tmp_path, a.pid)
        b = _start(tmp_path, 0.02)
        out, err = b.communicate(timeout=120)
        assert b.returncode == 0 and "built" in out, err
        assert a.poll() is None, "run A ended before it could be killed; make it slower"
        assert left.is_dir()                      # B kept A's: A was alive
    finally:
        os.kill(a.pid, signal.SIGKILL)
        a.communicate(timeout=60)
    assert a.returncode == -signal.SIGKILL
    assert left.is_dir()                          # nothing cleaned up after A
    c = _start(tmp_path, 0.02)
    out, err = c.communicate(timeout=120)
    assert c.returncode == 0 and "built" in out, err
    assert not left.exists()
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith("fxcb-")) == []
