"""Matrix-model files fxcb must refuse (issue 20, item 13): a complex Matrix Market K,
an indefinite M whose diagonal is positive, headers declaring more entries than the
file holds, oversized files, and nodes-file faults, which must name the nodes file.
Each: exit 2, one line naming the file, nothing written.  And `fxcb inspect` makes the
size and header checks that `fxcb reduce` makes.

The indefinite M: the identity with M[3,4] = M[4,3] = 2, whose 2 × 2 block [[1, 2],
[2, 1]] has the eigenvalues 3 and −1 (closed form), while every diagonal entry is 1."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from adversarial.helpers import ROOT, check_failure, dump_toml, run_fxcb, snapshot
from adversarial.test_matrix_models import SPEC, _write_model


def _dir(tmp_path: Path) -> Path:
    tmp_path.mkdir(exist_ok=True)
    _write_model(tmp_path)
    (tmp_path / "spec.toml").write_text(dump_toml(SPEC))
    return tmp_path


def _reduce(d: Path, **env):
    before = snapshot(d)
    return run_fxcb(["reduce", "spec.toml"], d, extra_env=env), before


def test_complex_stiffness_refused(tmp_path):
    import scipy.sparse as sp
    from scipy.io import mmwrite

    d = _dir(tmp_path)
    k = sp.identity(48, format="coo") * (2.0 + 1e-3j)
    (d / "k.mtx").unlink()
    mmwrite(str(d / "k.mtx"), k)
    r, before = _reduce(d)
    check_failure(r, ("k.mtx", "complex"), watched=[d], before=before)


def test_indefinite_mass_with_positive_diagonal_refused(tmp_path):
    import scipy.sparse as sp

    from fxcb.assemble.matrices import write_matrix_market

    d = _dir(tmp_path)
    m = sp.identity(48, format="lil")
    m[3, 4] = m[4, 3] = 2.0
    write_matrix_market(d / "m.mtx", m.tocsr())
    r, before = _reduce(d)
    check_failure(r, ("m.mtx", "M is indefinite"), watched=[d], before=before)


@pytest.mark.parametrize("header", ["%%MatrixMarket matrix coordinate real symmetric\n"
                                    "1000000000 1000000000 1000000000\n1 1 1.0\n",
                                    "%%MatrixMarket matrix array real general\n"
                                    "100000 100000\n1.0\n"])
def test_header_declaring_too_many_entries(header, tmp_path):
    d = _dir(tmp_path)
    (d / "k.mtx").write_text(header)
    r, before = _reduce(d)
    check_failure(r, ("k.mtx", "entries"), watched=[d], before=before)


@pytest.mark.parametrize("name", ["k.mtx", "g.nodes"])
def test_oversized_file_refused_before_reading(name, tmp_path):
    """A 20 GB file (sparse: nothing on disk) against an 8 GB budget.  It lies outside
    the watched model directory (hashing it would read 20 GB)."""
    d = _dir(tmp_path / "model")
    big = tmp_path / "big"
    big.mkdir()
    shutil.move(d / name, big / name)
    with open(big / name, "r+b") as fh:
        fh.truncate(20 * 10**9)
    spec = json.loads(json.dumps(SPEC))
    spec["geometry"]["stiffness" if name == "k.mtx" else "nodes"] = str(big / name)
    (d / "spec.toml").write_text(dump_toml(spec))
    r, before = _reduce(d, FXCB_MEMORY_GB="8")
    check_failure(r, (name, "bytes"), watched=[d], before=before)


@pytest.mark.parametrize("edit, expect", [
    (lambda lines: lines + [lines[-1]], "listed twice"),
    (lambda lines: lines[:-1] + ["18 nan 0 0"], "non-finite"),
    (lambda lines: lines[:-1], "grids of"),
])
def test_nodes_file_errors_name_the_nodes_file(edit, expect, tmp_path):
    d = _dir(tmp_path)
    lines = (d / "g.nodes").read_text().splitlines()
    (d / "g.nodes").write_text("\n".join(edit(lines)) + "\n")
    r, before = _reduce(d)
    check_failure(r, ("g.nodes", expect), watched=[d], before=before)


def test_inspect_checks_a_msh_header_like_reduce(tmp_path):
    """A .msh whose $Nodes header declares 1e9 nodes: refused by its header before gmsh
    allocates them, naming the file (as `reduce` does)."""
    msh = tmp_path / "big.msh"
    msh.write_text("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 1000000000 1 1000000000\n"
                   "$EndNodes\n")
    r = run_fxcb(["inspect", msh], tmp_path)
    check_failure(r, ("big.msh",), watched=[tmp_path], before=snapshot(tmp_path))


def test_inspect_checks_the_size_like_reduce(tmp_path):
    step = tmp_path / "part.step"
    shutil.copy(ROOT / "examples/parts/bracket.step", step)
    r = run_fxcb(["inspect", step], tmp_path, extra_env={"FXCB_MAX_INPUT_BYTES": "1000"})
    check_failure(r, ("part.step", "larger than fxcb reads"), watched=[tmp_path],
                  before=snapshot(tmp_path))
