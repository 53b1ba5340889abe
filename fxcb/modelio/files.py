"""Atomic file output: every output *set* (the files one command writes together) is
replaced as a whole or not at all, even when the process is killed.

Protocol of :func:`atomic_write_set`, in the one directory that holds the set:

1. the directory is locked (``flock`` on the directory itself, so no lock file is
   left behind): two writers into one directory are serialised and never mix files;
2. a set left half-renamed by a killed writer is completed (its journal, below), and
   fxcb's own stale temporaries (``.<name>.fxcb.XXXXXXXX<suffix>``, ``.fxcb-set.*``)
   are removed;
3. every target is checked before anything is written (a directory or another
   non-file in the way is an error naming it, nothing replaced);
4. every member is written to its temporary, flushed, synced and closed with errors
   checked (a full disk — ``ENOSPC``, ``EDQUOT``, ``EFBIG`` — is an ``OSError`` naming
   the target);
5. **the commit point**: a journal ``.fxcb-set.XXXXXXXX.json`` listing the
   (temporary, target) pairs is written to its own temporary, synced and renamed into
   place — one rename;
6. the temporaries are renamed onto their targets (SIGINT/SIGTERM/SIGHUP held back),
   the directory synced, the journal removed.

A SIGKILL before step 5 leaves the old set (and stale temporaries, removed by the next
write); after it, the new set, completed by the next writer or reader
(:func:`settled`), which every fxcb reader of an output (``fxcb.modelio.load``) calls
first.  Every target renamed into place is recorded in :data:`WRITTEN`, so that an
interrupted run can report truthfully what it wrote.
"""
from __future__ import annotations

import errno
import json
import math
import os
import re
import signal
import tempfile
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

WRITTEN: list[str] = []
"""Targets renamed into place by this process, in order."""

_SIGNALS = tuple(s for s in (getattr(signal, "SIGINT", None), getattr(signal, "SIGTERM", None),
                             getattr(signal, "SIGHUP", None)) if s is not None)
_FULL = {errno.ENOSPC, errno.EFBIG, getattr(errno, "EDQUOT", errno.ENOSPC)}

TEMP_MARK = ".fxcb."
"""Marks fxcb's temporaries: ``.<target name>.fxcb.XXXXXXXX<suffix>``."""
JOURNAL_PREFIX = ".fxcb-set."
"""A set's journal: ``.fxcb-set.XXXXXXXX.json`` (its temporary ends in ``.part``)."""
_TEMP_RE = re.compile(r"^\..+\.fxcb\.[A-Za-z0-9_]{8}(\.[^.]*)?$")
_JOURNAL_RE = re.compile(r"^\.fxcb-set\.[A-Za-z0-9_]{8}\.json(\.part)?$")


def ensure_dir(path: Path) -> Path:
    """``path`` created with its parents; OSError naming it when that fails."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        why = ("a file is in the way" if exc.errno in (errno.EEXIST, errno.ENOTDIR)
               else exc.strerror)
        raise OSError(f"{path}: cannot create the output directory ({why})") from None
    if not os.access(path, os.W_OK):
        raise OSError(f"{path}: the output directory is not writable")
    return path


def check_dir_creatable(path: Path) -> Path:
    """Check that ``path`` is, or can be created as, a writable directory, without
    creating it (so that a run that fails later leaves no empty directory behind).

    Raises:
        OSError: naming the path.
    """
    p = Path(path)
    probe = p
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise OSError(f"{p}: {probe} is not a directory")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise OSError(f"{p}: {probe} is not writable")
    if len(str(p.resolve())) > 4000 or any(len(part.encode()) > 255 for part in p.parts):
        raise OSError(f"{p}: the path is too long")
    return p


def _describe(exc: OSError, target: Path) -> OSError:
    if exc.errno in _FULL:
        out = OSError(f"{target}: cannot write: the disk is full "
                      f"({os.strerror(exc.errno or 0)}); nothing was replaced")
    else:
        why = exc.strerror or str(exc)
        out = OSError(f"{target}: cannot write ({why}); nothing was replaced")
    out.errno = exc.errno
    return out


def _temp_for(target: Path) -> Path:
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}{TEMP_MARK}", suffix=target.suffix,
                               dir=target.parent)
    os.close(fd)
    return Path(tmp)


def _write_bytes(path: Path, data: bytes) -> None:
    """Write, flush, fsync and close ``path``, each step's error raised."""
    fd = os.open(path, os.O_WRONLY | os.O_TRUNC)
    try:
        view = memoryview(data)
        while view:
            n = os.write(fd, view)
            view = view[n:]
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(fd: int) -> None:
    try:
        os.fsync(fd)
    except OSError:         # some file systems refuse fsync on a directory
        pass


