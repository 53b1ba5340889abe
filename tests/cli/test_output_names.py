"""Output names: ``fxcb modes`` does not overwrite the reduced model and
``fxcb study --quick`` has its own default directory (issue 9)."""
from __future__ import annotations

import pytest
from adversarial.helpers import (
    base_rod2d,
    dump_toml,
    run_fxcb,
    snapshot,
)

# ----------------------------------------------------------------- output names


@pytest.mark.slow
def test_modes_does_not_overwrite_the_reduced_model(tmp_path):
    """``fxcb modes`` wrote over the model file ``fxcb reduce`` wrote for the same spec;
    its default name now carries '_normal'."""
    spec = base_rod2d()
    spec["output"]["file"] = "res/rod.h5"
    (tmp_path / "spec.toml").write_text(dump_toml(spec))
    assert run_fxcb(["reduce", "spec.toml", "--no-xdmf"], tmp_path).returncode == 0
    before = snapshot(tmp_path / "res")
    r = run_fxcb(["modes", "spec.toml", "--no-xdmf"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "res" / "rod_normal.h5").is_file()
    assert snapshot(tmp_path / "res")[str(tmp_path / "res" / "rod.h5")] == \
        before[str(tmp_path / "res" / "rod.h5")]


def test_study_quick_has_its_own_default_directory():
    """``fxcb study --quick`` wrote over the full study's results."""
    from fxcb.cli import build_parser, study

    args = build_parser().parse_args(["study", "--quick"])
    assert args.out is None
    assert study.QUICK_OUT != study.DEFAULT_OUT
    assert "--quick" in build_parser()._subparsers._group_actions[0].choices["study"].format_help()  # type: ignore[index]  # set in this case; None fails the test
