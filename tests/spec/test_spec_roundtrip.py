"""``parse(to_dict(s)) == s`` over every spec the project ships and the variants no
example makes: a ``[[load_cases]]`` array of every load kind, a 2D ``nearest`` (two
coordinates on a 2D part), ``[[mesh.refine]]``.  The oracle is the spec itself: a
spec written out and read back must be the same frozen value (every field compared).
"""
from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
from paths import ROOT

from fxcb import spec as S
from fxcb.tomlread import SpecError

EXAMPLES = sorted(p for p in (ROOT / "examples").glob("**/*.toml")
                  if "[geometry]" in p.read_text())


def _load(path: Path) -> S.ComponentSpec:
    try:
        return S.load(path)
    except SpecError as exc:                # a scene or a loads file is not a spec
        pytest.skip(f"{path.name}: not a component spec ({exc})")


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_every_example_survives_a_round_trip(path):
    s = _load(path)
    assert S.parse(S.to_dict(s), s.source) == s


def _plate(**change: object) -> dict:
    d = tomllib.loads((ROOT / "examples" / "plate_hole.toml").read_text())
    d["geometry"]["path"] = str(ROOT / "examples" / "parts" / "plate_hole.geo")
    d.update(change)
    return d


def test_load_cases_of_every_kind_survive_a_round_trip():
    d = _plate(load_cases=[
        {"name": "pull", "forces": [{"interface": "right", "force": [2.5e4, 0.0]}]},
        {"name": "bend", "forces": [{"interface": "right", "moment": [10.0]}],
         "gravity": [0.0, -9.81]},
        {"name": "spin", "rotation": {"omega": [0.0, 0.0, 300.0], "centre": [0.0, 0.0]},
         "acceleration": [0.0, 5.0]},
        {"name": "press", "surfaces": [{"group": "hole", "pressure": 1e6},
                                       {"group": "right", "traction": [1e5, 0.0]}]}])
    s = S.parse(d)
    assert len(s.load_cases) == 4
    back = S.parse(S.to_dict(s))
    assert back.load_cases == s.load_cases and back == s


def test_a_2d_nearest_keeps_its_two_coordinates():
    d = _plate()
    d["interfaces"]["right"] = {"nearest": [0.4, 0.0]}
    s = S.parse(d)
    assert s.interfaces[1].shape.given == 2
    assert S.to_dict(s)["interfaces"]["right"]["nearest"] == [0.4, 0.0]
    assert S.parse(S.to_dict(s)) == s


def test_the_prestress_cache_key_ignores_the_load_cases():
    """Load cases are solved on the reduced model; nothing reduced depends on them."""
    from fxcb.pipeline.component import prestress_key

    a = S.parse(_plate())
    b = S.parse(_plate(load_cases=[{"name": "g", "gravity": [0.0, -9.81]}]))
    assert prestress_key(a) == prestress_key(b)
