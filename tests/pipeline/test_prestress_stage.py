"""The prestress (centrifugal stiffening) stage runs only when it is asked for.

What is asked: ``[output] prestress = true`` in the spec, or a rotating scene on a
component spec (``fxcb simulate``).  A fixed-frame reduce must not run it (counted by
:data:`fxcb.pipeline.component.STAGE_RUNS` and absent from the timings); a second build of the
same spec with the same cache reuses its states.  The physics of the states is tested
against the 1D beam elsewhere (tests/scene/test_scene_rod.py: Rayleigh coefficients within
1 % of the Euler–Bernoulli geometric stiffness; tests/scene/test_scene.py: Southwell).
"""
from __future__ import annotations

import subprocess
import sys
import tomllib

import numpy as np
import pytest
from paths import EXAMPLES

pytest.importorskip("dolfinx")

from fxcb import modelio  # noqa: E402
from fxcb import spec as S  # noqa: E402
from fxcb.modelio.prestress import keys  # noqa: E402
from fxcb.pipeline.component import STAGE_RUNS, build_component, to_body  # noqa: E402
from fxcb.scene import parse  # noqa: E402
from fxcb.scene.run import needs_prestress, resolve_body  # noqa: E402

# A coarse P2 rod (h = 2 r): the stage logic is under test, not the accuracy.
COARSE = {"mesh.size": 6.35e-3, "reduction.fixed_interface_modes": 6, "reduction.modes": 6,
          "output.points": [], "output.loads": []}


def _data(extra: dict | None = None) -> dict:
    data = tomllib.loads((EXAMPLES / "extended_rod3d.toml").read_text())
    return S.with_overrides(data, {**COARSE, **(extra or {})})


def _toml(d: dict, prefix: str = "") -> str:
    """A minimal TOML writer for a spec mapping (scalars, arrays, nested tables)."""
    import json

    plain = [f"{k} = {json.dumps(v)}" for k, v in d.items() if not isinstance(v, dict)]
    head = [f"[{prefix}]"] if prefix and plain else []
    tables = [_toml(v, f"{prefix}.{k}" if prefix else k) for k, v in d.items()
              if isinstance(v, dict)]
    return "\n".join(head + plain + tables) + "\n"


def _spec(extra: dict | None = None) -> S.ComponentSpec:
    return S.parse(_data(extra))


def test_output_prestress_is_a_validated_boolean():
    assert _spec().output.prestress is False                       # the default
    assert _spec({"output.prestress": True}).output.prestress is True
    with pytest.raises(S.SpecError, match=r"^output\.prestress: expected a boolean"):
        _spec({"output.prestress": "yes"})


@pytest.mark.slow
def test_fixed_frame_reduce_does_not_run_the_stage():
    before = STAGE_RUNS["prestress"]
    cm = build_component(_spec())
    assert STAGE_RUNS["prestress"] == before
    assert "prestress" not in cm.timings_s and not cm.prestress
    assert to_body(cm).geometric_stiffness == {}


@pytest.mark.slow
def test_asked_for_prestress_runs_once_and_is_cached():
    spec = _spec({"output.prestress": True})
    cache: dict = {}
    before = STAGE_RUNS["prestress"]
    first = build_component(spec, cache=cache)
    assert STAGE_RUNS["prestress"] == before + 1
    assert set(first.prestress) == set(keys(3)) and first.timings_s["prestress"] > 0
    again = build_component(spec, cache=cache)
    assert STAGE_RUNS["prestress"] == before + 1                 # reused, not recomputed
    assert "prestress" in again.cache_hits and again.timings_s["prestress"] == 0.0
    for k, v in first.prestress.items():
        assert np.array_equal(again.prestress[k], v)


def _rotating(model: dict, stiffening: object = "auto") -> object:
    return parse({"model": model,
                  "motion": {"kind": "rotation", "joint": "O", "axis": [0, 0, 1],
                             "rate_profile": "constant", "rate": 10.0},
                  "time": {"end": 1e-3, "step": 1e-4},
                  "output": {"points": ["O"], "quantities": ["displacement"]},
                  "effects": {"geometric_stiffening": stiffening}})


def test_which_scenes_need_the_prestress():
    fixed = parse({"model": {"beam": "cantilever", "method": "normal-modes"},
                   "time": {"end": 1e-3, "step": 1e-4},
                   "output": {"points": ["O"], "quantities": ["displacement"]}})
    assert not needs_prestress(fixed)
    beam = {"beam": "cantilever", "method": "normal-modes"}
    assert needs_prestress(_rotating(beam))  # type: ignore[arg-type]  # a stand-in with the fields read
    assert needs_prestress(_rotating(beam, True))  # type: ignore[arg-type]  # a stand-in with the fields read
    assert not needs_prestress(_rotating(beam, False))  # type: ignore[arg-type]  # a stand-in with the fields read


@pytest.mark.slow
def test_rotating_scene_on_a_spec_reduces_with_prestress(tmp_path):
    path = tmp_path / "rod.toml"
    path.write_text(_toml(_data()))
    assert S.load(path) == S.parse(_data(), source=str(path))      # the writer is faithful
    before = STAGE_RUNS["prestress"]
    body = resolve_body(_rotating({"spec": str(path)}))  # type: ignore[arg-type]  # a stand-in with the fields read
    assert STAGE_RUNS["prestress"] == before + 1
    assert set(body.geometric_stiffness) == set(keys(3))


@pytest.mark.slow
def test_rotating_scene_on_a_model_file_without_prestress_is_bad_input(tmp_path):
    """exit 2, one line on stderr (besides progress) naming the file, nothing written."""
    model = modelio.write(to_body(build_component(_spec())), tmp_path / "plain.h5")
    scene = tmp_path / "spin.toml"
    scene.write_text(f'[model]\nfile = "{model}"\n[motion]\nkind = "rotation"\njoint = "O"\n'
                     'axis = [0, 0, 1]\nrate_profile = "constant"\nrate = 10.0\n'
                     '[time]\nend = 1e-3\nstep = 1e-4\n[output]\npoints = ["O"]\n')
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "fxcb", "simulate", str(scene), "--out", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip() and not ln.startswith("[fxcb")]
    assert len(lines) == 1 and str(model) in lines[0] and "prestress = true" in lines[0]
    assert not any(out.glob("*")) if out.exists() else True
