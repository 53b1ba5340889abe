"""benchmarks/compare_models.py: a one-ulp change of one dataset is found and named,
a change of provenance alone is not a difference."""
from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
from paths import ROOT

h5py = __import__("pytest").importorskip("h5py")
_spec = importlib.util.spec_from_file_location("compare_models",
                                               ROOT / "benchmarks" / "compare_models.py")
assert _spec is not None and _spec.loader is not None
compare_models = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(compare_models)


def _write(path: Path, stiffness: np.ndarray, when: str) -> Path:
    with h5py.File(path, "w") as f:
        f.attrs["name"] = "m"
        f.create_group("reduced")["stiffness"] = stiffness
        f.create_group("provenance").attrs["json"] = json.dumps({"date": when})
        f.create_group("verification").attrs["json"] = json.dumps(
            [{"residual": 1e-12, "timings_s": {"solve": float(len(when))}}])
    return path


def test_one_ulp_is_a_difference_and_provenance_is_not(tmp_path):
    k = np.diag([1.0, 2.0, 3.0])
    a = _write(tmp_path / "a.h5", k, "monday")
    b = _write(tmp_path / "b.h5", k, "tuesday, later")
    assert compare_models.compare(a, b) == []
    k2 = k.copy()
    k2[1, 1] = np.nextafter(2.0, 3.0)
    c = _write(tmp_path / "c.h5", k2, "monday")
    diffs = compare_models.compare(a, c)
    assert len(diffs) == 1 and diffs[0].startswith("reduced/stiffness")
    assert compare_models.compare(a, c, rtol=1e-15) == []
    assert compare_models.main([str(a), str(c)]) == 1
    assert compare_models.main([str(a), str(tmp_path / "missing.h5")]) == 2
