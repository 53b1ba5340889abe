"""gmsh on a user's file in a separate, confined child process.

A ``.geo`` is a gmsh program and a STEP file is parsed by OpenCASCADE: either can loop,
exhaust memory, crash the process or (a ``.geo``) run commands.  fxcb therefore never
lets gmsh read them in its own process.  :func:`run` starts ``python -m
geometry.confine_child`` (:mod:`geometry.confine_child`) with one request (read the
file, mesh it, describe it or list its parameters); the child hands back only data: a
JSON result and, for a mesh, a ``.msh`` file in a scratch directory, which the parent
then reads (a ``.msh`` is data, checked by :func:`geometry.filecheck.check_msh_header`
first).

What the child is given and denied:

* its own new, empty scratch directory as the working directory (removed afterwards,
  whatever happened; named after fxcb's process, so that the next run removes one
  left by a SIGKILL of fxcb, :mod:`fxcb.scratch`); an untrusted ``.geo`` or a STEP
  file is copied into it and read from there;
* resource limits set with ``setrlimit`` before gmsh starts: address space
  (``RLIMIT_AS``, :data:`MEMORY_ENV`), CPU time (``RLIMIT_CPU``), size of a file it
  writes (``RLIMIT_FSIZE``, also its captured output), open files (``RLIMIT_NOFILE``),
  no core file (``RLIMIT_CORE`` = 0), and, once confined, 16 processes;
* a wall-clock timeout (:data:`TIMEOUT_ENV`): then it and its process group are
  killed;
* stdout and stderr captured to a file that only the parent reads: nothing gmsh prints
  (``General.Terminal``, ``Printf``) reaches fxcb's output;
* an environment of its own (no MPI variables: it is not an MPI process, so it can be
  started from rank 0 of an ``mpirun``);
* when fxcb runs as root (Linux), for an untrusted ``.geo`` and a STEP file: new
  network and mount namespaces (no network interface but a loopback that is down;
  every mount read-only but the scratch directory), then, once gmsh and the Python
  modules it needs are loaded, the user nobody (65534) with no capabilities and
  ``PR_SET_NO_NEW_PRIVS`` (it cannot remount, write a file of another user, signal or
  trace fxcb, or gain privileges through a set-uid program).  Not root: the namespaces
  and the user change are not available, so only the limits, the timeout, the scratch
  working directory and the captured output apply (:class:`Confinement` records what
  was in force).

A trusted ``.geo`` (``geometry.trust_geo_code = true``) runs in the child too (limits,
timeout, captured output, scratch working directory) but without the namespaces and the
user change: trusted code may read and write where the user can.

Whatever the child does (``Exit``, a crash, a signal, a timeout, a result that is not
what was asked), the parent raises one :class:`ValueError` naming the file.  A signal to
fxcb (Ctrl-C, SIGTERM) kills the child, removes the scratch directory and propagates.
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

TIMEOUT_ENV = "FXCB_GEO_TIMEOUT_S"
"""Wall-clock limit of one gmsh child [s] (default :data:`DEFAULT_TIMEOUT_S`); also its
CPU-time limit."""

MEMORY_ENV = "FXCB_GEO_MEMORY_MB"
"""Address-space limit of one gmsh child [MiB] (default: half the machine's physical
memory, at least :data:`MIN_MEMORY_MB`)."""

DEFAULT_TIMEOUT_S = 3600.0
MIN_MEMORY_MB = 4096
MAX_OPEN_FILES = 256
MAX_PROCESSES = 16
NOBODY = 65534

SCRATCH_PREFIX = "fxcb-gmsh-"
"""The child's scratch directories: ``fxcb-gmsh-<pid>-XXXXXXXX`` (:mod:`fxcb.scratch`:
those a killed run left are removed by the next)."""
MESH_PREFIX = "fxcb-mesh-"
"""Where the parent reads a child's mesh: ``fxcb-mesh-<pid>-XXXXXXXX``."""

INPUT = "user-file"
RESULT = "result.json"
MESH = "mesh.msh"


