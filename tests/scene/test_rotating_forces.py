"""A rotating scene that asks for interface forces is refused when the scene is read
(issue 9, defect 9.12)."""
from __future__ import annotations

import pytest


def test_rotating_interface_forces_refused_when_the_scene_is_read():
    """9.12: interface_forces in a rotating scene were refused after the whole
    integration; the scene reader now refuses them (no model is loaded)."""
    import copy

    from adversarial.test_scenes import BASE, ROT

    from fxcb.scene import spec as scenespec
    from fxcb.tomlread import SpecError

    data = copy.deepcopy(BASE)
    data["motion"] = dict(ROT)
    data.setdefault("output", {})["quantities"] = ["interface_forces"]  # type: ignore[index]  # the test's own table
    with pytest.raises(SpecError, match="output.quantities"):
        scenespec.parse(data)
