"""``fxcb.cli.main`` may run many times in one process (tests, sweeps, the generated
suite): the error line of a failed run names only the files that run wrote, not those
of earlier runs ("already written: …" used to list every file of the process)."""
from __future__ import annotations

import tomllib

from adversarial.helpers import dump_toml
from paths import ROOT

from fxcb.cli import main


def test_a_failed_run_does_not_report_an_earlier_runs_files(tmp_path, capsys):
    d = tomllib.loads((ROOT / "examples" / "bar_msh.toml").read_text())
    d["geometry"]["path"] = str(ROOT / "examples" / "parts" / "bar.msh")
    d["output"]["file"] = str(tmp_path / "good.h5")
    good = tmp_path / "good.toml"
    good.write_text(dump_toml(d))
    assert main(["reduce", str(good), "--no-xdmf"]) == 0
    capsys.readouterr()
    d["interfaces"]["root"]["group"] = "no_such_group"
    d["output"]["file"] = str(tmp_path / "bad.h5")
    bad = tmp_path / "bad.toml"
    bad.write_text(dump_toml(d))
    assert main(["reduce", str(bad), "--no-xdmf"]) == 2
    err = capsys.readouterr().err
    assert "good.h5" not in err and "already written" not in err, err


def test_residual_vectors_on_a_matrix_model_are_refused_not_ignored(tmp_path):
    """The matrix path has no static completeness: ``reduction.residual_vectors = true``
    used to be accepted and silently not applied."""
    import numpy as np
    import scipy.sparse as sp

    from fxcb import spec as specmod
    from fxcb.assemble.matrices import write_matrix_market, write_nodes

    eye = sp.identity(9, format="csr")
    write_matrix_market(tmp_path / "k.mtx", eye)
    write_matrix_market(tmp_path / "m.mtx", eye)
    write_nodes(tmp_path / "n.nodes", np.array([1, 2, 3]), np.eye(3))
    data = {"name": "m", "geometry": {"kind": "matrices", "stiffness": str(tmp_path / "k.mtx"),
                                      "mass": str(tmp_path / "m.mtx"),
                                      "nodes": str(tmp_path / "n.nodes")},
            "interfaces": {"O": {"grids": [1, 2, 3]}},
            "reference": {"conditions": ["O.ux", "O.uy", "O.uz", "O.rx", "O.ry", "O.rz"]},
            "reduction": {"method": "improved-cb-2", "residual_vectors": True}}
    import pytest

    with pytest.raises(specmod.SpecError, match="reduction.residual_vectors"):
        specmod.parse(data)


def test_prestress_on_a_mean_axis_model_is_refused_not_ignored(tmp_path):
    """A free-free model has no supports for the prestress states' static problem:
    ``output.prestress = true`` used to give a model without them, silently; now one
    line naming the key, exit 2, before meshing."""
    from adversarial.helpers import error_line, run_fxcb

    d = tomllib.loads((ROOT / "examples" / "bar_msh.toml").read_text())
    d["geometry"]["path"] = str(ROOT / "examples" / "parts" / "bar.msh")
    d["reference"]["conditions"] = "mean-axis"
    d["reduction"]["method"] = "cb-orthogonal"
    d["output"] = {"file": str(tmp_path / "m.h5"), "xdmf": False, "prestress": True}
    spec = tmp_path / "m.toml"
    spec.write_text(dump_toml(d))
    r = run_fxcb(["reduce", str(spec)], cwd=tmp_path)
    assert r.returncode == 2
    assert "output.prestress" in error_line(r.stderr, late=False)
    assert not (tmp_path / "m.h5").exists()
