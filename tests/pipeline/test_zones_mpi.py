"""Zones on 2 processes are the serial ones: the same node indices (gmsh meshes on
rank 0, the stored node order does not depend on the partition), each node once
although a box, the boundary or a cell group touch nodes that other processes own."""
import subprocess
import sys

import numpy as np
import pytest
from mpirun import mpirun
from paths import MPI_SCRIPTS

from fxcb import modelio

pytestmark = pytest.mark.mpi


@pytest.mark.slow
def test_two_ranks_give_the_serial_zones(tmp_path):
    mpirun(2, MPI_SCRIPTS / "zones_rod.py", str(tmp_path / "two.h5"))
    subprocess.run([sys.executable, str(MPI_SCRIPTS / "zones_rod.py"), str(tmp_path / "one.h5")],
                   check=True, capture_output=True, timeout=300)
    two, one = modelio.load(tmp_path / "two.h5"), modelio.load(tmp_path / "one.h5")
    assert two.provenance["processes"] == 2 and one.provenance["processes"] == 1
    np.testing.assert_allclose(two.node_coordinates, one.node_coordinates, rtol=0, atol=1e-12)
    assert sorted(two.zones) == sorted(one.zones) == ["all", "mid", "skin", "tip"]
    for name, nodes in one.zones.items():
        np.testing.assert_array_equal(two.zones[name], nodes)
