"""The shared reader of fxcb's TOML inputs (component specs, scene files, sweeps).

One error type, :class:`SpecError` (a ``ValueError``), and one message format,
``<key>: <message> [<file>]`` (without the bracket when the data did not come from a
file; ``<file>: <message>`` when the file itself is the problem).  Unknown keys and
unknown choices get the nearest valid word (``did you mean 'x'?``) or the list of
valid ones.  Dependency-free: the standard library only.
"""
from __future__ import annotations

import datetime as _dt
import difflib
import math
import re
import tomllib
from collections.abc import Iterable, Mapping, Sequence
from decimal import Decimal, Overflow, localcontext
from pathlib import Path
from typing import Any


class SpecError(ValueError):
    """Bad input: the message names the key (``key: detail [file]``), or the file when
    the file itself is the problem (``key`` is None).

    Attributes:
        key: the dotted key path, or None.
        source: the file (or a ``<...>`` placeholder when not from a file).
    """

    def __init__(self, message: str, key: str | None = None,
                 source: str | None = None) -> None:
        super().__init__(message)
        self.key = key
        self.source = source


def is_file(source: str | None) -> bool:
    """Whether ``source`` names a file (not a ``<...>`` placeholder)."""
    return source is not None and source != "" and not (
        source.startswith("<") and source.endswith(">"))


def error(key: str, detail: str, source: str | None = None) -> SpecError:
    """The :class:`SpecError` ``key: detail [source]``."""
    suffix = f" [{source}]" if is_file(source) else ""
    return SpecError(f"{key}: {detail}{suffix}", key=key, source=source)


def suggest(word: str, choices: Iterable[str], list_all: bool = True) -> str:
    """' (did you mean 'x'?)' for the nearest choice (case-insensitive), else the list
    of valid choices (or '' with ``list_all`` false).
    """
    choices = list(choices)
    lower: dict[str, str] = {}
    for c in choices:
        lower.setdefault(c.lower(), c)
    match = difflib.get_close_matches(str(word).lower(), list(lower), n=1, cutoff=0.6)
    if match:
        return f" (did you mean {lower[match[0]]!r}?)"
    if list_all and choices:
        return f" (valid: {', '.join(choices)})"
    return ""


def type_name(v: Any) -> str:
    """The TOML type name of a value ('integer', 'table', ...)."""
    if isinstance(v, bool):
        return "boolean"
    if isinstance(v, int):
        return "integer"
    if isinstance(v, float):
        return "float"
    if isinstance(v, str):
        return "string"
    if isinstance(v, Mapping):
        return "table"
    if isinstance(v, (list, tuple)):
        return "array"
    if isinstance(v, (_dt.date, _dt.time)):
        return "datetime"
    return type(v).__name__


def show(v: Any) -> str:
    """Short description of a bad value for messages ('integer 3', 'table')."""
    if isinstance(v, (Mapping, list, tuple)):
        return type_name(v)
    text = repr(v)
    if len(text) > 40:
        text = text[:37] + "..."
    return f"{type_name(v)} {text}"


MAX_TEXT_BYTES = 16 * 2**20
"""Largest spec or scene file read (16 MiB; the shipped ones are a few kB)."""


def read_toml(path: str | Path, what: str = "spec") -> dict[str, Any]:
    """The parsed TOML file ``path``.

    Only a regular file of at most :data:`MAX_TEXT_BYTES` is read (not ``/dev/zero``,
    a FIFO or a directory); nesting too deep for the parser is refused like bad TOML.

    Raises:
        SpecError: naming the file when it is missing, unreadable, not a regular file,
            too large, not UTF-8 or not valid TOML (with tomllib's line and column).
    """
    import os
    import stat

    p = Path(path)
    try:
        st = os.stat(p)
    except OSError as exc:
        raise SpecError(f"{p}: cannot read {what} file ({exc.strerror or exc})",
                        source=str(p)) from None
    if not stat.S_ISREG(st.st_mode):
        raise SpecError(f"{p}: not a regular file; give a {what} file", source=str(p))
    if st.st_size > MAX_TEXT_BYTES:
        raise SpecError(f"{p}: {st.st_size} bytes is too large for a {what} file "
                        f"(at most {MAX_TEXT_BYTES})", source=str(p))
    try:
        with open(p, "rb") as fh:
            raw = fh.read(MAX_TEXT_BYTES + 1)
    except OSError as exc:
        raise SpecError(f"{p}: cannot read {what} file ({exc.strerror or exc})",
                        source=str(p)) from None
    if len(raw) > MAX_TEXT_BYTES:
        raise SpecError(f"{p}: too large for a {what} file (at most {MAX_TEXT_BYTES} "
                        "bytes)", source=str(p))
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SpecError(f"{p}: not UTF-8 text ({exc.reason} at byte {exc.start})",
                        source=str(p)) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{p}: malformed TOML: {exc}", source=str(p)) from None
    except RecursionError:
        raise SpecError(f"{p}: malformed TOML: nested too deeply", source=str(p)) from None


