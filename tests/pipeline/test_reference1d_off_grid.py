"""The 1D beam reference when a joint is off its grid: reported, not an error, and a
sweep goes on past such points (issue 9, defect 9.2)."""
from __future__ import annotations

import json

import numpy as np
import pytest
from adversarial.helpers import (
    base_rod2d,
    dump_toml,
    run_fxcb,
)

# ----------------------------------------------------------------- 9.2


def _off_grid(spec: dict, third: bool) -> dict:
    if third:       # a third joint at x = 0.1 m: 0.1 / 0.4572 is no multiple of 1/240
        spec["interfaces"]["B"] = {"at": [0.1, 0.0]}
    else:           # joint A at 0.3 m instead of 2L/3
        spec["interfaces"]["A"]["at"] = [0.3, 0.0]
    return spec


@pytest.mark.slow
@pytest.mark.parametrize("third", [False, True], ids=["A-at-0.3", "third-joint"])
def test_rod_joint_off_the_1d_grid_is_reported_not_an_error(third, tmp_path):
    """9.2: a joint off the 1D beam's grid exited 2 after writing the outputs.  Now the
    reduce succeeds, the model set is complete and the report says in one line why
    there is no 1D comparison."""
    spec = _off_grid(base_rod2d(), third)
    (tmp_path / "spec.toml").write_text(dump_toml(spec))
    r = run_fxcb(["reduce", "spec.toml", "--out", "out/model.h5", "--no-xdmf"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    lines = [ln for ln in r.stdout.splitlines() if ln.startswith("1D beam comparison")]
    assert len(lines) == 1 and "not applicable" in lines[0] and "grid" in lines[0], r.stdout
    assert (tmp_path / "out" / "model.h5").is_file()


def test_reference1d_off_grid_comparison_does_not_apply():
    """9.2 in the library: compare_to_beam returns applies = False with the reason
    (no exception) when a joint is off every grid of ≤ 240 elements."""
    from fxcb import spec as specmod
    from fxcb.pipeline import reference1d

    s = specmod.parse(_off_grid(base_rod2d(), False))
    assert "grid" in reference1d.why_not(s)
    beam = reference1d.compare_to_beam(s, np.array([10.0]), np.zeros((4, 2, 1)))
    assert not beam.applies and "grid" in beam.reason
    on = specmod.parse(base_rod2d())        # A at 2L/3: on the 12-element grid
    assert reference1d.why_not(on) == ""


@pytest.mark.slow
def test_sweep_goes_on_past_points_without_a_1d_reference(tmp_path):
    """9.2: `fxcb sweep` stopped at the first point whose joint was off the 1D grid.
    geometry.length 0.4 → 0.4572 with A at 0.3048 m: at L = 0.4 the joint is at
    0.762 L (off the grid), at 0.4572 it is at 2L/3 (on it); both points are reduced,
    the note is printed once."""
    spec = base_rod2d()
    spec["output"]["points"] = [[0.2, 0.0]]
    (tmp_path / "spec.toml").write_text(dump_toml(spec))
    r = run_fxcb(["sweep", "spec.toml", "--set", "geometry.length=0.4:0.4572:2", "--out", "o",
                  "--json"], tmp_path)
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout)["rows"]
    assert len(rows) == 2
    assert "ref1d_1_hz" not in rows[0] or rows[0]["ref1d_1_hz"] in ("", None)
    assert rows[1]["ref1d_1_hz"] > 0
    notes = [ln for ln in r.stderr.splitlines() if "no 1D beam comparison" in ln]
    assert len(notes) == 1, r.stderr
