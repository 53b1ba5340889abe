"""A matrix model (geometry.kind = "matrices") as a component: the user's K and M
with grid points, tied to interface nodes, reduced and verified like a mesh's.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from fxcb import timing
from fxcb.arrays import FloatArray
from fxcb.assemble.inertia import Invariants
from fxcb.pipeline.prechecks import early_reference_check
from fxcb.pipeline.types import InterfaceInfo, without_rigid_modes
from fxcb.reduce import ReducedModel
from fxcb.reduce.residual import Completeness
from fxcb.spec import ComponentSpec
from fxcb.timing import Clock
from fxcb.vocabulary import NODE_DOFS, RIGID_MOTIONS

__all__ = ["MatrixComponent", "build_matrix_component"]


@dataclass(frozen=True)
class MatrixComponent:
    """A verified reduced model of a matrix model (geometry.kind = "matrices"): a
    user's own K and M with grid points; no mesh, no cells, no prestress stage.

    Attributes:
        spec: The spec.
        reduction: The coupled matrices and the reduced model (q̂ coordinates).
        interfaces: The interface nodes (``group`` holds "grids").
        full_modes: T Φ on the model's rows (n × r).
        node_basis: (g, 3, r) the translations of each grid in each mode.
        interface_modes: (n_if·6, r) Φ at the interface-node DOFs.
        invariants: :func:`fxcb.reduce.matrices.matrix_invariants`.
        timings_s: Stage → seconds.
        rigid_modes: Rigid-body modes among the results (mean-axis with cb).
    """

    spec: ComponentSpec
    reduction: Any
    interfaces: tuple[InterfaceInfo, ...]
    full_modes: FloatArray
    node_basis: FloatArray
    interface_modes: FloatArray
    invariants: Invariants
    timings_s: Mapping[str, float]
    rigid_modes: int
    gdim: int = 3
    order: int | None = None
    completeness: Completeness | None = None   # not computed for matrix models
    stress_shapes: FloatArray | None = None    # no elements, no stress recovery

    @property
    def reduced(self) -> ReducedModel:
        """The reduced model."""
        model: ReducedModel = self.reduction.reduced
        return model

    @property
    def frequencies_hz(self) -> FloatArray:
        """Natural frequencies of the reduced model (r,) [Hz]."""
        return self.reduced.frequencies_hz

    @property
    def full_dofs(self) -> int:
        """Rows of K and M."""
        return int(self.reduction.coupled.model.n)

    @property
    def coupled_dofs(self) -> int:
        """Size of q̂ (kept rows plus interface-node DOFs)."""
        return int(self.reduction.coupled.stiffness.shape[0])

    def with_timing(self, stage: str, seconds: float) -> MatrixComponent:
        """A copy with ``stage`` added to the timings [s]."""
        return replace(self, timings_s={**self.timings_s, stage: seconds})


def build_matrix_component(spec: ComponentSpec,
                           progress: Callable[[str], None] | None = None) -> MatrixComponent:
    """Read K, M and the grids of a ``matrices`` spec, tie the interface grids to their
    nodes, impose the reference conditions and reduce with the spec's method on the
    PETSc backend (serial), as :func:`build_component` does for a mesh.

    Raises:
        ValueError, FileNotFoundError: naming the spec key or the file.
        fxcb.reduce.EigenCheckError: a failed eigen check.
    """
    from mpi4py import MPI

    from fxcb.assemble.matrices import load_matrices
    from fxcb.la_petsc import release_garbage
    from fxcb.reduce.matrices import GridInterface, matrix_invariants, reduce_matrices
    from fxcb.reduce.petsc import PetscBackend

    say = progress or (lambda _msg: None)
    early_reference_check(spec)
    clock = Clock()
    g = spec.geometry.as_dict()

    def opt(key: str) -> str | None:
        return str(g[key]) if key in g else None

    say("read matrices")
    with clock.stage("read"):
        dpn = g.get("dofs_per_node")
        model = load_matrices(str(g["stiffness"]), mass=opt("mass"), nodes=opt("nodes"),
                              k_name=opt("stiffness_name"), m_name=opt("mass_name"),
                              dofs_per_node=None if dpn is None else int(dpn),
                              units=spec.units.system)
    if spec.output.grids:             # output points by grid id: known before reducing
        model.grid_index(np.array(spec.output.grids, dtype=np.int64), "output.points")
    ifaces = [GridInterface(i.name, tuple(i.grids or ()), i.coupling,
                            None if i.node is None else
                            (float(i.node[0]), float(i.node[1]), float(i.node[2])))
              for i in spec.interfaces]
    method = spec.reduction.method
    n_modes = spec.reduction.retained_modes
    drop_rigid = spec.reference.mean_axis and not method.keeps_rigid_modes
    if n_modes is not None and drop_rigid:
        n_modes += RIGID_MOTIONS[3]
    say(f"reduce ({method.value})")
    with clock.stage("reduce"), timing.collect() as inner:
        red = reduce_matrices(model, ifaces, spec.reference.conditions, method,
                              spec.reduction.fixed_interface_modes, n_modes,
                              backend=PetscBackend(spec.reduction.solver))
    # the reduction's PETSc objects (its operators, factors, EPS), queued by petsc4py
    release_garbage(MPI.COMM_WORLD)
    if drop_rigid:
        red = replace(red, reduced=without_rigid_modes(red.reduced))
    say("outputs")
    with clock.stage("outputs"):
        coupled = red.coupled
        phi = np.asarray(coupled.projection @ red.reduced.transform)
        trans = model.translation_rows()
        node_basis = phi[trans]                                  # (g, 3, r)
        iface_modes = np.asarray(red.reduced.transform)[coupled.interface_index]
        inv = matrix_invariants(model, phi)
    infos = tuple(InterfaceInfo(i.name, "grids", i.coupling, coupled.positions[i.name],
                                len(i.grids), float("nan"),
                                tuple(f"{i.name}.{c}" for c in NODE_DOFS[3]))
                  for i in ifaces)
    n_rigid = red.reduced.rigid_modes
    return MatrixComponent(spec=spec, reduction=red, interfaces=infos, full_modes=phi,
                           node_basis=node_basis, interface_modes=iface_modes,
                           invariants=inv, timings_s={**clock.t, **inner},
                           rigid_modes=n_rigid)
