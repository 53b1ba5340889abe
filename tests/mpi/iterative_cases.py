"""The reduced pencil of a small 3D rod and of the connecting rod by the direct (MUMPS)
and the iterative (CG + GAMG, inexact shift-invert) paths, on the current communicator
(tests/reduce/test_iterative.py runs it in-process and under mpirun -n 2).

For improved CB method 1 the reduced K̃, M̃ are in physical boundary coordinates plus
fixed-interface modal ones; in a basis-independent form they are (a) the eigenvalues
of the pencil (K̃, M̃), (b) the boundary blocks K̃_bb = K_bb + K_bi Φ_c and M̃_bb
(Φ_c = −K_ii⁻¹ K_ib is unique) and (c) the fixed-interface eigenvalues; the
fixed-interface vectors themselves are unique only up to sign and rotations within
repeated frequencies, so they are not compared.

    python iterative_cases.py CASE[,CASE] SOLVER [SOLVER ...]  → one JSON line on rank 0
    python iterative_cases.py completeness SOLVER [SOLVER ...]   (:func:`completeness`)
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
    from fxcb.pipeline.component import assemble_component, couple_component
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


def completeness(solvers: tuple[str, ...], comm=MPI.COMM_WORLD) -> dict:
    """Static completeness of the connecting rod by improved CB method 2 (the method
    whose completeness stage reuses the reduction's K_ii solver) with an output point
    on the shank, so that both kinds of load occur: at the free interface-node DOFs
    (zero on the interior rows) and at an interior node.  Per solver: the full and
    reduced compliances, the frequencies, and the Krylov solves of each KSP prefix
    that the whole build made (``fxcb.la_petsc.KRYLOV``).
    """
    from fxcb import spec as specmod
    from fxcb.la_petsc import KRYLOV
    from fxcb.pipeline.component import build_component

    data = tomllib.loads((ROOT / "examples" / "conrod3d.toml").read_text())
    out: dict = {"ranks": comm.size}
    for solver in solvers:
        over = {"mesh.size": 0.01, "reduction.fixed_interface_modes": 6,
                "reduction.modes": 6, "reduction.solver": solver,
                "output.points": [[0.075, 0.0, 0.0]], "output.xdmf": False}
        spec = specmod.parse(specmod.with_overrides(data, over), source="conrod3d.toml")
        before = dict(KRYLOV)
        cm = build_component(spec, comm)
        assert cm.completeness is not None
        out[solver] = {
            "labels": list(cm.completeness.labels),
            "full": np.asarray(cm.completeness.full).tolist(),
            "reduced": np.asarray(cm.completeness.reduced).tolist(),
            "frequencies_hz": np.asarray(cm.reduced.frequencies_hz).tolist(),
            "krylov": {key: KRYLOV[key] - before.get(key, 0) for key in KRYLOV},
        }
    return out


if __name__ == "__main__":
    if sys.argv[1] == "completeness":
        res = completeness(tuple(sys.argv[2:]))
        if MPI.COMM_WORLD.rank == 0:
            print(json.dumps(res))
        sys.exit(0)
    res = {c: pencil(c, tuple(sys.argv[2:])) for c in sys.argv[1].split(",")}
    if MPI.COMM_WORLD.rank == 0:
        print(json.dumps(res))
