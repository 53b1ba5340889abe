"""Run under mpirun: reduce the paper's beam with the PETSc backend on the current
communicator and print, on rank 0, a JSON line with the frequencies of each method
and the gathered modes' checks (used by tests/reduce/test_mpi.py)."""
import json
import sys
from typing import Any

import numpy as np
from mpi4py import MPI

from fxcb import paper
from fxcb.beam1d import BeamSection, assemble, paper_beam
from fxcb.reduce import Method, reduce
from fxcb.reduce.petsc import PetscBackend, from_scipy

elements = int(sys.argv[1]) if len(sys.argv) > 1 else 12
comm = MPI.COMM_WORLD
s = BeamSection(**{**paper_beam().__dict__, "elements": elements})
beam = assemble(s)
n = s.dofs
part, ref = paper.EXTENDED.partition(n), paper.EXTENDED.reference(n)
k, m = from_scipy(beam.stiffness, comm), from_scipy(beam.mass, comm)
out: dict[str, Any] = {"ranks": comm.size}
for method in Method:
    model = reduce(k, m, method, partition=part, reference=ref, n_fixed=12,
                   n_modes=6 if method is Method.NORMAL_MODES else None, backend=PetscBackend())
    modes = comm.gather(model.modes, root=0)
    if comm.rank == 0:
        phi = np.vstack(modes)  # type: ignore[arg-type]  # rank 0 holds the gathered list
        gram = phi.T @ (beam.mass @ phi)
        out[method.value] = {"omega2": model.omega2.tolist(),
                             "orth": float(np.abs(gram - np.eye(gram.shape[0])).max())}
if comm.rank == 0:
    print(json.dumps(out))