@contextmanager
def signals_held() -> Iterator[None]:
    """Hold SIGINT/SIGTERM/SIGHUP back for the block (delivered right after it)."""
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


@contextmanager
def locked_dir(directory: Path, shared: bool = False) -> Iterator[int]:
    """An ``flock`` on ``directory`` itself (exclusive, or ``shared``) for the block;
    yields the directory's descriptor.  Blocks while another process holds it.
    """
    import fcntl

    fd = os.open(directory, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    try:
        fcntl.flock(fd, fcntl.LOCK_SH if shared else fcntl.LOCK_EX)
        yield fd
    finally:
        os.close(fd)            # releases the lock


def _journals(directory: Path) -> list[Path]:
    try:
        names = os.listdir(directory)
    except OSError:
        return []
    return sorted(directory / n for n in names if _JOURNAL_RE.match(n) and n.endswith(".json"))


def _read_journal(journal: Path) -> list[tuple[Path, Path]]:
    """The (temporary, target) pairs of a committed journal (names in its directory)."""
    try:
        data = json.loads(journal.read_text())
        pairs = [(journal.parent / str(t), journal.parent / str(g)) for t, g in data["renames"]]
    except (OSError, ValueError, KeyError, TypeError):
        return []                            # not ours or unreadable: nothing to redo
    return [(t, g) for t, g in pairs if t.parent == journal.parent == g.parent]


def _roll_forward(directory: Path, dir_fd: int) -> None:
    """Complete every committed set of ``directory`` (caller holds its lock), then
    remove fxcb's stale temporaries there.
    """
    for journal in _journals(directory):
        for tmp, target in _read_journal(journal):
            if tmp.exists():
                os.replace(tmp, target)
        _fsync_dir(dir_fd)
        journal.unlink(missing_ok=True)
    try:
        names = os.listdir(directory)
    except OSError:
        return
    for n in names:
        if _TEMP_RE.match(n) or (_JOURNAL_RE.match(n) and n.endswith(".part")):
            p = directory / n
            if p.is_file() and not p.is_symlink():
                p.unlink(missing_ok=True)


def settled(path: str | Path) -> Path:
    """The path to read for the output file ``path``: a set whose writer was killed
    after its commit point is completed first (when the directory is writable), else
    its committed temporary is read in place of the target.  Every fxcb reader of an
    output calls this before opening it.
    """
    p = Path(path)
    d = p.parent if str(p.parent) else Path(".")
    journals = _journals(d)
    if not journals:
        return p
    if os.access(d, os.W_OK | os.X_OK):
        try:
            with locked_dir(d) as fd:
                _roll_forward(d, fd)
            return p
        except OSError:
            pass
    for journal in journals:                 # read-only: follow the journal
        for tmp, target in _read_journal(journal):
            if target.name == p.name and tmp.exists():
                return tmp
    return p


def _mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask      # mkstemp makes 0600 files


def _check_target(target: Path) -> None:
    """A target must be a regular file or absent (checked before anything is written)."""
    if target.is_symlink() and not target.exists():
        return                                   # a dangling link is replaced
    if target.is_dir():
        raise OSError(f"{target}: a directory is in the way of this output file; "
                      "nothing was written")
    if target.exists() and not target.is_file():
        raise OSError(f"{target}: not a regular file (a device or pipe is in the way of "
                      "this output file); nothing was written")
    if len(target.name.encode()) > 200:
        raise OSError(f"{target}: the file name is too long; nothing was written")


def atomic_write_set(members: Sequence[tuple[Path, Callable[[Path], None]]]) -> list[Path]:
    """Write every ``(target, write)`` member, as one set, by the protocol of the module
    docstring (all in one directory).

    ``write(tmp)`` fills the temporary path.  Nothing is renamed unless every member
    was written, synced and closed without error; any failure or signal removes all
    temporaries and leaves every target as it was.

    Raises:
        OSError: naming the target that is in the way or could not be written (the
            disk is full, …); nothing replaced.
        ValueError: members in more than one directory, or one target twice.
    """
    targets = [Path(t) for t, _ in members]
    if not targets:
        return []
    directory = targets[0].parent
    if any(t.parent != directory for t in targets):
        raise ValueError("an output set must lie in one directory: "
                         + ", ".join(str(t) for t in targets))
    if len({t.name for t in targets}) != len(targets):
        raise ValueError("an output set names one file twice: "
                         + ", ".join(str(t) for t in targets))
    ensure_dir(directory)
    with locked_dir(directory) as dir_fd:
        try:
            _roll_forward(directory, dir_fd)
        except OSError as exc:
            raise OSError(f"{directory}: cannot complete an earlier interrupted output set "
                          f"({exc.strerror or exc})") from None
        for t in targets:
            _check_target(t)
        temps: list[Path] = []
        journal_tmp: Path | None = None
        try:
            for target, (_, write) in zip(targets, members, strict=True):
                try:
                    tmp = _temp_for(target)
                    temps.append(tmp)
                    write(tmp)
                    fd = os.open(tmp, os.O_RDONLY)
                    try:
                        os.fsync(fd)
                    finally:
                        os.close(fd)
                    os.chmod(tmp, _mode())
                except OSError as exc:
                    raise _describe(exc, target) from None
            with signals_held():
                fd, name = tempfile.mkstemp(prefix=JOURNAL_PREFIX, suffix=".json.part",
                                            dir=directory)
                os.close(fd)
                journal_tmp = Path(name)
                journal = journal_tmp.with_name(journal_tmp.name.removesuffix(".part"))
                text = json.dumps({"format": "fxcb output set", "renames": [
                    [tmp.name, target.name] for tmp, target in zip(temps, targets, strict=True)]})
                try:
                    _write_bytes(journal_tmp, text.encode())
                    os.replace(journal_tmp, journal)            # the commit point
                except OSError as exc:
                    raise _describe(exc, targets[0]) from None
                journal_tmp = None
                _fsync_dir(dir_fd)
                for tmp, target in zip(temps, targets, strict=True):
                    os.replace(tmp, target)
                    WRITTEN.append(str(target))
                temps = []
                _fsync_dir(dir_fd)
                journal.unlink()
        finally:
            for tmp in temps:
                tmp.unlink(missing_ok=True)
            if journal_tmp is not None:
                journal_tmp.unlink(missing_ok=True)
    return targets


def atomic_write(target: Path, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp)`` on a temporary path in target's directory, then rename."""
    return atomic_write_set([(Path(target), write)])[0]


def bytes_writer(data: bytes) -> Callable[[Path], None]:
    """A ``write`` for :func:`atomic_write_set` that stores ``data`` (errors checked)."""
    return lambda tmp: _write_bytes(tmp, data)


def text_writer(text: str) -> Callable[[Path], None]:
    """A ``write`` for :func:`atomic_write_set` that stores ``text`` as UTF-8."""
    return bytes_writer(text.encode("utf-8"))


def figure_writer(fig: Any, dpi: int) -> Callable[[Path], None]:
    """A ``write`` for :func:`atomic_write_set` that saves a matplotlib figure as PNG."""
    return lambda tmp: fig.savefig(tmp, dpi=dpi, format="png")


def atomic_write_text(target: Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``target`` atomically (:func:`atomic_write`)."""
    return atomic_write(target, text_writer(text))


def strict_json(obj: Any, what: str, **kwargs: Any) -> str:
    """``json.dumps(obj, allow_nan=False)``; a NaN or infinity anywhere is a
    :class:`fxcb.errors.NumericalFailure` naming ``what`` and the key that holds it.
    """
    from fxcb.errors import NumericalFailure

    bad = _first_non_finite(obj, "")
    if bad is not None:
        raise NumericalFailure(f"{what}: non-finite result at {bad or 'top level'}; "
                               "nothing written")
    return json.dumps(obj, allow_nan=False, **kwargs)


def _first_non_finite(obj: Any, where: str) -> str | None:
    if isinstance(obj, float):
        return None if math.isfinite(obj) else where
    if isinstance(obj, dict):
        for k, v in obj.items():
            r = _first_non_finite(v, f"{where}.{k}" if where else str(k))
            if r is not None:
                return r
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            r = _first_non_finite(v, f"{where}[{i}]")
            if r is not None:
                return r
    else:
        try:
            import numpy as np

            if isinstance(obj, (np.floating, np.ndarray)) and not np.all(np.isfinite(obj)):
                return where
        except ImportError:  # pragma: no cover
            pass
    return None
