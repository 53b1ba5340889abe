"""The ``fxcb`` command line: a thin layer of typed arguments over the library.

Exit statuses: 0 success; 2 bad input (one line on stderr naming the key or file,
including a full disk or a file that cannot be read); 3 a failed numerical stage (an
eigen check, a non-finite result, a library failure; the line names the stage); 128 + N
for signal N (SIGINT 130, SIGHUP 129, SIGTERM 143), after removing temporaries and
saying what was written.  ``--debug`` shows the traceback instead.
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any

from fxcb import __version__
from fxcb.cli import (
    campbell,
    export,
    fatigue,
    inspect,
    mechanism,
    paper,
    reduce,
    simulate,
    static,
    study,
    sweep,
)


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (``fxcb: error: …``, exit 2), as
    every other input error, not a usage block.
    """

    def error(self, message: str) -> Any:   # noqa: D102 - argparse's hook
        name = self.prog.removeprefix("fxcb").strip()
        where = f"{name}: " if name else ""
        print(f"fxcb: error: {where}{message} (--help for usage)", file=sys.stderr, flush=True)
        raise SystemExit(2)


class _MemoryAction(argparse.Action):
    """``--memory-gb``: sets ``FXCB_MEMORY_GB`` as soon as it is parsed (before the
    sub-command's arguments, some of which are checked against it).
    """

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        import os

        from fxcb.budget import ENV

        os.environ[ENV] = repr(values)
        setattr(namespace, self.dest, values)


