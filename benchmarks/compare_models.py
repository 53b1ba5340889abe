"""Compare two fxcb model files dataset by dataset, provenance aside.

Run:  .venv/bin/python benchmarks/compare_models.py BEFORE.h5 AFTER.h5 [--rtol R]

Every group, dataset and attribute of both files is visited (h5py).  ``/provenance``
(run date, host, library versions, timings) is left out; so is any ``timings``/
``seconds`` entry of a JSON attribute, the only run-dependent part of the
verification record.  Arrays are compared element by element: with ``--rtol 0`` (the
default) they must be bit-identical (NaN equal to NaN); with ``--rtol R`` an array
passes when max |a - b| <= R * max |a|.  Prints one line per difference and a summary;
exit status 0 when the files agree, 1 when they do not, 2 on a missing or unreadable
file.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

SKIP_GROUPS = ("provenance",)
SKIP_JSON_KEYS = ("timings_s", "timings", "seconds", "elapsed_s", "wall_s")


def _strip(value: Any) -> Any:
    """A JSON value with its run-dependent keys (:data:`SKIP_JSON_KEYS`) removed."""
    if isinstance(value, dict):
        return {k: _strip(v) for k, v in value.items() if k not in SKIP_JSON_KEYS}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def _entries(f: Any) -> dict[str, Any]:
    """Path → value of every dataset (an array) and attribute (``path@name``) of ``f``,
    outside the skipped groups.
    """
    import h5py

    out: dict[str, Any] = {}

    def attrs(path: str, obj: Any) -> None:
        for name, value in obj.attrs.items():
            if isinstance(value, bytes):
                value = value.decode()
            if isinstance(value, str) and name == "json":
                value = _strip(json.loads(value))
            out[f"{path}@{name}"] = value

    def visit(name: str, obj: Any) -> None:
        if name.split("/")[0] in SKIP_GROUPS:
            return
        if isinstance(obj, h5py.Dataset):
            out[name] = obj[()]
        attrs(name, obj)

    attrs("/", f)
    f.visititems(visit)
    return out


def _differs(a: Any, b: Any, rtol: float) -> str | None:
    """None when ``a`` and ``b`` agree, else a short description of how they differ."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        if a.shape != b.shape:
            return f"shape {a.shape} != {b.shape}"
        if a.dtype.kind in "fc" or b.dtype.kind in "fc":
            if rtol == 0.0:
                return None if np.array_equal(a, b, equal_nan=True) else \
                    f"max |a - b| = {np.nanmax(np.abs(a - b)):.3e}"
            scale = float(np.nanmax(np.abs(a))) if a.size else 0.0
            gap = float(np.nanmax(np.abs(a - b))) if a.size else 0.0
            return None if gap <= rtol * scale else f"max |a - b| = {gap:.3e} (scale {scale:.3e})"
        return None if np.array_equal(a, b) else "values differ"
    return None if a == b else f"{a!r} != {b!r}"


def compare(before: Path, after: Path, rtol: float = 0.0) -> list[str]:
    """The differences between two model files (empty: they agree)."""
    import h5py

    with h5py.File(before, "r") as fa, h5py.File(after, "r") as fb:
        ea, eb = _entries(fa), _entries(fb)
    out = [f"{k}: only in {before}" for k in sorted(set(ea) - set(eb))]
    out += [f"{k}: only in {after}" for k in sorted(set(eb) - set(ea))]
    for key in sorted(set(ea) & set(eb)):
        why = _differs(ea[key], eb[key], rtol)
        if why:
            out.append(f"{key}: {why}")
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path)
    parser.add_argument("after", type=Path)
    parser.add_argument("--rtol", type=float, default=0.0,
                        help="relative tolerance per array (default 0: bit-identical)")
    args = parser.parse_args(argv)
    for p in (args.before, args.after):
        if not p.is_file():
            print(f"{p}: no such file", file=sys.stderr)
            return 2
    try:
        diffs = compare(args.before, args.after, args.rtol)
    except OSError as exc:
        print(f"cannot read the model files: {exc}", file=sys.stderr)
        return 2
    for line in diffs:
        print(line)
    print(f"{args.before} vs {args.after}: "
          + ("identical (provenance aside)" if not diffs else f"{len(diffs)} differences"))
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
