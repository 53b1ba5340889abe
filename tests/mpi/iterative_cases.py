"""The reduced pencil of a small 3D rod and of the connecting rod by the direct (MUMPS)
and the iterative (CG + GAMG, inexact shift-invert) paths, on the current communicator
(tests/test_iterative.py runs it in-process and under mpirun -n 2).

For improved CB method 1 the reduced K̃, M̃ are in physical boundary coordinates plus
fixed-interface modal ones; in a basis-independent form they are (a) the eigenvalues
of the pencil (K̃, M̃), (b) the boundary blocks K̃_bb = K_bb + K_bi Φ_c and M̃_bb
(Φ_c = −K_ii⁻¹ K_ib is unique) and (c) the fixed-interface eigenvalues; the
fixed-interface vectors themselves are unique only up to sign and rotations within
repeated frequencies, so they are not compared.

    python iterative_cases.py CASE[,CASE] SOLVER [SOLVER ...]  → one JSON line on rank 0
"""
from __future__ import annotations

import json
import sys
import tomllib
from pathlib import Path

import numpy as np
import scipy.linalg as sla
from mpi4py import MPI

ROOT = Path(__file__).resolve().parents[2]
# (example, overrides, fixed-interface modes): small enough for a test (a few thousand
# DOFs), large enough that GAMG has several levels.  The rod is the length-sweep rod
# (joints on the end faces) shortened to L = 0.1 m, L/r = 31.
CASES = {
    "rod": ("rod3d_length_sweep.toml", {"geometry.length": 0.1, "mesh.size": 0.004}, 6),
    "conrod": ("conrod3d.toml", {"mesh.size": 0.01}, 6),
}


def pencil(case: str, solvers: tuple[str, ...], comm=MPI.COMM_WORLD) -> dict:
    from fxcb import spec as specmod
    from fxcb.component import assemble_component, couple_component
    from fxcb.reduce import reduce
    from fxcb.reduce.petsc import PetscBackend

    name, over, k = CASES[case]
    data = tomllib.loads((ROOT / "examples" / name).read_text())
    spec = specmod.parse(specmod.with_overrides(data, over), source=name)
    cpl = couple_component(assemble_component(spec, comm), spec)
    out: dict = {"dofs": int(cpl.k_hat.getSize()[0]), "ranks": comm.size}
    for solver in solvers:
        be = PetscBackend(solver, comm=comm)
        model = reduce(cpl.k_hat, cpl.m_hat, "improved-cb-1", partition=cpl.partition,
                       reference=cpl.reference, n_fixed=k, backend=be, rigid=cpl.rigid)
        kt, mt = np.asarray(model.stiffness), np.asarray(model.mass)
        nb = kt.shape[0] - model.fixed_interface_omega2.size
        out[solver] = {
            "pencil": sla.eigh(kt, mt, eigvals_only=True).tolist(),
            "k_bb": kt[:nb, :nb].tolist(), "m_bb": mt[:nb, :nb].tolist(),
            "fixed": model.fixed_interface_omega2.tolist(),
            "checks": [c.as_dict() for c in model.checks],
        }
    return out


if __name__ == "__main__":
    res = {c: pencil(c, tuple(sys.argv[2:])) for c in sys.argv[1].split(",")}
    if MPI.COMM_WORLD.rank == 0:
        print(json.dumps(res))
