"""`fxcb sweep` over the rod length (issue acceptance: 0.3–0.6 m, 7 points): the first
frequency follows 1/L² and each point lies within 1 % of the embedded 1D beam."""
import json
from pathlib import Path

import numpy as np
import pytest
from paths import EXAMPLES

pytest.importorskip("dolfinx")

from pngcheck import assert_png  # noqa: E402

from fxcb.cli import main  # noqa: E402

EXAMPLE = EXAMPLES / "rod3d_length_sweep.toml"


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["sweep", str(EXAMPLE), "--set", "geometry.length=0.3:0.6:7",
                     "--out", str(out), "--json"]) == 0
    return json.loads(buf.getvalue()), out


@pytest.mark.slow
def test_sweep_writes_csv_and_png(sweep):
    result, out = sweep
    assert len(result["rows"]) == 7
    assert Path(result["csv"]).read_text().count("\n") == 8
    # two panels (frequencies, difference to the 1D beam), 11 × 4.5 in at 120 dpi
    assert_png(Path(result["png"]), (1320, 540))


@pytest.mark.slow
def test_first_frequency_follows_inverse_square_of_length(sweep):
    """Euler–Bernoulli: f ∝ (1/L²) √(EI/ρA), so the slope of log f₁ against log L is −2.

    Tolerance: the rod departs from Euler–Bernoulli by O((r/L)²).  Timoshenko's shear
    and rotary inertia (simply supported, mode 1, radius of gyration r/2, Cowper's
    κ = 6(1 + ν)/(7 + 6ν)) give f/f_EB − 1 = −(π²/8)(1 + E/(κG))(r/L)², whose
    least-squares slope over these lengths is computed below (≈ 6e-4).  The rigid end
    faces add effects of the same order (the rod is ~1.5e-3 stiffer than the beam
    here), so the tolerance is three times the Timoshenko shift, ~2e-3 (not 0.02,
    which no physics here could reach).
    """
    from fxcb import spec as specmod

    rows = sweep[0]["rows"]
    length = np.array([r["geometry.length"] for r in rows])
    f1 = np.array([r["in_plane1_hz"] for r in rows])
    slope = np.polyfit(np.log(length), np.log(f1), 1)[0]
    s = specmod.load(EXAMPLE)
    nu, radius = s.material.poissons_ratio, float(s.geometry.param("radius"))
    kappa = 6 * (1 + nu) / (7 + 6 * nu)
    e_over_kg = 2 * (1 + nu) / kappa
    timoshenko = -(np.pi**2 / 8) * (1 + e_over_kg) * (radius / length) ** 2
    shift = abs(np.polyfit(np.log(length), timoshenko, 1)[0])
    assert 3e-4 < shift < 1e-3                      # the order of magnitude stated above
    assert slope == pytest.approx(-2.0, abs=3 * shift)
    ref = np.array([r["ref1d_1_hz"] for r in rows])
    # the embedded 1D beam is Euler–Bernoulli with a fixed element count: slope −2
    assert np.polyfit(np.log(length), np.log(ref), 1)[0] == pytest.approx(-2.0, abs=1e-6)
    # 5e-3: the 3D rod sits within +2.0e-3 of the beam (measured; rigid end faces and
    # the curved-P2 section, ~2e-3, as argued above)
    np.testing.assert_allclose(f1, ref, rtol=5e-3)
    # and the beam itself against the closed form of its configuration's first mode is
    # tested in test_beam1d / test_paper (the paper's Tables 2-3)


def test_bad_range_is_a_usage_error(capsys):
    """A range without N is exit 2 with one line naming the form (parsed inside the
    command's error handling, not in argparse's type function)."""
    assert main(["sweep", str(EXAMPLE), "--set", "geometry.length=0.3:0.6"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "KEY=START:STOP:N" in err[0]


def test_unknown_key_is_named(capsys):
    assert main(["sweep", str(EXAMPLE), "--set", "geometry.lenght=0.3:0.6:3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "geometry.lenght" in err[0]


ROD2D_JOINT = """
name = "rod2d_joint"
[geometry]
kind = "rod2d"
length = 0.2
height = 0.01
thickness = 0.01
[mesh]
size = 0.005
order = 2
[material]
youngs_modulus = 2.1e11
poissons_ratio = 0.3
density = 7850
[interfaces.O]
at = [0.0, 0.0]
[interfaces.M]
at = [0.1, 0.0]
[interfaces.B]
group = "end_xL"
[reference]
conditions = ["O.ux", "O.uy", "B.uy"]
[reduction]
method = "improved-cb-2"
modes = 6
fixed_interface_modes = 10
"""


@pytest.mark.slow
def test_sweep_plot_with_the_1d_comparison_at_some_points(tmp_path):
    """A joint at x = 0.1 of a rod of length 0.2 falls on the 1D grid (12 elements);
    at L = 0.2137 it falls on none of at most 240 (0.1/0.2137 is no k/n for n ≤ 240,
    reference1d.why_not): the sweep writes its CSV and two-panel plot, the 1D columns
    at the first point only."""
    import contextlib
    import csv
    import io

    spec = tmp_path / "rod.toml"
    spec.write_text(ROD2D_JOINT)
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["sweep", str(spec), "--set", "geometry.length=0.2:0.2137:2",
                     "--out", str(tmp_path), "--json"]) == 0
    result = json.loads(buf.getvalue())
    rows = list(csv.DictReader(open(result["csv"])))
    assert rows[0]["ref1d_1_hz"] and not rows[1]["ref1d_1_hz"]
    assert_png(Path(result["png"]), (1320, 540))


def test_sweep_plot_leaves_gaps_where_no_comparison_exists():
    """The plot's in-plane curves hold NaN (a gap) at a point without the comparison
    and beyond the in-plane modes found at a point, whichever point comes first."""
    from fxcb.cli.sweep import _plot
    from fxcb.study.sweep_rows import Family, SweepRow

    fam = tuple(Family(hz, k + 1, 1.0) for k, hz in enumerate((10.0, 40.0)))
    rows = [SweepRow(key="geometry.length", value=v, dofs=1, t_total_s=0.0,
                     frequencies_hz=(10.0, 40.0), beam_hz=beam, families=fam)
            for v, beam in ((0.2, ()), (0.3, ((10.0, 11.0), (40.0, 41.0))),
                            (0.4, ((9.0, 10.0),)))]
    fig = _plot(rows, "geometry.length", "rod")
    ax, bx = fig.axes
    mode1, mode2 = (ln.get_ydata() for ln in bx.get_lines()[:2])
    np.testing.assert_array_equal(np.isnan(mode1), [True, False, False])
    np.testing.assert_array_equal(np.isnan(mode2), [True, False, True])
    assert 100 * (9.0 / 10.0 - 1) == pytest.approx(mode1[2])
