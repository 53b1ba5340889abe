"""Named parameters of a ``.geo`` file: gmsh's ``DefineConstant``.

A parametric ``.geo`` declares its parameters as ONELAB numbers, e.g.::

    DefineConstant[ shank_width = {0.014, Min 0.008, Max 0.03,
                                   Name "Parameters/shank_width"} ];

gmsh 4.8's Python API has no ``gmsh.parser`` (``-setnumber`` exists only on the
command line and at ``initialize``); the equivalent is ``gmsh.onelab.setNumber(name,
[value])`` *before* the file is merged: ``DefineConstant`` then takes the ONELAB value
instead of its default.  ONELAB values outlive ``gmsh.clear()``, so every use here is
bracketed by ``gmsh.onelab.clear()`` (:func:`onelab_values`): a value set for one build
never leaks into the next.

A parameter is addressed by its ONELAB name ("Parameters/shank_width") or by the last
component of that name ("shank_width") when that is unique.
"""
from __future__ import annotations

import json
import math
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from fxcb.tomlread import suggest

_IN_CHILD = False
"""True in the gmsh child process (:mod:`geometry.confine`): the file is read here."""

_UNBOUNDED = 1e199
"""ONELAB stores an absent Min/Max as ∓1e200."""


@dataclass(frozen=True)
class GeoParameter:
    """One ``DefineConstant`` number of a ``.geo``.

    Attributes:
        name: Its ONELAB name, e.g. "Parameters/shank_width".
        key: The last component of ``name`` ("shank_width").
        default: The value the file gives it (in the file's units; fxcb reads metres).
        minimum, maximum: Its ``Min``/``Max`` attributes, None if absent.
        choices: Its ``Choices`` values, empty if none.
    """

    name: str
    key: str
    default: float
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple[float, ...] = ()

    def check(self, value: float, key: str) -> float:
        """``value`` as float if it is finite, within [minimum, maximum] and one of the
        choices (if any); ValueError naming ``key`` otherwise.
        """
        if isinstance(value, bool):
            raise ValueError(f"{key} must be a number, got {value!r}")
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{key} must be a number, got {value!r}") from None
        if not math.isfinite(v):
            raise ValueError(f"{key} must be finite, got {value!r}")
        if self.minimum is not None and v < self.minimum:
            raise ValueError(f"{key} = {v:g} is below the file's Min {self.minimum:g}")
        if self.maximum is not None and v > self.maximum:
            raise ValueError(f"{key} = {v:g} is above the file's Max {self.maximum:g}")
        if self.choices and v not in self.choices:
            raise ValueError(f"{key} = {v:g} is not one of the file's Choices "
                             f"{', '.join(f'{c:g}' for c in self.choices)}")
        return v

    def as_dict(self) -> dict[str, object]:
        """The record as plain JSON types."""
        return {"name": self.name, "key": self.key, "default": self.default,
                "min": self.minimum, "max": self.maximum, "choices": list(self.choices)}


def list_parameters(path: str | Path, trust: bool = False) -> tuple[GeoParameter, ...]:
    """The ``DefineConstant`` numbers of a ``.geo`` with their defaults, sorted by name.

    The file (after :func:`geometry.filecheck.check_geo`) is read by gmsh in a confined
    child process (:mod:`geometry.confine`) with no ONELAB values set; ONELAB's own
    entries ("Gmsh/…", "ONELAB/…") are left out.

    Args:
        path: The ``.geo``.
        trust: The spec's ``geometry.trust_geo_code``.

    Raises:
        FileNotFoundError, ValueError: naming the file.
    """
    return _in_child(_geo_path(path), {}, trust)


def _in_child(p: Path, values: Mapping[str, float], trust: bool) -> tuple[GeoParameter, ...]:
    from .confine import run
    from .filecheck import check_geo

    check_geo(p, trust=trust)
    result, _ = run("parameters", p, trust, values=dict(values))
    try:
        return tuple(GeoParameter(
            name=str(q["name"]), key=str(q["key"]), default=float(q["default"]),
            minimum=None if q["min"] is None else float(q["min"]),
            maximum=None if q["max"] is None else float(q["max"]),
            choices=tuple(float(c) for c in q["choices"])) for q in result["parameters"])
    except (KeyError, TypeError, ValueError):
        raise ValueError(f"{p}: the gmsh process handed back unreadable parameters") from None


def parameters_here(p: Path, values: Mapping[str, float]) -> tuple[GeoParameter, ...]:
    """The parameters of ``p`` read in this process with ``values`` set (the child's
    part of :func:`list_parameters` and :func:`set_parameters`).
    """
    _merge(p, values)
    try:
        return read_onelab()
    finally:
        _clear_onelab()


def resolve(path: str | Path, values: Mapping[str, float],
            prefix: str = "geometry.parameters", trust: bool = False) -> dict[str, float]:
    """Map user keys (full or short names) to ONELAB names and validated values.

    Args:
        path: The ``.geo``.
        values: key -> value, keys as accepted by the module docstring.
        prefix: Spec key prefix for messages (``f"{prefix}.{key}"``).
        trust: The spec's ``geometry.trust_geo_code``.

    Raises:
        ValueError: an unknown or ambiguous key (the message lists the parameters), or
            a value outside the file's Min/Max/Choices.
    """
    params = list_parameters(path, trust) if not _IN_CHILD else parameters_here(
        _geo_path(path), {})
    out: dict[str, float] = {}
    for key, value in values.items():
        matches = [q for q in params if q.name == key] or [q for q in params if q.key == key]
        if len(matches) != 1:
            have = ", ".join(q.key for q in params) or "none"
            what = "is ambiguous" if matches else "is not a parameter of"
            hint = "" if matches else suggest(key, [q.key for q in params], list_all=False)
            raise ValueError(f"{prefix}.{key}: {what} {Path(path)} (its parameters: {have})"
                             + hint)
        out[matches[0].name] = matches[0].check(value, f"{prefix}.{key}")
    return out


