"""Atomic outputs: an interrupted write (Ctrl-C) leaves neither a partial file nor a
temporary, and never replaces an earlier good result."""
from pathlib import Path

import pytest
from paths import ROOT as _ROOT

from fxcb.modelio.files import atomic_write, atomic_write_text


def test_interrupt_during_write_keeps_the_earlier_result(tmp_path: Path):
    target = tmp_path / "model.h5"
    atomic_write_text(target, "good result")

    def interrupted(tmp: Path) -> None:
        tmp.write_text("half a fi")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_write(target, interrupted)
    assert target.read_text() == "good result"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.h5"]


def test_failed_first_write_leaves_nothing(tmp_path: Path):
    target = tmp_path / "sub" / "model.h5"

    def failing(tmp: Path) -> None:
        tmp.write_text("partial")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        atomic_write(target, failing)
    assert list((tmp_path / "sub").iterdir()) == []


def test_written_files_respect_the_umask(tmp_path: Path):
    import os

    old = os.umask(0o022)
    try:
        target = atomic_write_text(tmp_path / "t.txt", "x")
    finally:
        os.umask(old)
    assert target.stat().st_mode & 0o777 == 0o644


# --- output sets (issue 20, items 6-8) -------------------------------------------------

import os  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import textwrap  # noqa: E402

from fxcb.modelio.files import atomic_write_set, bytes_writer, settled  # noqa: E402


def _fxcb_leftovers(d: Path) -> list[str]:
    return sorted(p.name for p in d.iterdir() if ".fxcb" in p.name)


def _old_set(d: Path) -> None:
    atomic_write_set([(d / "a.h5", bytes_writer(b"old a")), (d / "a_modes.h5", bytes_writer(b"old b")),
                      (d / "a_modes.xdmf", bytes_writer(b"old c"))])


def test_a_directory_in_the_way_replaces_nothing(tmp_path: Path):
    """A directory where the set's last file goes: refused before the first rename, in
    words naming that path (no errno, no temporary's name), the earlier set intact."""
    _old_set(tmp_path)
    (tmp_path / "a_modes.png").mkdir()
    with pytest.raises(OSError) as info:
        atomic_write_set([(tmp_path / "a.h5", bytes_writer(b"new a")),
                          (tmp_path / "a_modes.png", bytes_writer(b"png"))])
    msg = str(info.value)
    assert str(tmp_path / "a_modes.png") in msg and "directory is in the way" in msg
    assert "Errno" not in msg and ".fxcb." not in msg
    assert (tmp_path / "a.h5").read_bytes() == b"old a"
    assert _fxcb_leftovers(tmp_path) == []


_KILLER = textwrap.dedent("""
    import os, signal, sys
    from pathlib import Path
    from fxcb.modelio import files
    d, k = Path(sys.argv[1]), int(sys.argv[2])
    real, calls = os.replace, [0]
    def replace(a, b):
        calls[0] += 1
        if calls[0] == k:
            os.kill(os.getpid(), signal.SIGKILL)     # no clean-up code runs
        real(a, b)
    os.replace = replace
    files.atomic_write_set([(d / n, files.bytes_writer(b"new " + n.encode()))
                            for n in ("a.h5", "a_modes.h5", "a_modes.xdmf")])
""")


@pytest.mark.parametrize("k", [pytest.param(1, marks=pytest.mark.slow),
                               pytest.param(2, marks=pytest.mark.slow), 3,
                               pytest.param(4, marks=pytest.mark.slow),
                               pytest.param(5, marks=pytest.mark.slow)])