def _finite_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


_PI = Decimal("3.14159265358979323846264338327950288")

#: Every unit a value of fxcb's TOML inputs may be written in ("<number> <unit>"), by
#: dimension: unit → factor to the SI unit (m, Pa, kg/m³, s, rad/s, Hz, 1/s, N, N m,
#: m/s²), as exact decimals (π to 36 digits for rpm and deg/s).  A component spec reads
#: the :data:`SPEC_DIMENSIONS` (into its unit system, :mod:`fxcb.spec.values`), a scene
#: the :data:`SI_UNITS` (into SI, :func:`si_value`).
UNITS: dict[str, dict[str, Decimal]] = {
    "length": {"m": Decimal(1), "cm": Decimal("1e-2"), "mm": Decimal("1e-3"),
               "um": Decimal("1e-6")},
    "pressure": {"Pa": Decimal(1), "kPa": Decimal("1e3"), "MPa": Decimal("1e6"),
                 "GPa": Decimal("1e9"), "N/mm^2": Decimal("1e6")},
    "density": {"kg/m^3": Decimal(1), "g/cm^3": Decimal("1e3"), "t/mm^3": Decimal("1e12")},
    "time": {"s": Decimal(1), "ms": Decimal("1e-3"), "us": Decimal("1e-6"),
             "min": Decimal(60)},
    "rate": {"rad/s": Decimal(1), "rpm": _PI / 30, "deg/s": _PI / 180},
    "frequency": {"Hz": Decimal(1), "kHz": Decimal("1e3")},
    "inverse time": {"1/s": Decimal(1), "1/ms": Decimal("1e3")},
    "force": {"N": Decimal(1), "kN": Decimal("1e3"), "mN": Decimal("1e-3")},
    "moment": {"N m": Decimal(1), "N*m": Decimal(1), "Nm": Decimal(1),
               "kN m": Decimal("1e3"), "N mm": Decimal("1e-3")},
    "acceleration": {"m/s^2": Decimal(1), "mm/s^2": Decimal("1e-3"),
                     "g": Decimal("9.80665")},
}

#: The dimensions of a component spec's values (material and lengths; every factor a
#: power of ten, so that a spec's conversion is exact: :mod:`fxcb.spec.values`).
SPEC_DIMENSIONS: tuple[str, ...] = ("length", "pressure", "density")

#: The units a scene value may be written in, by dimension (those of :data:`UNITS`
#: but the material's).
SI_UNITS: dict[str, dict[str, Decimal]] = {
    d: u for d, u in UNITS.items() if d not in ("pressure", "density")}
_QUANTITY = re.compile(r"\s*([+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)\s*(.*?)\s*")