def set_parameters(path: str | Path, values: Mapping[str, float],
                   trust: bool = False) -> dict[str, float]:
    """Read the ``.geo`` with parameters set (``-setnumber`` semantics), in a confined
    child process, and return every parameter's value as used.

    Args:
        path: The ``.geo``.
        values: Parameter key (full or short name) -> value [the file's units].
        trust: The spec's ``geometry.trust_geo_code``.

    Returns:
        Every parameter's value as used (ONELAB name -> value), read back from gmsh.

    Raises:
        FileNotFoundError, ValueError: naming the file or ``geometry.parameters.<key>``.
    """
    p = _geo_path(path)
    resolved = resolve(p, values, trust=trust)
    used = {q.name: q.default for q in _in_child(p, resolved, trust)}
    for name, value in resolved.items():
        if used.get(name) != value:
            raise ValueError(f"{p}: parameter {name!r} kept {used.get(name)!r} instead of "
                             f"{value!r} (is it ReadOnly?)")
    return used


@contextmanager
def onelab_values(path: Path, values: Mapping[str, float]) -> Iterator[None]:
    """ONELAB cleared, ``values`` (ONELAB name -> number) set, and cleared again on exit.

    Raises:
        ValueError: values for a file that is not a ``.geo``.
    """
    import gmsh

    if values and Path(path).suffix.lower() != ".geo":
        raise ValueError(f"{path}: parameters apply to .geo files only")
    _clear_onelab()
    try:
        for name, value in values.items():
            gmsh.onelab.setNumber(name, [float(value)])
        yield
    finally:
        _clear_onelab()


def _geo_path(path: str | Path) -> Path:
    p = Path(path).expanduser().absolute()
    if p.suffix.lower() != ".geo":
        raise ValueError(f"{p}: parameters are read from .geo files only")
    if not p.is_file():
        raise FileNotFoundError(f"{p}: no such file")
    return p


def _merge(p: Path, values: Mapping[str, float]) -> None:
    """Merge ``p`` into a fresh model with ``values`` set; ONELAB keeps the values
    afterwards (read them, then :func:`_clear_onelab`).
    """
    import gmsh

    from .common import ensure_session, run_gmsh

    ensure_session()
    gmsh.clear()
    gmsh.model.add(p.stem or "geo")
    _clear_onelab()
    for name, value in values.items():
        gmsh.onelab.setNumber(name, [float(value)])
    try:
        errors = run_gmsh(lambda: gmsh.merge(str(p)))
    except Exception as exc:
        _clear_onelab()
        raise ValueError(f"{p}: gmsh could not read the file: {exc}") from None
    if errors:
        _clear_onelab()
        raise ValueError(f"{p}: gmsh could not read the file: {errors[0]}")


def _clear_onelab() -> None:
    import gmsh

    from .common import ensure_session

    ensure_session()
    gmsh.onelab.clear()


def read_onelab() -> tuple[GeoParameter, ...]:
    """The current ONELAB numbers of the model (not gmsh's own), sorted by name."""
    import gmsh

    data = json.loads(gmsh.onelab.get() or "{}")
    out = []
    for entry in data.get("onelab", {}).get("parameters", []):
        name = str(entry.get("name", ""))
        if entry.get("type") != "number" or name.startswith(("Gmsh/", "ONELAB/")):
            continue
        values = entry.get("values") or []
        if len(values) != 1:
            continue
        lo, hi = entry.get("min"), entry.get("max")
        if _automatic_range(float(values[0]), lo, hi, entry.get("step")):
            lo = hi = None
        out.append(GeoParameter(
            name=name, key=name.rsplit("/", 1)[-1], default=float(values[0]),
            minimum=float(lo) if lo is not None and float(lo) > -_UNBOUNDED else None,
            maximum=float(hi) if hi is not None and float(hi) < _UNBOUNDED else None,
            choices=tuple(float(c) for c in entry.get("choices", []) or ())))
    return tuple(sorted(out, key=lambda q: q.name))


def _automatic_range(value: float, lo: object, hi: object, step: object) -> bool:
    """True for the slider range gmsh invents for a number without Min/Max: [v/20, 20 v]
    (or [20 v, v/20] for v < 0) with a step of 1/100 of it; that is no constraint.
    """
    if lo is None or hi is None or step is None or value == 0.0:
        return False
    a, b = sorted((value / 20.0, value * 20.0))
    lo_f, hi_f, step_f = float(lo), float(hi), float(step)  # type: ignore[arg-type]

    def close(x: float, y: float) -> bool:
        return abs(x - y) <= 1e-9 * max(abs(x), abs(y))

    return close(lo_f, a) and close(hi_f, b) and close(step_f, (b - a) / 100.0)