@dataclass(frozen=True)
class Limits:
    """Resource limits of one child.

    Attributes:
        timeout_s: Wall-clock limit [s] (and CPU-time limit, rounded up).
        memory_bytes: Address-space limit [bytes].
        file_bytes: Largest file it may write [bytes] (its mesh, its captured output).
    """

    timeout_s: float
    memory_bytes: int
    file_bytes: int


def limits() -> Limits:
    """The limits from :data:`TIMEOUT_ENV` and :data:`MEMORY_ENV` (or the defaults).

    Raises:
        ValueError: naming the variable, for a value that is not a positive number.
    """
    from .filecheck import max_input_bytes

    def number(name: str, default: float) -> float:
        text = os.environ.get(name)
        if not text:
            return default
        try:
            value = float(text)
        except ValueError:
            raise ValueError(f"{name}: not a number: {text!r}") from None
        if not (value > 0 and value < 1e12):
            raise ValueError(f"{name}: must be a positive number, got {text!r}")
        return value

    try:
        phys_mb = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**20
    except (ValueError, OSError, AttributeError):
        phys_mb = 8192.0
    memory_mb = number(MEMORY_ENV, max(phys_mb / 2, MIN_MEMORY_MB))
    return Limits(timeout_s=number(TIMEOUT_ENV, DEFAULT_TIMEOUT_S),
                  memory_bytes=int(memory_mb * 2**20),
                  file_bytes=max(int(max_input_bytes()), 2**26))


@dataclass(frozen=True)
class Confinement:
    """What confined the child of the last :func:`run` (for the record and the tests).

    Attributes:
        network: In a network namespace of its own (no network).
        filesystem: Every mount read-only but its scratch directory.
        user: Ran as nobody with no capabilities and no new privileges.
    """

    network: bool = False
    filesystem: bool = False
    user: bool = False


LAST: list[Confinement] = []
"""The confinement of the most recent child (one entry; empty before the first)."""


def _child_env() -> dict[str, str]:
    root = str(Path(__file__).resolve().parents[1])
    keep = {k: v for k, v in os.environ.items()
            if k in ("PATH", "LANG", "LC_ALL", "FXCB_MAX_INPUT_BYTES", "FXCB_MEMORY_GB")}
    path = os.environ.get("PYTHONPATH", "")
    keep.update({
        "PYTHONPATH": root + (os.pathsep + path if path else ""),
        "PYTHONDONTWRITEBYTECODE": "1", "PYTHONNOUSERSITE": "1",
        "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
    })
    keep.setdefault("PATH", "/usr/bin:/bin")
    return keep


def _signal_name(code: int) -> str:
    try:
        return signal.Signals(-code).name
    except ValueError:
        return f"signal {-code}"


