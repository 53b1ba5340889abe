"""`fxcb sweep` over the rod length (issue acceptance: 0.3–0.6 m, 7 points): the first
frequency follows 1/L² and each point lies within 1 % of the embedded 1D beam."""
import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("dolfinx")

from fxcb.cli import main  # noqa: E402

EXAMPLE = Path(__file__).parents[1] / "examples" / "rod3d_length_sweep.toml"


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


def test_sweep_writes_csv_and_png(sweep):
    result, out = sweep
    assert len(result["rows"]) == 7
    assert Path(result["csv"]).read_text().count("\n") == 8
    assert Path(result["png"]).stat().st_size > 0


def test_first_frequency_follows_inverse_square_of_length(sweep):
    """Euler–Bernoulli: f ∝ (1/L²) √(EI/ρA), so the slope of log f₁ against log L is −2
    (shear and rotary inertia shift it by O((r/L)²) ~ 1e-4 here)."""
    rows = sweep[0]["rows"]
    length = np.array([r["geometry.length"] for r in rows])
    f1 = np.array([r["in_plane1_hz"] for r in rows])
    slope = np.polyfit(np.log(length), np.log(f1), 1)[0]
    assert slope == pytest.approx(-2.0, abs=0.02)
    ref = np.array([r["ref1d_1_hz"] for r in rows])
    np.testing.assert_allclose(f1, ref, rtol=1e-2)


def test_bad_range_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["sweep", str(EXAMPLE), "--set", "geometry.length=0.3:0.6"])
    assert exc.value.code == 2
    assert "KEY=START:STOP:N" in capsys.readouterr().err


def test_unknown_key_is_named(capsys):
    assert main(["sweep", str(EXAMPLE), "--set", "geometry.lenght=0.3:0.6:3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "geometry.lenght" in err[0]