def test_sigkill_at_any_rename_leaves_one_whole_set(tmp_path: Path, k: int):
    """SIGKILL at the k-th rename of a three-file set (rename 1 is the journal's, the
    commit point; 2-4 the files'; 5: never reached, the set completes).  Whatever the
    instant, a reader that follows the convention (``settled``, as ``modelio.load``
    does) sees the whole old set (killed before the commit) or the whole new one, and
    the next write leaves no temporary of fxcb's naming behind."""
    _old_set(tmp_path)
    r = subprocess.run([sys.executable, "-c", _KILLER, str(tmp_path), str(k)], cwd=_ROOT,
                       env={**os.environ, "PYTHONPATH": str(_ROOT)}, capture_output=True)
    assert r.returncode == (-9 if k <= 4 else 0), r.stderr
    names = ("a.h5", "a_modes.h5", "a_modes.xdmf")
    seen = {settled(tmp_path / n).read_bytes() for n in names}
    expect = "old" if k == 1 else "new"
    assert {s.split()[0].decode() for s in seen} == {expect}, seen
    assert [(tmp_path / n).read_bytes().split()[0].decode() for n in names] == [expect] * 3
    atomic_write_set([(tmp_path / "other.txt", bytes_writer(b"x"))])   # a later run
    assert _fxcb_leftovers(tmp_path) == []


def test_stale_temporaries_are_cleaned_by_a_later_run(tmp_path: Path):
    """Temporaries of fxcb's naming left by a killed writer go at the next write into
    that directory; files that merely look similar stay."""
    (tmp_path / ".a.h5.fxcb.abcd1234.h5").write_bytes(b"stale")
    (tmp_path / ".fxcb-set.abcd1234.json.part").write_bytes(b"{")
    (tmp_path / ".a.h5.abcd1234.h5").write_bytes(b"not ours")
    atomic_write_set([(tmp_path / "b.txt", bytes_writer(b"x"))])
    assert sorted(p.name for p in tmp_path.iterdir()) == [".a.h5.abcd1234.h5", "b.txt"]


_WRITER = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from fxcb.modelio import files
    d, tag = Path(sys.argv[1]), sys.argv[2].encode()
    def slow(data):
        def write(tmp):
            time.sleep(0.02)
            tmp.write_bytes(data)
        return write
    for _ in range(10):
        files.atomic_write_set([(d / n, slow(tag)) for n in ("h.csv", "p.png", "s.json")])
""")


@pytest.mark.slow
def test_concurrent_writers_never_mix_a_set(tmp_path: Path):
    """Two processes writing sets into one directory at once, ten rounds each, while a
    reader samples: every sample is one writer's whole set (the directory lock
    serialises the writers; the reader follows the convention)."""
    procs = [subprocess.Popen([sys.executable, "-c", _WRITER, str(tmp_path), t], cwd=_ROOT,
                              env={**os.environ, "PYTHONPATH": str(_ROOT)}) for t in "AB"]
    from fxcb.modelio.files import locked_dir

    samples = set()
    while any(p.poll() is None for p in procs):
        if (tmp_path / "s.json").exists():
            with locked_dir(tmp_path, shared=True):
                samples.add(tuple((tmp_path / n).read_bytes()
                                  for n in ("h.csv", "p.png", "s.json")))
    assert all(p.returncode == 0 for p in procs)
    assert samples and all(len(set(s)) == 1 for s in samples), samples
    assert _fxcb_leftovers(tmp_path) == []


_FSIZE = textwrap.dedent("""
    import resource, sys
    from pathlib import Path
    from fxcb.modelio import files
    d = Path(sys.argv[1])
    resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))
    try:
        files.atomic_write_set([(d / "a.h5", files.bytes_writer(b"n" * 100)),
                                (d / "a_modes.h5", files.bytes_writer(b"n" * 100000))])
    except OSError as exc:
        print(exc)
""")


@pytest.mark.slow
def test_full_disk_keeps_the_old_set(tmp_path: Path):
    """A file-size limit (EFBIG, as a full disk) at the set's second file: one message
    naming it, the old set intact, no temporary left."""
    atomic_write_set([(tmp_path / "a.h5", bytes_writer(b"old")),
                      (tmp_path / "a_modes.h5", bytes_writer(b"old"))])
    r = subprocess.run([sys.executable, "-c", _FSIZE, str(tmp_path)], cwd=_ROOT,
                       env={**os.environ, "PYTHONPATH": str(_ROOT)}, capture_output=True,
                       text=True)
    assert f"{tmp_path / 'a_modes.h5'}: cannot write: the disk is full" in r.stdout, r
    assert (tmp_path / "a.h5").read_bytes() == b"old"
    assert (tmp_path / "a_modes.h5").read_bytes() == b"old"
    assert _fxcb_leftovers(tmp_path) == []