def run(op: str, path: Path, trust: bool = False, **request: Any) -> tuple[dict[str, Any], bytes | None]:
    """Run one request in a confined child; return its result and, for ``op`` "mesh" or
    "build", the bytes of the ``.msh`` it wrote.

    Not split: the child's life in one place: start with its limits, feed the request,
    watch time and signals, collect or kill; a split would scatter the clean-up paths.

    Args:
        op: "mesh", "inspect", "parameters" or "build" (see
            :func:`geometry.confine_child.serve`).
        path: The user's file (named in every message); for "build" (fxcb's own
            builders, no user file) the name used in messages.
        trust: A trusted ``.geo``: read in place, without namespaces or user change
            ("build" is always run so: it runs no user code).
        **request: The operation's arguments (JSON types).

    Raises:
        ValueError: one line naming ``path``: the file's own error, or what ended the
            child (a crash, a signal, ``Exit``, the timeout, a limit).
        KeyboardInterrupt: a signal to this process (the child is killed first).
    """
    lim = limits()
    path = Path(path).absolute()
    own = op == "build"
    confine = not own and (not trust or path.suffix.lower() != ".geo")
    # imported here, in the parent only: the child loads no more than it needs
    from fxcb.scratch import make as make_scratch

    scratch = make_scratch(SCRATCH_PREFIX)
    proc: subprocess.Popen[bytes] | None = None
    try:
        if own:
            target = path
        elif confine:
            target = scratch / (INPUT + path.suffix.lower())
            shutil.copyfile(path, target)
            if os.geteuid() == 0:
                os.chown(scratch, NOBODY, NOBODY)
                os.chown(target, NOBODY, NOBODY)
        else:
            target = path
        # a confined child opens its files by names relative to its scratch directory
        # (its working directory: nobody may be unable to reach it by its full path)
        req = {"op": op, "path": target.name if confine else str(target),
               "confine": confine, "scratch": str(scratch),
               "limits": [lim.timeout_s, lim.memory_bytes, lim.file_bytes], **request}
        log = tempfile.TemporaryFile()
        proc = subprocess.Popen(
            [sys.executable, "-P", "-s", "-m", "geometry.confine_child", json.dumps(req)],
            cwd=scratch, env=_child_env(), stdin=subprocess.DEVNULL, stdout=log,
            stderr=subprocess.STDOUT, start_new_session=True, close_fds=True)
        deadline = time.monotonic() + lim.timeout_s
        while True:
            try:
                code = proc.wait(timeout=0.05)
                break
            except subprocess.TimeoutExpired:
                if time.monotonic() > deadline:
                    _kill(proc)
                    raise ValueError(
                        f"{path}: gmsh did not finish within {lim.timeout_s:g} s ("
                        f"{TIMEOUT_ENV}; a .geo that loops, or a mesh far too fine?)") from None
        result = _result(scratch / RESULT, path, target)
        if code != 0 or result is None:
            tail = _tail(log, path, target)
            if code < 0:
                why = f"gmsh was killed by {_signal_name(code)}"
                if -code == signal.SIGXCPU:
                    why += f" (the CPU-time limit, {TIMEOUT_ENV})"
                elif -code == signal.SIGXFSZ:
                    why += " (the file-size limit of its output)"
                elif -code in (signal.SIGSEGV, signal.SIGABRT, signal.SIGBUS):
                    why += f" (a crash; out of memory under {MEMORY_ENV}?)"
            elif code != 0:
                why = f"gmsh ended with status {code}"
            else:
                why = "gmsh ended the process before handing back the model (an Exit?)"
            raise ValueError(f"{path}: {why}" + (f": {tail}" if tail else ""))
        if "error" in result:
            raise ValueError(str(result["error"]))
        for text in result.get("warnings") or ():
            print(f"fxcb: warning: {_one_line(str(text), path, target)}", file=sys.stderr,
                  flush=True)
        if "confinement" in result and isinstance(result["confinement"], dict):
            c = result["confinement"]
            LAST[:] = [Confinement(bool(c.get("network")), bool(c.get("filesystem")),
                                   bool(c.get("user")))]
        data = None
        if op in ("mesh", "build"):
            mesh = scratch / MESH
            if not mesh.is_file():
                raise ValueError(f"{path}: gmsh handed back no mesh")
            data = mesh.read_bytes()
        return result, data
    except BaseException:
        if proc is not None and proc.poll() is None:
            _kill(proc)
        raise
    finally:
        if proc is not None and proc.poll() is None:
            _kill(proc)
        shutil.rmtree(scratch, ignore_errors=True)


def _kill(proc: subprocess.Popen[bytes]) -> None:
    """SIGKILL the child's process group (the child and whatever it started)."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    try:
        proc.kill()
    except ProcessLookupError:
        pass
    proc.wait()


def _one_line(text: str, path: Path, target: Path) -> str:
    text = text.replace(str(target), str(path))
    if target.name.startswith(INPUT):
        text = text.replace(target.name, str(path))
    text = " ".join(text.split())
    return text[:400] + (" …" if len(text) > 400 else "")


def _result(file: Path, path: Path, target: Path) -> dict[str, Any] | None:
    """The child's result (None if it wrote none); an unreadable one is an error."""
    if not file.is_file():
        return None
    try:
        if file.stat().st_size > 2**30:
            raise ValueError("too large")
        data = json.loads(file.read_text())
        if not isinstance(data, dict):
            raise ValueError("not a mapping")
    except (ValueError, OSError, UnicodeDecodeError):
        raise ValueError(f"{path}: the gmsh process handed back an unreadable result") from None
    if "error" in data:
        data["error"] = _one_line(str(data["error"]), path, target)
    return data


