"""Bring your own matrices: the default rod's K and M written as Nastran OP4 and
Matrix Market (with a nodes file), read back and reduced through the matrix path, next
to the meshed pipeline's frequencies.

Run:  OPENBLAS_NUM_THREADS=1 .venv/bin/python examples/matrices_rod.py [OUT_DIR] [SPEC]

(SPEC: a component spec with interfaces, by default the embedded extended rod,
examples/extended_rod3d.toml.)

A user with a Nastran model starts at ``load_matrices``: K and M from an OP4 file (plus
a nodes file "grid x y z" per line) or from DMIG + GRID cards of a bulk-data file, the
interfaces as grid-id sets.
"""
import sys
from pathlib import Path

import numpy as np

from fxcb import spec as specmod
from fxcb.assemble.matrices import (
    load_matrices,
    petsc_to_scipy,
    write_matrix_market,
    write_nodes,
    write_op4,
)
from fxcb.pipeline.component import build_component
from fxcb.reduce.matrices import GridInterface, reduce_matrices
from fxcb.reduce.petsc import PetscBackend

out = Path(sys.argv[1] if len(sys.argv) > 1 else "results/matrices")
out.mkdir(parents=True, exist_ok=True)

# 1. fxcb's own meshed pipeline on the default spec (examples/extended_rod3d.toml)
spec = specmod.load(sys.argv[2] if len(sys.argv) > 2 else specmod.default_spec_path())
cm = build_component(spec, keep_stiffness=True)        # the full K is exported below
xyz = cm.space.tabulate_dof_coordinates()[:, :3]
grids = np.arange(1, len(xyz) + 1)                      # grid id = mesh node + 1
ops = cm.coupled.assembled.operators
k, m = petsc_to_scipy(ops.stiffness), petsc_to_scipy(ops.mass)
write_op4(out / "rod.op4", {"KAA": k, "MAA": m})
write_matrix_market(out / "rod_k.mtx", k)
write_matrix_market(out / "rod_m.mtx", m)
write_nodes(out / "rod.nodes", grids, xyz)

# 2. the interfaces as grid-id sets (here: the meshed pipeline's surface nodes)
interfaces = [GridInterface(s.name, tuple(int(n) + 1 for n in s.nodes), s.coupling,
                            tuple(float(v) for v in s.position))
              for s in cm.coupling.interfaces]

# 3. read back and reduce with the spec's method and reference conditions
models = {"OP4": load_matrices(out / "rod.op4", nodes=out / "rod.nodes"),
          "Matrix Market": load_matrices(out / "rod_k.mtx", mass=out / "rod_m.mtx",
                                         nodes=out / "rod.nodes")}
args = (spec.reference.conditions, spec.reduction.method,
        spec.reduction.fixed_interface_modes, spec.reduction.retained_modes)
f_mesh = cm.frequencies_hz
print(f"meshed pipeline ({cm.full_dofs} DOFs) [Hz]: {np.round(f_mesh, 4).tolist()}")
for name, model in models.items():
    for backend_name, backend in (("PETSc", PetscBackend(spec.reduction.solver)), ("scipy", None)):
        kw = {} if backend is None else {"backend": backend}
        red = reduce_matrices(model, interfaces, *args, **kw)
        diff = np.max(np.abs(red.frequencies_hz / f_mesh - 1))
        print(f"{name:>13}, {backend_name} backend: max |f / f_meshed - 1| = {diff:.1e}")

# 4. the same as a spec of geometry.kind = "matrices", for `fxcb reduce`
lines = ['name = "rod_matrices"', "", "[geometry]", 'kind = "matrices"',
         'stiffness = "rod.op4"                # K "KAA" and M "MAA" in one OP4 file',
         'nodes = "rod.nodes"                  # grid x y z, one a line', ""]
for i in interfaces:
    lines += [f"[interfaces.{i.name}]", f"grids = {list(i.grids)}", f'coupling = "{i.coupling}"',
              f"node = {list(i.position)}", ""]
lines += ["[reference]", "conditions = [" + ", ".join(f'"{c}"' for c in spec.reference.conditions)
          + "]", "", "[reduction]", f'method = "{spec.reduction.method.value}"',
          f"fixed_interface_modes = {spec.reduction.fixed_interface_modes}"]
if spec.reduction.modes is not None:
    lines.append(f"modes = {spec.reduction.modes}")
lines += ["",
          "[output]", f'file = "{out / "rod_matrices.h5"}"', ""]
(out / "rod_matrices.toml").write_text("\n".join(lines))
print(f"wrote {out}/rod.op4, rod_k.mtx, rod_m.mtx, rod.nodes and rod_matrices.toml "
      f"(fxcb reduce {out}/rod_matrices.toml)")
