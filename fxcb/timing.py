"""Per-stage wall-clock timings, collected without threading a timer through every
call: a caller opens :func:`collect` and the stages inside report to it.
"""
from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar

_current: ContextVar[dict[str, float] | None] = ContextVar("fxcb_timings", default=None)


@contextmanager
def collect() -> Iterator[dict[str, float]]:
    """Collect the stage timings [s] of everything run inside the block."""
    table: dict[str, float] = {}
    token = _current.set(table)
    try:
        yield table
    finally:
        _current.reset(token)


@contextmanager
def stage(name: str) -> Iterator[None]:
    """Time a stage; its seconds add to ``name`` in the open collector, if any."""
    table = _current.get()
    t0 = time.perf_counter()
    try:
        yield
    finally:
        if table is not None:
            table[name] = table.get(name, 0.0) + time.perf_counter() - t0


class Clock:
    """Seconds per stage of one pipeline call, summed when a stage runs twice."""

    def __init__(self) -> None:
        self.t: dict[str, float] = {}

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        """Time the block; its seconds add to ``self.t[name]``."""
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.t[name] = self.t.get(name, 0.0) + time.perf_counter() - t0
