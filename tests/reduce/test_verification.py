"""A failed eigen check is an error by default; --allow-unverified records it."""
import json
from pathlib import Path

import pytest
from paths import ROOT

from fxcb import paper
from fxcb.reduce import EigenCheckError, normal_modes, verify


def test_failure_is_recorded_under_allow_unverified(beam):
    n = beam.section.dofs
    ref = paper.EXTENDED.reference(n)
    model = normal_modes(beam.stiffness, beam.mass, 4, ref)
    basis = ref.basis()
    k_r, m_r = basis.project(beam.stiffness), basis.project(beam.mass)
    wrong = model.omega2 * (1 + 1e-5)
    with pytest.raises(EigenCheckError):
        verify.check_modes(k_r, m_r, model.modes[basis.kept], wrong, "test")
    with verify.allow_unverified(), pytest.warns(RuntimeWarning, match="UNVERIFIED"):
        check = verify.check_modes(k_r, m_r, model.modes[basis.kept], wrong, "test")
    assert check.failures and not check.verified
    assert "mode-relative residual" in check.failures[0]


def test_sturm_mismatch_is_an_error(beam):
    check = normal_modes(beam.stiffness, beam.mass, 4,
                         paper.EXTENDED.reference(beam.section.dofs)).checks[0]
    with pytest.raises(EigenCheckError, match="Sturm count 5 .* 4 were found .*missing"):
        verify.with_sturm(check, 1.0, 5, 4)


def _small_spec(tmp_path: Path) -> Path:
    text = (ROOT / "examples" / "extended_rod2d.toml").read_text()
    text = text.replace("size = 1.4e-3", "size = 5e-3").replace("order = 2", "order = 1")
    assert "size = 5e-3" in text
    out = tmp_path / "small.toml"
    out.write_text(text)
    return out


@pytest.mark.slow
def test_cli_exit_3_then_allowed_and_recorded(tmp_path, monkeypatch, capsys):
    pytest.importorskip("dolfinx")
    from fxcb import modelio
    from fxcb.cli import main

    spec = _small_spec(tmp_path)
    monkeypatch.setattr(verify, "RESIDUAL_RTOL", 1e-40)   # no solve can pass this
    out = tmp_path / "m.h5"
    assert main(["reduce", str(spec), "--out", str(out), "--no-xdmf"]) == 3
    assert "eigen check failed" in capsys.readouterr().err
    assert not out.exists()
    with pytest.warns(RuntimeWarning):
        assert main(["reduce", str(spec), "--out", str(out), "--no-xdmf", "--json",
                     "--allow-unverified"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["verified"] is False
    body = modelio.load(out)
    assert body.provenance["verified"] is False
    assert any(c["failures"] for c in body.verification)
