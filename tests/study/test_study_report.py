"""The study report states mesh sizes in millimetres whatever the spec's unit system.

Reference: the definition of the units (fxcb.vocabulary.UNITS): in SI a mesh size h is
in metres, so h = 0.002 is 2 mm; in mm-t-s it is in millimetres already, so h = 2 is
2 mm, not 2000 mm.  Exact (the formatted number, 3 significant digits).
"""
from __future__ import annotations

import math

import pytest

from fxcb.study.report import mesh_mm, summary_markdown
from fxcb.study.rows import StudyReference, StudyRow


def _rows(system: str, h: float) -> tuple[list[StudyRow], dict[str, StudyReference]]:
    row = StudyRow(geometry="g", order=2, mesh_size=h, mesh_factor=1.0, k_modes=4,
                   unit_system=system, dofs=100, verified=True, t_total_s=1.0,
                   max_rel_err=1e-4, peak_rss_mb=10.0, pareto=True,
                   frequencies_hz=(1.0,) * 6, stage_s={})
    ref = StudyReference(geometry="g", order=2, mesh_factor=0.5, mesh_size=h / 2, dofs=400,
                         frequencies_hz=(1.0,) * 6, t_total_s=2.0, timings_s={},
                         peak_rss_mb=20.0, unit_system=system)
    return [row], {"g": ref}


@pytest.mark.parametrize("system, h", [("SI", 0.002), ("mm-t-s", 2.0)])
def test_mesh_sizes_are_reported_in_mm_in_either_unit_system(system, h):
    assert mesh_mm(h, system) == pytest.approx(2.0, rel=1e-15)
    rows, refs = _rows(system, h)
    text = summary_markdown(rows, refs, {"wall_s": math.nan})
    assert "h = 1 mm" in text            # the reference, h / 2
    assert "P2, h = 2 mm (1 h₀)" in text
    assert "2e+03 mm" not in text and "0.002 mm" not in text


def test_the_unit_system_survives_the_json_record():
    rows, refs = _rows("mm-t-s", 2.0)
    assert StudyRow.from_dict(rows[0].as_dict()).unit_system == "mm-t-s"
    assert StudyReference.from_dict(refs["g"].as_dict()).unit_system == "mm-t-s"
