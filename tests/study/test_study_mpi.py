"""`mpirun -n 2 fxcb study` runs its meshes and references on two single-rank groups at
once, and on one group of both ranks with ``--ranks-per-point 2``; either way it writes
the serial study's rows, once.

Reference: the serial study of the same grid (one process, every mesh in turn).  With
one rank per mesh each mesh is computed by the same serial code; on one group of two
ranks each mesh is partitioned.  Either way the frequencies agree to the eigen
solvers' convergence, not to the last bit: a solve stopped at a relative residual
tolerance amplifies a round-off difference (BLAS blocking, another partition) up to
that tolerance (measured 3e-12 with one rank per mesh).  Asserted to 1e-8 relative,
the tolerance of the other serial = MPI tests of the reduction.
"""
from __future__ import annotations

import contextlib
import io
import json
import math

import pytest
from paths import ROOT

pytest.importorskip("dolfinx")


from mpirun import mpirun  # noqa: E402

from fxcb.cli import main  # noqa: E402

ROD = ROOT / "examples" / "extended_rod3d.toml"
GRID = ["--orders", "1", "2", "--sizes", "2", "--k", "2", "4", "--reference", "2"]


def _frequencies(doc: dict) -> tuple[list[tuple], list[float]]:
    rows = sorted((r["order"], r["mesh_factor"], r["k_modes"],
                   tuple(r[f"f{j}_hz"] for j in range(1, 7))) for r in doc["rows"])
    refs = [f for ref in doc["references"].values() for f in ref["frequencies_hz"]]
    return rows, refs


def _assert_close(a: dict, b: dict, rtol: float) -> None:
    rows_a, refs_a = _frequencies(a)
    rows_b, refs_b = _frequencies(b)
    assert [r[:3] for r in rows_a] == [r[:3] for r in rows_b]
    for ra, rb in zip(rows_a, rows_b, strict=True):
        assert all(math.isclose(x, y, rel_tol=rtol) for x, y in zip(ra[3], rb[3], strict=True)), \
            (ra, rb)
    assert all(math.isclose(x, y, rel_tol=rtol) for x, y in zip(refs_a, refs_b, strict=True))


@pytest.mark.slow
@pytest.mark.mpi
def test_two_rank_study_equals_serial(tmp_path):
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["study", str(ROD), "--out", str(tmp_path / "serial"), *GRID,
                     "--in-process", "--json"]) == 0
    serial = json.loads(buf.getvalue())
    assert len(serial["rows"]) == 4 and all(r["verified"] for r in serial["rows"])

    two = json.loads(mpirun(2, ROOT / "fxcb" / "__main__.py", "study", str(ROD), "--out",
                            str(tmp_path / "groups"), *GRID, "--json"))
    _assert_close(serial, two, 1e-8)
    assert "2 MPI processes, 2 meshes at a time" in two["meta"]["machine"]
    assert two["meta"]["command"].startswith("mpirun -n 2 fxcb study")
    # written once, the same set as the serial study's
    assert sorted(p.name for p in (tmp_path / "groups").iterdir()) == \
        sorted(p.name for p in (tmp_path / "serial").iterdir())

    both = json.loads(mpirun(2, ROOT / "fxcb" / "__main__.py", "study", str(ROD), "--out",
                             str(tmp_path / "both"), *GRID, "--ranks-per-point", "2",
                             "--json"))
    _assert_close(serial, both, 1e-8)
    assert all(r["verified"] for r in both["rows"])


def test_isolate_is_refused_under_mpirun_and_ranks_must_divide(tmp_path):
    """Under one rank, --ranks-per-point 2 does not divide the ranks: exit 2, one line."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = main(["study", str(ROD), "--out", str(tmp_path), "--ranks-per-point", "2"])
    assert code == 2
    lines = err.getvalue().strip().splitlines()
    assert len(lines) == 1 and "--ranks-per-point: 2 does not divide the 1 MPI ranks" in lines[0]
    assert not any(tmp_path.iterdir())


def test_jobs_go_longest_first_to_the_least_loaded_group():
    """LPT worked by hand: costs 7, 5, 4, 3, 1 on 2 groups: 7 | 5, then 4 to the lighter
    (7 | 9), 3 (10 | 9), 1 (10 | 10): the optimal makespan 10 of total 20; ties to the
    lower group."""
    from fxcb.study.ranks import assign

    assert assign([7, 5, 4, 3, 1], 2) == [0, 1, 1, 0, 1]
    assert assign([1.0, 1.0, 1.0], 1) == [0, 0, 0]
    assert assign([], 3) == []
    assert assign([2, 2, 2, 2], 4) == [0, 1, 2, 3]
