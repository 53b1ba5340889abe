"""Scratch directories in the system's temporary directory that a later run can clean
up after a killed one.

A process killed with SIGKILL runs no clean-up code, so a scratch directory it made
(``tempfile.mkdtemp``) would stay for ever.  Every fxcb scratch directory is therefore
named ``<prefix><pid>-XXXXXXXX``: the prefix of its use (``fxcb-gmsh-``, …), the id of
the process that made it, and ``mkdtemp``'s random suffix.  Each new one first removes
the stale ones of its prefix: those whose process is gone.  A live process's
directory is never removed, whoever asks (so concurrent runs cannot delete each
other's); a directory whose id now belongs to another live process is kept too (it
goes once that one has ended).  Only real directories of exactly that naming are
touched (a symbolic link or a file of a similar name stays), and, unless fxcb runs as
root, only those of its own user.

This module has no dependency beyond the standard library.
"""
from __future__ import annotations

import os
import re
import shutil
import stat
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["clean_stale", "directory", "make"]


def _pattern(prefix: str) -> re.Pattern[str]:
    return re.compile(re.escape(prefix) + r"([0-9]{1,10})-[A-Za-z0-9_]{8}")


def _alive(pid: int) -> bool:
    """Whether process ``pid`` exists and is not a zombie (one that has ended but not
    been reaped by its parent).
    """
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:            # another user's process: it exists
        return True
    except OSError:
        return True
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            state = fh.read().rsplit(b")", 1)[1].split()[0]
        return state != b"Z"
    except (OSError, IndexError):
        return True


def clean_stale(prefix: str, root: str | Path | None = None) -> list[Path]:
    """Remove the scratch directories ``<prefix><pid>-XXXXXXXX`` in ``root`` (default:
    the system's temporary directory) whose process ``pid`` has ended.

    Returns:
        The directories removed.
    """
    base = Path(root if root is not None else tempfile.gettempdir())
    pattern = _pattern(prefix)
    me = os.geteuid()
    removed: list[Path] = []
    try:
        names = os.listdir(base)
    except OSError:
        return removed
    for name in names:
        match = pattern.fullmatch(name)
        if match is None:
            continue
        pid = int(match.group(1))
        if pid == os.getpid() or _alive(pid):
            continue
        path = base / name
        try:
            info = os.lstat(path)
        except OSError:
            continue
        if not stat.S_ISDIR(info.st_mode) or (me != 0 and info.st_uid != me):
            continue
        shutil.rmtree(path, ignore_errors=True)
        if not os.path.lexists(path):
            removed.append(path)
    return removed


def make(prefix: str) -> Path:
    """A new scratch directory ``<prefix><this pid>-XXXXXXXX`` in the system's
    temporary directory, after removing the stale ones of ``prefix``
    (:func:`clean_stale`).  The caller removes it when done.
    """
    clean_stale(prefix)
    return Path(tempfile.mkdtemp(prefix=f"{prefix}{os.getpid()}-"))


@contextmanager
def directory(prefix: str) -> Iterator[Path]:
    """:func:`make`'s directory for the block, removed afterwards whatever happened."""
    path = make(prefix)
    try:
        yield path
    finally:
        shutil.rmtree(path, ignore_errors=True)
