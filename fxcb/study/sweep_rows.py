"""The rows of ``fxcb sweep``: one frozen record per point, and the CSV header derived
from the record's fields.

Each field is one column, or one group of columns, named by the field's ``column``
pattern (in field order, which is the CSV's): ``<key>`` (the swept value), ``dofs``,
``t_total_s``, ``f<i>_hz``, ``mass_<unit>``, ``compliance_<I>.<dof>_<unit>``,
``model``, ``in_plane<i>_hz`` and ``ref1d_<i>_hz`` (interleaved per i),
``families_by``, and ``family<k>_hz``, ``family<k>_mode``, ``family<k>_mac`` (interleaved per k).  A field
that is empty (or None) at a point gives no column there; the header is the union of
the points' columns in first-seen order.
"""
from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import astuple, dataclass, field, fields
from typing import Any

__all__ = ["Family", "SweepRow", "column_patterns", "csv_header"]


@dataclass(frozen=True)
class Family:
    """The mode that continues family k at a point (:mod:`fxcb.study.families`).

    Attributes:
        hz: its frequency [Hz].
        mode: its index among the point's modes, from 1.
        mac: its MAC against the family's mode at the previous point.
    """

    hz: float
    mode: int
    mac: float


def _col(pattern: str) -> Any:
    return field(metadata={"column": pattern})


@dataclass(frozen=True)
class SweepRow:
    """One point of a sweep of spec key ``key``.

    Attributes:
        key: the swept dotted key (the name of the first column; not a column itself).
        value: the key's value at this point (int for integer keys).
        dofs: full FE DOFs.
        t_total_s: wall time of the point's build [s].
        frequencies_hz: the first frequencies, sorted [Hz].
        mass_unit: the mass unit of the model's unit system (names the mass column).
        mass: the body's mass [mass_unit].
        compliance: (``<I>.<dof>_<unit>``, value) of the coupled model's static
            compliance at each interface DOF (:func:`fxcb.pipeline.completeness.interface_compliance`;
            empty for a free-free model).
        model: the model file written for the point (``--save-models``), or None.
        beam_hz: (in-plane mode, 1D beam reference) frequency pairs [Hz]
            (:func:`fxcb.pipeline.reference1d.compare_to_beam`; empty where it does not apply).
        families_by: the correspondence between this point's nodes and the previous
            point's that the tracking used ("" at the first point; None until
            :func:`fxcb.study.families.track` has run).
        families: the tracked mode families (empty until :func:`fxcb.study.families.track`
            has run over all points).
    """

    key: str = field(metadata={"column": None})
    value: int | float = _col("<key>")
    dofs: int = _col("dofs")
    t_total_s: float = _col("t_total_s")
    frequencies_hz: tuple[float, ...] = _col("f<i>_hz")
    mass_unit: str = field(default="kg", metadata={"column": None})
    mass: float | None = field(default=None, metadata={"column": "mass_<unit>"})
    compliance: tuple[tuple[str, float], ...] = field(
        default=(), metadata={"column": "compliance_<I>.<dof>_<unit>"})
    model: str | None = field(default=None, metadata={"column": "model"})
    beam_hz: tuple[tuple[float, float], ...] = field(
        default=(), metadata={"column": ("in_plane<i>_hz", "ref1d_<i>_hz")})
    families_by: str | None = field(default=None, metadata={"column": "families_by"})
    families: tuple[Family, ...] = field(
        default=(), metadata={"column": ("family<k>_hz", "family<k>_mode", "family<k>_mac")})

    def cells(self) -> Iterator[tuple[str, Any]]:
        """(column, value) of this point, in CSV order: each field by its ``column``
        pattern, ``<key>`` and ``<unit>`` filled in, ``<i>``/``<k>`` counted from 1.
        """
        for f in fields(self):
            pattern = f.metadata["column"]
            v = getattr(self, f.name)
            if pattern is None or v is None:
                continue
            if pattern == "<key>":
                yield self.key, v
            elif "<unit>" in pattern and f.name == "mass":
                yield pattern.replace("<unit>", self.mass_unit), v
            elif f.name == "compliance":
                for name, c in v:
                    yield f"compliance_{name}", c
            elif isinstance(pattern, tuple):
                for n, item in enumerate(v, start=1):
                    parts = astuple(item) if isinstance(item, Family) else item
                    for p, x in zip(pattern, parts, strict=True):
                        yield p.replace("<i>", str(n)).replace("<k>", str(n)), x
            elif "<i>" in pattern:
                for n, x in enumerate(v, start=1):
                    yield pattern.replace("<i>", str(n)), x
            else:
                yield pattern, v

    def as_dict(self) -> dict[str, Any]:
        """The flat record of the CSV and the ``--json`` rows."""
        return dict(self.cells())


def column_patterns() -> tuple[str, ...]:
    """The column patterns of :class:`SweepRow`'s fields, in CSV order."""
    out: list[str] = []
    for f in fields(SweepRow):
        pattern = f.metadata["column"]
        if pattern is None:
            continue
        out += [pattern] if isinstance(pattern, str) else list(pattern)
    return tuple(out)


def csv_header(rows: Sequence[SweepRow]) -> list[str]:
    """The CSV header: every column of every row, in first-seen order."""
    return list(dict.fromkeys(name for r in rows for name, _ in r.cells()))
