"""The effects of a scene run: each term of the equations, whether the run included
it and why, and the ``[effects]`` switches that force one on or off.
"""
from __future__ import annotations

from dataclasses import dataclass

from fxcb.scene.spec import Scene

__all__ = ["Effect", "switch", "switched"]


@dataclass(frozen=True)
class Effect:
    """One term of the equations: whether the run included it, and why."""

    name: str
    included: bool
    reason: str
    key: str = ""       # the term's key in fxcb.scene.terms.TERMS ("": not switchable)

    def as_dict(self) -> dict[str, str | bool]:
        """The effect as a JSON-ready mapping."""
        return {"name": self.name, "included": self.included, "reason": self.reason}


def switch(scene: Scene, name: str, auto: bool, why: str) -> tuple[bool, str]:
    """Whether effect ``name`` is on, and why: the scene's ``effects.<name>`` when it
    gives one (the reason then names it and the automatic choice it overrides), else
    ``auto`` for the reason ``why``.
    """
    forced = scene.effects.get(name)
    if forced is None:
        return auto, why
    return forced, f"forced {'on' if forced else 'off'} by effects.{name}" + \
        ("" if forced == auto else f" (automatic choice: {'on' if auto else 'off'}: {why})")


def switched(scene: Scene, key: str, auto: bool, why: str) -> Effect:
    """The effect of the registered term ``key`` (:data:`fxcb.scene.terms.TERMS`): its
    label, whether it is on and why (:func:`switch`).
    """
    from fxcb.scene.terms import TERMS

    on, reason = switch(scene, key, auto, why)
    return Effect(TERMS[key].label, on, reason, key)
