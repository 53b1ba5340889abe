"""The scene's model cache is keyed by the geometry file's contents (issue 9, defect
9.7).  Runs go through ``python -m fxcb`` in a subprocess."""
from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest
from adversarial.helpers import (
    dump_toml,
    run_fxcb,
)
from runs import RECT_GEO, geo_spec

# ----------------------------------------------------------------- 9.7


@pytest.mark.slow
def test_scene_cache_keys_the_geometry_file_contents(tmp_path):
    """9.7: after editing the .geo, ``fxcb simulate`` reused the model reduced from the
    old file ("model: cached"); and a corrupt cache entry made every later run exit 2."""
    spec = geo_spec(tmp_path, RECT_GEO.format(L=0.4572, H=5.499e-3))
    (tmp_path / "spec.toml").write_text(dump_toml(spec))
    scene = {"name": "s", "model": {"spec": "spec.toml"},
             "time": {"end": 1e-3, "step": 1e-4},
             "output": {"points": ["A"], "quantities": ["displacement"]}}
    (tmp_path / "scene.toml").write_text(dump_toml(scene))

    def run() -> tuple[subprocess.CompletedProcess, list[float]]:
        r = run_fxcb(["simulate", "scene.toml", "--out", "o", "--cache", "cache", "--json"],
                     tmp_path, timeout=600)
        assert r.returncode == 0, r.stderr[-3000:]
        return r, json.loads(r.stdout)["frequencies_hz"]

    r1, f1 = run()
    r2, f2 = run()
    assert "model: cached" in r2.stderr and f2 == f1
    # half the length: the first bending frequency about 4 × higher (∝ 1/L²)
    (tmp_path / "part.geo").write_text(RECT_GEO.format(L=0.2286, H=5.499e-3))
    r3, f3 = run()
    assert "model: cached" not in r3.stderr
    assert f3[0] > 3.0 * f1[0]
    entries = sorted((tmp_path / "cache").glob("*.h5"))
    assert len(entries) == 2
    for e in entries:
        e.write_bytes(b"garbage, not HDF5")
    r4, f4 = run()
    notes = [ln for ln in r4.stderr.splitlines() if ln.startswith("fxcb: note:")]
    assert len(notes) == 1 and "recomputing" in notes[0]
    assert np.allclose(f4, f3, rtol=1e-9)
