"""Error classes shared by every layer, and the label of the stage that is running.

The command line (:mod:`fxcb.cli`) maps them to exit statuses: bad input (any
``ValueError``/``OSError``/``KeyError``, among them
:class:`fxcb.tomlread.SpecError`) → 2, :class:`NumericalFailure` and any other library
failure → 3, naming :func:`current_stage`.
"""
from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

_STAGE: list[str] = []


class NumericalFailure(ArithmeticError):
    """A numerical stage produced an unusable result (non-finite values, a failed
    factorisation); the message names the stage.
    """


def set_stage(name: str) -> None:
    """Record ``name`` as the stage now running (replaces the innermost label)."""
    if _STAGE:
        _STAGE[-1] = name
    else:
        _STAGE.append(name)


@contextmanager
def stage(name: str) -> Iterator[None]:
    """Label the stage of everything run inside the block (nested labels stack)."""
    _STAGE.append(name)
    try:
        yield
    finally:
        # an exception leaves the label in place so that the handler can name it
        pass
    _STAGE.pop()


def current_stage() -> str | None:
    """The innermost stage label, or None before the first one."""
    return _STAGE[-1] if _STAGE else None


def reset_stage() -> None:
    """Forget every stage label (a new command starts)."""
    _STAGE.clear()


def require_finite(values: Any, what: str) -> None:
    """Raise :class:`NumericalFailure` naming ``what`` if ``values`` holds NaN or inf."""
    import numpy as np

    arr = np.asarray(values, dtype=float)
    bad = ~np.isfinite(arr)
    if bad.any():
        first = np.unravel_index(int(np.argmax(bad)), arr.shape) if arr.ndim else ()
        raise NumericalFailure(f"{what}: non-finite result ({int(bad.sum())} of {arr.size} "
                               f"values, first at index {tuple(int(i) for i in first)})")
