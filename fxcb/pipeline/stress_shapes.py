"""Stage stress: the stress shapes of a component's modes (``output.stress``)."""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING

from fxcb.timing import Clock

if TYPE_CHECKING:
    from fxcb.pipeline.types import ComponentModel

__all__ = ["stress_component"]


def stress_component(cm: ComponentModel,
                     say: Callable[[str], None] = lambda _m: None) -> ComponentModel:
    """Stage stress: the stress shape of every column of ``full_modes``
    (:mod:`fxcb.assemble.stress`, L2 projection onto the displacement space's nodes).
    """
    from fxcb.assemble.stress import StressRecovery
    from fxcb.pipeline.types import material_of

    say("stress")
    clock = Clock()
    with clock.stage("stress"):
        rec = StressRecovery(cm.space, material_of(cm.spec), strain=False)
        try:
            shapes = rec.recover(cm.full_modes)
        finally:
            rec.destroy()
    return replace(cm, stress_shapes=shapes.stress, timings_s={**cm.timings_s, **clock.t})