def _tail(log: Any, path: Path, target: Path) -> str:
    """The last gmsh error line of the child's captured output, if any."""
    try:
        log.seek(0, os.SEEK_END)
        size = log.tell()
        log.seek(max(0, size - 65536))
        text = log.read().decode("utf-8", "replace")
    except OSError:
        return ""
    for line in reversed(text.splitlines()):
        if line.startswith("Error") or "error" in line.lower():
            return _one_line(line.removeprefix("Error   : ").removeprefix("Error: "), path,
                             target)
    return ""


def write_mesh(out: Path) -> None:
    """Write gmsh's current mesh as a ``.msh`` 4.1 (binary, every element, no
    parametric coordinates): what a child hands back.

    Raises:
        ValueError: gmsh could not write it.
    """
    import gmsh

    from .session import run_gmsh

    gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
    gmsh.option.setNumber("Mesh.Binary", 1)
    gmsh.option.setNumber("Mesh.SaveAll", 1)
    gmsh.option.setNumber("Mesh.SaveParametric", 0)
    errors = run_gmsh(lambda: gmsh.write(str(out)))
    if errors:
        raise ValueError(f"gmsh could not write the mesh: {errors[0]}")


def read_mesh(path: Path, data: bytes) -> None:
    """Read a child's ``.msh`` into a fresh model of this process (header checked).

    Raises:
        ValueError: naming ``path`` (the user's file), for a mesh gmsh cannot read.
    """
    import gmsh

    from fxcb.scratch import directory as scratch_directory

    from .filecheck import check_msh_header
    from .session import run_gmsh, start_model

    with scratch_directory(MESH_PREFIX) as tmp:
        msh = tmp / MESH
        msh.write_bytes(data)
        try:
            check_msh_header(msh)
        except ValueError:
            raise ValueError(f"{path}: the gmsh process handed back an unreadable mesh") from None
        start_model(path.stem or "model", 0.0)
        try:
            errors = run_gmsh(lambda: gmsh.merge(str(msh)))
        except Exception:
            errors = ["unreadable"]
        if errors:
            raise ValueError(f"{path}: the gmsh process handed back an unreadable mesh")


def build(kind: str, params: Any, mesh_size: float, order: int, cuts: Any,
          values: dict[str, float], refine: Any = ()) -> Any:
    """``geometry.build`` of one of fxcb's own kinds in a child process (interruptible,
    bounded by the limits); its mesh is left as gmsh's current model here.

    Args:
        kind: As for :func:`geometry.build`.
        params: As for :func:`geometry.build` (JSON types).
        mesh_size: Characteristic element size [length unit].
        order: Geometric order, 1 or 2.
        cuts: x positions of conforming cuts [length unit].
        values: ONELAB numbers to set in the child (none for fxcb's own kinds).
        refine: Local sizes (:class:`geometry.refine.Refinement`) [length unit]; they
            cross as JSON records.

    Returns:
        The ``GeometryResult`` the child's builder returned.

    Raises:
        ValueError: the builder's own error (naming the key) or what ended the child.
    """
    from .common import GeometryResult

    label = Path(f"geometry ({kind})")
    result, data = run("build", label, True, kind=kind, params=dict(params),
                       mesh_size=mesh_size, order=order, cuts=[float(c) for c in cuts],
                       values=values, refine=[r.record() for r in refine])
    assert data is not None
    try:
        rec = result["result"]
        geo = GeometryResult(
            gdim=int(rec["gdim"]),
            groups={str(k): (int(v[0]), int(v[1])) for k, v in rec["groups"].items()},
            cell_group=str(rec["cell_group"]),
            axis_cuts=tuple(float(c) for c in rec["axis_cuts"]), kind=str(rec["kind"]),
            parameters={str(k): v for k, v in rec["parameters"].items()},
            mesh_size=float(rec["mesh_size"]), order=int(rec["order"]),
            x_extent=(float(rec["x_extent"][0]), float(rec["x_extent"][1])),
            subdomains={str(k): tuple(int(t) for t in v) for k, v in rec["subdomains"].items()},
            straightened=int(rec["straightened"]), cad_unit=float(rec["cad_unit"]))
    except (KeyError, TypeError, ValueError, IndexError):
        raise ValueError(f"{label}: the gmsh process handed back an unreadable result") from None
    read_mesh(label, data)
    return geo
