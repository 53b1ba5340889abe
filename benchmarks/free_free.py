"""Free-free normal modes: fxcb's verified solve against a plain SLEPc shift-invert.

A thin free steel plate (10 × 10 × 0.05 m, P2 tetrahedra, one element layer), the
mean-axis (free-free) case of issue 11 item 3.  Both solvers get the same assembled
K, M and return the 6 rigid-body modes and the first ``--modes`` elastic ones:

* plain: MUMPS Cholesky of K + M (σ = −1 rad²/s², what a user who knows the problem
  picks by hand), Krylov–Schur for 6 + modes pairs, nothing else;
* fxcb: ``fxcb.reduce.normal_modes`` with the body's rigid motions known from the
  geometry (deflated, σ = −1e-12 max K_ii/M_ii), including its verification
  (residuals, M-orthonormality, mean-axis conditions, Sturm count: a second LDLᵀ).

Prints the DOFs, both wall times, their ratio (target ≤ 1.5), the largest relative
difference of the elastic frequencies, and the machine's load.

    .venv/bin/python benchmarks/free_free.py --sizes 0.5 0.25
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

PLATE = """SetFactory("OpenCASCADE");
Box(1) = {0, 0, 0, 10, 10, 0.05};
Physical Volume("body") = {1};
"""


def coupled_plate(size: float, tmp: Path):  # noqa: ANN201
    from mpi4py import MPI

    from fxcb import spec as S
    from fxcb.pipeline.component import assemble_component, couple_component

    geo = tmp / "plate.geo"
    geo.write_text(PLATE)
    sp = S.parse({
        "name": "plate", "geometry": {"kind": "file", "path": str(geo)},
        "mesh": {"size": size, "order": 2},
        "material": {"youngs_modulus": 2.1e11, "poissons_ratio": 0.3, "density": 7850.0},
        "reference": {"conditions": "mean-axis"},
        "reduction": {"method": "normal-modes", "modes": 12},
        "output": {"file": str(tmp / "plate.h5"), "xdmf": False},
    }, str(tmp / "plate.toml"))
    return couple_component(assemble_component(sp, MPI.COMM_WORLD), sp)


def plain_slepc(k, m, count: int) -> np.ndarray:  # noqa: ANN001
    from petsc4py import PETSc
    from slepc4py import SLEPc

    a = k.duplicate(copy=True)
    a.axpy(1.0, m)                                   # K − σM, σ = −1
    ksp = PETSc.KSP().create(comm=k.getComm())
    ksp.setOperators(a)
    ksp.setType("preonly")
    ksp.getPC().setType("cholesky")
    ksp.getPC().setFactorSolverType("mumps")
    ksp.setUp()
    eps = SLEPc.EPS().create(comm=k.getComm())
    eps.setOperators(k, m)
    eps.setProblemType(SLEPc.EPS.ProblemType.GHEP)
    eps.setDimensions(count, PETSc.DECIDE)
    eps.setTarget(-1.0)
    eps.setWhichEigenpairs(SLEPc.EPS.Which.TARGET_REAL)
    eps.setTolerances(1e-12, 2000)
    st = eps.getST()
    st.setType("sinvert")
    st.setShift(-1.0)
    st.setKSP(ksp)
    eps.solve()
    lam = np.sort([eps.getEigenvalue(j).real for j in range(eps.getConverged())])[:count]
    return lam


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=float, nargs="+", default=[0.5, 0.25],
                        help="element sizes [m] (0.5: ~18k DOFs, 0.25: ~69k)")
    parser.add_argument("--modes", type=int, default=12, help="elastic modes wanted")
    args = parser.parse_args()
    from fxcb.reduce import normal_modes
    from fxcb.reduce.petsc import PetscBackend

    print(f"load average {os.getloadavg()[0]:.2f} (2 cores); OPENBLAS_NUM_THREADS="
          f"{os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}")
    print("| DOFs | plain SLEPc σ = −1 [s] | fxcb verified [s] | fxcb / plain | max rel. diff f |")
    print("|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for size in args.sizes:
            c = coupled_plate(size, Path(tmp))
            n = c.k_hat.getSize()[0]
            t0 = time.perf_counter()
            lam_plain = plain_slepc(c.k_hat, c.m_hat, 6 + args.modes)
            t_plain = time.perf_counter() - t0
            t0 = time.perf_counter()
            model = normal_modes(c.k_hat, c.m_hat, 6 + args.modes, None, PetscBackend(),
                                 rigid=c.rigid)
            t_fxcb = time.perf_counter() - t0
            assert model.rigid_modes == 6
            f_fx = np.sqrt(model.omega2[6:6 + args.modes])
            f_pl = np.sqrt(np.clip(lam_plain[6:6 + args.modes], 0, None))
            diff = float(np.max(np.abs(f_fx - f_pl) / f_fx))
            print(f"| {n} | {t_plain:.2f} | {t_fxcb:.2f} | {t_fxcb / t_plain:.2f} | {diff:.1e} |",
                  flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