def unit_value(text: str, dimension: str, exponent: int = 0,
               units: Mapping[str, Mapping[str, Decimal]] | None = None,
               plain: str = "in SI") -> float:
    """The value of the string ``"<number> <unit>"`` of ``dimension``, in the unit
    10^``exponent`` × the SI unit (0: SI; −3: mm for a length): the one conversion of
    fxcb's inputs, for specs (:class:`fxcb.spec.values.ValueReader`, their unit system)
    and scenes (:func:`si_value`, SI).

    number × factor_unit / 10^exponent is formed in decimal arithmetic (28 digits) and
    rounded once to a float: ``"2 ms"`` is exactly the float 0.002, ``"600 rpm"`` the
    float nearest to 20π, ``"3 mm"`` in mm-t-s exactly 3.0.

    Args:
        text: the string.
        dimension: a key of ``units``.
        exponent: the power of ten of the target unit in SI.
        units: the accepted units by dimension (default :data:`UNITS`).
        plain: how a plain number is read, for the message ("in SI", "in the spec's
            unit system").

    Raises:
        ValueError: "wrong units: …" (without the key) for a string that is not a
            number with a unit of ``dimension``.
    """
    table = UNITS if units is None else units
    valid_units = table[dimension]
    valid = ", ".join(valid_units)

    def a(word: str) -> str:
        return f"{'an' if word[0] in 'aeiou' else 'a'} {word}"

    m = _QUANTITY.fullmatch(text)
    if m is None:
        raise ValueError(f"expected a number or {a(dimension)} string such as "
                         f"'1 {next(iter(valid_units))}' (units: {valid}), got {text!r}")
    number, unit = m.group(1), " ".join(m.group(2).split())
    if not unit:
        raise ValueError(f"wrong units: no unit in {text!r} (write a plain number {plain}, "
                         f"or {a(dimension)} unit: {valid})")
    if unit not in valid_units:
        other = [d for d, us in table.items() if unit in us]
        what = (f"{unit!r} is {a(other[0])} unit" if other
                else f"unknown unit {unit!r} in {text!r}")
        raise ValueError(f"wrong units: {what}, expected {a(dimension)} unit ({valid})"
                         + suggest(unit, valid_units, list_all=False))
    with localcontext() as ctx:
        ctx.prec = 28
        ctx.traps[Overflow] = False          # "1e999999 s": Infinity, refused as such
        return float(Decimal(number) * valid_units[unit] / Decimal(10) ** exponent)


def si_value(v: Any, dimension: str) -> Any:
    """``v`` unchanged unless it is a string "<number> <unit>" of ``dimension``
    (:data:`SI_UNITS`), then the number in SI (:func:`unit_value`).

    Raises:
        ValueError: "wrong units: …" (without the key) for a string that is not a
            number with a unit of ``dimension``.
    """
    if not isinstance(v, str):
        return v
    return unit_value(v, dimension, 0, SI_UNITS)


