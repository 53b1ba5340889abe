"""Atomic outputs: an interrupted write (Ctrl-C) leaves neither a partial file nor a
temporary, and never replaces an earlier good result."""
from pathlib import Path

import pytest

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
