"""Residual vectors are marked as static corrections wherever coordinates are listed
(coordinate labels, the model file's kinds, the XDMF steps, the mode-shape plot, the
``fxcb reduce`` table) and are left out of the cut-off warning.

The body: extended_rod2d at mesh.size 2.75e-3 with 4 modes and stress shapes (residual
vectors on): 3 free interface DOFs, 2 output points × 2 directions and the 3 in-plane
inertia fields give 10 unit loads, all independent, so 4 modes + 10 residual vectors.
"""
from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest
from paths import ROOT

pytest.importorskip("dolfinx")

from fxcb import spec as S  # noqa: E402


@pytest.fixture(scope="module")
def built():
    from fxcb.pipeline.component import build_component
    from fxcb.pipeline.gather import to_body

    data = tomllib.loads((ROOT / "examples" / "extended_rod2d.toml").read_text())
    spec = S.parse(S.with_overrides(data, {"mesh.size": 2.75e-3, "reduction.modes": 4,
                                           "output.stress": True}))
    cm = build_component(spec)
    return cm, to_body(cm)


def test_labels_and_kinds_mark_the_residual_vectors(built):
    cm, body = built
    n_res = cm.completeness.residual_vectors
    assert n_res == 10 and cm.reduced.size == 14
    assert cm.reduced.coordinate_labels == (
        tuple(f"mode {j + 1}" for j in range(4)) + tuple(f"residual {k + 1}" for k in range(10)))
    assert body.residual_vectors == 10
    assert body.coordinate_kinds() == ("mode",) * 4 + ("residual vector",) * 10


def test_xdmf_steps_and_plot_titles_name_them(built, tmp_path):
    from fxcb.modelio.xdmf import write_modes
    from fxcb.plots import mode_shapes

    _cm, body = built
    text = write_modes(body, tmp_path / "m.xdmf").read_text()
    names = [line.split('"')[1] for line in text.splitlines() if 'Hz" GridType' in line]
    assert [n.split("_")[0] for n in names] == ["mode"] * 4 + ["residual"] * 10
    assert names[4].startswith("residual_01_") and names[-1].startswith("residual_10_")
    fig = mode_shapes(body, count=6)
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[3].startswith("mode 4:")
    assert titles[4].startswith("residual vector 1 (static correction):")


def test_reduce_table_marks_them_and_the_cutoff_rule_skips_them(built):
    from fxcb.cli.reduce import render, summary
    from fxcb.pipeline import reference1d
    from fxcb.pipeline.advice import CUTOFF_FRACTION, model_warnings

    cm, body = built
    result = summary(cm, "m.h5", None)
    result["frequencies_hz"] = body.frequencies_hz.tolist()
    result["coordinate_kinds"] = list(body.coordinate_kinds())
    beam = reference1d.compare_to_beam(cm.spec, cm.frequencies_hz[:4],
                                       np.zeros((body.node_coordinates.shape[0], 2, 4)))
    text = render(cm, result, beam)
    assert "| 5 (residual vector 1) |" in text and "| 14 (residual vector 10) |" in text
    assert "| 4 (residual" not in text
    # the residual vectors reach above the cut-off, the modes do not: no warning
    f_cut = math.sqrt(max(cm.reduced.fixed_interface_omega2)) / (2 * math.pi)
    assert body.frequencies_hz[-1] > CUTOFF_FRACTION * f_cut > body.frequencies_hz[3]
    assert model_warnings(cm) == []