def build_parser() -> argparse.ArgumentParser:
    """The ``fxcb`` argument parser with every sub-command."""
    parser = _Parser(
        prog="fxcb",
        description=(
            "Craig-Bampton reduced flexible-body models with reference conditions "
            "(Wang, Niu & Feng 2023), generated with gmsh, DOLFINx and PETSc/SLEPc."
        ),
    )
    parser.add_argument("--version", action="version", version=f"fxcb {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    parser.add_argument("--memory-gb", type=float, default=None, metavar="GB",
                        action=_MemoryAction,
                        help="the memory a run may use, for the size guards (default: the "
                             "machine's physical memory, or $FXCB_MEMORY_GB)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    reduce.add_parsers(sub)
    sweep.add_parser(sub)
    study.add_parser(sub)
    paper.add_parser(sub)
    simulate.add_parser(sub)
    export.add_parser(sub)
    inspect.add_parser(sub)
    campbell.add_parser(sub)
    fatigue.add_parser(sub)
    static.add_parser(sub)
    mechanism.add_parser(sub)
    return parser


def _quiet_logging() -> None:
    """The FFCx JIT logs each compilation at INFO on the root logger; keep it quiet."""
    import logging

    logging.basicConfig(level=logging.WARNING)
    logging.getLogger().setLevel(logging.WARNING)
    # setuptools re-configures the root logger to INFO at each JIT build, so a level
    # is not enough: drop INFO and below at the source.
    logging.disable(logging.INFO)


class Interrupted(KeyboardInterrupt):
    """SIGTERM or SIGHUP, handled like Ctrl-C (SIGINT): temporaries removed, what was
    written reported, exit status 128 + the signal number.
    """

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _on_signal(signum: int, _frame: object) -> None:
    raise Interrupted(signum)


def _install_signal_handlers() -> None:
    import os
    import signal

    # PETSc installs its own handlers (SIGHUP, SIGTERM, …) at initialisation, which
    # print a crash banner and MPI_Abort: keep fxcb's
    opts = os.environ.get("PETSC_OPTIONS", "")
    if "-no_signal_handler" not in opts:
        os.environ["PETSC_OPTIONS"] = (opts + " -no_signal_handler").strip()

    for name in ("SIGTERM", "SIGHUP"):
        sig = getattr(signal, name, None)
        if sig is not None:
            try:
                signal.signal(sig, _on_signal)
            except (ValueError, OSError):  # not the main thread
                pass


def _input_file(args: argparse.Namespace) -> str:
    for key in ("spec", "scene", "model", "file"):
        value = getattr(args, key, None)
        if value is not None:
            return str(value)
    return "the input"


_GMSH_STAGES = ("mesh", "geometry", "model")


def _classify(exc: BaseException, args: argparse.Namespace) -> tuple[int, str]:
    """(exit status, one-line message) for an exception that reached main()."""
    from fxcb.errors import NumericalFailure, current_stage
    from fxcb.reduce.verify import EigenCheckError

    stage = current_stage()
    where = f" during {stage}" if stage else ""
    text = " ".join(str(exc).split()) or type(exc).__name__
    if len(text) > 400:
        text = text[:400] + " …"
    if isinstance(exc, EigenCheckError):
        return 3, (f"eigen check failed: {text} (--allow-unverified to record it and "
                   "continue)")
    if isinstance(exc, NumericalFailure):
        return 3, text
    if isinstance(exc, UnicodeError):
        return 2, f"{_input_file(args)}: not UTF-8 text ({text})"
    if isinstance(exc, RecursionError):
        return 2, f"{_input_file(args)}: nested too deeply to read (RecursionError{where})"
    if isinstance(exc, MemoryError):
        return 2, (f"out of memory{where} (MemoryError): the problem is too large for this "
                   "machine; reduce its size (mesh.size, time.step, sweep points)")
    if isinstance(exc, (ValueError, OSError, KeyError)):
        if isinstance(exc, KeyError) and exc.args:
            text = str(exc.args[0])
        return 2, text
    name = f"{type(exc).__module__}.{type(exc).__name__}".replace("builtins.", "")
    if type(exc) is Exception and (stage is None or stage in _GMSH_STAGES):
        # gmsh (and OpenCASCADE through it) raises plain Exception on bad geometry
        return 2, f"geometry: gmsh could not build or mesh the body: {text}"
    return 3, f"{stage or 'run'} failed: {name}: {text}"


def _ranks() -> int:
    import os

    for key in ("OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE", "MPI_LOCALNRANKS"):
        try:
            return int(os.environ.get(key, "1"))
        except ValueError:
            continue
    return 1


_ERR_COMM = None


def _setup_mpi() -> None:
    """Under mpirun, a communicator reserved for agreeing on errors (see :func:`_fail`)."""
    global _ERR_COMM
    if _ranks() > 1:
        from mpi4py import MPI

        if MPI.COMM_WORLD.size > 1:
            _ERR_COMM = MPI.COMM_WORLD.Dup()


def _all_ranks_failed(timeout_s: float = 5.0) -> bool:
    """True when every rank reached the error handler within ``timeout_s`` (a
    non-blocking barrier on the reserved communicator).
    """
    import time

    assert _ERR_COMM is not None
    req = _ERR_COMM.Ibarrier()
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        if req.Test():
            return True
        time.sleep(0.01)
    return False


def _fail(code: int, message: str) -> int:
    """Print ``message`` once and return ``code``.

    Serial: print it.  Under MPI: when every rank failed (the same input error seen
    by all), rank 0 prints and all exit normally; when only some failed, the others
    wait in a collective call, so the rank that saw it prints and ends the job
    (MPI_Abort).
    """
    from fxcb.modelio.files import WRITTEN

    line = f"fxcb: error: {message}"
    if WRITTEN:   # say truthfully what was completed before the failure
        line += f" (already written: {', '.join(WRITTEN)})"
    if _ERR_COMM is None:
        print(line, file=sys.stderr, flush=True)
        return code
    if _all_ranks_failed():
        if _ERR_COMM.rank == 0:
            print(line, file=sys.stderr, flush=True)
        return code
    print(line, file=sys.stderr, flush=True)
    from mpi4py import MPI

    MPI.COMM_WORLD.Abort(code)
    return code


def _interrupted(exc: KeyboardInterrupt) -> int:
    import signal

    from fxcb.modelio.files import WRITTEN

    signum = getattr(exc, "signum", signal.SIGINT)
    name = signal.Signals(signum).name
    done = ("nothing was written" if not WRITTEN
            else "wrote " + ", ".join(WRITTEN) + "; nothing else was written")
    print(f"fxcb: interrupted ({name}); {done}", file=sys.stderr, flush=True)
    return 128 + int(signum)


def _reader_gone() -> int:
    """Standard output's reader closed the pipe (``fxcb inspect … | head``): no error
    line, the status of a process ended by SIGPIPE (128 + 13), and the interpreter's
    final flush of stdout sent to /dev/null so that it cannot fail again.
    """
    import os

    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    return 128 + 13


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``fxcb`` with ``argv``; the exit code (see README "Exit statuses")."""
    from fxcb.modelio.files import WRITTEN

    WRITTEN.clear()        # the files of this run only (main may run many times in a process)
    _install_signal_handlers()
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
    except KeyboardInterrupt as exc:
        return _interrupted(exc)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    _quiet_logging()
    import warnings

    # numpy's overflow/invalid-value warnings: every result is checked for finiteness
    # instead (a non-finite one is exit 3 naming the stage), so they would only add lines
    warnings.filterwarnings(
        "ignore", message=r"(overflow|invalid value|divide by zero|underflow) encountered",
        category=RuntimeWarning)
    try:
        from fxcb.budget import check_environment

        check_environment()
        _setup_mpi()
        return int(args.func(args))
    except KeyboardInterrupt as exc:
        return _interrupted(exc)
    except BrokenPipeError:
        return _reader_gone()
    except SystemExit:
        raise
    except BaseException as exc:  # every library error becomes one line and a status
        if args.debug:
            raise
        try:
            code, message = _classify(exc, args)
        except BaseException as inner:  # pragma: no cover - must not fail
            code, message = 3, f"{type(exc).__name__} (and {type(inner).__name__} in the handler)"
        return _fail(code, message)


if __name__ == "__main__":
    sys.exit(main())
