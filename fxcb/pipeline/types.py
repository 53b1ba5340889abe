"""The result types of the component pipeline, at the bottom of :mod:`fxcb.pipeline`.

Every stage (:mod:`fxcb.pipeline.completeness`, :mod:`fxcb.pipeline.stress_shapes`,
:mod:`fxcb.pipeline.matrix_component`, :mod:`fxcb.pipeline.gather`) and the
orchestration (:mod:`fxcb.pipeline.component`) import their types from here, and this
module imports no other module of the package: the stages stand above it and the
orchestration on top, with no import circle.  Beside the types, the two helpers every
stage shares: :func:`material_of` and :func:`without_rigid_modes`.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from fxcb.arrays import FloatArray, IndexArray
from fxcb.assemble.inertia import Invariants
from fxcb.constrain import Partition, ReferenceConditions
from fxcb.constrain.interfaces import Coupling
from fxcb.reduce import ReducedModel
from fxcb.reduce.residual import Completeness
from fxcb.spec import ComponentSpec

if TYPE_CHECKING:
    from fxcb.assemble.elasticity import Material
    from fxcb.assemble.mesh import MeshData


__all__ = ["Assembled", "ComponentModel", "Coupled", "InterfaceInfo", "Invariants",
           "material_of", "without_rigid_modes"]


@dataclass(frozen=True)
class InterfaceInfo:
    """An interface node.

    Attributes:
        name: spec name.
        group: physical group of its surface.
        coupling: 'rigid' or 'averaging'.
        position: node position (gdim,) [length unit of the spec].
        surface_nodes: number of mesh nodes on the surface.
        area: surface area [length²] (length of the edge in 2D).
        dof_labels: its DOF names ('O.ux', …) in q̂ order.
    """

    name: str
    group: str
    coupling: str
    position: FloatArray
    surface_nodes: int
    area: float
    dof_labels: tuple[str, ...]


@dataclass(frozen=True)
class Assembled:
    """Geometry and assembly of a spec: mesh, K and M (stages ``mesh``, ``assemble``).

    ``operators.stiffness`` is None in the copy a one-shot :func:`build_component`
    keeps once K̂ exists (:func:`without_full_stiffness`).
    """

    mesh_data: MeshData
    operators: Any
    thickness: float
    timings_s: dict[str, float]


@dataclass(frozen=True)
class Coupled:
    """Interface nodes tied in: T, K̂ = Tᵀ K T, M̂ = Tᵀ M T, the CB partition and the
    nodal reference conditions on the coupled coordinates (None: mean-axis).
    """

    assembled: Assembled
    coupling: Coupling
    interfaces: tuple[InterfaceInfo, ...]
    k_hat: Any
    m_hat: Any
    t_mat: Any
    partition: Partition
    reference: ReferenceConditions | None
    timings_s: dict[str, float]
    rigid: FloatArray
    #: K̂_P, the sparse operator the iterative solver's GAMG is built on when an
    #: averaging coupling fills K̂ (:func:`fxcb.constrain.petsc.preconditioning_stiffness`;
    #: None otherwise, and for a direct solver).
    k_precond: Any = None


@dataclass(frozen=True)
class ComponentModel:
    """A verified reduced flexible-body model of one component.

    Rows of ``reduced`` and ``full_modes`` are those this process owns; every other
    array is replicated.  ``interface_modes`` (n_if·nd × r) and ``point_modes``
    (p × gdim × r) hold the transformation Φ at the interface nodes and the output
    points.

    Attributes:
        coupled: the coupled operators and the mesh they came from (process-local
            PETSc handles).
        full_modes: local rows of T Φ, the modes in the full FE space (n_local × r).
        prestress: unit prestress states → K̄_G (r × r) (:mod:`fxcb.modelio.prestress`);
            empty for mean-axis models or when the stage was not run.
        cache_hits: the stages reused from a caller's cache (they report 0 s).
        completeness: static compliance at the interface DOFs and output points,
            reduced against full (None for mean-axis models: no supports).
        stress_shapes: (n_own, n_v, r) stress of each column of ``full_modes`` at the
            owned nodes (V's node order), or None when the stage was not run.
        zones: the spec's zones as node sets (:func:`fxcb.pipeline.zones.resolve_zones`).
    """

    spec: ComponentSpec
    gdim: int
    order: int
    reduced: ReducedModel
    coupling: Coupling
    interfaces: tuple[InterfaceInfo, ...]
    interface_modes: FloatArray
    points: FloatArray
    point_modes: FloatArray
    invariants: Invariants
    full_dofs: int
    coupled_dofs: int
    mesh_statistics: dict[str, int]
    timings_s: Mapping[str, float]
    rigid_modes: int
    coupled: Coupled = field(compare=False, repr=False)
    full_modes: FloatArray = field(compare=False, repr=False)
    prestress: Mapping[str, FloatArray] = field(default_factory=dict, compare=False,
                                                repr=False)
    cache_hits: tuple[str, ...] = ()
    completeness: Completeness | None = field(default=None, compare=False)
    stress_shapes: FloatArray | None = field(default=None, compare=False, repr=False)
    #: ``[zones.NAME]`` resolved (stage ``zones``): (name, sorted global node indices
    #: of the displacement space), the same on every process; () without zones
    zones: tuple[tuple[str, IndexArray], ...] = field(default=(), compare=False,
                                                      repr=False)

    @property
    def frequencies_hz(self) -> FloatArray:
        """Natural frequencies of the reduced model (r,) [Hz]."""
        return self.reduced.frequencies_hz

    @property
    def mesh_data(self) -> MeshData:
        """The DOLFINx mesh and its tags."""
        return self.coupled.assembled.mesh_data

    @property
    def space(self) -> Any:
        """The DOLFINx vector function space of K and M."""
        return self.coupled.assembled.operators.space

    def with_timing(self, stage: str, seconds: float) -> ComponentModel:
        """A copy with ``stage`` added to the timings [s]."""
        return replace(self, timings_s={**self.timings_s, stage: seconds})


def material_of(spec: ComponentSpec) -> Material:
    """The spec's material (E, ν, ρ in its units)."""
    from fxcb.assemble.elasticity import Material

    material = spec.meshed[1]
    return Material(material.youngs_modulus, material.poissons_ratio, material.density)



def without_rigid_modes(model: ReducedModel) -> ReducedModel:
    """Mean-axis frame: the elastic coordinates exclude the rigid-body modes (the
    model's first ``rigid_modes``, identified from the geometry).
    """
    n_r = model.rigid_modes
    modes = model.modes[:, n_r:]
    lam = model.omega2[n_r:]
    return replace(model, transform=modes, modes=modes, omega2=lam,
                   stiffness=np.diag(lam), mass=np.eye(lam.size), rigid_modes=0,
                   coordinate_labels=tuple(f"mode {j + 1}" for j in range(lam.size)))
