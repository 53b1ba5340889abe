"""Run under mpirun: recover the stress of the clamped rod3d under a tip force (and a
random clamped vector) on the current communicator; rank 0 saves the gathered owned
nodes (coordinates, stresses) to the .npz given as argument (tests/pipeline/test_stress_mpi.py)."""
import sys
from pathlib import Path

import numpy as np
from mpi4py import MPI

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from stress_cases import rod  # noqa: E402

from fxcb.assemble.stress import recover  # noqa: E402

comm = MPI.COMM_WORLD
case = rod(comm, 3, 0.2, 0.01, size=0.01)
vectors = np.column_stack([case.solve(np.array([0.0, -100.0, 0.0])),
                           case.solve(np.array([1e4, 0.0, 0.0]))])
res = recover(case.space, case.material, vectors)
parts = comm.gather((res.coordinates, res.stress, res.strain), root=0)
if comm.rank == 0:
    np.savez(sys.argv[1], ranks=comm.size, x=np.vstack([p[0] for p in parts]),
             stress=np.vstack([p[1] for p in parts]), strain=np.vstack([p[2] for p in parts]),
             sizes=np.array([p[0].shape[0] for p in parts]))