class Table:
    """Typed getters on one TOML table; every message names the full key path.

    Each getter records the key as used; :meth:`finish` rejects the keys nobody asked
    for, with a suggestion among the keys asked for and the ``known`` ones.  Numbers
    and vectors given a ``unit`` dimension also accept SI unit strings
    (:func:`si_value`).
    """

    def __init__(self, data: Any, path: str, source: str | None) -> None:
        if not isinstance(data, Mapping):
            raise error(path or "<top>", f"expected a table, got {show(data)}", source)
        self.data, self.path, self.source = data, path, source
        self.used: set[str] = set()

    def key(self, k: str) -> str:
        """The full dotted path of key ``k`` of this table."""
        return f"{self.path}.{k}" if self.path else k

    def fail(self, k: str, msg: str) -> SpecError:
        """The error ``<path>.k: msg [file]``."""
        return error(self.key(k), msg, self.source)

    def has(self, k: str) -> bool:
        """Whether ``k`` is given."""
        return k in self.data

    def raw(self, k: str, default: Any = None) -> Any:
        """The value of ``k`` unchecked (``default`` when absent)."""
        self.used.add(k)
        return self.data.get(k, default)

    def string(self, k: str, default: str | None = None,
               choices: Sequence[str] = ()) -> Any:
        """A string, one of ``choices`` when given (None when absent, no default)."""
        v = self.raw(k, default)
        if v is None:
            return None
        if not isinstance(v, str):
            raise self.fail(k, f"expected a string, got {show(v)}")
        if choices and v not in choices:
            raise self.fail(k, f"{v!r} is not one of {', '.join(choices)}"
                            + suggest(v, choices, list_all=False))
        return v

    def number(self, k: str, default: float | None = None, positive: bool = False,
               nonnegative: bool = False, unit: str | None = None) -> Any:
        """A finite number as float (None when absent, no default); with ``unit`` also
        a unit string of that dimension, converted to SI.
        """
        v = self.raw(k, default)
        if v is None:
            return None
        if unit is not None:
            try:
                v = si_value(v, unit)
            except ValueError as exc:
                raise self.fail(k, str(exc)) from None
        if not _finite_number(v):
            raise self.fail(k, f"expected a finite number, got {v!r}")
        if positive and v <= 0:
            raise self.fail(k, f"must be positive, got {v!r}")
        if nonnegative and v < 0:
            raise self.fail(k, f"must not be negative, got {v!r}")
        return float(v)

    def integer(self, k: str, default: int | None = None, minimum: int = 0) -> Any:
        """An integer ≥ ``minimum`` (None when absent, no default)."""
        v = self.raw(k, default)
        if v is None:
            return None
        if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
            raise self.fail(k, f"expected an integer ≥ {minimum}, got {v!r}")
        return int(v)

    def boolean(self, k: str, default: bool | None = None) -> Any:
        """A boolean (None when absent, no default)."""
        v = self.raw(k, default)
        if v is None:
            return None
        if not isinstance(v, bool):
            raise self.fail(k, f"expected a boolean (true/false), got {show(v)}")
        return v

    def vector(self, k: str, sizes: tuple[int, ...] = (2, 3), default: Any = None,
               unit: str | tuple[str, ...] | None = None) -> Any:
        """A list of finite numbers of one of the ``sizes`` as a tuple of floats; with
        ``unit`` (one dimension for all, or one per element) each may be a unit string
        of its dimension, converted to SI.
        """
        v = self.raw(k, default)
        if v is None:
            return None
        if unit is not None and isinstance(v, list):
            dims = unit if isinstance(unit, tuple) else (unit,) * len(v)
            if len(dims) == len(v):
                try:
                    v = [si_value(x, d) for x, d in zip(v, dims, strict=True)]
                except ValueError as exc:
                    raise self.fail(k, str(exc)) from None
        if not isinstance(v, list) or len(v) not in sizes or not all(map(_finite_number, v)):
            want = " or ".join(str(s) for s in sizes)
            raise self.fail(k, f"expected a list of {want} finite numbers, got {v!r}")
        return tuple(float(x) for x in v)

    def pairs(self, k: str, units: tuple[str | None, str | None] = (None, None)
              ) -> tuple[tuple[float, float], ...]:
        """At least two [t, value] pairs with strictly increasing t; with ``units``
        (the dimension of each column, None for a plain number) an entry may be a unit
        string of that dimension, converted to SI (:func:`si_value`).
        """
        v = self.raw(k)
        ok = isinstance(v, list) and len(v) >= 2 and all(
            isinstance(p, list) and len(p) == 2 for p in v)
        if ok:
            v = [list(p) for p in v]
            for i, p in enumerate(v):
                for c, dim in enumerate(units):
                    if dim is not None:
                        try:
                            p[c] = si_value(p[c], dim)
                        except ValueError as exc:
                            raise self.fail(f"{k}[{i}][{c}]", str(exc)) from None
            ok = all(all(map(_finite_number, p)) for p in v)
        if not ok:
            raise self.fail(k, f"expected a list of at least two [t, value] pairs, got "
                               f"{self.raw(k)!r}")
        pts = tuple((float(a), float(b)) for a, b in v)
        if any(b[0] <= a[0] for a, b in zip(pts, pts[1:], strict=False)):
            raise self.fail(k, "the times must increase strictly")
        return pts

    def table(self, k: str) -> Table:
        """The sub-table ``k`` (empty when absent)."""
        self.used.add(k)
        return Table(self.data.get(k, {}), self.key(k), self.source)

    def finish(self, known: Sequence[str] = ()) -> None:
        """Reject any key that no getter asked for, naming it with a suggestion among
        the keys used and ``known`` (every key of the table, where it depends on
        others).
        """
        extra = sorted(set(self.data) - self.used)
        if extra:
            raise self.fail(extra[0], "unknown key" + suggest(
                extra[0], sorted(self.used | set(known))))
