"""`mpirun -n 2 fxcb sweep` runs its points on two single-rank sub-communicators at
once and writes the serial sweep's rows, once.

Reference: the serial sweep of the same spec (one process, every point in turn).
Each point is computed by the same serial code on one rank either way (its mesh, K,
M, reduction and checks), so the rows agree to round-off of identical operations:
asserted to 1e-12 relative (not bitwise: BLAS may block differently on another
core); the wall times and nothing else differ.
"""
from __future__ import annotations

import contextlib
import io
import json
import math
from pathlib import Path

import pytest
from paths import ROOT

pytest.importorskip("dolfinx")


from mpirun import _spec_copy, mpirun  # noqa: E402

from fxcb.cli import main  # noqa: E402

RTOL = 1e-12
POINTS = "geometry.length=0.2:0.35:4"


def _close(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return math.isclose(a, b, rel_tol=RTOL, abs_tol=0.0) or a == b
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(_close(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_close(a[k], b[k]) for k in a)
    return a == b


@pytest.mark.slow
@pytest.mark.mpi
def test_two_rank_sweep_equals_serial(tmp_path):
    spec = _spec_copy(tmp_path, "rod3d_length_sweep.toml", 6e-3,
                      reduction__fixed_interface_modes=8, reduction__modes=6)
    serial_out, mpi_out = tmp_path / "serial", tmp_path / "mpi"
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["sweep", str(spec), "--set", POINTS, "--out", str(serial_out),
                     "--json"]) == 0
    serial = json.loads(buf.getvalue())
    models = tmp_path / "models"
    text = mpirun(2, ROOT / "fxcb" / "__main__.py", "sweep", str(spec), "--set", POINTS,
                  "--out", str(mpi_out), "--json")
    parallel = json.loads(text)                # rank 0 alone printed the summary
    assert len(parallel["rows"]) == len(serial["rows"]) == 4
    for a, b in zip(serial["rows"], parallel["rows"], strict=True):
        a.pop("t_total_s")
        b.pop("t_total_s")
        assert _close(a, b), (a, b)
    # written once: one CSV and one PNG, the CSV the serial one's up to the times
    assert sorted(p.name for p in mpi_out.iterdir()) == \
        sorted(p.name for p in serial_out.iterdir())
    assert len((mpi_out / Path(parallel["csv"]).name).read_text().splitlines()) == 5
    # each point ran on one rank (a sub-communicator), not on both: the model files'
    # provenance says how many processes built them
    from fxcb import modelio

    two = mpirun(2, ROOT / "fxcb" / "__main__.py", "sweep", str(spec), "--set",
                 "geometry.length=0.2:0.35:2", "--out", str(models), "--json", "--save-models")
    saved = [r["model"] for r in json.loads(two)["rows"]]
    assert [modelio.load(Path(m)).provenance["processes"] for m in saved] == [1, 1]


def test_ranks_per_point_must_divide_the_ranks():
    from mpi4py import MPI

    from fxcb.study.ranks import split

    with pytest.raises(ValueError, match="^--ranks-per-point: 2 does not divide"):
        split(MPI.COMM_SELF, 2)
    sub, group, groups = split(MPI.COMM_SELF, 1)
    assert (group, groups) == (0, 1) and sub is MPI.COMM_SELF
