"""The child side of :mod:`geometry.confine`: the process ``python -m
geometry.confine_child REQUEST`` that :func:`geometry.confine.run` starts.  It confines
itself (namespaces, the user nobody, resource limits; :mod:`geometry.confine` says
what and when), carries out the one request with gmsh and hands back a JSON result
(and a ``.msh``) in its scratch directory.

It stands at the top of the geometry package: it runs the builders, the file reader,
the inspection and the parameter listing, each of which starts it through
:mod:`geometry.confine`, which in turn imports nothing of this module.
"""
from __future__ import annotations

import json
import os
import signal
import sys
from pathlib import Path
from typing import Any

from .confine import MAX_OPEN_FILES, MAX_PROCESSES, MESH, NOBODY, RESULT, write_mesh

_CLONE_NEWNS = 0x00020000
_CLONE_NEWNET = 0x40000000
_MS_RDONLY, _MS_NOSUID, _MS_NODEV, _MS_NOEXEC = 1, 2, 4, 8
_MS_REMOUNT, _MS_NOATIME, _MS_NODIRATIME, _MS_BIND = 32, 1024, 2048, 4096
_MS_REC, _MS_PRIVATE, _MS_RELATIME = 16384, 1 << 18, 1 << 21
_FLAGS = {"nosuid": _MS_NOSUID, "nodev": _MS_NODEV, "noexec": _MS_NOEXEC,
          "noatime": _MS_NOATIME, "nodiratime": _MS_NODIRATIME, "relatime": _MS_RELATIME}


def _libc() -> Any:
    import ctypes

    return ctypes.CDLL(None, use_errno=True)


def _mountpoints() -> list[tuple[str, int]]:
    """(mount point, its per-mount flags) from /proc/self/mountinfo."""
    out = []
    with open("/proc/self/mountinfo") as fh:
        for line in fh:
            fields = line.split()
            point = fields[4].encode().decode("unicode_escape")
            flags = 0
            for opt in fields[5].split(","):
                flags |= _FLAGS.get(opt, 0)
            out.append((point, flags))
    return out


def _isolate(scratch: str) -> tuple[bool, bool]:
    """New network and mount namespaces with every mount read-only but ``scratch``;
    (network, filesystem) as obtained.
    """
    libc = _libc()
    if libc.unshare(_CLONE_NEWNS | _CLONE_NEWNET) != 0:
        return False, False
    if libc.mount(None, b"/", None, _MS_REC | _MS_PRIVATE, None) != 0:
        return True, False
    if libc.mount(scratch.encode(), scratch.encode(), None, _MS_BIND, None) != 0:
        return True, False
    ok = True
    for point, flags in _mountpoints():
        if point == scratch:
            continue
        rc = libc.mount(None, point.encode(), None,
                        _MS_REMOUNT | _MS_BIND | _MS_RDONLY | flags, None)
        if rc != 0 and point == "/":
            ok = False
    return True, ok


def _drop_user() -> bool:
    """Become nobody with no capabilities and no new privileges."""
    libc = _libc()
    try:
        os.setgroups([])
        os.setgid(NOBODY)
        os.setuid(NOBODY)
    except OSError:
        return False
    libc.prctl(38, 1, 0, 0, 0)                  # PR_SET_NO_NEW_PRIVS
    return os.getuid() == NOBODY


def _set_limits(timeout_s: float, memory: int, file_bytes: int, confined: bool) -> None:
    import resource

    cpu = int(timeout_s) + 2

    def cap(which: int, value: int) -> None:
        soft, hard = resource.getrlimit(which)
        value = value if hard == resource.RLIM_INFINITY else min(value, hard)
        resource.setrlimit(which, (value, value))

    cap(resource.RLIMIT_CPU, cpu)
    cap(resource.RLIMIT_AS, memory)
    cap(resource.RLIMIT_FSIZE, file_bytes)
    cap(resource.RLIMIT_NOFILE, MAX_OPEN_FILES)
    cap(resource.RLIMIT_CORE, 0)
    if confined:
        cap(resource.RLIMIT_NPROC, MAX_PROCESSES)


def serve(req: dict[str, Any]) -> dict[str, Any]:
    """Carry out one request in this (child) process; the result as JSON types."""
    op = req["op"]
    path = Path(req["path"])
    if op == "mesh":
        from .fromfile import mesh_here
        from .refine import Refinement

        return mesh_here(path, Path(MESH), req["values"],
                         float(req["mesh_size"]), int(req["order"]), float(req["scale"]),
                         tuple(Refinement.from_record(r) for r in req.get("refine", ())))
    if op == "inspect":
        from .inspect import inspect_here

        report = inspect_here(path, req["values"], req["length_unit"])
        return {"report": report.as_record()}
    if op == "build":
        from . import build
        from .parameters import onelab_values
        from .refine import Refinement

        refine = tuple(Refinement.from_record(r) for r in req.get("refine", ()))
        with onelab_values(path, req["values"]):
            result = build(req["kind"], req["params"], float(req["mesh_size"]),
                           int(req["order"]), tuple(float(c) for c in req["cuts"]), refine)
        write_mesh(Path(MESH))
        return {"result": {k: getattr(result, k) for k in result.__dataclass_fields__}}
    if op == "parameters":
        from .parameters import parameters_here

        return {"parameters": [q.as_dict() for q in parameters_here(path, req["values"])]}
    raise ValueError(f"unknown request {op!r}")


def _child(argv: list[str]) -> None:
    parent = os.getppid()
    req = json.loads(argv[0])
    scratch = req["scratch"]
    confined = bool(req["confine"]) and sys.platform.startswith("linux") and os.geteuid() == 0
    network = filesystem = user = False
    if confined:
        network, filesystem = _isolate(scratch)
    os.chdir(scratch)
    timeout_s, memory, file_bytes = req["limits"]
    # everything the request needs is loaded before the user change (the modules may be
    # where nobody cannot read)
    import numpy  # noqa: F401

    import fxcb.budget  # noqa: F401

    from . import fromfile, inspect, parameters, refine, select  # noqa: F401

    parameters._IN_CHILD = True
    refine.IN_CHILD[0] = True
    from .common import ensure_session

    ensure_session()
    if confined:
        user = _drop_user()
    _set_limits(float(timeout_s), int(memory), int(file_bytes), confined)
    if sys.platform.startswith("linux"):
        # killed when fxcb dies without killing it (SIGKILL): PR_SET_PDEATHSIG, set after
        # the user change, which clears it
        _libc().prctl(1, int(signal.SIGKILL), 0, 0, 0)
        if os.getppid() != parent:
            os._exit(1)
    try:
        result = serve(req)
    except (ValueError, FileNotFoundError) as exc:
        result = {"error": str(exc)}
    if refine.WARNINGS:
        result["warnings"] = list(refine.WARNINGS)
    result["confinement"] = {"network": network, "filesystem": filesystem, "user": user}
    tmp = Path(RESULT + ".tmp")
    tmp.write_text(json.dumps(result))
    os.replace(tmp, RESULT)
    sys.stdout.flush()
    os._exit(0)


if __name__ == "__main__":
    _child(sys.argv[1:])
