"""Normal modes of a small connecting rod (P2) on the current communicator, by the
block eigensolver and by SLEPc Krylov–Schur, clamped at the big-end bore and
free-free (tests/reduce/test_normal_block.py runs it in-process and under mpirun).

    python normal_block.py  → one JSON line on rank 0:
    {"ranks", "dofs", CASE: {EIGENSOLVER: {"omega2", "checks", "factorisations",
                                           "compliance"}}}
"""
from __future__ import annotations

import json
import tomllib
from pathlib import Path

from mpi4py import MPI

ROOT = Path(__file__).resolve().parents[2]
CLAMPED = ["big.ux", "big.uy", "big.uz", "big.rx", "big.ry", "big.rz"]
# (reference conditions, interfaces kept): the big bore held, or free (mean-axis)
CASES = {"clamped": (CLAMPED, ("big", "small")), "free": ("mean-axis", ())}
MODES = 8


def solve(comm=MPI.COMM_WORLD, size: float = 0.01) -> dict:
    from fxcb import spec as specmod
    from fxcb.la_petsc import FACTORISATIONS
    from fxcb.pipeline.component import build_component

    data = tomllib.loads((ROOT / "examples" / "conrod3d.toml").read_text())
    out: dict = {"ranks": comm.size}
    for case, (conds, keep) in CASES.items():
        d = specmod.with_overrides(data, {"mesh.size": size, "reduction.method": "normal-modes",
                                          "reduction.modes": MODES,
                                          "reference.conditions": conds, "output.xdmf": False})
        d["interfaces"] = {k: v for k, v in d["interfaces"].items() if k in keep}
        if not keep:
            d.pop("interfaces")
        out[case] = {}
        for es in ("block", "krylov-schur"):
            spec = specmod.parse(specmod.with_overrides(d, {"reduction.eigensolver": es}),
                                 source="conrod3d.toml")
            before = dict(FACTORISATIONS)
            cm = build_component(spec, comm)
            out["dofs"] = int(cm.full_dofs)
            comp = cm.completeness
            out[case][es] = {
                "omega2": cm.reduced.omega2.tolist(),
                "rigid": int(cm.rigid_modes),
                "checks": [c.as_dict() for c in cm.reduced.checks],
                "factorisations": {k: FACTORISATIONS[k] - before.get(k, 0)
                                   for k in FACTORISATIONS if FACTORISATIONS[k] != before.get(k, 0)},
                "compliance": None if comp is None else comp.full.tolist(),
            }
    return out


if __name__ == "__main__":
    res = solve()
    if MPI.COMM_WORLD.rank == 0:
        print(json.dumps(res))
