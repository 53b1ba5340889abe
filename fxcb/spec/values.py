"""The values of a spec: numbers with units, integers, flags, strings, choices, points
and output paths, read by :class:`ValueReader` with errors naming the dotted key (the
unit table and the conversion rule are in the docstring of :mod:`fxcb.spec`).
"""
from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping, Sequence
from decimal import Decimal
from typing import Any

from fxcb.tomlread import SPEC_DIMENSIONS, SpecError, error, show, suggest, unit_value
from fxcb.tomlread import UNITS as TOML_UNITS
from fxcb.vocabulary import UNITS as SYSTEM_UNIT_NAMES
from geometry.select import Query, parse_query

__all__ = ["NAME_MAX", "PATH_MAX", "SYSTEM_EXP", "UNITS", "ValueReader", "is_array",
           "join_key", "path_problem"]

# unit -> (dimension, power of ten of the unit in SI), of the spec's dimensions of the
# one unit table, fxcb.tomlread.UNITS (whose factors there are powers of ten)
UNITS: dict[str, tuple[str, int]] = {
    u: (d, f.adjusted()) for d in SPEC_DIMENSIONS for u, f in TOML_UNITS[d].items()}
# the spec's dimensions of the unit table, as fxcb.tomlread.unit_value takes them
SPEC_UNITS: dict[str, dict[str, Decimal]] = {d: TOML_UNITS[d] for d in SPEC_DIMENSIONS}


def _system_unit(system: str, dimension: str) -> str:
    """The unit of ``dimension`` in the unit ``system`` (:data:`fxcb.vocabulary.UNITS`)."""
    names = SYSTEM_UNIT_NAMES[system]
    return {"length": names["length"], "pressure": names["stress"],
            "density": f"{names['mass']}/{names['length']}^3"}[dimension]


# unit system -> dimension -> power of ten of the system's unit in SI
SYSTEM_EXP: dict[str, dict[str, int]] = {
    s: {d: UNITS[_system_unit(s, d)][1] for d in SPEC_DIMENSIONS} for s in SYSTEM_UNIT_NAMES}
UNIT_EXAMPLE = {"length": "3 mm", "pressure": "206.8 GPa", "density": "7840 kg/m^3"}
QUANTITY = re.compile(
    r"\s*([+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)\s*(.*?)\s*")


def is_array(v: Any) -> bool:
    """Whether ``v`` is a TOML array (list or tuple)."""
    return isinstance(v, (list, tuple))


def join_key(prefix: str, key: str) -> str:
    """``prefix.key``, or ``key`` at the top level."""
    return f"{prefix}.{key}" if prefix else key


NAME_MAX = 255
PATH_MAX = 4096


def path_problem(path: str) -> str:
    """Why ``path`` cannot name an output file on this system ("" when it can): a NUL
    character, a component longer than NAME_MAX bytes or a path longer than PATH_MAX.
    """
    if "\0" in path:
        return "a path must not contain a NUL character"
    raw = os.fsencode(path)
    if len(raw) >= PATH_MAX:
        return f"the path is {len(raw)} bytes long (at most {PATH_MAX - 1})"
    longest = max((len(part) for part in raw.split(b"/")), default=0)
    if longest > NAME_MAX:
        return f"a path component is {longest} bytes long (at most {NAME_MAX})"
    return ""


