"""The switchable terms of a rotating scene (``[effects]``), registered in one place.

Each :class:`Term` is the key of its ``effects.<key>`` switch, the label a run reports
it under and its docs entry.  The scene spec accepts exactly these keys, the rotating
run builds each term's :class:`~fxcb.scene.effects.Effect` from its entry, and code
that asks whether a term was included asks by key, never by label (a label is text
for people and may change).  A new term is one entry here plus its use in
:mod:`fxcb.scene.rotating_run` and its test.
"""
from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

__all__ = ["TERMS", "TERM_KEYS", "Term", "check_terms"]


@dataclass(frozen=True)
class Term:
    """A switchable term of the rotating-frame equations.

    Attributes:
        key: the word of ``effects.<key>``.
        label: how runs report it (``Effect.name``).
        doc: its docs entry.
    """

    key: str
    label: str
    doc: str


def check_terms(entries: tuple[Term, ...]) -> MappingProxyType[str, Term]:
    """The registry of ``entries`` by key, after checking every part and that no key or
    label is given twice.

    Raises:
        RuntimeError: naming the term.
    """
    out: dict[str, Term] = {}
    labels: set[str] = set()
    for t in entries:
        if not t.key.isidentifier() or not t.label.strip() or not t.doc.strip():
            raise RuntimeError(f"effect term {t.key!r} lacks a part (key, label or doc)")
        if t.key in out or t.label in labels:
            raise RuntimeError(f"effect term {t.key!r}: key or label registered twice")
        out[t.key] = t
        labels.add(t.label)
    return MappingProxyType(out)


#: The switchable terms by key, in the order of the ``[effects]`` reference.
TERMS: MappingProxyType[str, Term] = check_terms((
    Term("geometric_stiffening", "geometric (centrifugal) stiffening",
         "Ω² K_G: the centrifugal prestress stiffens the body (the model file's geometric "
         "stiffness)"),
    Term("spin_softening", "spin softening", "Ω² K_ω: the centrifugal softening of the modes"),
    Term("coriolis", "Coriolis (gyroscopic) coupling", "Ω G: the gyroscopic coupling"),
    Term("euler", "Euler (angular-acceleration) coupling",
         "Ω̇: the angular-acceleration coupling and load (on when ω(t) changes)"),
    Term("centrifugal_load", "centrifugal load", "Ω²: the centrifugal body load"),
))
TERM_KEYS: tuple[str, ...] = tuple(TERMS)
