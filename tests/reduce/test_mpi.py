"""Serial = MPI: the PETSc backend on 2 processes gives the serial frequencies and an
M-orthonormal gathered basis (invariant tier)."""
import json
import subprocess
import sys

import numpy as np
import pytest
from mpirun import _spec_copy, mpirun
from paths import MPI_SCRIPTS, ROOT

from fxcb import paper
from fxcb.beam1d import BeamSection, assemble, paper_beam
from fxcb.reduce import Method, reduce

pytestmark = pytest.mark.mpi


@pytest.mark.parametrize("elements", [12, 60])
def test_two_ranks_match_serial(elements):
    out = json.loads(mpirun(2, MPI_SCRIPTS / "beam_petsc.py", str(elements)).strip().splitlines()[-1])
    assert out["ranks"] == 2
    s = BeamSection(**{**paper_beam().__dict__, "elements": elements})
    beam = assemble(s)
    n = s.dofs
    part, ref = paper.EXTENDED.partition(n), paper.EXTENDED.reference(n)
    for method in Method:
        serial = reduce(beam.stiffness, beam.mass, method, partition=part, reference=ref,
                        n_fixed=12, n_modes=6 if method is Method.NORMAL_MODES else None)
        lam = np.array(out[method.value]["omega2"])
        elastic = serial.omega2 > 1e-6 * serial.omega2.max()
        np.testing.assert_allclose(lam[elastic], serial.omega2[elastic], rtol=1e-6)
        assert out[method.value]["orth"] < 1e-10


@pytest.mark.parametrize("example,size", [("extended_rod2d.toml", 2.75e-3),
                                          ("extended_rod3d.toml", 4.0e-3)])
def test_cli_reduce_under_mpirun_matches_serial(tmp_path, example, size):
    """`mpirun -n 2 fxcb reduce` gives the serial frequencies (1e-6) and writes one file
    with the same data in the partition-independent node order."""
    from fxcb import modelio

    spec = _spec_copy(tmp_path, example, size)
    serial, parallel = tmp_path / "serial.h5", tmp_path / "mpi.h5"
    r = subprocess.run([sys.executable, "-m", "fxcb", "reduce", str(spec), "--out", str(serial),
                        "--json", "--no-xdmf"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    out = json.loads(mpirun(2, ROOT / "fxcb" / "__main__.py", "reduce",
                            str(spec), "--out", str(parallel), "--json", "--no-xdmf"))
    ref = json.loads(r.stdout)
    np.testing.assert_allclose(out["frequencies_hz"], ref["frequencies_hz"], rtol=1e-6)
    a, b = modelio.load(serial), modelio.load(parallel)
    assert b.provenance["processes"] == 2 and a.provenance["processes"] == 1
    np.testing.assert_array_equal(a.cells, b.cells)
    np.testing.assert_allclose(a.node_coordinates, b.node_coordinates, rtol=0, atol=1e-12)
    big = np.abs(a.inertia["inertia"]).max()
    np.testing.assert_allclose(a.inertia["inertia"], b.inertia["inertia"], rtol=0, atol=1e-10 * big)
    if a.gdim == 2:  # simple modes: the shapes themselves agree (signs are normalised)
        scale = np.abs(a.node_basis).max()
        np.testing.assert_allclose(a.node_basis, b.node_basis, rtol=0, atol=1e-6 * scale)
    else:            # bending pairs: compare the spanned subspaces, not the vectors
        import scipy.linalg as sla

        pa = a.node_basis.reshape(-1, a.node_basis.shape[2])
        pb = b.node_basis.reshape(-1, b.node_basis.shape[2])
        assert np.max(sla.subspace_angles(pa, pb)) < 1e-6


@pytest.mark.parametrize("method", ["normal-modes", "cb-orthogonal", "cb"])
def test_free_body_under_mpirun_matches_serial(tmp_path, method):
    """Free-free (mean-axis) rod: the rigid-body motions are built from each process's
    own rows (kept DOFs, then the interface nodes on the last rank) and deflated; two
    processes give the serial frequencies (1e-6) and the same rigid-mode count."""
    spec = _spec_copy(tmp_path, "extended_rod2d.toml", 2.75e-3, reference__conditions="mean-axis",
                      reduction__method=method, output__points=[])
    r = subprocess.run([sys.executable, "-m", "fxcb", "reduce", str(spec), "--out",
                        str(tmp_path / "s.h5"), "--json", "--no-xdmf"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    ref = json.loads(r.stdout)
    out = json.loads(mpirun(2, ROOT / "fxcb" / "__main__.py", "reduce",
                            str(spec), "--out", str(tmp_path / "p.h5"), "--json", "--no-xdmf"))
    assert out["rigid_modes"] == ref["rigid_modes"] == (3 if method == "cb" else 0)
    f, g = np.array(out["frequencies_hz"]), np.array(ref["frequencies_hz"])
    elastic = g > 0
    np.testing.assert_allclose(f[elastic], g[elastic], rtol=1e-6)
    np.testing.assert_array_equal(f[~elastic], 0.0)
    assert [c["rigid_modes"] for c in out["verification"]][-1] == 3