class ValueReader:
    """Typed getters of spec values; each error is a :class:`fxcb.tomlread.SpecError`
    naming the key (and the spec file, when the spec came from one).  The reader keeps
    the unit system of the spec and the dimension of its points (the first point of a
    ``file`` geometry fixes it).
    """

    def __init__(self, source: str) -> None:
        self.source = source
        self.from_file = not (source.startswith("<") and source.endswith(">"))
        self.system = "SI"
        self.dim: int | None = None
        self.dim_key: str | None = None  # where the dimension of a file geometry came from
        self.kind = ""

    def error(self, key: str, detail: str) -> SpecError:
        """The error of ``key`` (the spec file appended when there is one)."""
        return error(key, detail, self.source if self.from_file else None)

    def table(self, value: Any, key: str) -> Mapping[str, Any]:
        """``value`` as a table with string keys (error naming ``key`` otherwise)."""
        if not isinstance(value, Mapping):
            raise self.error(key, f"expected a table, got {show(value)}")
        for k in value:
            if not isinstance(k, str):
                raise self.error(key, f"keys must be strings, got {show(k)}")
        return value

    def check_keys(self, tbl: Mapping[str, Any], allowed: Sequence[str], prefix: str,
                   what: str = "") -> None:
        """Refuse a key of ``tbl`` not in ``allowed``, with a suggestion."""
        for k in tbl:
            if k not in allowed:
                raise self.error(join_key(prefix, k),
                                 f"unknown key{what}" + suggest(k, allowed))

    def required(self, tbl: Mapping[str, Any], key: str, prefix: str) -> Any:
        """``tbl[key]``; an error naming ``prefix.key`` when it is missing."""
        if key not in tbl:
            raise self.error(join_key(prefix, key), "required key is missing")
        return tbl[key]

    def choice(self, value: Any, key: str, choices: Sequence[str], what: str) -> str:
        """A string among ``choices`` (an unknown one gets a suggestion)."""
        if not isinstance(value, str):
            raise self.error(key, f"expected a string ({what}), got {show(value)}")
        if value not in choices:
            raise self.error(key, f"unknown {what} {value!r}" + suggest(value, choices))
        return value

    def integer(self, value: Any, key: str, minimum: int | None = None) -> int:
        """An integer (not a boolean), at least ``minimum`` when given."""
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f"expected an integer, got {show(value)}")
        if minimum is not None and value < minimum:
            bound = "positive" if minimum == 1 else f">= {minimum}"
            raise self.error(key, f"must be {bound}, got {value}")
        return int(value)

    def boolean(self, value: Any, key: str) -> bool:
        """A boolean."""
        if not isinstance(value, bool):
            raise self.error(key, f"expected a boolean (true/false), got {show(value)}")
        return value

    def string(self, value: Any, key: str, what: str = "a non-empty string") -> str:
        """A non-blank string."""
        if not isinstance(value, str) or not value.strip():
            raise self.error(key, f"expected {what}, got {show(value)}")
        return value

    def quantity(self, value: Any, key: str, dimension: str | None,
                 positive: bool = False) -> float:
        """A finite number; with a dimension also a unit string, converted."""
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            try:
                x = float(value)
            except OverflowError:
                x = math.inf
        elif isinstance(value, str) and dimension is not None:
            x = self.unit_string(value, key, dimension)
        else:
            expected = "a number"
            if dimension is not None:
                expected += f" or a {dimension} string such as {UNIT_EXAMPLE[dimension]!r}"
            raise self.error(key, f"expected {expected}, got {show(value)}")
        if not math.isfinite(x):
            raise self.error(key, f"must be a finite number, got {value!r}")
        if positive and x <= 0:
            raise self.error(key, f"must be positive, got {value!r}")
        return x

    def unit_string(self, text: str, key: str, dimension: str) -> float:
        """``"<number> <unit>"`` of ``dimension`` in the spec's unit system
        (:func:`fxcb.tomlread.unit_value`, the one conversion: number ×
        10^(e_unit − e_system), exact in decimal arithmetic).
        """
        try:
            return unit_value(text, dimension, SYSTEM_EXP[self.system][dimension],
                              SPEC_UNITS, plain="in the spec's unit system")
        except ValueError as exc:
            if not str(exc).startswith("wrong units"):   # not a "<number> <unit>" string
                raise self.error(key, f"expected a number or a {dimension} string such "
                                      f"as {UNIT_EXAMPLE[dimension]!r}, got string "
                                      f"{text!r}") from None
            raise self.error(key, str(exc)) from None

    def shape_query(self, body: Mapping[str, Any], prefix: str) -> Query:
        """``cylinder = {...}`` or ``nearest = [...]``, lengths in the spec's units
        (unit strings converted), checked by :func:`geometry.select.parse_query`.
        """
        table: dict[str, Any] = {}
        if "nearest" in body:
            table["nearest"] = list(self.point(body["nearest"], f"{prefix}.nearest"))
        else:
            cyl = self.table(body["cylinder"], f"{prefix}.cylinder")
            self.check_keys(cyl, ("radius", "axis", "centre", "near", "tolerance"),
                            f"{prefix}.cylinder")
            conv: dict[str, Any] = dict(cyl)
            if "radius" in cyl:
                conv["radius"] = self.quantity(cyl["radius"], f"{prefix}.cylinder.radius",
                                               "length", positive=True)
            for k in ("centre", "near"):
                if k in cyl:
                    conv[k] = list(self.point(cyl[k], f"{prefix}.cylinder.{k}"))
            table["cylinder"] = conv
        try:
            return parse_query(prefix, table)
        except ValueError as exc:        # "<key>: detail" or "<key> must ..."
            m = re.fullmatch(r"(\S+?):? (.*)", str(exc), flags=re.S)
            key, detail = (m.group(1), m.group(2)) if m else (prefix, str(exc))
            raise self.error(key, detail) from None

    def point(self, value: Any, key: str) -> tuple[float, ...]:
        """2 or 3 coordinates [length]; every point of a spec has the same number
        (the geometry's dimension, or the first point's for a ``file`` geometry).
        """
        if not is_array(value):
            raise self.error(key, f"expected an array of 2 or 3 coordinates, "
                                  f"got {show(value)}")
        n = len(value)
        if self.dim is not None:
            if n != self.dim:
                origin = (f"like {self.dim_key}" if self.dim_key
                          else f"the geometry is {self.dim}D")
                raise self.error(key, f"expected {self.dim} coordinates ({origin}), "
                                      f"got {n}")
        elif n not in (2, 3):
            raise self.error(key, f"expected 2 or 3 coordinates, got {n}")
        else:
            self.dim, self.dim_key = n, key
        return tuple(self.quantity(c, f"{key}[{j}]", "length")
                     for j, c in enumerate(value))
