"""Shared helpers of the adversarial suite.

:func:`check_failure` states the promise every bad input must keep (README, "Exit
statuses"): the expected exit status, exactly one ``fxcb: error:`` line on stderr naming
the key or file (``[fxcb …]`` progress lines and ``fxcb: note:`` lines aside), no
traceback, no new or changed file in the output directory and no temporary file left.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import re
import subprocess
import sys
import tomllib
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from paths import ROOT

EXAMPLES = ROOT / "examples"
TIMEOUT_S = 120

_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(k: str) -> str:
    return k if _BARE.match(k) else json.dumps(k)


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {v!r} as TOML")


def dump_toml(data: dict, prefix: tuple[str, ...] = ()) -> str:
    """Nested dicts → TOML (plain keys, then one [table] per sub-dict)."""
    lines = [f"{_key(k)} = {_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for k, v in data.items():
        if isinstance(v, dict):
            path = prefix + (k,)
            lines += ["", "[" + ".".join(_key(p) for p in path) + "]"]
            body = dump_toml(v, path)
            if body:
                lines.append(body)
    return "\n".join(lines).strip("\n") + ("\n" if not prefix else "")


def example(name: str, **coarse: Any) -> dict:
    """A shipped example as a dict, with ``mesh__size=…`` style overrides."""
    data = tomllib.loads((EXAMPLES / name).read_text())
    for dotted, value in coarse.items():
        path = dotted.split("__")
        d = data
        for p in path[:-1]:
            d = d.setdefault(p, {})
        d[path[-1]] = value
    return data


def base_rod2d() -> dict:
    """extended_rod2d, 5 mm P1 (well under a second to reduce)."""
    return example("extended_rod2d.toml", mesh__size=5e-3, mesh__order=1)


def env() -> dict[str, str]:
    e = dict(os.environ)
    e.setdefault("OPENBLAS_NUM_THREADS", "1")
    e["PYTHONPATH"] = str(ROOT) + os.pathsep + e.get("PYTHONPATH", "")
    return e


def run_fxcb(args: Sequence[str | Path], cwd: Path, timeout: float = TIMEOUT_S,
             extra_env: dict[str, str] | None = None, **kw: Any) -> subprocess.CompletedProcess:
    e = env()
    e.update(extra_env or {})
    return subprocess.run([sys.executable, "-m", "fxcb", *map(str, args)], cwd=cwd, env=e,
                          capture_output=True, text=True, timeout=timeout, **kw)


def snapshot(*dirs: Path) -> dict[str, str]:
    """sha256 of every file under ``dirs`` (the state a failed run must leave alone)."""
    out = {}
    for d in dirs:
        if not d.exists():
            continue
        for p in sorted(d.rglob("*")):
            if p.is_file():
                out[str(p)] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


TEMP = re.compile(r"^\..+\.[A-Za-z0-9_]{8}\.[A-Za-z0-9]+$|^\..+\.[A-Za-z0-9_]{8}$"
                  r"|^\.fxcb-set\.")


def temporaries(*dirs: Path) -> list[str]:
    """Temporary files of fxcb's atomic writes (``.<name>.fxcb.XXXXXXXX<suffix>``) and
    set journals (``.fxcb-set.*``)."""
    found = []
    for d in dirs:
        if d.exists():
            found += [str(p) for p in d.rglob(".*") if p.is_file() and TEMP.match(p.name)]
    return found


def error_lines(stderr: str) -> list[str]:
    """stderr without progress (``[fxcb …]``), note and warning lines."""
    return [ln for ln in stderr.splitlines()
            if ln.strip() and not ln.startswith(("[fxcb", "fxcb: note:", "fxcb: warning:"))]


def error_line(stderr: str, late: bool = True) -> str:
    """The one error line of a failed run's stderr, asserting the shape of stderr: no
    traceback, exactly one line besides progress (``[fxcb …]``), notes and warnings,
    that line last, in the ``fxcb: error: `` form; ``late`` False: no progress line
    either (the problem is found before meshing).
    """
    assert "Traceback" not in stderr, stderr[-3000:]
    lines = [ln for ln in stderr.splitlines()        # warnings and notes are not errors
             if ln.strip() and not ln.startswith(("fxcb: warning:", "fxcb: note:"))]
    assert lines, "nothing on stderr"
    other = error_lines(stderr)
    assert len(other) == 1, f"expected one error line, got {len(other)}:\n{stderr[-3000:]}"
    assert lines[-1] == other[0], f"the error line is not the last line:\n{stderr[-3000:]}"
    if not late:
        assert len(lines) == 1, f"expected to fail before meshing:\n{stderr[-3000:]}"
    assert other[0].startswith("fxcb: error: "), other[0]
    return other[0]


def check_failure(r: subprocess.CompletedProcess, expect: Iterable[Any], code: int = 2,
                  watched: Sequence[Path] = (), before: dict[str, str] | None = None) -> str:
    """Assert the bad-input promise on a finished run; return its error line.

    Args:
        expect: substrings the error line must contain; a tuple item means any of them.
        code: the exit status (2 bad input, 3 a failed numerical stage).
        watched: directories where nothing may appear, change or be left behind.
        before: :func:`snapshot` of ``watched`` taken before the run.
    """
    assert "Traceback" not in r.stderr, r.stderr[-3000:]
    assert r.returncode == code, f"exit status {r.returncode} (expected {code})\n{r.stderr[-3000:]}"
    line = error_line(r.stderr)
    for e in expect:
        options = e if isinstance(e, tuple) else (e,)
        assert any(o in line for o in options), f"{options} not in {line!r}"
    if watched:
        assert not temporaries(*watched), temporaries(*watched)
        if before is not None:
            after = snapshot(*watched)
            assert after == before, (sorted(set(after) ^ set(before)),
                                     [k for k in after if k in before and after[k] != before[k]])
    return line
